"""Rerun recordings of haic-mj runs: a saved ``.rrd``, a spawned viewer, or a running one.

This is the only module that imports ``rerun`` (DESIGN.md); nothing imports it unless a
user asks for a recording (``haic-mj run --rerun ...``), so logging off costs nothing.

The thesis tells its story through beliefs against observations and through the switch
between the two top-layer precisions; the recording is laid out so that every figure of
that story can be seen for any run without writing code.

Entity layout (``<v>`` is the variant name as a path part, :func:`haic_mj.viz.slug`;
``<r>`` the run index as in runs.csv, i.e. start × repeat):

========================================= ============================================
entity                                    content
========================================= ============================================
``scenario``                              static text: description, variants, YAML
``world/arena``, ``world/arena/<geom>``   static: arena border (MuJoCo: its geoms)
``world/goals/<i>``                       static: goal ``z_i`` as an arrow (1-based,
                                          as the ``goal`` column of runs.csv)
``world/starts``                          static: every start position
``runs/<v>/<r>/robot``                    Transform3D per period: x, y, yaw θ
``runs/<v>/<r>/robot/...``                static: MuJoCo geoms, or a box and an arrow
``runs/<v>/<r>/trajectory``               LineStrips3D: the segment driven in each
                                          period (the 3D view shows them all up to
                                          the time cursor)
``runs/<v>/<r>/goal``                     Transform3D of the current goal, and its
                                          frame's axes
``runs/<v>/<r>/events``                   TextLog: goal changes, convergence, attempt
                                          ends, σ switches, disturbances
``runs/<v>/<r>/plots/<group>``            one Scalars entity per vector, SeriesLines
                                          names per component (:data:`PLOTS`)
``sweep/<v>/{J,t_conv,c_N}``              one row per run on the ``phi`` timeline
                                          (arc starts: φ in 0.01°), else ``run``
========================================= ============================================

Time series live on the ``sim_time`` timeline (a duration, seconds of simulated time since
the run's start) and on ``step`` (the control period k). Saved recordings are sent in
batches, one ``send_columns`` call per entity and run, straight from the arrays that
record.npz holds; live streams log each control period through :class:`LiveObserver`.
"""

from __future__ import annotations

import importlib
import math
import uuid
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb
import yaml

from haic_mj.runner import Results, simulate_batch
from haic_mj.scenario import ArcStarts, Scenario
from haic_mj.viz import DEFAULT_URL, slug

APP_ID = "haic_mj"
SIM_TIME = "sim_time"
STEP = "step"
#: The sweep timeline for arc starts: φ of the start in hundredths of a degree (Rerun's
#: sequence timelines are integers; 0.01° keeps the thesis' 0.1° grid exact).
PHI = "phi"
PHI_SCALE = 100
#: The sweep timeline when starts are not an arc: the run index.
RUN = "run"
#: Tabs of time-series panels in the blueprint, at most (one per variant × run): beyond a
#: dozen the viewer's blueprint tree becomes unreadable; every subtree is still logged.
MAX_RUN_TABS = 12

