"""The robustness suite's verdicts across cells: the declared comparison, and rliable's views.

The unit is the seed. A seed is one drawn task (start, disturbance draws, noise) that every
controller and every cell of the suite sees (common random numbers), so two controllers
are compared seed by seed, and the cells of one seed are not independent: one hard start
is hard in every cell. Hence:

* the **primary comparison** (``report.primary: [challenger, baseline]``, declared in the
  scenario before the run) is the only one with a headline. Per cell: the paired
  success-rate difference with Newcombe's interval and McNemar's exact test; the median
  paired difference in final error, time to reach and J with its paired-bootstrap interval
  and the Wilcoxon signed-rank test, on the seeds where both have the quantity; p-values
  Holm-adjusted over the cells. Pooled over cells: the mean (success) or median
  (metrics) of every pair, with a bootstrap that resamples seeds whole, each seed's cells
  together, and the Wilcoxon test on each seed's mean difference (n = seeds);
* the **aggregate views** of Agarwal et al. 2021 (the ``rliable`` package), for every
  pair of controllers: the probability that the row's controller succeeds where the
  column's does not on a random run of a random cell, P(X > Y), with rliable's stratified
  bootstrap (strata = cells), and the performance profile, the fraction of cells whose
  success rate is at least τ, with its stratified-bootstrap band. rliable's estimators
  compare the two controllers' runs as independent samples, so their intervals ignore the
  pairing by seed and are the wider for it: they describe; the primary comparison tests.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from haic_mj.report.cells import markdown_table, number_format, rate_cell
from haic_mj.report.data import fmt
from haic_mj.stats import (
    BOOTSTRAP_RESAMPLES,
    Effect,
    holm,
    mcnemar,
    paired_bootstrap,
    paired_rate_difference,
    performance_profile,
    probability_of_improvement,
    profile_band,
    seed_pooled,
    wilcoxon,
)


def final_error(r: dict) -> float:
    """The final distance to the goal in the goal frame, √(x_end² + y_end²)."""
    return float(np.hypot(r.get("x_end", r["x_N"]), r.get("y_end", r["y_N"])))


#: What a run scores, per quantity: success 1/0, and the metrics (lower is better).
QUANTITIES: dict[str, Callable[[dict], float | None]] = {
    "success": lambda r: float(bool(r["reached"])),
    "final |xy| error [m]": final_error,
    "t_reached [s]": lambda r: r["t_reached"] if r["reached"] else None,
    "J": lambda r: r.get("J"),
}

#: τ of the performance profile's figure (exact fractions: a rate 19/20 is τ = 19/20).
TAUS = tuple(i / 20 for i in range(21))
#: τ the profile's table shows.
TABLE_TAUS = (0.5, 0.8, 0.9, 0.95, 1.0)

Cell = tuple[str, str]


def seed_rows(rows: list[dict]) -> dict[tuple[str, Cell], dict[int, dict]]:
    """``{(controller, (disturbance, level)): {seed: row}}`` (the run index is the seed)."""
    out: dict[tuple[str, Cell], dict[int, dict]] = {}
    for r in rows:
        out.setdefault((r["controller"], (r["disturbance"], r["level"])), {})[int(r["run"])] = r
    return out


def _matrix(by: dict, ctrl: str, cells: list[Cell], seeds: list[int], q: str) -> np.ndarray:
    """Quantity ``q`` of ``ctrl`` as a seeds × cells array, NaN where there is none."""
    score = QUANTITIES[q]

    def value(r: dict | None) -> float:
        v = None if r is None else score(r)
        return np.nan if v is None else float(v)

    return np.array([[value(by[(ctrl, k)].get(s)) for k in cells] for s in seeds], dtype=float)


# ------------------------------------------------------------------ the primary comparison


def primary_section(rows: list[dict], primary: list[str], keys: list[Cell]) -> list[str]:
    """The declared comparison's tables over the suite's cells ``keys``: pooled effect
    sizes, then per cell."""
    x, y = primary
    by = seed_rows(rows)
    cells = [k for k in keys if (x, k) in by and (y, k) in by]
    title = f"primary comparison (declared in the scenario before the run): {x} against {y}"
    if not cells:
        return [title, "", "no cell ran both controllers", ""]
    seeds = sorted({s for k in cells for c in (x, y) for s in by[(c, k)]})
    d = {q: _matrix(by, x, cells, seeds, q) - _matrix(by, y, cells, seeds, q) for q in QUANTITIES}
    d = {q: v for q, v in d.items() if np.isfinite(v).any() or q != "J"}  # J: where recorded
    return [
        title, "",
        f"unit: the seed, one drawn task that both controllers and all {len(cells)} cells "
        f"share; {len(seeds)} seeds. difference = {x} minus {y}: above 0, {x} succeeds more "
        "often; below 0, its error, time or J is lower.", "",
        markdown_table(("pooled over cells", "difference [95 % CI]", "seeds", "pairs",
                        "Wilcoxon p"), [_pooled_row(q, v) for q, v in d.items()]), "",
        "pooled: success as the mean of every (seed, cell) pair's difference in percentage "
        "points, a metric as their median; 95 % interval: percentile bootstrap that resamples "
        f"seeds whole, each seed's cells together ({BOOTSTRAP_RESAMPLES} resamples, fixed "
        "seed); Wilcoxon: signed-rank test, two-sided, of each seed's mean difference over "
        "its cells (n = seeds); pairs: the (seed, cell) pairs where both have the quantity.",
        "", *_per_cell_success(by, x, y, cells), *_per_cell_metrics(d, cells),
    ]  # fmt: skip


def _pooled_row(q: str, d: np.ndarray) -> tuple[str, ...]:
    scale = 100.0 if q == "success" else 1.0
    e = seed_pooled(d * scale, "mean" if q == "success" else "median")
    means = [float(np.nanmean(r)) for r in d if np.isfinite(r).any()]
    p = wilcoxon(means, [0.0] * len(means)).pvalue if means else None
    name = "success rate [pp]" if q == "success" else q
    pairs = int(np.isfinite(d).sum())
    return (name, _agree(d) or _effect(e), str(len(means)), str(pairs), fmt(p, ".2g"))


def _agree(d: np.ndarray) -> str:
    """Where every pair differs alike (all ties: by 0), says so: resampling them gives no
    width, and a bare zero-width interval would read as a measured certainty."""
    d = np.asarray(d, dtype=float)
    d = d[np.isfinite(d)]
    if d.size < 2 or np.ptp(d) > 0:
        return ""
    return f"{fmt(d[0], '+' + number_format(d[0])) if d[0] else '0'} (all {d.size} pairs alike)"


def _effect(e: Effect | None, bootstrap: bool = True) -> str:
    """``+1.2 [-0.5, 3.0]``; without pairs ``-``; a bootstrap of one seed has no interval."""
    if e is None:
        return "-"
    spec = "+" + number_format(max(abs(e.estimate), *map(abs, e.ci)))
    if bootstrap and e.n < 2:
        return f"{fmt(e.estimate, spec)} (1 seed: no interval)"
    return f"{fmt(e.estimate, spec)} [{fmt(e.ci[0], spec)}, {fmt(e.ci[1], spec)}]"


def _name(cell: Cell) -> str:
    return cell[0] if cell[1] == "none" else f"{cell[0]} {cell[1]}"


def _per_cell_success(by: dict, x: str, y: str, cells: list[Cell]) -> list[str]:
    rows, pvalues = [], []
    for k in cells:
        sx, sy = by[(x, k)], by[(y, k)]
        seeds = sorted(sx.keys() & sy.keys())
        a, b = [bool(sx[s]["reached"]) for s in seeds], [bool(sy[s]["reached"]) for s in seeds]
        test, diff = mcnemar(a, b), paired_rate_difference(a, b)
        pvalues.append(test.pvalue)
        pp = diff and Effect(100 * diff.estimate, (100 * diff.ci[0], 100 * diff.ci[1]), diff.n)
        rows.append([_name(k), str(len(seeds)), rate_cell(sum(a), len(a)),
                     rate_cell(sum(b), len(b)), _effect(pp, bootstrap=False), test.note,
                     f"{test.pvalue:.2g}"])  # fmt: skip
    for r, adjusted in zip(rows, holm(pvalues), strict=True):
        r.append(f"{adjusted:.2g}")
    head = ("cell", "seeds", x, y, "difference [pp]", "McNemar", "p", "Holm p")
    return [
        "primary comparison per cell: success", "", markdown_table(head, rows), "",
        "rates: 95 % Wilson interval in %; difference: paired, in percentage points, with "
        "Newcombe's 95 % interval (method 10, for paired rates); McNemar: exact, two-sided, "
        "on the discordant seeds (n = seeds both ran); Holm p: adjusted over the "
        f"{len(cells)} cells.", "",
    ]  # fmt: skip


def _per_cell_metrics(d: dict[str, np.ndarray], cells: list[Cell]) -> list[str]:
    metrics = [q for q in d if q != "success"]
    columns = {}
    for q in metrics:
        tests, effects = [], []
        for m in range(len(cells)):
            col = list(d[q][:, m])
            tests.append(wilcoxon(col, [0.0] * len(col)))
            effects.append(paired_bootstrap(col, [0.0] * len(col)))
        adjusted = holm([t.pvalue for t in tests])
        columns[q] = [
            f"{_agree(d[q][:, m]) or _effect(e)}, p {p:.2g}, n {t.n}" if e else "- (n 0)"
            for m, (e, t, p) in enumerate(zip(effects, tests, adjusted, strict=True))
        ]
    body = [(_name(k), *(columns[q][m] for q in metrics)) for m, k in enumerate(cells)]
    return [
        "primary comparison per cell: median paired difference", "",
        markdown_table(("cell", *metrics), body), "",
        "median of the paired differences [95 % paired-bootstrap interval, seeds resampled, "
        f"{BOOTSTRAP_RESAMPLES} resamples, fixed seed]; p: Wilcoxon signed-rank, two-sided, "
        f"Holm-adjusted over the {len(cells)} cells; n: the seeds where both have the "
        "quantity (t_reached: both reached the goal).", "",
    ]  # fmt: skip


# ------------------------------------------------------------------- rliable's aggregates


@dataclass(frozen=True)
class Aggregates:
    """P(X > Y) for every ordered pair, and each controller's performance profile."""

    ctrls: list[str]
    #: the cells every controller ran: rliable's tasks, the bootstrap's strata
    cells: list[Cell]
    improvement: dict[tuple[str, str], Effect]
    #: per controller: the profile at :data:`TAUS`, and its band's lower and upper bounds
    profile: dict[str, tuple[list[float], list[float], list[float]]]


