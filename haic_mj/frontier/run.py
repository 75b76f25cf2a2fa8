"""Running a frontier search into a results directory, round by round.

Each round asks :mod:`haic_mj.frontier.search` for the next magnitudes of every
(variant, class) still open, builds one *round scenario* — the scenario with the
``frontier:`` section replaced by a ``suite:`` of those probes and ``only:`` naming the
probe variants, ``repeats = seeds_per_probe`` — and hands it to the caller's
``run_round`` (:func:`haic_mj.api.run_into` on the run's one executor) into
``DIR/rounds/NNN/``: an ordinary results directory, every finished batch on disk at
once. A probe's runs are runs 0..n-1 of its variant, so their seeds come from the
scenario seed and the run index only: a probe gives the same rows whichever round it
ran in.

Resuming re-derives the rounds from the rows on disk: a finished round is read back, an
interrupted one is resumed (only its missing runs are simulated), and each round's
scenario is checked to be the one the search asks for now. The next round always reads
the previous rounds from disk, so a resumed search takes exactly the steps of an
uninterrupted one and writes the same bytes.

Imports the recorder and the scenario loader; never the runner's executors (a search is
a caller of the run path, which it is handed) nor the report.
"""

from __future__ import annotations

import copy
import json
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

from haic_mj import record
from haic_mj.frontier.search import Axis, Counts, next_probes
from haic_mj.frontier.tables import frontier_rows, write_frontier_csv
from haic_mj.metrics import run_columns
from haic_mj.record import ResultsWriter
from haic_mj.scenario import ScenarioError, from_mapping, load_scenario
from haic_mj.scenario.frontier import substitute

if TYPE_CHECKING:
    from haic_mj.scenario import Scenario

#: How a search runs one round: its writer (a fresh or a resumed round directory) and the
#: progress callable, run to the end (:func:`haic_mj.api.run_into`).
RunRound = Callable[[ResultsWriter, Callable[[int], None] | None], object]

ROUNDS = "rounds"
#: The runs.csv columns a frontier adds after ``level``: the round and the number probed.
EXTRA_COLUMNS = ("round", "magnitude")
#: A probe: (base variant name, class, magnitude).
Probe = tuple[str, str, float]


@runtime_checkable
class RoundProgress(Protocol):
    """A progress callable that is told each round's size before the round's runs start.

    A search's rounds are planned one after another from the results so far, so no total
    is known when it starts: a progress that has ``start_round`` (``api.Progress``) is
    given each round's index and its true number of goal attempts (those a resumed round
    still lacks), then counts that round's attempts as any progress callable does. A
    plain callable just gets the counts of every round in turn.
    """

    def __call__(self, n: int) -> None: ...

    def start_round(self, index: int, total: int) -> None: ...


def axes(scenario: Scenario) -> dict[str, Axis]:
    """The search settings of every class of the scenario's ``frontier:`` section."""
    fr = scenario.model.frontier
    assert fr is not None
    return {
        name: Axis(
            lo=float(c.range[0]),
            hi=float(c.range[1]),
            worse=c.worse,
            integer=c.integer,
            log=c.log,
            tolerance=float(fr.tolerance),
            max_probes=fr.max_probes,
            scan=fr.scan,
        )
        for name, c in fr.classes.items()
    }


def level_name(m: float, integer: bool) -> str:
    """How a magnitude names its suite level (and runs.csv's ``level``)."""
    return str(int(m)) if integer else repr(m)


def plan_round(scenario: Scenario, counts: dict[tuple[str, str], Counts]) -> list[Probe]:
    """Every probe of the next round, in a fixed order (classes, variants, magnitudes)."""
    fr = scenario.model.frontier
    assert fr is not None
    probes: list[Probe] = []
    for cls, axis in axes(scenario).items():
        for v in scenario.variants:
            key = (v.name, cls)
            probes += [(v.name, cls, m) for m in next_probes(axis, counts.get(key, {}), fr.levels)]
    return probes


def round_raw(scenario: Scenario, probes: list[Probe], index: int) -> dict:
    """The mapping of one round's scenario: the probes as a suite, ``only`` their variants."""
    fr = scenario.model.frontier
    assert fr is not None
    raw = copy.deepcopy(scenario.raw)
    raw.pop("frontier", None)
    raw["name"] = f"{scenario.name}-round{index:03d}"
    raw["repeats"] = fr.seeds_per_probe
    raw["report"] = {"figures": []}
    suite: dict[str, dict[str, list]] = {}
    for _, cls, m in probes:
        c = fr.classes[cls]
        value = int(m) if c.integer else m
        suite.setdefault(cls, {})[level_name(m, c.integer)] = [substitute(c.disturbance, value)]
    raw["suite"] = suite
    raw["only"] = [f"{name} {cls}:{level_name(m, fr.classes[cls].integer)}"
                   for name, cls, m in probes]  # fmt: skip
    return raw