#: Per-variant colours (matplotlib's tab10), for robots and trajectories.
_PALETTE = np.array(
    [
        (31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
        (140, 86, 75), (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207),
    ],
    dtype=np.uint8,
)  # fmt: skip
_GOAL_COLOUR = (40, 110, 255)
_Z_LINE = 0.003  # m above the floor: trajectories and arena lines are not hidden by it


@dataclass(frozen=True)
class PlotGroup:
    """One time-series panel: an entity under ``plots/`` and the view that shows it."""

    entity: str
    title: str


#: The panels, in blueprint order, each named after the thesis figure it reproduces.
#: Which of them a run has depends on what its series hold (:func:`plot_vectors`).
PLOTS = (
    PlotGroup("pose", "pose z (goal frame) — Fig. 4-4"),
    PlotGroup("input", "input u = (v, ω) — Fig. 4-4"),
    PlotGroup("cost", "stage cost c(t) — (4-3)"),
    PlotGroup("mu_x", "μ_x, μ'_x, μ''_x vs o_x, o'_x — Fig. 4-11"),
    PlotGroup("mu_y", "μ_y, μ'_y, μ''_y vs o_y, o'_y — Fig. 4-11"),
    PlotGroup("mu_theta", "μ_θ, μ'_θ, μ''_θ vs o_θ, o'_θ — Fig. 4-11"),
    PlotGroup("top", "top layer μ_r vs o_T and θ — Fig. 4-7"),
    PlotGroup("n", "n = |μ'_xy| vs ε — (3-36), Fig. 4-14"),  # + ε_eff, n spread if adapted
    PlotGroup("switch", "σ_oT⁻¹ and σ_μr⁻¹ — Fig. 4-14..4-17"),
    PlotGroup("free_energy", "free energy F, F_T — (3-22), (3-34)"),
    PlotGroup("obs", "observed pose o (goal frame)"),
    PlotGroup("wheels", "wheel speeds (rad/s) — MuJoCo"),
    PlotGroup("slip", "wheel and lateral slip — MuJoCo"),
    PlotGroup("plant", "other plant diagnostics — MuJoCo"),
)
_PLOT_TITLES = {p.entity: p.title for p in PLOTS}
#: Panels of one run tab, row by row (entities not present in a run are left out).
_TAB_ROWS = (
    ("pose", "input", "cost"),
    ("mu_x", "mu_y", "mu_theta"),
    ("top", "n", "switch"),
    ("free_energy", "obs", "wheels", "slip", "plant"),
)
_WHEELS = ("wheel_speed_left", "wheel_speed_right")
_SLIP = ("slip_left", "slip_right", "lateral_slip")
#: ctrl.* signals that the thesis panels above already show.
_SHOWN_CTRL = {
    "mu",
    "mu_p",
    "mu_pp",
    "o_p",
    "mu_r",
    "mu_r_p",
    "o_T",
    "n",
    "sigma_oT_inv",
    "sigma_mur_inv",
    "F",
    "F_T",
    "eps_eff",
    "n_spread",
}

# --------------------------------------------------------------------------- data → vectors


def plot_vectors(
    d: dict[str, np.ndarray], eps: float | None
) -> dict[str, tuple[list[str], np.ndarray]]:
    """Group named signals into the plot vectors of :data:`PLOTS`, N rows at once.

    Saved recordings and live streams share this function, so both show the same panels
    with the same series names.

    Args:
        d: signals as in record.npz (``pose_goal_frame``, ``u``, ``ctrl.mu``, ...), each with
            a leading axis of N rows: N samples of one run (saved recordings) or N runs of
            one control period (live streams). Only what ``d`` holds is grouped, so AIC,
            HAIC, MPC and the MuJoCo plant each get the panels that exist for them.
        eps: HAIC's decision parameter ε, drawn as a constant line beside n (3-36).

    Returns:
        ``entity -> (series names, (N, m) float array)`` in :data:`PLOTS` order, then one
        ``ctrl_<name>`` entity per controller signal that no thesis panel shows.
    """
    scalars: dict[str, np.ndarray] = {}  # label -> (N,)

    def split(key: str, labels: list[str]) -> list[str]:
        if key not in d:
            return []
        a = np.asarray(d[key], dtype=float)
        a = a.reshape(a.shape[0], -1)
        if len(labels) != a.shape[1]:
            labels = [f"{labels[0] if labels else key}[{j}]" for j in range(a.shape[1])]
        for j, label in enumerate(labels):
            scalars[f"{key}:{label}"] = a[:, j]
        return [f"{key}:{label}" for label in labels]

    out: dict[str, tuple[list[str], np.ndarray]] = {}

    def put(entity: str, keys: list[str]) -> None:
        if keys:
            out[entity] = (
                [k.split(":", 1)[1] for k in keys],
                np.stack([scalars[k] for k in keys], axis=1),
            )

    pose = split("pose_goal_frame", ["x", "y", "θ"])
    put("pose", pose)
    put("input", split("u", ["v", "ω"]))
    put("cost", split("c", ["c"]))
    if "ctrl.mu" in d:
        parts = {
            key: split(key, [f"{sym}_{ax}" for ax in ("x", "y", "θ")])
            for key, sym in (
                ("ctrl.mu", "μ"),
                ("ctrl.mu_p", "μ'"),
                ("ctrl.mu_pp", "μ''"),
                ("obs_goal_frame", "o"),
                ("ctrl.o_p", "o'"),
            )
        }
        for j, axis in enumerate(("x", "y", "theta")):
            put(f"mu_{axis}", [keys[j] for keys in parts.values() if len(keys) == 3])
    else:
        put("obs", split("obs_goal_frame", ["o_x", "o_y", "o_θ"]))
    if "ctrl.mu_r" in d:
        theta = [pose[2]] if len(pose) == 3 else []
        put(
            "top",
            split("ctrl.mu_r", ["μ_r"])
            + split("ctrl.o_T", ["o_T"])
            + theta
            + split("ctrl.mu_r_p", ["μ'_r"]),
        )
    if "ctrl.n" in d:
        keys = split("ctrl.n", ["n"])
        if eps is not None and keys:
            scalars["eps:ε"] = np.full(len(scalars[keys[0]]), float(eps))
            keys.append("eps:ε")
        # The threshold the switch really used (ε adapted to the noise, with hysteresis)
        # and the spread of n it adapts to, where the controller reports them.
        put("n", keys + split("ctrl.eps_eff", ["ε_eff"]) + split("ctrl.n_spread", ["n spread"]))
    put("switch", split("ctrl.sigma_oT_inv", ["σ_oT⁻¹"]) + split("ctrl.sigma_mur_inv", ["σ_μr⁻¹"]))
    put("free_energy", split("ctrl.F", ["F"]) + split("ctrl.F_T", ["F_T"]))
    put(
        "wheels",
        [k for w in _WHEELS for k in split(f"plant.{w}", [w.removeprefix("wheel_speed_")])],
    )
    put("slip", [k for s in _SLIP for k in split(f"plant.{s}", [s])])
    put(
        "plant",
        [
            k
            for key in d
            if key.startswith("plant.") and key[6:] not in (*_WHEELS, *_SLIP)
            for k in split(key, [key[6:]])
        ],
    )
    for key in d:
        if key.startswith("ctrl.") and key[5:] not in _SHOWN_CTRL:
            put(f"ctrl_{key[5:]}", split(key, [key[5:]]))
    return out


# --------------------------------------------------------------------------- geometry


def _yaw_quats(theta: np.ndarray) -> np.ndarray:
    """Quaternions ``(N, 4)`` in Rerun's order (x, y, z, w) of rotations by θ about z."""
    half = 0.5 * np.asarray(theta, dtype=float)
    zeros = np.zeros_like(half)
    return np.stack([zeros, zeros, np.sin(half), np.cos(half)], axis=-1)


def _quat_matrix(wxyz) -> np.ndarray:
    """Rotation matrix of a MuJoCo quaternion (w, x, y, z)."""
    w, x, y, z = (float(v) for v in wxyz)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def _rgba8(rgba) -> np.ndarray:
    return np.clip(np.round(np.asarray(rgba, dtype=float) * 255), 0, 255).astype(np.uint8)


def _geom_archetype(g: dict):
    """The Rerun archetype drawing one MuJoCo geom of :func:`geom_description`, or None."""
    size, pos, colour = g["size"], np.asarray(g["pos"], dtype=float), _rgba8(g["rgba"])
    w, x, y, z = g["quat"]
    quat = rr.Quaternion(xyzw=[x, y, z, w])
    solid = rr.components.FillMode.Solid
    kind = g["type"]
    if kind == "box":
        return rr.Boxes3D(
            half_sizes=[size], centers=[pos], quaternions=[quat], colors=[colour], fill_mode=solid
        )
    if kind in ("sphere", "ellipsoid"):
        half = [size[0]] * 3 if kind == "sphere" else size
        return rr.Ellipsoids3D(
            half_sizes=[half], centers=[pos], quaternions=[quat], colors=[colour], fill_mode=solid
        )
    if kind == "cylinder":  # MuJoCo: radius, half-length along the local z axis, centred
        return rr.Cylinders3D(
            lengths=[2 * size[1]],
            radii=[size[0]],
            centers=[pos],
            quaternions=[quat],
            colors=[colour],
            fill_mode=solid,
        )
    if kind == "capsule":  # Rerun's capsule starts at its origin and runs along +z
        axis = _quat_matrix(g["quat"]) @ np.array([0.0, 0.0, 1.0])
        return rr.Capsules3D(
            lengths=[2 * size[1]],
            radii=[size[0]],
            translations=[pos - size[1] * axis],
            quaternions=[quat],
            colors=[colour],
            fill_mode=solid,
        )
    if kind == "mesh" and g.get("vertices"):
        verts = np.asarray(g["vertices"], dtype=float) @ _quat_matrix(g["quat"]).T + pos
        return rr.Mesh3D(
            vertex_positions=verts, triangle_indices=np.asarray(g["faces"]), albedo_factor=colour
        )
    return None  # planes (the floor is the view's grid) and anything unknown


def scene_geoms(plant) -> tuple[list[dict] | None, str | None]:
    """The MuJoCo scene's geoms, asked of the plant module (this module never imports mujoco).

    Args:
        plant: a variant's plant section (``UnicyclePlant`` or ``MujocoPlant``).

    Returns:
        ``(geoms, None)`` for a MuJoCo plant, ``(None, None)`` for the unicycle, and
        ``(None, note)`` when the plant module or its ``geom_description`` is missing or
        fails: the recording then draws the robot as a box and an arrow, and says why.
    """
    if getattr(plant, "type", None) != "mujoco":
        return None, None
    try:
        describe = importlib.import_module("haic_mj.plants.mujoco_robot").geom_description
    except (ImportError, AttributeError) as err:
        return None, f"rerun: MuJoCo geoms left out, robots drawn as boxes ({err})"
    try:
        return describe(plant.scene), None
    except (OSError, ValueError) as err:
        return None, f"rerun: MuJoCo geoms left out, robots drawn as boxes ({err})"


# --------------------------------------------------------------------------- layout


def _eps(variant) -> float | None:
    """ε of a variant whose controller has one (HAIC), else None."""
    value = getattr(variant.params, "eps", None)
    return float(value) if value is not None else None


@dataclass(frozen=True)
class RunRef:
    """One run that has its own entity subtree."""

    vi: int
    run: int
    variant: str
    path: str
    colour: tuple[int, int, int]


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
        geoms: per variant, the MuJoCo geoms of its plant (None: draw a box).
        notes: one-line messages for the user (geoms that could not be read).
    """

    scenario: Scenario
    picked: np.ndarray
    slugs: list[str] = field(init=False)
    refs: list[RunRef] = field(init=False)
    geoms: list[list[dict] | None] = field(init=False)
    notes: list[str] = field(init=False)

    def __post_init__(self) -> None:
        self.picked = np.asarray(self.picked, dtype=np.int64)
        self.geoms, self.notes = [], []
        cache: dict[str, tuple[list[dict] | None, str | None]] = {}
        for v in self.scenario.variants:
            key = repr(v.plant)
            if key not in cache:
                cache[key] = scene_geoms(v.plant)
                if cache[key][1]:
                    self.notes.append(cache[key][1])
            self.geoms.append(cache[key][0])
        seen: dict[str, int] = {}
        self.slugs = []
        for v in self.scenario.variants:
            s = slug(v.name)
            seen[s] = seen.get(s, 0) + 1
            self.slugs.append(s if seen[s] == 1 else f"{s}_{seen[s]}")
        self.refs = [
            RunRef(
                vi,
                int(r),
                v.name,
                f"runs/{self.slugs[vi]}/{int(r)}",
                tuple(int(c) for c in _PALETTE[vi % len(_PALETTE)]),
            )
            for vi, v in enumerate(self.scenario.variants)
            for r in self.picked
            if r % v.runs_every == 0
        ]

    def variant_runs(self, vi: int) -> np.ndarray:
        """The run indices variant ``vi`` has, in the order of its record.npz rows."""
        return np.asarray(self.scenario.variant_runs(self.scenario.variants[vi]))

    @property
    def world_geoms(self) -> list[dict] | None:
        """Geoms of the arena: those of the first MuJoCo variant's scene."""
        return next((g for g in self.geoms if g), None)

    @property
    def n_runs(self) -> int:
        return len(self.scenario.start_poses())

    def eps(self, vi: int) -> float | None:
        """ε of variant ``vi`` if its controller has one (HAIC)."""
        return _eps(self.scenario.variants[vi])

    def sweep_index(self) -> tuple[str, np.ndarray]:
        """The sweep timeline and each run's value on it (φ in 0.01° for arc starts)."""
        if isinstance(self.scenario.model.starts, ArcStarts):
            phi = np.degrees(self.scenario.start_poses()[:, 2])
            return PHI, np.rint(phi * PHI_SCALE).astype(np.int64)
        return RUN, np.arange(self.n_runs, dtype=np.int64)

    def half_extent(self) -> float:
        """Half the side of a square that holds every start, goal and arena geom (m)."""
        pts = [self.scenario.start_poses()[:, :2], self.scenario.goal_sequence()[:, :2]]
        for g in self.world_geoms or ():
            if g["frame"] == "world" and g["type"] != "plane" and g["group"] != 3:
                half = g["size"][:2] if g["type"] == "box" else [g["size"][0]] * 2
                pts.append(np.abs(np.asarray(g["pos"][:2])) + np.abs(half))
        reach = float(np.abs(np.vstack([np.reshape(p, (-1, 2)) for p in pts])).max())
        return max(1.0, math.ceil((reach + 0.3) * 2) / 2)


# --------------------------------------------------------------------------- static scene


def log_scene(rec: rr.RecordingStream, layout: Layout) -> None:
    """Log what never moves, once: arena, goals, starts, and the scenario as text."""
    sc = layout.scenario
    geoms = layout.world_geoms
    rec.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    if geoms:
        for i, g in enumerate(geoms):
            if g["frame"] != "world" or g["group"] == 3:  # 3: collision copies of visual geoms
                continue
            arch = _geom_archetype(g)
            if arch is not None:
                rec.log(
                    f"world/arena/{slug(g['name']) if g['name'] else f'geom_{i}'}",
                    arch,
                    static=True,
                )
    else:
        h = layout.half_extent()
        square = [
            [-h, -h, _Z_LINE],
            [h, -h, _Z_LINE],
            [h, h, _Z_LINE],
            [-h, h, _Z_LINE],
            [-h, -h, _Z_LINE],
        ]
        rec.log(
            "world/arena",
            rr.LineStrips3D([square], colors=[(230, 230, 60)], radii=[-1.5]),
            static=True,
        )
    for i, (x, y, th) in enumerate(sc.model.goals, start=1):
        rec.log(
            f"world/goals/{i}",
            rr.Arrows3D(
                origins=[[x, y, 2 * _Z_LINE]],
                vectors=[[0.15 * math.cos(th), 0.15 * math.sin(th), 0.0]],
                colors=[_GOAL_COLOUR],
                radii=[0.008],
                labels=[f"z{i}"],
                show_labels=True,
            ),
            static=True,
        )
    starts = np.unique(sc.start_poses()[:, :2], axis=0)
    rec.log(
        "world/starts",
        rr.Points3D(
            np.c_[starts, np.full(len(starts), _Z_LINE)], colors=[(160, 160, 160)], radii=[-2.0]
        ),
        static=True,
    )
    variants = "\n".join(
        f"* `{s}`: {v.name}" for s, v in zip(layout.slugs, sc.variants, strict=True)
    )
    doc = (
        f"# {sc.name}\n\n{sc.model.description}\n\n## Variants\n\n{variants}\n\n"
        f"## Scenario as resolved\n\n```yaml\n{yaml.safe_dump(sc.resolved(), sort_keys=False)}```\n"
    )
    rec.log("scenario", rr.TextDocument(doc, media_type=rr.MediaType.MARKDOWN), static=True)


def log_run_static(
    rec: rr.RecordingStream, ref: RunRef, geoms: list[dict] | None, plots: dict[str, list[str]]
) -> None:
    """Log one run's unchanging parts: the robot's body, goal axes, the series' names."""
    base = ref.path
    drawn = False
    for i, g in enumerate(geoms or ()):
        if g["frame"] != "robot" or g["group"] == 3:
            continue
        arch = _geom_archetype(g)
        if arch is not None:
            name = slug(g["name"]) if g["name"] else f"geom_{i}"
            rec.log(f"{base}/robot/{name}", arch, static=True)
            drawn = True
    if not drawn:  # the ideal unicycle is a point: a box with a heading arrow
        rec.log(
            f"{base}/robot/body",
            rr.Boxes3D(
                half_sizes=[[0.08, 0.06, 0.02]],
                centers=[[0, 0, 0.02]],
                colors=[ref.colour],
                fill_mode=rr.components.FillMode.Solid,
            ),
            static=True,
        )
    rec.log(
        f"{base}/robot/heading",
        rr.Arrows3D(
            origins=[[0, 0, 0.16 if drawn else 0.045]],  # above the MuJoCo robot's markers
            vectors=[[0.16, 0, 0]],
            colors=[ref.colour],
            radii=[0.008],
            labels=[f"{ref.variant} · run {ref.run}"],
            show_labels=False,
        ),
        static=True,
    )
    rec.log(
        f"{base}/trajectory",
        rr.LineStrips3D.from_fields(colors=[ref.colour], radii=[-1.5]),
        static=True,
    )
    rec.log(f"{base}/goal", rr.TransformAxes3D(0.12), static=True)
    for entity, names in plots.items():
        rec.log(f"{base}/plots/{entity}", rr.SeriesLines(names=names), static=True)


# --------------------------------------------------------------------------- events


def attempt_events(rows: list[dict], scenario: Scenario) -> list[tuple[int, str, str]]:
    """``(k, level, text)`` for goal changes, convergence and attempt ends of one run.

    Attempts follow each other without a gap: attempt ``a`` starts at the period after
    attempt ``a − 1`` ended, and lasts ``steps`` periods (runs.csv), so the times follow
    from runs.csv alone and are exact whatever ``record.every`` is.
    """
    dt, goals, n_goals = scenario.model.dt, scenario.goal_sequence(), len(scenario.model.goals)
    events, k0 = [], 0
    for row in sorted(rows, key=lambda r: (r["lap"], r["goal"])):
        a = (row["lap"] - 1) * n_goals + row["goal"] - 1
        x, y, th = goals[min(a, len(goals) - 1)]
        what = f"goal z{row['goal']} (lap {row['lap']})"
        events.append(
            (
                k0,
                rr.TextLogLevel.INFO,
                f"{what}: drive to x = {x:.4g}, y = {y:.4g}, θ = {math.degrees(th):.4g}°",
            )
        )
        if row["converged"]:
            events.append(_converged_event(row, k0, dt))
        events.append((k0 + row["steps"] - 1, _end_level(row), _end_text(row)))
        k0 += row["steps"]
    return events


def _converged_event(row: dict, k0: int, dt: float) -> tuple[int, str, str]:
    """The moment attempt ``row`` (started at period ``k0``) met the convergence rule."""
    text = f"goal z{row['goal']} (lap {row['lap']}): converged, t_conv = {row['t_conv']:g} s"
    return (k0 + round(row["t_conv"] / dt), rr.TextLogLevel.INFO, text)


def _end_level(row: dict) -> str:
    """ERROR for a run ended by a failure, WARN for an attempt that did not converge."""
    if row["status"] != "ok":
        return rr.TextLogLevel.ERROR
    return rr.TextLogLevel.INFO if row["converged"] else rr.TextLogLevel.WARN


def _end_text(row: dict) -> str:
    conv = f"converged at {row['t_conv']:g} s" if row["converged"] else "not converged"
    settled = {True: ", settled", False: ", not settled", None: ""}[row.get("settled")]
    if row.get("reached") is not None:
        settled += ", reached" if row["reached"] else ", not reached"
    return (
        f"goal z{row['goal']} (lap {row['lap']}) ended ({row['status']}, {row['steps']} "
        f"periods): {conv}{settled}; J = {row['J']:.4g}, c_N = {row['c_N']:.3g}"
    )


def switch_events(
    k: np.ndarray, d: dict[str, np.ndarray], eps: float | None
) -> list[tuple[int, str, str]]:
    """``(k, level, text)`` for every σ switch in one run's samples ``d`` at periods ``k``.

    A switch is a change of ``ctrl.sigma_oT_inv`` between consecutive samples: the top
    layer hands over from "point at the goal" to "settle the heading" or back (3-36).
    """
    events = []
    sig = d.get("ctrl.sigma_oT_inv")
    if sig is None or len(sig) < 2:
        return events
    sig = np.asarray(sig, dtype=float)
    n = np.asarray(d.get("ctrl.n", np.full(len(sig), np.nan)), dtype=float)
    thr = d.get("ctrl.eps_eff")  # the threshold actually used, where the controller adapts it
    for j in np.flatnonzero(np.diff(sig) != 0) + 1:
        if np.isfinite(sig[j]) and np.isfinite(sig[j - 1]):
            rel = "≥" if sig[j] > 0.5 else "<"
            if thr is not None:
                eps_txt = f"ε_eff = {float(thr[j]):.3g}"
            else:
                eps_txt = f"ε = {eps:g}" if eps is not None else "ε"
            text = (f"σ switch: n = {n[j]:.3g} {rel} {eps_txt} → σ_oT⁻¹ = {sig[j]:g}, "
                    f"σ_μr⁻¹ = {1 - sig[j]:g}")  # fmt: skip
            events.append((int(k[j]), rr.TextLogLevel.DEBUG, text))
    return events


def disturbance_events(fired: Iterable[tuple[int, str]]) -> list[tuple[int, str, str]]:
    """``(k, level, text)`` for the disturbances that fired in a run (``(k, text)`` pairs)."""
    return [(int(k), rr.TextLogLevel.WARN, f"disturbance: {text}") for k, text in fired]


def _send_events(rec: rr.RecordingStream, path: str, events, dt: float) -> None:
    if not events:
        return
    events = sorted(events, key=lambda e: e[0])
    ks = np.array([e[0] for e in events], dtype=np.int64)
    rec.send_columns(
        path,
        indexes=[rr.TimeColumn(SIM_TIME, duration=ks * dt), rr.TimeColumn(STEP, sequence=ks)],
        columns=rr.TextLog.columns(text=[e[2] for e in events], level=[e[1] for e in events]),
    )


# --------------------------------------------------------------------------- batches


def log_run_series(
    rec: rr.RecordingStream,
    layout: Layout,
    ref: RunRef,
    d: dict[str, np.ndarray],
    rows: list[dict],
    fired: Iterable[tuple[int, str]] = (),
) -> None:
    """Send one finished run in columns: one ``send_columns`` call per entity.

    Args:
        rec: the stream.
        layout: the recording's layout.
        ref: the run.
        d: the run's series (record.npz arrays of this run, samples on the first axis);
            samples after the run's end (NaN ``t``) are dropped.
        rows: the run's runs.csv rows (for goal-change and attempt-end events).
        fired: the run's disturbance events, ``(k, text)``.
    """
    dt = layout.scenario.model.dt
    valid = np.isfinite(d["t"])
    d = {key: np.asarray(v)[valid] for key, v in d.items()}
    N = int(valid.sum())
    if N == 0:
        return
    k = np.rint(d["t"] / dt).astype(np.int64)
    index = [rr.TimeColumn(SIM_TIME, duration=k * dt), rr.TimeColumn(STEP, sequence=k)]
    pose = d["pose"]
    flat = np.c_[pose[:, :2], np.zeros(N)]
    rec.send_columns(
        f"{ref.path}/robot",
        indexes=index,
        columns=rr.Transform3D.columns(translation=flat, quaternion=_yaw_quats(pose[:, 2])),
    )
    if N > 1:
        lifted = flat + np.array([0.0, 0.0, _Z_LINE])
        segments = np.stack([lifted[:-1], lifted[1:]], axis=1)
        rec.send_columns(
            f"{ref.path}/trajectory",
            indexes=[
                rr.TimeColumn(SIM_TIME, duration=k[1:] * dt),
                rr.TimeColumn(STEP, sequence=k[1:]),
            ],
            columns=rr.LineStrips3D.columns(strips=segments),
        )
    goal = d["goal"]
    change = np.r_[True, np.any(goal[1:] != goal[:-1], axis=1)]
    rec.send_columns(
        f"{ref.path}/goal",
        indexes=[
            rr.TimeColumn(SIM_TIME, duration=k[change] * dt),
            rr.TimeColumn(STEP, sequence=k[change]),
        ],
        columns=rr.Transform3D.columns(
            translation=np.c_[goal[change, :2], np.zeros(int(change.sum()))],
            quaternion=_yaw_quats(goal[change, 2]),
        ),
    )
    for entity, (_names, values) in plot_vectors(d, layout.eps(ref.vi)).items():
        m = values.shape[1]
        rec.send_columns(
            f"{ref.path}/plots/{entity}",
            indexes=index,
            columns=rr.Scalars.columns(scalars=values.reshape(-1)).partition(np.full(N, m)),
        )
    events = (
        attempt_events(rows, layout.scenario)
        + switch_events(k, d, layout.eps(ref.vi))
        + disturbance_events(fired)
    )
    _send_events(rec, f"{ref.path}/events", events, dt)


def log_sweep(rec: rr.RecordingStream, layout: Layout, rows: list[dict]) -> None:
    """J, t_conv and c_N of every run (not only the picked ones) against φ or the run index.

    One row per run that the variant ran (``runs_every`` thins some variants out), one
    value per goal attempt; t_conv is NaN (a gap) where an attempt did not converge.
    """
    if layout.n_runs < 2:
        return
    timeline, index = layout.sweep_index()
    n_goals = len(layout.scenario.model.goals)
    A = len(layout.scenario.goal_sequence())
    names = _sweep_names(layout)
    for vi, variant in enumerate(layout.scenario.variants):
        mine = [r for r in rows if r["variant"] == variant.name]
        runs = np.array(sorted({r["run"] for r in mine}), dtype=np.int64)
        if len(runs) == 0:
            continue
        at = {int(r): j for j, r in enumerate(runs)}
        values = {m: np.full((len(runs), A), np.nan) for m in ("J", "t_conv", "c_N")}
        for row in mine:
            a = (row["lap"] - 1) * n_goals + row["goal"] - 1
            for m, arr in values.items():
                arr[at[row["run"]], a] = np.nan if row[m] is None else row[m]
        for m, arr in values.items():
            path = f"sweep/{layout.slugs[vi]}/{m}"
            rec.log(path, rr.SeriesLines(names=_sweep_labels(m, variant.name, names)), static=True)
            rec.send_columns(
                path,
                indexes=[rr.TimeColumn(timeline, sequence=index[runs])],
                columns=rr.Scalars.columns(scalars=arr.reshape(-1)).partition(
                    np.full(len(runs), A)
                ),
            )


def _sweep_labels(metric: str, variant: str, attempts: list[str]) -> list[str]:
    """Legend names of one sweep entity: the variants share a panel, so each says its own."""
    return [f"{metric} {variant} {a}".strip() for a in attempts]


def _sweep_names(layout: Layout) -> list[str]:
    n_goals, laps = len(layout.scenario.model.goals), layout.scenario.model.laps
    if n_goals * laps == 1:
        return [""]
    return [
        f"z{g} lap {lap}" if laps > 1 else f"z{g}"
        for lap in range(1, laps + 1)
        for g in range(1, n_goals + 1)
    ]


# --------------------------------------------------------------------------- blueprint


def make_blueprint(
    layout: Layout, plots: dict[int, Iterable[str]], t_end: float | None = None
) -> rrb.Blueprint:
    """The viewer layout: the arena in 3D beside time-series tabs grouped like the figures.

    Left: a 3D view looking down on the arena (every robot, trajectory and goal frame;
    trajectories drawn up to the time cursor) above the event log. Right: one tab per
    run (at most :data:`MAX_RUN_TABS`, ordered run-major so that the variants of one seed
    sit side by side), each with the panels of :data:`PLOTS` that the run has, then a
    sweep tab (J, t_conv, c_N against φ) and the scenario text.

    Args:
        layout: the recording's layout.
        plots: per variant index, the plot entities its runs have.
        t_end: the longest run (s), the time axes' extent; default the longest a run can
            last (every goal attempt to its timeout).
    """
    # Every time axis shows the whole run (Rerun's default is a window around the cursor).
    if t_end is None:
        goals = len(layout.scenario.goal_sequence())
        t_end = max(goals * v.stop.timeout for v in layout.scenario.variants)
    whole = rrb.TimeAxis(
        view_range=rr.TimeRange(
            start=rr.TimeRangeBoundary.absolute(seconds=0.0),
            end=rr.TimeRangeBoundary.absolute(seconds=float(t_end)),
        )
    )
    h = layout.half_extent()
    world = rrb.Spatial3DView(
        name="arena",
        origin="/",
        contents=["+ /world/**", "+ /runs/**"],
        time_ranges=rrb.VisibleTimeRange(
            SIM_TIME,
            start=rrb.TimeRangeBoundary.infinite(),
            end=rrb.TimeRangeBoundary.cursor_relative(),
        ),
        eye_controls=rrb.EyeControls3D(
            position=(0.0, -0.5 * h, 2.3 * h), look_target=(0.0, 0.0, 0.0), eye_up=(0.0, 0.0, 1.0)
        ),
        line_grid=rrb.LineGrid3D(visible=True, spacing=0.25),
    )
    events = rrb.TextLogView(name="events", origin="/runs")
    tabs = []
    refs = sorted(layout.refs, key=lambda r: (r.run, r.vi))[:MAX_RUN_TABS]
    # Open on the first HAIC run: the controller whose story the panels tell.
    controllers = [layout.scenario.variants[r.vi].controller for r in refs]
    active = controllers.index("haic") if "haic" in controllers else 0
    for ref in refs:
        have = list(plots.get(ref.vi, ()))
        rows = []
        for row in (*_TAB_ROWS, tuple(e for e in have if e.startswith("ctrl_"))):
            views = [
                rrb.TimeSeriesView(
                    name=_PLOT_TITLES.get(e, e), origin=f"/{ref.path}/plots/{e}", axis_x=whole
                )
                for e in row
                if e in have
            ]
            if views:
                rows.append(rrb.Horizontal(*views))
        tabs.append(rrb.Vertical(*rows, name=f"{ref.variant} · run {ref.run}"))
    if layout.n_runs > 1:
        timeline, index = layout.sweep_index()
        unit = " (timeline 'phi', 0.01°)" if timeline == PHI else " (timeline 'run')"
        span = rrb.TimeAxis(
            view_range=rr.TimeRange(
                start=rr.TimeRangeBoundary.absolute(seq=int(index.min())),
                end=rr.TimeRangeBoundary.absolute(seq=int(index.max())),
            )
        )
        tabs.append(
            rrb.Horizontal(
                *[
                    rrb.TimeSeriesView(
                        name=f"{m} against {'φ' if timeline == PHI else 'run'}{unit}",
                        origin="/sweep",
                        contents=[f"+ /sweep/{s}/{m}" for s in layout.slugs],
                        axis_x=span,
                    )
                    for m in ("J", "t_conv", "c_N")
                ],
                name="sweep — Fig. 4-2, 4-3",
            )
        )
    tabs.append(rrb.TextDocumentView(name="scenario", origin="/scenario"))
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(world, events, row_shares=[3, 1]),
            rrb.Tabs(*tabs, active_tab=active),
            column_shares=[2, 3],
        ),
        rrb.TimePanel(timeline=SIM_TIME),
        collapse_panels=False,
    )


