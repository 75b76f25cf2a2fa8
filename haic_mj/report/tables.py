"""Text tables from a results directory: the summary, and each figure set's own table
(the frontier's from frontier.csv).

The robustness tables, with their significance marks, live in ``report.robustness``.
"""

from __future__ import annotations

from pathlib import Path

from haic_mj.frontier.search import LONGER
from haic_mj.frontier.tables import read_frontier_csv
from haic_mj.reader import read_runs, read_summary
from haic_mj.report.cells import INTERVAL_LEGEND, markdown_table, median_cell, rate_cell
from haic_mj.report.data import by_variant, counter_columns, fmt, read_timing, scenario_variants
from haic_mj.report.robustness import robustness_table
from haic_mj.report.thesis import arena_table
from haic_mj.stats import sign_test


def table(summary: dict) -> str:
    """One row per variant: every rate and median with its 95 % interval, and the statuses.

    The intervals are summary.json's ``*_ci95`` (written once a run is complete); a
    summary without them (a run still going, an older haic-mj) shows the bare values.
    """
    head = ("variant", "reached", "converged", "settled", "t_conv median [s]", "t_conv max",
            "J median", "c_N median", "|y_N| median", "status")  # fmt: skip
    rows = []
    for name, s in summary["variants"].items():
        ci = s.get
        # one converged run has no interval (a summary written before
        # stats.bootstrap_median said so holds a zero-width one)
        t_conv_ci = ci("t_conv_median_ci95") if s["converged"] > 1 else None
        status = ", ".join(f"{k}:{v}" for k, v in s.get("statuses", {}).items())
        rows.append((
            name,
            rate_cell(s.get("reached", 0), s["attempts"], ci("reached_ci95"), counts=True),
            rate_cell(s["converged"], s["attempts"], ci("converged_ci95"), counts=True),
            rate_cell(s["settled"], s["settle_assessed"], ci("settled_ci95"), counts=True)
            if s["settle_assessed"] else "-",
            median_cell(s["t_conv_median"], t_conv_ci), fmt(s["t_conv_max"]),
            median_cell(s["J_median"], ci("J_median_ci95")),
            median_cell(s["c_N_median"], ci("c_N_median_ci95")),
            median_cell(s["abs_y_N_median"], ci("abs_y_N_median_ci95")), status,
        ))  # fmt: skip
    complete = any("J_median_ci95" in s for s in summary["variants"].values())
    legend = INTERVAL_LEGEND if complete else "no intervals yet: the run is not complete"
    return f"scenario: {summary['scenario']}\n\n{markdown_table(head, rows)}\n\n{legend}\n"


def extra_tables(path: Path) -> str:
    """The tables of the scenario's figure sets (``report.figures``), one after another."""
    summary = read_summary(path)
    figs = summary["resolved"].get("report", {}).get("figures", [])
    rows = read_runs(path) if figs else []
    out = []
    if "arena" in figs:
        out.append(arena_table(rows, scenario_variants(summary, path)))
    if "robustness" in figs:
        primary = summary["resolved"].get("report", {}).get("primary")
        out.append(robustness_table(rows, summary.get("wall_s"), primary))
    if "compare" in figs or "sweep" in figs:
        variants = summary["variants"].items()
        counters = {name: counter_columns(s.get("controller", "")) for name, s in variants}
        out.append(compare_table(rows, read_timing(path), counters))
    if "frontier" in figs and (path / "frontier.csv").exists():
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
    """Compute cost per variant, and each variant's J against every other on shared starts.

    Each variant's compute row ends with the total of every per-attempt counter its
    controller declares (``counters``: variant -> runs.csv columns, e.g. MPC's
    ``solver_failures``), where runs.csv holds values for it. "J lower" counts the starts
    both variants ran (same run index) where the first variant had the lower J — the
    thesis' Figure 4-2 comparison of HAIC and MPC — with its Wilson interval and the
    two-sided sign test of lower against higher (ties left out).
    """
    groups = by_variant(rows)
    counters = counters or {}
    compute = []
    for name in groups:
        t = timing.get(name)
        extra = []
        for col in counters.get(name, ()):
            values = [r[col] for r in groups[name] if r.get(col) is not None]
            if values:
                extra.append(f"{col} {fmt(sum(values), 'g')}")
        if t:
            compute.append((name, f"{float(t['step_us_median']):.1f}",
                            f"{float(t['step_us_p95']):.1f}", ", ".join(extra) or "-"))  # fmt: skip
    head = ("variant", "median [us]", "p95 [us]", "counters")
    lines = ["compute time per step and robot (timing.csv; batched variants share a step):", "",
             markdown_table(head, compute)]  # fmt: skip
    shared = _shared_starts(groups)
    if shared:
        lines += ["", "J on shared starts (first lap, first goal):", "",
                  markdown_table(("a < b", "J of a lower", "share", "sign test p"), shared), "",
                  "share: of the shared starts, with its 95 % Wilson interval; sign test: "
                  "exact, two-sided, J lower against J higher (ties left out)"]  # fmt: skip
    return "\n".join(lines)


