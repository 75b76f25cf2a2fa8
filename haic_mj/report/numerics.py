"""The numerics study's verdict: each physics setting against the reference, per cell.

docs/numerics.md declares the study and its margins; ``scenarios/numerics_arena.yaml``
runs it (``report.figures: [numerics]`` writes ``figures/numerics.md``). A *cell* is
everything but the numerics — the controller with its parameters (``controller_name``),
the disturbance class and level — and a *setting* the MuJoCo plant's ``timestep``,
``integrator``, ``solver_iterations`` and ``solver_tolerance``, both read from each
variant's resolved parameters, never from its name. Within a cell the attempts of two
settings are paired by ``(run, lap, goal)``: the same task, seed and noise draws.

A setting is equivalent to the reference (docs/numerics.md, "Margins") when its successes
differ by at most :data:`SUCCESS_PER_20` per 20 attempts and McNemar's p ≥ 0.05, and every
median in :data:`FLOORS` moved by at most twice today's move from the reference, or by the
floor where that is larger; and no run ends unhealthy that the reference does not.

Imports :mod:`haic_mj.report.data` and :mod:`haic_mj.stats`.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from haic_mj.report.data import fmt, scenario_variants
from haic_mj.stats import mcnemar

#: The settings, as the MJCF sets them when a key is left out (models/cody/cody.xml).
MJCF = {"timestep": 0.002, "integrator": "implicitfast", "solver_iterations": 100,
        "solver_tolerance": 1e-8}  # fmt: skip
#: The reference (1 ms) and today's setting (2 ms), both implicitfast.
REFERENCE = {**MJCF, "timestep": 0.001}
TODAY = dict(MJCF)
#: The smallest shift of a median each column is allowed, whatever today's shift is.
FLOORS = {"y_N": 1e-3, "t_reached": 0.1, "slip_left_peak": 0.01, "slip_right_peak": 0.01,
          "lateral_slip_peak": 0.005}  # fmt: skip
#: Successes may differ from the reference's by this many per 20 attempts.
SUCCESS_PER_20 = 1
ALPHA = 0.05
#: Rounding slack on a margin: t_reached moves in whole periods, so a shift of one period
#: is 0.1 s give or take the last bit of a float, and must meet a 0.1 s margin.
SLACK = 1e-9
#: Bootstrap resamples of a difference of medians (a fixed seed: the same table each time).
RESAMPLES = 2000


@dataclass(frozen=True)
class Verdict:
    """One setting against the reference in one cell."""

    cell: str
    setting: str
    n: int
    reached: int
    reached_ref: int
    p: float
    shifts: dict[str, float | None]
    intervals: dict[str, tuple[float, float] | None]
    two_sample_p: dict[str, float | None]
    margins: dict[str, float]
    unhealthy: int

    @property
    def breaks(self) -> list[str]:
        """What keeps the setting from equivalence here: ``success``, the columns whose
        median moved beyond its margin, ``health``; empty where it is equivalent."""
        limit = SUCCESS_PER_20 * max(1, round(self.n / 20))
        same_rate = abs(self.reached - self.reached_ref) <= limit and self.p >= ALPHA
        moved = [
            c for c, s in self.shifts.items() if s is not None and abs(s) > self.margins[c] + SLACK
        ]
        return [
            *([] if same_rate else ["success"]),
            *moved,
            *(["health"] if self.unhealthy else []),
        ]

    @property
    def equivalent(self) -> bool:
        return not self.breaks


def setting_of(variant: Any) -> dict[str, Any]:
    """The variant's numerics, the MJCF's where a key is left out."""
    plant = vars(variant.plant)
    return {k: plant.get(k) if plant.get(k) is not None else v for k, v in MJCF.items()}


def _label(setting: dict[str, Any]) -> str:
    return (f"{1000 * setting['timestep']:g} ms {setting['integrator']}, "
            f"{setting['solver_iterations']} it, tol {setting['solver_tolerance']:g}")  # fmt: skip


def _values(rows: list[dict], column: str) -> np.ndarray:
    """The column's values (|y_N| for ``y_N``: the offset's size), empty cells left out."""
    x = np.array([r[column] for r in rows if r.get(column) is not None], dtype=float)
    return np.abs(x) if column == "y_N" else x


def _median_shift(rows: list[dict], ref: list[dict], column: str) -> float | None:
    """Median of ``column`` over ``rows`` minus the reference's."""
    a, b = _values(rows, column), _values(ref, column)
    return float(np.median(a) - np.median(b)) if len(a) and len(b) else None


def shift_interval(rows: list[dict], ref: list[dict], column: str) -> tuple[float, float] | None:
    """A 95 % percentile-bootstrap interval of :func:`_median_shift` (both sides resampled,
    as two samples of replicate attempts); None with fewer than 2 values a side."""
    a, b = _values(rows, column), _values(ref, column)
    if len(a) < 2 or len(b) < 2:
        return None
    rng = np.random.default_rng(0)
    ma = np.median(rng.choice(a, (RESAMPLES, len(a))), axis=1)
    mb = np.median(rng.choice(b, (RESAMPLES, len(b))), axis=1)
    lo, hi = np.percentile(ma - mb, [2.5, 97.5])
    return float(lo), float(hi)


