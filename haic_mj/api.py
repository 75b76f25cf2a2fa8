"""The Python API: load a scenario, run it, read results back — for notebooks and scripts.

Three functions do what ``haic-mj run`` and ``haic-mj report`` do, on the same files::

    import haic_mj

    scenario = haic_mj.load("thesis_noise", ["repeats=2"])   # a shipped name, a file or a dict
    results = haic_mj.run(scenario, out="results/noise", workers=2)
    results.runs[0]["t_conv"]                                # runs.csv as typed rows
    results.series(results.variants[0], "ctrl.n")            # record.npz as arrays
    results = haic_mj.read("results/noise")                  # the same, later

A run writes a results directory exactly as the command line does (runs.csv,
summary.json, record.npz, ...): :func:`run` is the one path from a scenario to a results
directory, and ``haic-mj run`` calls it too, following it through a :class:`RunObserver`.
So what a script produced can be reported, resumed or viewed with ``haic-mj``, and the
other way round. Bad input raises
:class:`~haic_mj.scenario.ScenarioError` with the one-line message the command line prints.
"""

from __future__ import annotations

import itertools
import sys
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from haic_mj.data import SCENARIO_DIR
from haic_mj.frontier.run import run_frontier
from haic_mj.metrics import run_columns
from haic_mj.ownership import API_NAMES, check_out, default_out
from haic_mj.reader import read_record, read_runs, read_summary
from haic_mj.record import ERRORS, ResultsWriter, source
from haic_mj.registry import ComponentError
from haic_mj.runner.batches import check_budget, default_workers, plan_batches
from haic_mj.runner.dask_executor import open_executor
from haic_mj.runner.executors import BatchLost, Executor, LocalExecutor, RunFailed
from haic_mj.runner.loop import Observer, preflight
from haic_mj.runner.results import ScenarioResults
from haic_mj.scenario import Scenario, ScenarioError, apply_override, from_mapping, load_scenario
from haic_mj.scenario.errors import got
from haic_mj.scenario.limits import MAX_YAML_DEPTH, MAX_YAML_NODES

#: The scenario ``haic-mj run`` runs when none is named.
DEFAULT_SCENARIO = "thesis_arena"


def shipped_scenarios() -> list[Path]:
    """The scenario files that ship with the package, sorted by name."""
    return sorted(SCENARIO_DIR.glob("*.yaml"))


def scenario_path(name_or_path: str | Path | None) -> Path:
    """A path as given, or the file of a shipped scenario (``"thesis_sweep"``).

    A string that names an existing file, ends in ``.yaml``/``.yml`` or contains a ``/``
    is a path; anything else is looked up among the shipped scenarios first.

    Raises:
        ScenarioError: a path no file system takes (a name over 255 bytes, a NUL).
    """
    arg = str(name_or_path) if name_or_path is not None else DEFAULT_SCENARIO
    path = Path(arg)
    try:
        exists = path.exists()
    except (OSError, ValueError) as err:
        why = err.strerror if isinstance(err, OSError) else "it holds a NUL character"
        raise ScenarioError(f"{got(arg)}: cannot be a scenario file ({why})") from None
    if isinstance(name_or_path, Path) or exists:
        return path
    if path.suffix in (".yaml", ".yml") or "/" in arg:
        return path
    shipped = SCENARIO_DIR / f"{arg}.yaml"
    return shipped if shipped.exists() else path


def load(
    source: str | Path | Mapping[str, Any] | Scenario, overrides: Sequence[str] = ()
) -> Scenario:
    """A validated scenario from a shipped name, a YAML file or a mapping.

    Args:
        source: ``"thesis_noise"`` (shipped), ``"my.yaml"`` / a :class:`~pathlib.Path`, a
            dict with the keys of a scenario file (``extends`` is not read there; its
            ``name`` defaults to ``"scenario"``), or a
            :class:`~haic_mj.scenario.Scenario` (returned as is when there are no
            overrides).
        overrides: ``"key.path=value"`` items, as ``haic-mj run --set`` takes them.

    Raises:
        ScenarioError: one line naming the file (``<mapping>`` for a dict), line, key and
            what is allowed.
    """
    if isinstance(overrides, str):
        raise TypeError("overrides: a list of 'key=value' strings, not one string")
    if isinstance(source, Scenario):
        if not overrides:
            return source
        source = source.raw
    if isinstance(source, Mapping):
        raw = _plain(dict(source), itertools.count())
        for item in overrides:
            apply_override(raw, item)
        if raw.get("name") is None:  # as a file's name is its stem: scenario.yaml keeps it
            raw["name"] = "scenario"
        return from_mapping(raw, overrides=tuple(overrides))
    return load_scenario(scenario_path(source), list(overrides))


