"""Lockstep MuJoCo batches: the runs of a batch step together and each stays bitwise itself.

* the lockstep period is the plain ``mj_step`` loop, bitwise, warm start included, also
  with an applied force and through a MuJoCo warning;
* a run is bitwise the same alone (B = 1) and in a batch of 32, and whatever the number
  of stepping threads, with per-run disturbances (kidnap spread, push, friction patch,
  sensor noise) that make every run different;
* one batch call on two threads leaves every run's whole data (warm start, contacts and
  constraint forces included) where its own plain loop does, period after period;
* one worker, two, and a two-worker Dask ``LocalCluster`` give byte-identical runs.csv.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from haic_mj import constants as C
from haic_mj.plants.mujoco import MujocoParams, MujocoRobot
from haic_mj.plants.mujoco.stepping import Lockstep, derive
from haic_mj.runner.loop import simulate_batch
from haic_mj.runner.parts import THREAD_PREFIX
from haic_mj.scenario import from_mapping

N_STEP = 50  # physics steps per 0.1 s control period


def _fresh(m: mujoco.MjModel) -> mujoco.MjData:
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key(C.HOME_KEY).id)
    mujoco.mj_forward(m, d)
    return d


def _same_data(a: mujoco.MjData, b: mujoco.MjData) -> bool:
    return all(
        np.array_equal(getattr(a, f), getattr(b, f))
        for f in ("qpos", "qvel", "qacc_warmstart", "sensordata", "time")
    )


def test_lockstep_period_is_the_plain_mj_step_loop_bitwise():
    m = mujoco.MjModel.from_xml_path(str(C.CODY_SCENE_XML))
    plain, stepped = _fresh(m), _fresh(m)
    lock = Lockstep(m)
    chassis = m.body(C.CHASSIS_BODY).id
    for k in range(12):
        ctrl = [4.0 + np.sin(k), 6.0 - np.cos(k)]
        push = [0.0, 3.0 if 4 <= k < 6 else 0.0, 0, 0, 0, 0.2]
        for d in (plain, stepped):
            d.ctrl[:] = ctrl
            d.xfrc_applied[chassis] = push
        states = []
        for _ in range(N_STEP):
            mujoco.mj_step(m, plain)
            states.append(plain.qpos.copy())
        mujoco.mj_forward(m, plain)
        out = lock.step([m], [stepped], N_STEP)
        assert _same_data(plain, stepped), f"period {k}"
        assert np.array_equal(lock.qpos(out[0]), np.array(states))


def test_a_warning_mid_period_goes_on_as_the_plain_loop():
    """MuJoCo's BADQVEL check resets the run and warns; the rollout stops there and the
    rest of the period is stepped one by one, as the plain loop does."""
    m = mujoco.MjModel.from_xml_path(str(C.CODY_SCENE_XML))
    plain, stepped = _fresh(m), _fresh(m)
    for d in (plain, stepped):
        d.ctrl[:] = [5.0, 5.0]
        d.qvel[:] = 1e11  # beyond MuJoCo's mjMAXVAL: the next step warns and resets
    mujoco.mj_step(m, plain, N_STEP)
    mujoco.mj_forward(m, plain)
    Lockstep(m).step([m], [stepped], N_STEP)
    bad = int(mujoco.mjtWarning.mjWARN_BADQVEL)
    assert plain.warning[bad].number > 0
    assert stepped.warning[bad].number == plain.warning[bad].number
    assert _same_data(plain, stepped)


def _same_solve(a: mujoco.MjData, b: mujoco.MjData) -> bool:
    """The last substep's contacts and constraint forces: what ``contacts()`` reads."""
    return (
        a.ncon == b.ncon
        and a.nefc == b.nefc
        and np.array_equal(a.contact.pos, b.contact.pos)
        and np.array_equal(a.efc_force, b.efc_force)
        and np.array_equal(a.warning.number, b.warning.number)
    )


