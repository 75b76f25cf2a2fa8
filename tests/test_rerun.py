"""Rerun recordings: written by ``haic-mj run --rerun``, read back with Rerun's own reader.

Everything here uses the real Rerun SDK (no mocks): recordings are written to .rrd files
and read back through ``rerun.chunk.RrdReader``, then compared with record.npz and
runs.csv, which are the ground truth the recording must show.
"""

from __future__ import annotations

import csv
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest

from haic_mj import SCENARIO_DIR
from haic_mj.cli import main
from haic_mj.record import read_runs
from haic_mj.viz import RunSpecError, parse_run_spec, slug
from tests.conftest import run_cli

QUICK_NOISE = ["--set", "repeats=2", "--set", "stop.timeout=20"]


def read_rrd(path):
    """Entity path -> {timeline: values, component: list of values}, temporal rows only.

    Static rows (names, geoms) go under the key ``"static"`` of each entity.
    """
    import rerun as rr

    out: dict[str, dict] = defaultdict(lambda: defaultdict(list))
    for chunk in rr.chunk.RrdReader(path).stream():
        batch = chunk.to_record_batch().to_pydict()
        entity = chunk.entity_path.lstrip("/")
        target = out[entity]["static"] if chunk.is_static else out[entity]
        for column, values in batch.items():
            if column.startswith("rerun."):
                continue
            if chunk.is_static:
                target.append({column: values})
            else:
                target[column].extend(values)
    return out


def seconds(durations) -> np.ndarray:
    return np.array([d.total_seconds() for d in durations])


def sort_by_step(ent: dict) -> dict:
    """An entity's rows in step order (chunks of one entity need not arrive in order)."""
    order = np.argsort(ent["step"], kind="stable")
    return {key: [vals[i] for i in order] for key, vals in ent.items() if key != "static"}


def legend(data: dict, entity: str) -> list[str]:
    """The legend names of a plot entity (its static ``SeriesLines``)."""
    (names,) = [row["SeriesLines:names"][0] for row in data[entity]["static"]
                if "SeriesLines:names" in row]  # fmt: skip
    return names


def series_named(data: dict, entity: str, name: str) -> np.ndarray:
    """The values of the series labelled ``name`` (its legend adds the unit), in step order."""
    names = [n.split(" (")[0] for n in legend(data, entity)]
    return np.array(sort_by_step(data[entity])["Scalars:scalars"])[:, names.index(name)]


# ----------------------------------------------------------------------------- run specs


def test_run_spec_parsing():
    assert parse_run_spec("0,5,10-12", 20)[0].tolist() == [0, 5, 10, 11, 12]
    assert parse_run_spec(" all ", 3)[0].tolist() == [0, 1, 2]
    assert parse_run_spec("3,1,3", 5)[0].tolist() == [1, 3]
    picked, note = parse_run_spec(None, 20)
    assert picked.tolist() == list(range(20)) and note is None
    picked, note = parse_run_spec(None, 1801)  # the sweep: first 10, and the user is told
    assert picked.tolist() == list(range(10)) and "1801" in note
    for bad in ("1-x", "", "5-2", "-1", "1,,2", "20"):
        with pytest.raises(RunSpecError):
            parse_run_spec(bad, 20)
    assert slug("haic eps=0.001 sigma_n=1e-05") == "haic_eps_0.001_sigma_n_1e-05"


@pytest.mark.parametrize(
    ("args", "expect"),
    [
        (["--rerun", "save", "--rerun-runs", "1-x"], "'1-x' is not a run index"),
        (["--rerun", "save", "--rerun-runs", "7"], "run 7 does not exist"),
        (["--rerun-runs", "0"], "--rerun-runs needs --rerun"),
        (
            ["--rerun", "save", "--rerun-url", "rerun+http://127.0.0.1:1/proxy"],
            "needs --rerun connect",
        ),
        (["--rerun", "bogus"], "invalid choice"),
    ],
)
def test_bad_rerun_flags_print_one_line_and_exit_2(tmp_path, args, expect):
    proc = run_cli("run", "aic_limit", "--out", str(tmp_path / "r"), *args)
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1 and expect in proc.stderr, proc.stderr
    assert not (tmp_path / "r").exists()  # nothing written


def test_view_without_recording_exits_2(tmp_path):
    proc = run_cli("view", str(tmp_path))
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1 and "no recording" in proc.stderr


