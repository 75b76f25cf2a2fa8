"""The Rerun stream and what every recording logs once, saved or live.

A stream of its own (never Rerun's global one), the static scene (arena, goals, starts,
the scenario text), each run's static parts (the robot's body, its goal frame's axes,
the legend names of its panels), the event-log writer both recordings share, and the
drawing of the marks the disturbances declare (:func:`send_marks`), which knows kinds of
marks, never a disturbance.
"""

from __future__ import annotations

import math
import uuid
from collections.abc import Sequence
from typing import Any, cast

import numpy as np
import rerun as rr
import yaml

from haic_mj.disturbances.base import Disturbance, Mark, Track
from haic_mj.frames import to_global_frame, xyzw, yaw_quat
from haic_mj.signals import Tint
from haic_mj.viz.events import Event, active, change_events
from haic_mj.viz.geometry import Z_LINE, Shape, shapes
from haic_mj.viz.layout import SIM_TIME, STEP, SWEEP_METRICS, Layout, RunRef

APP_ID = "haic_mj"
_GOAL_COLOUR = (40, 110, 255)
#: Disturbances: red forces and jumps, magenta observed-pose markers, translucent floors.
_MARK_COLOUR = (230, 30, 30)
_TRACE_COLOUR = (220, 0, 220)
_FLOOR_COLOUR = (60, 160, 255, 70)
#: A tinted path (slip) runs from yellow at TINT_FROM of its full value to red at full.
_TINT_LOW = np.array([250, 210, 0])
TINT_FROM = 0.1
#: Length (m) of a push arrow per newton: 25 N is 0.5 m.
ARROW_M_PER_N = 0.02
#: Dashes of a kidnap's jump (the SDK draws no dashed lines).
DASHES = 12


def new_stream() -> rr.RecordingStream:
    """A recording stream of its own, without wall-clock timelines.

    ``log_time``/``log_tick`` are switched off: every row is placed on ``sim_time`` and
    ``step``, so a recording does not depend on how fast the machine was.
    """
    rec = rr.RecordingStream(APP_ID, recording_id=uuid.uuid4())
    rec.set_log_time_enabled(False)
    rec.set_log_tick_enabled(False)
    return rec


def time_columns(k: np.ndarray, dt: float) -> list[rr.TimeColumn]:
    """The ``sim_time`` and ``step`` columns of the samples at periods ``k``."""
    return [rr.TimeColumn(SIM_TIME, duration=k * dt), rr.TimeColumn(STEP, sequence=k)]


def scalar_rows(values: np.ndarray) -> Any:
    """``Scalars`` columns with one row per entry of ``values``' first axis."""
    return rr.Scalars.columns(scalars=values.reshape(-1)).partition(
        np.full(len(values), values.shape[1])
    )


def archetype(s: Shape) -> rr.AsComponents:
    """The Rerun archetype that draws one :class:`Shape`.

    The sizes a shape's kind uses are set (:func:`~haic_mj.viz.geometry.shape`); the casts
    say so to the type checker.
    """
    quat = rr.Quaternion(xyzw=s.quat)
    solid = rr.components.FillMode.Solid
    common: dict[str, Any] = {"quaternions": [quat], "colors": [s.colour], "fill_mode": solid}
    half = cast(np.ndarray, s.half_sizes)
    length, radius = cast(float, s.length), cast(float, s.radius)
    if s.kind == "box":
        return rr.Boxes3D(half_sizes=[half], centers=[s.centre], **common)
    if s.kind == "ellipsoid":
        return rr.Ellipsoids3D(half_sizes=[half], centers=[s.centre], **common)
    if s.kind == "cylinder":
        return rr.Cylinders3D(lengths=[length], radii=[radius], centers=[s.centre], **common)
    if s.kind == "capsule":
        return rr.Capsules3D(lengths=[length], radii=[radius], translations=[s.centre], **common)
    return rr.Mesh3D(
        vertex_positions=cast(np.ndarray, s.vertices),
        triangle_indices=s.faces,
        albedo_factor=s.colour,
    )


def _arrow(origin: list, vector: list, colour: Any, label: str, show: bool) -> rr.Arrows3D:
    """One labelled arrow (a goal, a robot's heading)."""
    return rr.Arrows3D(
        origins=[origin],
        vectors=[vector],
        colors=[colour],
        radii=[0.008],
        labels=[label],
        show_labels=show,
    )