def test_two_threads_step_a_batch_in_one_call_as_each_runs_plain_loop():
    """Eight runs on the floor, one on its own model (low friction), one pushed for three
    periods, one left out for three: with 1 and 2 threads every run's data is its own
    plain ``mj_step`` loop's after every period. The loops carry their own warm start, so
    a period that started from another run's, or from none, would differ."""
    poses = np.array([[0.3 * j, 0.1 * (j % 3), 0.4 * j - 1.0] for j in range(8)])
    plants = [MujocoRobot(MujocoParams(threads=t)) for t in (1, 2)]
    for plant in plants:
        plant.reset(poses)
        plant.set_floor_friction(3, 0.3)
    models, ref = plants[0]._models, plants[0]
    twins = []
    for m, d in zip(models, ref.data, strict=True):
        twins.append(mujoco.MjData(m))
        mujoco.mj_copyData(twins[-1], m, d)
    for k in range(12):
        u = np.array([[0.1 + 0.02 * j, 0.8 * np.sin(k + j)] for j in range(8)])
        push = (0.0, 4.0) if 3 <= k < 6 else (0.0, 0.0)
        active = np.array([not (j == 5 and 6 <= k < 9) for j in range(8)])
        for plant in plants:
            plant.push(2, push, 0.2)
            plant.apply(u, 0.1, active=active)
        for j in np.flatnonzero(active):
            twin, m = twins[j], models[j]
            twin.ctrl[:] = ref.data[j].ctrl  # the wheel commands apply set
            twin.xfrc_applied[:] = ref.data[j].xfrc_applied
            mujoco.mj_step(m, twin, N_STEP)
            derive(m, twin)
        for j, twin in enumerate(twins):
            for plant in plants:
                d, solve = plant.data[j], plant._lockstep.solved(j, plant.data[j])
                assert _same_data(d, twin) and _same_solve(solve, twin), f"period {k}, run {j}"
                assert np.array_equal(plant.warnings(j), [])
            one, two = plants[0].contacts(j), plants[1].contacts(j)
            assert np.array_equal(one.points, two.points) and np.array_equal(one.normal, two.normal)
            assert np.array_equal(one.friction, two.friction)
            assert len(one.points) == twin.ncon > 0  # the wheels and casters touch the floor
    assert len({d.qpos[0] for d in ref.data}) == 8
    ref.set_pose(np.arange(8) == 0, poses[1:2])  # moved since its last step: its own contacts
    assert ref._lockstep.solved(0, ref.data[0]) is ref.data[0]
    assert ref._lockstep.solved(1, ref.data[1]) is not ref.data[1]


def _scenario(repeats: int, threads: int = 1):
    return from_mapping(_scenario_mapping(repeats, threads))


def _scenario_mapping(repeats: int, threads: int = 1) -> dict:
    return (
        {
            "description": "lockstep test",
            "plant": {"type": "mujoco", "threads": threads},
            "dt": 0.1,
            "controllers": [{"type": "haic", "params": {"eps": 0.05}}],
            "starts": {"type": "poses", "poses": [[0, 0, 0]]},
            "repeats": repeats,
            "seed": 3,
            "goals": [[0.5, 0.5, 0]],
            "sensor": {"sigma_xy": 1e-6, "sigma_theta": 1e-5},
            "stop": {"rule": "duration", "timeout": 4.0},
            "disturbances": [
                {"type": "kidnap", "at": 2.0, "offset": [0.1, 0, 0.3], "spread": [0.05, 0.05, 0.2]},
                {"type": "push", "at": 1.0, "impulse": [0, 0.5], "duration": 0.2},
                {"type": "friction", "patches": [{"center": [0.05, 0.0], "radius": 0.1,
                                                  "friction": 0.1}]},
            ],
            "record": {"enabled": True, "every": 5},
        }
    )  # fmt: skip


def _drop_timing(rows: list[dict]) -> list[dict]:
    return [{k: v for k, v in r.items() if "time" not in k} for r in rows]


@pytest.fixture(scope="module")
def batch32():
    return simulate_batch(_scenario(32), 0, np.arange(32))


def test_a_run_is_bitwise_the_same_alone_and_in_a_batch_of_32(batch32):
    sc = _scenario(32)
    rows = {r["run"]: r for r in _drop_timing(batch32.rows)}
    assert len({r["x_end"] for r in rows.values()}) == 32, "the runs should all differ"
    for run in (0, 13, 31):
        alone = simulate_batch(sc, 0, np.array([run]))
        assert _drop_timing(alone.rows) == [rows[run]]
        for name, series in alone.series.items():
            assert np.array_equal(series[0], batch32.series[name][run], equal_nan=True), name


@pytest.mark.parametrize("threads", [2, 3])
def test_threads_do_not_change_a_run(batch32, threads):
    """The batch in parts on threads (16 + 16, 11 + 11 + 10) joins to the whole batch's
    rows, series, events and per-period timing slots."""
    two = simulate_batch(_scenario(32, threads=threads), 0, np.arange(32))
    assert _drop_timing(two.rows) == _drop_timing(batch32.rows)
    assert set(two.series) == set(batch32.series)
    for name, series in two.series.items():
        assert np.array_equal(series, batch32.series[name], equal_nan=True), name
    assert np.array_equal(two.runs, batch32.runs) and np.array_equal(two.lengths, batch32.lengths)
    key = lambda e: (e.run, e.k, e.text)  # noqa: E731
    assert sorted(two.events, key=key) == sorted(batch32.events, key=key) != []
    assert len(two.step_s) == len(batch32.step_s) and two.error is None


