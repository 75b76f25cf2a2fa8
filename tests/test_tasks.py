"""Task distributions (haic_mj/scenario/tasks.py): each seed draws its own task.

Checked: the draws stay inside their declared support, a run's draws depend on (seed,
run, part) alone — so a batch of runs draws exactly what each run draws alone, in any
order — the start geometry around the goal, and the raw-entry helpers that validate a
disturbance at both ends of its distributions and draw it per run.
"""

from __future__ import annotations

import numpy as np
import pytest
from pydantic import ValidationError

from haic_mj.scenario.tasks import (
    NORMAL_TRUNCATION,
    START_PART,
    Normal,
    RandomStarts,
    Uniform,
    as_distribution,
    at_ends,
    drawn,
    has_distributions,
    task_rng,
)


def test_uniform_draws_stay_in_their_interval_and_cover_it():
    d = Uniform.model_validate({"uniform": ["-pi/2", 1.0]})
    rng = np.random.default_rng(0)
    x = np.array([d.draw(rng) for _ in range(4000)])
    assert x.min() >= -np.pi / 2 and x.max() <= 1.0
    # Both ends are reached to within 1 % of the width, and the mean is the midpoint.
    assert x.min() < -np.pi / 2 + 0.03 and x.max() > 0.97
    assert abs(x.mean() - (1.0 - np.pi / 2) / 2) < 0.05


def test_normal_is_truncated_at_its_support():
    d = Normal.model_validate({"normal": [1.0, 0.5]})
    low, high = d.support()
    assert (low, high) == (1.0 - NORMAL_TRUNCATION * 0.5, 1.0 + NORMAL_TRUNCATION * 0.5)
    rng = np.random.default_rng(1)
    x = np.array([d.draw(rng) for _ in range(20000)])
    assert low <= x.min() and x.max() <= high
    assert abs(x.mean() - 1.0) < 0.02 and abs(x.std() - 0.5) < 0.02


@pytest.mark.parametrize(
    ("raw", "why"),
    [
        ({"uniform": [2, 1]}, "low <= high"),
        ({"normal": [0, -1]}, "std >= 0"),
        ({"uniform": [0, 1e300]}, "out of range"),
        ({"uniform": [0]}, "Field required"),
    ],
)
def test_malformed_distributions_are_refused(raw, why):
    with pytest.raises(ValidationError, match=why):
        as_distribution(raw)


def test_a_runs_draws_depend_on_seed_run_and_part_only():
    a = task_rng(7, 3, START_PART).random(5)
    assert np.array_equal(a, task_rng(7, 3, START_PART).random(5))
    for other in (task_rng(8, 3, START_PART), task_rng(7, 4, START_PART), task_rng(7, 3, 1)):
        assert not np.array_equal(a, other.random(5))


def test_a_batch_draws_what_each_run_draws_alone():
    starts = RandomStarts.model_validate(
        {"type": "random",
         "around_goal": {"distance": {"uniform": [0.3, 0.8]}, "bearing": {"uniform": ["-pi", "pi"]},
                         "heading": {"normal": [0, 0.5]}}}
    )  # fmt: skip
    goal = np.array([0.5, 0.5, 0.0])
    batch = starts.draw(0, range(32), goal)
    alone = np.concatenate([starts.draw(0, [r], goal) for r in reversed(range(32))])[::-1]
    assert batch.tobytes() == alone.tobytes()
    # Seeds are different tasks: no two of the 32 starts coincide.
    assert len({tuple(p) for p in batch.round(6)}) == 32


def test_around_goal_places_the_start_in_the_goals_frame():
    starts = RandomStarts.model_validate(
        {"type": "random", "around_goal": {"distance": 0.5, "bearing": "pi/2", "heading": 0.25}}
    )
    # A goal facing +y: bearing pi/2 in its frame points to -x in the world.
    (pose,) = starts.draw(0, [0], np.array([1.0, 2.0, np.pi / 2]))
    np.testing.assert_allclose(pose, [0.5, 2.0, np.pi / 2 + 0.25], atol=1e-12)


def test_a_box_start_draws_each_coordinate():
    starts = RandomStarts.model_validate(
        {"type": "random", "box": {"x": {"uniform": [-1, 1]}, "y": 0.25, "theta": 0}}
    )
    poses = starts.draw(3, range(200), np.zeros(3))
    assert (np.abs(poses[:, 0]) <= 1).all() and poses[:, 0].std() > 0.4
    assert (poses[:, 1] == 0.25).all() and (poses[:, 2] == 0).all()


