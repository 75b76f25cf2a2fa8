"""Speed of the MuJoCo closed loop with lockstep batches, measured in this one process.

Every ratio is measured in *pairs*: the two sides run back to back, in alternating order,
several rounds, and the script prints the median of the per-round ratios with their
range. On a shared virtual machine the speed of a core drifts by tens of percent within
minutes (bare ``mj_step`` of this model measured anywhere from 70 k to 145 k steps/s on
the 2-core development machine), so two figures taken minutes apart do not make a ratio.

* bare ``mj_step`` on the Cody scene with constant wheel commands: physics steps/s on one
  core, the baseline of the closed-loop shares;
* the full closed loop of the runner (sensor + HAIC + frames + metrics + MuJoCo plant,
  recording off) on one lap of the arena, for a lockstep batch of B runs: its physics
  steps/s as a share of bare (goal >= 90 %); and the same runs one at a time (B = 1, the
  per-run path);
* the same batch stepped by two threads, and two such batches on two warm worker
  processes against the two one after the other on one core: the speed-up (goal >= 1.7x),
  beside what this machine gives two processes of bare ``mj_step`` at once (the most any
  two-core path can reach here);
* a cut of the robustness suite (four batched controllers, ``--suite-stride``: every k-th
  of its cells, at the suite's own 20 seeds per cell, 30 s), each cell run as a lockstep
  batch and by the per-run path back to back: wall time per run (goal >= 3x), beside the
  share of the per-run path that is physics (1 / share bounds the ratio at fixed physics);
* the wall time of ``haic-mj run thesis_arena --workers 2`` (the whole 10-lap scenario).

``--threads-only`` measures just what two threads gain on one batch, in under three
minutes: the plant's period alone (``apply`` on B runs driving on the floor, its physics
shared by the threads of one batch call) and the closed loop of B arena runs of 4 s a
goal, each with 1 and 2 threads back to back, alternating; the closed loop with 2 threads
both as ``plant.threads`` runs it (the batch in two parts on two threads, each part's
Python overlapping the other's physics) and with the batch not cut (its physics alone
shared, the path with a live viewer, which the CPU share bounds); beside the two-core
ceiling of the moment; it prints the load average.

Usage: ``python benchmarks/mujoco_loop.py [--batch 16] [--rounds 3] [--suite-seeds 20]
[--suite-stride 16] [--no-arena] [--no-suite] [--threads-only]``
"""

from __future__ import annotations

import argparse
import contextlib
import os
import subprocess
import sys
import time
from concurrent.futures import ProcessPoolExecutor

import mujoco
import numpy as np
from _bench import fresh_out
from mujoco import batch as mjbatch

from haic_mj import SCENARIO_DIR, constants
from haic_mj.plants.mujoco import MujocoParams, MujocoRobot
from haic_mj.runner.batches import plan_batches
from haic_mj.runner.loop import make_plant, simulate_batch
from haic_mj.runner.parts import Part
from haic_mj.scenario import load_scenario

SUBSTEPS = 50  # physics steps per control period (0.1 s / 0.002 s)
SUITE_CONTROLLERS = (
    "controllers=[{type: haic, params: {eps: 0.05}}, {type: haic, label: alg3, params: "
    "{eps: 0.05, reset_on_goal: true}}, {type: robust_haic, params: {eps: 0.05}}, "
    "{type: polar, params: {rho_stop: 0.01}}]"
)


def bare_steps_per_s(seconds: float = 3.0) -> float:
    """Physics steps/s of plain ``mj_step``, driving at constant wheel commands."""
    m = mujoco.MjModel.from_xml_path(str(constants.CODY_SCENE_XML))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key(constants.HOME_KEY).id)
    d.ctrl[:] = [5.0, 6.0]
    n = round(seconds / m.opt.timestep / SUBSTEPS)
    t0 = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(m, d, SUBSTEPS)  # the C loop: no Python between substeps
    return n * SUBSTEPS / (time.perf_counter() - t0)


