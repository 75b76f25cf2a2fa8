"""What a batch returns and how batches combine into a scenario's results.

Plain data: record.py writes and reads these without importing the closed loop.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from haic_mj.disturbances.base import Event
from haic_mj.metrics import run_columns

if TYPE_CHECKING:
    from haic_mj.scenario import Scenario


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
    #: A component's fault that ended the batch's runs (status ``error: ...``), one line;
    #: None for a healthy batch. A failed batch's rows go to runs.csv, its series nowhere,
    #: and ``--resume`` runs it again.
    error: str | None = None
    trace: str | None = None  # the fault's traceback, for errors.log (None: a check's own)


@dataclass
class ScenarioResults:
    """A whole scenario's results in memory, ordered by variant, then run, then attempt
    (:func:`merge`); :class:`haic_mj.api.Results` reads the same back from a directory."""

    scenario: Scenario
    rows: list[dict]
    series: list[dict[str, np.ndarray]]  # per variant: name -> (R, K, ...)
    timing: list[dict]
    wall_s: float = 0.0
    events: list[dict] = field(default_factory=list)  # variant, run, t, event
    series_runs: list[np.ndarray] = field(default_factory=list)  # run index of each row


def merge(scenario: Scenario, parts: list[BatchResult], wall_s: float = 0.0) -> ScenarioResults:
    """Combine batch results into one :class:`ScenarioResults`, ordered by variant, run, attempt.

    Variants without any finished batch are left out (an interrupted run). A batch's rows
    carry only its own components' columns; here every row gets the whole runs.csv
    header, the columns its components do not declare empty (None). A failed batch
    (:attr:`BatchResult.error`) gives its rows, not its series.
    """
    header = run_columns(scenario)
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
        rows.extend({c: r.get(c) for c in header} for r in vrows)
        merged, runs = _merge_series([p for p in mine if p.error is None])
        series.append(merged)
        series_runs.append(runs)
        timing.append({"variant": variant.name, **_timing(mine)})
    names = [v.name for v in scenario.variants]
    events: list[dict[str, Any]] = [
        {"variant": names[p.variant], "run": e.run, "t": round(e.k * scenario.model.dt, 9),
         "event": e.text}
        for p in parts for e in p.events
    ]  # fmt: skip
    events.sort(key=lambda e: (names.index(e["variant"]), e["run"], e["t"]))
    return ScenarioResults(scenario, rows, series, timing, wall_s, events, series_runs)


def _merge_series(mine: list[BatchResult]) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """One variant's series, rows ordered by run, and the run of each row."""
    if not mine:
        return {}, np.zeros(0, dtype=np.int64)
    k_used = max((int(p.lengths.max()) if len(p.lengths) else 0) for p in mine)
    # A resumed run's batches may interleave (0-4 + 10-18, then 5-9): order by run.
    order = np.argsort(np.concatenate([p.runs for p in mine]), kind="stable")
    merged = {}
    for name in mine[0].series:
        cat = np.concatenate([_pad(p.series[name], k_used) for p in mine], axis=0)
        merged[name] = cat[order]
    return merged, np.concatenate([p.runs for p in mine])[order]


def _timing(mine: list[BatchResult]) -> dict:
    """timing.csv's statistics of one variant: controller time per step and robot, µs."""
    us = np.concatenate([1e6 * p.step_s / max(1, len(p.runs)) for p in mine])
    stats = (np.median(us), np.percentile(us, 95), us.max()) if us.size else (0.0, 0.0, 0.0)
    names = ("step_us_median", "step_us_p95", "step_us_max")
    return {**{k: float(v) for k, v in zip(names, stats, strict=True)}, "steps": int(us.size)}


def _pad(arr: np.ndarray, k: int) -> np.ndarray:
    """Cut or NaN-pad the sample axis to ``k`` (batches of one variant may differ in length)."""
    if arr.shape[1] >= k:
        return arr[:, :k]
    pad = np.full((arr.shape[0], k - arr.shape[1], *arr.shape[2:]), np.nan)
    return np.concatenate([arr, pad], axis=1)


def describe_batch(scenario: Scenario, vi: int, runs: np.ndarray) -> str:
    """A batch in words for an error line: its variant's name and its runs."""
    first, last = int(runs[0]), int(runs[-1])
    which = f"run {first}" if len(runs) == 1 else f"runs {first}-{last}"
    if len(runs) > 1 and last - first + 1 != len(runs):
        which = "runs " + ", ".join(str(int(r)) for r in runs)
    return f"the batch of variant {scenario.variants[vi].name!r}, {which}"