@pytest.mark.parametrize(
    ("raw", "why"),
    [
        ({"type": "random"}, "exactly one"),
        ({"type": "random", "around_goal": {"distance": {"uniform": [-0.1, 1]}}}, ">= 0"),
        (
            {"type": "random", "box": {"x": 0, "y": 0}, "around_goal": {"distance": 1}},
            "exactly one",
        ),
    ],
)
def test_bad_random_starts_are_refused(raw, why):
    with pytest.raises(ValidationError, match=why):
        RandomStarts.model_validate(raw)


ENTRY = {
    "type": "push",
    "at": {"uniform": [20, 40]},
    "impulse": [0, {"normal": [2.0, 0.5]}],
    "duration": 0.2,
}


def test_entries_are_checked_at_both_ends_of_their_distributions():
    low, high = at_ends(ENTRY)
    assert low == {"type": "push", "at": 20.0, "impulse": [0, 0.0], "duration": 0.2}
    assert high == {"type": "push", "at": 40.0, "impulse": [0, 4.0], "duration": 0.2}
    assert has_distributions(ENTRY) and not has_distributions(low)
    # Without distributions the entry is handed back untouched (the same object).
    fixed = {"type": "push", "at": 30, "impulse": [0, 2.0]}
    assert at_ends(fixed)[0] is fixed and drawn(fixed, np.random.default_rng(0)) is fixed


def test_an_entry_is_drawn_in_its_own_order_from_its_own_generator():
    a = drawn(ENTRY, task_rng(0, 5, 1))
    b = drawn(ENTRY, task_rng(0, 5, 1))
    assert a == b and 20 <= a["at"] <= 40 and 0 <= a["impulse"][1] <= 4
    assert a["type"] == "push" and a["duration"] == 0.2 and a["impulse"][0] == 0
    assert drawn(ENTRY, task_rng(0, 6, 1)) != a
    assert ENTRY["at"] == {"uniform": [20, 40]}  # the raw entry is not changed


# ------------------------------------------------------------- in a scenario, end to end

RANDOM_SCENARIO = {
    "description": "random starts around the goal",
    "plant": {"type": "unicycle"},
    "dt": 0.1,
    "controllers": [{"type": "polar"}, {"type": "haic", "grid": {"eps": [0.01, 0.05]}}],
    "starts": {"type": "random",
               "around_goal": {"distance": {"uniform": [0.7, 1.45]},
                               "bearing": {"uniform": ["-pi", "pi"]},
                               "heading": {"uniform": ["-pi", "pi"]}}},
    "goals": [[0.5, 0.5, 0]],
    "repeats": 6,
    "seed": 4,
    "stop": {"rule": "duration", "timeout": 3, "hold": 0.5, "rho_tol": 0.02},
}  # fmt: skip


def test_random_starts_are_run_by_run_the_same_in_every_variant_and_worker_count(tmp_path):
    import haic_mj

    scenario = haic_mj.load(RANDOM_SCENARIO)
    starts = scenario.start_poses()
    assert starts.shape == (6, 3) and scenario.run_count() == 3 * 6
    d = np.hypot(*(starts[:, :2] - [0.5, 0.5]).T)
    assert ((0.7 <= d) & (d <= 1.45)).all()
    one = haic_mj.run(scenario, tmp_path / "one", workers=1)
    haic_mj.run(scenario, tmp_path / "two", workers=2)
    assert (tmp_path / "one" / "runs.csv").read_bytes() == (
        tmp_path / "two" / "runs.csv"
    ).read_bytes()
    by_run: dict[int, set] = {}
    for row in one.runs:
        by_run.setdefault(int(row["run"]), set()).add(
            (row["start_x"], row["start_y"], row["start_theta"])
        )
    assert sorted(by_run) == list(range(6))
    assert all(len(poses) == 1 for poses in by_run.values())  # every variant, the same start
    for r, (pose,) in by_run.items():
        np.testing.assert_allclose(pose, starts[r], rtol=0, atol=1e-12)


# ------------------------------------------------------------- drawn disturbance parameters

DRAWN = {
    **RANDOM_SCENARIO,
    "plant": {"type": "mujoco"},
    "controllers": [{"type": "polar", "params": {"rho_stop": 0.01}}],
    "repeats": 32,
    "stop": {"rule": "duration", "timeout": 2.0, "hold": 0.5, "rho_tol": 0.02},
    "record": {"enabled": True},
    "disturbances": [
        {"type": "push", "at": {"uniform": [0.3, 1.2]}, "duration": 0.2,
         "impulse": [0, {"normal": [2.0, 0.5]}]},
        {"type": "kidnap", "at": 1.5, "offset": [{"uniform": [-0.3, 0.3]}, 0, 0]},
    ],
}  # fmt: skip


