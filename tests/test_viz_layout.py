"""The recording's layout, geometry and events, without Rerun: built from declarations.

Nothing here imports ``rerun`` (a test checks that these modules never do) and nothing
simulates beyond one tiny batch: the panels, series and event texts are plain data.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import pytest

from haic_mj import registry
from haic_mj.controllers.base import Controller
from haic_mj.frames import quat_matrix, quat_yaw, xyzw, yaw_quat
from haic_mj.params import ControllerParams, StrictModel
from haic_mj.plants.base import Plant
from haic_mj.registry import controller_class
from haic_mj.runner.loop import replay
from haic_mj.scenario import from_mapping
from haic_mj.signals import Panel, SignalSpec
from haic_mj.viz import slug
from haic_mj.viz.events import attempt_events, change_events, disturbance_events
from haic_mj.viz.geometry import scene_geoms, shape, shapes
from haic_mj.viz.layout import Layout, build_panels, event_series


def groups(panels) -> list[str]:
    return [p.group for p in panels]


def by_group(panels) -> dict:
    return {p.group: p for p in panels}


# ----------------------------------------------------------------------------- built-ins


def test_haic_on_mujoco_has_the_thesis_panels():
    haic = controller_class("haic")
    panels = build_panels(haic, haic.Params(eps=0.02), registry.get("plants", "mujoco"))
    # the slip ratios and the lateral speed (m/s) are on panels of their own (issue 24)
    assert groups(panels) == ["pose", "input", "cost", "mu_x", "mu_y", "mu_theta", "top", "n",
                              "switch", "free_energy", "wheels", "slip", "slip_m_s", "plant",
                              "plant_m_s"]  # fmt: skip
    p = by_group(panels)
    assert p["slip"].names == ["slip_left", "slip_right"]
    assert p["slip_m_s"].legend == ["lateral_slip (m/s)"] and "[m/s]" in p["slip_m_s"].title
    assert p["input"].legend == ["v (m/s)", "ω (rad/s)"]
    assert p["pose"].legend == ["x (m)", "y (m)", "θ (rad)"]
    assert [s.source for s in panels].count("loop") == 3  # no obs: overlaid beside μ
    assert p["n"].names[-1] == "ε" and p["n"].lines[0].value == 0.02  # reference_lines()
    assert {"θ", "μ_r", "o_T"} <= set(p["top"].names)  # θ overlaid from the loop's pose
    assert p["top"].title.startswith("top layer")  # the declared Panel's title
    assert p["wheels"].names == ["left", "right"]
    keys = {s.key for panel in panels for s in panel.series}
    assert "ctrl.o" not in keys and "ctrl.u" not in keys  # record=False: not plotted
    assert "pose_goal_frame" in keys and "plant.slip_left" in keys


def test_each_controller_gets_the_panels_it_declares():
    unicycle = registry.get("plants", "unicycle")
    aic = groups(build_panels(controller_class("aic"), None, unicycle))
    assert aic == ["pose", "input", "cost", "mu_x", "mu_y", "mu_theta", "free_energy"]
    polar = by_group(build_panels(controller_class("polar"), None, unicycle))
    assert list(polar) == ["pose", "input", "cost", "obs", "polar"]
    assert polar["polar"].names == ["ρ", "α", "β", "reversing"]
    mpc = groups(build_panels(controller_class("mpc"), None, unicycle))
    assert mpc == ["pose", "input", "cost", "obs", "solver", "cost_mpc"]


# ----------------------------------------------------------------------------- a new one


class MineParams(ControllerParams):
    gain: float = 0.5


class Mine(Controller):
    """A controller this project does not ship: drives straight, reports two signals."""

    Params: ClassVar[type] = MineParams
    batched: ClassVar[bool] = True
    signal_specs: ClassVar[tuple[SignalSpec, ...]] = (
        SignalSpec("speed", (), "m/s", group="mine", labels=("v_mine",)),
        SignalSpec("mode", (), "", group="mine", labels=("mode",)),
        SignalSpec("u", (2,), "m/s, rad/s", record=False),
    )
    panels: ClassVar[tuple[Panel, ...]] = (Panel("mine", "my controller"),)
    event_signals: ClassVar[tuple[str, ...]] = ("mode",)

    def __init__(self, params: MineParams | None = None) -> None:
        self.params = params or MineParams()
        self._k = 0

    def reset(self, obs) -> None:
        self._k = 0
        self._b = len(obs.pose)

    def step(self, obs) -> np.ndarray:
        self._k += 1
        u = np.zeros((self._b, 2))
        u[:, 0] = self.params.gain
        self._signals = {
            "speed": u[:, 0].copy(),
            "mode": np.full(self._b, float(self._k >= 3)),
            "u": u,
        }
        return u

    def signals(self) -> dict[str, np.ndarray]:
        return self._signals


MINE = {
    "description": "a plugin controller",
    "plant": {"type": "unicycle"},
    "dt": 0.1,
    "controllers": [{"type": f"{__name__}:Mine", "params": {"gain": 0.25}}],
    "starts": {"type": "poses", "poses": [[0.5, 0.0, 0.0], [0.0, 0.5, 0.0]]},
    "goals": [[0, 0, 0]],
    "stop": {"rule": "duration", "timeout": 0.5, "hold": 0.2},
}


def test_a_new_controller_gets_its_own_panel_with_no_edit_in_haic_mj():
    scenario = from_mapping(MINE)
    layout = Layout(scenario, np.array([1]))
    plots = layout.plots[0]
    panels = by_group(plots.panels)
    assert list(panels) == ["pose", "input", "cost", "obs", "mine"]
    assert panels["mine"].title == "my controller"
    assert panels["mine"].names == ["v_mine", "mode"]
    assert [r.path for r in layout.refs] == [f"runs/{slug(scenario.variants[0].name)}/1"]
    assert layout.tabs(12) == (layout.refs, 0)

    batch = replay(scenario, 0, np.array([1]))  # the tiny batch: one run, five periods
    d = {key: v[0] for key, v in batch.series.items()}
    n = int(np.isfinite(d["t"]).sum())
    values = panels["mine"].values(d, len(d["t"]))[:n]
    np.testing.assert_array_equal(values[:, 0], np.full(n, 0.25))
    np.testing.assert_array_equal(values[:, 1], d["ctrl.mode"][:n])
    np.testing.assert_array_equal(panels["pose"].values(d, len(d["t"])), d["pose_goal_frame"])

    k = np.arange(n)
    (event,) = change_events(k, {key: v[:n] for key, v in d.items()}, plots.events,
                             plots.event_group)  # fmt: skip
    assert event == (2, "DEBUG", "mine: mode 0 → 1")


def test_missing_keys_are_gaps_and_bad_declarations_are_named():
    panel = by_group(build_panels(Mine))["mine"]
    values = panel.values({"ctrl.speed": np.ones(4)}, 4)
    assert values.shape == (4, 2) and np.isnan(values[:, 1]).all()

    class Bad(Mine):
        signal_specs = (SignalSpec("v", (3,), group=("a", "b")),)

    with pytest.raises(ValueError, match="'v'"):
        build_panels(Bad)

    class Unknown(Mine):
        event_signals = ("nope",)

    with pytest.raises(ValueError, match="'nope'"):
        event_series(Unknown)


# ----------------------------------------------------------------------------- events


def test_attempt_events_follow_runs_csv():
    goals = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, np.pi / 2]])
    rows = [
        {"lap": 1, "goal": 2, "steps": 5, "converged": False, "t_conv": None, "status": "ok",
         "J": 2.0, "c_N": 0.1, "settled": None, "reached": False},
        {"lap": 1, "goal": 1, "steps": 10, "converged": True, "t_conv": 0.4, "status": "ok",
         "J": 1.0, "c_N": 0.01, "settled": True, "reached": True},
    ]  # fmt: skip
    events = attempt_events(rows, goals, 2, 0.1)
    assert [(k, level) for k, level, _ in events] == [
        (0, "INFO"), (4, "INFO"), (9, "INFO"), (10, "INFO"), (14, "WARN")
    ]  # fmt: skip
    assert events[3][2].startswith("goal z2 (lap 1): drive to x = 0, y = 1, θ = 90°")
    assert "not converged" in events[4][2] and "not reached" in events[4][2]
    assert disturbance_events([(3, "kidnap")]) == [(3, "WARN", "disturbance: kidnap")]


def test_haic_switch_events_come_from_its_declared_signals():
    plots = event_series(controller_class("haic"))
    assert [s.key for s in plots] == ["ctrl.sigma_oT_inv", "ctrl.sigma_mur_inv"]
    d = {"ctrl.sigma_oT_inv": np.array([1.0, 1.0, 0.0, np.nan, 1.0]),
         "ctrl.sigma_mur_inv": np.array([0.0, 0.0, 1.0, np.nan, 0.0])}  # fmt: skip
    events = change_events(np.array([0, 1, 2, 3, 4]) * 10, d, plots, "switch")
    assert events == [(20, "DEBUG", "switch: σ_oT⁻¹ 1 → 0, σ_μr⁻¹ 0 → 1")]  # NaN: no event
    assert event_series(controller_class("aic")) == ()


# ----------------------------------------------------------------------------- geometry


def test_shapes_from_geom_descriptions():
    q = yaw_quat(np.pi / 2)  # (w, x, y, z)
    base = {"pos": [1.0, 2.0, 0.5], "quat": list(q), "rgba": [1, 0, 0, 1], "group": 2}
    capsule = shape({**base, "type": "capsule", "size": [0.1, 0.3, 0]}, "c")
    assert capsule.kind == "capsule" and capsule.length == pytest.approx(0.6)
    np.testing.assert_allclose(capsule.centre, [1.0, 2.0, 0.2])  # starts 0.3 below the centre
    np.testing.assert_allclose(capsule.quat, xyzw(q))
    assert list(capsule.colour) == [255, 0, 0, 255]
    sphere = shape({**base, "type": "sphere", "size": [0.2, 0, 0]}, "s")
    np.testing.assert_allclose(sphere.half_sizes, [0.2, 0.2, 0.2])
    mesh = shape({**base, "type": "mesh", "size": [0, 0, 0], "vertices": [[1, 0, 0]],
                  "faces": [[0, 0, 0]]}, "m")  # fmt: skip
    np.testing.assert_allclose(mesh.vertices, [[1.0, 3.0, 0.5]])  # rotated by 90°, moved
    assert shape({**base, "type": "plane", "size": [1, 1, 1]}, "p") is None
    geoms = [
        {**base, "type": "box", "size": [1, 1, 1], "frame": "world", "name": "wall a"},
        {**base, "type": "box", "size": [1, 1, 1], "frame": "world", "name": "", "group": 3},
        {**base, "type": "box", "size": [1, 1, 1], "frame": "robot", "name": ""},
    ]
    assert [s.name for s in shapes(geoms, "world")] == ["wall_a"]  # collision copy left out
    assert [s.name for s in shapes(geoms, "robot")] == ["geom_2"]


class _NoSceneParams(StrictModel):
    pass


class NoScene(Plant):
    """A plant class whose scene cannot be described (its Params a pydantic model, as the
    registry's contract check requires of every plant)."""

    Params = _NoSceneParams
    batched = True
    capabilities = frozenset()
    diagnostic_specs = ()

    @classmethod
    def from_params(cls, params): ...

    @classmethod
    def scene_geoms(cls, params):
        raise OSError("scene.xml: no such file")

    def reset(self, pose0): ...

    def apply(self, u, T): ...

    def set_pose(self, mask, pose): ...


@dataclass
class _PlantSection:
    type: str


def test_scene_geoms_are_asked_of_the_plant_class():
    assert scene_geoms(_PlantSection("unicycle")) == (None, None)  # no scene_geoms: a box
    geoms, note = scene_geoms(_PlantSection(f"{__name__}:NoScene"))
    assert geoms is None and "no such file" in note


def test_quaternion_helpers():
    theta = np.array([0.0, 0.3, -2.5, np.pi])
    q = yaw_quat(theta)
    np.testing.assert_allclose(np.linalg.norm(q, axis=-1), 1.0)
    np.testing.assert_allclose(quat_yaw(q), theta, atol=1e-15)
    R = quat_matrix(q[1])
    np.testing.assert_allclose(R[:2, :2], [[np.cos(0.3), -np.sin(0.3)],
                                           [np.sin(0.3), np.cos(0.3)]])  # fmt: skip
    assert quat_matrix(q).shape == (4, 3, 3)
    np.testing.assert_array_equal(xyzw(q)[:, 3], q[:, 0])
