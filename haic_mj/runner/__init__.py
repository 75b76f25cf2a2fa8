"""Running scenarios: the closed loop, batch planning, executors, results, replay.

What lives here:

* ``loop.py`` — :class:`ClosedLoop`, one batch of runs stepped period by period, one
  method per step of the data flow (goals, observe, act, health, record, judge, drive,
  end attempts); :func:`simulate_batch` runs one, :func:`replay` one again with its
  series (for viewers); the :class:`Observer` protocol;
* ``batches.py`` — :func:`plan_batches`: variants × runs into batches for the workers,
  and the work and memory budget of those batches (``check_budget``);
* ``executors.py`` — the :class:`~haic_mj.runner.executors.Executor` protocol, whose
  ``map`` is the only way batches run, the local one (this process or a process pool it
  owns) and :func:`run_scenario` (every batch, in memory);
* ``dask_executor.py`` — the same batches as tasks on a Dask cluster (optional: imports
  ``distributed`` only when opened);
* ``results.py`` — :class:`BatchResult`, :class:`ScenarioResults` and :func:`merge`
  (plain data, which ``record.py`` writes and reads without importing the loop);
* ``rng.py`` — :func:`run_rng`: each run's random streams, from seed and run index only.

What it may import: every component package (controllers, plants, sensors,
disturbances), ``metrics``, ``frames``, ``registry`` and the scenario types; never
``record``, ``report``, ``viz``, ``frontier`` or ``api`` (they import the runner; running
into a results directory is :func:`haic_mj.api.run_into`). The loop knows no component
by name: it reads their declared specs. This package re-exports nothing: each name is
imported from its module, so importing ``haic_mj.runner.results`` does not import the loop.
"""
