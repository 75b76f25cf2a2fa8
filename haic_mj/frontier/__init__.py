"""Robustness frontiers: where each controller's success rate falls below given levels.

A scenario's ``frontier:`` section names disturbance classes with one scalar magnitude
(floor friction scale, push impulse, sensor noise σ, latency ...). For every controller
variant and class the search scans the magnitude's range, then bisects it, running
``seeds_per_probe`` seeds per probe and more at the bracket ends (up to ``max_seeds``),
until the bracket around each success level is narrow enough; then it runs each bracket
end 1.5 x as long, to tell a frontier of the controller from one of the run length
(docs/frontiers.md).

* ``search.py`` — the scan, bisection, top-ups and time-limit verdict on
  ``{magnitude: (successes, trials)}``: pure logic, no simulation, unit-tested on
  synthetic curves;
* ``run.py`` — :func:`run_frontier`: the rounds, each an ordinary run handed to the
  caller's ``run_round`` (``api.run_into``) into ``DIR/rounds/NNN/``, resumable; then
  frontier.csv, runs.csv, summary.json;
* ``tables.py`` — frontier.csv and the markdown table of ``haic-mj report``;
* ``figures.py`` — ``figures/frontier_<class>.png``: success ± Wilson interval against the
  magnitude, every controller.

Imports: the search imports nothing of the package; ``run`` imports the recorder and the
scenario, never the runner's executors (a search is a caller of the run path:
:mod:`haic_mj.api` dispatches to it); ``tables`` and ``figures`` read results only.
Nothing here imports the report (the report imports ``tables`` and ``figures``).
"""
