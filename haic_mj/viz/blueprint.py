"""The viewer's layout (Rerun blueprint): the arena in 3D beside time-series tabs.

Left: a 3D view looking down on every run (robots labelled variant · run · seed,
trajectories and what was drawn of the disturbances up to the time cursor, a push's
arrow only while it acts), its camera fitting the starts, goals and trajectories.
Right: one tab per run (at most :data:`MAX_RUN_TABS`, ordered run-major so that the
variants of one seed sit side by side): a 3D view of that run alone above its own event
log and its disturbances' "active" series, beside its panels (:mod:`haic_mj.viz.layout`)
in rows of at most :data:`ROW` — the loop's, the controller's and the plant's panels each
start a row — then a sweep tab (J, t_conv, c_N against φ or the run index) and the
scenario text. The tab open at first is the run whose variant has the most panels
(:meth:`Layout.tabs`). The side panels and the time panel's stream tree start collapsed,
so the plots get the room.
"""

from __future__ import annotations

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from haic_mj.viz.layout import PHI, SIM_TIME, SWEEP_METRICS, Layout, PlotPanel, RunRef

#: Tabs of time-series panels, at most (one per variant × run): beyond a dozen the
#: viewer's blueprint tree becomes unreadable; every subtree is still logged.
MAX_RUN_TABS = 12
#: Panels per row of a run tab, at most.
ROW = 3


def _rows(panels: tuple[PlotPanel, ...]) -> list[list[PlotPanel]]:
    """Panels in rows: each source starts a row; rows hold at most :data:`ROW` panels."""
    rows: list[list[PlotPanel]] = []
    for i, p in enumerate(panels):
        if i == 0 or p.source != panels[i - 1].source or len(rows[-1]) == ROW:
            rows.append([])
        rows[-1].append(p)
    return rows


def _axis(start: dict, end: dict) -> rrb.TimeAxis:
    """A time axis that shows ``start`` to ``end`` (``TimeRangeBoundary.absolute``'s keys)."""
    bound = rr.TimeRangeBoundary.absolute
    return rrb.TimeAxis(view_range=rr.TimeRange(start=bound(**start), end=bound(**end)))


def _run_tab(
    layout: Layout, ref: RunRef, whole: rrb.TimeAxis, track: np.ndarray | None
) -> rrb.Horizontal:
    rows = [
        rrb.Horizontal(
            *[
                rrb.TimeSeriesView(
                    name=p.title, origin=f"/{ref.path}/plots/{p.group}", axis_x=whole
                )
                for p in row
            ]
        )
        for row in _rows(layout.plots[ref.vi].panels)
    ]
    side: list[rrb.View] = [
        _spatial(layout, ref.label, [f"/{ref.path}/**"], [] if track is None else [track], [ref]),
        rrb.TextLogView(name=f"events · {ref.label}", origin=f"/{ref.path}/events"),
    ]
    if layout.scenario.variants[ref.vi].disturbances:
        name, origin = "disturbances acting (1)", f"/{ref.path}/disturbances/active"
        side.append(rrb.TimeSeriesView(name=name, origin=origin, axis_x=whole))
    return rrb.Horizontal(
        rrb.Vertical(*side, row_shares=[3, 2, 1][: len(side)]),
        rrb.Vertical(*rows),
        column_shares=[1, 2],
        name=ref.label,
    )


def _sweep_tab(layout: Layout) -> rrb.Horizontal:
    timeline, index = layout.sweep_index()
    unit = " (timeline 'phi', 0.01°)" if timeline == PHI else " (timeline 'run')"
    span = _axis({"seq": int(index.min())}, {"seq": int(index.max())})
    return rrb.Horizontal(
        *[
            rrb.TimeSeriesView(
                name=f"{m} against {'φ' if timeline == PHI else 'run'}{unit}",
                origin="/sweep",
                contents=[f"+ /sweep/{s}/{m}" for s in layout.slugs],
                axis_x=span,
            )
            for m in SWEEP_METRICS
        ],
        name="sweep — Fig. 4-2, 4-3",
    )


def _spatial(
    layout: Layout, name: str, runs: list[str], tracks: list[np.ndarray], refs: list[RunRef]
) -> rrb.Spatial3DView:
    """A 3D view of the world and ``runs`` (entity queries) that fits the starts, goals
    and ``tracks``; what is logged over time shows up to the cursor, a push's arrow only
    in the period it acts in (a per-entity time range)."""
    cx, cy, h = layout.frame(tracks)
    cursor = rrb.TimeRangeBoundary.cursor_relative
    dt = layout.scenario.model.dt
    arrow = rrb.VisibleTimeRanges(
        [rrb.VisibleTimeRange(SIM_TIME, start=cursor(seconds=-0.99 * dt), end=cursor())]
    )
    return rrb.Spatial3DView(
        name=name,
        origin="/",
        contents=["+ /world/**", *[f"+ {r}" for r in runs]],
        time_ranges=rrb.VisibleTimeRange(
            SIM_TIME, start=rrb.TimeRangeBoundary.infinite(), end=cursor()
        ),
        overrides={f"/{ref.path}/disturbances/arrow": arrow for ref in refs},
        eye_controls=rrb.EyeControls3D(
            position=(cx, cy - 0.6 * h, 2.8 * h), look_target=(cx, cy, 0.0), eye_up=(0.0, 0.0, 1.0)
        ),
        line_grid=rrb.LineGrid3D(visible=True, spacing=0.25),
    )


def make_blueprint(
    layout: Layout, t_end: float | None = None, tracks: dict[str, np.ndarray] | None = None
) -> rrb.Blueprint:
    """The viewer layout of a recording (module docstring).

    Args:
        layout: the recording's layout.
        t_end: the longest run (s), the time axes' extent; default the longest a run can
            last (every goal attempt to its timeout).
        tracks: each run's path (entity path -> ``(N, 2)`` x, y) for the cameras to fit;
            default none (a live stream: the starts and goals).
    """
    tracks = tracks or {}
    # Every time axis shows the whole run (Rerun's default is a window around the cursor).
    if t_end is None:
        t_end = max(layout.n_attempts * v.stop.timeout for v in layout.scenario.variants)
    whole = _axis({"seconds": 0.0}, {"seconds": float(t_end)})
    refs, active = layout.tabs(MAX_RUN_TABS)
    tabs: list[rrb.Container | rrb.View] = [
        _run_tab(layout, ref, whole, tracks.get(ref.path)) for ref in refs
    ]
    if layout.n_runs > 1:
        tabs.append(_sweep_tab(layout))
    tabs.append(rrb.TextDocumentView(name="scenario", origin="/scenario"))
    return rrb.Blueprint(
        rrb.Horizontal(
            _spatial(layout, "arena: every run", ["/runs/**"], list(tracks.values()), layout.refs),
            rrb.Tabs(*tabs, active_tab=active),
            column_shares=[2, 3],
        ),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(timeline=SIM_TIME, state="collapsed"),
    )