def _plain(node: Any, seen: Iterator[int], depth: int = 0) -> Any:
    """A plain copy: tuples to lists and numpy scalars to Python numbers, as YAML would
    have given them, within the size and depth limits of a scenario file (``seen`` counts
    the values copied).

    The scenario is written to its results directory as YAML (scenario.yaml), which
    ``yaml.safe_dump`` can only do for plain types; the limits keep a mapping from code
    (or a cycle in it) from ending in a RecursionError instead of one line.
    """
    if depth > MAX_YAML_DEPTH:
        raise ScenarioError(
            f"<mapping>: nested deeper than {MAX_YAML_DEPTH} levels (the limit of a scenario file)"
        )
    if next(seen) >= MAX_YAML_NODES:
        raise ScenarioError(
            f"<mapping>: more than {MAX_YAML_NODES} values (the limit of a scenario file)"
        )
    if isinstance(node, Mapping):
        return {k: _plain(v, seen, depth + 1) for k, v in node.items()}
    if isinstance(node, list | tuple):
        return [_plain(v, seen, depth + 1) for v in node]
    if isinstance(node, np.ndarray):
        return _plain(node.tolist(), seen, depth)
    if isinstance(node, np.generic):
        return node.item()
    return node


class RunObserver:
    """What a caller of :func:`run` is told as the run goes (the base keeps it, for what a
    caller says after the run or an error; ``haic-mj run`` prints through a subclass), and
    how its error lines name the options.
    """

    #: how error lines name the options (:data:`haic_mj.ownership.API_NAMES`)
    names: dict[str, str] = API_NAMES
    #: True: :meth:`period_observer` watches every period, so batches run in this process
    periods: bool = False
    #: what it was told: the results directory, its writer, the results and the workers
    out: Path | None = None
    writer: ResultsWriter | None = None
    results: ScenarioResults | None = None
    workers: int = 0

    def scenario(self, scenario: Scenario, out: Path) -> None:
        """The scenario and its directory are known, before any check; raising
        :class:`~haic_mj.scenario.ScenarioError` refuses the run."""
        self.out = out

    def complete(self, out: Path) -> None:
        """``resume`` found ``out`` complete: nothing runs."""

    def checked(self, scenario: Scenario) -> None:
        """Every check passed, nothing is open or written yet; raising refuses the run."""

    def period_observer(self, scenario: Scenario) -> Observer | None:
        """The executor is open, nothing is written yet: the observer of every period."""
        return None

    def writing(self, writer: ResultsWriter) -> None:
        """The results directory is open (new, or resumed) and the batches start."""
        self.writer = writer

    def finished(self, results: ScenarioResults, workers: int) -> None:
        """Every batch is written: the results in memory, and the executor's workers."""
        self.results, self.workers = results, workers


