"""Tables and figures from a results directory (``haic-mj report DIR``).

What is drawn is the scenario's ``report.figures`` list (``sweep``, ``arena``,
``compare``, ``robustness``, ``noise``, ``timeseries``); each set has its figures and,
where it has one, its table. Everything is read from the results directory and from
what the components declare, never from the names of controllers or variants:

* ``data`` — reading what runs.csv and summary.json do not give directly: timing.csv,
  the scenario's variants rebuilt from ``summary["resolved"]`` (controller type and
  parameters), and the counter columns a controller declares;
* ``tables`` — the summary table and the tables of the sweep/compare, robustness and
  noise sets;
* ``figures`` — every figure set, with matplotlib (imported on first use);
* ``thesis`` — the thesis' chapter-5 numbers beside ours (arena table, where it is
  "NOT reproduced"), kept apart from the generic tables;
* ``calibration`` — the calibration map over a plant grid and the failure signatures
  (figure set ``calibration``, docs/calibration.md).

Imports: ``haic_mj.record`` (reading the files), ``haic_mj.scenario`` (rebuilding the
variants), ``haic_mj.controllers.base`` and ``haic_mj.registry`` (declared signals and
reference lines). Never the runner, a plant or ``haic_mj.viz``: a report re-simulates
nothing. Within the package, ``data`` imports no sibling, ``thesis`` only ``data``,
``tables`` also ``thesis``, ``calibration`` only ``data``, ``figures`` also ``tables``
and ``calibration``.
"""

from __future__ import annotations

from haic_mj.record import read_summary
from haic_mj.report.figures import figures
from haic_mj.report.tables import (
    LEVELS,
    compare_table,
    extra_tables,
    robustness_matrix,
    robustness_table,
    table,
)
from haic_mj.report.thesis import THESIS_ARENA_REACHED, arena_table

__all__ = [
    "LEVELS",
    "THESIS_ARENA_REACHED",
    "arena_table",
    "compare_table",
    "extra_tables",
    "figures",
    "read_summary",
    "robustness_matrix",
    "robustness_table",
    "table",
]
