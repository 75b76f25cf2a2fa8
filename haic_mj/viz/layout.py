"""What a recording shows, built only from the components' declarations; no Rerun here.

Each run gets a tab of time-series panels. A panel is a plot *group*: every component of
a declared signal goes to the group its :class:`~haic_mj.signals.SignalSpec` names
(``SignalSpec.panels``), under the label it declares (``SignalSpec.series_labels``).
The panels of a run come from, in this order:

1. the loop's own series, :data:`LOOP_SIGNALS` (``pose``, ``input``, ``cost``, ``obs``);
2. the controller class: its ``signal_specs``, its ``plot_overlays`` (loop series drawn in
   its panels, e.g. the observation beside the beliefs), the titles of its ``panels``, and
   its ``reference_lines(params)`` for the variant's params (constants such as HAIC's ε
   beside n); :class:`~haic_mj.controllers.base.Controller` gives each a default, and
   no controller is built;
3. the plant class: its ``diagnostic_specs`` and the titles of its ``panels``.

Signals declared with ``record=False`` are not plotted (the loop records them itself).
A loop series that a controller overlays in full (every component placed) loses its
default panel: AIC's observation is drawn axis by axis beside the beliefs, so there is
no separate ``obs`` panel; an overlay of some components (HAIC's θ beside μ_r) keeps it.
Within a source, declared panels come first in declared order, then undeclared groups in
the order their signals appear; a group that an earlier source already has is shared.
Every legend name carries its declared unit (``v (m/s)``), each quantity (label) has one
colour in every panel, and a group of mostly dimensionless series gives its dimensional
ones a panel per unit, so no axis holds a slip ratio beside a speed.

A controller may also list, in a class attribute ``event_signals``, the names of scalar
signals whose every change is an event of the run's text log (HAIC: the two precisions
of its switch, (3-36)); see :mod:`haic_mj.viz.events`.

This module also places the scenario's runs (:class:`Layout`): which runs get an entity
subtree, their paths and colours, the sweep timeline. It imports neither ``rerun`` nor
a simulator beyond what the registry imports to read a class's declarations.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from haic_mj import registry
from haic_mj.controllers.base import Controller
from haic_mj.metrics import attempt_index
from haic_mj.plants.base import Plant
from haic_mj.registry import controller_class
from haic_mj.scenario import ArcStarts, Scenario
from haic_mj.signals import Panel, ReferenceLine, SignalSpec, Tint
from haic_mj.viz import slug
from haic_mj.viz.geometry import reach, scene_geoms

#: Time series timelines: seconds of simulated time since the run's start, and period k.
SIM_TIME = "sim_time"
STEP = "step"
#: The sweep timeline for arc starts: φ of the start in hundredths of a degree (Rerun's
#: sequence timelines are integers; 0.01° keeps the thesis' 0.1° grid exact).
PHI = "phi"
PHI_SCALE = 100
#: The sweep timeline when starts are not an arc: the run index.
RUN = "run"
#: The runs.csv columns the sweep plots against φ or the run index, one value per attempt.
SWEEP_METRICS = ("J", "t_conv", "c_N")

#: What the loop records of every run, whatever the controller and the plant.
LOOP_SIGNALS: tuple[SignalSpec, ...] = (
    SignalSpec("pose_goal_frame", (3,), "m, m, rad", group="pose", labels=("x", "y", "θ"),
               doc="true pose z in the goal frame, (2-3)"),
    SignalSpec("u", (2,), "m/s, rad/s", group="input", labels=("v", "ω"),
               doc="input applied over the next period"),
    SignalSpec("c", (), "", group="cost", labels=("c",), doc="stage cost c(t), (4-3)"),
    SignalSpec("obs_goal_frame", (3,), "m, m, rad", group="obs", labels=("o_x", "o_y", "o_θ"),
               doc="observed pose o in the goal frame"),
)  # fmt: skip
LOOP_PANELS: tuple[Panel, ...] = (
    Panel("pose", "pose z (goal frame) — Fig. 4-4"),
    Panel("input", "input u = (v, ω) — Fig. 4-4"),
    Panel("cost", "stage cost c(t) — (4-3)"),
    Panel("obs", "observed pose o (goal frame)"),
)

#: Per-variant colours (matplotlib's tab10), for robots and trajectories.
PALETTE = np.array(
    [
        (31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
        (140, 86, 75), (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207),
    ],
    dtype=np.uint8,
)  # fmt: skip


#: Colours of the plotted quantities (tab10, then its light half): one per label.
QUANTITY_COLOURS = np.vstack([PALETTE, (PALETTE.astype(int) + 255) // 2]).astype(np.uint8)


def _rgb(row: np.ndarray) -> tuple[int, int, int]:
    """A :data:`PALETTE` row as Python ints."""
    return int(row[0]), int(row[1]), int(row[2])


@dataclass(frozen=True)
class Series:
    """One plotted line: component ``column`` of the record.npz key ``key``."""

    key: str
    column: int
    label: str
    unit: str = ""

    @property
    def legend(self) -> str:
        """Its legend name: the label with its unit, ``v (m/s)``."""
        return f"{self.label} ({self.unit})" if self.unit else self.label


@dataclass(frozen=True)
class PlotPanel:
    """One time-series panel: the entity ``plots/<group>`` and the view that shows it.

    Attributes:
        group: the panel's key and entity name.
        title: the view's title (the declared :class:`Panel` title, else ``group``).
        source: who declared it first: ``loop``, ``controller`` or ``plant``.
        series: its lines, in order.
        lines: constants drawn after the series (:class:`ReferenceLine`).
    """

    group: str
    title: str
    source: str
    series: tuple[Series, ...]
    lines: tuple[ReferenceLine, ...] = ()

    @property
    def names(self) -> list[str]:
        """The series' labels, one per column of :meth:`values`."""
        return [s.label for s in self.series] + [line.label for line in self.lines]

    @property
    def legend(self) -> list[str]:
        """The legend names, with units: a reference line has its series' unit."""
        unit = self.series[0].unit if self.series else ""
        return [s.legend for s in self.series] + [
            Series("", 0, line.label, unit).legend for line in self.lines
        ]

    def values(self, d: dict[str, np.ndarray], n: int) -> np.ndarray:
        """The panel's ``(n, m)`` float array from record.npz-like arrays with n rows.

        A key ``d`` lacks, or a component beyond its width, is NaN (a gap), so the panel
        keeps the columns its names say.
        """
        cols: list[np.ndarray | None] = []
        for s in self.series:
            a = d.get(s.key)
            a = None if a is None else np.asarray(a, dtype=float).reshape(n, -1)
            cols.append(a[:, s.column] if a is not None and s.column < a.shape[1] else None)
        full = [np.full(n, np.nan) if c is None else c for c in cols]
        full += [np.full(n, float(line.value)) for line in self.lines]
        return np.stack(full, axis=1) if full else np.zeros((n, 0))


