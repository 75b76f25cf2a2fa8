"""The closed loop: the only place where plant, sensor, controller and metrics meet.

Each control period ``k`` of a batch of runs (DESIGN.md, data flow)::

    plant.pose (global) → sensor → goal frame → controller.step → u
    metrics(z[k], u[k]) → goal attempt ended? → next goal → plant.apply(u, T)

A *batch* is one variant × a chunk of its runs, stepped together with numpy. A scenario
is split into batches that a process pool runs in parallel (``workers``). Every run owns
its random generator, derived from the scenario seed and the run index only
(:func:`run_rng`), and no computation mixes runs, so a run's results are bitwise the
same whatever batch or worker it lands in.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from multiprocessing import get_context
from typing import Protocol

import numpy as np

from haic_mj import registry
from haic_mj.controllers.base import Observation, controller_class, make_controller
from haic_mj.disturbances import DisturbanceSchedule, Event, SensorFaults
from haic_mj.frames import to_goal_frame
from haic_mj.metrics import AttemptMetrics, stage_cost, within_tolerance
from haic_mj.scenario import Scenario, Variant
from haic_mj.sensors import PoseSensor

#: Columns of runs.csv, in order (a contract: see README "Results directory").
RUN_COLUMNS = (
    "variant", "controller", "disturbance", "level", "run", "lap", "goal",
    "start_x", "start_y", "start_theta", "reached", "t_reached", "converged", "t_conv",
    "J", "J_xy", "J_theta", "J_u", "c_N", "x_N", "y_N", "theta_N",
    "x_end", "y_end", "theta_end", "settled",
    "slip_left_mean", "slip_left_peak", "slip_right_mean", "slip_right_peak",
    "lateral_slip_peak", "solver_failures", "steps", "status",
)  # fmt: skip


def run_rng(seed: int, run: int, stream: int = 0) -> np.random.Generator:
    """Generator ``stream`` of run ``run``: independent of variant, batch and worker.

    Stream 0 is the sensor noise, 1 the world disturbances (kidnap spread), 2 the sensor
    faults, so adding a disturbance never changes the noise a run sees. The same run
    index gets the same numbers in every variant (common random numbers), so variants
    are compared on identical disturbances.
    """
    key = (run,) if stream == 0 else (run, stream)
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=key))


def make_plant(cfg):
    """Build the plant a variant's ``plant`` section names (imported only when asked for)."""
    return registry.get("plants", cfg.type).from_params(cfg)


def preflight(scenario: Scenario) -> None:
    """Build every distinct plant once and check the control period against it.

    What only a plant knows (a missing scene file, a period that is not a whole number
    of physics steps) then fails before any results directory exists.

    Raises:
        ScenarioError: one line naming the scenario and the problem.
    """
    from haic_mj.scenario import ScenarioError

    seen = []
    for v in scenario.variants:
        if v.plant in seen:
            continue
        seen.append(v.plant)
        try:
            make_plant(v.plant).check_period(scenario.model.dt)
        except (FileNotFoundError, ValueError) as err:
            where = scenario.path or scenario.name
            raise ScenarioError(f"{where}: plant: {err}") from None


@dataclass
class BatchResult:
    """What one batch returns: rows of runs.csv, time series, and step timings."""

    variant: int
    runs: np.ndarray
    rows: list[dict]
    series: dict[str, np.ndarray]
    lengths: np.ndarray  # recorded samples per run
    step_s: np.ndarray  # wall time of controller.step per period, seconds (whole batch)
    events: list[Event] = field(default_factory=list)


@dataclass
class Results:
    """A whole scenario's results, ordered by variant, then run, then attempt."""

    scenario: Scenario
    rows: list[dict]
    series: list[dict[str, np.ndarray]]  # per variant: name -> (R, K, ...)
    timing: list[dict]
    wall_s: float = 0.0
    events: list[dict] = field(default_factory=list)  # variant, run, t, event
    series_runs: list[np.ndarray] = field(default_factory=list)  # run index of each row


def _steps(seconds: float, dt: float) -> int:
    return max(1, round(seconds / dt))


