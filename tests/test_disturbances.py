"""Every disturbance takes effect (issue: robustness), on the real plants."""

from __future__ import annotations

from typing import ClassVar

import numpy as np
import pytest

from haic_mj import SCENARIO_DIR
from haic_mj.disturbances.base import DisturbanceParams, WorldContext, WorldDisturbance
from haic_mj.disturbances.schedule import DisturbanceSchedule
from haic_mj.plants.mujoco import MujocoParams, MujocoRobot
from haic_mj.plants.unicycle import Unicycle
from haic_mj.runner.executors import run_scenario
from haic_mj.runner.rng import run_rng
from haic_mj.scenario import ScenarioError, from_mapping, load_scenario, typed_params
from haic_mj.sensors.faults import SensorFaults

Caster, Drivetrain, Friction, Kidnap, Push, SensorFault = (
    typed_params("disturbances", name)
    for name in ("caster", "drivetrain", "friction", "kidnap", "push", "sensor")
)

DT = 0.1
ALL = np.array([True])


def schedule(*specs, B=1):
    return DisturbanceSchedule(list(specs), [run_rng(0, r, 1) for r in range(B)], DT)


def drive(plant, sched, u, periods):
    """Step the plant under the schedule with a constant input; return poses per period."""
    poses = []
    goal = np.zeros((len(u), 3))
    for k in range(periods):
        sched.before_period(k, plant, goal, np.ones(len(u), bool))
        plant.apply(u, DT)
        poses.append(plant.pose)
    return np.array(poses)


def test_push_moves_the_robot_by_impulse_over_mass():
    # A nearly frictionless floor, so the floor takes back almost none of the momentum.
    plant = MujocoRobot(MujocoParams(floor_friction=1e-3, drivetrain_resistance=False))
    plant.reset(np.zeros((1, 3)))
    J = 1.0  # N·s sideways (the robot's y axis) in one period
    sched = schedule(Push(type="push", at=0.0, impulse=(0.0, J), duration=0.1, frame="robot"))
    poses = drive(plant, sched, np.zeros((1, 2)), 3)
    v = (poses[2, 0, 1] - poses[1, 0, 1]) / DT  # coasting speed right after the push
    assert v == pytest.approx(J / plant.facts.mass, rel=0.05)
    assert abs(poses[-1, 0, 0]) < 0.005


def test_low_friction_patch_raises_slip():
    def slip(patches):
        plant = MujocoRobot()
        plant.reset(np.zeros((1, 3)))
        sched = schedule(Friction(type="friction", patches=patches))
        sched.before_period(0, plant, np.zeros((1, 3)), ALL)
        plant.apply(np.array([[0.0, 0.0]]), DT)
        plant.apply(np.array([[1.0, 0.0]]), DT)  # full command from rest
        return plant.diagnostics["slip_left"][0], plant.diagnostics["slip_right"][0]

    base = slip([])
    icy = slip([{"center": (0.0, 0.0), "radius": 0.5, "friction": 0.05}])
    assert icy[0] > base[0] + 0.1 and icy[1] > base[1] + 0.1


def test_friction_scale_and_wheel_friction_change_only_their_run():
    plant = MujocoRobot()
    plant.reset(np.zeros((2, 3)))
    sched = schedule(Friction(type="friction", scale=0.05), B=2)
    sched.before_period(0, plant, np.zeros((2, 3)), np.array([True, False]))
    plant.apply(np.array([[1.0, 0.0], [1.0, 0.0]]), DT)
    d = plant.diagnostics
    assert d["slip_left"][0] > d["slip_left"][1] + 0.1


def test_weak_wheel_curves_a_straight_command():
    plant = MujocoRobot()
    plant.reset(np.zeros((1, 3)))
    sched = schedule(Drivetrain(type="drivetrain", gain=(1.0, 0.05)))  # right wheel weak
    poses = drive(plant, sched, np.array([[0.3, 0.0]]), 20)
    assert poses[-1, 0, 2] < -0.1  # turns right, towards the weak wheel


