"""Batches on a Dask distributed cluster: a local one started for the run, or one running.

The same batches (:func:`~haic_mj.runner.batches.plan_batches`) as the local process
pool, each a task (:func:`~haic_mj.runner.loop.simulate_batch`) submitted with
``retries``; each result is handed on as it completes (``as_completed``), so the results
directory is written batch by batch exactly as with the pool, and — every run owning its
random streams — runs.csv is byte-identical to a local run's. A batch whose worker dies
is run again elsewhere by the scheduler; a client that dies leaves a results directory
that ``--resume`` finishes (only the missing batches run).

:func:`open_executor` picks this executor or the local one
(:class:`~haic_mj.runner.executors.LocalExecutor`), so it lives here, above both.

Dask is an optional dependency (``pip install 'haic-mj[dask]'``), imported only here and
only when this executor is opened (:func:`_distributed`, the one import of it). Workers
import :mod:`haic_mj` themselves: a local cluster's processes inherit this one's
environment; a remote cluster's workers need haic-mj (and any plugin the scenario names)
installed.
"""

from __future__ import annotations

import asyncio
import logging
import re
import socket
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from haic_mj.runner.batches import default_workers
from haic_mj.runner.executors import (
    BatchLost,
    Executor,
    LocalExecutor,
    bounded,
    sigint_ignored,
)
from haic_mj.runner.loop import simulate_batch
from haic_mj.runner.results import describe_batch
from haic_mj.scenario import ScenarioError

if TYPE_CHECKING:
    import numpy as np

    from haic_mj.runner.results import BatchResult
    from haic_mj.scenario import Scenario

#: Seconds to wait for a scheduler named by ``--scheduler``: the TCP connection, then
#: Dask's handshake. A scheduler that does not answer within it is one error line.
CONNECT_TIMEOUT_S = 10.0
#: How many times a batch that raised is submitted again (Dask's ``retries``; a component's
#: fault does not raise: it comes back as a failed batch, :mod:`haic_mj.runner.loop`). A batch
#: whose worker died is rescheduled by Dask itself (up to ``distributed.scheduler.
#: allowed-failures`` times), not counted here.
RETRIES = 2
INSTALL = "pip install 'haic-mj[dask]'"
#: ``tcp://host:port`` (or ``tls://``, or ``host:port``, which Dask reads as tcp); a host
#: is a name, an IPv4 address or a bracketed IPv6 address.
_ADDRESS = re.compile(r"(?:(tcp|tls)://)?(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):([0-9]{1,5})")


def _distributed(flag: str) -> Any:
    """The ``distributed`` package, or one line saying how to install it."""
    try:
        import distributed
    except ImportError as err:
        raise ScenarioError(
            f"{flag}executor dask: Dask distributed is not installed ({err.msg}); "
            f"install it with: {INSTALL}"
        ) from None
    return distributed


def parse_address(address: str, flag: str = "--") -> tuple[str, str, int]:
    """``address`` as ``(URL, host, port)``, or one line saying what is allowed.

    Checked here rather than by Dask, which takes a while to give up on some bad
    addresses and leaves a half-made client that complains when it is collected.
    """
    m = _ADDRESS.fullmatch(address.strip())
    port = int(m.group(3)) if m else 0
    if m is None or not 0 < port < 65536:
        raise ScenarioError(
            f"{flag}scheduler: {address!r} is not a scheduler address; give "
            f"tcp://HOST:PORT (a port 1-65535), e.g. tcp://10.0.0.5:8786"
        )
    scheme, host = m.group(1) or "tcp", m.group(2)
    return f"{scheme}://{host}:{port}", host.strip("[]"), port


def _probe(url: str, host: str, port: int, flag: str) -> None:
    """Refuse at once a scheduler that cannot be reached (refused, unknown host, silent)."""
    try:
        with socket.create_connection((host, port), timeout=CONNECT_TIMEOUT_S):
            pass
    except OSError as err:
        why = "timed out" if isinstance(err, TimeoutError) else (err.strerror or str(err))
        raise ScenarioError(
            f"{flag}scheduler {url}: cannot reach a Dask scheduler there ({why}, "
            f"waited up to {CONNECT_TIMEOUT_S:g} s); start one (dask scheduler) or give "
            f"its address"
        ) from None


def _handshake(distributed: Any, url: str, flag: str) -> None:
    """Refuse, after :data:`CONNECT_TIMEOUT_S`, a listener that does not answer as a Dask
    scheduler. Dask's ``Client`` would wait for its handshake for ever; here it is
    bounded, in a thread of its own with its own event loop (so it works where an event
    loop already runs, as in a notebook)."""

    async def hello() -> None:
        args = distributed.security.Security().get_connection_args("client")
        comm = await asyncio.wait_for(distributed.comm.connect(url, **args), CONNECT_TIMEOUT_S)
        await comm.close()

    err = bounded(lambda: asyncio.run(hello()), CONNECT_TIMEOUT_S + 5.0, "haic-mj-dask-probe")
    if err is not None:
        why = "no answer" if isinstance(err, TimeoutError) else f"{type(err).__name__}: {err}"
        raise ScenarioError(
            f"{flag}scheduler {url}: no Dask scheduler answered there within "
            f"{CONNECT_TIMEOUT_S:g} s ({why}); is it a Dask scheduler's address?"
        )