def log_scene(rec: rr.RecordingStream, layout: Layout) -> None:
    """Log what never moves, once: the recording's name (the scenario's), arena, goals,
    starts, and the scenario as text."""
    sc = layout.scenario
    rec.send_recording_name(sc.name)
    rec.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    arena = shapes(layout.world_geoms, "world")
    for s in arena:
        rec.log(f"world/arena/{s.name}", archetype(s), static=True)
    if not layout.world_geoms:
        h = layout.half_extent()
        square = [[-h, -h], [h, -h], [h, h], [-h, h], [-h, -h]]
        rec.log(
            "world/arena",
            rr.LineStrips3D([[[x, y, Z_LINE] for x, y in square]], colors=[(230, 230, 60)],
                            radii=[-1.5]),
            static=True,
        )  # fmt: skip
    for i, (x, y, th) in enumerate(sc.model.goals, start=1):
        arrow = [0.15 * math.cos(th), 0.15 * math.sin(th), 0.0]
        goal = _arrow([x, y, 2 * Z_LINE], arrow, _GOAL_COLOUR, f"z{i}", show=True)
        rec.log(f"world/goals/{i}", goal, static=True)
    starts = np.unique(sc.start_poses()[:, :2], axis=0)
    points = np.c_[starts, np.full(len(starts), Z_LINE)]
    rec.log("world/starts", rr.Points3D(points, colors=[(160, 160, 160)], radii=[-2.0]),
            static=True)  # fmt: skip
    variants = "\n".join(
        f"* `{s}`: {v.name}" for s, v in zip(layout.slugs, sc.variants, strict=True)
    )
    doc = (
        f"# {sc.name}\n\n{sc.model.description}\n\n## Variants\n\n{variants}\n\n"
        f"## Scenario as resolved\n\n```yaml\n{yaml.safe_dump(sc.resolved(), sort_keys=False)}```\n"
    )
    rec.log("scenario", rr.TextDocument(doc, media_type=rr.MediaType.MARKDOWN), static=True)


def log_run_static(
    rec: rr.RecordingStream, layout: Layout, ref: RunRef, entries: Sequence[Disturbance] = ()
) -> None:
    """Log one run's unchanging parts: the robot's body and its label, goal axes, the
    series' names and colours, one "active" series per disturbance entry."""
    base = ref.path
    body = shapes(layout.geoms[ref.vi], "robot")
    for s in body:
        rec.log(f"{base}/robot/{s.name}", archetype(s), static=True)
    if not body:  # the ideal unicycle is a point: a box with a heading arrow
        rec.log(
            f"{base}/robot/body",
            rr.Boxes3D(half_sizes=[[0.08, 0.06, 0.02]], centers=[[0, 0, 0.02]],
                       colors=[ref.colour], fill_mode=rr.components.FillMode.Solid),
            static=True,
        )  # fmt: skip
    z = 0.16 if body else 0.045  # above a described robot's markers
    heading = _arrow([0, 0, z], [0.16, 0, 0], ref.colour, ref.label, show=True)
    rec.log(f"{base}/robot/heading", heading, static=True)
    rec.log(
        f"{base}/trajectory",
        rr.LineStrips3D.from_fields(colors=[ref.colour], radii=[-1.5]),
        static=True,
    )
    rec.log(f"{base}/goal", rr.TransformAxes3D(0.12), static=True)
    for p in layout.plots[ref.vi].panels:
        lines = rr.SeriesLines(names=p.legend, colors=layout.panel_colours(p))
        rec.log(f"{base}/plots/{p.group}", lines, static=True)
    if entries:
        names = [f"{j + 1}: {type(d).__name__.lower()} (1 = acting)" for j, d in enumerate(entries)]
        rec.log(f"{base}/disturbances/active", rr.SeriesLines(names=names), static=True)


def send_events(rec: rr.RecordingStream, path: str, events: list[Event], dt: float) -> None:
    """Send ``(k, level, text)`` events to the text log at ``path`` in one call."""
    if not events:
        return
    events = sorted(events, key=lambda e: e[0])
    ks = np.array([e[0] for e in events], dtype=np.int64)
    rec.send_columns(
        path,
        indexes=time_columns(ks, dt),
        columns=rr.TextLog.columns(text=[e[2] for e in events], level=[e[1] for e in events]),
    )


def log_sweep_names(rec: rr.RecordingStream, layout: Layout, vi: int) -> None:
    """The legend names of variant ``vi``'s sweep entities (one per goal attempt)."""
    for m in SWEEP_METRICS:
        names = layout.sweep_labels(m, vi)
        rec.log(f"sweep/{layout.slugs[vi]}/{m}", rr.SeriesLines(names=names), static=True)


def send_sweep(rec: rr.RecordingStream, layout: Layout, vi: int, rows: dict[int, list]) -> None:
    """J, t_conv and c_N of variant ``vi``'s runs (run -> its runs.csv rows), one row per run
    on the sweep timeline, one value per goal attempt."""
    timeline, index = layout.sweep_index()
    runs = np.fromiter(rows, dtype=np.int64)
    for m in SWEEP_METRICS:
        values = np.stack([layout.attempt_values(r, m) for r in rows.values()])
        rec.send_columns(
            f"sweep/{layout.slugs[vi]}/{m}",
            indexes=[rr.TimeColumn(timeline, sequence=index[runs])],
            columns=scalar_rows(values),
        )


