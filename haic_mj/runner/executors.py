"""Where batches run: in this process, or in a local process pool (Dask: in
:mod:`haic_mj.runner.dask_executor`).

An :class:`Executor` is opened once and passed down, so a caller may run several rounds
of batches on the same one (a frontier search does); :meth:`Executor.map` is the only
way batches run, and it hands each finished batch on at once, so a results directory
holds every finished run even when the scenario is interrupted. Which executor a run
uses is the caller's choice (:func:`haic_mj.api.open_executor`); nothing here knows
results directories or frontier searches.
"""

from __future__ import annotations

import ctypes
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
from haic_mj.runner.results import BatchResult, ScenarioResults, describe_batch, merge

if TYPE_CHECKING:
    from pathlib import Path

    from typing_extensions import Self

    from haic_mj.scenario import Scenario


class BatchLost(RuntimeError):
    """A batch that could not be run: the worker running it died more often than the
    executor allows (Dask's ``KilledWorker``), or a process of the local pool died (a
    signal, the out-of-memory killer), which breaks the pool; ``str()`` names the batch
    and why.

    A runtime failure, not bad input, and not the results' fault: every batch finished
    before it is on disk, so :func:`haic_mj.api.run_into` keeps the directory resumable, as after
    Ctrl-C, and ``--resume`` runs only what is missing.
    """


class RunFailed(RuntimeError):
    """Batches whose component broke while they ran: their runs' status is ``error: ...``
    (:mod:`haic_mj.runner.loop`), every other batch ran and is written.

    The directory stays resumable (summary.json says ``"complete": false``) and
    ``--resume`` runs the failed batches again, once the component is fixed. ``str()``
    is one line naming the first failed batch and what broke; :attr:`traces` holds the
    tracebacks, which the directory's errors.log (:attr:`log`) keeps too.
    """

    def __init__(self, scenario: Scenario, failures: list[BatchResult], log: Path):
        failures = sorted(failures, key=lambda p: (p.variant, int(p.runs[0])))
        first = failures[0]
        more = f" (and {len(failures) - 1} more failed batch(es))" if len(failures) > 1 else ""
        where = describe_batch(scenario, first.variant, first.runs)
        super().__init__(f"{where}: {first.error}{more}")
        self.log = log
        self.traces = [p.trace for p in failures if p.trace]


class Executor(Protocol):
    """Where batches run. ``workers`` is the parallelism batches are planned for; used in
    a ``with`` block, an executor is closed at its end."""

    workers: int

    def map(
        self,
        scenario: Scenario,
        batches: list[tuple[int, np.ndarray]],
        progress: Callable[[int], None] | None,
        done: Callable[[BatchResult], None],
    ) -> None:
        """Run ``batches``, handing each result to ``done`` as soon as it is finished (a
        batch whose component broke too: its :attr:`BatchResult.error` says so)."""

    def close(self) -> None:
        """Release what the executor holds (processes, a cluster, a connection)."""

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class LocalExecutor(Executor):
    """This process, or a local process pool that it starts on the first batches that
    need one and keeps for the next rounds until :meth:`close`.

    Batches run in this process with one worker, with one batch, or with an
    ``observer`` (which needs the periods in order, here).
    """

    def __init__(self, workers: int = 1, observer: Observer | None = None):
        self.workers = workers
        self.observer = observer
        self._pool: ProcessPoolExecutor | None = None

    def map(
        self,
        scenario: Scenario,
        batches: list[tuple[int, np.ndarray]],
        progress: Callable[[int], None] | None,
        done: Callable[[BatchResult], None],
    ) -> None:
        """Run ``batches``, handing each result to ``done`` as soon as it is finished.

        Raises:
            BatchLost: a pool process died (a signal, the out-of-memory killer).
        """
        if self.observer is not None or self.workers <= 1 or len(batches) <= 1:
            for vi, runs in batches:
                done(simulate_batch(scenario, vi, runs, progress, self.observer))
            return
        if self._pool is None:
            scenario.model.check_workers()  # one line, before workers that cannot run it die
            self._pool = ProcessPoolExecutor(
                max_workers=self.workers,
                mp_context=get_context("spawn"),
                initializer=_die_with_parent,
                initargs=(os.getpid(),),
            )
        try:
            with sigint_ignored():  # the workers start with it ignored, even before importing
                futures = [self._pool.submit(simulate_batch, scenario, vi, r) for vi, r in batches]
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
            _stop_pool(self._pool)
            self._pool = None
            raise

    def close(self) -> None:
        """Stop the pool's processes, once their batches are done."""
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None


def _pool_broken(scenario: Scenario, unfinished: list[tuple[int, np.ndarray]]) -> str:
    """Why a local run stopped when a pool process died, and what did not finish."""
    more = f" and {len(unfinished) - 1} more" if len(unfinished) > 1 else ""
    return (f"a worker process of the local pool died (killed by a signal, or by the "
            f"out-of-memory killer) with {describe_batch(scenario, *unfinished[0])}{more} "
            f"unfinished")  # fmt: skip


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


def bounded(call: Callable[[], object], seconds: float, name: str) -> BaseException | None:
    """Run ``call()`` in a daemon thread named ``name`` for at most ``seconds``: None when
    it returned, else its exception, or a :class:`TimeoutError` when it is still running
    (the thread is left behind; a blocked network call cannot be cancelled)."""
    box: list[BaseException | None] = []

    def target() -> None:
        try:
            call()
            box.append(None)
        except BaseException as err:  # handed to the caller
            box.append(err)

    thread = threading.Thread(target=target, name=name, daemon=True)
    thread.start()
    thread.join(seconds)
    return box[0] if box else TimeoutError(f"no answer within {seconds:g} s")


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


def run_scenario(
    scenario: Scenario, workers: int = 1, observer: Observer | None = None
) -> ScenarioResults:
    """Run every variant and run of ``scenario`` in memory, on a :class:`LocalExecutor`;
    results are independent of ``workers``.

    An ``observer`` needs the periods in order, in this process: it forces one worker.
    """
    t0 = time.perf_counter()
    parts: list[BatchResult] = []
    with LocalExecutor(workers, observer) as ex:
        ex.map(scenario, plan_batches(scenario, workers), None, parts.append)
    return merge(scenario, parts, time.perf_counter() - t0)
