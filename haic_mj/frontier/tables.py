"""The frontier table: frontier.csv, written by the search and read by ``haic-mj report``.

One row per (class, controller, level): the status of the search, the bracket (the
last magnitude that passed the level and the first that did not, from the mild end),
the interpolated estimate, the success rates at both bracket ends with their 95 %
Wilson intervals and why their seeds stopped (the interval excludes the level, or the
seed cap), whether a pass lies beyond the first failure (``non_monotone``), and the
rates of the same seeds run longer with the verdict they change (``time_limited``).

Imports :mod:`haic_mj.record` (its CSV writer), :mod:`haic_mj.stats`, the search and the
scenario's run lengths (:func:`haic_mj.scenario.frontier.run_length`); the
markdown table of ``haic-mj report`` is :func:`haic_mj.report.tables.frontier_markdown`.
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

from haic_mj import record
from haic_mj.frontier.search import (
    Axis,
    Bracket,
    Counts,
    brackets,
    rate,
    seeds_verdict,
    time_limited,
)
from haic_mj.scenario.frontier import run_length
from haic_mj.stats import wilson

COLUMNS = (
    "class", "controller", "level", "status", "m_pass", "m_fail", "estimate",
    "pass_successes", "pass_trials", "pass_rate", "pass_ci_low", "pass_ci_high", "pass_seeds",
    "fail_successes", "fail_trials", "fail_rate", "fail_ci_low", "fail_ci_high", "fail_seeds",
    "probes", "non_monotone", "timeout", "longer_timeout", "pass_longer_rate",
    "fail_longer_rate", "time_limited",
)  # fmt: skip
#: The columns that hold text, and those that hold true or false.
TEXT_COLUMNS = {"class", "controller", "status", "pass_seeds", "fail_seeds"}
FLAG_COLUMNS = {"non_monotone", "time_limited"}


def frontier_rows(scenario: Any, axes: dict[str, Axis], counts: dict, longer: dict) -> list[dict]:
    """Every (class, controller, level) of the search as a frontier.csv row: its bracket,
    both ends' rates, why their seeds stopped, and the time-limit check's verdict."""
    fr = scenario.model.frontier
    rows = []
    for cls, axis in axes.items():
        run_s, longer_s = run_length(fr, cls, scenario.model.stop.timeout)
        for v in scenario.variants:
            per: Counts = counts.get((v.name, cls), {})
            more: Counts = longer.get((v.name, cls), {})
            for b in brackets(axis, per, list(fr.levels)):
                rows.append({
                    "class": cls, "controller": v.name, "level": b.level, "status": b.status,
                    "m_pass": b.m_pass, "m_fail": b.m_fail, "estimate": b.estimate,
                    **_end("pass", per, b, fr.max_seeds), **_end("fail", per, b, fr.max_seeds),
                    "probes": len(per), "non_monotone": b.non_monotone,
                    "timeout": run_s, "longer_timeout": longer_s,
                    "pass_longer_rate": _rate(more, b.m_pass),
                    "fail_longer_rate": _rate(more, b.m_fail),
                    "time_limited": bool(time_limited(b, per, more)),
                })  # fmt: skip
    return rows


def _rate(per: Counts, m: float | None) -> float | None:
    return None if m is None or m not in per else rate(per[m])


def _end(which: str, per: Counts, b: Bracket, cap: int) -> dict:
    m = b.m_pass if which == "pass" else b.m_fail
    if m is None:
        keys = ("successes", "trials", "rate", "ci_low", "ci_high", "seeds")
        return dict.fromkeys((f"{which}_{k}" for k in keys), None)
    s, n = per[m]
    lo, hi = wilson(s, n) or (None, None)
    return {f"{which}_successes": s, f"{which}_trials": n, f"{which}_rate": s / n,
            f"{which}_ci_low": lo, f"{which}_ci_high": hi,
            f"{which}_seeds": seeds_verdict(per[m], b.level, cap)}  # fmt: skip


def searched_variant(round_variant: str) -> str:
    """The searched variant a round variant probes: its name without the probe
    (``class:magnitude``) and the run length (``timeout=<s>``, absent before run lengths
    were per class)."""
    base = round_variant.rsplit(" ", 1)[0]
    head, _, last = base.rpartition(" ")
    return head if head and last.startswith("timeout=") else base


def write_frontier_csv(path: Path, rows: list[dict]) -> None:
    record.atomic_write(path, record.csv_text(COLUMNS, rows))


def read_frontier_csv(path: Path) -> list[dict]:
    """frontier.csv back, numbers as floats (None for empty cells)."""
    with open(path, newline="") as f:
        rows = [{k: v if k in TEXT_COLUMNS else _value(k, v) for k, v in r.items()}
                for r in csv.DictReader(f)]  # fmt: skip
    return rows


def _value(column: str, text: str) -> float | bool | None:
    if column in FLAG_COLUMNS:
        return text == "true"
    return float(text) if text else None
