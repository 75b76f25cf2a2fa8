"""The robustness suite's tables: success, time to reach and final error per controller.

One row per disturbance class and level, one column per controller. A success rate is
shown with its Wilson interval; within a row the highest rate is bold and a rate that is
significantly below it is marked ``↓``. Every controller of a row ran the same seeds, and
a seed fixes the run's task and every random draw (common random numbers), so the design
is paired: the test is McNemar's exact test on the seeds where exactly one of the two
succeeded, the row's p-values Holm-adjusted, adjusted p < 0.05. (Fisher's test would
treat the two controllers' runs as independent samples and waste the pairing.) Picking
the best after seeing the row and testing the rest against it is a family of
comparisons, which is what the correction is for. The medians (time to reach, final
error) carry bootstrap intervals and no marks.

Where the runs record it, a second success table judges by the thesis' rule (y left
out): the difference between the two is what a y offset does to a verdict.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from haic_mj.report.aggregates import aggregate_section, final_error, primary_section
from haic_mj.report.cells import markdown_table, median_cell, median_of, rate_cell
from haic_mj.stats import holm, mcnemar, sign_test

#: The robustness suite's levels, in the order its table lists them.
LEVELS = ("none", "mild", "medium", "hard")

#: Below this success rate at level ``medium`` a controller's shortfall is listed,
#: wherever some controller succeeds.
MEDIUM_SUCCESS = 0.95

#: The significance level of the ``↓`` mark (after Holm's correction within a row).
ALPHA = 0.05


class RobustnessCell(NamedTuple):
    """One controller × disturbance × level: its runs, reached, and the two medians."""

    rate: float
    t_reached: float | None
    error: float
    reached: int
    runs: int
    t_reached_ci: tuple[float, float] | None
    error_ci: tuple[float, float] | None
    #: Success per seed (run index): what the paired test pairs.
    by_run: dict[int, bool]
    #: Success per seed by the thesis' y-free rule; empty where runs.csv has none.
    thesis_by_run: dict[int, bool]


def robustness_matrix(rows: list[dict]) -> dict[tuple[str, str, str], RobustnessCell]:
    """``{(controller, disturbance, level): RobustnessCell}`` from runs.csv's rows.

    Success: the run *reached* its goal (the stop rule's tolerance held at the end); the
    time is the median t_reached of the runs that reached; the error is the final
    distance in the goal frame, √(x_end² + y_end²), over every run.
    """
    cells: dict[tuple[str, str, str], list[dict]] = {}
    for r in rows:
        cells.setdefault((r["controller"], r["disturbance"], r["level"]), []).append(r)
    out = {}
    for key, rs in cells.items():
        t, t_ci = median_of([r["t_reached"] for r in rs if r["reached"]])
        e, e_ci = median_of([final_error(r) for r in rs])
        reached = sum(bool(r["reached"]) for r in rs)
        thesis = {int(r["run"]): bool(r["reached_thesis_rule"]) for r in rs
                  if r.get("reached_thesis_rule") is not None}  # fmt: skip
        by_run = {int(r["run"]): bool(r["reached"]) for r in rs}
        out[key] = RobustnessCell(reached / len(rs), t, float(e if e is not None else np.nan),
                                  reached, len(rs), t_ci, e_ci, by_run, thesis)  # fmt: skip
    return out


def paired(x: dict[int, bool], y: dict[int, bool]) -> tuple[list[bool], list[bool]]:
    """Two controllers' successes on the seeds both ran, in seed order."""
    seeds = sorted(x.keys() & y.keys())
    return [x[s] for s in seeds], [y[s] for s in seeds]


def row_marks(cells: dict[str, RobustnessCell]) -> dict[str, str]:
    """Per controller of one row: ``best`` (the highest rate, where rates differ),
    ``worse`` (significantly below the best: McNemar's exact test on the seeds both ran,
    Holm over the row) or ``""``.
    """
    marks = dict.fromkeys(cells, "")
    if len({c.rate for c in cells.values()}) < 2:
        return marks
    best = max(cells, key=lambda c: (cells[c].rate, cells[c].runs))
    b = cells[best]
    others = [c for c in cells if c != best]
    p = [mcnemar(*paired(cells[c].by_run, b.by_run)).pvalue for c in others]
    for c, adjusted in zip(others, holm(p), strict=True):
        if adjusted < ALPHA and cells[c].rate < b.rate:
            marks[c] = "worse"
    for c, cell in cells.items():
        if cell.rate == b.rate:
            marks[c] = "best"
    return marks


def suite_keys(rows: list[dict]) -> list[tuple[str, str]]:
    """The suite's cells (disturbance, level) in table order: classes as they come, levels
    in :data:`LEVELS` order."""
    have = {(r["disturbance"], r["level"]) for r in rows}
    return [(d, lv) for d in dict.fromkeys(r["disturbance"] for r in rows) for lv in LEVELS
            if (d, lv) in have]  # fmt: skip


def robustness_table(
    rows: list[dict], wall_s: float | None = None, primary: list[str] | None = None
) -> str:
    """Three tables (success rate, median t_reached, median final error), the legend, and
    for every controller the classes where it succeeds in fewer than 95 % of the
    medium-level runs although some controller succeeds there; then the scenario's
    ``primary`` comparison ([challenger, baseline]) with its effect sizes, and the
    aggregate views across cells (``report.aggregates``).
    """
    m = robustness_matrix(rows)
    ctrls = list(dict.fromkeys(r["controller"] for r in rows))
    keys = suite_keys(rows)
    head = ("class / level", *ctrls)
    success, times, errors = [], [], []
    for d, lv in keys:
        row = {c: m[(c, d, lv)] for c in ctrls if (c, d, lv) in m}
        marks = row_marks(row)
        name = d if lv == "none" else f"{d} {lv}"
        success.append((name, *(_rate(row.get(c), marks.get(c, "")) for c in ctrls)))
        times.append((name, *(_median(row.get(c), "t", ".1f") for c in ctrls)))
        errors.append((name, *(_median(row.get(c), "error", ".3f") for c in ctrls)))
    lines = [
        "robustness: success rate (runs that reached the goal)", "",
        markdown_table(head, success), "", _legend(m), "",
        *_thesis_rule_table(m, ctrls, keys, head),
        "robustness: median t_reached [s] (runs that reached)", "", markdown_table(head, times),
        "", "robustness: median final |xy| error [m] (every run)", "",
        markdown_table(head, errors), "",
        "medians: 95 % percentile-bootstrap interval (2000 resamples, fixed seed); "
        "not tested for differences, so not marked", "",
    ]  # fmt: skip
    dists = list(dict.fromkeys(d for d, _ in keys))
    lines += [_medium_shortfall(m, c, ctrls, dists) for c in ctrls]
    lines += ["", *(primary_section(rows, primary, keys) if primary else [])]
    lines += aggregate_section(rows, keys)
    if wall_s is not None:
        lines.append(f"suite wall time: {wall_s:.1f} s")
    return "\n".join(lines)


def _rate(cell: RobustnessCell | None, mark: str) -> str:
    if cell is None:
        return "-"
    text = rate_cell(cell.reached, cell.runs)
    return {"best": f"**{text}**", "worse": f"{text} ↓"}.get(mark, text)


def _median(cell: RobustnessCell | None, which: str, spec: str) -> str:
    if cell is None:
        return "-"
    if which == "t":
        return median_cell(cell.t_reached, cell.t_reached_ci, spec)
    return median_cell(cell.error, cell.error_ci, spec)


def _legend(m: dict[tuple[str, str, str], RobustnessCell]) -> str:
    """What the marks and brackets mean, and how many runs a cell holds."""
    if not m:
        return "no runs"
    runs = sorted({c.runs for c in m.values()})
    n = f"{runs[0]}" if len(runs) == 1 else f"{runs[0]}–{runs[-1]}"
    text = (
        f"{n} run{'' if runs == [1] else 's'} per cell, one per seed. [a, b]: 95 % Wilson "
        "interval, in %. **bold**: the row's highest success rate (where the row's rates "
        "differ). ↓: significantly below the row's best: McNemar's exact test, two-sided, "
        "on the seeds where one of the two succeeded and the other failed (each seed is the "
        "same task for every controller; unit: runs, n = the seeds both ran), p-values "
        f"Holm-adjusted over the row's comparisons, adjusted p < {ALPHA}."
    )
    smallest = sign_test(runs[-1], 0)  # every seed discordant, all one way
    if smallest >= ALPHA:
        text += (
            f" With {runs[-1]} runs per cell even 100 % against 0 % gives p = {smallest:.2g}: "
            "no difference can be marked; more seeds (repeats) are needed."
        )
    return text


def _thesis_rule_table(m: dict, ctrls: list[str], keys: list, head: tuple) -> list[str]:
    """The success table by the thesis' y-free rule, where the runs record it."""
    if not any(c.thesis_by_run for c in m.values()):
        return []
    rows = []
    for d, lv in keys:
        name = d if lv == "none" else f"{d} {lv}"
        cells = [m.get((c, d, lv)) for c in ctrls]
        rows.append((name, *("-" if c is None else rate_cell(sum(c.thesis_by_run.values()),
                                                             len(c.thesis_by_run))
                             for c in cells)))  # fmt: skip
    return [
        "robustness: success by the thesis rule (|x|, θ, v, ω within tolerance; y left "
        "out, as the thesis judged convergence)", "", markdown_table(head, rows), "",
    ]  # fmt: skip


def _medium_shortfall(m: dict, c: str, ctrls: list[str], dists: list[str]) -> str:
    """One line: where controller ``c`` falls below 95 % at medium while another succeeds."""
    short = []
    for d in dists:
        cell = m.get((c, d, "medium"))
        best = max((m[(o, d, "medium")].rate for o in ctrls if (o, d, "medium") in m), default=0)
        if cell is not None and best > 0 and cell.rate < MEDIUM_SUCCESS:
            short.append(f"{d} ({100 * cell.rate:.0f}%, best {100 * best:.0f}%)")
    return f"{c} below 95 % at medium where some controller succeeds: " + (
        ", ".join(short) if short else "none"
    )
