"""The figure sets of ``report.figures``, drawn with matplotlib as PNG files.

* ``sweep`` — thesis Figures 4-2 (J and t_conv against φ), 4-3 (c[N] against φ, log)
  and 4-4 (J split into J_xy, J_θ, J_u), from runs.csv;
* ``arena`` — Figures 5-5/5-7 (final error per trajectory, all attempts) and 5-8 (reached
  goals only) for every variant, from runs.csv;
* ``compare`` — J, t_conv and c[N] box plots beside the median step time, from runs.csv
  and timing.csv;
* ``robustness`` — the success rate per controller × disturbance × level, and the
  aggregates across cells (performance profiles, P(X > Y), the primary comparison's
  success difference per cell), from runs.csv;
* ``noise`` — Figures 4-14 to 4-17 for the first run of each variant that records the
  HAIC signals they draw: θ with μ_θ; n with the reference lines its controller declares
  for the ``n`` panel (HAIC's ε); σ_oT⁻¹ and σ_μr⁻¹; c(t) on a log axis, from record.npz;
* ``timeseries`` — goal-frame pose and input of the first run of each variant;
* ``calibration`` — the thesis calibration map and its table (:mod:`.calibration`), or a
  calibration search's ranked points (:mod:`.calibration_search`);
* ``numerics`` — the numerics study's verdicts per cell (:mod:`.numerics`);
* ``frontier`` — a frontier's success against the disturbance level (frontier/figures.py);
* ``thesis`` — Figures 5-5, 5-7 to 5-11 in the thesis' layout, the thesis' counts beside
  the model's, from record.npz (:mod:`.thesis_figures`).

matplotlib is imported on the first figure only (with the Agg backend), so the tables
work without it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from haic_mj.frontier.figures import frontier_figures
from haic_mj.plotting import pyplot, save
from haic_mj.reader import read_record, read_runs, read_summary
from haic_mj.registry import controller_class
from haic_mj.report.aggregates import TAUS, aggregates
from haic_mj.report.calibration import calibration_figures, design_keys
from haic_mj.report.calibration_search import search_report
from haic_mj.report.data import by_variant, read_timing, scenario_variants, slug
from haic_mj.report.numerics import numerics_figures
from haic_mj.report.robustness import paired, robustness_matrix, suite_keys
from haic_mj.report.thesis_figures import thesis_figures
from haic_mj.stats import paired_rate_difference

__all__ = ["figures"]

#: The record.npz signals the noise figure draws (besides the loop's pose and c).
NOISE_SIGNALS = ("ctrl.mu", "ctrl.n", "ctrl.sigma_oT_inv", "ctrl.sigma_mur_inv")


def figures(path: Path) -> list[Path]:
    """Write the scenario's figure sets as PNG files under ``DIR/figures``; return them."""
    path = Path(path)
    summary = read_summary(path)
    sets = summary["resolved"].get("report", {}).get("figures", [])
    out_dir = path / "figures"
    out_dir.mkdir(exist_ok=True)
    written: list[Path] = []
    rows = read_runs(path)
    if "sweep" in sets:
        written += _sweep_figures(rows, out_dir)
    if "arena" in sets:
        written += _arena_figures(rows, out_dir)
    if "compare" in sets:
        written += _compare_figures(rows, read_timing(path), out_dir)
    if "robustness" in sets:
        written += _robustness_figure(rows, out_dir)
        primary = summary["resolved"].get("report", {}).get("primary")
        written += _aggregates_figure(rows, primary, out_dir)
    if "calibration" in sets:  # a grid's map (report/calibration.py) or a design's search
        figures = search_report if design_keys(summary) else calibration_figures
        written += figures(path, rows, summary, out_dir)
    if "numerics" in sets:  # the numerics study's verdicts (report/numerics.py)
        written += numerics_figures(path, rows, summary, out_dir)
    if "frontier" in sets and (path / "frontier.csv").exists():
        written += frontier_figures(path, out_dir)
    if {"noise", "timeseries", "thesis"} & set(sets) and (path / "record.npz").exists():
        rec = read_record(path)
        names = [str(n) for n in rec["variants"]]
        variants = scenario_variants(summary, path)
        if "noise" in sets:
            written += _noise_figures(rec, names, variants, out_dir)
        if "timeseries" in sets:
            written += _timeseries_figures(rec, names, out_dir)
        if "thesis" in sets:  # Figures 5-5, 5-7 to 5-11 (report/thesis_figures.py)
            written += thesis_figures(rec, rows, variants, out_dir)
    return written


