"""The Cody MuJoCo model and the MujocoRobot plant, on real physics (no mocks).

Menagerie's ``model_test.py`` (every model folder has its README, LICENSE and CHANGELOG,
every scene compiles, random control raises no warning), the analytic differential-drive
checks (straight at ``v = r ω_w``, spin in place at ``2 r ω_w / b``), wheel slip on a
slippery floor, and the plant contract: (v, ω) tracking at T = 0.1 s, whole-step control
periods, reset and kidnap poses. The models are read where the package ships them
(:data:`haic_mj.MODEL_DIR`), as an installed wheel reads them.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from haic_mj import MODEL_DIR
from haic_mj import constants as C
from haic_mj.plants.mujoco import MujocoParams, MujocoRobot

#: Thesis (5-1) goal poses, global (x, y, θ).
GOALS = np.array(
    [
        [-0.5, -0.5, np.pi],
        [0.5, 0.5, 0.0],
        [0.5, -0.5, np.pi / 2],
        [-0.5, 0.5, -np.pi / 2],
        [0.0, 0.0, 0.0],
    ]
)
#: Wheel-speed command (rad/s) of the analytic checks: 0.5 m/s at the rim.
WHEEL_SPEED = 10.0
SPIN_UP = 1.0  # s before measuring, so the servo and the contacts are at steady state
MEASURE = 1.0  # s of steady-state driving that is measured

ALL_XML = sorted(MODEL_DIR.glob("*/*.xml"))
MODEL_FOLDERS = sorted(p for p in MODEL_DIR.iterdir() if p.is_dir())
#: What every model folder holds (MuJoCo Menagerie's rule, plus the scene we load).
FOLDER_FILES = ("README.md", "LICENSE", "CHANGELOG.md", "scene.xml")


def _yaw(q: np.ndarray) -> float:
    w, x, y, z = q
    return float(np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))


def _total_warnings(d: mujoco.MjData) -> int:
    return sum(int(w.number) for w in d.warning)


@pytest.fixture(scope="module")
def robot() -> MujocoRobot:
    """A default plant: its model is compiled once and read-only in the tests below."""
    return MujocoRobot()


def _drive_wheels(robot: MujocoRobot, w_left: float, w_right: float) -> dict[str, float]:
    """Hold wheel-speed commands on the raw model; measure steady speed and yaw rate."""
    m = robot.model
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key(C.HOME_KEY).id)
    d.ctrl[m.actuator(C.LEFT_WHEEL_ACTUATOR).id] = w_left
    d.ctrl[m.actuator(C.RIGHT_WHEEL_ACTUATOR).id] = w_right
    mujoco.mj_step(m, d, round(SPIN_UP / m.opt.timestep))
    pos, quat = d.sensor(C.MOCAP_POS_SENSOR), d.sensor(C.MOCAP_QUAT_SENSOR)
    lvel, rvel = d.sensor(C.LEFT_WHEEL_VEL_SENSOR), d.sensor(C.RIGHT_WHEEL_VEL_SENSOR)
    n = round(MEASURE / m.opt.timestep)
    p0 = pos.data[:2].copy()
    yaws, wl, wr = [_yaw(quat.data)], [], []
    for _ in range(n):
        mujoco.mj_step(m, d)
        yaws.append(_yaw(quat.data))
        wl.append(lvel.data[0])
        wr.append(rvel.data[0])
    yaws = np.unwrap(yaws)
    return {
        "speed": float(np.linalg.norm(pos.data[:2] - p0)) / MEASURE,
        "yaw_rate": float(yaws[-1] - yaws[0]) / MEASURE,
        "w_left": float(np.mean(wl)),
        "w_right": float(np.mean(wr)),
        "warnings": _total_warnings(d),
    }


# --- the model -----------------------------------------------------------------------
@pytest.mark.parametrize(
    "path", ALL_XML, ids=[p.relative_to(MODEL_DIR).as_posix() for p in ALL_XML]
)
def test_every_model_compiles(path):
    model = mujoco.MjModel.from_xml_path(str(path))
    assert model.nbody > 1


@pytest.mark.parametrize("folder", MODEL_FOLDERS, ids=[p.name for p in MODEL_FOLDERS])
def test_every_model_folder_is_complete(folder):
    """README, LICENSE, CHANGELOG and a scene that compiles, in every model folder."""
    missing = [name for name in FOLDER_FILES if not (folder / name).is_file()]
    assert not missing, f"{folder.name}: missing {', '.join(missing)}"
    assert "MIT" in (folder / "LICENSE").read_text().splitlines()[0]
    model = mujoco.MjModel.from_xml_path(str(folder / "scene.xml"))
    assert model.nbody > 1


def test_shipped_models_are_found_from_anywhere(tmp_path, monkeypatch):
    """A relative scene resolves from the working directory, else from the shipped models."""
    monkeypatch.chdir(tmp_path)
    for scene in ("models/cody/scene.xml", "cody/scene.xml"):
        assert MujocoRobot(MujocoParams(scene=scene)).model.nbody == 4
    with pytest.raises(FileNotFoundError, match="not found"):
        MujocoRobot(MujocoParams(scene="models/cody/nothing.xml"))


def test_scenes_exist():
    assert C.CODY_SCENE_XML in ALL_XML and C.CODY_XML in ALL_XML


def test_counts_are_pinned(robot):
    """A change of the model's structure must be deliberate (and update README.md)."""
    m = robot.model
    assert (m.nbody, m.njnt, m.nu, m.nsensor) == (4, 3, 2, 4)  # world, chassis, 2 wheels
    assert (m.nq, m.nv) == (9, 8)  # free joint 7/6 + two hinges
    assert m.nkey == 1