@dataclass
class _Groups:
    """Panels being collected: group -> series, in first-seen order, with their source."""

    series: dict[str, list[Series]] = field(default_factory=dict)
    source: dict[str, str] = field(default_factory=dict)

    def add(self, spec: SignalSpec, key: str, source: str) -> None:
        groups, labels = spec.panels(), spec.series_labels()
        if len(groups) != len(labels):
            raise ValueError(
                f"signal {spec.name!r}: group names {len(groups)} panels for its "
                f"{len(labels)} components"
            )
        units = [u.strip() for u in spec.unit.split(",")]
        if len(units) != len(labels):  # one unit for every component
            units = [spec.unit.strip()] * len(labels)
        for j, (group, label) in enumerate(zip(groups, labels, strict=True)):
            if group is None:
                continue
            if group not in self.series:
                self.series[group], self.source[group] = [], source
            self.series[group].append(Series(key, j, label, units[j]))

    def split_dimensions(self, order: list[str], titles: dict[str, str]) -> list[str]:
        """Give the dimensional series of a group of mostly dimensionless ones a group per
        unit (``slip`` keeps the slip ratios, ``slip_m_s`` gets the lateral speed), so a
        speed is not read on the axis of ratios; the new groups' order. A group of mostly
        dimensional series keeps its flags (polar's ``reversing`` beside ρ, α, β)."""
        out = []
        for g in order:
            out.append(g)
            units = [s.unit for s in self.series[g]]
            if 2 * units.count("") <= len(units) or "" not in units:
                continue
            for u in sorted(set(units) - {""}):
                new = f"{g}_{slug(u)}"
                self.series[new] = [s for s in self.series[g] if s.unit == u]
                self.source[new] = self.source[g]
                titles[new] = f"{titles.get(g, g)} [{u}]"
                out.append(new)
            self.series[g] = [s for s in self.series[g] if not s.unit]
        return out