class Observer(Protocol):
    """Watches a batch as it runs (the live Rerun stream uses it); it must not change data.

    ``on_period`` gets the same named arrays that go to record.npz (``t, attempt, goal,
    pose, pose_goal_frame, obs_goal_frame, u, c, ctrl.<signal>, plant.<diagnostic>``),
    each ``(B, ...)``, plus the ``active`` mask; ``on_event`` each disturbance as it fires;
    ``on_attempt`` the runs.csv rows of the attempts that ended in that period.
    """

    def on_batch(self, scenario: Scenario, vi: int, runs: np.ndarray) -> None: ...

    def on_period(self, k: int, frame: dict[str, np.ndarray], active: np.ndarray) -> None: ...

    def on_event(self, k: int, run: int, text: str) -> None: ...

    def on_attempt(self, rows: list[dict]) -> None: ...


def simulate_batch(
    scenario: Scenario,
    vi: int,
    runs: np.ndarray,
    progress: Callable[[int], None] | None = None,
    observer: Observer | None = None,
) -> BatchResult:
    """Run variant ``vi`` for the given run indices as one numpy batch."""
    # A diverging controller ends its run with status 'diverged'; numpy's overflow
    # warnings on the way there would only repeat that on stderr.
    with np.errstate(over="ignore", invalid="ignore"):
        return _simulate_batch(scenario, vi, runs, progress, observer)