def test_geometry_read_from_model(robot):
    """r and b come from the MJCF (README table); the period is 50 physics steps."""
    assert robot.facts.wheel_radius == pytest.approx(0.05)
    assert robot.facts.track_width == pytest.approx(0.27)
    assert robot.facts.substeps(0.1) == 50


def test_random_control_raises_no_warning(robot):
    """1 s of uniformly random wheel commands, a new one every physics step."""
    m = robot.model
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key(C.HOME_KEY).id)
    rng = np.random.default_rng(0)
    lo, hi = m.actuator_ctrlrange[:, 0], m.actuator_ctrlrange[:, 1]
    for _ in range(round(1.0 / m.opt.timestep)):
        d.ctrl[:] = rng.uniform(lo, hi)
        mujoco.mj_step(m, d)
    assert _total_warnings(d) == 0
    assert np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))


def test_equal_wheel_speeds_drive_straight(robot):
    r = robot.facts.wheel_radius
    out = _drive_wheels(robot, WHEEL_SPEED, WHEEL_SPEED)
    w_meas = 0.5 * (out["w_left"] + out["w_right"])
    assert out["speed"] == pytest.approx(r * w_meas, rel=0.02)  # kinematics
    assert out["speed"] == pytest.approx(r * WHEEL_SPEED, rel=0.02)  # and the servo tracks
    assert abs(out["yaw_rate"]) < 1e-6
    assert out["warnings"] == 0


def test_opposite_wheel_speeds_spin_in_place(robot):
    r, b = robot.facts.wheel_radius, robot.facts.track_width
    out = _drive_wheels(robot, -WHEEL_SPEED, WHEEL_SPEED)
    w_meas = 0.5 * (out["w_right"] - out["w_left"])
    assert out["yaw_rate"] == pytest.approx(2 * r * w_meas / b, rel=0.02)
    assert out["yaw_rate"] == pytest.approx(2 * r * WHEEL_SPEED / b, rel=0.02)
    assert out["speed"] < 1e-4  # the axle midpoint stays put
    assert out["warnings"] == 0


