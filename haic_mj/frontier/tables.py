"""The frontier table: frontier.csv, written by the search and read by ``haic-mj report``.

One row per (class, controller, level): the status of the search, the bracket (the
last magnitude that passed the level and the first that did not, from the mild end),
the interpolated estimate, and the success rates at both bracket ends with their 95 %
Wilson intervals — with 8 seeds a probe's rate is uncertain by tens of per cent, and the
table says so.

Imports :mod:`haic_mj.record` (its CSV writer), :mod:`haic_mj.stats` and the search; the
markdown table of ``haic-mj report`` is :func:`haic_mj.report.tables.frontier_markdown`.
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

from haic_mj import record
from haic_mj.frontier.search import Axis, Counts, brackets
from haic_mj.stats import wilson

COLUMNS = (
    "class", "controller", "level", "status", "m_pass", "m_fail", "estimate",
    "pass_successes", "pass_trials", "pass_rate", "pass_ci_low", "pass_ci_high",
    "fail_successes", "fail_trials", "fail_rate", "fail_ci_low", "fail_ci_high", "probes",
    "non_monotone",
)  # fmt: skip


def frontier_rows(frontier: Any, axes: dict[str, Axis], counts: dict, variants) -> list[dict]:
    """Every (class, controller, level) of the search as a frontier.csv row."""
    rows = []
    for cls, axis in axes.items():
        for v in variants:
            per: Counts = counts.get((v.name, cls), {})
            for b in brackets(axis, per, list(frontier.levels)):
                rows.append({
                    "class": cls, "controller": v.name, "level": b.level, "status": b.status,
                    "m_pass": b.m_pass, "m_fail": b.m_fail, "estimate": b.estimate,
                    **_end("pass", per, b.m_pass), **_end("fail", per, b.m_fail),
                    "probes": len(per), "non_monotone": b.non_monotone,
                })  # fmt: skip
    return rows


def _end(which: str, per: Counts, m: float | None) -> dict:
    if m is None:
        return dict.fromkeys(
            (f"{which}_{k}" for k in ("successes", "trials", "rate", "ci_low", "ci_high")), None
        )
    s, n = per[m]
    lo, hi = wilson(s, n) or (None, None)
    return {f"{which}_successes": s, f"{which}_trials": n, f"{which}_rate": s / n,
            f"{which}_ci_low": lo, f"{which}_ci_high": hi}  # fmt: skip


def write_frontier_csv(path: Path, rows: list[dict]) -> None:
    record.atomic_write(path, record.csv_text(COLUMNS, rows))


def read_frontier_csv(path: Path) -> list[dict]:
    """frontier.csv back, numbers as floats (None for empty cells)."""
    text_cols = {"class", "controller", "status"}
    with open(path, newline="") as f:
        rows = [{k: v if k in text_cols else _value(k, v) for k, v in r.items()}
                for r in csv.DictReader(f)]  # fmt: skip
    return rows


def _value(column: str, text: str) -> float | bool | None:
    if column == "non_monotone":  # absent from a frontier.csv written before the scan
        return text == "true"
    return float(text) if text else None