def expected_plots(scenario: Scenario, vi: int) -> list[str]:
    """The plot entities variant ``vi`` will have, known before it runs (for live streams).

    Built from the controller's ``signal_names`` (every controller class declares them)
    and, for MuJoCo, the plant's wheel and slip diagnostics.
    """
    from haic_mj.controllers.base import controller_class

    variant = scenario.variants[vi]
    signals = [s.name for s in controller_class(variant.controller).signal_specs]
    vec3 = {"mu", "mu_p", "mu_pp", "o_p"}
    fake = {key: np.zeros((1, 3)) for key in ("pose_goal_frame", "obs_goal_frame", "pose")}
    fake |= {"u": np.zeros((1, 2)), "c": np.zeros(1)}
    fake |= {
        f"ctrl.{s}": np.zeros((1, 3) if s in vec3 else 1) for s in signals if s not in ("o", "u")
    }
    if variant.plant.type == "mujoco":
        fake |= {f"plant.{k}": np.zeros(1) for k in (*_WHEELS, *_SLIP, "saturated", "warnings")}
    return list(plot_vectors(fake, _eps(variant)))


# --------------------------------------------------------------------------- streams


def new_stream() -> rr.RecordingStream:
    """A recording stream of its own (never Rerun's global one), without wall-clock timelines.

    ``log_time``/``log_tick`` are switched off: every row is placed on ``sim_time`` and
    ``step``, so a recording does not depend on how fast the machine was.
    """
    rec = rr.RecordingStream(APP_ID, recording_id=uuid.uuid4())
    rec.set_log_time_enabled(False)
    rec.set_log_tick_enabled(False)
    return rec


