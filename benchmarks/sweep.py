"""Speed of the thesis sweep (issue: foundation): batched against one-run-at-a-time.

Prints, measured in this one process:
* the wall time of both ε of the 1801-start sweep (3602 runs) stepped as numpy batches
  (the runner's ``simulate_batch``, one batch per ε);
* the same controller and plant stepped one run at a time in a Python loop (B = 1),
  on a subsample of the starts, scaled to 3602 runs; and the ratio;
* µs per HAIC step for a single robot;
* the wall time of ``haic-mj run scenarios/thesis_sweep.yaml --workers 1``, start-up
  included, as a subprocess.

Usage: ``python benchmarks/sweep.py [--loop-every N]``
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time

import numpy as np
from _bench import fresh_out

from haic_mj import SCENARIO_DIR
from haic_mj.controllers.base import Observation
from haic_mj.controllers.haic import HAIC
from haic_mj.frames import to_goal_frame
from haic_mj.metrics import AttemptMetrics
from haic_mj.plants.unicycle import Unicycle
from haic_mj.runner.loop import simulate_batch
from haic_mj.scenario import load_scenario


def one_at_a_time(scenario, starts: np.ndarray) -> float:
    """The same closed loop, B = 1, a Python loop over runs; returns seconds."""
    t0 = time.perf_counter()
    zero = np.zeros(1, dtype=bool)
    goal = np.zeros((1, 3))
    for variant in scenario.variants:
        for z0 in starts:
            plant = Unicycle()
            plant.reset(z0[None])
            ctrl = HAIC(variant.params)
            metrics = AttemptMetrics(1, 1e-3, 0.01)
            ctrl.reset(Observation.first(to_goal_frame(plant.pose, goal)))
            for _ in range(3000):
                z = to_goal_frame(plant.pose, goal)
                u = ctrl.step(Observation(z, zero))
                if metrics.update(~zero, z, u)[0]:
                    break
                plant.apply(u, 0.1)
    return time.perf_counter() - t0


def single_step_us(params, n: int = 20000) -> float:
    ctrl = HAIC(params)
    obs = Observation.first(np.array([[0.3, -0.2, 0.1]]))
    ctrl.reset(obs)
    t0 = time.perf_counter()
    for _ in range(n):
        ctrl.step(obs)
    return 1e6 * (time.perf_counter() - t0) / n


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--loop-every", type=int, default=20, help="subsample for the loop")
    args = ap.parse_args()
    # HAIC only: the scenario's MPC row is timed by benchmarks/controller_cost.py.
    haic_only = "controllers=[{type: haic, grid: {eps: [1.0e-3, 1.0e-2]}}]"
    scenario = load_scenario(SCENARIO_DIR / "thesis_sweep.yaml", [haic_only])
    R = len(scenario.start_poses())

    t0 = time.perf_counter()
    for vi in range(len(scenario.variants)):
        simulate_batch(scenario, vi, np.arange(R))
    batched = time.perf_counter() - t0

    sub = scenario.start_poses()[:: args.loop_every]
    loop = one_at_a_time(scenario, sub) * (R / len(sub))

    print(f"runs: {len(scenario.variants) * R} (1801 starts x {len(scenario.variants)} eps)")
    print(f"batched (numpy, one batch per eps):      {batched:8.2f} s")
    print(f"one at a time (B=1 loop, {len(sub)} starts, scaled): {loop:8.2f} s")
    print(f"ratio one-at-a-time / batched:           {loop / batched:8.1f} x  (goal >= 30)")
    us = single_step_us(scenario.variants[0].params)
    print(f"HAIC step, one robot:                    {us:8.1f} us")

    t0 = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "haic_mj.cli", "run", str(SCENARIO_DIR / "thesis_sweep.yaml"),
         "--set", haic_only, "--workers", "1", "--quiet", "--out", fresh_out()],
        check=True,
    )  # fmt: skip
    print(f"haic-mj run thesis_sweep.yaml (HAIC rows) --workers 1, start-up included: "
          f"{time.perf_counter() - t0:6.2f} s  (goal < 5 s)")  # fmt: skip


if __name__ == "__main__":
    main()