def _shared_starts(groups: dict[str, list[dict]]) -> list[tuple[str, ...]]:
    """One row per pair of variants (in name order) that ran some of the same starts."""
    out: list[tuple[str, ...]] = []
    names = list(groups)
    for a, b in [(a, b) for a in names for b in names if a < b]:
        ja = {r["run"]: r["J"] for r in groups[a] if r["lap"] == 1 and r["goal"] == 1}
        jb = {r["run"]: r["J"] for r in groups[b] if r["lap"] == 1 and r["goal"] == 1}
        shared = sorted(set(ja) & set(jb))
        if shared:
            lower = sum(ja[r] < jb[r] for r in shared)
            higher = sum(ja[r] > jb[r] for r in shared)
            out.append((f"{a} < {b}", f"{lower}/{len(shared)}", rate_cell(lower, len(shared)),
                        f"{sign_test(lower, higher):.2g}"))  # fmt: skip
    return out


def _frontier_cell(r: dict) -> str:
    """One level's frontier in a few characters: ``0.31 [0.25, 0.38] 32/32, 1/8``, or
    beyond the range; then its flags."""
    st = r["status"]
    if st == "above":
        text = f"beyond range (passes at {fmt(r['m_pass'])}, {_seeds(r, 'pass')})"
    elif st == "below":
        text = f"fails at the mild end ({fmt(r['m_fail'])}, {_seeds(r, 'fail')})"
    else:
        text = (f"{fmt(r['estimate'])} [{fmt(r['m_pass'])}, {fmt(r['m_fail'])}] "
                f"{_seeds(r, 'pass')}, {_seeds(r, 'fail')}")  # fmt: skip
        text += " (probe budget)" if st == "max_probes" else ""
    flags = [f for f, col in (("non-monotone", "non_monotone"), ("time-limited", "time_limited"))
             if r.get(col)]  # fmt: skip
    return text + (f" ({', '.join(flags)})" if flags else "")


def _seeds(r: dict, end: str) -> str:
    """A bracket end's successes/trials, ``*`` where its seeds stopped at the cap with the
    level still inside their Wilson interval."""
    cap = "*" if r.get(f"{end}_seeds") == "cap" else ""
    return f"{int(r[f'{end}_successes'])}/{int(r[f'{end}_trials'])}{cap}"


def frontier_markdown(rows: list[dict]) -> str:
    """frontier.csv's table: per class and controller, each level's frontier and bracket."""
    levels = sorted({r["level"] for r in rows}, reverse=True)
    head = ["class", "controller", *[f"success < {100 * lv:g} %" for lv in levels], "probes",
            "run [s]"]  # fmt: skip
    body = []
    keys: list[tuple[str, str]] = []
    for r in rows:
        if (r["class"], r["controller"]) not in keys:
            keys.append((r["class"], r["controller"]))
    for cls, ctrl in keys:
        mine = {r["level"]: r for r in rows if r["class"] == cls and r["controller"] == ctrl}
        cells = [_frontier_cell(mine[lv]) for lv in levels]
        first = next(iter(mine.values()))
        body.append([cls, ctrl, *cells, str(int(first["probes"] or 0)), fmt(first.get("timeout"))])
    note = ("magnitude at which the success rate falls below each level: the interpolated "
            "estimate [last probe that passed, first that failed], then the successes/trials "
            "at both (*: the seed cap reached with the level still inside the 95 % Wilson "
            "interval; otherwise the interval excludes it); (non-monotone): a scan point "
            "beyond the first failure passes again, so the frontier is the first failure "
            "from the mild end; (time-limited): a bracket end's verdict changes when its "
            f"seeds run {LONGER:g} x longer (run [s]: the class's run length), so the frontier "
            "measures the run length; rates, intervals and the longer runs' rates are in "
            "frontier.csv")  # fmt: skip
    return note + "\n\n" + markdown_table(head, body, left=2)