def _results_events(results: Results, vi: int) -> dict[int, list[tuple[int, str]]] | None:
    """Disturbance events of variant ``vi`` that ``results`` carry, by run; None if unknown.

    ``results.events`` holds the rows of events.csv (``variant, run, t, event``); items
    shaped like ``runner.Event`` (``k, run, text`` and a ``variant``) are read too. Results
    without an ``events`` attribute give None, and the caller simulates the runs again.
    """
    found = getattr(results, "events", None)
    if found is None:
        return None
    dt = results.scenario.model.dt
    name = results.scenario.variants[vi].name
    out: dict[int, list[tuple[int, str]]] = {}
    for e in found:
        if isinstance(e, dict):
            variant, run, k, text = e["variant"], e["run"], round(e["t"] / dt), e["event"]
        else:
            variant, run, k, text = getattr(e, "variant", name), e.run, e.k, e.text
        if variant in (vi, name):
            out.setdefault(int(run), []).append((int(k), str(text)))
    return out


def series_for(
    results: Results, vi: int, runs: np.ndarray
) -> tuple[dict[str, np.ndarray], dict[int, list[tuple[int, str]]]]:
    """The record.npz series of variant ``vi`` for ``runs``, and their disturbance events.

    Args:
        results: finished results; ``series[vi]`` rows are the variant's runs in order.
        vi: variant index.
        runs: run indices (a subset of the variant's runs), sorted.

    Returns:
        ``(series, events)``: name -> ``(len(runs), K, ...)``, and run -> ``[(k, text)]``.
        What the results do not hold is simulated again: a scenario with
        ``record.enabled: false`` (the 3602-run sweep) keeps no series, and results need
        not carry the disturbance events. :func:`runner.simulate_batch` is bitwise
        deterministic per run, whatever batch it is in, so a re-simulated run is exactly
        the run of runs.csv.
    """
    runs = np.asarray(runs, dtype=np.int64)
    variant = results.scenario.variants[vi]
    series = results.series[vi] if vi < len(results.series) else {}
    events = _results_events(results, vi)
    if len(runs) == 0:
        return {}, {}
    if series and (events is not None or not variant.disturbances):
        have = np.array(sorted({r["run"] for r in results.rows if r["variant"] == variant.name}))
        rows = np.searchsorted(have, runs)
        n_rows = len(next(iter(series.values())))
        if len(have) != n_rows or np.any(have[np.minimum(rows, len(have) - 1)] != runs):
            raise ValueError(f"variant {variant.name!r}: record.npz rows and runs.csv disagree")
        return {key: value[rows] for key, value in series.items()}, events or {}
    sc = results.scenario
    record = sc.model.record.model_copy(update={"enabled": True})
    rec_sc = sc.model_copy(update={"model": sc.model.model_copy(update={"record": record})})
    batch = simulate_batch(rec_sc, vi, runs)
    k_used = int(batch.lengths.max()) if len(batch.lengths) else 0
    fired: dict[int, list[tuple[int, str]]] = {}
    for e in getattr(batch, "events", ()):
        fired.setdefault(int(e.run), []).append((int(e.k), str(e.text)))
    return {key: value[:, :k_used] for key, value in batch.series.items()}, fired


