"""Tables and figures from a results directory (``haic-mj report DIR``).

What is drawn is the scenario's ``report.figures`` list (``sweep``, ``arena``,
``compare``, ``robustness``, ``noise``, ``timeseries``); each set has its figures and,
where it has one, its table. Everything is read from the results directory and from
what the components declare, never from the names of controllers or variants:

* ``data`` — reading what runs.csv and summary.json do not give directly: timing.csv,
  the scenario's variants rebuilt from ``summary["resolved"]`` (controller type and
  parameters), and the counter columns a controller declares;
* ``cells`` — how a number is written with its uncertainty (a rate with its Wilson
  interval, a median with its bootstrap interval) and the aligned markdown table;
* ``tables`` — the summary table and the tables of the sweep/compare and noise sets;
* ``robustness`` — the robustness suite's tables, where a success rate significantly
  below the row's best (McNemar's exact test on the seeds both ran, Holm-corrected) is
  marked;
* ``aggregates`` — the declared primary comparison's paired effect sizes (unit: the seed)
  and the across-cell views of Agarwal et al. 2021: probability of improvement and the
  performance profile;
* ``figures`` — every figure set, with matplotlib (imported on first use);
* ``thesis`` — the thesis' chapter-5 numbers beside ours (arena table, where it is
  "NOT reproduced"), kept apart from the generic tables;
* ``calibration`` — the calibration map over a plant grid and the failure signatures
  (figure set ``calibration``, docs/calibration.md); ``calibration_search`` — a
  ``design:`` of points scored per trajectory, ranked, and the scenarios that refine it;
* ``thesis_figures`` — Figures 5-5, 5-7 to 5-11 in the thesis' panels (figure set
  ``thesis``), each with the model's count beside the thesis';

Imports: ``haic_mj.reader`` (reading the files, checked), ``haic_mj.scenario``
(rebuilding the variants), ``haic_mj.controllers.base`` and ``haic_mj.registry``
(declared signals and reference lines), ``haic_mj.metrics`` (declared columns, the
attempt index), ``haic_mj.stats`` (intervals and tests). Never the runner, a plant or
``haic_mj.viz``: a report re-simulates nothing. Within the package, ``data`` imports no
sibling, ``cells`` only ``data``, ``thesis`` and ``robustness`` those two,
``calibration`` only ``data``, ``calibration_search`` and ``thesis_figures`` those two,
``tables`` also ``thesis`` and ``robustness``, ``figures`` also ``robustness``,
``tables``, both calibration modules and ``thesis_figures``.
"""

from __future__ import annotations

from haic_mj.report.figures import figures
from haic_mj.report.robustness import LEVELS, robustness_matrix, robustness_table
from haic_mj.report.tables import compare_table, extra_tables, table
from haic_mj.report.thesis import THESIS_ARENA_REACHED, arena_table

__all__ = [
    "LEVELS",
    "THESIS_ARENA_REACHED",
    "arena_table",
    "compare_table",
    "extra_tables",
    "figures",
    "robustness_matrix",
    "robustness_table",
    "table",
]
