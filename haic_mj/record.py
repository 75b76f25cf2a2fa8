"""The results directory: writing it atomically (reading it back: :mod:`haic_mj.reader`).

A results directory holds (README, "Results directory"):

* ``runs.csv`` — one row per variant × run × goal attempt (columns:
  :func:`metrics.run_columns`); nothing machine- or time-dependent, so it is
  byte-identical for the same scenario and seed;
* ``summary.json`` — aggregates per variant and the scenario as resolved;
* ``timing.csv`` — controller compute time per step and variant (machine-dependent,
  hence kept out of runs.csv);
* ``events.csv`` — every disturbance that fired: variant, run, t (s), what happened;
* ``record.npz`` — time series per variant, keys ``"<variant>/<signal>"`` with shape
  ``(runs, samples, ...)``, NaN after a run's end (unless the scenario switched it off);
* ``errors.log`` — only while a run holds batches whose component broke (status
  ``error: ...``): each such batch, its fault and its traceback.

Every file is written to a temp file and renamed into place, so no file is ever
half-written; while a scenario runs, ``parts/`` holds each finished batch and
summary.json says ``"complete": false`` (:class:`ResultsWriter`), so an interrupted run
leaves valid results for the runs that finished and ``--resume`` completes it.

Reading a directory back, each file checked, is :mod:`haic_mj.reader`'s (``read_runs``
is imported here for the callers of ``record.read_runs``). File input and output only:
running the batches into a directory is :func:`haic_mj.api.run_into`, and loading the
scenario to resume is the caller's (:func:`haic_mj.api.run`). Imports the runner's
result types, never its loop.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import os
import shutil
import tempfile
from collections import Counter
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from haic_mj.disturbances.base import Event
from haic_mj.metrics import declared_columns, run_columns
from haic_mj.ownership import CLI_NAMES, Lock, check_out, private_to_umask, swap_in
from haic_mj.reader import file_digests, first_line, read_summary, verify_files
from haic_mj.reader import read_runs as read_runs  # where the readers were: record.read_runs
from haic_mj.runner.results import BatchResult, ScenarioResults, describe_batch, merge
from haic_mj.scenario.errors import ScenarioError
from haic_mj.stats import bootstrap_median, wilson
from haic_mj.version import __version__

TIMING_COLUMNS = ("variant", "step_us_median", "step_us_p95", "step_us_max", "steps")
EVENT_COLUMNS = ("variant", "run", "t", "event")


def _cell(value) -> str:
    """Deterministic text for one CSV cell: shortest round-trip floats, empty for None/NaN."""
    if value is None:
        return ""
    if isinstance(value, bool | np.bool_):
        return "true" if value else "false"
    if isinstance(value, float | np.floating):
        return "" if math.isnan(value) else repr(float(value))
    return str(value)


def csv_text(columns, rows) -> str:
    """A CSV file's text: the header ``columns``, then one line per row (a mapping).

    A key a row lacks is an empty cell; cells are written by :func:`_cell` (shortest
    round-trip floats, ``true``/``false``), so the same results give the same bytes: runs.csv
    files compare with ``cmp`` across batch sizes, workers and executors.
    """
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for row in rows:
        w.writerow([_cell(row.get(c)) for c in columns])
    return buf.getvalue()


def _median(values) -> float | None:
    values = [v for v in values if v is not None and not math.isnan(v)]
    return float(np.median(values)) if values else None


def summarize(results: ScenarioResults, intervals: bool = True) -> dict:
    """Per-variant aggregates for summary.json and the report table.

    Each declared counter column (failed solves) is summed per variant; a variant whose
    controller does not declare it gets None. With ``intervals``, every rate gets its 95 %
    Wilson interval and every median its 95 % bootstrap interval (:mod:`haic_mj.stats`),
    as ``<key>_ci95 = [low, high]`` (fractions for rates); summaries of an unfinished run
    leave them out, since they are rewritten after every batch.
    """
    counters = [c for c, how in declared_columns(results.scenario).items() if how == "counter"]
    out = {}
    for variant in results.scenario.variants:
        rows = [r for r in results.rows if r["variant"] == variant.name]
        conv = [r for r in rows if r["converged"]]
        assessed = [r for r in rows if r["settled"] is not None]
        t = [r["t_conv"] for r in conv]
        # the rates (successes, trials) and the samples of each median
        rates = {
            "reached": (sum(bool(r["reached"]) for r in rows), len(rows)),
            "converged": (len(conv), len(rows)),
            "settled": (sum(bool(r["settled"]) for r in assessed), len(assessed)),
        }
        spread = {
            "J_median": [r["J"] for r in rows],
            "c_N_median": [r["c_N"] for r in rows],
            "abs_y_N_median": [abs(r["y_N"]) for r in rows],
        }
        out[variant.name] = {
            "controller": variant.controller,
            "runs": len({r["run"] for r in rows}),
            "attempts": len(rows),
            "reached": rates["reached"][0],
            # The thesis' y-free rule beside it (None under the converged rule).
            "reached_thesis_rule": _count(rows, "reached_thesis_rule"),
            "converged": len(conv),
            "settled": rates["settled"][0],
            "settle_assessed": len(assessed),
            "t_conv_median": _median(t),
            "t_conv_max": max(t) if t else None,
            **{key: _median(values) for key, values in spread.items()},
            "statuses": dict(sorted(Counter(r["status"] for r in rows).items())),
            **{c: _total(rows, c) for c in counters},
        }
        if intervals:  # None where there is nothing to count
            cis = [(k, wilson(*n)) for k, n in rates.items()]
            cis += [(k, bootstrap_median(v)) for k, v in {"t_conv_median": t, **spread}.items()]
            out[variant.name] |= {f"{k}_ci95": None if ci is None else list(ci) for k, ci in cis}
    return out


def _count(rows: list[dict], column: str) -> int | None:
    """How many rows hold True in ``column``; None where no row judges it."""
    judged = [r[column] for r in rows if r.get(column) is not None]
    return sum(map(bool, judged)) if judged else None


def _total(rows: list[dict], column: str) -> int | None:
    """The sum of a counter column, None when the variant's controller does not count it."""
    if not rows or rows[0].get(column) is None:
        return None
    return sum(r.get(column) or 0 for r in rows)