def _run_rows(result, run: int) -> tuple:
    """A run's rows, events and series, as bytes where they are arrays."""
    i = int(np.flatnonzero(result.runs == run)[0])
    rows = [r for r in result.rows if r["run"] == run]
    events = [(e.k, e.text) for e in result.events if e.run == run]
    series = {k: v[i, : result.lengths[i]].tobytes() for k, v in result.series.items()}
    return rows, events, series


def test_drawn_parameters_are_each_runs_own_whatever_its_batch():
    """A run draws its push and kidnap from its own generator: the same in a batch of 32 as
    alone (lockstep MuJoCo), and different from run to run."""
    import haic_mj
    from haic_mj.runner.loop import simulate_batch

    scenario = haic_mj.load(DRAWN)
    full = simulate_batch(scenario, 0, np.arange(32))
    for run in (0, 17, 31):
        alone = simulate_batch(scenario, 0, np.array([run]))
        assert _run_rows(full, run) == _run_rows(alone, run)
    pushes = {e.text for e in full.events if e.text.startswith("push")}
    kidnaps = {e.text for e in full.events if "kidnap" in e.text}
    assert len(pushes) == 32 and len(kidnaps) == 32  # every run its own size and offset
    fired_at = {e.k for e in full.events if e.text.startswith("push")}
    assert len(fired_at) > 3 and min(fired_at) >= 3 and max(fired_at) <= 12  # at ∈ [0.3, 1.2]


def test_an_entry_is_validated_at_both_ends_of_its_distributions(tmp_path):
    import haic_mj
    from haic_mj.scenario import ScenarioError

    bad = {**DRAWN, "disturbances": [{"type": "push", "at": 1, "duration": {"uniform": [-1, 1]},
                                      "impulse": [0, 1]}]}  # fmt: skip
    with pytest.raises(ScenarioError, match=r"disturbances\[0\]\.duration"):
        haic_mj.load(bad)
    fault = {**DRAWN, "disturbances": [{"type": "sensor", "noise": {"uniform": [0, 1e-4]}}]}
    with pytest.raises(ScenarioError, match="world disturbance"):
        haic_mj.load(fault)
    # summary.json's resolved scenario keeps the distribution, so a resume compares it.
    resolved = haic_mj.load(DRAWN).resolved()
    assert resolved["disturbances"][0]["at"] == {"uniform": [0.3, 1.2]}


def test_a_malformed_distribution_in_a_suite_entry_is_one_located_error():
    """Found by tests/test_scenario_property.py's mutations: a distribution with a bad value
    inside a disturbance entry was a traceback, before the schema could locate it."""
    import haic_mj
    from haic_mj.scenario import ScenarioError

    for bad in ({"uniform": [2, 1]}, {"uniform": "abc"}, {"normal": [0]}):
        entry = {"type": "push", "at": bad, "impulse": [0, 1]}
        with pytest.raises(ScenarioError, match=r"suite\.push\.x\[0\]"):
            haic_mj.load({**DRAWN, "suite": {"push": {"x": [entry]}}})


def test_cells_pick_suite_cells_in_the_suites_order_with_the_same_draws():
    """``cells:`` runs part of a suite (a scenario that extends robustness.yaml, or
    ``--set cells=[...]``): the cells its patterns match, in the suite's order, each the
    very variant it is in the whole suite, drawn entries included, so its runs are the
    same runs."""
    import haic_mj

    whole = haic_mj.load("robustness")
    part = haic_mj.load("robustness", ['cells=["push:hard", "*:medium", "nominal:none"]'])
    cell = lambda v: f"{v.disturbance}:{v.level}"  # noqa: E731
    picked = [v for v in whole.variants
              if v.level == "medium" or cell(v) in ("push:hard", "nominal:none")]  # fmt: skip
    assert [v.model_dump() for v in part.variants] == [v.model_dump() for v in picked]
    assert [cell(v) for v in part.variants[:4]] == [
        "nominal:none", "kidnap:medium", "push:medium", "push:hard"]  # fmt: skip
    assert (part.start_poses() == whole.start_poses()).all()


def test_the_copied_tuning_cells_are_the_suites():
    """tuning_mpc_deployable.yaml copies five of robustness.yaml's cells (in its own order,
    which ``cells:`` would not keep): each must stay the suite's definition."""
    import haic_mj

    whole = {(v.disturbance, v.level): v.disturbances for v in haic_mj.load("robustness").variants}
    copy = haic_mj.load("tuning_mpc_deployable").variants
    assert {(v.disturbance, v.level) for v in copy} == {
        ("nominal", "none"), ("outliers", "hard"), ("sensor_noise", "hard"),
        ("latency", "medium"), ("push", "medium")}  # fmt: skip
    for v in copy:
        assert v.disturbances == whole[v.disturbance, v.level], (v.disturbance, v.level)
