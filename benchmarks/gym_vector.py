"""Speed of ``gymnasium.make_vec("haic_mj/CodyPose-v0")`` against ``SyncVectorEnv``.

The vector env steps its N robots as one lockstep batch of the runner (sensor, policy
controller, frames, metrics, the plant once per period for all; on MuJoCo each robot's 50
physics steps one ``mujoco.rollout`` on its own ``MjData``); ``SyncVectorEnv`` steps N
single envs one after the other, each a batch of one. Both run on one core (MuJoCo's
``threads`` at 1), nominal cell of the robustness suite, the same fixed random actions,
on each plant named by ``--plant`` (the ideal unicycle and MuJoCo Cody by default).

Time is this process's CPU time (``time.process_time``), not the wall clock: on a shared
machine the wall clock counts the other processes' turns too, and both sides are
single-threaded. Measured in pairs, as ``mujoco_loop.py`` does: the two sides back to back,
in alternating order, several rounds; printed are each side's robot steps per CPU second
(robots × vector steps), the median of the per-round ratios with their range, and the
bound. The bound: the lockstep env cannot step faster than its plant, so the ratio is at
most sync's time per vector step over the time the lockstep env's plant takes per step
(``Plant.apply``, timed around each call on both sides). The goal of issue 25 is a ratio
>= 5 at N = 32.

Usage: ``python benchmarks/gym_vector.py [--plant unicycle mujoco] [--envs 32] [--steps 50]
[--rounds 3]``
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

from haic_mj.envs import ENV_ID

OVERRIDES = {"mujoco": ["plant.threads=1"], "unicycle": []}
#: CPU seconds spent in the plant's ``apply``, accumulated by :func:`timed`.
PHYSICS = [0.0]
#: The plant classes whose ``apply`` is timed.
TIMED: set[type] = set()


def timed(apply):
    """``Plant.apply`` that adds its CPU time to :data:`PHYSICS`."""

    def wrapper(self, *args, **kwargs):
        t0 = time.process_time()
        apply(self, *args, **kwargs)
        PHYSICS[0] += time.process_time() - t0

    return wrapper


def cpu_per_step(venv, actions: np.ndarray) -> tuple[float, float]:
    """CPU seconds per vector step over ``len(actions)`` steps: in all, and in the plant."""
    venv.reset(seed=0)
    PHYSICS[0], t0 = 0.0, time.process_time()
    for a in actions:
        venv.step(a)
    return (time.process_time() - t0) / len(actions), PHYSICS[0] / len(actions)


def bench(plant: str, args: argparse.Namespace) -> None:
    kw = {"plant": plant, "overrides": OVERRIDES[plant]}
    lockstep = gym.make_vec(ENV_ID, num_envs=args.envs, **kw)
    sync = gym.make_vec(ENV_ID, num_envs=args.envs, vectorization_mode="sync", **kw)
    lockstep.reset(seed=0)
    cls = type(lockstep.unwrapped.batches[0][0].plant)
    if cls not in TIMED:
        cls.apply, _ = timed(cls.apply), TIMED.add(cls)
    print(f"{plant}: {type(lockstep.unwrapped).__name__} vs {type(sync.unwrapped).__name__}, "
          f"{args.envs} robots, {args.steps} steps a round")  # fmt: skip
    rng = np.random.default_rng(0)
    low, high = lockstep.single_action_space.low, lockstep.single_action_space.high
    actions = rng.uniform(low, high, (args.steps, args.envs, 2))
    ratios, bounds = [], []
    for r in range(args.rounds):
        sides = [("lockstep", lockstep), ("sync", sync)]
        if r % 2:
            sides.reverse()
        t = {name: cpu_per_step(env, actions) for name, env in sides}
        (lock, lock_phys), (sy, sync_phys) = t["lockstep"], t["sync"]
        ratios.append(sy / lock)
        bounds.append(sy / lock_phys)
        print(f"  round {r + 1}: lockstep {args.envs / lock:.0f} robot steps/s "
              f"({1e3 * lock:.2f} ms a step, plant {1e3 * lock_phys:.2f}), sync "
              f"{args.envs / sy:.0f} ({1e3 * sy:.2f} ms, plant {1e3 * sync_phys:.2f}), "
              f"ratio {ratios[-1]:.2f}, bound {bounds[-1]:.2f}")  # fmt: skip
    print(f"  {plant}: lockstep / SyncVectorEnv median {np.median(ratios):.2f} (range "
          f"{min(ratios):.2f}-{max(ratios):.2f}, {args.rounds} rounds); bound sync / lockstep "
          f"plant median {np.median(bounds):.2f}")  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plant", nargs="+", choices=tuple(OVERRIDES), default=list(OVERRIDES))
    ap.add_argument("--envs", type=int, default=32)
    ap.add_argument("--steps", type=int, default=50, help="vector steps per round and side")
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args()
    for plant in args.plant:
        bench(plant, args)


if __name__ == "__main__":
    main()