class Replay:
    """Bare ``mj_step`` of the closed loop's own motion: the recorded inputs of its runs,
    played back open loop on fresh runs of the same plant, one period of wheel commands
    at a time. The physics is the closed loop's, step for step (checked: the replayed
    poses are the recorded ones, bitwise), so the ratio counts only what the loop adds."""

    def __init__(self, batch: int) -> None:
        self.scenario, self.runs = arena(batch), np.arange(batch)
        res = simulate_batch(arena(batch, record=True), 0, self.runs)
        self.periods = res.lengths - 1  # the pose after the last one is not recorded
        self.poses = res.series["pose"][self.runs, self.periods]
        plant = self._plant()
        lo, hi = plant.facts.wheel_speed_limit
        self.cmds = np.clip(plant.facts.wheel_speeds(res.series["u"]), lo, hi)

    def _plant(self):
        plant = make_plant(self.scenario.variants[0].plant)
        plant.reset(self.scenario.start_poses()[self.runs])
        return plant

    def steps_per_s(self) -> float:
        plant = self._plant()
        m = plant.model
        act = [m.actuator(a).id for a in (constants.LEFT_WHEEL_ACTUATOR,
                                           constants.RIGHT_WHEEL_ACTUATOR)]  # fmt: skip
        t0 = time.perf_counter()
        for d, cmds, n in zip(plant.data, self.cmds, self.periods, strict=True):
            for k in range(n):
                d.ctrl[act] = cmds[k]
                mujoco.mj_step(m, d, SUBSTEPS)
        wall = time.perf_counter() - t0
        for d in plant.data:
            mujoco.mj_forward(m, d)
        if not np.array_equal(plant.pose, self.poses):
            raise RuntimeError("the replay left the recorded path: it is not the same physics")
        return int(self.periods.sum()) * SUBSTEPS / wall


def arena(batch: int, threads: int = 1, record: bool = False, per_goal: float | None = None):
    """One lap of the arena for ``batch`` seeds of HAIC (ε = 0.05), recording off unless
    ``record`` (the replay's inputs); ``per_goal``: each goal held that many seconds."""
    short = [] if per_goal is None else ["stop.rule=duration", f"stop.timeout={per_goal}"]
    return load_scenario(
        SCENARIO_DIR / "thesis_arena.yaml",
        ["laps=1", "controllers=[{type: haic, params: {eps: 0.05}}]", f"repeats={batch}",
         f"record.enabled={str(record).lower()}", f"plant.threads={threads}", *short],
    )  # fmt: skip


class BatchShare:
    """Within ``with``: the share of this process's CPU time spent in the batch call (the
    physics, which threads share; the rest runs on the calling thread), so that on one
    thread ``1 / (1 - share / 2)`` bounds what two free cores can give."""

    def __enter__(self) -> BatchShare:
        self.inside, self._orig = 0.0, mjbatch.Batch.rollout

        def timed(b, *args, **kwargs):
            t0 = time.process_time()
            try:
                return self._orig(b, *args, **kwargs)
            finally:
                self.inside += time.process_time() - t0

        mjbatch.Batch.rollout = timed  # type: ignore[method-assign]
        self._t0 = time.process_time()
        return self

    def __exit__(self, *exc) -> None:
        mjbatch.Batch.rollout = self._orig  # type: ignore[method-assign]
        self.share = self.inside / (time.process_time() - self._t0)