def test_importing_haic_mj_does_not_import_rerun():
    code = (
        "import sys, haic_mj, haic_mj.cli, haic_mj.runner, haic_mj.record, haic_mj.viz, "
        "haic_mj.viz.layout, haic_mj.viz.geometry, haic_mj.viz.events; "
        "print('rerun' in sys.modules)"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.stdout.strip() == "False", proc.stderr


# ----------------------------------------------------------------------------- saved runs


@pytest.fixture(scope="module")
def aic_limit_dirs(tmp_path_factory):
    """aic_limit (AIC and HAIC, one run each, 200 s) without and with --rerun save."""
    base = tmp_path_factory.mktemp("aic_limit")
    for name, extra in (("plain", []), ("rerun", ["--rerun", "save"])):
        proc = run_cli("run", "aic_limit", "--out", str(base / name), "--quiet", *extra)
        assert proc.returncode == 0, proc.stderr
    return base / "plain", base / "rerun"


def test_logging_never_changes_results(aic_limit_dirs):
    plain, rerun = aic_limit_dirs
    assert (plain / "runs.csv").read_bytes() == (rerun / "runs.csv").read_bytes()
    assert not (plain / "recording.rrd").exists()
    assert (rerun / "recording.rrd").stat().st_size > 0
    assert not list(rerun.parent.glob(".*partial"))  # the temporary file was renamed away


def test_recording_matches_record_npz(aic_limit_dirs):
    _, out = aic_limit_dirs
    rec = np.load(out / "record.npz")
    data = read_rrd(out / "recording.rrd")
    for entity in ("world/arena", "world/goals/1", "world/starts", "scenario"):
        assert entity in data, entity
    haic, aic = "runs/haic/0", "runs/aic/0"
    haic_groups = {"pose", "input", "cost", "mu_x", "mu_y", "mu_theta", "top", "n", "switch",
                   "free_energy"}  # fmt: skip
    assert {e.split("/")[-1] for e in data if e.startswith(f"{haic}/plots/")} == haic_groups
    assert f"{aic}/plots/mu_x" in data
    assert f"{aic}/plots/top" not in data  # AIC declares no top layer
    assert f"{aic}/plots/obs" not in data  # its observation is overlaid beside the beliefs
    assert not any(e.startswith("sweep/") for e in data)  # a single run is not a sweep

    t = rec["haic/t"][0]
    n = int(np.isfinite(t).sum())
    pose = sort_by_step(data[f"{haic}/plots/pose"])
    assert len(pose["step"]) == n  # one row per recorded period
    np.testing.assert_allclose(seconds(pose["sim_time"]), t[:n], atol=1e-9)
    np.testing.assert_array_equal(
        np.array(pose["Scalars:scalars"]), rec["haic/pose_goal_frame"][0, :n]
    )

    def column(group: str, name: str) -> np.ndarray:
        return series_named(data, f"{haic}/plots/{group}", name)

    names = legend(data, f"{haic}/plots/mu_x")  # every series name carries its unit
    assert sorted(names) == sorted(["μ_x (m)", "μ'_x (m/s)", "μ''_x (m/s²)", "o_x (m)",
                                    "o'_x (m/s)"])  # fmt: skip
    np.testing.assert_array_equal(column("mu_x", "μ_x"), rec["haic/ctrl.mu"][0, :n, 0])
    np.testing.assert_array_equal(column("mu_x", "o_x"), rec["haic/obs_goal_frame"][0, :n, 0])
    np.testing.assert_array_equal(column("mu_x", "o'_x"), rec["haic/ctrl.o_p"][0, :n, 0])
    np.testing.assert_array_equal(column("top", "μ_r"), rec["haic/ctrl.mu_r"][0, :n])
    np.testing.assert_array_equal(column("top", "θ"), rec["haic/pose_goal_frame"][0, :n, 2])
    np.testing.assert_array_equal(column("switch", "σ_oT⁻¹"), rec["haic/ctrl.sigma_oT_inv"][0, :n])
    assert np.all(column("n", "ε") == 1e-3)  # HAIC's reference line

    robot = sort_by_step(data[f"{haic}/robot"])
    np.testing.assert_allclose(
        np.array(robot["Transform3D:translation"])[:, 0, :2],
        rec["haic/pose"][0, :n, :2],
        atol=1e-6,
    )
    assert len(data[f"{haic}/trajectory"]["step"]) == n - 1  # one segment per period

    events = [text for row in data[f"{haic}/events"]["TextLog:text"] for text in row]
    assert any("converged, t_conv = 82.3 s" in e for e in events)
    assert any(e.startswith("switch: σ_oT⁻¹") for e in events)  # the switch of (3-36)
    assert any("drive to" in e for e in events)


SWEEP = """
description: "a 7-start sweep without record.npz"
plant: {type: unicycle}
dt: 0.1
controllers:
  - type: haic
    params: {eps: 1.0e-2}
starts: {type: arc, phi_from_deg: 0, phi_to_deg: 180, phi_step_deg: 30}
goals: [[0, 0, 0]]
stop: {rule: converged, timeout: 300}
record: {enabled: false}
"""


def test_sweep_series_and_resimulated_runs(tmp_path, write_scenario):
    """record.enabled false: the picked runs are re-simulated, and match recorded ones."""
    path = write_scenario(SWEEP)
    out, ref = tmp_path / "sweep", tmp_path / "recorded"
    proc = run_cli("run", str(path), "--out", str(out), "--quiet", "--rerun", "save")
    assert proc.returncode == 0, proc.stderr
    proc = run_cli("run", str(path), "--set", "record.enabled=true", "--out", str(ref), "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert not (out / "record.npz").exists()
    rows = read_runs(out)
    data = read_rrd(out / "recording.rrd")
    j = data["sweep/haic/J"]
    phi = np.array(j["phi"])  # φ of the start in 0.01°
    assert sorted(phi.tolist()) == [0, 3000, 6000, 9000, 12000, 15000, 18000]
    by_phi = {round(r["start_theta"] * 18000 / np.pi): r["J"] for r in rows}
    for p, value in zip(phi, j["Scalars:scalars"], strict=True):
        assert value == [by_phi[int(p)]]
    # run 3 (φ = 90°) was simulated again for the recording: the same as when recorded
    rec = np.load(ref / "record.npz")
    n = int(np.isfinite(rec["haic/t"][3]).sum())
    mu = series_named(data, "runs/haic/3/plots/mu_y", "μ_y")
    assert mu.shape[0] == n
    np.testing.assert_array_equal(mu, rec["haic/ctrl.mu"][3, :n, 1])


def test_rerun_runs_selects_subtrees_and_sweep_covers_all(tmp_path):
    out = tmp_path / "noise"
    proc = run_cli("run", "thesis_noise", *QUICK_NOISE, "--out", str(out), "--quiet",
                   "--rerun", "save", "--rerun-runs", "1")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    data = read_rrd(out / "recording.rrd")
    subtrees = {"/".join(e.split("/")[:3]) for e in data if e.startswith("runs/")}
    assert len(subtrees) == 6 and all(s.endswith("/1") for s in subtrees)  # 6 variants, run 1
    j = data["sweep/haic_eps_0.001_sigma_n_1e-05/J"]
    assert sorted(j["run"]) == [0, 1]  # sweep-level series hold every run, on 'run'


KIDNAP = """
description: "kidnap test"
plant: {type: unicycle}
dt: 0.1
controllers:
  - type: haic
    params: {eps: 1.0e-2}
starts:
  type: poses
  poses: [[0.5, 0.5, 0]]
goals: [[0, 0, 0]]
disturbances:
  - {type: kidnap, at: 5, offset: [0.3, 0, 0]}
stop: {rule: duration, timeout: 10}
"""


def test_disturbances_are_text_events(tmp_path, write_scenario):
    """A kidnap shows in the event log at its time, saved and streamed live alike."""
    from haic_mj.runner.executors import run_scenario
    from haic_mj.scenario import load_scenario
    from haic_mj.viz.layout import Layout
    from haic_mj.viz.live import LiveObserver
    from haic_mj.viz.scene import new_stream

    path = write_scenario(KIDNAP)
    out = tmp_path / "kidnap"
    proc = run_cli("run", str(path), "--out", str(out), "--quiet", "--rerun", "save")
    assert proc.returncode == 0, proc.stderr
    with open(out / "events.csv", newline="") as f:
        (fired,) = list(csv.DictReader(f))  # variant, run, t, event
    scenario = load_scenario(path)
    stream = new_stream()
    stream.save(str(tmp_path / "live.rrd"))
    run_scenario(scenario, observer=LiveObserver(stream, Layout(scenario, [0])))
    stream.flush()
    stream.disconnect()
    for rrd in (out / "recording.rrd", tmp_path / "live.rrd"):
        events = read_rrd(rrd)["runs/haic/0/events"]
        texts = [text for row in events["TextLog:text"] for text in row]
        hits = [i for i, text in enumerate(texts) if text.startswith("disturbance:")]
        assert len(hits) == 1 and fired["event"] in texts[hits[0]], rrd
        assert np.isclose(seconds([events["sim_time"][hits[0]]])[0], float(fired["t"]))


MUJOCO = """
description: "Cody for three seconds"
plant: {type: mujoco}
dt: 0.1
controllers:
  - type: haic
    params: {eps: 0.05}
starts:
  type: poses
  poses: [[0, 0, 0]]
goals: [[0.5, 0.5, 0]]
stop: {rule: duration, timeout: 3}
"""


def test_mujoco_robot_geoms_and_wheel_panels(tmp_path, write_scenario):
    out = tmp_path / "cody"
    proc = run_cli("run", str(write_scenario(MUJOCO)), "--out", str(out), "--quiet",
                   "--rerun", "save")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    data = read_rrd(out / "recording.rrd")
    robot = [e for e in data if e.startswith("runs/haic/0/robot/")]
    assert "runs/haic/0/robot/chassis_visual" in robot  # the model's own boxes, cylinders
    assert "runs/haic/0/robot/left_tire_visual" in robot
    assert "runs/haic/0/robot/chassis" not in robot  # collision geoms are left out
    assert "world/arena/border_north" in data and "world/arena/floor" not in data
    assert legend(data, "runs/haic/0/plots/wheels") == ["left (rad/s)", "right (rad/s)"]
    assert not any(e.startswith("world/arena/goal_") for e in data)  # the scenario's goals only
    rec = np.load(out / "record.npz")
    wheels = np.array(sort_by_step(data["runs/haic/0/plots/wheels"])["Scalars:scalars"])
    np.testing.assert_array_equal(wheels[:, 1], rec["haic/plant.wheel_speed_right"][0])


def test_a_plugin_controllers_panel_and_events_are_in_the_recording(tmp_path):
    """A controller defined outside haic_mj gets its declared panel and events in the .rrd."""
    from haic_mj.runner.executors import run_scenario
    from haic_mj.scenario import from_mapping
    from haic_mj.viz.saved import save_recording
    from tests.test_viz_layout import MINE

    scenario = from_mapping(MINE)
    results = run_scenario(scenario)
    save_recording(tmp_path / "mine.rrd", results, np.array([0]))
    data = read_rrd(tmp_path / "mine.rrd")
    (entity,) = [e for e in data if e.endswith("/0/plots/mine")]
    np.testing.assert_array_equal(series_named(data, entity, "v_mine"), 0.25)
    events = data[entity.replace("plots/mine", "events")]
    assert "mine: mode 0 → 1" in [text for row in events["TextLog:text"] for text in row]


# ----------------------------------------------------------------------------- live


def test_live_observer_streams_the_same_periods(tmp_path):
    """The live path (one log call per period) shows what the batch path shows."""
    import rerun as rr  # noqa: F401  (the module under test imports it too)

    from haic_mj.runner.executors import run_scenario
    from haic_mj.scenario import load_scenario
    from haic_mj.viz.layout import Layout
    from haic_mj.viz.live import LiveObserver
    from haic_mj.viz.saved import save_recording
    from haic_mj.viz.scene import new_stream

    scenario = load_scenario(SCENARIO_DIR / "aic_limit.yaml", ["stop.timeout=30"])
    layout = Layout(scenario, np.array([0]))
    stream = new_stream()
    stream.save(str(tmp_path / "live.rrd"))
    observer = LiveObserver(stream, layout)
    results = run_scenario(scenario, observer=observer)
    stream.flush()
    stream.disconnect()
    save_recording(tmp_path / "batch.rrd", results, np.array([0]))
    live, batch = read_rrd(tmp_path / "live.rrd"), read_rrd(tmp_path / "batch.rrd")
    plots = sorted(e for e in batch if "/plots/" in e)
    assert plots == sorted(e for e in live if "/plots/" in e)
    for entity in [*plots, "runs/haic/0/robot", "runs/haic/0/trajectory"]:
        a, b = sort_by_step(live[entity]), sort_by_step(batch[entity])
        assert a["step"] == b["step"], entity
        for key in b:
            if key not in ("step", "sim_time"):
                np.testing.assert_allclose(np.array(a[key]), np.array(b[key]), err_msg=entity)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_connect_streams_to_a_running_server(tmp_path):
    exe = shutil.which("rerun")
    if exe is None:
        pytest.skip("no rerun executable")
    port = _free_port()
    # Its own process group: `rerun` is a launcher whose child is the server binary.
    server = subprocess.Popen([exe, "--serve-grpc", "--port", str(port)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              start_new_session=True)  # fmt: skip
    try:
        time.sleep(1.0)
        url = f"rerun+http://127.0.0.1:{port}/proxy"
        short = ["aic_limit", "--set", "stop.timeout=20", "--quiet"]
        proc = run_cli("run", *short, "--out", str(tmp_path / "live"), "--rerun", "connect",
                       "--rerun-url", url)  # fmt: skip
        assert proc.returncode == 0, proc.stderr
        assert main(["run", *short, "--out", str(tmp_path / "plain")]) == 0
        live, plain = (tmp_path / d / "runs.csv" for d in ("live", "plain"))
        assert live.read_bytes() == plain.read_bytes()
    finally:
        os.killpg(server.pid, signal.SIGTERM)
        server.wait(timeout=10)


DISTURBED = """
description: "a push, a patch and a kidnap on Cody"
plant: {type: mujoco}
dt: 0.1
controllers:
  - type: haic
    params: {eps: 0.05}
starts:
  type: poses
  poses: [[0.6, 0.4, 1.0]]
goals: [[0, 0, 0]]
disturbances:
  - {type: push, at: 1.0, force: [0, 25], duration: 0.3}
  - {type: friction, at: 0.5, patches: [{center: [0.3, 0.2], radius: 0.2, friction: 0.1}]}
  - {type: kidnap, at: 2, offset: [0.3, -0.2, 0]}
  - {type: drivetrain, at: 1.5, frictionloss: [0.02, 0.02]}
stop: {rule: duration, timeout: 3}
"""


def test_disturbances_are_drawn_where_they_happen(tmp_path, write_scenario):
    """A push is an arrow at the robot while it acts, a patch a floor disc, a kidnap a
    dashed jump instead of a trajectory segment, a deadband a badge; each labelled, the
    timeline has their "active" series and the run's log opens with its seed and draws."""
    out = tmp_path / "disturbed"
    proc = run_cli("run", str(write_scenario(DISTURBED)), "--out", str(out), "--quiet",
                   "--rerun", "save")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    data = read_rrd(out / "recording.rrd")
    base = "runs/haic/0"
    arrow = sort_by_step(data[f"{base}/disturbances/arrow"])
    assert arrow["step"] == [10, 11, 12]  # 0.3 s from t = 1 s
    assert {text for row in arrow["Arrows3D:labels"] for text in row} == {"push 25 N"}
    robot = sort_by_step(data[f"{base}/robot"])
    at = robot["step"].index(10)
    where = np.array(robot["Transform3D:translation"])[at, 0, :2]
    np.testing.assert_allclose(np.array(arrow["Arrows3D:origins"])[0, 0, :2], where, atol=1e-6)
    (disc,) = [e for e in data if e.startswith(f"{base}/disturbances/floor/")
               and not e.endswith("/label")]  # fmt: skip
    assert np.allclose(data[disc]["Cylinders3D:radii"], 0.2) and data[disc]["step"] == [5]
    assert data[f"{disc}/label"]["Points3D:labels"] == [["μ 0.1"]]
    (jump,) = [
        e for e in data if e.startswith(f"{base}/disturbances/jump/") and e.endswith("/ends")
    ]
    assert data[jump]["Points3D:labels"][0][1].startswith("kidnap ")
    assert 20 not in data[f"{base}/trajectory"]["step"]  # no segment across the jump
    (badge,) = [e for e in data if e.startswith(f"{base}/robot/badges/")]
    assert data[badge]["Points3D:labels"] == [["drivetrain: deadband (0.02, 0.02) N·m"]]
    assert len(legend(data, f"{base}/disturbances/active")) == 4
    on = series_named(data, f"{base}/disturbances/active", "1: push")
    assert on.sum() == 3
    events = [text for row in data[f"{base}/events"]["TextLog:text"] for text in row]
    assert events[0].startswith("haic · run 0 · seed ") and "push at 1 s: " in events[0]
    assert not any("np." in e for e in events)
    # the path is painted where the plant's declared tint (the larger wheel's peak slip
    # ratio) reaches a tenth of full, the push's periods among them, never across the jump
    rec = np.load(out / "record.npz")
    peak = np.maximum(rec["haic/plant.slip_left_peak"], rec["haic/plant.slip_right_peak"])[0]
    slip = data[f"{base}/slip"]
    expect = [k for k in range(1, len(peak)) if peak[k] >= 0.05 and k != 20]
    assert sorted(slip["step"]) == expect and {11, 12, 13} <= set(expect)


def test_contacts_carry_the_robots_weight_and_the_push(tmp_path, write_scenario):
    """``--rerun-contacts``: each period's contact points and forces on the robot, from
    MuJoCo's contact data of the same runs simulated again, leaving runs.csv as it was.
    Away from the push the four wheels and casters carry the robot's weight; when the
    25 N push starts the floor's friction holds against it (and the robot tips: wheels
    leave the floor for a few periods, which the contacts show)."""
    from haic_mj.plants.mujoco.robot import MujocoRobot
    from haic_mj.viz.contacts import CONTACT_M_PER_N

    path = write_scenario(DISTURBED)
    plain, touching = tmp_path / "plain", tmp_path / "contacts"
    for out, extra in ((plain, []), (touching, ["--rerun-contacts"])):
        proc = run_cli("run", str(path), "--out", str(out), "--quiet", "--rerun", "save", *extra)
        assert proc.returncode == 0, proc.stderr
    assert (plain / "runs.csv").read_bytes() == (touching / "runs.csv").read_bytes()
    assert not any("contacts" in e for e in read_rrd(plain / "recording.rrd"))
    data = read_rrd(touching / "recording.rrd")
    normal = sort_by_step(data["runs/haic/0/contacts/normal"])
    friction = sort_by_step(data["runs/haic/0/contacts/friction"])
    assert normal["step"] == list(range(1, 31))  # after each of the 30 periods
    forces = [np.asarray(v, dtype=float).reshape(-1, 3) / CONTACT_M_PER_N
              for v in normal["Arrows3D:vectors"]]  # fmt: skip
    grip = [np.linalg.norm(np.asarray(v, dtype=float).reshape(-1, 3)[:, :2].sum(axis=0))
            / CONTACT_M_PER_N for v in friction["Arrows3D:vectors"]]  # fmt: skip
    robot = MujocoRobot()
    weight = robot.model.body_subtreemass[robot.facts.chassis] * 9.81
    quiet = [k for k in range(1, 31) if not 11 <= k <= 15]  # the push acts from period 10
    for k in quiet:
        f = forces[k - 1]
        assert len(f) == 4 and f[:, 2].sum() == pytest.approx(weight, rel=0.01), k
    assert grip[11 - 1] > 5.0 > max(grip[k - 1] for k in quiet)
    assert min(len(forces[k - 1]) for k in (11, 12, 13)) < 4


@pytest.mark.slow
def test_screenshot_shows_the_push_arrow(tmp_path, write_scenario):
    """A headless screenshot with the software Vulkan driver is a real picture: not blank,
    and at 1.1 s, while the push acts, the red arrow is in it. Skipped, with the reason,
    where no Vulkan driver is installed (``apt-get install mesa-vulkan-drivers``)."""
    from PIL import Image

    from haic_mj.viz.screenshot import VULKAN_PACKAGE, has_vulkan
    from haic_mj.viz.viewer import rerun_command

    if not has_vulkan() or not Path(rerun_command()[0]).is_file():
        pytest.skip(f"no Vulkan driver (install {VULKAN_PACKAGE}) or no rerun executable")
    out, png = tmp_path / "disturbed", tmp_path / "view.png"
    proc = run_cli("run", str(write_scenario(DISTURBED)), "--out", str(out), "--quiet",
                   "--rerun", "save")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    proc = run_cli("view", str(out), "--screenshot", str(png), "--time", "1.1")
    assert proc.returncode == 0, proc.stderr
    rgb = np.asarray(Image.open(png).convert("RGB")).astype(int)
    assert rgb.shape[0] > 300 and rgb.shape[1] > 500
    assert rgb.std() > 10  # not one flat colour
    red = (rgb[..., 0] > 180) & (rgb[..., 1] < 80) & (rgb[..., 2] < 80)
    # the push arrow (230, 30, 30) in both 3D views and its label: 2046 such pixels at
    # 1.1 s, 241 at 0.5 s before the push (red plot lines), on lavapipe at 1280 x 800
    assert red.sum() > 1000
