"""Compute cost per control step of every controller, on the same states (issue: baselines).

Each controller is stepped for one robot along the same recorded closed-loop trajectory
(HAIC from a sweep start on the unicycle), so all see identical observations. Prints µs
per step (median, p95), the ratio MPC / HAIC, and the wall time of
``haic-mj run scenarios/compare.yaml`` with 1 and 2 workers, all measured in this run.
``--solver fatrop`` (or a list) also times the MPC with each named NLP solver and prints
its median against IPOPT's, measured in the same run on the same states.

Usage: ``taskset -c 0 python benchmarks/controller_cost.py [--steps N] [--solver NAME ...]
[--no-wall] [--cpu]``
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
from haic_mj.controllers.haic import HAIC, HAICParams
from haic_mj.controllers.haic_single import HAICSingle
from haic_mj.controllers.mpc import SOLVERS
from haic_mj.plants.unicycle import Unicycle
from haic_mj.registry import controller_params, make_controller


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


#: The step clock: the wall clock, or with ``--cpu`` this thread's CPU time, which a
#: shared machine's other processes disturb less.
clock = time.perf_counter


def time_batched(name: str, poses: np.ndarray, params: dict | None = None) -> np.ndarray:
    return time_batched_ctrl(
        make_controller(name, controller_params(name, params or {}, 0.1)), poses
    )


def time_batched_ctrl(ctrl, poses: np.ndarray) -> np.ndarray:
    ctrl.reset(Observation.first(poses[0]))
    no = np.zeros(1, bool)
    out = np.empty(len(poses))
    for k, z in enumerate(poses):
        t0 = clock()
        ctrl.step(Observation(z, no))
        out[k] = clock() - t0
    return out * 1e6


def time_single(poses: np.ndarray) -> np.ndarray:
    ctrl = HAICSingle()
    ctrl.reset(*poses[0, 0])
    out = np.empty(len(poses))
    for k, z in enumerate(poses):
        x, y, th = z[0]
        t0 = clock()
        ctrl.step(x, y, th)
        out[k] = clock() - t0
    return out * 1e6


class _TimedSolver:
    """Stands in for an MPC's solver buffer: times each solve and each ``stats()``."""

    def __init__(self, ctrl) -> None:
        self.evaluate, self.buffer = ctrl._evaluate, ctrl._buffer
        self.call_s: list[float] = []
        self.stats_s: list[float] = []
        self.stats_seen: list[dict] = []
        ctrl._evaluate, ctrl._buffer = self, self

    def __call__(self) -> None:
        t0 = clock()
        self.evaluate()
        self.call_s.append(clock() - t0)

    def ret(self) -> int:
        return self.buffer.ret()

    def stats(self) -> dict:
        t0 = clock()
        out = self.buffer.stats()
        self.stats_s.append(clock() - t0)
        self.stats_seen.append(out)
        return out


def breakdown(solver: str, poses: np.ndarray) -> str:
    """Where the median MPC step goes: the solver call, its stats(), the controller's Python."""
    ctrl = make_controller("mpc", controller_params("mpc", {"solver": solver}, dt=0.1))
    timed = _TimedSolver(ctrl)
    step = time_batched_ctrl(ctrl, poses) / 1e6
    call, stats = np.median(timed.call_s), np.median(timed.stats_s)
    iters = np.median([s["iter_count"] for s in timed.stats_seen])
    rest = np.median(step) - call - stats
    line = (f"  {solver}: step {np.median(step) * 1e6:.0f} = solver call {call * 1e6:.0f} + "
            f"stats() {stats * 1e6:.0f} + controller Python {rest * 1e6:.0f}"
            f" us; {iters:.0f} iterations")  # fmt: skip
    if solver == "fatrop":  # fatrop times its own parts, by the wall clock
        inner = [s["fatrop"] for s in timed.stats_seen]
        total = np.median([f["time_total"] for f in inner])
        sd = np.median([f["compute_sd_time"] for f in inner])
        ev = np.median([sum(v for k, v in f.items() if k.startswith("eval_") and
                            k.endswith("_time")) for f in inner])  # fmt: skip
        line += (
            f"\n    fatrop's own wall clock: {total * 1e6:.0f} us in all, of which search "
            f"directions {sd * 1e6:.0f} and CasADi function evaluations {ev * 1e6:.0f}"
        )
    return line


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
    ap.add_argument(
        "--solver",
        nargs="+",
        default=[],
        choices=SOLVERS,
        help="also time the MPC with these NLP solvers (IPOPT is the baseline)",
    )
    ap.add_argument("--no-wall", action="store_true", help="skip the compare.yaml wall times")
    ap.add_argument("--cpu", action="store_true", help="time steps by CPU time, not wall time")
    args = ap.parse_args()
    global clock
    clock = time.thread_time if args.cpu else time.perf_counter
    poses = trajectory(args.steps)
    rows = {
        "aic (batched, B=1)": time_batched("aic", poses),
        "haic (batched, B=1)": time_batched("haic", poses),
        "haic (HAICSingle)": time_single(poses),
        "polar (batched, B=1)": time_batched("polar", poses),
        "mpc (CasADi/IPOPT)": time_batched("mpc", poses),
        **{f"mpc ({s})": time_batched("mpc", poses, {"solver": s}) for s in args.solver},
    }
    what = "CPU time" if args.cpu else "wall time"
    print(f"{'controller':<24} {'median us':>12} {'p95 us':>12}   ({args.steps} steps, same "
          f"states, {what})")  # fmt: skip
    for name, us in rows.items():
        print(f"{name:<24} {np.median(us):12.1f} {np.percentile(us, 95):12.1f}")
    mpc = np.median(rows["mpc (CasADi/IPOPT)"])
    print(f"ratio MPC / HAIC (batched):   {mpc / np.median(rows['haic (batched, B=1)']):8.0f} x")
    print(f"ratio MPC / HAIC (single):    {mpc / np.median(rows['haic (HAICSingle)']):8.0f} x"
          "  (goal >= 300)")  # fmt: skip
    for s in args.solver:
        fast = np.median(rows[f"mpc ({s})"])
        print(f"ratio MPC IPOPT / MPC {s}: {mpc / fast:8.2f} x"
              f"  (median {fast:.1f} us, goal <= 300)")  # fmt: skip
    if args.solver:
        print("median MPC step, split (us):")
        for s in ("ipopt", *args.solver):
            print(breakdown(s, poses))
    if args.no_wall:
        return
    w1, w2 = wall(1), wall(2)
    print(f"haic-mj run compare.yaml: {w1:.2f} s with 1 worker, {w2:.2f} s with 2 "
          f"(speed-up {w1 / w2:.2f})")  # fmt: skip


if __name__ == "__main__":
    main()
