"""Where batches run: in this process, in a local process pool, or on a Dask cluster.

Each finished batch is handed on at once (:func:`run_batches`'s ``on_result``), so a
results directory holds every finished run even when the scenario is interrupted
(:func:`run_into`). The choice is an :class:`Executor` object (:func:`open_executor`):
``local`` (the pool, below) or ``dask`` (:mod:`haic_mj.runner.dask_executor`), opened
once and passed down, so a caller may run several rounds of batches on the same one.
"""

from __future__ import annotations

import math
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from multiprocessing import get_context
from typing import TYPE_CHECKING, Protocol

import numpy as np

from haic_mj.runner.batches import plan_batches
from haic_mj.runner.loop import Observer, simulate_batch
from haic_mj.runner.results import BatchResult, Results, merge

if TYPE_CHECKING:
    from haic_mj.record import ResultsWriter
    from haic_mj.scenario import Scenario


#: The executors ``--executor`` / ``haic_mj.run(executor=...)`` name.
EXECUTORS = ("local", "dask")


class BatchLost(RuntimeError):
    """A batch that could not be run: the worker running it died more often than the
    executor allows (Dask's ``KilledWorker``), or a process of the local pool died (a
    signal, the out-of-memory killer), which breaks the pool; ``str()`` names the batch
    and why.

    A runtime failure, not bad input, and not the results' fault: every batch finished
    before it is on disk, so :func:`run_into` keeps the directory resumable, as after
    Ctrl-C, and ``--resume`` runs only what is missing.
    """


class Executor(Protocol):
    """Where batches run. ``workers`` is the parallelism batches are planned for."""

    workers: int

    def map(
        self,
        scenario: Scenario,
        batches: list[tuple[int, np.ndarray]],
        progress: Callable[[int], None] | None,
        done: Callable[[BatchResult], None],
    ) -> None:
        """Run ``batches``, handing each result to ``done`` as soon as it is finished."""

    def close(self) -> None:
        """Release what the executor holds (processes, a cluster, a connection)."""


class LocalExecutor:
    """This process (one worker) or a local process pool: :func:`run_batches`' own path."""

    def __init__(self, workers: int = 1):
        self.workers = workers

    def map(self, scenario, batches, progress, done) -> None:
        run_batches(scenario, batches, self.workers, progress, on_result=done)

    def close(self) -> None:
        """Nothing to release: each round starts and stops its own pool."""


def open_executor(
    kind: str = "local", workers: int | None = 1, scheduler: str | None = None, flag: str = "--"
) -> Executor:
    """The executor ``kind`` for ``workers``: ``local``, or ``dask`` on a new local cluster
    (``scheduler`` None) or on the cluster whose scheduler is at ``scheduler``.

    ``workers`` None: every usable core here (:func:`default_workers`), or with a
    scheduler the threads of the cluster's workers.

    Raises:
        ScenarioError: one line (an unknown kind, a scheduler without dask, Dask not
            installed, a scheduler that cannot be reached); ``flag`` prefixes the names
            (``--`` for the command line, empty for the Python API).
    """
    from haic_mj.scenario import ScenarioError

    if kind == "dask":
        from haic_mj.runner.dask_executor import DaskExecutor

        if scheduler is None and workers is None:
            workers = default_workers()
        return DaskExecutor.open(workers, scheduler, flag)
    if kind != "local":
        raise ScenarioError(f"{flag}executor: must be one of {', '.join(EXECUTORS)}, got {kind!r}")
    if scheduler is not None:
        raise ScenarioError(f"{flag}scheduler: needs {flag}executor dask")
    return LocalExecutor(default_workers() if workers is None else workers)


def describe_batch(scenario: Scenario, vi: int, runs: np.ndarray) -> str:
    """A batch in words for an error line: its variant's name and its runs."""
    first, last = int(runs[0]), int(runs[-1])
    which = f"run {first}" if len(runs) == 1 else f"runs {first}-{last}"
    if len(runs) > 1 and last - first + 1 != len(runs):
        which = "runs " + ", ".join(str(int(r)) for r in runs)
    return f"the batch of variant {scenario.variants[vi].name!r}, {which}"