def _reference_lines(variant: Any, group: str) -> list:
    """The reference lines ``variant``'s controller draws in panel ``group`` (HAIC: ε at n).

    The controller class declares them from the variant's resolved parameters (HAIC's ε
    is a parameter); no controller is built. Without the variant (a scenario that no
    longer validates) there are none.
    """
    if variant is None:
        return []
    lines = controller_class(variant.controller).reference_lines(variant.params)
    return [line for line in lines if line.group == group]


def _sweep_figures(rows: list[dict], out_dir: Path) -> list[Path]:
    plt = pyplot()
    groups = by_variant(rows)
    written = []

    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for name, rs in groups.items():
        phi = np.degrees([r["start_theta"] for r in rs])
        a1.plot(phi, [r["J"] for r in rs], lw=0.8, label=name)
        t = [r["t_conv"] if r["t_conv"] is not None else np.nan for r in rs]
        a2.plot(phi, t, lw=0.8, label=name)
    a1.set_ylabel("J")
    a2.set_ylabel("convergence time [s]")
    a2.set_xlabel("φ [deg]")
    a1.legend()
    a1.set_title("Figure 4-2: cost and convergence time against the start angle")
    written.append(save(fig, out_dir / "fig4-2_J_tconv.png"))

    fig, ax = plt.subplots(figsize=(8, 3.5))
    for name, rs in groups.items():
        phi = np.degrees([r["start_theta"] for r in rs])
        ax.semilogy(phi, [r["c_N"] for r in rs], lw=0.8, label=name)
    ax.set_xlabel("φ [deg]")
    ax.set_ylabel("c[N]")
    ax.set_title("Figure 4-3: final cost at convergence")
    ax.legend()
    written.append(save(fig, out_dir / "fig4-3_cN.png"))

    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for name, rs in groups.items():
        phi = np.degrees([r["start_theta"] for r in rs])
        for ax, key in zip(axes, ("J_xy", "J_theta", "J_u"), strict=True):
            ax.plot(phi, [r[key] for r in rs], lw=0.8, label=name)
            ax.set_ylabel(key)
    axes[0].legend()
    axes[0].set_title("Figure 4-4: J = J_xy + J_θ + J_u")
    axes[-1].set_xlabel("φ [deg]")
    written.append(save(fig, out_dir / "fig4-4_J_split.png"))
    return written


def _compare_figures(rows: list[dict], timing: dict, out_dir: Path) -> list[Path]:
    plt = pyplot()
    groups = by_variant(rows)
    names = list(groups)
    fig, axes = plt.subplots(1, 4, figsize=(16, 4))
    panels = (("J", "J", False), ("t_conv", "t_conv [s]", False), ("c_N", "c[N]", True))
    for ax, (key, label, log) in zip(axes[:3], panels, strict=True):
        data = [[r[key] for r in groups[n] if r[key] is not None] or [np.nan] for n in names]
        ax.boxplot(data, tick_labels=names)
        ax.set_ylabel(label)
        if log:
            ax.set_yscale("log")
        ax.tick_params(axis="x", labelrotation=60)
    us = [float(timing[n]["step_us_median"]) if n in timing else np.nan for n in names]
    axes[3].bar(range(len(names)), us)
    axes[3].set_xticks(range(len(names)), names, rotation=60)
    axes[3].set_yscale("log")
    axes[3].set_ylabel("median step time per robot [µs]")
    fig.suptitle("Controllers on the same starts: quality and compute cost")
    return [save(fig, out_dir / "compare.png")]


