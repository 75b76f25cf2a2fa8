"""Running a frontier search into a results directory, round by round.

Each step asks :mod:`haic_mj.frontier.search`, for every (variant, class), for its next
probes and seed top-ups, or, once its search is over, for the time-limit check of its
bracket ends: *jobs*, each a block of seeds of one probe at one run length
(:func:`plan_step`). The jobs of one block of seeds make one *round scenario* — the
scenario with the ``frontier:`` section replaced by a ``suite:`` of the probes, a grid
over ``stop.timeout`` of their run lengths, ``only:`` naming the probe variants, and the
block's ``seed`` and ``repeats`` — handed to the caller's ``run_round``
(:func:`haic_mj.api.run_into` on the run's one executor) into ``DIR/rounds/NNN/``: an
ordinary results directory, every finished batch on disk at once. A probe's first seeds
are runs 0..n-1 of the scenario's seed, a top-up's runs 0..k-1 of a seed derived from
the scenario's and the block's first seed (:func:`block_seed`): a probe gives the same
rows whichever round it ran in.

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
import itertools
import json
import shutil
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

from haic_mj import record
from haic_mj.frontier.search import Axis, Counts, bracket_ends, next_round
from haic_mj.frontier.tables import frontier_rows, searched_variant, write_frontier_csv
from haic_mj.metrics import run_columns
from haic_mj.record import ResultsWriter
from haic_mj.scenario import ScenarioError, from_mapping, load_scenario
from haic_mj.scenario.frontier import run_length, substitute

if TYPE_CHECKING:
    from haic_mj.scenario import Scenario

#: How a search runs one round: its writer (a fresh or a resumed round directory) and the
#: progress callable, run to the end (:func:`haic_mj.api.run_into`).
RunRound = Callable[[ResultsWriter, Callable[[int], None] | None], object]

ROUNDS = "rounds"
#: The runs.csv columns a frontier adds after ``level``: the round, the magnitude probed,
#: the run length (s) and whether the run is the time-limit check's longer one.
EXTRA_COLUMNS = ("round", "magnitude", "timeout", "longer")
#: A probe: (base variant name, class, magnitude).
Probe = tuple[str, str, float]


@dataclass(frozen=True)
class Job:
    """Seeds ``first .. first + count - 1`` of one probe, at its class's run length or, for
    the time-limit check (``longer``), at the longer one."""

    variant: str
    cls: str
    m: float
    first: int
    count: int
    longer: bool = False


@dataclass
class State:
    """What the rounds so far found: per (variant, class), each magnitude's (successes,
    trials) at the class's run length and at the longer one, and the seed blocks run."""

    counts: dict[tuple[str, str], Counts] = field(default_factory=dict)
    longer: dict[tuple[str, str], Counts] = field(default_factory=dict)
    blocks: dict[tuple[str, str, float], list[tuple[int, int]]] = field(default_factory=dict)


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


def block_seed(seed: int, first: int) -> int:
    """The scenario seed of the round that runs a probe's seeds ``first ..`` as its runs
    0 ..: the scenario's own seed for a probe's first seeds (runs 0..n-1 of the scenario,
    the tasks every other scenario with this seed draws), and one derived from
    ``(seed, first)`` for a top-up, so every controller's top-up sees the same new tasks."""
    if first == 0:
        return seed
    return int(np.random.SeedSequence([seed, first]).generate_state(1, np.uint64)[0]) >> 1


def plan_step(scenario: Scenario, state: State) -> list[Job]:
    """Every job of the next step, in a fixed order (classes, variants, magnitudes).

    A (variant, class) whose search goes on gets its next probes and top-ups
    (:func:`~haic_mj.frontier.search.next_round`); one whose search is over gets the
    time-limit check: every block of seeds its bracket ends ran, run again longer.
    """
    fr = scenario.model.frontier
    assert fr is not None
    jobs: list[Job] = []
    for cls, axis in axes(scenario).items():
        for v in scenario.variants:
            key = (v.name, cls)
            per = state.counts.get(key, {})
            todo = next_round(axis, per, fr.levels, fr.seeds_per_probe, fr.max_seeds)
            jobs += [Job(v.name, cls, m, per.get(m, (0, 0))[1], k) for m, k in todo.items()]
            if todo or not per:
                continue
            done = state.longer.get(key, {})
            for m in bracket_ends(axis, per, fr.levels):
                jobs += [Job(v.name, cls, m, first, k, longer=True)
                         for first, k in state.blocks[(v.name, cls, m)]
                         if first >= done.get(m, (0, 0))[1]]  # fmt: skip
    return jobs


def rounds_of(jobs: list[Job]) -> list[list[Job]]:
    """A step's jobs as rounds: one per block of seeds (a round's runs share its seed and
    count), the first seeds' first."""
    key = lambda j: (j.first, j.count)  # noqa: E731
    return [list(g) for _, g in itertools.groupby(sorted(jobs, key=key), key=key)]