def mann_whitney(rows: list[dict], ref: list[dict], column: str) -> float | None:
    """The two-sided Mann–Whitney p of the column's two samples; None if a side is empty."""
    import scipy.stats  # about 1 s to import: only for this table

    a, b = _values(rows, column), _values(ref, column)
    if not len(a) or not len(b) or np.all(np.concatenate([a, b]) == a[0]):
        return None if not len(a) or not len(b) else 1.0
    return float(scipy.stats.mannwhitneyu(a, b, alternative="two-sided").pvalue)


def verdicts(rows: list[dict], summary: dict, path: Path | None = None) -> list[Verdict]:
    """Every non-reference setting of every cell against the cell's reference."""
    variants = scenario_variants(summary, path)
    cells: dict[str, dict[str, list[dict]]] = {}
    settings: dict[str, dict[str, Any]] = {}
    for name, v in variants.items():
        cell = " ".join(x for x in (v.controller_name, v.disturbance, v.level) if x)
        settings[name] = setting_of(v)
        cells.setdefault(cell, {})[name] = [r for r in rows if r["variant"] == name]
    out = []
    for cell, by_name in cells.items():
        ref = next((n for n in by_name if settings[n] == REFERENCE), None)
        today = next((n for n in by_name if settings[n] == TODAY), None)
        if ref is None:
            continue
        base = {_key(r): r for r in by_name[ref]}
        today_shift = {c: _median_shift(by_name[today], by_name[ref], c) if today else None
                       for c in FLOORS}  # fmt: skip
        margins = {c: max(FLOORS[c], 2 * abs(s or 0.0)) for c, s in today_shift.items()}
        for name, mine in by_name.items():
            if name == ref:
                continue
            paired = [(r, base[_key(r)]) for r in mine if _key(r) in base]
            test = mcnemar([bool(r["reached"]) for r, _ in paired],
                           [bool(b["reached"]) for _, b in paired])  # fmt: skip
            sick = sum(1 for r, b in paired if r["status"] != "ok" and b["status"] == "ok")
            theirs = by_name[ref]
            out.append(Verdict(cell, _label(settings[name]), len(paired),
                               sum(bool(r["reached"]) for r, _ in paired),
                               sum(bool(b["reached"]) for _, b in paired), test.pvalue,
                               {c: _median_shift(mine, theirs, c) for c in FLOORS},
                               {c: shift_interval(mine, theirs, c) for c in FLOORS},
                               {c: mann_whitney(mine, theirs, c) for c in FLOORS},
                               margins, sick))  # fmt: skip
    return out


def _key(row: dict) -> tuple:
    return (row["run"], row.get("lap"), row.get("goal"))


def numerics_table(found: list[Verdict]) -> str:
    """The verdicts as a Markdown table, reference 1 ms implicitfast, with the margins."""
    head = ["cell", "setting", "reached (ref)", "McNemar p (unit: attempt)",
            *[f"Δ median {c} [95 %] ≤ margin, Mann–Whitney p (attempts)" for c in FLOORS],
            "unhealthy", "equivalent"]  # fmt: skip
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for v in found:
        shifts = [_shift_cell(v, c) for c in FLOORS]
        reached = f"{v.reached}/{v.n} ({v.reached_ref})"
        cells = [v.cell, v.setting, reached, f"{v.p:.3g}", *shifts, str(v.unhealthy),
                 "yes" if v.equivalent else "**no**"]  # fmt: skip
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def setting_summary(found: list[Verdict]) -> str:
    """Per setting over every cell: the cells where it is equivalent, its goals reached
    against the reference's, and how many cells each criterion breaks (the table a verdict
    is read from when there are dozens of cells)."""
    lines = [
        "| setting | equivalent in | reached (reference) | cells broken by |",
        "|---|---|---|---|",
    ]
    for setting in dict.fromkeys(v.setting for v in found):
        mine = [v for v in found if v.setting == setting]
        counts = Counter(b for v in mine for b in v.breaks)
        broken = ", ".join(f"{b} {k}" for b, k in counts.items()) or "—"
        reached = f"{sum(v.reached for v in mine)}/{sum(v.n for v in mine)} "
        reached += f"({sum(v.reached_ref for v in mine)})"
        equivalent = f"{sum(v.equivalent for v in mine)} of {len(mine)} cells"
        lines.append(f"| {setting} | {equivalent} | {reached} | {broken} |")
    return "\n".join(lines)


def _shift_cell(v: Verdict, column: str) -> str:
    """``Δ [lo, hi] ≤ margin, p`` for one column of one verdict."""
    s, ci, p = v.shifts[column], v.intervals[column], v.two_sample_p[column]
    if s is None:
        return "–"
    band = f" [{fmt(ci[0])}, {fmt(ci[1])}]" if ci else ""
    tested = f", p {p:.2g}" if p is not None else ""
    return f"{fmt(s)}{band} ≤ {fmt(v.margins[column])}{tested}"


def numerics_figures(path: Path, rows: list[dict], summary: dict, out_dir: Path) -> list[Path]:
    """``figures/numerics.md``: the verdict table (no picture: the table is the result)."""
    found = verdicts(rows, summary, path)
    if not found:
        return []
    out = out_dir / "numerics.md"
    out.write_text(setting_summary(found) + "\n\n" + numerics_table(found) + "\n")
    return [out]
