"""The calibration map: where on a plant grid the thesis' chapter-5 outcome holds.

The thesis (5-2) ran Algorithm 2 on Cody: ε = 0.05 reached 50/50 goals, ε = 0.005 36/50,
its failures in traj-3 (9 of 10 laps) and traj-4 (5 of 10).
``scenarios/thesis_calibration.yaml`` runs the arena over a grid of the plant's physical
keys (``grid: plant.<key>``); this module groups its runs.csv rows by grid point and ε
(both read from each variant's resolved parameters, never from a name), scores each
point against the thesis' outcome (:func:`consistent`) and draws the map
(``report.figures: [calibration]``): per ε the share of goals reached over the grid, the
points consistent with the thesis outlined; with a table beside it (``calibration.md``).
A search (``scenarios/thesis_calibration_search.yaml``, a ``design:`` of points) is
scored per trajectory instead, in :mod:`haic_mj.report.calibration_search`.
docs/calibration.md is the study.

Imports :mod:`haic_mj.report.data`, :mod:`haic_mj.metrics` (the attempt index) and
:mod:`haic_mj.plotting` (matplotlib, imported when drawing).
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from haic_mj.metrics import attempt_index
from haic_mj.plotting import pyplot
from haic_mj.reader import read_record
from haic_mj.report.data import fmt, param, scenario_variants

#: The thesis' two ε (5-2): the large one reached every goal, the small one 36/50 (72 %).
LARGE_EPS, SMALL_EPS = 0.05, 0.005
#: Share of goals ε = 0.005 reaches that counts as near the thesis' 36/50: 40 % to 80 %.
SMALL_EPS_REACHED = (0.4, 0.8)
#: The trajectories that failed on the robot (traj-i ends at goal z_i).
TARGET_TRAJS = (3, 4)
#: Share of ε = 0.005's failures that must lie in :data:`TARGET_TRAJS`.
FAIL_SHARE_MIN = 0.75
#: The thesis' ε = 0.005 outcome (5-2): laps of :data:`THESIS_LAPS` reached, per trajectory.
THESIS_REACHED = {1: 10, 2: 10, 3: 1, 4: 5, 5: 10}
THESIS_LAPS = 10
#: Share of its goals ε = 0.05 must reach for a search point to count (48/50, scaled).
LARGE_EPS_MIN = 48 / 50
#: Points of a search listed in its ranked table, and confirmed over the thesis' 10 laps.
TOP, CONFIRM = 20, 5


@dataclass
class GridPoint:
    """One point of the plant grid: its values and, per ε, reached / attempts per trajectory."""

    values: tuple[tuple[str, Any], ...]
    #: ``{eps: {traj: [reached, attempts]}}``
    counts: dict[float, dict[int, list[int]]] = field(default_factory=dict)
    #: ``{eps: variant name}``, and each ε's runs.csv rows (a search's mechanism reads them).
    names: dict[float, str] = field(default_factory=dict)
    rows: dict[float, list[dict]] = field(default_factory=dict)

    def reached(self, eps: float) -> tuple[int, int]:
        """Goals reached and attempts of ``eps`` over all trajectories."""
        cells = self.counts.get(eps, {}).values()
        return sum(c[0] for c in cells), sum(c[1] for c in cells)

    def failures(self, eps: float) -> dict[int, int]:
        """Failed attempts per trajectory."""
        return {t: c[1] - c[0] for t, c in sorted(self.counts.get(eps, {}).items())}


def _plant_keys(summary: dict) -> list[str]:
    grid = summary["resolved"].get("grid") or {}
    return [k.split(".", 1)[1] for k in grid if k.startswith("plant.")]


def design_keys(summary: dict) -> list[str]:
    return list((summary["resolved"].get("design") or {}).get("keys") or {})


def grid_points(rows: list[dict], summary: dict, path: Path | None = None) -> list[GridPoint]:
    """runs.csv rows grouped by plant grid point (and design point) and ε, in the grid's order.

    Variants whose controller has no ε, and ε other than the thesis' two, are left out.
    """
    keys, design = _plant_keys(summary), design_keys(summary)
    variants = scenario_variants(summary, path)
    points: dict[tuple, GridPoint] = {}
    for row in rows:
        v = variants.get(row["variant"])
        eps = param(v, "eps")
        if v is None or eps is None or float(eps) not in (LARGE_EPS, SMALL_EPS):
            continue
        values = tuple((k, _value(getattr(v.plant, k))) for k in keys)
        values += tuple((k.rsplit(".", 1)[-1], dict(v.point)[k]) for k in design)
        point = points.setdefault(values, GridPoint(values))
        cell = point.counts.setdefault(float(eps), {}).setdefault(int(row["goal"]), [0, 0])
        cell[0] += bool(row["reached"])
        cell[1] += 1
        point.names[float(eps)] = row["variant"]
        point.rows.setdefault(float(eps), []).append(row)
    return list(points.values())


def _value(x: Any) -> Any:
    """A plant value as a hashable, printable cell (pairs as tuples; None as the model's)."""
    if isinstance(x, list | tuple):
        return tuple(x)
    return "model" if x is None else x


def verdict(point: GridPoint) -> str:
    """``"yes"``, ``"partial"`` or ``"no"``: how far ``point`` gives the thesis' outcome (5-2).

    ``partial``: ε = 0.05 reaches every goal; ε = 0.005 reaches
    :data:`SMALL_EPS_REACHED` of them; at least :data:`FAIL_SHARE_MIN` of its failures
    are in traj-3 or traj-4. ``yes``: that, and both traj-3 and traj-4 fail.
    """
    big, n_big = point.reached(LARGE_EPS)
    small, n_small = point.reached(SMALL_EPS)
    if not n_big or not n_small or big != n_big:
        return "no"
    lo, hi = SMALL_EPS_REACHED
    if not lo <= small / n_small <= hi:
        return "no"
    fails = point.failures(SMALL_EPS)
    if sum(fails.get(t, 0) for t in TARGET_TRAJS) < FAIL_SHARE_MIN * sum(fails.values()):
        return "no"
    return "yes" if all(fails.get(t, 0) for t in TARGET_TRAJS) else "partial"


def consistent(point: GridPoint) -> bool:
    """Whether ``point`` gives the whole thesis outcome (:func:`verdict` ``"yes"``)."""
    return verdict(point) == "yes"


def calibration_table(points: Iterable[GridPoint]) -> str:
    """One line per grid point: values, reached per ε, failures per trajectory, verdict."""
    points = list(points)
    lo, hi = SMALL_EPS_REACHED
    lines = [
        f"calibration map (thesis 5-2: eps={LARGE_EPS} 50/50; eps={SMALL_EPS} 36/50, failures "
        f"in traj-3, traj-4); consistent = eps={LARGE_EPS} all reached, eps={SMALL_EPS} "
        f"{lo:.0%}..{hi:.0%} reached, >= {FAIL_SHARE_MIN:.0%} of its failures in traj-3/4 "
        "and both of them failing (partial: not both)",
        "",
    ]
    keys = [k for k, _ in points[0].values] if points else []
    head = [
        *keys,
        f"eps={LARGE_EPS}",
        f"eps={SMALL_EPS}",
        f"failures eps={SMALL_EPS} (traj: n)",
        f"failures eps={LARGE_EPS}",
        "consistent",
    ]
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]  # fmt: skip
    for p in points:
        cells = [fmt(v) if isinstance(v, float) else str(v) for _, v in p.values]
        for eps in (LARGE_EPS, SMALL_EPS):
            r, n = p.reached(eps)
            cells.append(f"{r}/{n}")
        for eps in (SMALL_EPS, LARGE_EPS):
            fails = {t: f for t, f in p.failures(eps).items() if f}
            cells.append(" ".join(f"{t}:{f}" for t, f in fails.items()) or "-")
        cells.append({"yes": "**yes**", "partial": "partial"}.get(verdict(p), "no"))
        lines.append("| " + " | ".join(cells) + " |")
    found = sum(consistent(p) for p in points)
    part = sum(verdict(p) == "partial" for p in points)
    lines.append("")
    lines.append(
        f"{found} of {len(points)} grid points consistent with the thesis; {part} partial "
        "(the failures in traj-3/4, but not in both)"
    )
    return "\n".join(lines)