def build_panels(
    controller: type[Controller],
    params: Any = None,
    plant: type[Plant] | None = None,
) -> tuple[PlotPanel, ...]:
    """The panels of a run of ``controller`` on ``plant``, from their declarations.

    Args:
        controller: the controller class (``signal_specs``, ``panels``, ``plot_overlays``).
        params: the variant's controller params, for its ``reference_lines``; None for none.
        plant: the plant class (``diagnostic_specs``, ``panels``); None for none.

    Returns:
        The panels in blueprint order (module docstring).
    """
    overlays = controller.plot_overlays
    covered = {o.name for o in overlays if all(p is not None for p in o.panels())}
    plant_specs = plant.diagnostic_specs if plant is not None else ()
    plant_panels = plant.panels if plant is not None else ()
    sources = (
        ("loop", [(s, s.name) for s in LOOP_SIGNALS if s.name not in covered], LOOP_PANELS),
        (
            "controller",
            [(s, f"ctrl.{s.name}") for s in controller.signal_specs if s.record]
            + [(o, o.name) for o in overlays],
            controller.panels,
        ),
        ("plant", [(s, f"plant.{s.name}") for s in plant_specs if s.record], plant_panels),
    )
    groups = _Groups()
    titles: dict[str, str] = {}
    order: list[str] = []
    for source, specs, decl in sources:
        for spec, key in specs:
            groups.add(spec, key, source)
        titles |= {p.group: p.title for p in decl if p.group not in titles}
        mine = [g for g, s in groups.source.items() if s == source and g not in order]
        declared = [p.group for p in decl if p.group in mine]
        order += declared + [g for g in mine if g not in declared]
    order = groups.split_dimensions(order, titles)
    lines: dict[str, list[ReferenceLine]] = {}
    for line in controller.reference_lines(params) if params is not None else ():
        lines.setdefault(line.group, []).append(line)
    return tuple(
        PlotPanel(
            g, titles.get(g, g), groups.source[g], tuple(groups.series[g]), tuple(lines.get(g, ()))
        )
        for g in order
    )


def event_series(controller: type[Controller]) -> tuple[Series, ...]:
    """The scalar signals a controller lists in ``event_signals``, as record.npz series."""
    names = controller.event_signals
    specs = {s.name: s for s in controller.signal_specs}
    unknown = [n for n in names if n not in specs]
    if unknown:
        raise ValueError(f"event_signals names {unknown[0]!r}, which signal_specs lacks")
    return tuple(Series(f"ctrl.{n}", 0, specs[n].series_labels()[0]) for n in names)