def _robustness_figure(rows: list[dict], out_dir: Path) -> list[Path]:
    plt = pyplot()
    m = robustness_matrix(rows)
    ctrls = list(dict.fromkeys(r["controller"] for r in rows))
    cells = list(dict.fromkeys((r["disturbance"], r["level"]) for r in rows))
    grid = np.array([[m[(c, d, lv)].rate if (c, d, lv) in m else np.nan for c in ctrls]
                     for d, lv in cells])  # fmt: skip
    # At least 3 inches tall: a cut suite of two rows squashed the colour bar into the title.
    fig, ax = plt.subplots(figsize=(2 + 1.6 * len(ctrls), max(3.0, 0.9 + 0.28 * len(cells))))
    im = ax.imshow(grid, cmap="RdYlGn", vmin=0, vmax=1, aspect="auto")
    ax.set_xticks(range(len(ctrls)), ctrls, rotation=30, ha="right")
    ax.set_yticks(range(len(cells)), [f"{d} / {lv}" for d, lv in cells])
    for (i, j), v in np.ndenumerate(grid):
        if not np.isnan(v):
            ax.text(j, i, f"{100 * v:.0f}", ha="center", va="center", fontsize=7)
    fig.colorbar(im, ax=ax, label="success rate")
    ax.set_title("Robustness: share of runs that reached the goal")
    return [save(fig, out_dir / "robustness.png")]


def _aggregates_figure(rows: list[dict], primary: list[str] | None, out_dir: Path) -> list[Path]:
    """rliable's views (``report.aggregates``) and, where the scenario declares one, the
    primary comparison's paired success difference per cell with Newcombe's interval."""
    keys = suite_keys(rows)
    agg = aggregates(rows, keys)
    if len(agg.ctrls) < 2 or not agg.cells:
        return []
    plt = pyplot()
    m = robustness_matrix(rows)
    forest = [(d, lv) for d, lv in keys if primary and all((c, d, lv) in m for c in primary)]
    tall = max(5.5, 1.5 + 0.2 * len(forest))  # one line per cell in the forest plot
    fig, axes = plt.subplots(1, 3 if forest else 2, figsize=(19 if forest else 13, tall))
    ax = axes[0]
    for c, (p, lo, hi) in agg.profile.items():
        (line,) = ax.step(TAUS, p, where="post", label=c)
        ax.fill_between(TAUS, lo, hi, step="post", alpha=0.15, color=line.get_color())
    ax.set_xlabel("τ (success rate)")
    ax.set_ylabel(f"fraction of the {len(agg.cells)} cells with success rate ≥ τ")
    ax.set_title("performance profile (95 % stratified-bootstrap band)")
    ax.legend(fontsize=7)
    grid = np.array([[agg.improvement[(a, b)].estimate if a != b else np.nan for b in agg.ctrls]
                     for a in agg.ctrls])  # fmt: skip
    im = axes[1].imshow(grid, cmap="RdBu", vmin=0, vmax=1)
    axes[1].set_xticks(range(len(agg.ctrls)), agg.ctrls, rotation=30, ha="right")
    axes[1].set_yticks(range(len(agg.ctrls)), agg.ctrls)
    for (i, j), v in np.ndenumerate(grid):
        if not np.isnan(v):
            e = agg.improvement[(agg.ctrls[i], agg.ctrls[j])]
            axes[1].text(j, i, f"{v:.2f}\n[{e.ci[0]:.2f}, {e.ci[1]:.2f}]", ha="center",
                         va="center", fontsize=6,
                         color="w" if abs(v - 0.5) > 0.3 else "k")  # fmt: skip
    fig.colorbar(im, ax=axes[1], label="P(row > column)")
    axes[1].set_title("P(row > column) [95 % stratified bootstrap]")
    if forest:
        x, y = primary or ("", "")
        diffs = [paired_rate_difference(*paired(m[(x, d, lv)].by_run, m[(y, d, lv)].by_run))
                 for d, lv in forest]  # fmt: skip
        ax, pos = axes[2], np.arange(len(forest))
        est = np.array([100 * d.estimate if d else np.nan for d in diffs])
        err = np.array([[est[i] - 100 * d.ci[0], 100 * d.ci[1] - est[i]] if d else [0, 0]
                        for i, d in enumerate(diffs)]).T  # fmt: skip
        ax.errorbar(est, pos, xerr=err, fmt="o", ms=3, capsize=2)
        ax.axvline(0, color="k", lw=0.8)
        ax.set_xlim(-105, 105)
        ax.set_yticks(pos, [f"{d} / {lv}" for d, lv in forest], fontsize=7)
        ax.invert_yaxis()
        ax.set_xlabel(f"success rate, {x} minus {y} [percentage points]")
        ax.set_title("primary comparison per cell (paired, Newcombe 95 %)")
    return [save(fig, out_dir / "aggregates.png")]