def run(
    scenario: Scenario | str | Path | Mapping[str, Any] | None = None,
    out: str | Path | None = None,
    workers: int | None = None,
    resume: bool = False,
    progress: bool = False,
    overwrite: bool = False,
    force: bool = False,
    executor: str = "local",
    scheduler: str | None = None,
    observer: RunObserver | None = None,
) -> Results:
    """Run a scenario into a results directory and return its results: the one path from
    a scenario to a results directory (``haic-mj run`` calls it too).

    Args:
        scenario: a :class:`~haic_mj.scenario.Scenario`, or anything :func:`load` takes.
            With ``resume`` it may be None: the directory's own scenario is finished.
        out: the results directory; default ``results/<scenario name>`` (as
            ``haic-mj run``). Existing results there need ``overwrite``; the run writes a
            sibling and swaps it in when it has finished, keeping files it did not write.
        workers: processes (default: every usable core); results do not depend on it.
        resume: if ``out`` holds an interrupted run of the same scenario, simulate only
            its missing runs (a complete one is returned as it is); without such a
            directory the scenario runs from the start.
        progress: show a progress bar on stderr.
        overwrite: replace the results already in ``out`` (as ``--overwrite``).
        force: run a scenario over the work limit (as ``--force``); the memory limit stays.
        executor: where the batches run (as ``--executor``): ``"local"`` (a process pool)
            or ``"dask"`` (a new local Dask cluster of ``workers`` processes, or the
            cluster whose scheduler is at ``scheduler``); the results are the same.
        scheduler: with ``executor="dask"``, a running scheduler, ``"tcp://host:port"``;
            ``workers`` then only sets how many batches are planned (default: the
            cluster's threads).
        observer: told each step of the run (:class:`RunObserver`).

    Raises:
        ScenarioError: bad input, an ``out`` that must not be written, a scenario over the
            limits (:func:`haic_mj.runner.batches.check_budget`), another run writing
            ``out``, (with ``resume``) a directory that holds another scenario or is
            damaged, or an executor that cannot be opened (Dask not installed, no
            scheduler at ``scheduler``).
        OSError: a failed write (a full disk, no permission); results that were in ``out``
            stay as they were.
        haic_mj.runner.executors.BatchLost: a batch whose worker died (more often than
            Dask allows); the runs finished before are kept in ``out``, and
            ``resume=True`` runs the rest.
        haic_mj.runner.executors.RunFailed: a component broke during the run (status
            ``error: ...`` in its batches' rows); every other batch is written to
            ``out``, the tracebacks to ``out/errors.log``, and ``resume=True`` runs the
            failed batches again once it is fixed.
    """
    obs = RunObserver() if observer is None else observer
    names = obs.names
    scenario = load(scenario) if scenario is not None else None
    if out is None:
        if scenario is None:
            raise ScenarioError("run: give a scenario, or the results directory to resume")
        out = default_out(scenario.name)  # under results/, whatever the name (ownership)
    out = Path(out)
    writer = _resumable(out, scenario, names) if resume else None
    ex: Executor | None = None
    bar: Progress | None = None
    try:
        scenario = writer.scenario if writer is not None else scenario
        if scenario is None:
            raise ScenarioError(f"resume: {out} holds no results to resume")
        obs.scenario(scenario, out)
        if writer is not None and writer.complete:
            writer.close(keep=True)
            obs.complete(out)
            return Results(out)
        workers = None if workers is None else int(workers)
        check_budget(scenario, workers or default_workers(), force, names["force"])
        try:
            run_columns(scenario)  # runs.csv's header: no declared column is a core one
        except ComponentError as err:
            raise ScenarioError(f"{scenario.path or scenario.name}: {err}") from None
        if workers is not None and workers < 1:
            raise ScenarioError(f"{names['workers']}: must be >= 1, got {workers}")
        if writer is None:
            check_out(out, overwrite, names)
        preflight(scenario)  # on resume too: a plugin changed since may break its contract
        obs.checked(scenario)
        if obs.periods and executor != "local":
            raise ScenarioError(f"{names['prefix']}executor {executor}: an observer of every "
                                "period needs the local executor")  # fmt: skip
        ex = open_executor(executor, 1 if obs.periods else workers, scheduler, names["prefix"])
        live = obs.period_observer(scenario)
        if isinstance(ex, LocalExecutor):  # with obs.periods, the one it is (checked above)
            ex.observer = live
        if writer is None:
            writer = ResultsWriter.create(out, scenario, overwrite=overwrite, names=names)
        obs.writing(writer)
        bar = Progress(writer.scenario, len(writer.done())) if progress else None
        results = run_into(writer, ex, bar)
    except BaseException:
        if writer is not None:  # resumed and not run (run_into closes what it ran)
            writer.close(keep=True)
        raise
    finally:
        if bar is not None:
            bar.close()
        if ex is not None:
            ex.close()  # a local Dask cluster stops with its workers
    obs.finished(results, ex.workers)
    return Results(out)