def period_rate(batch: int, threads: int, share: BatchShare | None = None) -> float:
    """Physics steps/s of the plant's period alone: ``batch`` runs spread over the floor,
    each driving its own arc, 100 periods of ``apply`` (within ``share`` if given)."""
    plant = MujocoRobot(MujocoParams(threads=threads))
    plant.reset(np.array([[0.2 * (j % 4), 0.2 * (j // 4), 0.4 * j] for j in range(batch)]))
    u = np.array([[0.1 + 0.01 * j, 0.5 - 0.06 * j] for j in range(batch)])
    with share or contextlib.nullcontext():
        t0 = time.perf_counter()
        for _ in range(100):
            plant.apply(u, 0.1)
        wall = time.perf_counter() - t0
    return 100 * batch * SUBSTEPS / wall


def threads_ratios(batch: int, rounds: int) -> dict[str, list[float]]:
    """2 threads against 1 on one batch, paired per round in alternating order; the CPU
    share of the batch call on the 1-thread side (:class:`BatchShare`)."""
    runs, out = np.arange(batch), {}
    loop = {t: arena(batch, threads=t, per_goal=4.0) for t in (1, 2)}
    with ProcessPoolExecutor(2) as pool:
        pool.map(bare_steps_per_s, [0.05, 0.05])  # start both workers before timing
        for k in range(rounds):
            order = (2, 1) if k % 2 else (1, 2)
            p_share, l_share = BatchShare(), BatchShare()
            period = {t: period_rate(batch, t, p_share if t == 1 else None) for t in order}
            closed = {}
            for t in order:
                with l_share if t == 1 else contextlib.nullcontext():
                    closed[t] = rate(lambda t=t: [simulate_batch(loop[t], 0, runs)])
            # the batch not cut: its physics alone shared (the path with a live viewer)
            shared = rate(lambda: [simulate_batch(loop[2], 0, runs, part=Part())])
            bare = bare_steps_per_s(1.0)
            two = sum(pool.map(bare_steps_per_s, [1.0, 1.0]))
            for key, val in (("period", period[2] / period[1]), ("loop", closed[2] / closed[1]),
                             ("loop shared", shared / closed[1]),
                             ("period bound", 1 / (1 - p_share.share / 2)),
                             ("loop bound", 1 / (1 - l_share.share / 2)),
                             ("ceiling", two / bare), ("period1", period[1])):  # fmt: skip
                out.setdefault(key, []).append(val)
    return out


def _physics_steps(results) -> int:
    return sum(r["steps"] for res in results for r in res.rows) * SUBSTEPS


def rate(fn) -> float:
    """Physics steps/s of ``fn()``, which returns batch results."""
    t0 = time.perf_counter()
    res = fn()
    return _physics_steps(res) / (time.perf_counter() - t0)


def _batch(args) -> object:  # a worker's job: one batch (module level, so it pickles)
    scenario, runs = args
    return simulate_batch(scenario, 0, runs)


def loop_round(batch: int, pool: ProcessPoolExecutor, replay: Replay, flip: bool) -> dict:
    """One round: every closed-loop figure and its bare baselines, back to back."""
    sc, sc2, runs = arena(batch), arena(batch, threads=2), np.arange(batch)
    pair = [(arena(2 * batch), ids) for ids in (runs, runs + batch)]  # two full batches
    jobs = {
        "lockstep": lambda: [simulate_batch(sc, 0, runs)],
        "per_run": lambda: [simulate_batch(sc, 0, np.array([r])) for r in runs],
        "threads2": lambda: [simulate_batch(sc2, 0, runs)],
        "serial2": lambda: [_batch(job) for job in pair],
        "workers2": lambda: list(pool.map(_batch, pair)),
    }
    order = list(jobs)[::-1] if flip else list(jobs)
    r = {"bare": bare_steps_per_s(), "replay": replay.steps_per_s()}
    r.update({key: rate(jobs[key]) for key in order})
    r["replay"] = 0.5 * (r["replay"] + replay.steps_per_s())
    t0 = time.perf_counter()
    two = sum(pool.map(bare_steps_per_s, [3.0, 3.0]))  # two bare loops at once
    r["bare2"] = two if time.perf_counter() - t0 < 4.5 else float("nan")  # not at once
    r["bare"] = 0.5 * (r["bare"] + bare_steps_per_s())  # before and after the round
    return r


def loop_ratios(batch: int, rounds: int) -> dict[str, list[float]]:
    """Per-round ratios of the closed loop (see the module docstring)."""
    out: dict[str, list[float]] = {}
    replay = Replay(batch)
    with ProcessPoolExecutor(2) as pool:
        pool.map(bare_steps_per_s, [0.05, 0.05])  # start both workers before timing
        for k in range(rounds):
            r = loop_round(batch, pool, replay, flip=k % 2 == 1)
            for key, val in (
                ("lockstep / replay", r["lockstep"] / r["replay"]),
                ("per_run / replay", r["per_run"] / r["replay"]),
                ("lockstep / bare", r["lockstep"] / r["bare"]),
                ("lockstep / per_run", r["lockstep"] / r["per_run"]),
                ("threads2 / lockstep", r["threads2"] / r["lockstep"]),
                ("workers2 / serial2", r["workers2"] / r["serial2"]),
                ("bare x2 / bare", r["bare2"] / r["bare"]),
                ("bare", r["bare"]),
                ("replay", r["replay"]),
            ):
                out.setdefault(key, []).append(val)
    return out


def suite_pairs(seeds: int, stride: int) -> dict[str, float]:
    """Every ``stride``-th cell of the robustness cut, lockstep and per run back to back."""
    sc = load_scenario(
        SCENARIO_DIR / "robustness.yaml",
        [f"repeats={seeds}", "stop.timeout=30", SUITE_CONTROLLERS, "report.primary=null"],
    )
    cells = plan_batches(sc, workers=1)[::stride]
    lock = per = physics = 0.0
    runs = 0
    ratios = []
    for k, (vi, ids) in enumerate(cells):
        bare = bare_steps_per_s(1.0)
        sides = {
            "lock": lambda vi=vi, ids=ids: [simulate_batch(sc, vi, ids)],
            "per": lambda vi=vi, ids=ids: [simulate_batch(sc, vi, np.array([r])) for r in ids],
        }
        wall = {}
        for side in ("lock", "per") if k % 2 == 0 else ("per", "lock"):
            t0 = time.perf_counter()
            res = sides[side]()
            wall[side] = time.perf_counter() - t0
        lock, per, runs = lock + wall["lock"], per + wall["per"], runs + len(ids)
        physics += _physics_steps(res) / bare  # either side: the same runs, the same steps
        ratios.append(wall["per"] / wall["lock"])
    return {"cells": len(cells), "runs": runs, "lock": lock, "per": per,
            "physics": physics, "lo": min(ratios), "hi": max(ratios)}  # fmt: skip


def _median(xs: list[float]) -> str:
    a = np.array(xs)
    return f"{np.nanmedian(a):.2f} [{np.nanmin(a):.2f}, {np.nanmax(a):.2f}]"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--batch", type=int, default=16, help="runs in the lockstep batch")
    ap.add_argument("--rounds", type=int, default=3, help="paired rounds of the loop figures")
    ap.add_argument("--no-arena", action="store_true", help="skip the 10-lap scenario")
    ap.add_argument("--no-suite", action="store_true", help="skip the robustness-suite cut")
    ap.add_argument("--suite-seeds", type=int, default=20, help="seeds per cell of the cut")
    ap.add_argument("--suite-stride", type=int, default=16, help="every k-th cell of the cut")
    ap.add_argument("--threads-only", action="store_true", help="only 2 threads vs 1 (< 2 min)")
    args = ap.parse_args()
    if args.threads_only:
        load = os.getloadavg()[0]
        t = threads_ratios(args.batch, args.rounds)
        print(f"2 threads vs 1 on one batch of {args.batch}, median over {args.rounds} paired "
              f"rounds [min, max]; load average {load:.2f} before, {os.getloadavg()[0]:.2f} "
              f"after, on {os.cpu_count()} cores")  # fmt: skip
        for key, what in (
            ("period", "the plant's period alone (apply), physics on 2 threads / 1"),
            ("loop", "closed loop, arena lap, 4 s a goal: 2 parts on 2 threads / 1 (goal >= 1.7)"),
            ("loop shared", "same, the batch not cut, its physics on 2 threads / 1"),
            ("period bound", "the period: most two free cores can give (1-thread CPU share)"),
            ("loop bound", "the closed loop, physics alone shared: most two cores give (same)"),
            ("ceiling", "2 bare mj_step processes at once / one: this machine's ceiling"),
        ):  # fmt: skip
            print(f"  {what:72} {_median(t[key])}")
        print(f"  {'the period alone, 1 thread: k steps/s':72} "
              f"{_median([x / 1e3 for x in t['period1']])}")  # fmt: skip
        return
    r = loop_ratios(args.batch, args.rounds)
    print(f"median over {args.rounds} paired rounds [min, max], one core: bare mj_step "
          f"{_median([x / 1e3 for x in r['bare']])} k steps/s driving straight, "
          f"{_median([x / 1e3 for x in r['replay']])} k replaying the loop's motion")  # fmt: skip
    for key, what in (
        ("lockstep / replay", f"lockstep B = {args.batch}: share of replay (goal >= 0.9)"),
        ("per_run / replay", "one run at a time: share of replay"),
        ("lockstep / bare", "lockstep: share of bare driving straight"),
        ("lockstep / per_run", "lockstep vs one run at a time"),
        ("threads2 / lockstep", "2 threads vs one core, lockstep (goal >= 1.7)"),
        ("workers2 / serial2", "2 batches on 2 warm workers vs on one core (goal >= 1.7)"),
        ("bare x2 / bare", "2 bare mj_step processes at once vs one: this machine's ceiling"),
    ):  # fmt: skip
        print(f"  {what:66} {_median(r[key])}")
    if not args.no_suite:
        s = suite_pairs(args.suite_seeds, args.suite_stride)
        n = s["runs"]
        print(f"robustness cut ({s['cells']} cells x {args.suite_seeds} seeds = {n} runs of "
              f"30 s, one core, each cell paired): lockstep {1e3 * s['lock'] / n:.0f} ms/run, "
              f"per-run path {1e3 * s['per'] / n:.0f} ms/run = {s['per'] / s['lock']:.2f}x "
              f"(cells {s['lo']:.2f}-{s['hi']:.2f}x; goal >= 3x); physics (bare mj_step) is "
              f"{100 * s['physics'] / s['per']:.0f} % of the per-run path, so at fixed "
              f"physics no path can exceed {s['per'] / s['physics']:.2f}x")  # fmt: skip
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