def _arena_figures(rows: list[dict], out_dir: Path) -> list[Path]:
    """Figures 5-5/5-7 (all attempts) and 5-8 (reached goals only) for every variant."""
    plt = pyplot()
    written = []
    keys = (("x_N", "|x[N]| [m]"), ("y_N", "|y[N]| [m]"), ("theta_N", "|θ[N]| [rad]"))
    for name, rs in by_variant(rows).items():
        for subset, tag in ((rs, "all"), ([r for r in rs if r["reached"]], "reached")):
            if not subset:
                continue
            goals = sorted({r["goal"] for r in subset})
            fig, axes = plt.subplots(1, 4, figsize=(14, 3.8))
            for ax, (key, label) in zip(axes[:3], keys, strict=True):
                data = [[abs(r[key]) for r in subset if r["goal"] == g] for g in goals]
                ax.boxplot(data, tick_labels=[f"traj-{g}" for g in goals], whis=1.5)
                ax.set_ylabel(label)
                ax.tick_params(axis="x", labelrotation=45)
            axes[3].boxplot([[abs(r[k]) for r in subset] for k, _ in keys],
                            tick_labels=["|x[N]|", "|y[N]|", "|θ[N]|"], whis=1.5)  # fmt: skip
            axes[3].set_title(f"all trajectories (n = {len(subset)})")
            what = (
                "reached goals only (Fig. 5-8)" if tag == "reached" else "all attempts (5-5, 5-7)"
            )
            fig.suptitle(f"{name}: final error per trajectory, {what}")
            written.append(save(fig, out_dir / f"arena_{slug(name)}_{tag}.png"))
    return written


def _noise_figures(rec, names: list[str], variants: dict[str, Any], out_dir: Path) -> list[Path]:
    plt = pyplot()
    written = []
    for name in names:
        if not all(f"{name}/{s}" in rec for s in NOISE_SIGNALS):
            continue
        t = rec[f"{name}/t"][0]
        fig, axes = plt.subplots(4, 1, figsize=(8, 9), sharex=True)
        axes[0].plot(t, rec[f"{name}/pose_goal_frame"][0, :, 2], label="θ")
        axes[0].plot(t, rec[f"{name}/ctrl.mu"][0, :, 2], label="μ_θ", lw=0.8)
        axes[0].set_ylabel("[rad]")
        axes[0].legend()
        axes[1].semilogy(t, rec[f"{name}/ctrl.n"][0], lw=0.8, label="n = |μ'_xy|")
        for line in _reference_lines(variants.get(name), "n"):
            axes[1].axhline(line.value, ls="--", color="k", label=line.label)
        axes[1].legend()
        axes[2].plot(t, rec[f"{name}/ctrl.sigma_oT_inv"][0], label="σ_oT⁻¹")
        axes[2].plot(t, rec[f"{name}/ctrl.sigma_mur_inv"][0], ls="--", label="σ_μr⁻¹")
        axes[2].legend()
        axes[3].semilogy(t, rec[f"{name}/c"][0], lw=0.8)
        axes[3].set_ylabel("c(t)")
        axes[3].set_xlabel("t [s]")
        axes[0].set_title(f"Figures 4-14..4-17: {name} (run 0)")
        written.append(save(fig, out_dir / f"noise_{slug(name)}.png"))
    return written


def _timeseries_figures(rec, names: list[str], out_dir: Path) -> list[Path]:
    plt = pyplot()
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for name in names:
        t = rec[f"{name}/t"][0]
        z = rec[f"{name}/pose_goal_frame"][0]
        u = rec[f"{name}/u"][0]
        for i, lab in enumerate(("x", "y", "θ")):
            axes[0].plot(t, z[:, i], lw=0.8, label=f"{name}: {lab}")
        axes[1].plot(t, u[:, 0], lw=0.8, label=f"{name}: v")
        axes[1].plot(t, u[:, 1], lw=0.8, ls="--", label=f"{name}: ω")
        axes[2].semilogy(t, rec[f"{name}/c"][0], lw=0.8, label=name)
    axes[0].set_ylabel("goal-frame pose")
    axes[1].set_ylabel("input")
    axes[2].set_ylabel("c(t)")
    axes[2].set_xlabel("t [s]")
    for ax in axes:
        ax.legend(fontsize=7)
    return [save(fig, out_dir / "timeseries.png")]
