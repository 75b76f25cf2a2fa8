"""Replaying runs: the same runs again, with their time series recorded."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from haic_mj.runner.loop import Observer, simulate_batch
from haic_mj.runner.results import BatchResult

if TYPE_CHECKING:
    from haic_mj.scenario import Scenario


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
