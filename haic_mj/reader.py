"""Reading a results directory back, checked: the one place results files are read.

The report, the API's :class:`~haic_mj.api.Results` and ``--resume`` read runs.csv,
summary.json, timing.csv and record.npz through here, so a directory that is damaged,
copied from elsewhere or made by hand is refused with one line naming the file
(:class:`~haic_mj.scenario.ScenarioError`), never read as nonsense, or forever:

* every file must be a regular file (a link to one is followed) within
  :data:`~haic_mj.scenario.limits.MAX_RESULTS_FILE_BYTES`;
* a CSV file must have its header's columns in every row, and printable cells (they
  are printed); runs.csv ``variant`` and ``run``, and numbers where numbers go;
* summary.json must be JSON holding what a run writes and the report reads;
* a complete directory's files must match the digests summary.json holds
  (:func:`verify_files`, for ``--resume``).

Imports :mod:`haic_mj.metrics` (runs.csv's columns) and the scenario's error and limits.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import stat
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from haic_mj.metrics import TEXT_COLUMNS
from haic_mj.scenario.errors import ScenarioError, got
from haic_mj.scenario.limits import MAX_RESULTS_FILE_BYTES


def first_line(err: Exception) -> str:
    return str(err).splitlines()[0][:120] if str(err) else type(err).__name__


def results_file(directory: Path, name: str) -> Path:
    """``directory/name``, checked to be a file a reader may take: a regular file (a link
    to one is followed) of at most :data:`~haic_mj.scenario.limits.MAX_RESULTS_FILE_BYTES`.

    A link to /dev/zero or a FIFO would otherwise be read until memory runs out.

    Raises:
        ScenarioError: the file is missing, not a regular file, or too large.
    """
    path = Path(directory) / name
    try:
        st = path.stat()
    except OSError as err:
        raise ScenarioError(f"{path}: {err.strerror or 'cannot be read'}; not a complete "
                            "results directory") from None  # fmt: skip
    if not stat.S_ISREG(st.st_mode):
        raise ScenarioError(f"{path}: not a regular file; not reading it")
    if st.st_size > MAX_RESULTS_FILE_BYTES:
        raise ScenarioError(f"{path}: {st.st_size} bytes; a results file is at most "
                            f"{MAX_RESULTS_FILE_BYTES} bytes, not reading it")  # fmt: skip
    return path


def _read_text(directory: Path, name: str) -> tuple[Path, str]:
    """A results file's text, within the size bound even if it grows while read."""
    path = results_file(directory, name)
    try:
        with open(path, "rb") as f:
            data = f.read(MAX_RESULTS_FILE_BYTES + 1)
        if len(data) > MAX_RESULTS_FILE_BYTES:
            raise ScenarioError(f"{path}: grew past {MAX_RESULTS_FILE_BYTES} bytes while read")
        return path, data.decode()
    except UnicodeDecodeError:
        raise ScenarioError(f"{path}: damaged (not UTF-8 text)") from None
    except OSError as err:
        raise ScenarioError(f"{path}: cannot be read ({err.strerror})") from None


def read_table(directory: Path, name: str, required: tuple[str, ...] = ()) -> list[dict]:
    """A results CSV file as text rows, each checked to have the header's cells.

    Raises:
        ScenarioError: :func:`results_file`'s refusals, a header that lacks a column of
            ``required`` or repeats one, a row of another width, a cell that is not
            printable text (it is printed), or text that is not CSV; naming the line.
    """
    path, text = _read_text(directory, name)
    reader = csv.reader(io.StringIO(text, newline=""))
    try:
        header = next(reader, [])
        lacks = [c for c in required if c not in header]
        if lacks or len(set(header)) != len(header) or not header:
            what = f"lacks {', '.join(lacks[:3])}" if lacks else "repeats a column or is empty"
            raise ScenarioError(f"{path}:1: not a haic-mj header (it {what})")
        rows = []
        for cells in reader:
            if len(cells) != len(header):
                raise ScenarioError(f"{path}:{reader.line_num}: a row that has {len(cells)} "
                                    f"cells; the header has {len(header)} columns")  # fmt: skip
            bad = next((i for i, c in enumerate(cells) if not c.isprintable()), None)
            if bad is not None:
                char = next(c for c in cells[bad] if not c.isprintable())
                raise ScenarioError(f"{path}:{reader.line_num}: {header[bad]}: holds {char!r}; "
                                    "a cell is printable text")  # fmt: skip
            rows.append(dict(zip(header, cells, strict=True)))
    except csv.Error as err:
        raise ScenarioError(f"{path}:{reader.line_num}: not CSV ({err})") from None
    return rows


#: The columns runs.csv must have to be read: every row is a variant's run (a file made
#: by hand for a test may hold only the columns it needs).
RUNS_REQUIRED = ("variant", "run")


def read_runs(path: Path) -> list[dict]:
    """runs.csv back as typed dicts (floats, ints, bools; None for empty cells).

    A cell written from an integer (``run``, ``steps``, a counter) has no decimal point or
    exponent and reads back as an int: floats are always written with one
    (:func:`haic_mj.record.csv_text`).

    Raises:
        ScenarioError: :func:`read_table`'s refusals (:data:`RUNS_REQUIRED`), or a
            number column's cell that is not a number, naming its line and column.
    """
    rows = read_table(path, "runs.csv", RUNS_REQUIRED)
    for line, row in enumerate(rows, start=2):
        for key, val in row.items():
            if key in TEXT_COLUMNS:
                continue
            try:
                row[key] = _typed(val)
            except ValueError:
                raise ScenarioError(f"{Path(path) / 'runs.csv'}:{line}: {key}: {got(val)} is "
                                    "not a number, true, false or empty") from None  # fmt: skip
    return rows