def _full_throttle_slip(floor_friction: float | None) -> np.ndarray:
    """Longitudinal slip (mean of both wheels) per period over 1 s of full command from rest."""
    plant = MujocoRobot(MujocoParams(floor_friction=floor_friction))
    plant.reset(np.zeros((1, 3)))
    u = np.array([[plant.facts.wheel_radius * plant.facts.wheel_speed_limit[1], 0.0]])
    slips = []
    for _ in range(10):
        plant.apply(u, 0.1)
        diag = plant.diagnostics
        slips.append(0.5 * (diag["slip_left"][0] + diag["slip_right"][0]))
    assert plant.ok.all()
    return np.array(slips)


def test_wheels_slip_on_a_slippery_floor():
    assert _full_throttle_slip(0.05).mean() > 0.10
    # The default floor grips: the wheels spin only at the start, then roll.
    assert np.abs(_full_throttle_slip(None)[5:]).max() < 0.02


# --- the plant -----------------------------------------------------------------------
def test_plant_tracks_v_and_omega():
    """u = (0.3 m/s, 0.5 rad/s) at T = 0.1 s: speed and yaw rate within 3 % after 1 s."""
    plant = MujocoRobot()
    plant.reset(np.zeros((1, 3)))
    v, w = 0.3, 0.5
    poses = []
    for _ in range(30):
        plant.apply(np.array([[v, w]]), 0.1)
        poses.append(plant.pose[0])
    poses = np.array(poses[9:])  # from t = 1 s to 3 s
    dt = 0.1 * (len(poses) - 1)
    speed = np.linalg.norm(np.diff(poses[:, :2], axis=0), axis=1).sum() / dt
    yaw_rate = np.diff(np.unwrap(poses[:, 2])).sum() / dt
    assert speed == pytest.approx(v, rel=0.03)
    assert yaw_rate == pytest.approx(w, rel=0.03)
    diag = plant.diagnostics
    assert set(diag) >= {"slip_left", "slip_right", "lateral_slip", "wheel_speed_left", "warnings"}
    assert all(a.shape == (1,) and a.dtype == float for a in diag.values())
    assert abs(diag["slip_left"][0]) < 0.02 and abs(diag["slip_right"][0]) < 0.02
    assert diag["lateral_slip"][0] < 0.01
    assert diag["warnings"][0] == 0 and plant.ok.all() and plant.warnings(0) == []


def test_diagnostics_cover_every_substep():
    """Wheel speeds averaged over all 50 substeps of a period, read against a plain
    ``mj_step`` loop on a copy of the run (a subsample would differ from rest)."""
    plant = MujocoRobot()
    plant.reset(np.zeros((1, 3)))
    u = np.array([[plant.facts.wheel_radius * plant.facts.wheel_speed_limit[1], 0.0]])  # from rest
    m, d = plant.model, plant.data[0]
    twin = mujoco.MjData(m)
    spec = mujoco.mjtState.mjSTATE_INTEGRATION  # state, inputs and warm start
    state = np.empty(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, d, state, spec)
    plant.apply(u, 0.1)
    mujoco.mj_setState(m, twin, state, spec)
    twin.ctrl[:] = d.ctrl  # the wheel commands apply set
    left = m.joint(C.LEFT_WHEEL_JOINT).dofadr[0]
    speeds = []
    for _ in range(plant.facts.substeps(0.1)):
        mujoco.mj_step(m, twin)
        speeds.append(twin.qvel[left])
    assert np.array_equal(twin.qpos, d.qpos)  # the copy took the same steps
    assert plant.diagnostics["wheel_speed_left"][0] == np.mean(speeds)
    assert speeds[0] != speeds[-1]  # the wheel spins up within the period


