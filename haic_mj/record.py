"""The results directory: writing it atomically, and reading it back.

A results directory holds (README, "Results directory"):

* ``runs.csv`` — one row per variant × run × goal attempt (columns:
  :func:`metrics.run_columns`); nothing machine- or time-dependent, so it is
  byte-identical for the same scenario and seed;
* ``summary.json`` — aggregates per variant and the scenario as resolved;
* ``timing.csv`` — controller compute time per step and variant (machine-dependent,
  hence kept out of runs.csv);
* ``events.csv`` — every disturbance that fired: variant, run, t (s), what happened;
* ``record.npz`` — time series per variant, keys ``"<variant>/<signal>"`` with shape
  ``(runs, samples, ...)``, NaN after a run's end (unless the scenario switched it off).

Every file is written to a temp file and renamed into place, so no file is ever
half-written; while a scenario runs, ``parts/`` holds each finished batch and
summary.json says ``"complete": false`` (:class:`ResultsWriter`), so an interrupted run
leaves valid results for the runs that finished and ``--resume`` completes it.

File input and output only: running the batches into a directory is
:func:`haic_mj.runner.run_into`. Imports the runner's result types, never its loop.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import shutil
import tempfile
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from haic_mj import __version__
from haic_mj.disturbances.base import Event
from haic_mj.metrics import TEXT_COLUMNS, declared_columns, run_columns
from haic_mj.runner.results import BatchResult, Results, merge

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


def _csv_text(columns, rows) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for row in rows:
        w.writerow([_cell(row[c]) for c in columns])
    return buf.getvalue()


def _median(values) -> float | None:
    values = [v for v in values if v is not None and not math.isnan(v)]
    return float(np.median(values)) if values else None


def summarize(results: Results) -> dict:
    """Per-variant aggregates for summary.json and the report table.

    Each declared counter column (failed solves) is summed per variant; a variant whose
    controller does not declare it gets None.
    """
    counters = [c for c, how in declared_columns(results.scenario).items() if how == "counter"]
    out = {}
    for variant in results.scenario.variants:
        rows = [r for r in results.rows if r["variant"] == variant.name]
        conv = [r for r in rows if r["converged"]]
        t = [r["t_conv"] for r in conv]
        out[variant.name] = {
            "controller": variant.controller,
            "runs": len({r["run"] for r in rows}),
            "attempts": len(rows),
            "reached": sum(bool(r["reached"]) for r in rows),
            "converged": len(conv),
            "settled": sum(bool(r["settled"]) for r in rows),
            "settle_assessed": sum(r["settled"] is not None for r in rows),
            "t_conv_median": _median(t),
            "t_conv_max": max(t) if t else None,
            "J_median": _median([r["J"] for r in rows]),
            "c_N_median": _median([r["c_N"] for r in rows]),
            "abs_y_N_median": _median([abs(r["y_N"]) for r in rows]),
            "statuses": dict(sorted(Counter(r["status"] for r in rows).items())),
            **{c: _total(rows, c) for c in counters},
        }
    return out


def _total(rows: list[dict], column: str) -> int | None:
    """The sum of a counter column, None when the variant's controller does not count it."""
    if not rows or rows[0].get(column) is None:
        return None
    return sum(r[column] for r in rows)


PARTS = "parts"
SOURCE = "scenario.yaml"


