"""The thesis' chapter-5 figures drawn from a recorded arena run, its counts beside ours.

Section 5-2 shows the robot's ten laps at each ε in Figures 5-5 (ε = 0.05) and 5-7
(ε = 0.005): the final cost per trajectory and the final |x|, |y|, |θ|; 5-8, the same for
the reached goals only; 5-9, traj-3's θ, μ_{r,θ} and n = |μ'_xy| against ε; 5-10,
traj-4's x, v and ω; 5-11, one failed traj-4 attempt, x with μ_x and θ with μ_θ, μ_{r,θ}
and o_T. A model of Cody earns its place by drawing the same pictures from the same
signals, so each figure here is drawn in the thesis' layout and every title or tick label
gives the model's count beside the thesis' (:data:`THESIS_COUNTS`): a figure that only
looks alike is not taken for a reproduction.

:func:`thesis_figures` draws them for every HAIC variant (read by its ``ε``) of a run that
recorded ``ctrl.mu``; ``report.figures: [calibration]`` on ``thesis_arena_calibrated``
writes them (:func:`haic_mj.report.calibration.calibration_figures`).

Imports :mod:`haic_mj.report.calibration` (the attempts and the thesis' counts),
:mod:`haic_mj.report.data` and :mod:`haic_mj.plotting`.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from haic_mj.plotting import pyplot, save
from haic_mj.report.calibration import (
    LARGE_EPS,
    SMALL_EPS,
    THESIS_LAPS,
    THESIS_REACHED,
    Attempt,
    attempts_of,
)
from haic_mj.report.data import param, slug

#: Goals the robot reached per trajectory, of :data:`THESIS_LAPS` laps, per ε (5-2).
THESIS_COUNTS = {LARGE_EPS: dict.fromkeys(THESIS_REACHED, THESIS_LAPS), SMALL_EPS: THESIS_REACHED}
#: The thesis' figure of each ε's final errors (all attempts).
FINAL_FIGURE = {LARGE_EPS: "5-5", SMALL_EPS: "5-7"}

#: The final errors of Figures 5-5, 5-7 and 5-8 (right): runs.csv column, label.
FINAL_ERRORS = {"x_N": "|x[N]| [m]", "y_N": "|y[N]| [m]", "theta_N": "|θ[N]| [rad]"}

Panel = tuple[str, Callable[[dict[str, np.ndarray]], np.ndarray]]


def count_label(rows: list[dict], eps: float, traj: int) -> str:
    """``model k/n, thesis m/10`` for ``traj``'s attempts in ``rows`` (``thesis –`` for an
    ε the thesis did not run)."""
    mine = [r for r in rows if r["goal"] == traj]
    theirs = THESIS_COUNTS.get(eps, {}).get(traj)
    thesis = f"{theirs}/{THESIS_LAPS}" if theirs is not None else "–"
    return f"model {sum(bool(r['reached']) for r in mine)}/{len(mine)}, thesis {thesis}"


def thesis_figures(rec: Any, rows: list[dict], variants: dict[str, Any], out_dir: Path):
    """Figures 5-5/5-7, 5-8, 5-9, 5-10 and 5-11 for every ε variant (``fig5-*_NAME.png``)."""
    written: list[Path] = []
    for name, v in variants.items():
        eps = param(v, "eps")
        mine = [r for r in rows if r["variant"] == name]
        if eps is None or not mine:
            continue
        eps = float(eps)
        written += final_error_figures(name, eps, mine, out_dir)
        traj3, traj4 = (attempts_of(rec, name, rows, t) for t in (3, 4))
        if traj3:
            written.append(traj3_figure(name, eps, mine, traj3, out_dir))
        if traj4:
            written.append(traj4_figure(name, eps, mine, traj4, out_dir))
        failed = failed_traj4(mine, traj4)
        if failed is not None:
            written.append(traj4_failure_figure(name, failed, out_dir))
    return written


def failed_traj4(rows: list[dict], traj4: list[Attempt]) -> Attempt | None:
    """The failed traj-4 attempt Figure 5-11 shows: the first one right after a failed
    traj-3 of its lap (the thesis' case, 5-2), else the first failed one."""
    lost3 = {(r["run"], r["lap"]) for r in rows if r["goal"] == 3 and not r["reached"]}
    failed = [a for a in traj4 if not a.reached]
    return next((a for a in failed if (a.run, a.lap) in lost3), failed[0] if failed else None)


def final_error_figures(name: str, eps: float, rows: list[dict], out_dir: Path) -> list[Path]:
    """5-5 or 5-7 (every attempt) and, where some failed, 5-8 (the reached ones): the final
    cost c[N] per trajectory (left) and |x[N]|, |y[N]|, |θ[N]| over all (right)."""
    reached = [r for r in rows if r["reached"]]
    subsets = [(rows, FINAL_FIGURE.get(eps, "5-7"), "every attempt")]
    if reached and len(reached) < len(rows):
        subsets.append((reached, "5-8", "reached goals only"))
    out = []
    for subset, fig_no, what in subsets:
        plt = pyplot()
        fig, (left, right) = plt.subplots(1, 2, figsize=(12, 4.2))
        trajs = sorted({r["goal"] for r in subset})
        left.boxplot([[r["c_N"] for r in subset if r["goal"] == t] for t in trajs],
                     tick_labels=[f"traj-{t}\n{count_label(rows, eps, t).replace(', ', chr(10))}"
                                  for t in trajs], whis=1.5)  # fmt: skip
        left.set_yscale("log")
        left.set_ylabel("final cost c[N]")
        left.tick_params(axis="x", labelsize=7)
        right.boxplot([[abs(r[k]) for r in subset] for k in FINAL_ERRORS],
                      tick_labels=list(FINAL_ERRORS.values()), whis=1.5)  # fmt: skip
        right.set_yscale("log")
        right.set_title(f"all trajectories (n = {len(subset)})")
        fig.suptitle(f"{name}: final errors, {what} (thesis Fig. {fig_no}, ε = {eps:g})")
        out.append(save(fig, out_dir / f"fig{fig_no}_{slug(name)}.png"))
    return out


def _theta(s: dict[str, np.ndarray]) -> np.ndarray:
    return s["pose_goal_frame"][:, 2]


#: Figure 5-9 (traj-3) and 5-10 (traj-4): the panels, top to bottom.
TRAJ3_PANELS: tuple[Panel, ...] = (
    ("θ [rad]", _theta),
    ("μ_r,θ [rad]", lambda s: s["ctrl.mu_r"]),
    ("n = |μ'_xy| [m/s]", lambda s: s["ctrl.n"]),
)
TRAJ4_PANELS: tuple[Panel, ...] = (
    ("x [m]", lambda s: s["pose_goal_frame"][:, 0]),
    ("v [m/s]", lambda s: s["u"][:, 0]),
    ("ω [rad/s]", lambda s: s["u"][:, 1]),
)


def _every_attempt(name, eps, rows, atts, traj, panels, fig_no, out_dir, n_panel=False) -> Path:
    """Every attempt of ``traj`` in ``panels`` (reached thick), with the counts in the title;
    ``n_panel``: the last panel is n, drawn on a log axis against ε."""
    plt = pyplot()
    fig, axes = plt.subplots(len(panels), 1, figsize=(8, 7.5), sharex=True)
    for a in atts:
        for ax, (_, f) in zip(axes, panels, strict=True):
            ax.plot(a.t, f(a.signals), lw=2.4 if a.reached else 0.8)
    for ax, (label, _) in zip(axes, panels, strict=True):
        ax.set_ylabel(label)
    if n_panel:
        axes[-1].set_yscale("log")
        axes[-1].axhline(eps, color="k", ls="--", label=f"ε = {eps:g}")
        axes[-1].legend(fontsize=8)
    axes[-1].set_xlabel("t since the goal was sent [s]")
    fig.suptitle(f"{name}: traj-{traj}, every attempt, thick: reached; "
                 f"{count_label(rows, eps, traj)} (thesis Fig. {fig_no})", fontsize=10)  # fmt: skip
    return save(fig, out_dir / f"fig{fig_no}_{slug(name)}.png")


def traj3_figure(name: str, eps: float, rows, atts: list[Attempt], out_dir: Path) -> Path:
    """Figure 5-9: traj-3's θ, μ_r,θ and n with ε: on the robot n stayed above ε in the nine
    failed laps, so μ_r,θ kept following o_T and θ never settled."""
    return _every_attempt(name, eps, rows, atts, 3, TRAJ3_PANELS, "5-9", out_dir, n_panel=True)


def traj4_figure(name: str, eps: float, rows, atts: list[Attempt], out_dir: Path) -> Path:
    """Figure 5-10: traj-4's x, v and ω: on the robot every input went to 0, but x only in
    the reached laps."""
    return _every_attempt(name, eps, rows, atts, 4, TRAJ4_PANELS, "5-10", out_dir)


def traj4_failure_figure(name: str, a: Attempt, out_dir: Path) -> Path:
    """Figure 5-11: one failed traj-4 attempt, x with μ_x (top), θ and μ_θ with μ_r,θ and
    o_T (bottom): on the robot μ_r,θ did not track o_T, dragged by μ'_r,θ (5-2)."""
    plt = pyplot()
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    s = a.signals
    top.plot(a.t, s["pose_goal_frame"][:, 0], label="x")
    top.plot(a.t, s["ctrl.mu"][:, 0], "--", label="μ_x")
    top.set_ylabel("[m]")
    for key, label, style in ((None, "θ", "-"), ("mu", "μ_θ", "--"), ("mu_r", "μ_r,θ", "-"),
                              ("o_T", "o_T", ":")):  # fmt: skip
        y = _theta(s) if key is None else s[f"ctrl.{key}"]
        bottom.plot(a.t, y[:, 2] if key == "mu" else y, style, label=label)
    bottom.set_ylabel("[rad]")
    bottom.set_xlabel("t since the goal was sent [s]")
    for ax in (top, bottom):
        ax.legend(fontsize=8)
    fig.suptitle(f"{name}: a failed traj-4 attempt (run {a.run}, lap {a.lap}; "
                 "thesis Fig. 5-11)", fontsize=10)  # fmt: skip
    return save(fig, out_dir / f"fig5-11_{slug(name)}.png")