def test_drivetrain_deadband_stops_small_inputs():
    def distance(frictionloss):
        plant = MujocoRobot()
        plant.reset(np.zeros((1, 3)))
        sched = schedule(Drivetrain(type="drivetrain", frictionloss=frictionloss))
        return drive(plant, sched, np.array([[0.01, 0.0]]), 20)[-1, 0, 0]

    weak = distance((0.05, 0.05))
    assert weak > 0.015  # 2 s at 1 cm/s: ~2 cm with the model's deadband
    # 10x the breakaway torque: the servo (kv = 1 N·m·s/rad) cannot break it at 1 cm/s.
    # MuJoCo's frictionloss is a soft constraint, so the wheel still creeps a little.
    assert distance((0.5, 0.5)) < 0.2 * weak


def test_blocked_caster_resists_spinning():
    def spin(spec):
        plant = MujocoRobot()
        plant.reset(np.zeros((1, 3)))
        sched = schedule(*spec)
        return drive(plant, sched, np.array([[0.0, 1.0]]), 10)[-1, 0, 2]

    free = spin([])
    blocked = spin([Caster(type="caster", which="front", friction=1.0)])
    # The casters carry ~5 % of the weight (models/cody/README.md), so a jammed one
    # costs the strong wheel servos only a few percent of their spin rate.
    assert blocked < free - 0.02


@pytest.mark.parametrize("plant_cls", [Unicycle, MujocoRobot])
def test_kidnap_moves_the_robot_on_both_plants(plant_cls):
    plant = plant_cls()
    plant.reset(np.array([[0.2, 0.1, 0.0]]))
    sched = schedule(Kidnap(type="kidnap", at=0.3, offset=(0.5, -0.4, 1.0)))
    for k in range(3):
        sched.before_period(k, plant, np.zeros((1, 3)), ALL)
    assert np.allclose(plant.pose, [[0.2, 0.1, 0.0]], atol=1e-6)
    sched.before_period(3, plant, np.zeros((1, 3)), ALL)
    assert np.allclose(plant.pose, [[0.7, -0.3, 1.0]], atol=1e-6)


def _faults(**kw):
    return SensorFaults([SensorFault(type="sensor", **kw)], 1, [run_rng(0, 0, 2)], DT)


def test_dropout_holds_the_last_frame():
    f = _faults(at=1.0, dropout_prob=1.0)
    out = [f(k, np.array([[0.01 * k, 0.0, 0.0]]))[0][0, 0] for k in range(20)]
    assert out[:10] == pytest.approx([0.01 * k for k in range(10)])
    assert out[10:] == pytest.approx([0.09] * 10)


def test_latency_delays_by_the_set_periods():
    f = _faults(latency=3)
    out = [f(k, np.array([[float(k), 0.0, 0.0]]))[0][0, 0] for k in range(10)]
    assert out[3:] == [float(k - 3) for k in range(3, 10)]


def test_a_fraction_of_a_period_interpolates_the_frames():
    """latency 2.25: the frame 2.25 periods old, between those 2 and 3 periods old (θ the
    short way across ±π); the serialised value of a whole latency stays an int."""
    f = _faults(latency=2.25)
    theta = lambda k: float(np.angle(np.exp(1j * (np.pi - 0.4 + 0.1 * k))))  # noqa: E731
    out = np.array([f(k, np.array([[float(k), 0.0, theta(k)]]))[0][0] for k in range(10)])
    assert out[3:, 0] == pytest.approx([k - 2.25 for k in range(3, 10)])
    want = [np.angle(np.exp(1j * (np.pi - 0.4 + 0.1 * (k - 2.25)))) for k in range(3, 10)]
    assert out[3:, 2] == pytest.approx(want)  # crossing π at k = 6..7
    assert SensorFault(type="sensor", latency=3).model_dump()["latency"] == 3
    assert SensorFault(type="sensor", latency=2.25).model_dump()["latency"] == 2.25