def test_threads_run_the_batch_in_parts_each_on_its_own_thread(monkeypatch):
    """What the speed-up rests on: each part is a batch of its own, on its own thread,
    its plant stepping on that thread alone (docs/performance.md)."""
    import threading

    from haic_mj.runner import loop

    seen = []
    built = loop.ClosedLoop.__init__

    def spy(self, scenario, vi, runs, *args, **kwargs):
        built(self, scenario, vi, runs, *args, **kwargs)
        seen.append((tuple(runs), threading.current_thread().name, self.plant.params.threads))

    monkeypatch.setattr(loop.ClosedLoop, "__init__", spy)
    simulate_batch(_scenario(5, threads=2), 0, np.arange(5))
    assert sorted(r for r, _, _ in seen) == [(0, 1, 2), (3, 4)]
    assert len({name for _, name, _ in seen}) == 2
    assert all(name != threading.main_thread().name for _, name, _ in seen)
    assert [t for _, _, t in seen] == [1, 1]


def _raising_polar():
    """A controller (a polar one) whose third step raises: a plugin's fault."""
    from haic_mj.controllers.polar import Polar

    def step(self, obs):
        self._steps = getattr(self, "_steps", 0) + 1
        if self._steps == 3:
            raise RuntimeError("broke at step 3")
        return Polar.step(self, obs)

    return type("RaisesAtThirdStep", (Polar,), {"step": step})


def test_a_fault_in_threaded_parts_ends_the_same_runs_as_in_one_batch():
    from haic_mj import registry

    registry.register("controllers", "t_raises", _raising_polar())
    try:
        results = {}
        for threads in (1, 2):
            mapping = {**_scenario_mapping(4, threads), "controllers": [{"type": "t_raises"}]}
            sc = from_mapping(mapping)
            results[threads] = simulate_batch(sc, 0, np.arange(4))
    finally:
        registry._REGISTERED["controllers"].pop("t_raises")
        registry._RESOLVED.pop(("controllers", "t_raises"), None)
    one, two = results[1], results[2]
    assert one.error is not None and two.error == one.error
    assert "broke at step 3" in one.error
    assert _drop_timing(two.rows) == _drop_timing(one.rows)
    assert {r["status"] for r in two.rows} == {f"error: {one.error}"}


def test_an_interrupt_in_one_part_stops_every_part():
    """Ctrl-C (here raised in a part's progress report) ends the threaded batch as it
    ends one on a single thread, and leaves no part's thread running."""
    import threading

    def interrupted(_n):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        simulate_batch(_scenario(4, threads=2), 0, np.arange(4), progress=interrupted)
    assert not [t for t in threading.enumerate() if t.name.startswith(THREAD_PREFIX)]


def test_one_worker_two_workers_and_a_dask_cluster_give_the_same_runs_csv(tmp_path):
    pytest.importorskip("distributed")
    from haic_mj.cli import main

    args = ["--set", "repeats=3", "--set", "stop.timeout=3", "--set", "report.primary=null",
            "--quiet"]  # fmt: skip
    suite = ["--set", "suite={nominal: {none: []}, push: {hard: [{type: push, at: 1, "
             "impulse: [0, 5.0], duration: 0.2}]}}"]  # fmt: skip
    how = {"1": ["--workers", "1"], "2": ["--workers", "2"],
           "dask": ["--workers", "2", "--executor", "dask"]}  # fmt: skip
    for name, flags in how.items():
        assert main(["run", "robustness", *args, *suite, *flags,
                     "--set", "controllers=[{type: haic, params: {eps: 0.05}}, {type: polar}]",
                     "--out", str(tmp_path / name)]) == 0  # fmt: skip
    local = (tmp_path / "1" / "runs.csv").read_bytes()
    assert local.count(b"\n") == 1 + 2 * 2 * 3
    assert (tmp_path / "2" / "runs.csv").read_bytes() == local
    assert (tmp_path / "dask" / "runs.csv").read_bytes() == local


def test_a_run_with_a_warning_is_flagged_and_the_others_go_on():
    from haic_mj.plants.mujoco import MujocoRobot

    poses = np.array([[0, 0, 0], [0.3, 0, 1.0], [0, 0.3, -1.0]], dtype=float)
    sick, well = MujocoRobot(), MujocoRobot()
    sick.reset(poses)
    well.reset(poses)
    sick.data[1].qvel[:] = 1e11
    u = np.array([[0.1, 0.2], [0.1, 0.0], [0.05, -0.3]])
    for plant in (sick, well):
        plant.apply(u, 0.1)
    assert sick.ok.tolist() == [True, False, True]
    assert any(w.startswith("mjWARN_BADQVEL") for w in sick.warnings(1))
    assert np.array_equal(sick.pose[[0, 2]], well.pose[[0, 2]])


def test_runs_not_active_stand_still():
    from haic_mj.plants.mujoco import MujocoRobot

    plant = MujocoRobot()
    plant.reset(np.zeros((2, 3)))
    before = plant.pose
    plant.apply(np.array([[0.2, 0.0], [0.2, 0.0]]), 0.1, active=np.array([True, False]))
    after = plant.pose
    assert after[0, 0] > before[0, 0] + 1e-3
    assert np.array_equal(after[1], before[1])