def _typed(val: str) -> float | int | bool | None:
    if val in ("true", "false"):
        return val == "true"
    if val == "":
        return None
    if val.lstrip("-").isdigit():
        return int(val)
    return float(val)


#: The keys of a variant in summary.json that the report reads as numbers (None: none).
SUMMARY_NUMBERS = ("attempts", "converged", "settled", "settle_assessed", "t_conv_median",
                   "t_conv_max", "J_median", "c_N_median", "abs_y_N_median")  # fmt: skip


def read_summary(path: Path) -> dict:
    """summary.json back, checked to be one a run wrote.

    Raises:
        ScenarioError: :func:`results_file`'s refusals, text that is not JSON (a file cut
            short), or JSON that is not as a run writes it (:func:`_summary_problem`).
    """
    file, text = _read_text(path, "summary.json")
    try:
        summary = json.loads(text)
    except (ValueError, RecursionError) as err:
        raise ScenarioError(f"{file}: damaged (not JSON: {first_line(err)})") from None
    problem = _summary_problem(summary)
    if problem is not None:
        raise ScenarioError(f"{file}: damaged ({problem})")
    return summary


def _summary_problem(summary: Any) -> str | None:
    """What in summary.json is not as a run writes it, or None: it is an object; its
    ``scenario`` a printable name, ``resolved`` an object, ``variants`` an object of
    objects under printable names, whose counts and medians are numbers (or None).

    A key that is absent is not checked here (a summary written by hand for a test, or
    by an older haic-mj, may lack some): a reader that needs it says so.
    """
    if not isinstance(summary, dict):
        return "not an object"
    name = summary.get("scenario", "")
    if not (isinstance(name, str) and name.isprintable()):
        return "its scenario is not a printable name"
    if not isinstance(summary.get("resolved", {}), dict):
        return "resolved is not an object"
    variants = summary.get("variants", {})
    if not isinstance(variants, dict):
        return "variants is not an object"
    for name, v in variants.items():
        if not name.isprintable() or not isinstance(v, dict):
            return f"variant {got(name)} is not a printable name with an object"
        bad = next((k for k in SUMMARY_NUMBERS if not _number(v.get(k))), None)
        if bad is not None:
            return f"variant {got(name)}: {bad} is not a number"
    return None


def _number(value: Any) -> bool:
    return value is None or (isinstance(value, int | float) and not isinstance(value, bool))


def read_record(path: Path) -> Any:
    """record.npz opened (``with read_record(dir) as rec``), checked as the other files.

    Raises:
        ScenarioError: :func:`results_file`'s refusals, or a file that is not an npz archive.
    """
    file = results_file(path, "record.npz")
    try:
        return np.load(file, allow_pickle=False)
    except (OSError, ValueError, zipfile.BadZipFile) as err:
        raise ScenarioError(f"{file}: damaged ({first_line(err)})") from None


#: The files whose digests a complete summary.json holds (``files``), to verify them:
#: the results, not timing.csv, whose wall times would make two runs' summary.json differ.
VERIFIED = ("runs.csv", "events.csv", "record.npz")


def file_digests(directory: Path, rows: int | None = None) -> dict[str, dict]:
    """``{name: {"bytes", "sha256"}}`` of the :data:`VERIFIED` files in ``directory``,
    and runs.csv's ``rows`` when given: what ``--resume`` checks a complete directory
    against (summary.json's ``files``)."""
    out: dict[str, dict] = {}
    for name in VERIFIED:
        if not (Path(directory) / name).exists():
            continue
        h, size = hashlib.sha256(), 0
        with open(results_file(directory, name), "rb") as f:
            while block := f.read(1 << 20):
                h.update(block)
                size += len(block)
        out[name] = {"bytes": size, "sha256": h.hexdigest()}
    if rows is not None and "runs.csv" in out:
        out["runs.csv"]["rows"] = rows
    return out


def verify_files(out: Path, summary: dict) -> None:
    """Each file a complete summary.json names is as the run left it.

    A summary without ``files`` (written by an older haic-mj) cannot be checked.

    Raises:
        ScenarioError: a file missing, not a regular file, or whose size or digest
            differ from summary.json's (for runs.csv, its rows where they differ).
    """
    want = summary.get("files")
    if not isinstance(want, dict):
        return
    have = file_digests(out)
    for name, digest in want.items():
        found = have.get(name)
        if found is not None and all(digest.get(k) == v for k, v in found.items()):
            continue
        what = "missing" if found is None else "its digest differs"
        if found is not None and name == "runs.csv":  # read_table: its own line if damaged
            rows = len(read_table(out, name))
            if rows != digest.get("rows"):
                what = f"{rows} rows where summary.json says {digest.get('rows')}"
        raise ScenarioError(
            f"{out / name}: does not match summary.json ({what}): damaged or "
            "edited after the run; run the scenario again with --overwrite"
        )