def send_samples(
    rec: rr.RecordingStream,
    layout: Layout,
    ref: RunRef,
    k: np.ndarray,
    d: dict[str, np.ndarray],
    before: dict[str, np.ndarray] | None = None,
    marks: Sequence[Sequence[Mark]] = (),
) -> list[Event]:
    """Send samples ``k`` of one run in columns: the robot, the segment driven into each
    sample, the goal where it changes and every panel; return the declared signals' changes.

    Args:
        rec: the stream.
        layout: the recording's layout.
        ref: the run.
        k: the samples' periods.
        d: the run's series at ``k`` (samples on the first axis).
        before: the sample before ``k[0]`` (the live stream's previous period), or None
            from the run's start; segments, goal changes and signal changes start there.
        marks: the run's disturbance marks: no segment is driven into a jump's period
            (the jump is drawn dashed instead).
    """
    dt, plots = layout.scenario.model.dt, layout.plots[ref.vi]
    pose, at = d["pose"], time_columns(k, dt)
    flat = np.c_[pose[:, :2], np.zeros(len(k))]
    # quaternions in Rerun's order (x, y, z, w) of rotations by θ about z
    robot = rr.Transform3D.columns(translation=flat, quaternion=xyzw(yaw_quat(pose[:, 2])))
    rec.send_columns(f"{ref.path}/robot", indexes=at, columns=robot)
    for p in plots.panels:
        values = scalar_rows(p.values(d, len(k)))
        rec.send_columns(f"{ref.path}/plots/{p.group}", indexes=at, columns=values)
    if before is not None:
        k = np.r_[k[0] - 1, k]
        d = {key: np.r_[before[key][None], v] for key, v in d.items()}
    if len(k) > 1:
        lifted = np.c_[d["pose"][:, :2], np.full(len(k), Z_LINE)]
        jumps = [m.k0 for ms in marks for m in ms if m.kind == "jump"]
        keep = ~np.isin(k[1:], jumps)
        segments = np.stack([lifted[:-1], lifted[1:]], axis=1)[keep]
        send_columns(rec, f"{ref.path}/trajectory", k[1:][keep], dt,
                     rr.LineStrips3D.columns(strips=segments))  # fmt: skip
        if plots.tint is not None:
            send_tint(rec, ref, plots.tint, k[1:][keep], segments, d, dt, keep)
    goal = d["goal"]
    change = np.r_[before is None, np.any(goal[1:] != goal[:-1], axis=1)]
    if change.any():
        rec.send_columns(
            f"{ref.path}/goal",
            indexes=time_columns(k[change], dt),
            columns=rr.Transform3D.columns(
                translation=np.c_[goal[change, :2], np.zeros(int(change.sum()))],
                quaternion=xyzw(yaw_quat(goal[change, 2])),
            ),
        )
    return change_events(k, d, plots.events, plots.event_group)


def send_tint(
    rec: rr.RecordingStream,
    ref: RunRef,
    tint: Tint,
    k: np.ndarray,
    segments: np.ndarray,
    d: dict[str, np.ndarray],
    dt: float,
    keep: np.ndarray,
) -> None:
    """Paint the driven segments where the plant's tint (wheel slip) shows, under the path.

    A segment takes the value of the sample it drives into (the diagnostics of period
    ``k`` describe the physics steps that led to it), yellow at :data:`TINT_FROM` of
    ``tint.full`` to red at ``full``; below that nothing is drawn, so the run's own colour
    stays readable where the wheels grip.
    """
    keys = [f"plant.{name}" for name in tint.signals if f"plant.{name}" in d]
    if not keys:
        return
    value = np.max([np.abs(d[key][1:]) for key in keys], axis=0)[keep]
    strength = np.clip(value / tint.full, 0.0, 1.0)
    shown = strength >= TINT_FROM
    if not shown.any():
        return
    s = strength[shown, None]
    colours = np.rint((1 - s) * _TINT_LOW + s * np.array(_MARK_COLOUR)).astype(np.uint8)
    lowered = segments[shown].copy()
    lowered[..., 2] = 0.5 * Z_LINE
    cols = rr.LineStrips3D.columns(strips=lowered, colors=colours, radii=[-4.0] * len(lowered))
    send_columns(rec, f"{ref.path}/slip", k[shown], dt, cols)


def track_of(k: np.ndarray, d: dict[str, np.ndarray]) -> Track:
    """A run's :class:`Track` from its samples ``k`` and series ``d`` (``pose``, ``goal``,
    ``obs_goal_frame``)."""
    return Track(k, d["pose"], to_global_frame(d["obs_goal_frame"], d["goal"]))