def test_bias_outliers_and_noise():
    f = _faults(bias=(0.1, 0.0, 0.0))
    assert f(0, np.zeros((1, 3)))[0][0, 0] == pytest.approx(0.1)
    f = _faults(outlier_prob=0.2, outlier_size=1.0)
    hits = sum(len(f(k, np.zeros((1, 3)))[1]) for k in range(2000))
    assert hits == pytest.approx(400, rel=0.2)
    f = _faults(noise=1e-2)
    draws = np.array([f(k, np.zeros((1, 3)))[0][0] for k in range(4000)])
    assert draws.var(axis=0) == pytest.approx([1e-2] * 3, rel=0.1)
    assert abs(np.corrcoef(draws.T)[0, 1]) < 0.05  # dimensions are independent


def test_goal_change_mid_run_moves_the_target():
    sc = load_scenario(
        SCENARIO_DIR / "aic_limit.yaml",
        ["controllers=[{type: haic, params: {eps: 0.01}}]",
         "disturbances=[{type: goal_change, at: 5, goal: [0.5, -0.5, 1.0]}]",
         "stop.timeout=150"],
    )  # fmt: skip
    res = run_scenario(sc)
    assert len(res.rows) == 1
    pose = res.series[0]["pose"][0]
    last = pose[np.flatnonzero(~np.isnan(pose[:, 0]))[-1]]
    assert np.allclose(last[:2], [0.5, -0.5], atol=0.05)
    assert any("goal changed" in e["event"] for e in res.events)


def test_physics_disturbance_on_the_unicycle_is_a_validation_error():
    with pytest.raises(ScenarioError, match="needs the plant capability 'push'"):
        load_scenario(
            SCENARIO_DIR / "aic_limit.yaml", ["disturbances=[{type: push, force: [1, 0]}]"]
        )


def test_torque_limit_slows_the_spin_up():
    def speed_after(limit):
        plant = MujocoRobot()
        plant.reset(np.zeros((1, 3)))
        specs = [Drivetrain(type="drivetrain", torque_limit=limit)] if limit else []
        return drive(plant, schedule(*specs), np.array([[0.8, 0.0]]), 2)[-1, 0, 0]

    assert speed_after((0.05, 0.05)) < 0.5 * speed_after(None)


def test_runs_csv_slip_columns_see_a_slippery_floor():
    sc = load_scenario(
        SCENARIO_DIR / "robustness.yaml",
        # polar commands v = k_rho·rho at once: a step that the icy floor cannot transmit
        ["controllers=[{type: polar}]", "report.primary=null", "repeats=1", "stop.timeout=8",
         "starts={type: poses, poses: [[0, 0, 0]]}", "goals=[[0.5, 0.5, 0]]",
         "suite={nominal: {none: []}, floor: {hard: [{type: friction, scale: 0.05}]}}"],
    )  # fmt: skip
    nominal, icy = run_scenario(sc).rows
    assert icy["slip_left_peak"] > nominal["slip_left_peak"] + 0.1
    assert icy["slip_right_mean"] > nominal["slip_right_mean"]
    assert nominal["lateral_slip_peak"] >= 0.0
    uni = run_scenario(load_scenario(SCENARIO_DIR / "aic_limit.yaml", ["stop.timeout=2"])).rows[0]
    assert uni["slip_left_mean"] is None and uni["lateral_slip_peak"] is None


def test_two_sensor_faults_draw_independent_numbers():
    specs = [SensorFault(type="sensor", noise=1e-2), SensorFault(type="sensor", noise=1e-2)]
    f = SensorFaults(specs, 1, [run_rng(0, 0, 2)], DT)
    draws = np.array([f(k, np.zeros((1, 3)))[0][0, 0] for k in range(4000)])
    assert draws.var() == pytest.approx(2e-2, rel=0.1)  # variances add: not one shared draw


def test_sensor_fault_events_only_for_active_runs():
    f = SensorFaults(
        [SensorFault(type="sensor", outlier_prob=1.0, outlier_size=0.1)], 2,
        [run_rng(0, r, 2) for r in range(2)], DT,
    )  # fmt: skip
    _, events = f(0, np.zeros((2, 3)), np.array([True, False]))
    assert {i for i, _ in events} == {0}