def job_name(scenario: Scenario, job: Job) -> str:
    """The round variant that runs ``job``: the variant, its run length, its probe."""
    fr = scenario.model.frontier
    assert fr is not None
    timeout = run_length(fr, job.cls, scenario.model.stop.timeout)[job.longer]
    level = level_name(job.m, fr.classes[job.cls].integer)
    return f"{job.variant} timeout={timeout:g} {job.cls}:{level}"


def round_raw(scenario: Scenario, jobs: list[Job], index: int) -> dict:
    """The mapping of one round's scenario: its block's seed and count, the probes as a
    suite, every run length as a grid over ``stop.timeout``, ``only`` the jobs' variants."""
    fr = scenario.model.frontier
    assert fr is not None
    raw = copy.deepcopy(scenario.raw)
    raw.pop("frontier", None)
    raw["name"] = f"{scenario.name}-round{index:03d}"
    raw["seed"] = block_seed(scenario.model.seed, jobs[0].first)
    raw["repeats"] = jobs[0].count
    raw["report"] = {"figures": []}
    suite: dict[str, dict[str, list]] = {}
    for j in jobs:
        c = fr.classes[j.cls]
        value = int(j.m) if c.integer else j.m
        suite.setdefault(j.cls, {})[level_name(j.m, c.integer)] = [substitute(c.disturbance, value)]
    raw["suite"] = suite
    timeouts = {run_length(fr, j.cls, scenario.model.stop.timeout)[j.longer] for j in jobs}
    raw["stop"] = {k: v for k, v in (raw.get("stop") or {}).items() if k != "timeout"}
    raw["grid"] = {**(raw.get("grid") or {}), "stop.timeout": sorted(timeouts)}
    raw["only"] = [job_name(scenario, j) for j in jobs]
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
    state = State()
    rows: list[dict] = []
    index = 0
    while jobs := plan_step(scenario, state):
        for group in rounds_of(jobs):
            rdir = writer.dir / ROUNDS / f"{index:03d}"
            got = _round(rdir, scenario, group, index, run_round, progress)
            _count(state, group, got)
            rows += got
            index += 1
    _finish(writer, state, rows, index)


def _round(rdir: Path, scenario, jobs, index, run_round: RunRound, progress) -> list[dict]:
    """Run round ``index`` into ``rdir`` (or resume it, or read it back); its rows."""
    sc = from_mapping(round_raw(scenario, jobs, index), scenario.path)
    if rdir.exists():
        held = load_scenario(record.source(rdir))
        if record.scenario_digest(held.resolved()) != record.scenario_digest(sc.resolved()):
            raise ScenarioError(f"{rdir}: holds other probes than the search asks for now; "
                                "delete it (and the rounds after it) and resume again")  # fmt: skip
        w = ResultsWriter.resume(rdir, held)
        if w.complete:
            w.close(keep=True)
            return _tagged(scenario, record.read_runs(rdir), jobs, index)
    else:
        rdir.parent.mkdir(parents=True, exist_ok=True)
        w = ResultsWriter.create(rdir, sc)
    if isinstance(progress, RoundProgress):
        progress.start_round(index, (sc.run_count() - len(w.done())) * len(sc.goal_sequence()))
    run_round(w, progress)
    return _tagged(scenario, record.read_runs(rdir), jobs, index)


def _tagged(scenario, rows: list[dict], jobs: list[Job], index: int) -> list[dict]:
    """The round's rows with its index, each row's magnitude, run length and check, and
    ``run`` as the seed's index within its probe (the block's first seed + the round's run)."""
    by_name = {job_name(scenario, j): j for j in jobs}
    out = []
    for r in rows:
        j = by_name[r["variant"]]
        timeout = run_length(scenario.model.frontier, j.cls, scenario.model.stop.timeout)
        out.append({**r, "run": j.first + r["run"], "round": index, "magnitude": j.m,
                    "timeout": timeout[j.longer], "longer": j.longer})  # fmt: skip
    return out


def _count(state: State, jobs: list[Job], rows: list[dict]) -> None:
    """Add a round's (successes, trials) per probe (success is the run's ``reached``) and
    note each block of seeds run at the class's run length."""
    for j in jobs:
        if not j.longer:
            state.blocks.setdefault((j.variant, j.cls, j.m), []).append((j.first, j.count))
    for r in rows:
        table = state.longer if r["longer"] else state.counts
        per = table.setdefault((searched_variant(r["variant"]), r["disturbance"]), {})
        s, n = per.get(r["magnitude"], (0, 0))
        per[r["magnitude"]] = (s + bool(r["reached"]), n + 1)


def _finish(writer: ResultsWriter, state: State, rows: list[dict], rounds: int) -> None:
    """frontier.csv, runs.csv, timing.csv, events.csv (every round's rows) and summary.json;
    the directory is complete."""
    scenario = writer.scenario
    table = frontier_rows(scenario, axes(scenario), state.counts, state.longer)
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
    summary["files"] = record.file_digests(writer.dir, len(rows))  # what --resume verifies
    record.atomic_write(writer.dir / "summary.json", json.dumps(summary, indent=2) + "\n")
    shutil.rmtree(writer.dir / record.PARTS, ignore_errors=True)
    writer.complete = True
    writer.wall_s = wall
    writer.close(keep=True)
