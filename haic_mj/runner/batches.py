"""How a scenario's variants × runs are split into batches, and what the batches cost.

:func:`plan_batches` makes the batches the executors run; :func:`estimate` and
:func:`check_budget` count what those same batches ask for (work and memory) before
anything is built, against the bounds in :mod:`haic_mj.scenario.limits`.
"""

from __future__ import annotations

import math
import os
from typing import TYPE_CHECKING

import numpy as np

from haic_mj import registry
from haic_mj.metrics import periods
from haic_mj.registry import controller_class
from haic_mj.scenario.errors import ScenarioError
from haic_mj.scenario.frontier import Frontier, run_length
from haic_mj.scenario.limits import MAX_MEMORY_BYTES, MAX_RUN_PERIODS

if TYPE_CHECKING:
    from haic_mj.scenario import Scenario, Variant

#: Loop series per sample besides the components' signals: t, attempt, goal (3), pose
#: (3), pose_goal_frame (3), obs_goal_frame (3), u (2), c.
_LOOP_FLOATS = 17
#: About what one runs.csv row (a dict of ~40 cells) takes in memory.
_ROW_BYTES = 4096
_MEMORY_WHAT = {
    "record": "the series of record.npz",
    "stop.timeout": "the timing of every period",
    "starts x repeats x laps": "the runs.csv rows",
}


def default_workers() -> int:
    """Number of usable cores (the default of ``--workers``)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - non-Linux
        return os.cpu_count() or 1


def plan_batches(
    scenario: Scenario, workers: int, skip: set[tuple[int, int]] | frozenset = frozenset()
) -> list[tuple[int, np.ndarray]]:
    """Split variants × runs into batches for ``workers`` processes.

    On a batched plant (the unicycle, MuJoCo: runs step in lockstep) a variant gets one
    batch, or a few to feed the workers, and no more runs a batch than the plant's
    ``max_batch`` (MuJoCo: 32), so an interruption loses little. That holds for a
    controller that loops over its runs too (``batched = False``: the MPCs, one solve per
    run): its batch still shares the loop's per-period Python and the plant's one physics
    call a period, which for ``mpc_deployable`` on a 20-seed suite cell halved the time
    (64.7 s to 32.9 s on one core, the same runs.csv). A plant that is not batched steps
    each run alone, so each run is a batch: the pool balances them, and each finished run
    is written to disk at once.
    Runs in ``skip`` — ``(variant, run)`` pairs already on disk — are left out
    (``--resume``); a variant with ``runs_every = n`` runs only every n-th run.
    """
    V = len(scenario.variants)
    batches = []
    for vi, variant in enumerate(scenario.variants):
        todo = [r for r in scenario.variant_runs(variant) if (vi, r) not in skip]
        if todo:
            n = batch_count(variant, len(todo), workers, V)
            batches += [(vi, c) for c in np.array_split(np.array(todo), n)]
    return batches


def batch_count(variant: Variant, runs: int, workers: int, variants: int) -> int:
    """How many batches :func:`plan_batches` makes of ``runs`` runs of ``variant``."""
    plant = registry.get("plants", variant.plant.type)
    if not plant.batched:
        return runs
    n = 1 if workers <= 1 else max(1, math.ceil(2 * workers / variants))
    limit = plant.max_batch
    if limit:
        n = max(n, math.ceil(runs / limit))
    return min(n, runs)


def estimate(scenario: Scenario, workers: int = 1) -> tuple[int, dict[str, int]]:
    """What a scenario asks for, computed without building a run: control periods over
    all runs, and the bytes in memory (by the key that sets them) of record.npz's series,
    of the per-period timing (one array per batch of :func:`plan_batches` for
    ``workers``) and of the runs.csv rows. Upper bounds: every attempt may last
    ``stop.timeout``."""
    m = scenario.model
    starts = m.starts.count()
    goals = len(m.goals) * m.laps
    work = record = timing = rows = 0
    fr = m.frontier  # a search runs each variant up to max_probes x seeds per class
    repeats = m.repeats if fr is None else fr.seeds_per_probe * fr.max_probes * len(fr.classes)
    for v in scenario.variants:
        runs = -(-starts * repeats // v.runs_every)
        k_max = goals * _periods_at_most(v.stop.timeout, m.dt)
        work += runs * k_max if fr is None else _search_periods(fr, v, m.dt, starts, goals)
        rows += runs * goals * _ROW_BYTES
        timing += batch_count(v, runs, workers, len(scenario.variants)) * k_max * 8
        if m.record.enabled:
            ctrl, plant = controller_class(v.controller), registry.get("plants", v.plant.type)
            floats = _LOOP_FLOATS + sum(
                math.prod(sp.shape) for sp in ctrl.signal_specs if sp.record
            )
            floats += sum(math.prod(sp.shape) for sp in plant.diagnostic_specs)
            record += runs * 8 * floats * -(-k_max // m.record.every)
    memory = {"record": record, "stop.timeout": timing, "starts x repeats x laps": rows}
    return work, memory


def _search_periods(fr: Frontier, v: Variant, dt: float, starts: int, goals: int) -> int:
    """The most control periods a frontier search may run of variant ``v``: per class,
    every probe (``max_probes``) with every seed it may reach (the top-ups' ``max_seeds``,
    or ``seeds_per_probe`` if more), each at the class's run length and again at the
    time-limit check's longer one."""
    runs = -(-fr.max_probes * max(fr.seeds_per_probe, fr.max_seeds) * starts // v.runs_every)
    lengths = [t for cls in fr.classes for t in run_length(fr, cls, v.stop.timeout)]
    return sum(runs * goals * _periods_at_most(t, dt) for t in lengths)


def _periods_at_most(seconds: float, dt: float) -> int:
    """Control periods in ``seconds``, an unbounded timeout counted as 10**30."""
    return periods(seconds, dt) if seconds / dt < 1e30 else 10**30


def check_budget(
    scenario: Scenario, workers: int = 1, force: bool = False, flag: str = "--force"
) -> None:
    """Refuse a scenario beyond :data:`~haic_mj.scenario.limits.MAX_RUN_PERIODS` (unless
    ``force``) or :data:`~haic_mj.scenario.limits.MAX_MEMORY_BYTES`, before anything is
    written.

    Raises:
        ScenarioError: one line naming the keys that set the size and the estimate.
    """
    work, memory = estimate(scenario, workers)
    where = scenario.path or scenario.name
    total = sum(memory.values())
    if total > MAX_MEMORY_BYTES:
        key = max(memory, key=lambda k: memory[k])
        what = _MEMORY_WHAT[key]
        raise ScenarioError(
            f"{where}: {key}: about {total:.2g} bytes in memory ({what}: {memory[key]:.2g}), "
            f"over the limit {MAX_MEMORY_BYTES:.2g}; lower starts, repeats, laps or "
            "stop.timeout, raise dt or record.every, or set record.enabled: false"
        )
    if work > MAX_RUN_PERIODS and not force:
        raise ScenarioError(
            f"{where}: runs x steps: about {work:.2g} control periods (starts x repeats x "
            f"laps x goals x stop.timeout / dt), over the limit {MAX_RUN_PERIODS:.0e}; lower "
            f"them, or give {flag} to run it anyway"
        )