def _atomic_write(path: Path, data: bytes | str) -> None:
    """Write ``path`` through a temp file in the same directory and rename it into place."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".partial", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data.encode() if isinstance(data, str) else data)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _write_tables(out: Path, res: Results, complete: bool, progress: dict | None = None) -> None:
    """runs.csv, timing.csv and summary.json of ``res`` into ``out``, each atomically."""
    _atomic_write(out / "runs.csv", _csv_text(run_columns(res.scenario), res.rows))
    _atomic_write(out / "timing.csv", _csv_text(TIMING_COLUMNS, res.timing))
    _atomic_write(out / "events.csv", _csv_text(EVENT_COLUMNS, res.events))
    summary = {
        "haic_mj_version": __version__,
        "scenario": res.scenario.name,
        "complete": complete,
        **(progress or {}),
        "variants": summarize(res),
        "wall_s": round(res.wall_s, 3),
        "resolved": res.scenario.resolved(),
    }
    _atomic_write(out / "summary.json", json.dumps(summary, indent=2) + "\n")


def _write_record(out: Path, res: Results) -> None:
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
    _atomic_write(out / "record.npz", buf.getvalue())


class ResultsWriter:
    """Writes a results directory while the scenario runs.

    Each finished batch goes to ``parts/`` as one file (atomically), and runs.csv,
    timing.csv and summary.json are rewritten (atomically) from all parts so far, with
    ``"complete": false`` until the last batch. So a run interrupted by Ctrl-C or a kill
    leaves a valid directory holding every finished run, and ``--resume DIR`` runs only
    the missing ones. :meth:`finish` writes record.npz and removes ``parts/``.

    The scenario as run (``extends`` merged, ``--set`` applied) is kept as a
    self-contained ``scenario.yaml``, so a resumed run rebuilds exactly the same scenario.
    """

    def __init__(self, out: Path, scenario, parts: list | None = None):
        self.out = Path(out)
        self.scenario = scenario
        self.parts = list(parts or [])
        self.wall_s = 0.0
        self.complete = False

    @classmethod
    def create(cls, out: Path, scenario):
        """Start a fresh directory (an older one at ``out`` is replaced)."""
        import yaml

        out = Path(out)
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".partial", dir=out.parent))
        (tmp / PARTS).mkdir()
        (tmp / SOURCE).write_text(
            f"# {scenario.name}, as run (extends merged, --set applied)\n"
            + yaml.safe_dump(scenario.raw, sort_keys=False, allow_unicode=True)
        )
        _replace_dir(tmp, out)
        writer = cls(out, scenario)
        writer._refresh(complete=False)
        return writer

    @classmethod
    def resume(cls, out: Path):
        """Reopen ``out``: its scenario, and the batches already finished.

        Raises:
            ScenarioError: when ``out`` is not a resumable results directory.
        """
        from haic_mj.scenario import ScenarioError, load_scenario

        out = Path(out)
        if not (out / SOURCE).exists() or not (out / "summary.json").exists():
            raise ScenarioError(f"--resume {out}: not a results directory written by haic-mj run")
        scenario = load_scenario(out / SOURCE)
        writer = cls(out, scenario)
        summary = read_summary(out)
        writer.complete = bool(summary.get("complete"))
        writer.wall_s = float(summary.get("wall_s") or 0.0)  # time already spent
        for f in sorted((out / PARTS).glob("*.npz")) if (out / PARTS).exists() else []:
            writer.parts.append(_load_part(f))
        return writer

    def done(self) -> set[tuple[int, int]]:
        """``(variant, run)`` pairs already on disk."""
        return {(p.variant, int(r)) for p in self.parts for r in p.runs}

    def add(self, part) -> None:
        """Store one finished batch and refresh the tables."""
        name = f"{part.variant:03d}-{int(part.runs[0]):07d}.npz"
        buf = io.BytesIO()
        np.savez(
            buf,
            variant=part.variant,
            runs=part.runs,
            rows=json.dumps(part.rows),
            lengths=part.lengths,
            step_s=part.step_s,
            events=json.dumps([[e.k, e.run, e.text] for e in part.events]),
            **{f"series/{k}": v for k, v in part.series.items()},
        )
        (self.out / PARTS).mkdir(exist_ok=True)
        _atomic_write(self.out / PARTS / name, buf.getvalue())
        self.parts.append(part)
        self._refresh(complete=False)

    def results(self) -> Results:
        return merge(self.scenario, self.parts, self.wall_s)

    def _refresh(self, complete: bool) -> None:
        progress = {"runs_done": len(self.done()), "runs_expected": self.scenario.run_count()}
        _write_tables(self.out, self.results(), complete, progress)

    def finish(self) -> Path:
        """All batches are in: write record.npz, mark the directory complete."""
        _write_record(self.out, self.results())
        self._refresh(complete=True)
        shutil.rmtree(self.out / PARTS, ignore_errors=True)
        return self.out


def _load_part(path: Path) -> BatchResult:
    with np.load(path) as z:
        series = {k.split("/", 1)[1]: z[k] for k in z.files if k.startswith("series/")}
        return BatchResult(
            variant=int(z["variant"]),
            runs=z["runs"],
            rows=json.loads(str(z["rows"])),
            series=series,
            lengths=z["lengths"],
            step_s=z["step_s"],
            events=[Event(k, r, t) for k, r, t in json.loads(str(z["events"]))],
        )


def _replace_dir(src: Path, dst: Path) -> None:
    """Move ``src`` to ``dst``; an existing ``dst`` is swapped out first, then deleted."""
    if dst.exists():
        trash = dst.with_name(f".{dst.name}.old")
        shutil.rmtree(trash, ignore_errors=True)
        dst.rename(trash)
        src.rename(dst)
        shutil.rmtree(trash, ignore_errors=True)
    else:
        src.rename(dst)


def read_runs(path: Path) -> list[dict]:
    """runs.csv back as typed dicts (floats, ints, bools; None for empty cells).

    A cell written from an integer (``run``, ``steps``, a counter) has no decimal point or
    exponent and reads back as an int: floats are always written with one (:func:`_cell`).
    """
    rows = []
    with open(Path(path) / "runs.csv", newline="") as f:
        for raw in csv.DictReader(f):
            row = {}
            for key, val in raw.items():
                if key in TEXT_COLUMNS:
                    row[key] = val
                elif val in ("true", "false"):
                    row[key] = val == "true"
                elif val == "":
                    row[key] = None
                elif val.lstrip("-").isdigit():
                    row[key] = int(val)
                else:
                    row[key] = float(val)
            rows.append(row)
    return rows


def read_summary(path: Path) -> dict:
    return json.loads((Path(path) / "summary.json").read_text())
