"""The bounds on scenario input, in one place (the README's "Bad input" lists them).

Each bound keeps a hostile or mistyped file from costing memory, a recursion error or a
hang before it is refused; none is near a value a real scenario uses. The expression
bounds live in :mod:`haic_mj.expr` (``MAX_EXPR_CHARS``, ``MAX_EXPR_NODES``), the
controllers' parameter bounds in their own modules. The work and memory budget is
bounded here and counted by :func:`haic_mj.runner.batches.estimate` over the batches a
run plans.

Imports nothing from the package.
"""

from __future__ import annotations

#: Largest scenario file, and largest ``extends:`` target, in bytes (1 MiB).
MAX_FILE_BYTES = 1 << 20
#: Most YAML nodes in one document once its aliases are expanded (an "alias bomb").
MAX_YAML_NODES = 100_000
#: Deepest nesting of mappings and lists in one document (aliases expanded).
MAX_YAML_DEPTH = 32
#: Longest ``--set key=value`` item, characters.
MAX_SET_CHARS = 10_000
#: Longest chain of ``extends:`` (a file extending a file ...).
MAX_EXTENDS = 16

#: The control period ``dt``, seconds: from 0.1 ms (a fast servo loop) to 1 s.
DT_MIN, DT_MAX = 1e-4, 1.0
#: Laps over the goal sequence.
MAX_LAPS = 1000
#: Runs per start (``repeats``), each with its own seed.
MAX_REPEATS = 10_000
#: Finest arc start spacing ``phi_step_deg``, degrees.
MIN_PHI_STEP_DEG = 1e-3
#: Largest |phi_from_deg|, |phi_to_deg|, phi_step_deg, degrees.
MAX_DEG = 3600.0
#: Most poses in a ``starts: {type: poses}`` list or in ``goals``.
MAX_POSES = 100_000
#: Largest arc radius, m.
MAX_DISTANCE = 1e3
#: Largest sensor noise variance (sigma_n, sigma_xy, sigma_theta), m² or rad² (1 m, 1 rad sd).
MAX_VARIANCE = 1.0
#: Largest tolerance of the stop rule and the metrics (x_tol, theta_tol, conv_tol ...).
MAX_TOLERANCE = 10.0
#: Largest ``every`` (starts, record) and ``runs_every``.
MAX_EVERY = 1_000_000
#: Largest ``seed``.
MAX_SEED = 2**63 - 1
#: Most values in one grid key.
MAX_GRID_VALUES = 1000

#: The most control periods (summed over every run's every goal attempt: runs × goals ×
#: stop.timeout / dt) a scenario may ask for; ``--force`` lifts it. The largest shipped
#: scenario (thesis_sweep) asks for about 1.1e7.
MAX_RUN_PERIODS = 10**9
#: The most memory, in bytes, the series of record.npz (before compression), the
#: per-period timing and the runs.csv rows may take; ``--force`` does not lift it. The
#: largest shipped scenario (thesis_arena) takes about 7.3e7.
MAX_MEMORY_BYTES = 2 * 2**30

#: Most disturbance classes in a ``frontier:`` section.
MAX_FRONTIER_CLASSES = 32
#: Most probes (magnitudes) per controller and class, and seeds per probe.
MAX_FRONTIER_PROBES = 64
MAX_FRONTIER_SEEDS = 1000
#: Longest settling time of a frontier class, seconds (``frontier.settle``).
MAX_FRONTIER_SETTLE = 1e4
#: Most success levels a frontier is searched for.
MAX_FRONTIER_LEVELS = 8
#: Most names in ``only:`` (the variants a frontier round runs).
MAX_ONLY = 100_000
