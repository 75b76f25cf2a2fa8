"""The Python API: load a scenario, run it, read results back — for notebooks and scripts.

Three functions do what ``haic-mj run`` and ``haic-mj report`` do, on the same files::

    import haic_mj

    scenario = haic_mj.load("thesis_noise", ["repeats=2"])   # a shipped name, a file or a dict
    results = haic_mj.run(scenario, out="results/noise", workers=2)
    results.runs[0]["t_conv"]                                # runs.csv as typed rows
    results.series(results.variants[0], "ctrl.n")            # record.npz as arrays
    results = haic_mj.read("results/noise")                  # the same, later

A run writes a results directory exactly as the command line does (runs.csv,
summary.json, record.npz, ...), so what a script produced can be reported, resumed or
viewed with ``haic-mj``, and the other way round. Bad input raises
:class:`~haic_mj.scenario.ScenarioError` with the one-line message the command line prints.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from haic_mj.data import SCENARIO_DIR

if TYPE_CHECKING:  # pragma: no cover
    from haic_mj.scenario import Scenario

#: The scenario ``haic-mj run`` runs when none is named.
DEFAULT_SCENARIO = "thesis_arena"


def shipped_scenarios() -> list[Path]:
    """The scenario files that ship with the package, sorted by name."""
    return sorted(SCENARIO_DIR.glob("*.yaml"))


def scenario_path(name_or_path: str | Path | None) -> Path:
    """A path as given, or the file of a shipped scenario (``"thesis_sweep"``).

    A string that names an existing file, ends in ``.yaml``/``.yml`` or contains a ``/``
    is a path; anything else is looked up among the shipped scenarios first.
    """
    arg = str(name_or_path) if name_or_path is not None else DEFAULT_SCENARIO
    path = Path(arg)
    if isinstance(name_or_path, Path) or path.exists():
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
    from haic_mj.scenario import Scenario, apply_override, from_mapping, load_scenario

    if isinstance(overrides, str):
        raise TypeError("overrides: a list of 'key=value' strings, not one string")
    if isinstance(source, Scenario):
        if not overrides:
            return source
        source = source.raw
    if isinstance(source, Mapping):
        raw = _plain(dict(source), _Budget())
        for item in overrides:
            apply_override(raw, item)
        if raw.get("name") is None:  # as a file's name is its stem: scenario.yaml keeps it
            raw["name"] = "scenario"
        return from_mapping(raw, overrides=tuple(overrides))
    return load_scenario(scenario_path(source), list(overrides))


class _Budget:
    """How much of a mapping :func:`_plain` has copied, against the YAML file limits."""

    def __init__(self) -> None:
        self.nodes = 0

    def take(self, depth: int) -> None:
        from haic_mj.scenario import ScenarioError
        from haic_mj.scenario.limits import MAX_YAML_DEPTH, MAX_YAML_NODES

        self.nodes += 1
        if depth > MAX_YAML_DEPTH:
            raise ScenarioError(
                f"<mapping>: nested deeper than {MAX_YAML_DEPTH} levels (the limit of a "
                "scenario file)"
            )
        if self.nodes > MAX_YAML_NODES:
            raise ScenarioError(
                f"<mapping>: more than {MAX_YAML_NODES} values (the limit of a scenario file)"
            )


def _plain(node: Any, budget: _Budget, depth: int = 0) -> Any:
    """A plain copy: tuples to lists and numpy scalars to Python numbers, as YAML would
    have given them, within the size and depth limits of a scenario file.

    The scenario is written to its results directory as YAML (scenario.yaml), which
    ``yaml.safe_dump`` can only do for plain types; the limits keep a mapping from code
    (or a cycle in it) from ending in a RecursionError instead of one line.
    """
    budget.take(depth)
    if isinstance(node, Mapping):
        return {k: _plain(v, budget, depth + 1) for k, v in node.items()}
    if isinstance(node, list | tuple):
        return [_plain(v, budget, depth + 1) for v in node]
    if isinstance(node, np.ndarray):
        return _plain(node.tolist(), budget, depth)
    if isinstance(node, np.generic):
        return node.item()
    return node


def unsafe_out(out: Path, overwrite: bool = False) -> str | None:
    """Why ``out`` must not be written by a run, or None (:func:`haic_mj.ownership.check_out`).

    A file, a non-empty folder that is not haic-mj results, the working directory or one
    above it, a parent that is a file or not writable, and existing results without
    ``overwrite`` are refused, so a mistyped output directory never loses a user's files.
    """
    from haic_mj.ownership import API_NAMES, check_out
    from haic_mj.scenario import ScenarioError

    try:
        check_out(Path(out), overwrite, API_NAMES)
    except ScenarioError as err:
        return str(err)
    return None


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
) -> Results:
    """Run a scenario into a results directory and return its results.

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

    Raises:
        ScenarioError: bad input, an ``out`` that must not be written, a scenario over the
            limits (:func:`haic_mj.runner.executors.check_budget`), another run writing
            ``out``, (with ``resume``) a directory that holds another scenario or is
            damaged, or an executor that cannot be opened (Dask not installed, no
            scheduler at ``scheduler``).
        OSError: a failed write (a full disk, no permission); results that were in ``out``
            stay as they were.
        haic_mj.runner.executors.BatchLost: a batch whose Dask worker died more often than
            Dask allows; the runs finished before are kept in ``out``, and ``resume=True``
            runs the rest.
    """
    from haic_mj.ownership import API_NAMES
    from haic_mj.record import ResultsWriter
    from haic_mj.runner import preflight, run_into
    from haic_mj.runner.executors import check_budget, open_executor
    from haic_mj.scenario import ScenarioError

    scenario = load(scenario) if scenario is not None else None
    if out is None:
        if scenario is None:
            raise ScenarioError("run: give a scenario, or the results directory to resume")
        out = Path("results") / scenario.name
    out = Path(out)
    workers = None if workers is None else int(workers)
    if workers is not None and workers < 1:
        raise ScenarioError(f"workers: must be >= 1, got {workers}")
    writer = _resumable(out, scenario) if resume else None
    if writer is None:
        if scenario is None:
            raise ScenarioError(f"resume: {out} holds no results to resume")
        check_budget(scenario, force=force, flag="force=True")
        problem = unsafe_out(out, overwrite)
        if problem:
            raise ScenarioError(problem)
        preflight(scenario)
    elif writer.complete:
        writer.close(keep=True)
        return Results(out)
    try:
        if writer is not None:
            check_budget(writer.scenario, force=force, flag="force=True")
        ex = open_executor(executor, workers, scheduler, flag="")  # before anything is written
    except BaseException:
        if writer is not None:
            writer.close(keep=True)
        raise
    try:
        if writer is None:
            writer = ResultsWriter.create(out, scenario, overwrite=overwrite, names=API_NAMES)
        bar = Progress(writer.scenario, len(writer.done())) if progress else None
        try:
            run_into(writer, progress=bar, executor=ex)
        finally:
            if bar is not None:
                bar.close()
    finally:
        ex.close()
    return Results(out)


def _resumable(out: Path, scenario: Scenario | None):
    """The writer of an interrupted run in ``out``, or None where there is nothing to resume."""
    from haic_mj.ownership import API_NAMES
    from haic_mj.record import ResultsWriter
    from haic_mj.scenario import ScenarioError

    if not (out / "summary.json").exists():
        return None
    writer = ResultsWriter.resume(out, names=API_NAMES)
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
        import sys

        from tqdm import tqdm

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
            from haic_mj.record import read_runs

            self._runs = read_runs(self.dir)
        return self._runs

    @property
    def summary(self) -> dict:
        """summary.json: per-variant aggregates, ``complete``, the scenario as resolved."""
        if self._summary is None:
            from haic_mj.record import read_summary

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
        from haic_mj.scenario import load_scenario

        return load_scenario(self.dir / "scenario.yaml")

    def signals(self, variant: str | int) -> list[str]:
        """The series recorded for ``variant`` (``t``, ``pose``, ``u``, ``ctrl.<name>``, ...)."""
        name = self._variant(variant)
        with np.load(self._record()) as z:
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
            with np.load(self._record()) as z:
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

    def _record(self) -> Path:
        path = self.dir / "record.npz"
        if not path.is_file():
            raise FileNotFoundError(
                f"{self.dir}: no record.npz (the scenario has record.enabled: false; "
                f"run it with overrides=['record.enabled=true'] to keep the series)"
            )
        return path


__all__ = ["Results", "load", "read", "run", "scenario_path", "shipped_scenarios"]