def aggregates(rows: list[dict], keys: list[Cell]) -> Aggregates:
    """rliable's views on success (1 or 0 per run) over the cells of ``keys`` that every
    controller ran."""
    by = seed_rows(rows)
    ctrls = list(dict.fromkeys(r["controller"] for r in rows))
    cells = [k for k in keys if all((c, k) in by for c in ctrls)]
    runs = {c: [[float(bool(r["reached"])) for r in by[(c, k)].values()] for k in cells]
            for c in ctrls}  # fmt: skip
    improvement = {}
    for i, a in enumerate(ctrls if cells else []):
        for b in ctrls[i + 1 :]:  # P(Y > X) = 1 - P(X > Y): ties count half on both sides
            e = improvement[(a, b)] = probability_of_improvement(runs[a], runs[b])
            improvement[(b, a)] = Effect(1 - e.estimate, (1 - e.ci[1], 1 - e.ci[0]), e.n)
    profile = {}
    for c in ctrls:
        rates = [float(np.mean(x)) for x in runs[c]]
        profile[c] = (performance_profile(rates, TAUS), *profile_band(runs[c], TAUS))
    return Aggregates(ctrls, cells, improvement, profile)


def aggregate_section(rows: list[dict], keys: list[Cell]) -> list[str]:
    """The P(X > Y) matrix and the performance profile's table, each with its legend."""
    agg = aggregates(rows, keys)
    if len(agg.ctrls) < 2 or not agg.cells:
        return []
    n = len(agg.cells)
    cells = f"{n} cell{'' if n == 1 else 's'}"
    poi = [(a, *("-" if a == b else _interval(agg.improvement[(a, b)]) for b in agg.ctrls))
           for a in agg.ctrls]  # fmt: skip
    cols = [TAUS.index(t) for t in TABLE_TAUS]
    prof = [(c, *(_interval(Effect(p[j], (lo[j], hi[j]), n)) for j in cols))
            for c, (p, lo, hi) in agg.profile.items()]  # fmt: skip
    return [
        f"aggregate over the {cells} every controller ran (Agarwal et al. 2021, rliable): "
        "P(row > column), the probability that the row's controller succeeds where the "
        "column's fails on a random run of a random cell (ties count half; 0.5: no "
        "difference)", "", markdown_table(("P(row > column)", *agg.ctrls), poi), "",
        "per cell the Mann-Whitney probability over every pair of the two controllers' runs, "
        f"averaged over the {cells} (n = cells); [a, b]: 95 % stratified-bootstrap "
        "interval, runs resampled within each cell, each controller's apart (rliable's "
        f"StratifiedIndependentBootstrap, {BOOTSTRAP_RESAMPLES} resamples, fixed seed). "
        "rliable treats the two controllers' runs as independent samples, so the interval "
        "ignores the pairing by seed and is conservative; it describes, and no difference "
        "here is a finding unless the primary comparison tests it. A zero-width interval "
        "means every resample agrees (say, 0 of n against 0 of n), not certainty.", "",
        f"performance profile: the fraction of the {cells} whose success rate is at "
        "least τ", "", markdown_table(("controller", *(f"τ = {t:g}" for t in TABLE_TAUS)), prof),
        "", "[a, b]: 95 % stratified-bootstrap band (runs resampled within each cell, "
        f"{BOOTSTRAP_RESAMPLES} resamples, fixed seed; rliable's performance profile of "
        "average scores, counting rate ≥ τ where rliable counts > τ); n = cells; "
        "figures/aggregates.png draws it for τ in steps of 0.05.", "",
    ]  # fmt: skip


def _interval(e: Effect) -> str:
    return f"{e.estimate:.2f} [{e.ci[0]:.2f}, {e.ci[1]:.2f}]"
