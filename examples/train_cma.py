"""Train a linear or small MLP policy for *haic_mj/CodyPose-v0* with CMA-ES, small and real.

Two forms of the ``policy`` controller, each written into the scenario as YAML:

- ``--policy linear``: ``a = W (x, y, cos θ, sin θ, 1)``, ten weights (``params: {linear:
  ...}``). A smooth static feedback cannot make a nonholonomic robot's pose
  asymptotically stable (Brockett), and this one does not hold still at the goal.
- ``--policy mlp``: one tanh layer of ``--hidden`` units, its output squashed into the
  wheel limits (``params: {mlp: {hidden: ..., out: ...}}``, 58 weights at 8 units). Also
  smooth, so no better off by Brockett, but it can make the action vanish over a small
  region around the goal: the robot then stops inside the tolerance, which is all the
  suite's rule asks.

CMA-ES (the ``cma`` package, ``pip install "haic-mj[cma]"``) searches the weights. A
candidate's cost is, over ``--tasks`` episodes of the robustness suite's task
distribution drawn at scenario seed 2000 (which no evaluation uses), anew each generation:

    mean over episodes of  Σ c[k]  +  --near × Σ dt (log(1 + ρ/ρ_tol) + log(1 + |θ|/θ_tol))
                        +  --miss-cost × (not reached)

``Σ c[k]`` is the env's return with the sign flipped (J (4-4) of the whole episode).
Quadratic, it hardly tells a robot parked 5 cm off from one parked 1 cm off (600 periods
of 0.0025 against 0.0001); the second term, on the observed pose (ρ its distance, θ its
heading, ρ_tol = 2 cm and θ_tol = 0.1 rad the suite's tolerance), is graded down to the
millimetre and counts seconds, so the search pays for getting inside the tolerance early
and staying there. *reached* is the suite's own verdict at the episode's end (the whole
pose within the tolerance, at rest, over the final 2 s). ``--near 0 --miss-cost 0
--seconds 30`` is the cost the shipped linear policy was trained with.

Every candidate of a generation on every task is one sub-env of one lockstep vector env
(``gymnasium.make_vec``), on the ideal unicycle with the suite's sensor: one batch of
popsize × tasks robots per generation, its candidates on the same tasks. The unicycle,
not MuJoCo: a robot step costs about 100 times less (benchmarks/gym_vector.py), and the
evaluation on MuJoCo Cody then shows what the model gap costs.

Usage: ``python examples/train_cma.py [--policy mlp] [--hidden 8] [--generations 60]``
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import cma
import gymnasium as gym
import numpy as np

import haic_mj.envs  # noqa: F401  (registers the env)
from haic_mj.controllers.policy import OBS_DIM, linear_policy, mlp_policy

#: Scenario seed of the training tasks, and the first run index of the held-out tasks.
SEED, HELD_OUT = 2000, 10000
#: The suite's tolerance on the distance (m) and the heading (rad), and the period (s).
RHO_TOL, THETA_TOL, DT = 0.02, 0.1, 0.1


def near(obs: np.ndarray) -> np.ndarray:
    """``dt (log(1 + ρ/ρ_tol) + log(1 + |θ|/θ_tol))`` of observations ``(n, 4)``."""
    rho, theta = np.hypot(obs[:, 0], obs[:, 1]), np.arctan2(obs[:, 3], obs[:, 2])
    return DT * (np.log1p(rho / RHO_TOL) + np.log1p(np.abs(theta) / THETA_TOL))


def shape(args: argparse.Namespace) -> list[tuple[int, int]]:
    """The weight matrices of the policy, in the order of the flat parameter vector."""
    if args.policy == "linear":
        return [(2, OBS_DIM + 1)]
    return [(args.hidden, OBS_DIM + 1), (2, args.hidden + 1)]


def unflatten(x: np.ndarray, shapes: list[tuple[int, int]]) -> list[np.ndarray]:
    cuts = np.cumsum([r * c for r, c in shapes])[:-1]
    return [part.reshape(s) for part, s in zip(np.split(np.asarray(x), cuts), shapes, strict=True)]


def policy(x: np.ndarray, shapes: list[tuple[int, int]]) -> Callable[[np.ndarray], np.ndarray]:
    mats = unflatten(x, shapes)
    return linear_policy(mats[0]) if len(mats) == 1 else mlp_policy(*mats)


def episodes(venv, policies: list, tasks: int, first: int) -> dict[str, np.ndarray]:
    """Σ c[k] (``cost``), Σ :func:`near` (``near``) and the suite's verdict (``reached``),
    ``(candidates, tasks)`` each, of every policy on the tasks ``first .. first + tasks - 1``."""
    obs, _ = venv.reset(seed=[first + t for _ in policies for t in range(tasks)])
    out = {"cost": np.zeros(venv.num_envs), "near": np.zeros(venv.num_envs)}
    reached = np.zeros(venv.num_envs, dtype=bool)
    running = np.ones(venv.num_envs, dtype=bool)
    while running.any():
        out["near"] += np.where(running, near(obs), 0.0)
        actions = [p(obs[c * tasks : (c + 1) * tasks]) for c, p in enumerate(policies)]
        obs, reward, terminated, truncated, info = venv.step(np.concatenate(actions))
        out["cost"] -= np.where(running, reward, 0.0)
        reached |= running & info["reached"]
        running &= ~(terminated | truncated)
    out["reached"] = reached
    return {k: v.reshape(len(policies), tasks) for k, v in out.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--policy", choices=("linear", "mlp"), default="linear")
    ap.add_argument("--hidden", type=int, default=8, help="tanh units of the mlp")
    ap.add_argument("--generations", type=int, default=60)
    ap.add_argument("--tasks", type=int, default=16, help="episodes per candidate")
    ap.add_argument("--popsize", type=int, default=10)
    ap.add_argument("--sigma", type=float, default=0.5, help="CMA-ES initial step size")
    ap.add_argument("--seconds", type=float, default=30.0, help="episode length, s")
    ap.add_argument("--near", type=float, default=0.0, help="weight of the log-distance term")
    ap.add_argument("--miss-cost", type=float, default=0.0, help="cost of a missed goal")
    args = ap.parse_args()
    shapes = shape(args)
    train = [f"seed={SEED}", f"stop.timeout={args.seconds}"]
    venv = gym.make_vec("haic_mj/CodyPose-v0", num_envs=args.popsize * args.tasks,
                        plant="unicycle", overrides=train)  # fmt: skip
    dims = sum(r * c for r, c in shapes)
    es = cma.CMAEvolutionStrategy(np.zeros(dims), args.sigma,
                                  {"popsize": args.popsize, "seed": 1, "verbose": -9})  # fmt: skip
    wall, cpu = time.perf_counter(), time.process_time()
    for g in range(args.generations):
        candidates = es.ask()
        ep = episodes(venv, [policy(x, shapes) for x in candidates], args.tasks, g * args.tasks)
        reached = ep["reached"]
        score = ep["cost"] + args.near * ep["near"] + args.miss_cost * ~reached
        es.tell(candidates, list(score.mean(axis=1)))
        if g % 10 == 0 or g == args.generations - 1:
            print(f"generation {g + 1}: best {es.result.fbest:.2f}, median "
                  f"{np.median(es.fit.fit):.2f}, reached {reached.sum(axis=1).max()}"
                  f"/{args.tasks} at most", flush=True)  # fmt: skip
    print(f"{args.generations} generations, {dims} weights: {time.perf_counter() - wall:.0f} s "
          f"wall, {time.process_time() - cpu:.0f} s CPU")  # fmt: skip
    best = es.result.xfavorite
    held = gym.make_vec("haic_mj/CodyPose-v0", num_envs=2 * args.tasks, plant="unicycle",
                        overrides=[f"seed={SEED}"])  # fmt: skip
    ep = episodes(held, [policy(best, shapes), policy(0 * best, shapes)], args.tasks, HELD_OUT)
    cost, reached = ep["cost"], ep["reached"]
    print(f"held out ({args.tasks} tasks no generation drew, 120 s): mean Σ c "
          f"{cost[0].mean():.1f} (stand still {cost[1].mean():.1f}), reached "
          f"{reached[0].sum()}/{args.tasks}")  # fmt: skip
    print(yaml_params(unflatten(best, shapes)))


def yaml_params(mats: list[np.ndarray]) -> str:
    """The trained weights as the policy controller's ``params`` (YAML flow style)."""

    def rows(m: np.ndarray) -> str:
        return "[" + ", ".join("[" + ", ".join(f"{w:.4g}" for w in r) + "]" for r in m) + "]"

    if len(mats) == 1:
        return f"params: {{linear: {rows(mats[0])}}}"
    return f"params:\n  mlp:\n    hidden: {rows(mats[0])}\n    out: {rows(mats[1])}"


if __name__ == "__main__":
    main()
