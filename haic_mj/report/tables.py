"""Text tables from a results directory: the summary, and each figure set's own table."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from haic_mj.record import read_runs, read_summary
from haic_mj.report.data import by_variant, counter_columns, fmt, read_timing, scenario_variants
from haic_mj.report.thesis import arena_table

__all__ = [
    "LEVELS",
    "compare_table",
    "extra_tables",
    "robustness_matrix",
    "robustness_table",
    "table",
]

#: The robustness suite's levels, in the order its table lists them.
LEVELS = ("none", "mild", "medium", "hard")

#: Below this success rate at level ``medium`` a controller's shortfall is listed,
#: wherever some controller succeeds.
MEDIUM_SUCCESS = 0.95


def table(summary: dict) -> str:
    """One line per variant: converged/total, t_conv median and max, J, c_N, |y_N| medians."""
    head = ("variant", "reached", "conv/total", "settled", "t_conv med", "t_conv max", "J med",
            "c_N med", "|y_N| med", "status")  # fmt: skip
    rows = [head]
    for name, s in summary["variants"].items():
        status = ", ".join(f"{k}:{v}" for k, v in s.get("statuses", {}).items())
        settled = f"{s['settled']}/{s['settle_assessed']}" if s["settle_assessed"] else "-"
        rows.append((
            name, f"{s.get('reached', 0)}/{s['attempts']}", f"{s['converged']}/{s['attempts']}",
            settled,
            fmt(s["t_conv_median"]), fmt(s["t_conv_max"]), fmt(s["J_median"]),
            fmt(s["c_N_median"]), fmt(s["abs_y_N_median"]), status,
        ))  # fmt: skip
    widths = [max(len(str(r[i])) for r in rows) for i in range(len(head))]
    lines = ["  ".join(str(c).ljust(w) for c, w in zip(r, widths, strict=True)) for r in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return f"scenario: {summary['scenario']}\n" + "\n".join(lines)


def extra_tables(path: Path) -> str:
    """The tables of the scenario's figure sets (``report.figures``), one after another."""
    summary = read_summary(path)
    figs = summary["resolved"].get("report", {}).get("figures", [])
    rows = read_runs(path) if figs else []
    out = []
    if "arena" in figs:
        out.append(arena_table(rows, scenario_variants(summary, path)))
    if "robustness" in figs:
        out.append(robustness_table(rows, summary.get("wall_s")))
    if "compare" in figs or "sweep" in figs:
        variants = summary["variants"].items()
        counters = {name: counter_columns(s.get("controller", "")) for name, s in variants}
        out.append(compare_table(rows, read_timing(path), counters))
    if "frontier" in figs and (path / "frontier.csv").exists():
        from haic_mj.frontier.tables import frontier_markdown, read_frontier_csv

        out.append(frontier_markdown(read_frontier_csv(path / "frontier.csv")))
    if "noise" in figs:
        m = summary["resolved"]["metrics"]
        out.append(
            f"settled = |theta| < {m['settle_theta']} rad over the final "
            f"{m['settle_window']} s of the run"
        )
    return "\n".join(out)


