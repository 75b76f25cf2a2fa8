"""One figure per class: success rate ± 95 % Wilson interval against the magnitude.

Every controller of the search in one panel, the levels as horizontal lines, and each
controller's frontier estimates marked on them; the time-limit check's longer runs at the
bracket ends as open circles, and a controller's flags (non-monotone, time-limited) in
its legend entry. Read from the results directory only (runs.csv's ``disturbance``,
``magnitude`` and ``longer`` columns, frontier.csv), never re-simulated.
"""

from __future__ import annotations

from pathlib import Path

from haic_mj.frontier.search import LONGER
from haic_mj.frontier.tables import read_frontier_csv, searched_variant
from haic_mj.plotting import pyplot, save
from haic_mj.record import read_runs, read_summary
from haic_mj.stats import wilson


def frontier_figures(path: Path, out_dir: Path) -> list[Path]:
    """``figures/frontier_<class>.png`` for every class of ``path``'s frontier.csv."""
    plt = pyplot()
    path = Path(path)
    table = read_frontier_csv(path / "frontier.csv")
    rows = read_runs(path)
    classes = read_summary(path)["resolved"]["frontier"]["classes"]
    written = []
    for cls, spec in classes.items():
        fig, ax = plt.subplots(figsize=(6.4, 3.8))
        mine = [r for r in rows if r["disturbance"] == cls]
        ctrls = list(dict.fromkeys(r["controller"] for r in table if r["class"] == cls))
        for i, ctrl in enumerate(ctrls):
            mark = [r for r in table if r["class"] == cls and r["controller"] == ctrl]
            flags = [f for f, col in (("non-monotone", "non_monotone"),
                                      ("time-limited", "time_limited"))
                     if any(r.get(col) for r in mark)]  # fmt: skip
            label = ctrl + (f" ({', '.join(flags)})" if flags else "")
            mine_c = [r for r in mine if searched_variant(r["variant"]) == ctrl]
            ms, p, err = _rates([r for r in mine_c if not r.get("longer")])
            line = ax.errorbar(ms, p, yerr=err, marker="o", ms=4, capsize=3, label=label,
                               alpha=0.85, zorder=3 + i)  # fmt: skip
            colour = line[0].get_color()
            lms, lp, _ = _rates([r for r in mine_c if r.get("longer")])
            ax.plot(lms, lp, "o", mfc="none", mec=colour, ms=8, zorder=3 + i)
            for r in mark:
                if r["estimate"] is not None:
                    ax.plot([r["estimate"]], [r["level"]], "x", color=colour, ms=9)
        for level in sorted({r["level"] for r in table}):
            ax.axhline(level, color="grey", lw=0.8, ls="--")
        if spec.get("log"):
            ax.set_xscale("log")
        run_s = next((r for r in table if r["class"] == cls), {}).get("timeout")
        runs = (f"; runs of {run_s:g} s (open circles: the bracket ends run {LONGER:g} x "
                "longer)" if run_s else "")  # fmt: skip
        ax.set_xlabel(f"{cls}: magnitude m, worse {spec.get('worse', 'increasing')}{runs}",
                      fontsize=8)  # fmt: skip
        ax.set_ylabel("success rate")
        ax.set_ylim(-0.05, 1.05)
        ax.set_title(_flow(spec["disturbance"]).replace("$", r"\$"), fontsize=8)
        ax.legend(fontsize=7, loc="best")
        written.append(save(fig, out_dir / f"frontier_{cls}.png"))
    return written


def _rates(rows: list[dict]) -> tuple[list[float], list[float], list[list[float]]]:
    """Per magnitude, mildest first: the success rate and its Wilson interval as error bars."""
    counts: dict[float, list[int]] = {}
    for r in rows:
        c = counts.setdefault(float(r["magnitude"]), [0, 0])
        c[0] += bool(r["reached"])
        c[1] += 1
    ms = sorted(counts)
    p = [counts[m][0] / counts[m][1] for m in ms]
    ci = [wilson(*counts[m]) or (0.0, 0.0) for m in ms]
    err = [[pi - lo for pi, (lo, _) in zip(p, ci, strict=True)],
           [hi - pi for pi, (_, hi) in zip(p, ci, strict=True)]]  # fmt: skip
    return ms, p, err


def _flow(node) -> str:
    """A disturbance template as it is written in YAML: ``{type: push, impulse: [0, $m]}``."""
    if isinstance(node, dict):
        return "{" + ", ".join(f"{k}: {_flow(v)}" for k, v in node.items()) + "}"
    if isinstance(node, list | tuple):
        return "[" + ", ".join(_flow(v) for v in node) + "]"
    return str(node)