def run_into(
    writer: ResultsWriter,
    executor: Executor | None = None,
    progress: Callable[[int], None] | None = None,
) -> ScenarioResults:
    """:func:`run`'s last step: run the batches missing from ``writer``'s directory (new,
    or resumed) on ``executor`` (kept open; default this process, which holds nothing to
    close), writing each as it finishes; a frontier search runs its rounds through here,
    on the same executor. An interruption (Ctrl-C, a lost batch) leaves the directory
    resumable; a failed write leaves what was there as it was. A batch whose component
    broke is written as failed and the others run on; then :class:`RunFailed` is raised,
    the directory left resumable. Returns the whole scenario's results."""
    ex = LocalExecutor() if executor is None else executor
    t0 = time.perf_counter()
    try:
        if writer.scenario.model.frontier is not None:  # a search: rounds of runs
            run_frontier(writer, lambda w, bar: run_into(w, ex, bar), progress)
        else:
            batches = plan_batches(writer.scenario, ex.workers, skip=writer.done())
            ex.map(writer.scenario, batches, progress, writer.add)
            writer.wall_s += time.perf_counter() - t0
            if writer.failures:
                raise RunFailed(writer.scenario, writer.failures, writer.out / ERRORS)
            writer.finish()
    except (KeyboardInterrupt, BatchLost, RunFailed):
        writer.close(keep=True)  # a resumable partial, in place of what was there
        raise
    except BaseException:
        writer.close(keep=False)  # a failed write: results that were there stay as they were
        raise
    return writer.results()


def _resumable(out: Path, scenario: Scenario | None, names: dict[str, str]):
    """The writer of the interrupted run in ``out``, on the scenario its scenario.yaml
    holds, or None where a scenario is given and ``out`` holds nothing to resume.

    Raises:
        ScenarioError: ``out`` is not a results directory to resume, its scenario.yaml
            does not load, or it holds another scenario than ``scenario``
            (:meth:`haic_mj.record.ResultsWriter.resume` for the rest).
    """
    if scenario is not None and not (out / "summary.json").exists():
        return None
    writer = ResultsWriter.resume(out, load_scenario(source(out)), names)
    if scenario is not None and writer.scenario.resolved() != scenario.resolved():
        writer.close(keep=True)
        raise ScenarioError(
            f"resume: {out} holds another scenario ({writer.scenario.name}); give another "
            f"out, or resume=False, overwrite=True to replace it"
        )
    return writer


class Progress:
    """A tqdm bar over goal attempts, on a terminal's stderr, once a run takes a few seconds.

    A plain scenario gets one bar over its runs still to do. A frontier search runs rounds
    whose sizes are known only as the search proceeds (each round's probes follow from
    the last), so it gets one bar per round, labelled ``round k`` with that round's own
    total (``frontier.run.RoundProgress``), and no bar before its first round is planned.
    """

    def __init__(self, scenario: Scenario, done_runs: int = 0):
        self._bar: Any = None
        if scenario.model.frontier is None:
            self._open((scenario.run_count() - done_runs) * len(scenario.goal_sequence()))

    def start_round(self, index: int, total: int) -> None:
        """Replace the bar by one for round ``index`` of a search, of ``total`` attempts."""
        self.close()
        self._open(total, f"round {index}")

    def _open(self, total: int, label: str | None = None) -> None:
        # disable=None: no bar where stderr is not a terminal (CI logs, pipes), where its
        # carriage returns would only fill the log.
        self._bar = tqdm(total=total, desc=label, unit="goal", delay=2.0, file=sys.stderr,
                         leave=False, disable=None)  # fmt: skip

    def __call__(self, n: int) -> None:
        if self._bar is not None:
            self._bar.update(n)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None


def read(directory: str | Path) -> Results:
    """The results of an existing results directory (written by ``run`` or ``haic-mj run``).

    Raises:
        FileNotFoundError: when ``directory`` holds no runs.csv.
        ScenarioError: (when a file is first read) a results file that is damaged, not a
            regular file or over the size bound (:func:`haic_mj.record.read_summary`,
            :func:`~haic_mj.record.read_runs`, :func:`~haic_mj.record.read_record`).
    """
    return Results(directory)