def compare_table(
    rows: list[dict], timing: dict[str, dict], counters: dict[str, tuple[str, ...]] | None = None
) -> str:
    """Quality beside compute cost, and each variant's J against every other on shared starts.

    Each variant's compute line ends with the total of every per-attempt counter its
    controller declares (``counters``: variant -> runs.csv columns, e.g. MPC's
    ``solver_failures``), where runs.csv holds values for it. "J lower on a/b" counts
    the starts both variants ran (same run index) where the row's variant had the lower
    J — the thesis' Figure 4-2 comparison of HAIC and MPC.
    """
    groups = by_variant(rows)
    counters = counters or {}
    lines = ["compute time per step and robot (timing.csv; batched variants share a step):"]
    for name in groups:
        t = timing.get(name)
        extra = ""
        for col in counters.get(name, ()):
            values = [r[col] for r in groups[name] if r.get(col) is not None]
            if values:
                extra += f"   {col} {fmt(sum(values), 'g')}"
        if t:
            lines.append(f"  {name:<24} median {float(t['step_us_median']):10.1f} us   "
                         f"p95 {float(t['step_us_p95']):10.1f} us{extra}")  # fmt: skip
    names = list(groups)
    pairs = [(a, b) for a in names for b in names if a < b]
    if len(names) > 1:
        lines.append("J on shared starts (the row variant lower / shared):")
    for a, b in pairs:
        ja = {r["run"]: r["J"] for r in groups[a] if r["lap"] == 1 and r["goal"] == 1}
        jb = {r["run"]: r["J"] for r in groups[b] if r["lap"] == 1 and r["goal"] == 1}
        shared = sorted(set(ja) & set(jb))
        if shared:
            lower = sum(ja[r] < jb[r] for r in shared)
            lines.append(f"  {a} < {b}: {lower}/{len(shared)}")
    return "\n".join(lines)


def robustness_matrix(rows: list[dict]) -> dict[tuple[str, str, str], tuple]:
    """``{(controller, disturbance, level): (success rate, median t_reached, median error)}``.

    Success: the run *reached* its goal (the stop rule's tolerance held at the end); the
    error is the final distance in the goal frame, √(x_end² + y_end²).
    """
    cells: dict[tuple[str, str, str], list[dict]] = {}
    for r in rows:
        cells.setdefault((r["controller"], r["disturbance"], r["level"]), []).append(r)
    out = {}
    for key, rs in cells.items():
        t = [r["t_reached"] for r in rs if r["t_reached"] is not None]
        err = [float(np.hypot(r.get("x_end", r["x_N"]), r.get("y_end", r["y_N"]))) for r in rs]
        out[key] = (
            float(np.mean([bool(r["reached"]) for r in rs])),
            float(np.median(t)) if t else None,
            float(np.median(err)),
        )
    return out


def robustness_table(rows: list[dict], wall_s: float | None = None) -> str:
    """Success rate / median t_reached / median final error, controller × disturbance × level.

    Below the table, for every controller: the disturbance classes where it succeeds in
    fewer than 95 % of the medium-level runs although some controller succeeds there.
    """
    m = robustness_matrix(rows)
    ctrls = list(dict.fromkeys(r["controller"] for r in rows))
    dists = list(dict.fromkeys(r["disturbance"] for r in rows))
    lines = [
        "robustness: success % (median t_reached s, median final |xy| error m)",
        f"{'disturbance':<14}{'level':<8}" + "".join(f"{c:>26}" for c in ctrls),
    ]
    for d in dists:
        for lv in LEVELS:
            if not any((c, d, lv) in m for c in ctrls):
                continue
            cells = []
            for c in ctrls:
                if (c, d, lv) not in m:
                    cells.append(f"{'-':>26}")
                    continue
                ok, t, e = m[(c, d, lv)]
                cells.append(f"{100 * ok:>6.0f}% ({fmt(t, '.1f'):>5}, {e:7.3f})".rjust(26))
            lines.append(f"{d:<14}{lv:<8}" + "".join(cells))
    lines += [_medium_shortfall(m, c, ctrls, dists) for c in ctrls]
    if wall_s is not None:
        lines.append(f"suite wall time: {wall_s:.1f} s")
    return "\n".join(lines)


def _medium_shortfall(m: dict, c: str, ctrls: list[str], dists: list[str]) -> str:
    """One line: where controller ``c`` falls below 95 % at medium while another succeeds."""
    short = []
    for d in dists:
        cell = m.get((c, d, "medium"))
        best = max((m[(o, d, "medium")][0] for o in ctrls if (o, d, "medium") in m), default=0)
        if cell is not None and best > 0 and cell[0] < MEDIUM_SUCCESS:
            short.append(f"{d} ({100 * cell[0]:.0f}%, best {100 * best:.0f}%)")
    return f"{c} below 95 % at medium where some controller succeeds: " + (
        ", ".join(short) if short else "none"
    )