class DaskExecutor(Executor):
    """Runs batches as Dask tasks on a cluster it started (closed by :meth:`close`) or one
    it connected to; several rounds of batches may run on it before it is closed.

    Attributes:
        workers: the parallelism that batches are planned for (``plan_batches``).
        address: the scheduler's address.
    """

    def __init__(self, distributed: Any, client: Any, cluster: Any, workers: int):
        self._distributed = distributed  # the package, imported when the executor opened
        self.client = client
        self.cluster = cluster
        self.workers = workers
        self.address = str(client.scheduler.address)

    @classmethod
    def open(
        cls, workers: int | None, scheduler: str | None = None, flag: str = "--"
    ) -> DaskExecutor:
        """A new local cluster of ``workers`` single-threaded processes on 127.0.0.1, or a
        client of the scheduler at ``scheduler``.

        With a scheduler, ``workers`` is only the parallelism batches are planned for (the
        cluster's own workers do the work); None: the threads of the workers connected now
        (at least 1; give it for a cluster that is still starting its workers).

        Raises:
            ScenarioError: one line: Dask is not installed, a bad address, or no scheduler
                answers there within :data:`CONNECT_TIMEOUT_S`.
        """
        distributed = _distributed(flag)
        if scheduler is None:
            if workers is None:
                raise ValueError("a local cluster needs its number of workers")
            with sigint_ignored():  # a terminal's Ctrl-C is this process's to handle
                cluster = distributed.LocalCluster(
                    n_workers=workers,
                    threads_per_worker=1,
                    processes=True,
                    host="127.0.0.1",
                    dashboard_address=None,
                    silence_logs=logging.CRITICAL,  # errors reach this process as exceptions
                )
            try:
                client = distributed.Client(cluster, set_as_default=False)
                return cls(distributed, client, cluster, workers)
            except BaseException:
                cluster.close()
                raise
        url, host, port = parse_address(scheduler, flag)
        _probe(url, host, port, flag)
        _handshake(distributed, url, flag)
        try:
            client = distributed.Client(url, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
        except OSError as err:  # it answered the probe, then went away
            raise ScenarioError(f"{flag}scheduler {url}: {err}") from None
        if workers is None:
            workers = max(1, sum(client.nthreads().values()))
        return cls(distributed, client, None, workers)

    def map(
        self,
        scenario: Scenario,
        batches: list[tuple[int, np.ndarray]],
        progress: Callable[[int], None] | None,
        done: Callable[[BatchResult], None],
    ) -> None:
        """Run ``batches`` on the cluster, handing each result to ``done`` as it completes.

        On an error or an interruption the batches not yet finished are cancelled, so the
        cluster is free for the next round (or to be closed).

        Raises:
            BatchLost: a batch whose worker died more often than the scheduler's
                ``distributed.scheduler.allowed-failures`` (Dask's ``KilledWorker``).
        """
        scenario.model.check_workers()  # one line: workers would re-import an unguarded script
        futures = [
            self.client.submit(simulate_batch, scenario, vi, runs, pure=False, retries=RETRIES)
            for vi, runs in batches
        ]
        batch_of = {fut.key: batch for fut, batch in zip(futures, batches, strict=True)}
        try:
            for fut in self._distributed.as_completed(futures, loop=self.client.loop):
                try:
                    res = fut.result()
                except self._distributed.KilledWorker as err:
                    raise BatchLost(lost_batch(scenario, *batch_of[fut.key], err)) from err
                if progress is not None:
                    progress(len(res.rows))
                done(res)
        except BaseException:
            self.client.cancel(futures)
            raise

    def close(self) -> None:
        """Disconnect; a cluster this executor started is shut down with its workers."""
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def lost_batch(scenario: Scenario, vi: int, runs: np.ndarray, err: Any) -> str:
    """What a ``KilledWorker`` means for the run, in words: the batch (variant, runs) and
    how often its worker died; Dask's own message names only a task key."""
    deaths = err.allowed_failures + 1
    worker = getattr(err.last_worker, "address", err.last_worker)
    return (f"{describe_batch(scenario, vi, runs)}: its Dask worker died {deaths} time(s) "
            f"while running it (last on {worker}), more than "
            f"distributed.scheduler.allowed-failures = {err.allowed_failures} allows")  # fmt: skip


#: The executors ``--executor`` / ``haic_mj.run(executor=...)`` name.
EXECUTORS = ("local", "dask")


def open_executor(
    kind: str = "local", workers: int | None = 1, scheduler: str | None = None, prefix: str = "--"
) -> Executor:
    """The executor ``kind`` for ``workers``: ``local``, or ``dask`` on a new local cluster
    (``scheduler`` None) or on the cluster whose scheduler is at ``scheduler``.

    ``workers`` None: every usable core here (:func:`~haic_mj.runner.batches.
    default_workers`), or with a scheduler the threads of the cluster's workers.

    Raises:
        ScenarioError: one line (an unknown kind, a scheduler without dask, Dask not
            installed, a scheduler that cannot be reached); ``prefix`` goes before the
            option names (``--`` for the command line, empty for the Python API).
    """
    if kind == "dask":
        if scheduler is None and workers is None:
            workers = default_workers()
        return DaskExecutor.open(workers, scheduler, prefix)
    if kind != "local":
        known = ", ".join(EXECUTORS)
        raise ScenarioError(f"{prefix}executor: must be one of {known}, got {kind!r}")
    if scheduler is not None:
        raise ScenarioError(f"{prefix}scheduler: needs {prefix}executor dask")
    return LocalExecutor(default_workers() if workers is None else workers)
