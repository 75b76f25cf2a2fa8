"""One figure per class: success rate ± 95 % Wilson interval against the magnitude.

Every controller of the search in one panel, the levels as horizontal lines, and each
controller's frontier estimates marked on them. Read from the results directory only
(runs.csv's ``disturbance`` and ``magnitude`` columns, frontier.csv), never re-simulated.
"""

from __future__ import annotations

from pathlib import Path

from haic_mj.frontier.tables import read_frontier_csv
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
            counts: dict[float, list[int]] = {}
            for r in mine:
                if r["variant"].rsplit(" ", 1)[0] == ctrl:
                    c = counts.setdefault(float(r["magnitude"]), [0, 0])
                    c[0] += bool(r["reached"])
                    c[1] += 1
            ms = sorted(counts)
            p = [counts[m][0] / counts[m][1] for m in ms]
            ci = [wilson(*counts[m]) or (0.0, 0.0) for m in ms]
            err = [[pi - lo for pi, (lo, _) in zip(p, ci, strict=True)],
                   [hi - pi for pi, (_, hi) in zip(p, ci, strict=True)]]  # fmt: skip
            line = ax.errorbar(ms, p, yerr=err, marker="o", ms=4, capsize=3, label=ctrl,
                               alpha=0.85, zorder=3 + i)  # fmt: skip
            for r in table:
                if r["class"] == cls and r["controller"] == ctrl and r["estimate"] is not None:
                    ax.plot([r["estimate"]], [r["level"]], "x", color=line[0].get_color(), ms=9)
        for level in sorted({r["level"] for r in table}):
            ax.axhline(level, color="grey", lw=0.8, ls="--")
        if spec.get("log"):
            ax.set_xscale("log")
        ax.set_xlabel(f"{cls}: magnitude m, worse {spec.get('worse', 'increasing')}")
        ax.set_ylabel("success rate")
        ax.set_ylim(-0.05, 1.05)
        ax.set_title(_flow(spec["disturbance"]).replace("$", r"\$"), fontsize=8)
        ax.legend(fontsize=7, loc="best")
        written.append(save(fig, out_dir / f"frontier_{cls}.png"))
    return written


def _flow(node) -> str:
    """A disturbance template as it is written in YAML: ``{type: push, impulse: [0, $m]}``."""
    if isinstance(node, dict):
        return "{" + ", ".join(f"{k}: {_flow(v)}" for k, v in node.items()) + "}"
    if isinstance(node, list | tuple):
        return "[" + ", ".join(_flow(v) for v in node) + "]"
    return str(node)
