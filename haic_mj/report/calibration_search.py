"""A calibration search scored per trajectory: which points of a ``design:`` give the
thesis' chapter-5 counts, and by the thesis' mechanism.

``scenarios/thesis_calibration_search.yaml`` samples the plant and sensor keys with a
Sobol design and runs one lap of the arena at each point. Where
:mod:`haic_mj.report.calibration` asks of a grid point whether the totals look like the
thesis', a search point is scored per trajectory (:func:`score`: a summed two-sample
binomial G against the thesis' 10, 10, 1, 5, 10 of 10), must keep ε = 0.05 at 48/50
(:func:`feasible`), is flagged for the thesis' mechanism (:func:`mechanism`), ranked,
drawn (:func:`draw_search_map`) and followed by the scenarios that confirm and refine it
(:func:`refine_scenarios`). docs/calibration.md is the study.

Imports :mod:`haic_mj.report.calibration` (the grid points and failure signatures),
:mod:`haic_mj.report.data` and :mod:`haic_mj.plotting`.
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from scipy.stats import fisher_exact

from haic_mj.plotting import pyplot
from haic_mj.reader import read_record
from haic_mj.report.calibration import (
    CONFIRM,
    LARGE_EPS,
    LARGE_EPS_MIN,
    SMALL_EPS,
    THESIS_LAPS,
    THESIS_REACHED,
    TOP,
    GridPoint,
    attempts_of,
    grid_points,
    signature,
)
from haic_mj.report.data import fmt


def search_report(path: Path, rows: list[dict], summary: dict, out_dir: Path) -> list[Path]:
    """``report.figures: [calibration]`` for a search: :func:`search_figures` of its points."""
    return search_figures(path, grid_points(rows, summary, path), out_dir)


def trajectory_g(k: int, n: int, k_ref: int = 0, n_ref: int = THESIS_LAPS) -> float:
    """G = 2 Σ O ln(O/E) of the 2 × 2 table (reached, failed) × (model, thesis).

    The two-sample binomial log-likelihood ratio: twice how much more likely the counts
    are with a success probability of their own for the model and for the robot than with
    one shared by both. 0 for equal shares; it weighs each side by its own number of
    attempts, so 3 model attempts are compared with the thesis' 10 laps without scaling
    either count, and a thesis 10/10 against a model failure stays finite.
    """
    table = np.array([[k, n - k], [k_ref, n_ref - k_ref]], dtype=float)
    expected = table.sum(1, keepdims=True) * table.sum(0, keepdims=True) / table.sum()
    ratio = np.divide(table, expected, out=np.ones_like(table), where=table > 0)
    return float(2.0 * np.sum(table * np.log(ratio)))


def score(point: GridPoint) -> float:
    """Distance of ε = 0.005's per-trajectory counts to the thesis' (:data:`THESIS_REACHED`):
    Σ over traj-1..5 of :func:`trajectory_g`, a log-likelihood ratio with 5 degrees of
    freedom (χ²₅ for large counts); 0 is the thesis' own counts. inf with a trajectory
    not run."""
    cells = point.counts.get(SMALL_EPS, {})
    if set(cells) != set(THESIS_REACHED):
        return math.inf
    return sum((trajectory_g(cells[t][0], cells[t][1], k) for t, k in THESIS_REACHED.items()), 0.0)


def fisher_min(point: GridPoint) -> float:
    """The smallest per-trajectory Fisher exact p (model vs thesis, ε = 0.005)."""
    cells = point.counts.get(SMALL_EPS, {})
    ps = [fisher_exact([[k, n - k], [THESIS_REACHED[t], THESIS_LAPS - THESIS_REACHED[t]]])[1]
          for t, (k, n) in cells.items() if t in THESIS_REACHED]  # fmt: skip
    return float(min(ps, default=math.nan))


def feasible(point: GridPoint) -> bool:
    """ε = 0.05 reaches at least :data:`LARGE_EPS_MIN` of its goals (the thesis: 50/50)."""
    r, n = point.reached(LARGE_EPS)
    return bool(n) and r >= LARGE_EPS_MIN * n


def ranked(points: list[GridPoint]) -> list[GridPoint]:
    """Feasible points first, each group by :func:`score` (the design's order on ties)."""
    return sorted(points, key=lambda p: (not feasible(p), score(p)))


@dataclass
class Mechanism:
    """Per point, ε = 0.005's failed attempts that show the thesis' chain (5-2).

    From runs.csv: ``traj3`` failed traj-3 attempts whose θ did not settle (``settled``
    false), ``traj4`` failed traj-4 attempts right after a failed traj-3 of the same run
    and lap. From record.npz (None without it), their signals' last :data:`TAIL_S`
    seconds (:func:`signature`): ``traj3_n`` of those with median |θ| > 0.05 rad and n > ε
    (Figure 5-9), ``traj4_mu_r`` of those with μ_r off o_T (Figures 5-10, 5-11).
    """

    traj3: int = 0
    traj4: int = 0
    traj3_n: int | None = None
    traj4_mu_r: int | None = None

    def flag(self) -> str:
        """``yes`` (every part seen), ``chain?`` (runs.csv's parts, no record) or ``no``."""
        if not (self.traj3 and self.traj4):
            return "no"
        if self.traj3_n is None or self.traj4_mu_r is None:
            return "chain?"
        return "yes" if self.traj3_n and self.traj4_mu_r else "no"


def mechanism(point: GridPoint, rec: Any = None) -> Mechanism:
    """:class:`Mechanism` of ``point``'s ε = 0.005 attempts (``rec``: record.npz or None)."""
    rows = point.rows.get(SMALL_EPS, [])
    by_attempt = {(r["run"], r["lap"], r["goal"]): r for r in rows}
    failed3 = [r for r in rows if r["goal"] == 3 and not r["reached"] and not r["settled"]]
    lost3 = {k[:2] for k, r in by_attempt.items() if k[2] == 3 and not r["reached"]}
    after = [
        r for r in rows if r["goal"] == 4 and not r["reached"] and (r["run"], r["lap"]) in lost3
    ]
    out = Mechanism(len(failed3), len(after))
    name = point.names.get(SMALL_EPS)
    if rec is None or name is None or f"{name}/ctrl.n" not in rec:
        return out

    def signatures(traj: int, of: list[dict]) -> list[dict[str, Any]]:
        keys = {(r["run"], r["lap"]) for r in of}
        return [signature(a, SMALL_EPS) for a in attempts_of(rec, name, rows, traj)
                if (a.run, a.lap) in keys]  # fmt: skip

    out.traj3_n = sum(s["theta_unsettled"] and s["n_median"] > SMALL_EPS
                      for s in signatures(3, failed3))  # fmt: skip
    out.traj4_mu_r = sum(s["mu_r_off_o_T"] for s in signatures(4, after))
    return out


def search_table(points: list[GridPoint], rec: Any = None, top: int = TOP) -> str:
    """The ranked table of a search: its :data:`TOP` points (key values, ε = 0.05 reached,
    ε = 0.005 per trajectory, :func:`score`, the smallest Fisher p, the mechanism)."""
    order = ranked(points)
    keys = [k for k, _ in points[0].values]
    thesis = ", ".join(f"{k}" for k in THESIS_REACHED.values())
    head = ["rank", *keys, f"eps={LARGE_EPS}", *(f"t{t}" for t in THESIS_REACHED), "G",
            "min Fisher p", "traj-3 unsettled", "traj-4 after traj-3", "n > eps",
            "mu_r off o_T", "mechanism"]  # fmt: skip
    lines = [
        f"calibration search: {len(points)} points ranked by G = sum over traj-1..5 of the "
        f"two-sample binomial log-likelihood ratio of eps={SMALL_EPS}'s reached/attempts "
        f"against the thesis' {thesis} of {THESIS_LAPS} (0: the thesis' shares); first the "
        f"points where eps={LARGE_EPS} reaches >= {LARGE_EPS_MIN:.0%} (48/50), then the rest "
        "(x)",
        "",
        "| " + " | ".join(head) + " |",
        "|" + "---|" * len(head),
    ]
    flags = {id(p): mechanism(p, rec) for p in order}
    for i, p in enumerate(order[:top], 1):
        big, n_big = p.reached(LARGE_EPS)
        cells = p.counts.get(SMALL_EPS, {})
        m = flags[id(p)]
        lines.append("| " + " | ".join([
            str(i), *(fmt(v, ".4g") if isinstance(v, float) else str(v) for _, v in p.values),
            f"{big}/{n_big}" + ("" if feasible(p) else " (x)"),
            *(f"{cells[t][0]}/{cells[t][1]}" if t in cells else "-" for t in THESIS_REACHED),
            fmt(score(p), ".2f"), fmt(fisher_min(p), ".2g"), str(m.traj3), str(m.traj4),
            fmt(m.traj3_n, "d"), fmt(m.traj4_mu_r, "d"), m.flag(),
        ]) + " |")  # fmt: skip
    n_ok = sum(feasible(p) for p in points)
    seen = sum(m.flag() == "yes" for m in flags.values())
    chain = sum(m.flag() == "chain?" for m in flags.values())
    lines += ["", f"{n_ok} of {len(points)} points feasible (eps={LARGE_EPS} >= 48/50 "
              f"scaled); the mechanism at {seen}" + (f", runs.csv's part of it (no record.npz)"
              f" at {chain}" if chain else "")]  # fmt: skip
    return "\n".join(lines)


def draw_search_map(points: list[GridPoint], out: Path, top: int = CONFIRM) -> Path:
    """One panel per design key: each point's G against the key's value, feasible points
    coloured by ε = 0.005's goals reached, the others grey; the best ``top`` numbered."""
    plt = pyplot()
    keys = [k for k, _ in points[0].values]
    order = ranked(points)
    cols = min(4, len(keys))
    rows = -(-len(keys) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.4 * cols, 2.9 * rows), squeeze=False,
                             layout="constrained")  # fmt: skip
    ok = [p for p in points if feasible(p)]
    share = [p.reached(SMALL_EPS)[0] / max(p.reached(SMALL_EPS)[1], 1) for p in ok]
    image = None
    rest = [p for p in points if not feasible(p)]
    attempts = {t: c[1] for t, c in points[0].counts.get(SMALL_EPS, {}).items()}
    everything = sum(trajectory_g(n, n, THESIS_REACHED.get(t, 0)) for t, n in attempts.items())
    for ax, (i, key) in zip(axes.flat, enumerate(keys), strict=False):
        ax.axhline(everything, color="k", ls=":", lw=0.8, label="G of every goal reached")
        ax.scatter(*_xy(rest, i), c="0.75", marker="x", s=14, label="eps=0.05 < 48/50")
        image = ax.scatter(*_xy(ok, i), c=share, cmap="RdYlGn", vmin=0, vmax=1, s=22,
                           edgecolors="k", linewidths=0.4)  # fmt: skip
        best = [p for p in order[:top] if feasible(p)]
        for rank, (x, y) in enumerate(zip(*_xy(best, i), strict=True), 1):
            ax.annotate(str(rank), (x, y), fontsize=8, xytext=(3, 3), textcoords="offset points")
        ax.set_xlabel(key)
        ax.set_ylabel("G (0 = thesis)")
    for ax in list(axes.flat)[len(keys) :]:
        ax.axis("off")
    if image is not None:
        fig.colorbar(image, ax=axes, shrink=0.8, label=f"eps={SMALL_EPS}: share of goals reached")
    axes.flat[0].legend(fontsize=7, loc="upper right")
    fig.suptitle(f"Calibration search: {len(points)} points, G against each key (capped at "
                 f"{G_CAP:g}); numbers: the best {top} feasible points", fontsize=9)  # fmt: skip
    fig.savefig(out, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return out


#: The map's G axis ends here: a point far from the thesis is far, however far.
G_CAP = 60.0


def _xy(points: list[GridPoint], i: int) -> tuple[list[Any], list[float]]:
    """The map's coordinates: key ``i``'s value and G (capped at :data:`G_CAP`)."""
    return [p.values[i][1] for p in points], [min(score(p), G_CAP) for p in points]


#: What a confirm run's report draws: its ranked table and the thesis' figures 5-5, 5-7..5-11.
CONFIRM_FIGURES = ["calibration", "thesis"]


def refine_scenarios(path: Path, points: list[GridPoint], out_dir: Path) -> list[Path]:
    """The two runs that follow a search, as scenarios of their own (``haic-mj run FILE``).

    * ``calibration_confirm.yaml``: the :data:`CONFIRM` best points (:func:`ranked`) over the
      thesis' 10 laps, one run each, both ε, recorded every period (``only:`` names their
      variants, so the design and its names are the search's own), its report drawing
      the thesis' figures too (``thesis``);
    * ``calibration_refine.yaml``: a 32-point Sobol design over each key's range cut to an
      eighth of it around the best point (within the search's range), 3 laps × 3 seeds.
    """
    raw = yaml.safe_load((Path(path) / "scenario.yaml").read_text())
    best = ranked(points)[:CONFIRM]  # feasible ones first
    base = raw.get("name") or Path(path).name
    names = [p.names[e] for p in best for e in (LARGE_EPS, SMALL_EPS) if e in p.names]
    confirm = {**raw, "name": f"{base}_confirm", "laps": 10, "repeats": 1,
               "record": {"enabled": True, "every": 1}, "only": names,
               "report": {**raw.get("report", {}), "figures": CONFIRM_FIGURES}}  # fmt: skip
    spans = raw["design"]["keys"]
    at = [v for _, v in best[0].values[-len(spans) :]]  # the design's keys come last
    around = {k: _around(v, spans[k]) for k, v in zip(spans, at, strict=True)}
    design = {**raw["design"], "type": "sobol", "points": 32, "keys": around}
    refine = {**raw, "name": f"{base}_refine", "laps": 3, "repeats": 3, "design": design}
    for scenario in (confirm, refine):
        scenario["description"] = f"{scenario['name']}: from the search in {path}"
    files = (out_dir / "calibration_confirm.yaml", out_dir / "calibration_refine.yaml")
    for file, scenario in zip(files, (confirm, refine), strict=True):
        file.write_text(yaml.safe_dump(scenario, sort_keys=False))
    return list(files)


def _around(value: float, span: list[float]) -> list[float]:
    """An eighth of ``span`` centred on ``value``, kept within ``span``."""
    lo, hi = float(span[0]), float(span[1])
    half = (hi - lo) / 16
    return [max(lo, value - half), min(hi, value + half)]


def search_figures(path: Path, points: list[GridPoint], out_dir: Path) -> list[Path]:
    """A search's ranked table (``calibration.md``), its map and the refine scenarios, over
    the points both ε have run (a search cut short has a last point half run)."""
    points = [p for p in points if {LARGE_EPS, SMALL_EPS} <= set(p.counts)]
    if not points:
        return []
    recorded = (Path(path) / "record.npz").exists()
    with read_record(path) if recorded else contextlib.nullcontext() as rec:
        text = search_table(points, rec)
    table = out_dir / "calibration.md"
    table.write_text(text + "\n")
    return [draw_search_map(points, out_dir / "calibration_map.png"), table,
            *refine_scenarios(path, points, out_dir)]  # fmt: skip