PARTS = "parts"
SOURCE = "scenario.yaml"
ERRORS = "errors.log"


@contextmanager
def atomic_path(path: Path) -> Iterator[Path]:
    """A temp file in ``path``'s directory for the block to write, renamed into place
    when the block ends (and removed when it raises).

    Why atomic: a results file is read by others while a run may be stopped at any
    moment (Ctrl-C, a killed job, a full disk). ``--resume`` trusts every part it finds
    and ``report`` reads runs.csv and summary.json; a half-written file would be a
    truncated part resumed as if whole, or a table of half the runs. The rename within one
    directory is atomic on POSIX, so a reader sees the old file or the new one, never a
    mix, and a failed write (a full disk, no permission) leaves the old file as it was.
    The file gets the mode the umask asks for (mkstemp would leave it 0600). Every file
    of a results directory, recording.rrd and the frontier's included, goes through here.
    """
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".partial", dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        private_to_umask(Path(tmp))
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write(path: Path, data: bytes | str) -> None:
    """Write ``data`` to ``path`` atomically (:func:`atomic_path`)."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data.encode() if isinstance(data, str) else data)


def source(out: Path) -> Path:
    """The scenario.yaml of the results directory ``out``, to resume it from.

    Raises:
        ScenarioError: ``out`` is not a results directory that haic-mj run wrote.
    """
    out = Path(out)
    if not out.is_dir() or not (out / SOURCE).is_file() or not (out / "summary.json").is_file():
        raise ScenarioError(f"--resume {out}: not a results directory written by haic-mj run")
    return out / SOURCE


def scenario_digest(resolved: Any) -> str:
    """A digest of a scenario as resolved: what a part and summary.json are checked against."""
    text = json.dumps(resolved, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def _write_record(out: Path, res: ScenarioResults) -> None:
    """record.npz: every series of every variant, keys ``"<variant>/<signal>"``."""
    if not res.scenario.model.record.enabled:
        return
    arrays: dict[str, Any] = {}
    for vi, (variant, series) in enumerate(zip(res.scenario.variants, res.series, strict=True)):
        for name, arr in series.items():
            arrays[f"{variant.name}/{name}"] = arr
        if series:
            arrays[f"{variant.name}/run"] = res.series_runs[vi]  # runs.csv's run of each row
    arrays["variants"] = np.array([v.name for v in res.scenario.variants])
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    atomic_write(out / "record.npz", buf.getvalue())


class ResultsWriter:
    """Writes a results directory while the scenario runs.

    Each finished batch goes to ``parts/`` as one file (atomically), and runs.csv,
    timing.csv and summary.json are rewritten (atomically) from all parts so far, with
    ``"complete": false`` until the last batch. So a run interrupted by Ctrl-C or a kill
    leaves a valid directory holding every finished run, and ``--resume DIR`` runs only
    the missing ones. :meth:`finish` writes record.npz and removes ``parts/``.

    A failed batch (its component broke: :attr:`BatchResult.error`) gives its rows to
    runs.csv but no part, so it is not :meth:`done` and ``--resume`` runs it again; its
    fault and traceback go to errors.log (:data:`ERRORS`, rewritten atomically), which
    :meth:`finish` removes once every batch ran.

    Ownership (:mod:`haic_mj.ownership`): a new directory is put in place at once (so a
    killed run leaves a resumable one); over existing results (``overwrite``) the run
    writes a temporary sibling (:attr:`dir`) and swaps it in only when it has finished or
    is interrupted, keeping the files it did not write; a failed run leaves the old
    results as they were. A lock beside the directory stops a second writer.

    The scenario as run (``extends`` merged, ``--set`` applied) is kept as a
    self-contained ``scenario.yaml``, so a resumed run rebuilds exactly the same scenario.
    """

    def __init__(self, out: Path, scenario, directory=None, lock=None):
        self.out = Path(out)
        #: where the files go while the scenario runs: ``out``, or a sibling that replaces it
        self.dir = Path(directory) if directory is not None else self.out
        self.scenario = scenario
        self.digest = scenario_digest(scenario.resolved())
        self.parts: list[BatchResult] = []
        self.failures: list[BatchResult] = []  # batches whose component broke: no part
        self.wall_s = 0.0
        self.complete = False
        #: True once a failed run dropped its sibling: ``out`` holds what it held before
        self.dropped = False
        self._lock = lock

    @classmethod
    def create(cls, out: Path, scenario, overwrite: bool = False, names=CLI_NAMES):
        """Start a fresh directory; existing results at ``out`` need ``overwrite``.

        Raises:
            ScenarioError: an ``out`` the run must not write (:func:`ownership.check_out`),
                or one another run is writing.
        """
        out = Path(out)
        check_out(out, overwrite, names)
        out.parent.mkdir(parents=True, exist_ok=True)
        lock = Lock(out, names)
        tmp = None
        try:
            check_out(out, overwrite, names)  # again, now that no other run can change it
            tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".partial", dir=out.parent))
            private_to_umask(tmp, directory=True)
            (tmp / PARTS).mkdir()
            atomic_write(
                tmp / SOURCE,
                f"# {scenario.name}, as run (extends merged, --set applied)\n"
                + yaml.safe_dump(scenario.raw, sort_keys=False, allow_unicode=True),
            )
            writer = cls(out, scenario, directory=tmp, lock=lock)
            writer._refresh(complete=False)
            if not (out.exists() and any(out.iterdir())):  # nothing to keep: in place now
                swap_in(tmp, out)
                writer.dir = out
            return writer
        except BaseException:
            if tmp is not None and tmp.exists():
                shutil.rmtree(tmp, ignore_errors=True)
            lock.release()
            raise

    @classmethod
    def resume(cls, out: Path, scenario, names=CLI_NAMES):
        """Reopen ``out`` to finish ``scenario`` (the one its :func:`source` holds, loaded
        by the caller): the batches already finished, each verified.

        Raises:
            ScenarioError: ``out`` is not a resumable results directory: damaged
                (summary.json, a part), edited after the run (scenario.yaml), holding a
                part of another scenario or the same runs twice, or locked by a live run.
        """
        out = Path(out)
        lock = Lock(out, names)
        try:
            summary = _checked_summary(out)
            writer = cls(out, scenario, lock=lock)
            if scenario_digest(summary.get("resolved")) != writer.digest:
                raise ScenarioError(
                    f"{out / SOURCE}: edited after the run (it no longer matches "
                    f"summary.json); restore it, or run it into a new directory"
                )
            writer.complete = summary.get("complete") is True
            if writer.complete:
                verify_files(out, summary)
            wall = summary.get("wall_s")
            writer.wall_s = float(wall) if isinstance(wall, int | float) else 0.0
            writer.parts = [] if writer.complete else _verified_parts(out, writer)
            return writer
        except BaseException:
            lock.release()
            raise

    def done(self) -> set[tuple[int, int]]:
        """``(variant, run)`` pairs already on disk."""
        return {(p.variant, int(r)) for p in self.parts for r in p.runs}

    def add(self, part) -> None:
        """Store one finished batch (a failed one in errors.log) and refresh the tables."""
        if part.error is not None:
            self.failures.append(part)
            atomic_write(self.dir / ERRORS, self._errors())
            self._refresh(complete=False)
            return
        name = f"{part.variant:03d}-{int(part.runs[0]):07d}.npz"
        buf = io.BytesIO()
        np.savez(
            buf,
            digest=self.digest,
            variant=part.variant,
            runs=part.runs,
            rows=json.dumps(part.rows),
            lengths=part.lengths,
            step_s=part.step_s,
            events=json.dumps([[e.k, e.run, e.text] for e in part.events]),
            **{f"series/{k}": v for k, v in part.series.items()},
        )
        (self.dir / PARTS).mkdir(exist_ok=True)
        atomic_write(self.dir / PARTS / name, buf.getvalue())
        self.parts.append(part)
        self._refresh(complete=False)

    def results(self) -> ScenarioResults:
        return merge(self.scenario, self.parts + self.failures, self.wall_s)

    def _errors(self) -> str:
        """errors.log: each failed batch, its fault in one line, then its traceback."""
        failed = sorted(self.failures, key=lambda p: (p.variant, int(p.runs[0])))
        return "".join(f"{describe_batch(self.scenario, p.variant, p.runs)}: {p.error}\n"
                       f"{p.trace or ''}\n" for p in failed)  # fmt: skip

    def _refresh(self, complete: bool) -> None:
        """runs.csv, timing.csv, events.csv and summary.json of the parts so far (atomically)."""
        res = self.results()
        atomic_write(self.dir / "runs.csv", csv_text(run_columns(res.scenario), res.rows))
        atomic_write(self.dir / "timing.csv", csv_text(TIMING_COLUMNS, res.timing))
        atomic_write(self.dir / "events.csv", csv_text(EVENT_COLUMNS, res.events))
        summary = {
            "haic_mj_version": __version__,
            "scenario": res.scenario.name,
            "complete": complete,
            "runs_done": len(self.done()),
            "runs_expected": self.scenario.run_count(),
            "variants": summarize(res, intervals=complete),
            "wall_s": round(res.wall_s, 3),
            "resolved": res.scenario.resolved(),
        }
        if complete:  # what --resume checks the finished files against
            summary["files"] = file_digests(self.dir, len(res.rows))
        atomic_write(self.dir / "summary.json", json.dumps(summary, indent=2) + "\n")

    def missing(self) -> str | None:
        """What keeps the directory from being complete: a (variant, run) absent or twice."""
        have = Counter((p.variant, int(r)) for p in self.parts for r in p.runs)
        for vi, variant in enumerate(self.scenario.variants):
            for r in self.scenario.variant_runs(variant):
                if have.pop((vi, r), 0) != 1:
                    return f"variant {vi} run {r} is missing or there twice"
        return f"variant {next(iter(have))[0]} has runs the scenario lacks" if have else None

    def finish(self) -> Path:
        """All batches are in: write record.npz, mark the directory complete, put it in place.

        Raises:
            RuntimeError: when not every expected (variant, run) is present exactly once.
        """
        problem = self.missing()
        if problem:
            raise RuntimeError(f"{self.out}: not complete: {problem}")
        _write_record(self.dir, self.results())
        self._refresh(complete=True)
        shutil.rmtree(self.dir / PARTS, ignore_errors=True)
        (self.dir / ERRORS).unlink(missing_ok=True)  # a resumed run's, now fixed
        self.complete = True
        self.close(keep=True)
        return self.out

    def close(self, keep: bool) -> None:
        """Release the directory: put a replacing sibling in place (``keep``: finished or
        interrupted, resumable) or drop it (a failed write: the old results stay)."""
        if self.dir != self.out:
            if keep:
                swap_in(self.dir, self.out)
            else:
                shutil.rmtree(self.dir, ignore_errors=True)
                self.dropped = True
            self.dir = self.out
        if self._lock is not None:
            self._lock.release()
            self._lock = None


def _checked_summary(out: Path) -> dict:
    try:
        return read_summary(out)
    except ScenarioError as err:
        raise ScenarioError(f"{err}; cannot resume it: run the scenario again with "
                            "--overwrite") from None  # fmt: skip


def _verified_parts(out: Path, writer: ResultsWriter) -> list[BatchResult]:
    """The parts of ``out``, each checked to be of this scenario, whole and not a duplicate."""
    sc = writer.scenario
    parts: list[BatchResult] = []
    owner: dict[tuple[int, int], str] = {}
    files = sorted((out / PARTS).glob("*.npz")) if (out / PARTS).is_dir() else []
    for f in files:
        try:
            part, digest = _load_part(f)
        except Exception as err:  # a truncated or altered file: whatever numpy/json raise
            raise ScenarioError(f"{f}: a damaged part ({first_line(err)}); delete it and resume "
                                "again to run its runs again") from None  # fmt: skip
        if digest != writer.digest:
            raise ScenarioError(f"{f}: a part of another scenario (its digest is not "
                                "scenario.yaml's); delete it and resume again")  # fmt: skip
        runs = [int(r) for r in part.runs]
        if (
            not 0 <= part.variant < len(sc.variants)
            or not runs
            or any(r not in sc.variant_runs(sc.variants[part.variant]) for r in runs)
        ):
            raise ScenarioError(f"{f}: variant {part.variant} runs {runs[:3]}...: not in the "
                                "scenario; delete it and resume again")  # fmt: skip
        for r in runs:
            if (part.variant, r) in owner or runs.count(r) > 1:
                raise ScenarioError(f"{f}: variant {part.variant} run {r} is also in "
                                    f"{owner.get((part.variant, r), f.name)}; delete one of "
                                    "them and resume again")  # fmt: skip
            owner[(part.variant, r)] = f.name
        parts.append(part)
    return parts


def _load_part(path: Path) -> tuple[BatchResult, str | None]:
    """One part and the scenario digest it carries (None for a part without one).

    Raises:
        ValueError: a part whose arrays disagree on the number of runs (or any error numpy,
            zipfile or json raise for a damaged file).
    """
    with np.load(path) as z:
        series = {k.split("/", 1)[1]: z[k] for k in z.files if k.startswith("series/")}
        part = BatchResult(
            variant=int(z["variant"]),
            runs=z["runs"],
            rows=json.loads(str(z["rows"])),
            series=series,
            lengths=z["lengths"],
            step_s=z["step_s"],
            events=[Event(k, r, t) for k, r, t in json.loads(str(z["events"]))],
        )
        digest = str(z["digest"]) if "digest" in z.files else None
    n = len(part.runs)
    if part.runs.ndim != 1 or len(part.lengths) != n or any(len(a) != n for a in series.values()):
        raise ValueError("its arrays disagree on the number of runs")
    if not {r.get("run") for r in part.rows} <= {int(r) for r in part.runs}:
        raise ValueError("its rows are of other runs")
    return part, digest