def save_recording(path: str | Path, results: Results, picked: np.ndarray) -> list[str]:
    """Write the recording of finished ``results`` to ``path`` (an ``.rrd`` file).

    Args:
        path: the file to write (replaced if it exists).
        results: what :func:`runner.run_scenario` returned.
        picked: run indices that get their own subtree.

    Returns:
        Notes for the user (e.g. MuJoCo geoms left out), one line each.
    """
    layout = Layout(results.scenario, picked)
    mine = {vi: [ref for ref in layout.refs if ref.vi == vi] for vi in range(len(layout.slugs))}
    series, fired = {}, {}
    for vi, refs in mine.items():
        series[vi], fired[vi] = series_for(results, vi, [ref.run for ref in refs])
    plots = {}
    for vi, s in series.items():
        names = plot_vectors({key: v[0, :1] for key, v in s.items()}, layout.eps(vi)) if s else {}
        plots[vi] = {entity: n for entity, (n, _) in names.items()}
    rows: dict[tuple[str, int], list[dict]] = {}
    for row in results.rows:
        rows.setdefault((row["variant"], row["run"]), []).append(row)
    rec = new_stream()
    t_end = max((float(np.nanmax(s["t"])) for s in series.values() if s), default=None)
    rec.save(str(path), default_blueprint=make_blueprint(layout, plots, t_end))
    try:
        rec.send_recording_name(results.scenario.name)
        log_scene(rec, layout)
        for vi, refs in mine.items():
            for j, ref in enumerate(refs):
                log_run_static(rec, ref, layout.geoms[vi], plots[vi])
                if series[vi]:
                    run_d = {key: v[j] for key, v in series[vi].items()}
                    log_run_series(rec, layout, ref, run_d, rows.get((ref.variant, ref.run), []),
                                   fired[vi].get(ref.run, ()))  # fmt: skip
        log_sweep(rec, layout, results.rows)
        rec.flush()
    finally:
        rec.disconnect()
    return layout.notes