@dataclass(frozen=True)
class VariantPlots:
    """What every recorded run of one variant shows."""

    panels: tuple[PlotPanel, ...]
    events: tuple[Series, ...]
    #: The group of the first event signal: the event texts' prefix (HAIC: ``switch``).
    event_group: str = ""
    #: What the plant paints along the path (:attr:`Plant.trajectory_tint`).
    tint: Tint | None = None


def variant_plots(variant: Any) -> VariantPlots:
    """The panels and event signals of ``variant``, resolved through the registry."""
    cls = controller_class(variant.controller)
    plant = registry.get("plants", variant.plant.type)
    events = event_series(cls)
    group = ""
    if events:
        spec = next(s for s in cls.signal_specs if f"ctrl.{s.name}" == events[0].key)
        group = spec.panels()[0] or ""
    panels = build_panels(cls, variant.params, plant)
    return VariantPlots(panels, events, group, plant.trajectory_tint)


@dataclass(frozen=True)
class RunRef:
    """One run that has its own entity subtree; ``label`` names it in 3D and on its tab."""

    vi: int
    run: int
    variant: str
    path: str
    colour: tuple[int, int, int]
    label: str = ""


@dataclass
class Layout:
    """Where everything of one scenario goes, and which runs get a subtree.

    A run index is the index of the start (× repeat) as in runs.csv; a variant with
    ``runs_every = n`` has only every n-th run, and picked runs it lacks get no subtree.

    Args:
        scenario: the scenario being recorded.
        picked: run indices that get their own subtree.

    Attributes:
        slugs: per variant, its entity-path part (unique).
        refs: the runs with a subtree, variant-major.
        plots: per variant, its panels and event signals (:func:`variant_plots`).
        geoms: per variant, the scene geoms of its plant (None: draw a box).
        notes: one-line messages for the user (geoms that could not be read).
        colours: per plotted quantity (series label), its colour in every panel.
    """

    scenario: Scenario
    picked: np.ndarray
    slugs: list[str] = field(init=False)
    refs: list[RunRef] = field(init=False)
    plots: list[VariantPlots] = field(init=False)
    geoms: list[list[dict] | None] = field(init=False)
    notes: list[str] = field(init=False)
    colours: dict[str, tuple[int, int, int]] = field(init=False)

    def __post_init__(self) -> None:
        self.picked = np.asarray(self.picked, dtype=np.int64)
        variants = self.scenario.variants
        self.plots = [variant_plots(v) for v in variants]
        self.geoms, self.notes = [], []
        cache: dict[str, tuple[list[dict] | None, str | None]] = {}
        for v in variants:
            key = repr(v.plant)
            if key not in cache:
                cache[key] = scene_geoms(v.plant)
                note = cache[key][1]
                if note:
                    self.notes.append(note)
            self.geoms.append(cache[key][0])
        seen: dict[str, int] = {}
        self.slugs = []
        for v in variants:
            s = slug(v.name)
            seen[s] = seen.get(s, 0) + 1
            self.slugs.append(s if seen[s] == 1 else f"{s}_{seen[s]}")
        seed = self.scenario.model.seed
        self.refs = [
            RunRef(vi, int(r), v.name, f"runs/{self.slugs[vi]}/{int(r)}",
                   _rgb(PALETTE[vi % len(PALETTE)]), f"{v.name} · run {r} · seed {seed}")
            for vi, v in enumerate(variants)
            for r in self.picked
            if r % v.runs_every == 0
        ]  # fmt: skip
        labels = dict.fromkeys(s.label for vp in self.plots for p in vp.panels for s in p.series)
        rows = QUANTITY_COLOURS[np.arange(len(labels)) % len(QUANTITY_COLOURS)]
        self.colours = {label: _rgb(row) for label, row in zip(labels, rows, strict=True)}

    def panel_colours(self, panel: PlotPanel) -> list[tuple[int, int, int]]:
        """One colour per legend name of ``panel``: its quantity's, the same in every panel
        (reference lines grey)."""
        return [self.colours[s.label] for s in panel.series] + [(128, 128, 128)] * len(panel.lines)

    def frame(self, tracks: Sequence[np.ndarray] = ()) -> tuple[float, float, float]:
        """Centre ``(x, y)`` and half side (m) of a square holding every start, goal and
        track point (``(N, 2)`` arrays): what the camera fits, not the arena's border."""
        sc = self.scenario
        pts = np.vstack([sc.start_poses()[:, :2], sc.goal_sequence()[:, :2],
                         *[np.reshape(t, (-1, 2)) for t in tracks]])  # fmt: skip
        pts = pts[np.isfinite(pts).all(axis=1)]
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        return (
            float((lo[0] + hi[0]) / 2),
            float((lo[1] + hi[1]) / 2),
            max(0.6, float(np.max(hi - lo)) / 2 + 0.35),
        )

    @property
    def world_geoms(self) -> list[dict] | None:
        """Geoms of the arena: those of the first variant whose plant describes a scene."""
        return next((g for g in self.geoms if g), None)

    @property
    def n_runs(self) -> int:
        return len(self.scenario.start_poses())

    @property
    def n_attempts(self) -> int:
        """Goal attempts of a run that ends none early: goals × laps."""
        return len(self.scenario.goal_sequence())

    def tabs(self, limit: int) -> tuple[list[RunRef], int]:
        """The runs that get a tab (at most ``limit``, run-major: the variants of one seed
        side by side) and the index of the tab open at first: the first run of the variant
        with the most panels, the richest story, found without naming a controller."""
        refs = sorted(self.refs, key=lambda r: (r.run, r.vi))[:limit]
        sizes = [len(self.plots[r.vi].panels) for r in refs]
        return refs, sizes.index(max(sizes)) if sizes else 0

    def sweep_index(self) -> tuple[str, np.ndarray]:
        """The sweep timeline and each run's value on it (φ in 0.01° for arc starts)."""
        if isinstance(self.scenario.model.starts, ArcStarts):
            phi = np.degrees(self.scenario.start_poses()[:, 2])
            return PHI, np.rint(phi * PHI_SCALE).astype(np.int64)
        return RUN, np.arange(self.n_runs, dtype=np.int64)

    def half_extent(self) -> float:
        """Half the side of a square that holds every start, goal and arena geom (m)."""
        pts = [self.scenario.start_poses()[:, :2], self.scenario.goal_sequence()[:, :2]]
        pts += reach(self.world_geoms)
        top = float(np.abs(np.vstack([np.reshape(p, (-1, 2)) for p in pts])).max())
        return max(1.0, math.ceil((top + 0.3) * 2) / 2)

    def sweep_labels(self, metric: str, vi: int) -> list[str]:
        """Legend names of one sweep entity: the variants share a panel, so each says its own.

        One name per goal attempt (``z<g> lap <l>``); a single attempt is just the metric.
        """
        n_goals, laps = len(self.scenario.model.goals), self.scenario.model.laps
        attempts = [""] if n_goals * laps == 1 else [
            f"z{g} lap {lap}" if laps > 1 else f"z{g}"
            for lap in range(1, laps + 1)
            for g in range(1, n_goals + 1)
        ]  # fmt: skip
        name = self.scenario.variants[vi].name
        return [f"{metric} {name} {a}".strip() for a in attempts]

    def attempt_values(self, rows: list[dict], metric: str) -> np.ndarray:
        """``metric`` of one run's runs.csv ``rows`` per attempt; NaN where none or empty."""
        out = np.full(self.n_attempts, np.nan)
        n_goals = len(self.scenario.model.goals)
        for row in rows:
            out[attempt_of(row, n_goals)] = np.nan if row[metric] is None else row[metric]
        return out


def attempt_of(row: dict, n_goals: int) -> int:
    """The attempt index of a runs.csv row (0-based, laps after each other)."""
    return attempt_index(row["lap"], row["goal"], n_goals)