class Results:
    """A results directory, read back: runs as rows, series as arrays.

    Attributes:
        dir: the results directory.
    """

    def __init__(self, directory: str | Path):
        self.dir = Path(directory)
        if not (self.dir / "runs.csv").is_file():
            raise FileNotFoundError(f"{self.dir}: not a results directory (no runs.csv)")
        self._runs: list[dict] | None = None
        self._summary: dict | None = None
        self._series: dict[str, np.ndarray] = {}

    def __repr__(self) -> str:
        return f"Results({str(self.dir)!r}: {len(self.variants)} variant(s))"

    @property
    def runs(self) -> list[dict]:
        """runs.csv: one dict per variant × run × goal attempt, typed (float, int, bool, None)."""
        if self._runs is None:
            self._runs = read_runs(self.dir)
        return self._runs

    @property
    def summary(self) -> dict:
        """summary.json: per-variant aggregates, ``complete``, the scenario as resolved."""
        if self._summary is None:
            self._summary = read_summary(self.dir)
        return self._summary

    @property
    def complete(self) -> bool:
        """False while (or after an interruption, until) the run is being written."""
        return bool(self.summary.get("complete"))

    @property
    def variants(self) -> list[str]:
        """The variant names, in the scenario's order."""
        return list(self.summary.get("variants", {}))

    @property
    def scenario(self) -> Scenario:
        """The scenario as run (``scenario.yaml`` of the directory)."""
        return load_scenario(self.dir / "scenario.yaml")

    def signals(self, variant: str | int) -> list[str]:
        """The series recorded for ``variant`` (``t``, ``pose``, ``u``, ``ctrl.<name>``, ...)."""
        name = self._variant(variant)
        with self._record() as z:
            keys = [k.split("/", 1)[1] for k in z.files if k.startswith(f"{name}/")]
        return [k for k in keys if k != "run"]

    def series(self, variant: str | int, signal: str) -> np.ndarray:
        """One recorded time series, shape ``(runs, samples, ...)``, NaN after a run ends.

        Rows are in the order of :meth:`series_runs` (runs.csv's run index).

        Args:
            variant: a variant name, or its index in :attr:`variants`.
            signal: ``t``, ``attempt``, ``goal``, ``pose``, ``pose_goal_frame``,
                ``obs_goal_frame``, ``u``, ``c``, ``ctrl.<signal>`` or ``plant.<name>``.

        Raises:
            KeyError: a variant or signal that is not recorded, naming those that are.
            FileNotFoundError: no record.npz (the scenario has ``record.enabled: false``).
        """
        key = f"{self._variant(variant)}/{signal}"
        if key not in self._series:
            with self._record() as z:
                if key not in z.files:
                    known = ", ".join(self.signals(variant))
                    raise KeyError(f"{signal!r}: not recorded for {key.split('/')[0]!r}; "
                                   f"recorded: {known}")  # fmt: skip
                self._series[key] = z[key]
        return self._series[key]

    def series_runs(self, variant: str | int) -> np.ndarray:
        """runs.csv's run index of each row of :meth:`series`."""
        return self.series(variant, "run")

    def _variant(self, variant: str | int) -> str:
        names = self.variants
        if isinstance(variant, int) and not isinstance(variant, bool):
            if not -len(names) <= variant < len(names):
                raise KeyError(f"variant {variant}: there are {len(names)}")
            return names[variant]
        if variant not in names:
            raise KeyError(f"variant {variant!r}: not in {self.dir}; variants: {', '.join(names)}")
        return str(variant)

    def _record(self) -> Any:
        """record.npz, opened (:func:`haic_mj.record.read_record`: checked)."""
        if not (self.dir / "record.npz").exists():
            raise FileNotFoundError(
                f"{self.dir}: no record.npz (the scenario has record.enabled: false; "
                f"run it with overrides=['record.enabled=true'] to keep the series)"
            )
        return read_record(self.dir)


__all__ = ["Results", "RunObserver", "load", "read", "run", "run_into", "scenario_path",
           "shipped_scenarios"]  # fmt: skip