def test_patches_keep_per_tyre_friction_outside_them():
    plant = MujocoRobot()
    plant.reset(np.zeros((1, 3)))
    plant.set_wheel_friction(0, 0.05, 0.05)
    plant.set_friction_patches(0, [(5.0, 5.0, 0.1, 0.5)])  # far away
    plant.apply(np.zeros((1, 2)), DT)
    m = plant._models[0]
    assert m.geom_friction[m.geom("left_tire").id, 0] == pytest.approx(0.05)


def test_end_pose_follows_a_late_kidnap_while_x_N_freezes_at_convergence():
    sc = load_scenario(
        SCENARIO_DIR / "aic_limit.yaml",
        ["controllers=[{type: haic, params: {eps: 0.01}}]", "starts.poses=[[0.0, 0.0, 0.0]]",
         "disturbances=[{type: kidnap, at: 5, offset: [0.3, 0, 0]}]", "stop.timeout=8"],
    )  # fmt: skip
    (row,) = run_scenario(sc).rows
    assert row["converged"] and row["t_conv"] == 0.0 and row["x_N"] == 0.0
    assert row["x_end"] > 0.1


class StepParams(DisturbanceParams):
    """Moves the robot ``dx`` along global x."""

    dx: float = 0.2


class Step(WorldDisturbance):
    """An out-of-tree world disturbance, written against the contract of base.py only."""

    Params = StepParams
    ticks: ClassVar[list[int]] = []  # periods this class's tick saw (class-wide: the test reads it)

    def fire(self, ctx: WorldContext, idx: np.ndarray) -> None:
        pose = ctx.plant.pose
        pose[idx, 0] += self.params.dx
        mask = np.zeros(len(pose), dtype=bool)
        mask[idx] = True
        ctx.plant.set_pose(mask, pose)
        for i in idx:
            ctx.event(i, f"stepped {self.params.dx} m at k={ctx.k}")

    def tick(self, ctx: WorldContext) -> None:
        Step.ticks.append(ctx.k)


class Windy(Step):
    requires = frozenset({"wind"})


def _mapping(dist: dict) -> dict:
    return {
        "description": "a plugin disturbance on the unicycle",
        "plant": {"type": "unicycle"},
        "dt": 0.1,
        "controllers": [{"type": "polar"}],
        "starts": {"type": "poses", "poses": [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]},
        "goals": [[0.0, 0.0, 0.0]],
        "stop": {"rule": "duration", "timeout": 1.0},
        "record": {"enabled": True},
        "disturbances": [dist],
    }


def test_a_world_disturbance_from_a_dotted_path_fires_through_a_scenario():
    Step.ticks.clear()
    sc = from_mapping(_mapping({"type": f"{__name__}:Step", "at": 0.5, "dx": 0.3}))
    res = run_scenario(sc)
    assert [e["event"] for e in res.events] == ["stepped 0.3 m at k=5"] * 2
    assert sorted(e["run"] for e in res.events) == [0, 1]
    x = res.series[0]["pose"][:, :, 0]
    assert np.all(x[:, :5] == 0.0) and np.all(x[:, 5] == pytest.approx(0.3))
    # Each entry ticks in every period after the one it fired in, once per batch.
    ticks = sorted(set(Step.ticks))
    assert ticks == list(range(6, 10)) and len(Step.ticks) % len(ticks) == 0


def test_a_dotted_world_disturbance_needing_a_missing_capability_is_rejected():
    with pytest.raises(ScenarioError, match="needs the plant capability 'wind'"):
        from_mapping(_mapping({"type": f"{__name__}:Windy"}))


def _fired_texts(plant, *specs, periods=3):
    """The event texts of one run under ``specs``, in firing order."""
    sched, texts = schedule(*specs), []
    for k in range(periods):
        _, evs = sched.before_period(k, plant, np.zeros((1, 3)), ALL)
        texts += [text for _, text in evs]
        plant.apply(np.zeros((1, 2)), DT)
    return texts