def run_frontier(
    writer: ResultsWriter, run_round: RunRound, progress: Callable[[int], None] | None = None
) -> None:
    """Run (or finish) the frontier search of ``writer.scenario`` into its directory,
    each round through ``run_round``; the directory is complete at the end.

    What an interruption leaves (resumable rounds) is the caller's to keep:
    :func:`haic_mj.api.run_into` closes ``writer`` as it does for a plain run.
    """
    scenario = writer.scenario
    counts: dict[tuple[str, str], Counts] = {}
    rows: list[dict] = []
    index = 0
    while probes := plan_round(scenario, counts):
        rdir = writer.dir / ROUNDS / f"{index:03d}"
        got = _round(rdir, scenario, probes, index, run_round, progress)
        _count(scenario, got, counts)
        rows += got
        index += 1
    _finish(writer, counts, rows, index)


def _round(rdir: Path, scenario, probes, index, run_round: RunRound, progress) -> list[dict]:
    """Run round ``index`` into ``rdir`` (or resume it, or read it back); its rows."""
    sc = from_mapping(round_raw(scenario, probes, index), scenario.path)
    if rdir.exists():
        held = load_scenario(record.source(rdir))
        if record.scenario_digest(held.resolved()) != record.scenario_digest(sc.resolved()):
            raise ScenarioError(f"{rdir}: holds other probes than the search asks for now; "
                                "delete it (and the rounds after it) and resume again")  # fmt: skip
        w = ResultsWriter.resume(rdir, held)
        if w.complete:
            w.close(keep=True)
            return _tagged(record.read_runs(rdir), sc, index)
    else:
        rdir.parent.mkdir(parents=True, exist_ok=True)
        w = ResultsWriter.create(rdir, sc)
    if isinstance(progress, RoundProgress):
        progress.start_round(index, (sc.run_count() - len(w.done())) * len(sc.goal_sequence()))
    run_round(w, progress)
    return _tagged(record.read_runs(rdir), sc, index)


def _tagged(rows: list[dict], sc, index: int) -> list[dict]:
    """The round's rows with its index and each row's magnitude as a number."""
    by_name = {v.name: v for v in sc.variants}
    out = []
    for r in rows:
        v = by_name[r["variant"]]
        out.append({**r, "round": index, "magnitude": float(v.level)})
    return out


def _count(scenario, rows: list[dict], counts: dict[tuple[str, str], Counts]) -> None:
    """Add a round's (successes, trials) per probe: success is the run's ``reached``."""
    for r in rows:
        base = r["variant"].rsplit(" ", 1)[0]
        per = counts.setdefault((base, r["disturbance"]), {})
        s, n = per.get(r["magnitude"], (0, 0))
        per[r["magnitude"]] = (s + bool(r["reached"]), n + 1)


def _finish(writer: ResultsWriter, counts, rows: list[dict], rounds: int) -> None:
    """frontier.csv, runs.csv, timing.csv, events.csv (every round's rows) and summary.json;
    the directory is complete."""
    scenario = writer.scenario
    table = frontier_rows(scenario.model.frontier, axes(scenario), counts, scenario.variants)
    write_frontier_csv(writer.dir / "frontier.csv", table)
    cols = list(run_columns(scenario))
    at = cols.index("level") + 1
    columns = cols[:at] + list(EXTRA_COLUMNS) + cols[at:]
    record.atomic_write(writer.dir / "runs.csv", record.csv_text(columns, rows))
    for name in ("timing.csv", "events.csv"):  # each round's, one after another
        texts = [(writer.dir / ROUNDS / f"{i:03d}" / name).read_text() for i in range(rounds)]
        head = texts[0].split("\n", 1)[0] + "\n" if texts else ""
        record.atomic_write(writer.dir / name, head + "".join(t.split("\n", 1)[1] for t in texts))
    variants: dict[str, Any] = {}
    wall = 0.0
    for i in range(rounds):
        s = record.read_summary(writer.dir / ROUNDS / f"{i:03d}")
        variants.update(s["variants"])
        wall += float(s.get("wall_s") or 0.0)
    summary = record.read_summary(writer.dir)
    summary.update(complete=True, variants=variants, wall_s=round(wall, 3),
                   frontier={"rounds": rounds, "runs": len(rows), "results": table})  # fmt: skip
    summary.pop("runs_done", None)
    summary.pop("runs_expected", None)
    record.atomic_write(writer.dir / "summary.json", json.dumps(summary, indent=2) + "\n")
    shutil.rmtree(writer.dir / record.PARTS, ignore_errors=True)
    writer.complete = True
    writer.wall_s = wall
    writer.close(keep=True)
