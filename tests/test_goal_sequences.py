"""Goal sequences (issue: MuJoCo arena): per-goal rows, stop rules, Algorithms 2 and 3,
the same file on both plants, and the thesis' chapter-5 arena (slow)."""

from __future__ import annotations

import numpy as np
import pytest

from haic_mj import SCENARIO_DIR
from haic_mj.frames import to_goal_frame
from haic_mj.runner.batches import plan_batches
from haic_mj.runner.executors import run_scenario
from haic_mj.runner.loop import simulate_batch
from haic_mj.scenario import ScenarioError, load_scenario

ARENA = SCENARIO_DIR / "thesis_arena.yaml"


def _rows(results, variant):
    return [r for r in results.rows if r["variant"] == variant]


@pytest.mark.slow  # 17-29 s: CI reached 916 s of its 900 (session 8)
def test_goal_sequence_rows_and_attempt_starts_on_the_unicycle():
    sc = load_scenario(ARENA, ["plant.type=unicycle", "laps=2"])  # one key swaps the plant
    res = run_scenario(sc, workers=1)
    rows = _rows(res, "haic alg2 eps=0.05")
    assert [(r["lap"], r["goal"]) for r in rows] == [
        (lap, g) for lap in (1, 2) for g in range(1, 6)
    ]
    assert all(r["reached"] and r["status"] == "ok" for r in rows)
    # Each attempt starts where the previous one ended, in the global frame.
    series = res.series[0]
    attempt = series["attempt"][0]
    pose = series["pose"][0]
    for a in range(1, 10):
        first = int(np.flatnonzero(attempt == a)[0])
        assert np.allclose([rows[a]["start_x"], rows[a]["start_y"]], pose[first, :2])
    # The tolerance rule held for `hold` seconds before the attempt ended.
    stop = sc.variants[0].stop
    goals = sc.goal_sequence()
    for a in range(10):
        idx = np.flatnonzero(attempt == a)[-round(stop.hold / sc.model.dt) :]
        z = to_goal_frame(pose[idx], goals[a])
        u = series["u"][0, idx]
        assert np.all(np.abs(z[:, 0]) < stop.x_tol) and np.all(np.abs(z[:, 2]) < stop.theta_tol)
        assert np.all(np.abs(u[:, 0]) < stop.v_tol) and np.all(np.abs(u[:, 1]) < stop.omega_tol)


def test_timeout_ends_an_attempt_unreached():
    sc = load_scenario(ARENA, ["plant.type=unicycle", "laps=1", "stop.timeout=3"])
    rows = run_scenario(sc, workers=1).rows
    assert all(not r["reached"] and r["steps"] == 30 for r in rows)


def test_algorithm_3_differs_from_2_only_after_the_first_goal():
    sc = load_scenario(ARENA, ["plant.type=unicycle", "laps=1"])
    res = run_scenario(sc, workers=1)
    a2, a3 = _rows(res, "haic alg2 eps=0.05"), _rows(res, "haic alg3 eps=0.05")
    assert a2[0]["J"] == a3[0]["J"]  # identical up to the first goal change
    assert any(r2["J"] != r3["J"] for r2, r3 in zip(a2[1:], a3[1:], strict=True))


def test_batches_do_not_change_a_run():
    """Bitwise: a run's rows are the same alone or in any batch (the basis of --workers)."""
    sc = load_scenario(SCENARIO_DIR / "thesis_noise.yaml", ["repeats=4", "stop.timeout=20"])
    together = simulate_batch(sc, 5, np.arange(4)).rows
    alone = [row for r in range(4) for row in simulate_batch(sc, 5, np.array([r])).rows]
    assert together == alone


def test_resume_skips_finished_runs():
    sc = load_scenario(SCENARIO_DIR / "thesis_noise.yaml", ["repeats=4"])
    full = plan_batches(sc, workers=1)
    skip = {(0, 0), (0, 1), (3, 2)}
    left = plan_batches(sc, workers=1, skip=skip)
    todo = {(vi, int(r)) for vi, runs in left for r in runs}
    assert todo == {(vi, int(r)) for vi, runs in full for r in runs} - skip


def test_extends_merges_and_reports_cycles(tmp_path):
    child = tmp_path / "child.yaml"
    child.write_text(f"extends: {ARENA}\ndescription: child\nlaps: 2\nplant: {{type: unicycle}}\n")
    sc = load_scenario(child)
    assert sc.model.laps == 2 and len(sc.model.goals) == 5 and sc.model.stop.rule == "tolerance"
    loop = tmp_path / "loop.yaml"
    loop.write_text("extends: loop.yaml\ndescription: x\n")
    with pytest.raises(ScenarioError, match="cycle"):
        load_scenario(loop)


def test_physics_keys_are_rejected_on_the_unicycle():
    with pytest.raises(ScenarioError, match=r"plant\.wheel_frictionloss"):
        load_scenario(ARENA, ["plant.type=unicycle", "plant.wheel_frictionloss=0.1"])


@pytest.mark.slow
def test_thesis_arena_reproduces_eps_005_and_the_y_tradeoff():
    """5-2: ε = 0.05 reaches all 50 goals with a larger |y_N| than ε = 0.005's reached goals.

    ε = 0.005's failures do not reproduce on the designed drivetrain (README, chapter 5);
    ``test_deadband_makes_the_small_eps_fail`` shows what they need."""
    res = run_scenario(load_scenario(ARENA), workers=2)
    for alg in ("alg2", "alg3"):
        big = _rows(res, f"haic {alg} eps=0.05")
        small = [r for r in _rows(res, f"haic {alg} eps=0.005") if r["reached"]]
        assert len(big) == 50 and all(r["reached"] and r["status"] == "ok" for r in big)
        assert np.median([abs(r["y_N"]) for r in big]) > 3 * np.median(
            [abs(r["y_N"]) for r in small]
        )


@pytest.mark.slow
def test_deadband_makes_the_small_eps_fail():
    sc = load_scenario(
        SCENARIO_DIR / "arena_deadband.yaml", ["grid.plant.wheel_frictionloss=[0.2]"]
    )
    res = run_scenario(sc, workers=2)
    big = sum(r["reached"] for r in _rows(res, "haic alg2 eps=0.05 wheel_frictionloss=0.2"))
    small = sum(r["reached"] for r in _rows(res, "haic alg2 eps=0.005 wheel_frictionloss=0.2"))
    assert small < big
