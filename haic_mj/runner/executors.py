"""Where batches run: in this process, or in a local process pool.

Each finished batch is handed on at once (:func:`run_batches`'s ``on_result``), so a
results directory holds every finished run even when the scenario is interrupted
(:func:`run_into`).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from multiprocessing import get_context
from typing import TYPE_CHECKING

import numpy as np

from haic_mj.runner.batches import plan_batches
from haic_mj.runner.loop import Observer, simulate_batch
from haic_mj.runner.results import BatchResult, Results, merge

if TYPE_CHECKING:
    from haic_mj.record import ResultsWriter
    from haic_mj.scenario import Scenario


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


def run_into(
    writer: ResultsWriter,
    workers: int = 1,
    progress: Callable[[int], None] | None = None,
    observer: Observer | None = None,
) -> Results:
    """Run the batches missing from ``writer``'s directory, writing each as it finishes.

    ``writer`` comes from ``ResultsWriter.create`` (a fresh directory) or
    ``ResultsWriter.resume`` (only the missing runs are simulated; the finished
    directory's runs.csv is byte-identical to an uninterrupted run's).

    Returns:
        The :class:`Results` of the whole scenario.
    """
    batches = plan_batches(writer.scenario, workers, skip=writer.done())
    t0 = time.perf_counter()
    run_batches(writer.scenario, batches, workers, progress, observer, on_result=writer.add)
    writer.wall_s += time.perf_counter() - t0
    writer.finish()
    return writer.results()


def default_workers() -> int:
    """Number of usable cores (the default of ``--workers``)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - non-Linux
        return os.cpu_count() or 1
