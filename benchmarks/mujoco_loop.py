"""Speed of the MuJoCo closed loop with lockstep batches, measured in this one process.

* bare ``mj_step`` on the Cody scene with constant wheel commands: physics steps/s on one
  core, the baseline of every ratio below;
* the full closed loop of the runner (sensor + HAIC + frames + metrics + MuJoCo plant,
  recording off) on one lap of the arena, for a lockstep batch of B runs: physics steps/s
  and their share of bare (goal >= 90 %); and the same runs one at a time (B = 1, the
  per-run path before lockstep) for comparison;
* the same batch stepped by two threads, and as two batches on two worker processes:
  the speed-up over one core (goal >= 1.7x; needs two idle cores);
* a cut of the robustness suite (four batched controllers, every class and level, 8 seeds,
  30 s) run as lockstep batches and run by the per-run path: wall time per run
  (goal >= 3x);
* the wall time of ``haic-mj run thesis_arena --workers 2`` (the whole 10-lap scenario).

Usage: ``python benchmarks/mujoco_loop.py [--batch 16] [--suite-seeds 8] [--no-arena]
[--no-suite]``
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time

import mujoco
import numpy as np
from _bench import fresh_out

from haic_mj import SCENARIO_DIR, constants
from haic_mj.runner import simulate_batch
from haic_mj.runner.batches import plan_batches
from haic_mj.runner.executors import run_batches
from haic_mj.scenario import load_scenario

SUBSTEPS = 50  # physics steps per control period (0.1 s / 0.002 s)


def bare_steps_per_s(seconds: float = 20.0) -> float:
    m = mujoco.MjModel.from_xml_path(str(constants.CODY_SCENE_XML))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key(constants.HOME_KEY).id)
    d.ctrl[:] = [5.0, 6.0]
    n = round(seconds / m.opt.timestep)
    t0 = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(m, d)
    return n / (time.perf_counter() - t0)


def arena(batch: int, threads: int = 1):
    """One lap of the arena for ``batch`` seeds of HAIC (ε = 0.05), recording off."""
    return load_scenario(
        SCENARIO_DIR / "thesis_arena.yaml",
        ["laps=1", "record.enabled=false", f"repeats={batch}", f"plant.threads={threads}",
         "controllers=[{type: haic, params: {eps: 0.05}}]"],
    )  # fmt: skip


def _physics_steps(results) -> int:
    return sum(r["steps"] for res in results for r in res.rows) * SUBSTEPS


def timed(fn) -> tuple[float, list]:
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def loop_rates(batch: int) -> dict[str, float]:
    """Physics steps/s of the closed loop: lockstep, per run, two threads, two workers."""
    sc = arena(batch)
    runs = np.arange(batch)
    rates = {}
    wall, res = timed(lambda: [simulate_batch(sc, 0, runs)])
    rates["lockstep"] = _physics_steps(res) / wall
    wall, res = timed(lambda: [simulate_batch(sc, 0, np.array([r])) for r in runs])
    rates["per_run"] = _physics_steps(res) / wall
    sc2 = arena(batch, threads=2)
    wall, res = timed(lambda: [simulate_batch(sc2, 0, runs)])
    rates["threads2"] = _physics_steps(res) / wall
    halves = [(0, h) for h in np.array_split(runs, 2)]
    wall, res = timed(lambda: run_batches(sc, halves, workers=2))
    rates["workers2"] = _physics_steps(res) / wall
    return rates


def suite_cut(lockstep: bool, seeds: int = 8) -> tuple[float, int]:
    """Wall time and run count of a cut of robustness.yaml on one core."""
    sc = load_scenario(
        SCENARIO_DIR / "robustness.yaml",
        [f"repeats={seeds}", "stop.timeout=30",
         "controllers=[{type: haic, params: {eps: 0.05}}, {type: haic, label: alg3, params: "
         "{eps: 0.05, reset_on_goal: true}}, {type: robust_haic, params: {eps: 0.05}}, "
         "{type: polar, params: {rho_stop: 0.01}}]"],
    )  # fmt: skip
    batches = plan_batches(sc, workers=1)
    if not lockstep:
        batches = [(vi, np.array([r])) for vi, runs in batches for r in runs]
    wall, res = timed(lambda: run_batches(sc, batches, workers=1))
    return wall, sum(len(r.runs) for r in res)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--batch", type=int, default=16, help="runs in the lockstep batch")
    ap.add_argument("--no-arena", action="store_true", help="skip the 10-lap scenario")
    ap.add_argument("--no-suite", action="store_true", help="skip the robustness-suite cut")
    ap.add_argument("--suite-seeds", type=int, default=8, help="seeds per cell of the cut")
    args = ap.parse_args()
    bare = bare_steps_per_s()
    r = loop_rates(args.batch)
    print(f"bare mj_step, one core:           {bare:10.0f} physics steps/s")
    for key, what in (("lockstep", f"closed loop, lockstep B = {args.batch}"),
                      ("per_run", "closed loop, one run at a time"),
                      ("threads2", "closed loop, lockstep, 2 threads"),
                      ("workers2", "closed loop, lockstep, 2 workers")):  # fmt: skip
        share = 100 * r[key] / bare
        print(f"{what + ':':34}{r[key]:10.0f} physics steps/s = {share:5.1f} % of bare")
    print(f"lockstep vs one run at a time:    {r['lockstep'] / r['per_run']:.2f}x")
    print(f"2 threads vs one core (lockstep): {r['threads2'] / r['lockstep']:.2f}x (goal >= 1.7x)")
    print(f"2 workers vs one core (lockstep): {r['workers2'] / r['lockstep']:.2f}x (goal >= 1.7x)")
    if not args.no_suite:
        lock_s, n = suite_cut(lockstep=True, seeds=args.suite_seeds)
        per_s, _ = suite_cut(lockstep=False, seeds=args.suite_seeds)
        print(f"robustness cut ({n} runs, 30 s each, one core): lockstep {1e3 * lock_s / n:.0f} "
              f"ms/run, per-run path {1e3 * per_s / n:.0f} ms/run = {per_s / lock_s:.2f}x "
              "(goal >= 3x)")  # fmt: skip
    if not args.no_arena:
        t0 = time.perf_counter()
        subprocess.run(
            [sys.executable, "-m", "haic_mj.cli", "run", "thesis_arena", "--workers", "2",
             "--quiet", "--out", fresh_out()],
            check=True,
        )  # fmt: skip
        print(f"haic-mj run thesis_arena --workers 2: {time.perf_counter() - t0:.1f} s "
              "(goal < 60 s)")  # fmt: skip


if __name__ == "__main__":
    main()