class SaveJob:
    """:func:`save_recording` on a background thread, so it overlaps other work.

    The results directory is written (numpy's zlib releases the GIL) while the recording is
    encoded (Rerun's encoder and file writer are native threads too); :meth:`finish`
    waits for it and re-raises anything that went wrong.

    Args:
        path: the ``.rrd`` file to write.
        results: finished results.
        picked: run indices that get their own subtree.
    """

    def __init__(self, path: str | Path, results: Results, picked: np.ndarray):
        import threading

        self._notes: list[str] = []
        self._error: BaseException | None = None
        self._thread = threading.Thread(
            target=self._run, args=(path, results, picked), name="rerun-save", daemon=True
        )
        self._thread.start()

    def _run(self, path, results, picked) -> None:
        try:
            self._notes = save_recording(path, results, picked)
        except BaseException as err:  # handed to the caller by finish()
            self._error = err

    def finish(self) -> list[str]:
        """Wait for the recording; returns its notes, or raises what the thread raised."""
        self._thread.join()
        if self._error is not None:
            raise self._error
        return self._notes


# --------------------------------------------------------------------------- live


class LiveObserver:
    """A :class:`runner.Observer` that streams each control period to a viewer.

    ``run_scenario(..., observer=...)`` calls it in-process, period by period; it only
    reads the arrays it is handed, so results are the same with and without it.

    Args:
        rec: an open stream (spawned viewer, ``connect_grpc`` or even a file).
        layout: which runs get a subtree.
    """

    def __init__(self, rec: rr.RecordingStream, layout: Layout):
        self.rec, self.layout = rec, layout
        self._refs = {(ref.vi, ref.run): ref for ref in layout.refs}
        self._sel: list[tuple[int, RunRef]] = []  # (row in the batch, run) of picked runs
        self._runs = np.zeros(0, dtype=np.int64)
        self._vi = 0
        self._k = 0
        self._prev: dict[int, dict[str, np.ndarray]] = {}
        self._attempt_start: dict[int, int] = {}
        self._sweep_rows: dict[tuple[int, int], list[dict]] = {}
        self._sweep_timeline, self._sweep_index = layout.sweep_index()
        self._n_attempts = len(layout.scenario.goal_sequence())
        if layout.n_runs > 1:
            names = _sweep_names(layout)
            for s, variant in zip(layout.slugs, layout.scenario.variants, strict=True):
                for m in ("J", "t_conv", "c_N"):
                    labels = _sweep_labels(m, variant.name, names)
                    rec.log(f"sweep/{s}/{m}", rr.SeriesLines(names=labels), static=True)

    def on_batch(self, scenario: Scenario, vi: int, runs: np.ndarray) -> None:
        """Start a batch: remember which of its rows are picked runs."""
        self._vi = vi
        self._sel = [
            (i, self._refs[(vi, int(r))]) for i, r in enumerate(runs) if (vi, int(r)) in self._refs
        ]
        self._prev = {}
        self._attempt_start = {}
        self._runs = np.asarray(runs)

    def on_period(self, k: int, frame: dict[str, np.ndarray], active: np.ndarray) -> None:
        """Log period ``k`` of every active picked run."""
        self._k = k
        live = [(i, ref) for i, ref in self._sel if active[i]]
        if not live:
            return
        rec, dt = self.rec, self.layout.scenario.model.dt
        rec.set_time(SIM_TIME, duration=k * dt)
        rec.set_time(STEP, sequence=k)
        rows = np.array([i for i, _ in live])
        sub = {key: np.asarray(v)[rows] for key, v in frame.items()}
        eps = self.layout.eps(self._vi)
        vectors = plot_vectors(sub, eps)
        for j, (i, ref) in enumerate(live):
            prev = self._prev.get(i)
            if prev is None:
                names = {e: n for e, (n, _) in vectors.items()}
                log_run_static(rec, ref, self.layout.geoms[self._vi], names)
            x, y, th = sub["pose"][j]
            rec.log(
                f"{ref.path}/robot",
                rr.Transform3D(translation=[x, y, 0.0], quaternion=_yaw_quats(th)),
            )
            if prev is not None:
                px, py, _ = prev["pose"]
                rec.log(
                    f"{ref.path}/trajectory",
                    rr.LineStrips3D([[[px, py, _Z_LINE], [x, y, _Z_LINE]]]),
                )
            goal = sub["goal"][j]
            if prev is None or np.any(prev["goal"] != goal):
                rec.log(
                    f"{ref.path}/goal",
                    rr.Transform3D(
                        translation=[goal[0], goal[1], 0.0], quaternion=_yaw_quats(goal[2])
                    ),
                )
            if prev is None or prev["attempt"] != sub["attempt"][j]:
                self._attempt_start[i] = k
                gx, gy, gth = goal
                a = int(sub["attempt"][j])
                n_goals = len(self.layout.scenario.model.goals)
                rec.log(
                    f"{ref.path}/events",
                    rr.TextLog(
                        f"goal z{a % n_goals + 1} (lap {a // n_goals + 1}): drive to x = {gx:.4g}, "
                        f"y = {gy:.4g}, θ = {math.degrees(gth):.4g}°",
                        level=rr.TextLogLevel.INFO,
                    ),
                )
            for entity, (_names, values) in vectors.items():
                rec.log(f"{ref.path}/plots/{entity}", rr.Scalars(values[j]))
            now = {key: v[j] for key, v in sub.items()}
            if prev is not None:
                pair = {
                    key: np.stack([prev[key], now[key]])
                    for key in ("ctrl.sigma_oT_inv", "ctrl.n", "ctrl.eps_eff")
                    if key in now
                }
                for _, level, text in switch_events(np.array([k - 1, k]), pair, eps):
                    rec.log(f"{ref.path}/events", rr.TextLog(text, level=level))
            self._prev[i] = now

    def on_event(self, k: int, run: int, text: str) -> None:
        """Log a disturbance that fired at period ``k`` in ``run`` (the runner's hook)."""
        ref = self._refs.get((self._vi, int(run)))
        if ref is not None:
            level, text = disturbance_events([(k, text)])[0][1:]
            dt = self.layout.scenario.model.dt
            _send_events(self.rec, f"{ref.path}/events", [(int(k), level, text)], dt)

    def on_attempt(self, rows: list[dict]) -> None:
        """Log convergence and the end of each attempt; a finished run's sweep point."""
        dt = self.layout.scenario.model.dt
        for row in rows:
            run = row["run"]
            ref = self._refs.get((self._vi, run))
            if ref is not None:
                i = int(np.flatnonzero(self._runs == run)[0])
                k0 = self._attempt_start.get(i, self._k - row["steps"] + 1)
                events = [_converged_event(row, k0, dt)] if row["converged"] else []
                events.append((self._k, _end_level(row), _end_text(row)))
                _send_events(self.rec, f"{ref.path}/events", events, dt)
            key = (self._vi, run)
            self._sweep_rows.setdefault(key, []).append(row)
            if len(self._sweep_rows[key]) == self._n_attempts or row["status"] != "ok":
                self._log_sweep_run(run, self._sweep_rows.pop(key))

    def _log_sweep_run(self, run: int, rows: list[dict]) -> None:
        if self.layout.n_runs < 2:
            return
        n_goals = len(self.layout.scenario.model.goals)
        for m in ("J", "t_conv", "c_N"):
            v = np.full(self._n_attempts, np.nan)
            for row in rows:
                a = (row["lap"] - 1) * n_goals + row["goal"] - 1
                v[a] = np.nan if row[m] is None else row[m]
            self.rec.send_columns(
                f"sweep/{self.layout.slugs[self._vi]}/{m}",
                indexes=[rr.TimeColumn(self._sweep_timeline, sequence=[self._sweep_index[run]])],
                columns=rr.Scalars.columns(scalars=v).partition([len(v)]),
            )


