"""Wall time per run of every controller of the robustness suite, before and after a change.

The robustness suite (``scenarios/robustness.yaml``: 37 cells x 20 seeds per controller)
is the longest shipped job, and its cost is the sum of each controller's. This script
runs each controller of the suite *alone* on a cut of it (default: three cells, nominal,
a hard push and a slippery floor, at the suite's 20 seeds, so that a variant is one
lockstep batch of 20 runs as in the suite: with fewer, the per-period Python of a batch
is shared by fewer runs and a run looks dearer than it is), under two settings, in
alternating rounds on the same cores, and prints the seconds per run of each (wall and
CPU), their ratio, and the full suite's time that the per-run figures imply.

A setting is a list of ``--set`` items. An item ``TYPE:key=value`` applies to the
controllers of that type only, at their own keys (``mpc_deployable:params.solver=fatrop``);
any other item to the scenario (``plant.timestep=0.004``). The defaults compare today's
settings with none changed against themselves, which measures the noise floor; give
``--after`` (and ``--before``, for a change already made: the old setting) to compare.

Usage::

    python benchmarks/suite_cost.py [--rounds 2] [--workers 1] [--cells all]
        [--before ITEM ...] [--after ITEM ...] [--only LABEL ...]
"""

from __future__ import annotations

import argparse
import json
import resource
import time

import numpy as np
from _bench import fresh_out

from haic_mj import api
from haic_mj.scenario import apply_override

CELLS = ["nominal:none", "push:hard", "floor:hard"]


def cpu_seconds() -> float:
    """User + system CPU of this process and of its finished children (pool workers)."""
    own, kids = (
        resource.getrusage(resource.RUSAGE_SELF),
        resource.getrusage(resource.RUSAGE_CHILDREN),
    )
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def controller_with(controller: dict, items: list[str]) -> dict:
    """``controller`` with the ``TYPE:key=value`` items of its type applied."""
    raw = {"c": json.loads(json.dumps(controller))}
    for item in items:
        kind, _, rest = item.partition(":")
        if rest and kind == controller["type"]:
            apply_override(raw["c"], rest)
    return raw["c"]


def cut(base: dict, cells: list[str], seeds: int) -> list[str]:
    """The ``--set`` items that keep ``cells`` of the suite, ``seeds`` runs each."""
    suite: dict[str, dict] = {}
    for cell in cells:
        cls, level = cell.split(":")
        suite.setdefault(cls, {})[level] = base["suite"][cls][level]
    return [f"suite={json.dumps(suite)}", f"repeats={seeds}", "report.primary=null"]


def timed(controller: dict, items: list[str], common: list[str], workers: int):
    """Wall and CPU seconds of one ``api.run`` of ``controller`` alone, and its runs."""
    scenario_items = [i for i in items if ":" not in i.split("=", 1)[0]]
    overrides = [*common, f"controllers=[{json.dumps(controller_with(controller, items))}]"]
    scenario = api.load("robustness", [*overrides, *scenario_items])
    wall0, cpu0 = time.perf_counter(), cpu_seconds()
    results = api.run(scenario, out=fresh_out(), workers=workers)
    n_runs = len(results.runs)  # one goal per run in the suite: a row is a run
    return np.array([time.perf_counter() - wall0, cpu_seconds() - cpu0]), n_runs


def time_one(controller: dict, items: list[str], common: list[str], workers: int):
    """Seconds per run (wall, CPU) of ``controller`` on the cut, under ``items``: less the
    cost of starting a run (the same cut stopped after one period), which the full suite
    pays once and not per run."""
    spent, n_runs = timed(controller, items, common, workers)
    start, _ = timed(controller, items, [*common, "stop.timeout=0.1", "stop.hold=0.1"], workers)
    return (spent - start) / n_runs


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=2, help="alternating rounds (default 2)")
    ap.add_argument("--workers", type=int, default=1, help="processes per run (default 1)")
    ap.add_argument("--seeds", type=int, default=20, help="seeds per cell (default 20)")
    ap.add_argument("--cells", nargs="+", default=CELLS, help="class:level, or 'all'")
    ap.add_argument("--before", nargs="*", default=[], help="--set items of the old setting")
    ap.add_argument("--after", nargs="*", default=[], help="--set items of the new setting")
    ap.add_argument("--only", nargs="*", default=None, help="controller labels to time")
    args = ap.parse_args()

    base = api.load("robustness").raw
    cells = args.cells
    if cells == ["all"]:
        cells = [f"{c}:{lvl}" for c, levels in base["suite"].items() for lvl in levels]
    common = cut(base, cells, args.seeds)
    controllers = [c for c in base["controllers"] if args.only is None or label(c) in args.only]
    per_suite = sum(len(levels) for levels in base["suite"].values()) * base["repeats"]
    print(f"cut: {len(cells)} cells x {args.seeds} seed(s); workers {args.workers}; "
          f"before {args.before or 'as shipped'}; after {args.after or 'as shipped'}")  # fmt: skip
    times: dict[tuple[str, str], list[np.ndarray]] = {}
    for r in range(args.rounds):
        order = [("before", args.before), ("after", args.after)]
        for side, items in order if r % 2 == 0 else order[::-1]:
            for c in controllers:
                times.setdefault((label(c), side), []).append(
                    time_one(c, items, common, args.workers)
                )
    print(f"{'controller':<28} {'before s/run':>13} {'after s/run':>12} {'ratio':>6} "
          f"{'CPU before':>11} {'CPU after':>10}")  # fmt: skip
    total = {"before": 0.0, "after": 0.0}
    for c in controllers:
        b, a = (np.median(np.array(times[(label(c), s)]), axis=0) for s in ("before", "after"))
        total["before"] += b[0] * per_suite
        total["after"] += a[0] * per_suite
        print(f"{label(c):<28} {b[0]:>13.3f} {a[0]:>12.3f} {b[0] / a[0]:>6.2f} "
              f"{b[1]:>11.3f} {a[1]:>10.3f}")  # fmt: skip
    who = "its controllers" if args.only is None else "the controllers timed"
    print(f"{who} in the full suite ({per_suite} runs each) at these rates, workers "
          f"{args.workers}: before {total['before'] / 60:.1f} min, after "
          f"{total['after'] / 60:.1f} min (ratio {total['before'] / total['after']:.2f}); "
          "medians of rounds; the cut's cells' per-run costs, start-up taken off")  # fmt: skip


def label(controller: dict) -> str:
    return controller.get("label") or controller["type"]


if __name__ == "__main__":
    main()
