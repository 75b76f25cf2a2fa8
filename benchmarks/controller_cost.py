"""Compute cost per control step of every controller, on the same states (issue: baselines).

Each controller is stepped for one robot along the same recorded closed-loop trajectory
(HAIC from a sweep start on the unicycle), so all see identical observations. Prints µs
per step (median, p95), the ratio MPC / HAIC, and the wall time of
``haic-mj run scenarios/compare.yaml`` with 1 and 2 workers, all measured in this run.

Usage: ``python benchmarks/controller_cost.py [--steps N]``
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time

import numpy as np
from _bench import fresh_out

from haic_mj import SCENARIO_DIR
from haic_mj.controllers.base import Observation, controller_params, make_controller
from haic_mj.controllers.haic import HAIC, HAICParams
from haic_mj.controllers.haic_single import HAICSingle
from haic_mj.plants.unicycle import Unicycle


def trajectory(steps: int) -> np.ndarray:
    """Goal-frame poses of HAIC from the 60° sweep start: the states every controller sees."""
    phi = np.radians(60)
    plant, ctrl = Unicycle(), HAIC(HAICParams())
    plant.reset(np.array([[np.cos(phi), np.sin(phi), phi]]))
    ctrl.reset(Observation.first(plant.pose))
    poses = []
    for _ in range(steps):
        poses.append(plant.pose)
        plant.apply(ctrl.step(Observation(plant.pose, np.zeros(1, bool))), 0.1)
    return np.array(poses)


def time_batched(name: str, poses: np.ndarray) -> np.ndarray:
    ctrl = make_controller(name, controller_params(name, {}, dt=0.1))
    ctrl.reset(Observation.first(poses[0]))
    no = np.zeros(1, bool)
    out = np.empty(len(poses))
    for k, z in enumerate(poses):
        t0 = time.perf_counter()
        ctrl.step(Observation(z, no))
        out[k] = time.perf_counter() - t0
    return out * 1e6


def time_single(poses: np.ndarray) -> np.ndarray:
    ctrl = HAICSingle()
    ctrl.reset(*poses[0, 0])
    out = np.empty(len(poses))
    for k, z in enumerate(poses):
        x, y, th = z[0]
        t0 = time.perf_counter()
        ctrl.step(x, y, th)
        out[k] = time.perf_counter() - t0
    return out * 1e6


def wall(workers: int) -> float:
    t0 = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "haic_mj.cli", "run", str(SCENARIO_DIR / "compare.yaml"),
         "--workers", str(workers), "--quiet", "--out", fresh_out()],
        check=True,
    )  # fmt: skip
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=600)
    args = ap.parse_args()
    poses = trajectory(args.steps)
    rows = {
        "aic (batched, B=1)": time_batched("aic", poses),
        "haic (batched, B=1)": time_batched("haic", poses),
        "haic (HAICSingle)": time_single(poses),
        "polar (batched, B=1)": time_batched("polar", poses),
        "mpc (CasADi/IPOPT)": time_batched("mpc", poses),
    }
    print(
        f"{'controller':<24} {'median us':>12} {'p95 us':>12}   ({args.steps} steps, same states)"
    )
    for name, us in rows.items():
        print(f"{name:<24} {np.median(us):12.1f} {np.percentile(us, 95):12.1f}")
    mpc = np.median(rows["mpc (CasADi/IPOPT)"])
    print(f"ratio MPC / HAIC (batched):   {mpc / np.median(rows['haic (batched, B=1)']):8.0f} x")
    print(f"ratio MPC / HAIC (single):    {mpc / np.median(rows['haic (HAICSingle)']):8.0f} x"
          "  (goal >= 300)")  # fmt: skip
    w1, w2 = wall(1), wall(2)
    print(f"haic-mj run compare.yaml: {w1:.2f} s with 1 worker, {w2:.2f} s with 2 "
          f"(speed-up {w1 / w2:.2f})")  # fmt: skip


if __name__ == "__main__":
    main()
