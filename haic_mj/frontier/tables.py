"""The frontier table: frontier.csv, and the markdown table ``haic-mj report`` prints.

One row per (class, controller, level): the status of the search, the bracket (the
last magnitude that passed the level and the first that did not, from the mild end),
the interpolated estimate, and the success rates at both bracket ends with their 95 %
Wilson intervals — with 8 seeds a probe's rate is uncertain by tens of per cent, and the
table says so.

Imports :mod:`haic_mj.record` (its CSV writer), :mod:`haic_mj.stats` and the search.
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

from haic_mj.frontier.search import Axis, Counts, brackets

COLUMNS = (
    "class", "controller", "level", "status", "m_pass", "m_fail", "estimate",
    "pass_successes", "pass_trials", "pass_rate", "pass_ci_low", "pass_ci_high",
    "fail_successes", "fail_trials", "fail_rate", "fail_ci_low", "fail_ci_high", "probes",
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
                    "probes": len(per),
                })  # fmt: skip
    return rows


def _end(which: str, per: Counts, m: float | None) -> dict:
    from haic_mj.stats import wilson

    if m is None:
        return dict.fromkeys(
            (f"{which}_{k}" for k in ("successes", "trials", "rate", "ci_low", "ci_high")), None
        )
    s, n = per[m]
    lo, hi = wilson(s, n) or (None, None)
    return {f"{which}_successes": s, f"{which}_trials": n, f"{which}_rate": s / n,
            f"{which}_ci_low": lo, f"{which}_ci_high": hi}  # fmt: skip


def write_frontier_csv(path: Path, rows: list[dict]) -> None:
    from haic_mj.record import atomic_write, csv_text

    atomic_write(path, csv_text(COLUMNS, rows))


def read_frontier_csv(path: Path) -> list[dict]:
    """frontier.csv back, numbers as floats (None for empty cells)."""
    text_cols = {"class", "controller", "status"}
    with open(path, newline="") as f:
        return [{k: v if k in text_cols else (float(v) if v else None) for k, v in r.items()}
                for r in csv.DictReader(f)]  # fmt: skip


def _g(x: float | None) -> str:
    return "-" if x is None else f"{x:.3g}"


def cell(r: dict, ranges: dict[str, tuple[float, float]] | None = None) -> str:
    """One level's frontier in a few characters: ``0.31 [0.25, 0.38]``, or beyond the range."""
    st = r["status"]
    if st == "above":
        return f"beyond range (passes at {_g(r['m_pass'])})"
    if st == "below":
        return f"fails at the mild end ({_g(r['m_fail'])})"
    text = f"{_g(r['estimate'])} [{_g(r['m_pass'])}, {_g(r['m_fail'])}]"
    return text + (" (probe budget)" if st == "max_probes" else "")


def frontier_markdown(rows: list[dict]) -> str:
    """The markdown table: per class and controller, each level's frontier and bracket."""
    from haic_mj.report.cells import markdown_table

    levels = sorted({r["level"] for r in rows}, reverse=True)
    head = ["class", "controller", *[f"success < {100 * lv:g} %" for lv in levels], "probes"]
    body = []
    keys: list[tuple[str, str]] = []
    for r in rows:
        if (r["class"], r["controller"]) not in keys:
            keys.append((r["class"], r["controller"]))
    for cls, ctrl in keys:
        mine = {r["level"]: r for r in rows if r["class"] == cls and r["controller"] == ctrl}
        cells = [cell(mine[lv]) for lv in levels]
        probes = int(next(iter(mine.values()))["probes"] or 0)
        body.append([cls, ctrl, *cells, str(probes)])
    note = ("magnitude at which the success rate falls below each level: the interpolated "
            "estimate [last probe that passed, first that failed]; the rates and their "
            "Wilson intervals at both ends are in frontier.csv")  # fmt: skip
    return note + "\n\n" + markdown_table(head, body, left=2)