def test_event_texts_are_plain_numbers_with_units():
    """events.csv says each disturbance in numbers and units, never a numpy repr."""
    plant = MujocoRobot()
    plant.reset(np.array([[0.5, 0.5, np.pi / 2]]))
    texts = _fired_texts(
        plant,
        Kidnap(type="kidnap", at=0.0, offset=(0.3, 0.0, 0.0)),
        Push(type="push", at=0.0, force=(25.0, 0.0), duration=0.2, frame="robot"),
        Friction(type="friction", at=0.1, scale=0.5,
                 patches=[{"center": (1.0, 0.0), "radius": 0.3, "friction": 0.1}]),
        Drivetrain(type="drivetrain", at=0.2, frictionloss=(0.5, 0.5)),
        Caster(type="caster", at=0.2, friction=0.5),
    )  # fmt: skip
    assert texts == [
        "kidnapped from (0.5 m, 0.5 m, 1.571 rad) to (0.8 m, 0.5 m, 1.571 rad)",
        "push (0, 25) N for 0.2 s",
        "friction: floor μ × 0.5, patch μ 0.1 within 0.3 m of (1, 0) m",
        "drivetrain: deadband (0.5, 0.5) N·m",
        "caster: front caster blocked, μ 0.5",
    ]
    assert not any("np." in t or "float64" in t for t in texts)


def test_components_declare_their_marks():
    """Each disturbance says what a viewer draws of it, from the run's track alone."""
    from haic_mj import registry
    from haic_mj.disturbances.base import Track

    k = np.arange(6)
    pose = np.zeros((6, 3))
    pose[:, 0] = np.where(k >= 3, 0.8, 0.1 * k)  # kidnapped at period 3
    pose[:, 2] = np.pi / 2
    track = Track(k, pose, pose)

    def marks(spec):
        return registry.get("disturbances", spec.type)(spec, DT).marks(track)

    (push,) = marks(Push(type="push", at=0.1, force=(25.0, 0.0), duration=0.2, frame="robot"))
    assert (push.kind, push.label, push.k0, push.k1) == ("arrow", "push 25 N", 1, 3)
    assert np.allclose(push.vector, (0.0, 25.0))  # robot frame, heading π/2
    (jump,) = marks(Kidnap(type="kidnap", at=0.3, offset=(0.3, 0.0, 0.0)))
    assert jump.kind == "jump" and np.allclose(jump.points, [(0.2, 0.0), (0.8, 0.0)])
    assert jump.label == "kidnap 0.6 m"
    patch = {"center": (1.0, 0.0), "radius": 0.3, "friction": 0.1}
    disc, floor, tyres = marks(Friction(type="friction", patches=[patch], scale=0.5,
                                        wheels=(0.3, None)))  # fmt: skip
    assert (disc.kind, disc.label, disc.radius, disc.points) == ("disc", "μ 0.1", 0.3, ((1, 0),))
    assert (floor.kind, floor.label) == ("floor", "floor μ × 0.5")
    assert (tyres.kind, tyres.label) == ("badge", "tyre μ (0.3, unchanged)")
    (badge,) = marks(Drivetrain(type="drivetrain", at=0.2, gain=(1.0, 0.5)))
    assert (badge.kind, badge.label, badge.k0) == ("badge", "drivetrain: gain × (1, 0.5)", 2)
    (trace,) = marks(SensorFault(type="sensor", at=0.4, until=0.7, noise=0.01))
    assert (trace.kind, trace.k0, trace.k1) == ("trace", 4, 7)  # on while at <= t < until
    assert "noise variance 0.01 m² or rad²" in trace.label
    (open_ended,) = marks(SensorFault(type="sensor", at=0.4, latency=2))
    assert open_ended.k1 is None and "latency 2 periods" in open_ended.label
    assert marks(Kidnap(type="kidnap", at=9.0)) == []  # the run ended before it fired
