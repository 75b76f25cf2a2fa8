"""Where batches run: in this process, or in a local process pool.

Each finished batch is handed on at once (:func:`run_batches`'s ``on_result``), so a
results directory holds every finished run even when the scenario is interrupted
(:func:`run_into`).
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from contextlib import contextmanager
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


#: How often (s) a pool worker's watchdog checks that the process that started it lives.
PARENT_POLL_S = 0.5
_PR_SET_PDEATHSIG = 1  # from <linux/prctl.h>


def _die_with_parent(parent: int) -> None:
    """Pool worker initializer: exit when ``parent`` dies; leave Ctrl-C to the parent.

    On Linux the kernel sends SIGKILL when the parent dies (``prctl(PR_SET_PDEATHSIG)``);
    everywhere a daemon thread polls ``os.getppid()`` every :data:`PARENT_POLL_S` seconds
    and exits the worker once it is no longer ``parent``'s child. SIGINT (a terminal's
    Ctrl-C reaches the whole process group) is ignored here: the parent handles it, stops
    the pool and prints one line, so no worker prints a traceback.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):  # pragma: no cover - no libc prctl: the poll below
            pass

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(PARENT_POLL_S)
        os._exit(1)

    if os.getppid() != parent:  # it died before the kernel was told
        os._exit(1)
    threading.Thread(target=watch, name="haic-mj-parent-watchdog", daemon=True).start()


@contextmanager
def _sigint_ignored() -> Iterator[None]:
    """Ignore SIGINT while the pool starts its processes (they inherit it through exec),
    so a Ctrl-C while a worker is still importing prints no traceback there. Only the
    main thread may change a handler; elsewhere this does nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _stop_pool(ex: ProcessPoolExecutor) -> None:
    """Stop ``ex`` now: drop queued batches and end the running ones' processes."""
    processes = list((getattr(ex, "_processes", None) or {}).values())
    ex.shutdown(wait=False, cancel_futures=True)
    for proc in processes:
        if proc.is_alive():
            proc.terminate()
    for proc in processes:
        proc.join(timeout=5.0)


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
    ex = ProcessPoolExecutor(
        max_workers=min(workers, len(batches)),
        mp_context=ctx,
        initializer=_die_with_parent,
        initargs=(os.getpid(),),
    )
    try:
        with _sigint_ignored():  # the workers start with it ignored, even before importing
            futures = [ex.submit(_worker, (scenario, vi, runs)) for vi, runs in batches]
        for fut in as_completed(futures):
            res = fut.result()
            if progress is not None:
                progress(len(res.rows))
            done(res)
    except BaseException:
        # Ctrl-C or a failed batch: do not wait for the other batches to finish.
        _stop_pool(ex)
        raise
    ex.shutdown(wait=True)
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