def _pool_broken(scenario: Scenario, unfinished: list[tuple[int, np.ndarray]]) -> str:
    """Why a local run stopped when a pool process died, and what did not finish."""
    more = f" and {len(unfinished) - 1} more" if len(unfinished) > 1 else ""
    return (f"a worker process of the local pool died (killed by a signal, or by the "
            f"out-of-memory killer) with {describe_batch(scenario, *unfinished[0])}{more} "
            f"unfinished")  # fmt: skip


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
def sigint_ignored() -> Iterator[None]:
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
    executor: Executor | None = None,
) -> list[BatchResult]:
    """Run ``batches`` (in a process pool when ``workers > 1``, or on ``executor``, whose
    ``workers`` then count), handing each result to ``on_result`` the moment it is done,
    so finished work survives an interruption. An ``observer`` needs the periods in this
    process: the local executor."""
    results: list[BatchResult] = []

    def done(res: BatchResult) -> None:
        results.append(res)
        if on_result is not None:
            on_result(res)

    if isinstance(executor, LocalExecutor):
        workers = executor.workers
    elif executor is not None:
        if observer is not None:
            raise ValueError("an observer needs the local executor (periods in this process)")
        executor.map(scenario, batches, progress, done)
        return results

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
        with sigint_ignored():  # the workers start with it ignored, even before importing
            futures = [ex.submit(_worker, (scenario, vi, runs)) for vi, runs in batches]
        unwritten = dict(zip(futures, batches, strict=True))
        for fut in as_completed(futures):
            try:
                res = fut.result()
            except BrokenProcessPool as err:
                raise BatchLost(_pool_broken(scenario, list(unwritten.values()))) from err
            if progress is not None:
                progress(len(res.rows))
            done(res)
            del unwritten[fut]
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
    executor: str | Executor = "local",
    scheduler: str | None = None,
) -> Results:
    """Run the batches missing from ``writer``'s directory, writing each as it finishes.

    ``writer`` comes from ``ResultsWriter.create`` (a fresh directory) or
    ``ResultsWriter.resume`` (only the missing runs are simulated; the finished
    directory's runs.csv is byte-identical to an uninterrupted run's). ``executor`` is
    an open :class:`Executor` (kept open: its ``workers`` replaces ``workers``) or the
    name of one, opened here with ``workers`` and ``scheduler`` and closed at the end.

    Returns:
        The :class:`Results` of the whole scenario.
    """
    t0 = time.perf_counter()
    owned = isinstance(executor, str)
    ex: Executor | None = None
    try:
        ex = open_executor(executor, workers, scheduler) if isinstance(executor, str) else executor
        if writer.scenario.model.frontier is not None:  # a search: rounds of runs (frontier/)
            from haic_mj.frontier.run import run_frontier_into

            # Every round runs on this one executor (a Dask cluster is started once).
            return run_frontier_into(writer, workers=ex.workers, progress=progress, executor=ex)
        batches = plan_batches(writer.scenario, ex.workers, skip=writer.done())
        run_batches(writer.scenario, batches, ex.workers, progress, observer, writer.add, ex)
        writer.wall_s += time.perf_counter() - t0
        writer.finish()
    except (KeyboardInterrupt, BatchLost):
        writer.close(keep=True)  # a resumable partial, in place of what was there
        raise
    except BaseException:
        writer.close(keep=False)  # a failed write: results that were there stay as they were
        raise
    finally:
        if owned and ex is not None:
            ex.close()
    return writer.results()


#: The most control periods (summed over every run's every goal attempt: runs × goals ×
#: stop.timeout / dt) a scenario may ask for; ``--force`` lifts it. The largest shipped
#: scenario (thesis_sweep) asks for about 1.1e7.
MAX_RUN_PERIODS = 10**9
#: The most memory, in bytes, the series of record.npz (before compression), the
#: per-period timing and the runs.csv rows may take; ``--force`` does not lift it. The
#: largest shipped scenario (thesis_arena) takes about 7.3e7.
MAX_MEMORY_BYTES = 2 * 2**30
#: Loop series per sample besides the components' signals: t, attempt, goal (3), pose
#: (3), pose_goal_frame (3), obs_goal_frame (3), u (2), c.
_LOOP_FLOATS = 17
#: An upper bound on the batches of a batched variant (plan_batches: 2 per worker).
_MAX_BATCHES = 64
#: About what one runs.csv row (a dict of ~40 cells) takes in memory.
_ROW_BYTES = 4096
_MEMORY_WHAT = {
    "record": "the series of record.npz",
    "stop.timeout": "the timing of every period",
    "starts x repeats x laps": "the runs.csv rows",
}


def estimate(scenario: Scenario) -> tuple[int, dict[str, int]]:
    """What a scenario asks for, computed without building a run: control periods over
    all runs, and the bytes in memory (by the key that sets them) of record.npz's series,
    of the per-period timing and of the runs.csv rows. Upper bounds: every attempt may
    last ``stop.timeout``."""
    from haic_mj import registry
    from haic_mj.controllers.base import controller_class
    from haic_mj.metrics import periods

    m = scenario.model
    starts = m.starts.count()
    goals = len(m.goals) * m.laps
    work = record = timing = rows = 0
    fr = m.frontier  # a search runs each variant up to max_probes x seeds per class
    repeats = m.repeats if fr is None else fr.seeds_per_probe * fr.max_probes * len(fr.classes)
    for v in scenario.variants:
        runs = -(-starts * repeats // v.runs_every)
        per = v.stop.timeout / m.dt
        k_max = goals * (periods(v.stop.timeout, m.dt) if per < 1e30 else 10**30)
        work += runs * k_max
        rows += runs * goals * _ROW_BYTES
        ctrl, plant = controller_class(v.controller), registry.get("plants", v.plant.type)
        batches = runs if not (ctrl.batched and plant.batched) else min(runs, _MAX_BATCHES)
        timing += batches * k_max * 8
        if m.record.enabled:
            floats = _LOOP_FLOATS + sum(
                math.prod(sp.shape) for sp in ctrl.signal_specs if sp.record
            )
            floats += sum(math.prod(sp.shape) for sp in plant.diagnostic_specs)
            record += runs * 8 * floats * -(-k_max // m.record.every)
    memory = {"record": record, "stop.timeout": timing, "starts x repeats x laps": rows}
    return work, memory


def check_budget(scenario: Scenario, force: bool = False, flag: str = "--force") -> None:
    """Refuse a scenario beyond :data:`MAX_RUN_PERIODS` (unless ``force``) or
    :data:`MAX_MEMORY_BYTES`, before anything is written.

    Raises:
        ScenarioError: one line naming the keys that set the size and the estimate.
    """
    from haic_mj.scenario import ScenarioError

    work, memory = estimate(scenario)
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


def default_workers() -> int:
    """Number of usable cores (the default of ``--workers``)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - non-Linux
        return os.cpu_count() or 1
