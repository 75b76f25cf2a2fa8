"""The thesis' chapter 4 (and section 3-3) reproduced from the shipped scenarios; chapter 5's
arena compared per trajectory, in the thesis' own counts and unit."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from haic_mj import SCENARIO_DIR
from haic_mj.report.thesis import (
    THESIS_ARENA_PER_TRAJECTORY,
    THESIS_ARENA_REACHED,
    arena_table,
    per_trajectory,
)
from haic_mj.runner.executors import run_scenario
from haic_mj.scenario import load_scenario


def _by_variant(results):
    out = {}
    for r in results.rows:
        out.setdefault(r["variant"], []).append(r)
    return out


@pytest.fixture(scope="module")
def sweep():
    # The HAIC rows only: the MPC row is test_baselines_in_scenarios' (slow) business.
    haic_only = "controllers=[{type: haic, grid: {eps: [1.0e-3, 1.0e-2]}}]"
    sc = load_scenario(SCENARIO_DIR / "thesis_sweep.yaml", [haic_only])
    return _by_variant(run_scenario(sc, workers=1))


def test_sweep_has_the_1801_thesis_starts(sweep):
    rows = sweep["haic eps=0.001"]
    assert len(rows) == 1801
    phi = np.array([r["start_theta"] for r in rows])
    assert np.allclose(np.degrees(phi), np.arange(1801) / 10)
    assert np.allclose([r["start_x"] for r in rows], np.cos(phi))


def test_sweep_all_starts_converge_for_both_eps(sweep):
    for name in ("haic eps=0.001", "haic eps=0.01"):
        rows = sweep[name]
        assert all(r["converged"] for r in rows), name
        assert all(abs(r["x_N"]) < 1e-3 and abs(r["theta_N"]) < 1e-3 for r in rows)


def test_sweep_larger_eps_is_faster_with_larger_y_error(sweep):
    """Section 4-1: a larger ε converges sooner but leaves a larger |y| and c[N]."""

    def med(name, key):
        return float(np.median([abs(r[key]) for r in sweep[name]]))

    assert med("haic eps=0.01", "t_conv") < med("haic eps=0.001", "t_conv")
    assert med("haic eps=0.01", "y_N") > med("haic eps=0.001", "y_N")
    assert med("haic eps=0.01", "c_N") > med("haic eps=0.001", "c_N")


@pytest.fixture(scope="module")
def noise():
    return _by_variant(run_scenario(load_scenario(SCENARIO_DIR / "thesis_noise.yaml"), workers=1))


def _settled_share(noise, eps, sigma):
    rows = noise[f"haic eps={eps} sigma_n={sigma}"]
    assert len(rows) == 10 and all(r["settled"] is not None for r in rows)
    return np.mean([r["settled"] for r in rows])


def test_noise_eps_1e3_settles_at_low_noise_only(noise):
    """Section 4-2: θ settles at σ_n = 1e-5 (Fig. 4-14), never at 1e-3 (Fig. 4-16)."""
    assert _settled_share(noise, "0.001", "1e-05") == 1.0
    assert _settled_share(noise, "0.001", "0.001") == 0.0


def test_noise_eps_1e2_settles_again_at_high_noise(noise):
    """Fig. 4-17: raising ε to 1e-2 brings θ back at σ_n = 1e-3 (8 of 10 seeds measured;
    the other two chatter across ε late in the run, see README)."""
    assert _settled_share(noise, "0.01", "0.001") >= 0.7


def test_aic_limit():
    res = _by_variant(run_scenario(load_scenario(SCENARIO_DIR / "aic_limit.yaml"), workers=1))
    (aic,), (haic,) = res["aic"], res["haic"]
    assert not aic["converged"] and (aic["x_N"], aic["y_N"], aic["theta_N"]) == (0.0, 1.0, 0.0)
    assert haic["converged"] and abs(haic["y_N"]) < 0.01


def _laps(name: str, reached: list[int]) -> list[dict]:
    """One run of 10 laps of goals 1..5; goal g reached in its first ``reached[g - 1]`` laps."""
    return [{"variant": name, "controller": name, "lap": lap, "goal": g,
             "reached": lap <= reached[g - 1], "x_N": 0.001, "y_N": 0.01, "theta_N": 0.02}
            for lap in range(1, 11) for g in range(1, 6)]  # fmt: skip


def _eps(eps: float, alg3: bool = False) -> SimpleNamespace:
    return SimpleNamespace(params=SimpleNamespace(eps=eps, reset_on_goal=alg3))


def test_chapter5_counts_are_the_thesis_per_trajectory():
    """Section 5-2: eps = 0.05 reaches all 50; eps = 0.005 traj-3 1/10 (Fig. 5-9), traj-4
    5/10 (Fig. 5-10), the other three 10/10 (Fig. 5-8's 30 samples): 36/50, not 30/50."""
    assert THESIS_ARENA_PER_TRAJECTORY[0.05] == (10, 10, 10, 10, 10)
    assert THESIS_ARENA_PER_TRAJECTORY[0.005] == (10, 10, 1, 5, 10)
    assert THESIS_ARENA_REACHED == {0.05: 50, 0.005: 36}


def test_arena_comparison_is_per_trajectory_in_attempts_of_one_run_without_a_p_value():
    rows = _laps("all", [10] * 5) + _laps("calibrated", [10, 10, 10, 0, 10])
    counts = per_trajectory(_laps("all", [10] * 5), 0.005)
    assert counts is not None
    assert [(c.trajectory, c.ours, c.theirs, c.laps) for c in counts] == [
        (1, 10, 10, 10), (2, 10, 10, 10), (3, 10, 1, 10), (4, 10, 5, 10), (5, 10, 10, 10),
    ]  # fmt: skip
    text = arena_table(rows, {"all": _eps(0.005), "calibrated": _eps(0.005)})
    ours = text.split("against the thesis")[1]
    assert "unit: attempts of one run" in ours and "not independent trials" in ours
    assert "p =" not in text and "Fisher" not in text
    assert ("all: 50/50 reached (thesis 36/50): NOT reproduced on traj-3 (all reached "
            "where the thesis missed 9), traj-4 (all reached where the thesis missed 5)"
            ) in ours  # fmt: skip
    # The calibrated arena's traj-3 10/10 and traj-4 0/10: the opposite of the thesis.
    assert ("calibrated: 40/50 reached (thesis 36/50): NOT reproduced on traj-3 (all reached "
            "where the thesis missed 9), traj-4 (0 against 5 reached)") in ours  # fmt: skip
    row = next(line for line in ours.splitlines() if line.startswith("| calibrated "))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells == ["calibrated", "10 vs 10", "10 vs 10", "10 vs 1", "0 vs 5", "10 vs 10"]


def test_arena_comparison_names_what_it_leaves_out():
    rows = _laps("steady", [10] * 5) + _laps("reset", [10] * 5) + _laps("other", [10] * 5)
    variants = {"steady": _eps(0.05), "reset": _eps(0.005, alg3=True), "other": _eps(0.01)}
    text = arena_table(rows, variants)
    assert "steady: 50/50 reached (thesis 50/50): as in the thesis" in text
    assert "reset: Algorithm 3 was not run on the robot in the thesis" in text
    assert "other:" not in text  # the thesis has no eps = 0.01 count
    assert per_trajectory(_laps("x", [10] * 5)[:-1], 0.005) is None  # not 10 laps of each
    assert "no variant with the thesis" in arena_table(rows)