def open_live(
    scenario: Scenario, picked: np.ndarray, mode: str, url: str | None = None
) -> tuple[LiveObserver, list[str]]:
    """Open a live stream (``spawn`` a viewer, or ``connect`` to one) and its observer.

    Raises:
        ConnectionError: ``connect`` found no viewer at ``url`` (one line, for the CLI).
    """
    layout = Layout(scenario, picked)
    plots = {vi: expected_plots(scenario, vi) for vi in range(len(scenario.variants))}
    blueprint = make_blueprint(layout, plots)
    rec = new_stream()
    if mode == "spawn":
        rec.spawn(default_blueprint=blueprint)
    elif mode == "connect":
        rec.connect_grpc(url or DEFAULT_URL, default_blueprint=blueprint)
    else:
        raise ValueError(f"live mode must be 'spawn' or 'connect', got {mode!r}")
    rec.send_recording_name(scenario.name)
    log_scene(rec, layout)
    try:
        rec.flush(timeout_sec=10.0)
    except RuntimeError as err:
        rec.disconnect()
        what = (
            "the spawned viewer did not start (is there a display?)"
            if mode == "spawn"
            else f"no Rerun viewer reachable at {url or DEFAULT_URL} (start one with `rerun`)"
        )
        raise ConnectionError(f"--rerun {mode}: {what}; {err}") from None
    return LiveObserver(rec, layout), layout.notes


