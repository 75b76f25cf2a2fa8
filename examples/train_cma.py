"""Train a linear policy for *haic_mj/CodyPose-v0* with CMA-ES, small and real.

The policy is ``a = W (x, y, cos θ, sin θ, 1)``, ten weights, the ``policy``
controller's ``linear`` form, so the result is a line of YAML that runs in any scenario
(``scenarios/policy_vs_haic.yaml`` holds the one trained here). CMA-ES (the ``cma``
package, ``pip install "haic-mj[cma]"``) searches the weights; a candidate's cost is its
mean ``Σ c[k]`` (the env's return with the sign flipped, J (4-4) of a whole episode) over
``--tasks`` episodes of the robustness suite's task distribution, drawn at scenario seed
2000, which no evaluation uses, anew each generation.

Every candidate of a generation on every task is one sub-env of one lockstep vector env
(``gymnasium.make_vec``), on the ideal unicycle with the suite's sensor, 30 s episodes:
one batch of popsize × tasks robots per generation, its candidates on the same tasks.

Usage: ``python examples/train_cma.py [--generations 60] [--tasks 16] [--popsize 10]``
"""

from __future__ import annotations

import argparse
import time

import cma
import gymnasium as gym
import numpy as np

import haic_mj.envs  # noqa: F401  (registers the env)
from haic_mj.controllers.policy import linear_policy

TRAIN = ["seed=2000", "stop.timeout=30"]
SHAPE = (2, 5)


def costs(venv, candidates: list[np.ndarray], tasks: int, first: int) -> list[float]:
    """Mean Σ c[k] of each candidate over the tasks ``first .. first + tasks - 1``."""
    obs, _ = venv.reset(seed=[first + t for _ in candidates for t in range(tasks)])
    policies = [linear_policy(np.reshape(w, SHAPE)) for w in candidates]
    total = np.zeros(venv.num_envs)
    running = np.ones(venv.num_envs, dtype=bool)
    while running.any():
        actions = [p(obs[c * tasks : (c + 1) * tasks]) for c, p in enumerate(policies)]
        obs, reward, terminated, truncated, _ = venv.step(np.concatenate(actions))
        total -= np.where(running, reward, 0.0)
        running &= ~(terminated | truncated)
    return list(total.reshape(len(candidates), tasks).mean(axis=1))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--generations", type=int, default=60)
    ap.add_argument("--tasks", type=int, default=16, help="episodes per candidate")
    ap.add_argument("--popsize", type=int, default=10)
    ap.add_argument("--sigma", type=float, default=0.5, help="CMA-ES initial step size")
    args = ap.parse_args()
    venv = gym.make_vec("haic_mj/CodyPose-v0", num_envs=args.popsize * args.tasks,
                        plant="unicycle", overrides=TRAIN)  # fmt: skip
    es = cma.CMAEvolutionStrategy(np.zeros(SHAPE).ravel(), args.sigma,
                                  {"popsize": args.popsize, "seed": 1, "verbose": -9})  # fmt: skip
    wall, cpu = time.perf_counter(), time.process_time()
    for g in range(args.generations):
        candidates = es.ask()
        es.tell(candidates, costs(venv, candidates, args.tasks, g * args.tasks))
        if g % 10 == 0 or g == args.generations - 1:
            print(f"generation {g + 1}: best {es.result.fbest:.2f}, median "
                  f"{np.median(es.fit.fit):.2f} (mean Σ c over {args.tasks} tasks)")  # fmt: skip
    weights = np.reshape(es.result.xfavorite, SHAPE)
    print(f"{args.generations} generations: {time.perf_counter() - wall:.0f} s wall, "
          f"{time.process_time() - cpu:.0f} s CPU")  # fmt: skip
    rows = ", ".join("[" + ", ".join(f"{w:.4g}" for w in row) + "]" for row in weights)
    print(f"params: {{linear: [{rows}]}}")


if __name__ == "__main__":
    main()