def calibration_figures(path: Path, rows: list[dict], summary: dict, out_dir: Path) -> list[Path]:
    """The map and its table (``calibration_map.png``, ``calibration.md``) under ``out_dir``.

    With record.npz (the calibrated arena), also the failure signatures: their table in
    ``calibration.md`` and Figures 5-9 to 5-11 (``signature_traj*.png``).
    """
    points = grid_points(rows, summary, path)
    if not points:
        return []
    written = [draw_map(points, out_dir / "calibration_map.png")] if len(points) > 1 else []
    text = calibration_table(points)
    if (Path(path) / "record.npz").exists():
        variants = scenario_variants(summary, path)
        with read_record(path) as rec:
            text += "\n\n" + signature_table(rec, rows, variants)
    table = out_dir / "calibration.md"
    table.write_text(text + "\n")
    return [*written, table]


def _axes_of(points: list[GridPoint]) -> tuple[list[str], list[list[Any]]]:
    keys = [k for k, _ in points[0].values]
    levels = [sorted({dict(p.values)[k] for p in points}, key=str) for k in keys]
    levels = [sorted(lv) if all(isinstance(x, int | float) for x in lv) else lv for lv in levels]
    return keys, levels


def draw_map(points: list[GridPoint], out: Path) -> Path:
    """Per ε a heat map of goals reached over the grid; consistent points outlined.

    The first plant key runs along x, the second along y, any further keys make one panel
    column per combination (an ε per row of panels).
    """
    plt = pyplot()
    keys, levels = _axes_of(points)
    x_key, xs = keys[0], levels[0]
    y_key, ys = (keys[1], levels[1]) if len(keys) > 1 else ("", [None])
    panels = list(itertools.product(*levels[2:])) or [()]
    by_values = {tuple(v for _, v in p.values): p for p in points}
    fig, axes = plt.subplots(
        2, len(panels), figsize=(3.6 * len(panels) + 1.8, 8.0), squeeze=False,
        layout="constrained",
    )  # fmt: skip
    image = None
    for col, rest in enumerate(panels):
        for row, eps in enumerate((LARGE_EPS, SMALL_EPS)):
            ax = axes[row][col]
            share = np.full((len(ys), len(xs)), np.nan)
            for (i, y), (j, x) in itertools.product(enumerate(ys), enumerate(xs)):
                p = by_values.get((x, *(() if y is None else (y,)), *rest))
                if p is None:
                    continue
                r, n = p.reached(eps)
                share[i, j] = r / n if n else np.nan
                failed = [str(t) for t, f in p.failures(eps).items() if f]
                label = f"{r}/{n}" + ("\nfail " + ",".join(failed) if failed else "")
                ax.text(j, i, label, ha="center", va="center", fontsize=7)
                mark = verdict(p)
                if mark != "no":
                    ax.add_patch(plt.Rectangle(
                        (j - 0.45, i - 0.45), 0.9, 0.9, fill=False, lw=3,
                        ec="tab:red" if mark == "yes" else "tab:blue",
                        ls="-" if mark == "yes" else "--"))  # fmt: skip
            image = ax.imshow(share, vmin=0, vmax=1, cmap="RdYlGn", origin="lower",
                              aspect="auto")  # fmt: skip
            ax.set_xticks(range(len(xs)), [fmt(x) if isinstance(x, float) else x for x in xs])
            ax.set_yticks(range(len(ys)), [str(y) for y in ys])
            ax.set_xlabel(x_key)
            ax.set_ylabel(y_key)
            extra = ", ".join(f"{k}={v}" for k, v in zip(keys[2:], rest, strict=True))
            ax.set_title(f"eps={eps}" + (f"\n{extra}" if extra else ""), fontsize=9)
    if image is not None:
        fig.colorbar(image, ax=axes, shrink=0.8, label="share of goals reached")
    fig.suptitle(
        "Calibration map: goals reached per grid point, 'fail i' = traj-i failed at least once\n"
        f"red outline: the thesis' outcome (eps={LARGE_EPS} all; eps={SMALL_EPS} ~60 %,\n"
        "failures in traj-3 and traj-4); blue dashed: partial (only one of them fails)",
        fontsize=9,
    )
    # The three-line title must fit a narrow map (a grid of one or two columns) too.
    fig.savefig(out, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return out


# --- the failures' signatures (Figures 5-9 to 5-11) -----------------------------------------
#: record.npz signals the signature figures read (HAIC's declared signals, ctrl.*).
SIGNATURE_SIGNALS = ("attempt", "t", "pose_goal_frame", "u", "ctrl.n", "ctrl.mu_r",
                     "ctrl.mu_r_p", "ctrl.o_T", "ctrl.mu")  # fmt: skip
#: The tail of an attempt (s) over which a failure's signature is judged.
TAIL_S = 20.0


@dataclass
class Attempt:
    """One goal attempt's recorded signals (time from the attempt's start)."""

    run: int
    traj: int
    reached: bool
    t: np.ndarray
    signals: dict[str, np.ndarray]
    lap: int = 1


def attempts_of(rec: Any, name: str, rows: list[dict], traj: int) -> list[Attempt]:
    """Every recorded attempt of trajectory ``traj`` in variant ``name`` (runs.csv order)."""
    if not all(f"{name}/{s}" in rec for s in SIGNATURE_SIGNALS):
        return []
    n_goals = max(r["goal"] for r in rows)
    runs = list(rec[f"{name}/run"])
    out = []
    for r in rows:
        if r["variant"] != name or r["goal"] != traj or r["run"] not in runs:
            continue
        i = runs.index(r["run"])
        mask = rec[f"{name}/attempt"][i] == attempt_index(r["lap"], traj, n_goals)
        if not mask.any():
            continue
        t = rec[f"{name}/t"][i][mask]
        sig = {s: rec[f"{name}/{s}"][i][mask] for s in SIGNATURE_SIGNALS[2:]}
        out.append(Attempt(int(r["run"]), traj, bool(r["reached"]), t - t[0], sig, r["lap"]))
    return out


def signature(a: Attempt, eps: float) -> dict[str, Any]:
    """The thesis' failure signatures over the attempt's last :data:`TAIL_S` seconds.

    * traj-3 (5-2, Figure 5-9): θ does not settle (|θ| stays above 0.05 rad, the stop
      rule's tolerance) while n = |μ'_xy| hovers around ε (its median within ε/3..3ε);
    * traj-4 (Figure 5-11): μ_r does not track o_T (|o_T − μ_r| median above 0.05 rad)
      while μ'_r ≠ 0 (its median magnitude above 1e-3 rad/s);
    * ``n_below_eps``: n under ε/3, the top layer switched off (μ_r held), the case of
      a robot creeping through a deadband rather than hovering at ε.
    """
    tail = a.t >= a.t[-1] - TAIL_S
    theta = np.abs(a.signals["pose_goal_frame"][tail, 2])
    n = np.median(a.signals["ctrl.n"][tail])
    gap = a.signals["ctrl.o_T"][tail] - a.signals["ctrl.mu_r"][tail]
    gap = np.abs(np.angle(np.exp(1j * gap)))
    rate = np.median(np.abs(a.signals["ctrl.mu_r_p"][tail]))
    return {
        "theta_unsettled": bool(np.median(theta) > 0.05),
        "n_near_eps": bool(eps / 3 <= n <= 3 * eps),
        "n_below_eps": bool(n < eps / 3),
        "mu_r_off_o_T": bool(np.median(gap) > 0.05),
        "mu_r_p_nonzero": bool(rate > 1e-3),
        "n_median": float(n),
        "gap_median": float(np.median(gap)),
        "mu_r_p_median": float(rate),
    }


def signature_table(rec: Any, rows: list[dict], variants: dict[str, Any]) -> str:
    """Per ε variant, the failed attempts of traj-3 and traj-4 and how many show each of
    :func:`signature`'s flags (the thesis' pairs: traj-3 ``theta_unsettled`` with
    ``n_near_eps``, traj-4 ``mu_r_off_o_T`` with ``mu_r_p_nonzero``)."""
    flags = ("theta_unsettled", "n_near_eps", "n_below_eps", "mu_r_off_o_T", "mu_r_p_nonzero")
    lines = [f"failure signatures (last {TAIL_S:g} s of each failed attempt; thesis 5-2, "
             "Figs. 5-9..5-11): failed attempts, then how many show each flag"]  # fmt: skip
    for name, v in variants.items():
        eps = param(v, "eps")
        if eps is None:
            continue
        for traj in TARGET_TRAJS:
            failed = [a for a in attempts_of(rec, name, rows, traj) if not a.reached]
            sigs = [signature(a, float(eps)) for a in failed]
            counts = ", ".join(f"{k} {sum(s[k] for s in sigs)}" for k in flags)
            lines.append(f"  {name}: traj-{traj}: {len(failed)} failed; {counts}")
    return "\n".join(lines)
