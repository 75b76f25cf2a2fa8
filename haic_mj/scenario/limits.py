"""The bounds on scenario input, in one place (the README's "Bad input" lists them).

Each bound keeps a hostile or mistyped file from costing memory, a recursion error or a
hang before it is refused; none is near a value a real scenario uses. The expression
bounds live in :mod:`haic_mj.expr` (``MAX_EXPR_CHARS``, ``MAX_EXPR_NODES``), the
controllers' parameter bounds in their own modules. The work and memory budget is
bounded here and counted by :func:`haic_mj.runner.batches.estimate` over the batches a
run plans. The rule for a name that becomes part of a file name is here too
(:func:`name_problem` refuses a scenario's, :func:`safe_name` makes one from code safe),
and the bound on a results file a reader takes.

Imports nothing from the package.
"""

from __future__ import annotations

import hashlib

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
#: Most points of a space-filling ``design`` (each is a variant per controller variant).
MAX_DESIGN_POINTS = 4096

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
#: Most patterns in ``cells:`` (the suite cells a scenario runs).
MAX_CELLS = 1000

#: Longest name that becomes part of a file or directory name (a scenario's ``name``, a
#: controller's ``label``, a suite class or level, a frontier class), in UTF-8 bytes. A
#: file system allows 255 bytes per name; a run adds up to 18 around it (``.NAME.lock``,
#: ``.NAME.xxxxxxxx.partial``), a figure up to 30 (``signature_traj1_NAME.png``).
MAX_NAME_BYTES = 200
#: What a frontier search may add to its scenario's name for each round's (``-round012``).
MAX_ROUND_SUFFIX_BYTES = 16
#: Largest results file (runs.csv, summary.json, timing.csv, events.csv, record.npz) a
#: reader takes, in bytes: a run's whole memory budget, so no file a run wrote is larger.
MAX_RESULTS_FILE_BYTES = MAX_MEMORY_BYTES

#: What a name may be, as an error line says it.
NAME_RULE = (
    f"1 to {MAX_NAME_BYTES} bytes of printable text without / or \\, not . or .. "
    "(it becomes part of a file name)"
)


def name_problem(name: object, limit: int = MAX_NAME_BYTES) -> str | None:
    """What keeps ``name`` from being part of a file name, or None.

    A name from a scenario file is refused with this (a researcher wants to know); one
    made by code or taken from a file's name is made safe by :func:`safe_name` instead.
    A control character is refused too: names are printed to the terminal.
    """
    if not isinstance(name, str):
        return f"must be text, not {type(name).__name__}"
    if not name.strip():
        return "is empty"
    if name in (".", ".."):
        return "names a directory (. or ..)"
    bad = bad_char(name)
    if bad is not None:
        return f"holds {bad!r}"
    size = len(name.encode())
    return f"is {size} bytes long" if size > limit else None


def bad_char(text: str) -> str | None:
    """The first character of ``text`` that no name may hold: a separator (``/``, ``\\``)
    or one that is not printable (a control character, NUL, an escape, a bidi override)."""
    return next((c for c in text if c in "/\\" or not c.isprintable()), None)


def printable(text: str, mark: str = "?") -> str:
    """``text`` with ``mark`` for every character that is not printable (a control
    character, an escape, a bidi override, a line separator): what :func:`bad_char` finds,
    but kept as a mark, for text that reaches a terminal or a status cell."""
    return "".join(c if c.isprintable() else mark for c in text)


def safe_name(text: str) -> str:
    """``text`` as a name :func:`name_problem` accepts, for names made by code.

    Separators and unprintable characters become ``_``; a name over
    :data:`MAX_NAME_BYTES` is cut and ends in a digest of the whole, so two long names
    stay apart. A name that passes is returned as it is.
    """
    out = "".join("_" if bad_char(c) else c for c in text)
    out = "_" * len(out) if out in ("", ".", "..") or not out.strip() else out
    if len(out.encode()) <= MAX_NAME_BYTES:
        return out or "_"
    digest = hashlib.sha256(out.encode()).hexdigest()[:12]
    return out.encode()[: MAX_NAME_BYTES - 13].decode(errors="ignore") + "-" + digest