def test_drivetrain_resistance_is_a_deadband():
    """A 2 cm/s command lags by more than 10 % with the gearbox resistance, 1 % without."""
    speeds = {}
    for resist in (True, False):
        plant = MujocoRobot(
            MujocoParams(scene="models/cody/scene.xml", drivetrain_resistance=resist)
        )
        plant.reset(np.zeros((1, 3)))
        for _ in range(10):
            plant.apply(np.array([[0.02, 0.0]]), 0.1)
        x0 = plant.pose[0, 0]
        for _ in range(10):
            plant.apply(np.array([[0.02, 0.0]]), 0.1)
        speeds[resist] = (plant.pose[0, 0] - x0) / 1.0
    assert speeds[True] < 0.9 * 0.02
    assert speeds[False] == pytest.approx(0.02, rel=0.01)


def _wheel_speeds(params: MujocoParams, periods: int = 10) -> np.ndarray:
    """The left wheel's mean speed (rad/s) in each period of a 0.1 m/s straight command."""
    plant = MujocoRobot(params)
    plant.reset(np.zeros((1, 3)))
    speeds = []
    for _ in range(periods):
        plant.apply(np.array([[0.1, 0.0]]), 0.1)
        speeds.append(plant.diagnostics["wheel_speed_left"][0])
    return np.array(speeds)


def test_a_lagged_servo_follows_its_command_late():
    """wheel_servo_tau: a first-order lag on the servo's setpoint (an activation state
    per servo, none without it); the wheel gets up to speed about τ later, then runs
    as fast as without the lag."""
    assert MujocoRobot(MujocoParams()).model.na == 0  # the default model: as compiled
    assert MujocoRobot(MujocoParams(wheel_servo_tau=0.1)).model.na == 2
    prompt, lagged = _wheel_speeds(MujocoParams()), _wheel_speeds(MujocoParams(wheel_servo_tau=0.1))
    # first period: 1 - (τ/T)(1 - e^(-T/τ)) = 37 % of the setpoint's way on average
    assert lagged[0] < 0.5 * prompt[0]
    assert lagged[-1] == pytest.approx(prompt[-1], rel=0.01)
    # the stated time constant: the filtered setpoint covers 1 - e^(-t/τ) of a step by t
    for tau in (0.02, 0.05, 0.1):
        plant = MujocoRobot(MujocoParams(wheel_servo_tau=tau))
        plant.reset(np.zeros((1, 3)))
        plant.apply(np.array([[0.1, 0.0]]), 0.1)
        setpoint, command = plant.data[0].act, plant.data[0].ctrl[plant.facts.act]
        assert setpoint / command == pytest.approx(1 - np.exp(-0.1 / tau), rel=1e-6)


def test_wheel_commands_of_finite_resolution():
    """wheel_speed_resolution: commands are rounded to its steps: 0.1 m/s is 2.0 rad/s at
    Cody's wheel radius, which a 0.3 rad/s step sends as 2.1."""
    plant = MujocoRobot(MujocoParams(wheel_speed_resolution=0.3))
    plant.reset(np.zeros((1, 3)))
    want = plant.facts.wheel_speeds(np.array([[0.1, 0.0]]))[0]
    plant.apply(np.array([[0.1, 0.0]]), 0.1)
    sent = plant.data[0].ctrl[plant.facts.act]
    assert sent == pytest.approx(np.round(want / 0.3) * 0.3) and abs(sent[0] - want[0]) > 0.05


def test_numerics_are_plant_keys():
    """timestep, integrator and the solver's iterations and tolerance go into the model's
    options; left out, the MJCF's (2 ms, implicitfast); a timestep must divide dt."""
    default = MujocoRobot(MujocoParams())
    assert default.model.opt.timestep == 0.002 and default.facts.substeps(0.1) == 50
    plant = MujocoRobot(MujocoParams(timestep=0.004, integrator="Euler", solver_iterations=7,
                                     solver_tolerance=1e-6))  # fmt: skip
    opt = plant.model.opt
    assert (opt.timestep, opt.iterations, opt.tolerance) == (0.004, 7, 1e-6)
    assert opt.integrator == mujoco.mjtIntegrator.mjINT_EULER
    assert plant.facts.substeps(0.1) == 25
    with pytest.raises(ValueError, match="not a whole multiple"):
        MujocoRobot(MujocoParams(timestep=0.003)).check_period(0.1)