def _simulate_batch(scenario, vi, runs, progress, observer) -> BatchResult:
    m = scenario.model
    variant: Variant = scenario.variants[vi]
    dt = m.dt
    B = len(runs)
    goals = scenario.goal_sequence()
    G = len(goals)
    n_goals = len(m.goals)
    timeout = _steps(variant.stop.timeout, dt)
    rule = variant.stop.rule
    hold = _steps(variant.stop.hold, dt)
    k_max = G * timeout
    settle_n = _steps(m.metrics.settle_window, dt) if rule == "duration" else 0

    if observer is not None:
        observer.on_batch(scenario, vi, runs)
    plant = make_plant(variant.plant)
    plant.reset(scenario.start_poses()[runs])
    sensor = PoseSensor(variant.sensor.variances(), [run_rng(m.seed, int(r)) for r in runs])
    world = [d for d in variant.disturbances if d.type != "sensor"]
    schedule = DisturbanceSchedule(world, runs, [run_rng(m.seed, int(r), 1) for r in runs], dt)
    faults = SensorFaults(
        [d for d in variant.disturbances if d.type == "sensor"],
        B,
        [run_rng(m.seed, int(r), 2) for r in runs],
        dt,
    )
    events: list[Event] = []
    override = np.full((B, 3), np.nan)  # a goal_change's goal, until its attempt ends
    fails_at_start = np.zeros(B)  # a solver's cumulative failure count when the attempt began
    ctrl = make_controller(variant.controller, variant.params)
    metrics = AttemptMetrics(B, m.metrics.conv_tol, m.metrics.settle_theta, m.metrics.conv_y_tol)

    every = m.record.every
    k_rec = (k_max + every - 1) // every if m.record.enabled else 0
    series: dict[str, np.ndarray] = {}
    lengths = np.zeros(B, dtype=np.int64)

    def rec(name: str, k: int, value: np.ndarray, active: np.ndarray) -> None:
        arr = series.get(name)
        if arr is None:
            arr = np.full((B, k_rec, *np.shape(value)[1:]), np.nan)
            series[name] = arr
        arr[active, k // every] = np.asarray(value, dtype=float)[active]

    g = np.zeros(B, dtype=np.int64)  # attempt index into `goals`
    done = np.zeros(B, dtype=bool)
    changed = np.zeros(B, dtype=bool)
    fresh = np.ones(B, dtype=bool)
    start = np.zeros((B, 3))
    status = np.array(["ok"] * B, dtype=object)
    rows: list[dict] = []
    step_s = np.zeros(k_max)
    k = 0

    def note(k: int, evs: list[tuple[int, str]]) -> None:
        for i, text in evs:
            events.append(Event(k, int(runs[i]), text))
            if observer is not None:
                observer.on_event(k, int(runs[i]), text)

    while k < k_max and not done.all():
        active = ~done
        goal = goals[np.minimum(g, G - 1)]
        moved = ~np.isnan(override[:, 0])
        goal = np.where(moved[:, None], override, goal)
        new_goal, evs = schedule.before_period(k, plant, goal, active)
        note(k, evs)
        if new_goal is not None:
            jump = np.any(new_goal != goal, axis=1)
            override[jump] = new_goal[jump]
            goal = new_goal
            changed = changed | jump
        z_g = plant.pose
        start[fresh] = z_g[fresh]
        o_g, evs = faults(k, sensor.observe(z_g), active)
        note(k, evs)
        o = to_goal_frame(o_g, goal)
        if k == 0:
            ctrl.reset(Observation.first(o))
        t0 = time.perf_counter()
        u = ctrl.step(Observation(pose=o, goal_changed=changed, active=active))
        step_s[k] = time.perf_counter() - t0
        u = np.where(active[:, None], u, 0.0)
        bad = active & ~np.isfinite(u).all(axis=1)
        status[bad] = "diverged: non-finite input"
        sick = active & ~bad & ~plant.ok
        for i in np.flatnonzero(sick):
            status[i] = "plant: " + "; ".join(plant.warnings(int(i)))
        bad |= sick
        u[bad] = 0.0
        z = to_goal_frame(z_g, goal)
        converged_now = metrics.update(active, z, u)

        recording = k_rec and k % every == 0
        if recording or observer is not None:
            frame = {
                "t": np.full(B, k * dt),
                "attempt": g.astype(float),
                "goal": goal,
                "pose": z_g,
                "pose_goal_frame": z,
                "obs_goal_frame": o,
                "u": u,
                "c": np.sum(stage_cost(z, u), axis=0),
            }
            for name, value in ctrl.signals().items():
                if name not in ("o", "u"):
                    frame[f"ctrl.{name}"] = value
            for name, value in plant.diagnostics.items():
                frame[f"plant.{name}"] = value
            if recording:
                for name, value in frame.items():
                    rec(name, k, value, active)
                lengths[active] = k // every + 1
            if observer is not None:
                observer.on_period(k, frame, active)

        streak = metrics.update_tolerance(active, within_tolerance(z, u, variant.stop))
        held = active & (streak >= max(hold, 1))
        timed_out = metrics.steps >= timeout
        if rule == "converged":
            reached = converged_now
        elif rule == "tolerance":
            reached = held
        else:  # duration: judged at the end, on the final `hold` seconds
            reached = held & timed_out
        reached &= ~bad
        ended = active & (reached | timed_out | bad)
        # Period k is driven now, so its slip belongs to the attempt that may end with it.
        plant.apply(u, dt)
        metrics.update_slip(active, plant.diagnostics)
        fails = ctrl.signals().get("solver_failures")
        for i in np.flatnonzero(ended):
            # Controllers with a solver (MPC) count failed solves; the others leave it empty.
            failed = int(fails[i] - fails_at_start[i]) if fails is not None else None
            rows.append(_row(variant, int(runs[i]), int(g[i]), n_goals, start[i], metrics, i,
                             dt, settle_n, status[i], bool(reached[i]), failed))  # fmt: skip
        if fails is not None:
            fails_at_start[ended] = fails[ended]
        if ended.any():
            if progress is not None:
                progress(int(ended.sum()))
            if observer is not None:
                observer.on_attempt(rows[len(rows) - int(ended.sum()) :])
        g[ended] += 1
        finished = ended & ((g >= G) | bad)
        done |= finished
        changed = ended & ~finished
        fresh = changed
        override[ended] = np.nan
        metrics.restart(changed)
        k += 1
    return BatchResult(vi, runs, rows, series, lengths, step_s[:k], events=events)


def _row(
    variant, run, attempt, n_goals, start, metrics: AttemptMetrics, i, dt, settle_n, status,
    reached, solver_failures,
):  # fmt: skip
    conv = metrics.N[i] >= 0
    return {
        "variant": variant.name,
        "controller": variant.controller_name,
        "disturbance": variant.disturbance,
        "level": variant.level,
        "run": run,
        "lap": attempt // n_goals + 1,
        "goal": attempt % n_goals + 1,
        "start_x": start[0],
        "start_y": start[1],
        "start_theta": start[2],
        "reached": reached,
        # When the tolerance streak that counted began (s into the attempt).
        "t_reached": round(float((metrics.steps[i] - metrics.tol_streak[i]) * dt), 9)
        if reached
        else None,
        "converged": bool(conv),
        "t_conv": round(float(metrics.N[i] * dt), 9) if conv else None,
        "J": metrics.J[i],
        "J_xy": metrics.J_xy[i],
        "J_theta": metrics.J_theta[i],
        "J_u": metrics.J_u[i],
        "c_N": metrics.c_N[i],
        "x_N": metrics.z_N[i, 0],
        "y_N": metrics.z_N[i, 1],
        "theta_N": metrics.z_N[i, 2],
        # Where the attempt ended (the _N values freeze at convergence).
        "x_end": metrics.z_end[i, 0],
        "y_end": metrics.z_end[i, 1],
        "theta_end": metrics.z_end[i, 2],
        # Only meaningful when attempts run their full duration (not cut at convergence).
        "settled": bool(metrics.theta_streak[i] >= settle_n) if settle_n else None,
        **metrics.slip_row(i),
        "solver_failures": solver_failures,
        "steps": int(metrics.steps[i]),
        "status": status,
    }


def replay(
    scenario: Scenario, vi: int, runs: np.ndarray, observer: Observer | None = None
) -> BatchResult:
    """Simulate runs of variant ``vi`` again, recording their time series.

    For viewers of results whose series were not kept (``record.enabled: false``, as in
    the sweep): a run is bitwise deterministic whatever batch it is in, so the replayed
    run is exactly the run of runs.csv — with its series and disturbance events.
    """
    record = scenario.model.record.model_copy(update={"enabled": True})
    model = scenario.model.model_copy(update={"record": record})
    return simulate_batch(scenario.model_copy(update={"model": model}), vi, runs, None, observer)


def plan_batches(
    scenario: Scenario, workers: int, skip: set[tuple[int, int]] | frozenset = frozenset()
) -> list[tuple[int, np.ndarray]]:
    """Split variants × runs into batches for ``workers`` processes.

    Batched controllers on batched plants (HAIC, AIC, polar on the unicycle) get one batch
    per variant, or a few to feed the workers. A controller or plant that loops over runs
    (``batched = False``: MPC, MuJoCo) gains nothing from big batches, so each run is a
    batch — the pool balances them, and each finished run is written to disk at once.
    Runs in ``skip`` — ``(variant, run)`` pairs already on disk — are left out
    (``--resume``); a variant with ``runs_every = n`` runs only every n-th run.
    """
    V = len(scenario.variants)
    batches = []
    for vi, variant in enumerate(scenario.variants):
        todo = [r for r in scenario.variant_runs(variant) if (vi, r) not in skip]
        if not todo:
            continue
        plant_batched = registry.get("plants", variant.plant.type).batched
        per_run = not (plant_batched and controller_class(variant.controller).batched)
        if per_run:
            n = len(todo)
        else:
            n = 1 if workers <= 1 else max(1, math.ceil(2 * workers / V))
        batches += [(vi, c) for c in np.array_split(np.array(todo), min(n, len(todo)))]
    return batches


def _worker(args):
    scenario, vi, runs = args
    return simulate_batch(scenario, vi, runs)


def run_batches(
    scenario: Scenario,
    batches: list[tuple[int, np.ndarray]],
    workers: int = 1,
    progress: Callable[[int], None] | None = None,
    observer: Observer | None = None,
    on_result: Callable[[BatchResult], None] | None = None,
) -> list[BatchResult]:
    """Run ``batches`` (in a process pool when ``workers > 1``), handing each result to
    ``on_result`` the moment it is done, so finished work survives an interruption."""
    results: list[BatchResult] = []

    def done(res: BatchResult) -> None:
        results.append(res)
        if on_result is not None:
            on_result(res)

    if observer is not None or workers <= 1 or len(batches) <= 1:
        for vi, runs in batches:
            done(simulate_batch(scenario, vi, runs, progress, observer))
        return results
    ctx = get_context("spawn")
    with ProcessPoolExecutor(max_workers=min(workers, len(batches)), mp_context=ctx) as ex:
        futures = [ex.submit(_worker, (scenario, vi, runs)) for vi, runs in batches]
        try:
            for fut in as_completed(futures):
                res = fut.result()
                if progress is not None:
                    progress(len(res.rows))
                done(res)
        except BaseException:
            for fut in futures:
                fut.cancel()
            raise
    return results


def run_scenario(
    scenario: Scenario,
    workers: int = 1,
    progress: Callable[[int], None] | None = None,
    observer: Observer | None = None,
) -> Results:
    """Run every variant and run of ``scenario``; results are independent of ``workers``.

    An ``observer`` needs the periods in order, in this process: it forces one worker.
    """
    t0 = time.perf_counter()
    parts = run_batches(scenario, plan_batches(scenario, workers), workers, progress, observer)
    return merge(scenario, parts, time.perf_counter() - t0)


def merge(scenario: Scenario, parts: list[BatchResult], wall_s: float = 0.0) -> Results:
    """Combine batch results into one :class:`Results`, ordered by variant, run, attempt.

    Variants without any finished batch are left out (an interrupted run).
    """
    parts = sorted(parts, key=lambda p: (p.variant, int(p.runs[0])))
    rows: list[dict] = []
    series: list[dict[str, np.ndarray]] = []
    series_runs: list[np.ndarray] = []
    timing: list[dict] = []
    for vi, variant in enumerate(scenario.variants):
        mine = [p for p in parts if p.variant == vi]
        if not mine:
            series.append({})
            series_runs.append(np.zeros(0, dtype=np.int64))
            continue
        vrows = sorted(
            (r for p in mine for r in p.rows), key=lambda r: (r["run"], r["lap"], r["goal"])
        )
        rows.extend(vrows)
        k_used = max((int(p.lengths.max()) if len(p.lengths) else 0) for p in mine)
        # A resumed run's batches may interleave (0-4 + 10-18, then 5-9): order by run.
        order = np.argsort(np.concatenate([p.runs for p in mine]), kind="stable")
        merged = {}
        for name in mine[0].series:
            cat = np.concatenate([_pad(p.series[name], k_used) for p in mine], axis=0)
            merged[name] = cat[order]
        series.append(merged)
        series_runs.append(np.concatenate([p.runs for p in mine])[order])
        per_robot_us = np.concatenate([1e6 * p.step_s / max(1, len(p.runs)) for p in mine])
        stats = (
            (np.median(per_robot_us), np.percentile(per_robot_us, 95), per_robot_us.max())
            if per_robot_us.size
            else (0.0, 0.0, 0.0)
        )
        timing.append(
            {
                "variant": variant.name,
                "step_us_median": float(stats[0]),
                "step_us_p95": float(stats[1]),
                "step_us_max": float(stats[2]),
                "steps": int(per_robot_us.size),
            }
        )
    events = [
        {"variant": scenario.variants[p.variant].name, "run": e.run,
         "t": round(e.k * scenario.model.dt, 9), "event": e.text}
        for p in parts for e in p.events
    ]  # fmt: skip
    events.sort(key=lambda e: (
        [v.name for v in scenario.variants].index(e["variant"]), e["run"], e["t"]))  # fmt: skip
    return Results(scenario, rows, series, timing, wall_s, events, series_runs)


def _pad(arr: np.ndarray, k: int) -> np.ndarray:
    """Cut or NaN-pad the sample axis to ``k`` (batches of one variant may differ in length)."""
    if arr.shape[1] >= k:
        return arr[:, :k]
    pad = np.full((arr.shape[0], k - arr.shape[1], *arr.shape[2:]), np.nan)
    return np.concatenate([arr, pad], axis=1)


def default_workers() -> int:
    """Number of usable cores (the default of ``--workers``)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - non-Linux
        return os.cpu_count() or 1
