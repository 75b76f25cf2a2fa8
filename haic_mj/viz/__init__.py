"""Viewers of haic-mj runs: Rerun recordings, saved (``.rrd``) or streamed live.

Modules, by concern, and what each imports from haic-mj and beyond numpy:

* this package: ``--rerun-runs`` parsing, entity-path slugs, defaults, the checks of
  ``haic-mj view``'s arguments and where it opens (the first event); nothing;
* ``geometry``: a plant's scene geoms as plain shapes; ``registry``, ``frames``;
* ``layout``: each run's panels and series from declared signals, which runs get a
  subtree, the sweep timeline; ``registry``, ``controllers.base``, ``signals``,
  ``scenario``, ``geometry``;
* ``events``: the event log's texts (attempts, declared signal changes, disturbances);
  ``layout``;
* ``scene``: the stream, the static scene and each run's static parts; **rerun**;
* ``blueprint``: the viewer's views and tabs; **rerun**;
* ``saved``: the ``.rrd`` of finished results (``send_columns``), replaying unrecorded
  runs with ``runner.loop.replay``; **rerun**, ``runner``;
* ``viewer``: a local ``rerun`` viewer process, started and probed; **rerun**;
* ``live``: :class:`~haic_mj.viz.live.LiveObserver`, ``open_live``;
  **rerun**, ``viewer``;
* ``screenshot``: a PNG of a recording from a headless viewer; **rerun**, ``viewer``.

``geometry``, ``layout`` and ``events`` never import ``rerun``; the Rerun modules import
them, never the other way round. This package itself imports neither ``rerun`` nor
anything heavy, so the command line can check ``--rerun-runs`` before a single run starts
and importing :mod:`haic_mj` never pulls in the Rerun SDK: only a user who asks for a
recording imports it (``haic-mj run --rerun ...``).

Entity layout of a recording (``<v>`` is the variant name as a path part, :func:`slug`;
``<r>`` the run index as in runs.csv, i.e. start × repeat):

========================================= ============================================
entity                                    content
========================================= ============================================
``scenario``                              static text: description, variants, YAML
``world/arena``, ``world/arena/<geom>``   static: arena border (or the scene's geoms)
``world/goals/<i>``                       static: goal ``z_i`` as an arrow (1-based,
                                          as the ``goal`` column of runs.csv)
``world/starts``                          static: every start position
``runs/<v>/<r>/robot``                    Transform3D per period: x, y, yaw θ
``runs/<v>/<r>/robot/...``                static: the plant's geoms, or a box and an
                                          arrow; its label; disturbance badges
``runs/<v>/<r>/trajectory``               LineStrips3D: the segment driven in each
                                          period (the 3D view shows them all up to
                                          the time cursor)
``runs/<v>/<r>/goal``                     Transform3D of the current goal, and its
                                          frame's axes
``runs/<v>/<r>/events``                   TextLog: goal changes, convergence, attempt
                                          ends, declared signal changes (HAIC's σ
                                          switch), disturbances
``runs/<v>/<r>/plots/<group>``            one Scalars entity per panel, SeriesLines
                                          names per series (:mod:`.layout`)
``runs/<v>/<r>/disturbances/...``         what each disturbance's ``marks`` declare
                                          (arrow, jump, floor, observed) and ``active``
``sweep/<v>/{J,t_conv,c_N}``              one row per run on the ``phi`` timeline
                                          (arc starts: φ in 0.01°), else ``run``
========================================= ============================================

Time series live on the ``sim_time`` timeline (a duration, seconds of simulated time since
the run's start) and on ``step`` (the control period k).
"""

from __future__ import annotations

import csv
import ipaddress
import math
import re
from pathlib import Path

import numpy as np

#: Where ``--rerun connect`` streams unless ``--rerun-url`` says otherwise: the address a
#: Rerun viewer listens on by default (``rerun``, ``rr.spawn()``).
DEFAULT_URL = "rerun+http://127.0.0.1:9876/proxy"
#: ``--rerun-runs`` default: every run gets its own subtree up to this many runs ...
ALL_RUNS_UP_TO = 20
#: ... and beyond it only the first this many do (a 1801-start sweep stays small).
FIRST_RUNS = 10


class LiveError(ConnectionError):
    """No live stream: ``str(err)`` is the one-line message, saying what to do instead.

    ``stuck`` is true when a Rerun call is still blocked in a thread of this process: the
    caller should end the process (``os._exit``) rather than wait for it at exit.
    """

    def __init__(self, message: str, stuck: bool = False):
        super().__init__(message)
        self.stuck = stuck


class RunSpecError(ValueError):
    """A ``--rerun-runs`` value that cannot be used; ``str(err)`` is the one-line message."""