@pytest.mark.parametrize("T", [0.1005, 0.003, 0.0, -0.1])
def test_period_not_a_whole_number_of_steps_raises(T):
    plant = MujocoRobot()
    plant.reset(np.zeros((1, 3)))
    with pytest.raises(ValueError, match="whole multiple"):
        plant.apply(np.zeros((1, 2)), T)


def test_reset_places_robot_at_rest_on_the_floor():
    plant = MujocoRobot()
    plant.reset(GOALS)
    err = plant.pose - GOALS
    assert np.abs(err[:, :2]).max() < 1e-3
    assert np.abs(np.angle(np.exp(1j * err[:, 2]))).max() < 1e-3
    # At rest on the floor, not dropped: zero commands for 1 s leave it where it was.
    for _ in range(10):
        plant.apply(np.zeros((len(GOALS), 2)), 0.1)
    drift = plant.pose - GOALS
    assert np.abs(drift[:, :2]).max() < 1e-3
    assert np.abs(np.angle(np.exp(1j * drift[:, 2]))).max() < 1e-3
    assert plant.ok.all()


def test_set_pose_moves_only_masked_runs():
    plant = MujocoRobot()
    plant.reset(np.zeros((3, 3)))
    for _ in range(5):
        plant.apply(np.tile([0.2, 0.3], (3, 1)), 0.1)
    before = plant.pose
    target = np.array([[1.0, -1.0, 2.0], [0.0, 0.0, 0.0], [-1.0, 0.5, -3.0]])
    mask = np.array([True, False, True])
    plant.set_pose(mask, target)
    after = plant.pose
    np.testing.assert_allclose(after[mask], target[mask], atol=1e-9)
    np.testing.assert_array_equal(after[~mask], before[~mask])
    assert np.all(plant.data[0].qvel == 0.0) and np.any(plant.data[1].qvel != 0.0)


def test_runs_are_independent_of_batch_size():
    """Run 0 gives bitwise the same trajectory alone and beside another run."""
    u = np.array([[0.25, -0.4]])
    one, two = MujocoRobot(), MujocoRobot()
    one.reset(GOALS[:1])
    two.reset(GOALS[:2])
    for _ in range(10):
        one.apply(u, 0.1)
        two.apply(np.vstack([u, [[0.1, 0.8]]]), 0.1)
    np.testing.assert_array_equal(one.pose[0], two.pose[0])


def test_mujoco_warnings_are_reported_per_run():
    """A non-finite command makes MuJoCo warn (BADCTRL) in that run only, with the reason."""
    plant = MujocoRobot()
    plant.reset(np.zeros((2, 3)))
    plant.apply(np.array([[np.nan, 0.0], [0.1, 0.0]]), 0.1)
    assert plant.ok.tolist() == [False, True]
    assert plant.diagnostics["warnings"][0] > 0 and plant.diagnostics["warnings"][1] == 0
    assert any("BADCTRL" in w for w in plant.warnings(0)) and plant.warnings(1) == []


def test_a_scene_without_codys_parts_is_one_line_exit_2(tmp_path):
    """A scene that compiles but lacks the robot's named parts: exit 2, one line naming it."""
    from tests.conftest import run_cli

    scene = tmp_path / "empty.xml"
    scene.write_text('<mujoco><worldbody><geom name="floor" type="plane" size="1 1 .1"/>'
                     "</worldbody></mujoco>")  # fmt: skip
    path = tmp_path / "s.yaml"
    path.write_text(
        f"description: x\nplant: {{type: mujoco, scene: {scene}}}\ncontrollers: [{{type: haic}}]\n"
        "starts: {type: poses, poses: [[0, 1, 0]]}\n"
    )
    proc = run_cli("run", str(path), "--out", str(tmp_path / "r"), "--quiet")
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    (line,) = proc.stderr.strip().splitlines()
    assert "'chassis'" in line and str(scene) in line, line
    assert not (tmp_path / "r").exists()
