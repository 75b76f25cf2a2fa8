"""Speed of ``gymnasium.make_vec("haic_mj/CodyPose-v0")`` against ``SyncVectorEnv``.

The vector env steps its N robots as one lockstep batch of the runner (sensor, policy
controller, frames, metrics once per period for all; each robot's 50 physics steps one
``mujoco.rollout`` on its own ``MjData``); ``SyncVectorEnv`` steps N single envs one after
the other, each a batch of one. Both run on one core (the plant's ``threads`` at 1), on
MuJoCo Cody, nominal cell of the robustness suite, the same fixed random actions.

Time is this process's CPU time (``time.process_time``), not the wall clock: on a shared
machine the wall clock counts the other processes' turns too, and both sides are
single-threaded. Measured in pairs, as ``mujoco_loop.py`` does: the two sides back to back, in
alternating order, several rounds; printed are each side's robot steps per CPU second
(robots × vector steps) and the median of the per-round ratios with their range. The goal of
issue 25 is a ratio >= 5 at N = 32.

Usage: ``python benchmarks/gym_vector.py [--envs 32] [--steps 50] [--rounds 3]``
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

from haic_mj.envs import ENV_ID

KW = {"plant": "mujoco", "overrides": ["plant.threads=1"]}


def steps_per_s(venv, actions: np.ndarray) -> float:
    """Robot steps per CPU second of this process over ``len(actions)`` vector steps."""
    venv.reset(seed=0)
    t0 = time.process_time()
    for a in actions:
        venv.step(a)
    return actions.shape[0] * actions.shape[1] / (time.process_time() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--envs", type=int, default=32)
    ap.add_argument("--steps", type=int, default=50, help="vector steps per round and side")
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args()
    lockstep = gym.make_vec(ENV_ID, num_envs=args.envs, **KW)
    sync = gym.make_vec(ENV_ID, num_envs=args.envs, vectorization_mode="sync", **KW)
    print(f"{type(lockstep.unwrapped).__name__} vs {type(sync.unwrapped).__name__}, "
          f"{args.envs} robots, {args.steps} steps a round")  # fmt: skip
    rng = np.random.default_rng(0)
    low, high = lockstep.single_action_space.low, lockstep.single_action_space.high
    actions = rng.uniform(low, high, (args.steps, args.envs, 2))
    ratios = []
    for r in range(args.rounds):
        sides = [("lockstep", lockstep), ("sync", sync)]
        if r % 2:
            sides.reverse()
        speed = {name: steps_per_s(env, actions) for name, env in sides}
        ratios.append(speed["lockstep"] / speed["sync"])
        print(f"round {r + 1}: lockstep {speed['lockstep']:.0f} robot steps/s, "
              f"sync {speed['sync']:.0f}, ratio {ratios[-1]:.2f}")  # fmt: skip
    print(f"lockstep / SyncVectorEnv: median {np.median(ratios):.2f} "
          f"(range {min(ratios):.2f}-{max(ratios):.2f}, {args.rounds} rounds)")  # fmt: skip


if __name__ == "__main__":
    main()