def send_marks(
    rec: rr.RecordingStream,
    ref: RunRef,
    marks: list[list[Mark]],
    track: Track,
    dt: float,
    since: int = 0,
) -> None:
    """Draw one run's disturbance marks (one list per entry) and their "active" series.

    Under ``<run>/disturbances``: ``arrow`` a force at the robot per sample while it acts,
    ``jump`` a dashed segment with its ends, ``disc`` / ``floor`` translucent floor,
    ``observed`` markers on the observed pose; badges are labels on the robot
    (``<run>/robot/badges/<i>``); ``active`` is 1 while an entry acts, per sample.
    Only samples and marks from period ``since`` on are sent (the live stream's
    period; its earlier ones were sent before).
    """
    base, ks = f"{ref.path}/disturbances", track.k
    new = ks >= since
    send_columns(rec, f"{base}/active", ks[new], dt, scalar_rows(active(marks, ks[new])))
    flat = [m for ms in marks for m in ms]
    for n, m in enumerate(flat):
        span = new & (ks >= m.k0) & (ks < (m.k1 if m.k1 is not None else np.inf))
        if m.kind == "arrow" and span.any():
            rows = int(span.sum())
            origins = np.c_[track.pose[span, :2], np.full(rows, 0.12)]
            vector = np.tile([*np.multiply(m.vector, ARROW_M_PER_N), 0.0], (rows, 1))
            cols = rr.Arrows3D.columns(origins=origins, vectors=vector, labels=[m.label] * rows,
                                       colors=[_MARK_COLOUR] * rows, radii=[0.012] * rows,
                                       show_labels=[True] * rows)  # fmt: skip
            send_columns(rec, f"{base}/arrow", ks[span], dt, cols)
        elif m.kind == "trace" and span.any():
            obs = np.c_[track.obs[span, :2], np.full(int(span.sum()), 2 * Z_LINE)]
            cols = rr.Points3D.columns(positions=obs, colors=[_TRACE_COLOUR] * len(obs))
            send_columns(rec, f"{base}/observed", ks[span], dt, cols)
        elif m.kind not in ("arrow", "trace") and m.k0 >= since:
            _send_once(rec, ref, n, m, m.k0, dt)


def _send_once(rec: rr.RecordingStream, ref: RunRef, n: int, m: Mark, k: int, dt: float):
    """A mark drawn once, at its first period ``k``: a jump, a floor region or a badge."""
    base = f"{ref.path}/disturbances"
    rec.set_time(SIM_TIME, duration=k * dt)
    rec.set_time(STEP, sequence=k)
    if m.kind == "jump":
        (ax, ay), (bx, by) = m.points
        s = np.linspace(0.0, 1.0, 2 * DASHES)[:, None]
        ends = np.c_[ax + s * (bx - ax), ay + s * (by - ay), np.full(len(s), 3 * Z_LINE)]
        dashes = rr.LineStrips3D(ends.reshape(DASHES, 2, 3), colors=[_MARK_COLOUR], radii=[-2.0])
        rec.log(f"{base}/jump/{n}", dashes)
        rec.log(f"{base}/jump/{n}/ends", rr.Points3D([ends[0], ends[-1]], labels=["", m.label],
                colors=[_MARK_COLOUR], radii=[-6.0], show_labels=True))  # fmt: skip
    elif m.kind in ("disc", "floor"):
        (cx, cy), r = m.points[0] if m.points else (0.0, 0.0), m.radius or 10.0
        disc = rr.Cylinders3D(lengths=[0.002], radii=[r], centers=[[cx, cy, 0.001]],
                              colors=[_FLOOR_COLOUR])  # fmt: skip
        rec.log(f"{base}/floor/{n}", disc)
        edge = rr.Points3D([[cx, cy - 0.9 * min(r, 1.0), 0.01]], labels=[m.label],
                           colors=[_FLOOR_COLOUR[:3]], radii=[-2.0], show_labels=True)  # fmt: skip
        rec.log(f"{base}/floor/{n}/label", edge)  # at its rim: robots cover the centre
    else:  # a badge, and any kind this viewer does not know: a label on the robot
        badge = rr.Points3D([[0.0, 0.0, 0.3 + 0.06 * n]], labels=[m.label], colors=[_MARK_COLOUR],
                            radii=[-3.0], show_labels=True)  # fmt: skip
        rec.log(f"{ref.path}/robot/badges/{n}", badge)
    rec.reset_time()


def send_columns(rec: rr.RecordingStream, path: str, k: np.ndarray, dt: float, columns) -> None:
    """``send_columns`` at periods ``k`` on both timelines (nothing when ``k`` is empty)."""
    if len(k):
        rec.send_columns(path, indexes=time_columns(k, dt), columns=columns)
