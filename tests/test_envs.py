"""``haic_mj/CodyPose-v0``: Gymnasium's checker, an episode against a haic-mj run, and the
lockstep vector env against the single env, bitwise.

Short episodes (``stop.timeout`` of a second or two) keep it cheap; the suite's cells
that act from the start (a slippery floor, sensor outliers) are the disturbed settings.
"""

from __future__ import annotations

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium", reason="the gym extra (gymnasium) is not installed")
from gymnasium.utils.env_checker import check_env  # noqa: E402

import haic_mj  # noqa: E402
from haic_mj.controllers.policy import ACTION_HIGH  # noqa: E402
from haic_mj.envs import ENV_ID, CodyPoseVectorEnv  # noqa: E402
from haic_mj.envs.cody import task_scenario  # noqa: E402
from haic_mj.scenario import ScenarioError  # noqa: E402
from tests.test_policy import linear  # noqa: E402

SHORT = ("stop.timeout=1", "stop.hold=0.5")


@pytest.mark.parametrize(
    "plant, disturbance, level",
    [("unicycle", "nominal", "none"), ("mujoco", "nominal", "none"), ("mujoco", "floor", "hard"),
     ("unicycle", "outliers", "hard")],
)  # fmt: skip
def test_check_env_passes(plant, disturbance, level):
    env = gym.make(ENV_ID, plant=plant, disturbance=disturbance, level=level, overrides=SHORT)
    check_env(env.unwrapped, skip_render_check=True)
    obs, info = env.reset(seed=3)
    assert env.observation_space.contains(obs) and info == {"run": 3}


def test_an_episode_is_the_haic_mj_run_of_its_seed(tmp_path):
    """Run s of the env is run s of ``haic-mj run`` with the policy as the controller."""
    over = ("stop.timeout=2", "stop.hold=0.5")
    env = gym.make(ENV_ID, disturbance="floor", level="hard", overrides=over)
    scenario = task_scenario("robustness", None, "floor", "hard", over)
    policy = "{type: policy, params: {callable: 'tests.test_policy:linear'}}"
    ran = haic_mj.run(
        haic_mj.load(scenario.raw, [f"controllers=[{policy}]", "record.enabled=true", "repeats=2"]),
        out=tmp_path / "run", workers=1,
    )  # fmt: skip
    (variant,) = ran.variants
    for seed in (0, 1):
        obs, _ = env.reset(seed=seed)
        seen, rewards, done = [obs], [], False
        while not done:
            obs, reward, terminated, truncated, info = env.step(linear(obs))
            seen.append(obs)
            rewards.append(reward)
            done = terminated or truncated
        assert truncated and not terminated  # the duration rule ends every run at its timeout
        assert len(rewards) == 20
        np.testing.assert_array_equal(ran.series(variant, "ctrl.observation")[seed], seen[:-1])
        np.testing.assert_array_equal(-ran.series(variant, "c")[seed], rewards)
        u = ran.series(variant, "u")[seed]
        assert (np.abs(u) <= ACTION_HIGH).all()
        row = next(r for r in ran.runs if r["run"] == seed)
        assert info["reached"] == row["reached"]


def _drive(venv, seed: int, steps: int) -> list[tuple]:
    obs, _ = venv.reset(seed=seed)
    out = [(obs, None, None, None)]
    for _ in range(steps):
        obs, reward, terminated, truncated, _ = venv.step(linear(obs))
        out.append((obs, reward, terminated, truncated))
    return out


def test_the_vector_env_is_the_single_env_run_by_run_bitwise():
    """make_vec's lockstep batch, next-step autoreset, against each seed's own env.

    A tolerance rule that holds at once for starts within 1.2 m ends some episodes after
    3 periods and the others at the 1 s timeout, so resets come at different steps.
    """
    over = ("stop.rule=tolerance", "stop.rho_tol=1.2", "stop.theta_tol=4", "stop.v_tol=10",
            "stop.omega_tol=10", "stop.hold=0.3", "stop.timeout=1")  # fmt: skip
    n, steps, seed = 4, 24, 11
    venv = gym.make_vec(ENV_ID, num_envs=n, plant="mujoco", overrides=over)
    assert isinstance(venv.unwrapped, CodyPoseVectorEnv)
    traj = _drive(venv, seed, steps)
    ends = np.array([t[2] | t[3] for t in traj[1:]])
    assert ends.any(axis=1).sum() > ends.all(axis=1).sum()  # some steps end only some
    assert ends.sum(axis=0).min() >= 2  # every sub-env was reset at least twice
    for i in range(n):
        env = gym.make(ENV_ID, plant="mujoco", overrides=over)
        obs, _ = env.reset(seed=seed + i)
        np.testing.assert_array_equal(obs, traj[0][0][i])
        ended = False
        for k in range(steps):
            if ended:  # next-step autoreset: the reset observation, no reward
                (obs, _), reward, terminated, truncated = env.reset(), 0.0, False, False
            else:
                obs, reward, terminated, truncated, _ = env.step(linear(obs))
            v_obs, v_reward, v_term, v_trunc = traj[k + 1]
            np.testing.assert_array_equal(obs, v_obs[i])
            assert (reward, terminated, truncated) == (v_reward[i], v_term[i], v_trunc[i])
            ended = terminated or truncated


def test_an_unknown_cell_names_the_cells():
    with pytest.raises(ScenarioError, match=r"no suite cell floor/extreme; .* floor/hard"):
        gym.make(ENV_ID, disturbance="floor", level="extreme")
    with pytest.raises(ScenarioError, match="no suite"):
        gym.make(ENV_ID, scenario="thesis_noise", disturbance="floor", level="hard")


def test_a_scenario_of_many_variants_gives_one_task():
    """The env runs one controller on one cell: a scenario's grid and design are dropped,
    so the calibration search's 256 points x 2 eps become the one agent variant."""
    assert len(task_scenario("thesis_calibration_search").variants) == 1
    assert len(task_scenario("thesis_calibration").variants) == 1