def parse_run_spec(spec: str | None, n_runs: int) -> tuple[np.ndarray, str | None]:
    """The run indices (within each variant) that get their own entity subtree.

    Args:
        spec: ``"all"``, or comma-separated indices and inclusive ranges such as
            ``"0,5,10-20"``; ``None`` for the default (every run when there are at most
            :data:`ALL_RUNS_UP_TO`, else the first :data:`FIRST_RUNS`).
        n_runs: runs per variant of the scenario (starts × repeats).

    Returns:
        The sorted, unique indices, and a note for the user when the default left runs
        out (``None`` otherwise), so that a truncated recording is never a surprise.

    Raises:
        RunSpecError: for malformed items, reversed ranges or indices ≥ ``n_runs``.
    """
    if spec is None:
        if n_runs <= ALL_RUNS_UP_TO:
            return np.arange(n_runs), None
        note = (
            f"rerun: logging runs 0-{FIRST_RUNS - 1} of {n_runs} per variant "
            f"(choose others with --rerun-runs, e.g. --rerun-runs all or 0,100-110)"
        )
        return np.arange(FIRST_RUNS), note
    text = spec.strip().lower()
    if text == "all":
        return np.arange(n_runs), None
    picked: set[int] = set()
    for item in text.split(","):
        item = item.strip()
        m = re.fullmatch(r"(\d+)(?:-(\d+))?", item)
        if m is None:
            raise RunSpecError(
                f"--rerun-runs {spec!r}: {item!r} is not a run index or range; "
                f"expected 'all' or e.g. 0,5,10-20"
            )
        lo = int(m.group(1))
        hi = int(m.group(2)) if m.group(2) is not None else lo
        if hi < lo:
            raise RunSpecError(f"--rerun-runs {spec!r}: range {item!r} runs backwards")
        if hi >= n_runs:
            raise RunSpecError(
                f"--rerun-runs {spec!r}: run {hi} does not exist; "
                f"this scenario has runs 0-{n_runs - 1} per variant"
            )
        picked.update(range(lo, hi + 1))
    return np.array(sorted(picked), dtype=np.int64), None


def slug(name: str) -> str:
    """An entity-path part for a variant name: ``"haic eps=0.001"`` → ``"haic_eps_0.001"``.

    Rerun entity paths use ``/`` as separator and treat spaces and ``=`` specially in
    queries, so only letters, digits, ``.``, ``-`` and ``_`` are kept.
    """
    out = re.sub(r"[^A-Za-z0-9.\-]+", "_", name).strip("_")
    return out or "variant"


# ------------------------------------------------------------------ haic-mj view, before a viewer

#: The first bytes of a Rerun recording (``RRF`` and a format version digit).
RRD_MAGIC = b"RRF"
#: The largest events.csv ``haic-mj view`` reads to find where to open (bytes).
EVENTS_MAX_BYTES = 64 * 2**20


def first_event_time(d: Path) -> float | None:
    """The sim_time of the first disturbance in ``d``'s events.csv, where ``haic-mj view``
    opens; None (the viewer's own start) when there is none or the file does not read."""
    path = d / "events.csv"
    try:
        if not path.is_file() or path.stat().st_size > EVENTS_MAX_BYTES:
            return None
        with open(path, newline="") as f:
            times = [float(row["t"]) for row in csv.DictReader(f)]
    except (OSError, ValueError, KeyError, TypeError, csv.Error):
        return None
    return min((t for t in times if math.isfinite(t) and t >= 0), default=None)


def view_problem(d: Path, time: float | None, screenshot: Path | None, bind: str) -> str | None:
    """What is wrong with ``haic-mj view``'s arguments (one line), before a viewer starts."""
    rrd = d / "recording.rrd"
    make = f"make one with haic-mj run SCENARIO --out {d} --rerun save"
    if not d.is_dir():
        return f"{d}: {'not a directory' if d.exists() else 'no such directory'}; {make}"
    if not rrd.is_file():
        return f"{d}: no recording (recording.rrd); {make}"
    try:
        with open(rrd, "rb") as f:
            head = f.read(len(RRD_MAGIC) + 1)
    except OSError as err:
        return f"{rrd}: cannot read it ({err.strerror})"
    if not (head.startswith(RRD_MAGIC) and head[-1:].isdigit()):
        return f"{rrd}: not a Rerun recording (it does not start with RRF); {make}"
    if time is not None:
        if not math.isfinite(time) or time < 0:
            return f"--time: must be a finite sim_time >= 0 (seconds), got {time}"
    if screenshot is not None:
        png = screenshot
        if png.suffix.lower() != ".png":
            return f"--screenshot: {png}: the picture's name must end in .png"
        if png.is_dir():
            return f"--screenshot: {png}: is a directory; give a file name ending in .png"
        if not png.parent.is_dir():
            return f"--screenshot: {png.parent}: no such directory"
    try:
        ipaddress.ip_address(bind)
    except ValueError:
        return f"--bind: must be an IP address (127.0.0.1, 0.0.0.0, ::), got {bind!r}"
    return None
