"""A batch in parts on threads: what ``plant.threads`` > 1 does to a lockstep batch.

:func:`~haic_mj.runner.loop.simulate_batch` cuts the batch's runs into that many
contiguous parts, steps each as a batch of its own on its own thread, its plant on that
thread alone, and joins the parts' results into the batch's (:func:`joined`). Why parts
and not only threads inside the physics: a part's period is one ``mujoco.batch.Batch``
call, in C with Python's lock released, so while one part's runs step, another part's
controller, frames, metrics and plant bookkeeping run in Python. Threads that share only
the physics of one batch call leave all of that serial: its CPU share bounded two of them
at 1.66–1.73×, and they measured 1.47–1.65× (docs/performance.md, threads on one batch,
has both paths measured).

Why it changes no result: a part is a batch of fewer runs, and a run's results are
bitwise the same in any batch. The parts' controllers take turns (one lock), so a
controller's ``step`` runs on one thread at a time, as in a batch on one thread, and
need not be safe to run beside another instance of itself. That matters beyond Python: a
CasADi solve releases Python's lock, and IPOPT's linear solver is not known to be safe in
two threads at once. An observer (the live viewer) needs the periods in order, so a batch
with one is not cut; its plant's threads share the physics instead.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from haic_mj.runner.results import BatchResult

if TYPE_CHECKING:
    from haic_mj.scenario import Scenario

#: Prefix of the parts' thread names (a test checks that none outlives its batch).
THREAD_PREFIX = "haic-mj-part"


def with_plant_threads(scenario: Scenario, vi: int, threads: int) -> Scenario:
    """``scenario`` with variant ``vi``'s plant stepping on ``threads`` threads."""
    variants = list(scenario.variants)
    v = variants[vi]
    variants[vi] = v.model_copy(update={"plant": v.plant.model_copy(update={"threads": threads})})
    return scenario.model_copy(update={"variants": variants})


@dataclass(frozen=True)
class Part:
    """What the parts of one batch share: a flag that stops them all (checked before each
    period) and the lock on which their controllers take turns."""

    stop: threading.Event = field(default_factory=threading.Event)
    turns: threading.Lock = field(default_factory=threading.Lock)


def in_parts(
    simulate: Callable[..., BatchResult],
    parts: list[np.ndarray],
    progress: Callable[[int], None] | None,
) -> list[BatchResult]:
    """``simulate(runs, progress, None, part)`` of each part, each on its own thread,
    with one :class:`Part` shared.

    An interrupt (Ctrl-C reaches the calling thread, or a part raises one) sets its
    ``stop``; it is raised again here once every part's thread has ended, as from a batch
    on one thread."""
    lock, shared = threading.Lock(), Part()

    def counted(n: int) -> None:  # the parts report attempts from their own threads
        with lock:
            progress(n)  # type: ignore[misc]

    said = counted if progress is not None else None
    with ThreadPoolExecutor(len(parts), thread_name_prefix=THREAD_PREFIX) as pool:
        futures = [pool.submit(simulate, p, said, None, shared) for p in parts]
        try:
            return [f.result() for f in futures]
        except BaseException:
            shared.stop.set()
            raise


def joined(vi: int, parts: list[BatchResult]) -> BatchResult:
    """One batch's result from its parts' (contiguous runs, in order): rows, events and
    series side by side, each period's controller time summed over the parts (the
    whole batch's, as one thread would time it), the first fault of any part.

    Healthy parts record the same names (every name is in every period's frame); a
    faulty batch's series go nowhere (:class:`~haic_mj.runner.results.BatchResult`), so
    it keeps none."""
    faulty = [p for p in parts if p.error is not None]
    names = [] if faulty else list(parts[0].series)
    series = {name: np.concatenate([p.series[name] for p in parts]) for name in names}
    step_s = np.zeros(max(len(p.step_s) for p in parts))
    for p in parts:
        step_s[: len(p.step_s)] += p.step_s
    return BatchResult(
        vi,
        np.concatenate([p.runs for p in parts]),
        [r for p in parts for r in p.rows],
        series,
        np.concatenate([p.lengths for p in parts]),
        step_s,
        events=[e for p in parts for e in p.events],
        error=faulty[0].error if faulty else None,
        trace=faulty[0].trace if faulty else None,
    )