def close_live(observer: LiveObserver) -> None:
    """Flush what is still buffered and close the stream."""
    try:
        observer.rec.flush(timeout_sec=30.0)
    except RuntimeError:
        pass  # the viewer went away; the results directory is written regardless
    finally:
        observer.rec.disconnect()


# --------------------------------------------------------------------------- screenshots


def screenshot(
    rrd: str | Path, png: str | Path, *, at: float | None = None, port: int | None = None
) -> Path:
    """Render a saved recording in a headless viewer and write a PNG of the whole window.

    Uses Rerun's viewer-control client (``rerun.experimental.ViewerClient``): the native
    viewer runs without a window (it needs a Vulkan driver; Mesa's software ``lavapipe``,
    Debian package ``mesa-vulkan-drivers``, is enough), opens ``rrd`` with its default
    blueprint, and paints one frame into the PNG.

    Args:
        rrd: the recording.
        png: where to write the picture.
        at: ``sim_time`` (s) to put the time cursor at; default the end of the recording.
        port: gRPC port of the headless viewer; default a free one.
    """
    import socket
    import time

    from rerun.experimental import ViewerClient

    if port is None:
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
    viewer = ViewerClient.spawn(headless=True, port=port, hide_welcome_screen=True)
    try:
        viewer.open(str(Path(rrd).resolve()))
        deadline = time.monotonic() + 60.0
        while viewer.get_state().loading and time.monotonic() < deadline:
            time.sleep(0.2)
        state = viewer.get_state()
        if at is None:
            timelines = {t.name: t for rec in state.recordings for t in rec.timelines}
            end = timelines.get(SIM_TIME)
            at = end.end / 1e9 if end is not None else 0.0
        viewer.set_time(SIM_TIME, duration=float(at), play_state="paused")
        # Chunks reach the views on demand after the index has loaded: wait until two
        # frames a second apart are the same picture.
        data, previous = viewer.take_screenshot(), b""
        while data != previous and time.monotonic() < deadline:
            time.sleep(1.0)
            data, previous = viewer.take_screenshot(), data
    finally:
        viewer.quit()
    out = Path(png)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_bytes(data)
    return out
