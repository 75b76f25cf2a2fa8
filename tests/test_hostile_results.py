"""Damaged results (issue 21, item 8): the report, the API and ``--resume`` refuse them.

Every results file is read through ``haic_mj.reader``: a truncated summary.json, a
runs.csv whose header or rows do not parse, a file that is not a regular file (a link to
/dev/zero, a FIFO, a directory) or is over the size bound is one line naming the file,
never a traceback, a table of nonsense or a read that does not end. ``--resume`` on a
complete directory checks its files against the digests summary.json holds before it
says there is nothing to do. Each case asserts the exit code (or the error), one line,
and no traceback.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest

import haic_mj
from haic_mj import report
from haic_mj.reader import file_digests, read_runs, read_summary
from haic_mj.scenario import ScenarioError
from haic_mj.scenario.limits import MAX_RESULTS_FILE_BYTES
from tests.conftest import run_cli

TINY = """\
description: tiny
plant: {type: unicycle}
dt: 0.1
controllers:
  - type: polar
  - type: haic
starts:
  type: poses
  poses: [[1, 0.5, 0], [-0.5, 1, 1], [0.3, -1, 0]]
stop: {rule: duration, timeout: 1}
report: {figures: [compare]}
"""


@pytest.fixture(scope="module")
def finished(tmp_path_factory) -> Path:
    """One complete results directory; each test damages its own copy."""
    root = tmp_path_factory.mktemp("finished")
    (root / "tiny.yaml").write_text(TINY)
    return haic_mj.run(root / "tiny.yaml", out=root / "out", workers=1).dir


@pytest.fixture
def results(finished, tmp_path) -> Path:
    out = tmp_path / "out"
    shutil.copytree(finished, out)
    return out


def _replace(path: Path, data: bytes | str) -> None:
    path.unlink()
    path.write_bytes(data.encode() if isinstance(data, str) else data)


def _link(path: Path, target: str) -> None:
    path.unlink()
    path.symlink_to(target)


def _fifo(path: Path) -> None:
    path.unlink()
    os.mkfifo(path)


def _sparse(path: Path, size: int) -> None:
    """``path`` made ``size`` bytes long without writing them (a hole)."""
    with open(path, "r+b") as f:
        f.truncate(size)


def _header_only_row(path: Path) -> None:
    text = path.read_text()
    _replace(path, text + "haic,0\n")


def _not_a_number(path: Path) -> None:
    head, first, *rest = path.read_text().splitlines(keepends=True)
    cells = first.split(",")
    cells[head.split(",").index("J")] = "lots"
    _replace(path, head + ",".join(cells) + "".join(rest))


def _summary(results: Path, change) -> None:
    summary = json.loads((results / "summary.json").read_text())
    change(summary)
    _replace(results / "summary.json", json.dumps(summary))


#: name -> (damage, the file named, words of the one line)
DAMAGE = {
    "truncated summary.json": (
        lambda o: _replace(o / "summary.json", (o / "summary.json").read_bytes()[:300]),
        "summary.json",
        ("damaged (not JSON",),
    ),
    "empty summary.json": (
        lambda o: _replace(o / "summary.json", ""),
        "summary.json",
        ("not JSON",),
    ),
    "summary.json a list": (
        lambda o: _replace(o / "summary.json", "[1, 2]"),
        "summary.json",
        ("not an object",),
    ),
    "summary.json nested too deep": (
        lambda o: _replace(o / "summary.json", "[" * 100_000 + "]" * 100_000),
        "summary.json",
        ("not JSON",),
    ),
    "summary.json variants not objects": (
        lambda o: _summary(o, lambda s: s.update(variants={"a": 1})),
        "summary.json",
        ("variant 'a'",),
    ),
    "summary.json count not a number": (
        lambda o: _summary(o, lambda s: next(iter(s["variants"].values())).update(attempts="x")),
        "summary.json",
        ("attempts is not a number",),
    ),
    "summary.json variant name with an escape": (
        lambda o: _summary(o, lambda s: s.update(variants={"\x1b[2Jx": {}})),
        "summary.json",
        ("\\x1b[2Jx",),
    ),
    "summary.json scenario name with an escape": (
        lambda o: _summary(o, lambda s: s.update(scenario="\x1b]0;pwned\x07")),
        "summary.json",
        ("scenario is not a printable name",),
    ),
    "summary.json not UTF-8": (
        lambda o: _replace(o / "summary.json", b'{"\xff": 1}'),
        "summary.json",
        ("not UTF-8",),
    ),
    "summary.json a link to /dev/zero": (
        lambda o: _link(o / "summary.json", "/dev/zero"),
        "summary.json",
        ("not a regular file",),
    ),
    "summary.json a FIFO": (
        lambda o: _fifo(o / "summary.json"),
        "summary.json",
        ("not a regular file",),
    ),
    "summary.json over the bound": (
        lambda o: _sparse(o / "summary.json", MAX_RESULTS_FILE_BYTES + 1),
        "summary.json",
        (f"a results file is at most {MAX_RESULTS_FILE_BYTES} bytes",),
    ),
    "garbage runs.csv": (
        lambda o: _replace(o / "runs.csv", "the quick brown fox\njumps, over, the lazy dog\n"),
        "runs.csv",
        (":1: not a haic-mj header", "lacks variant, run"),
    ),
    "random bytes runs.csv": (
        lambda o: _replace(o / "runs.csv", bytes(range(256)) * 8),
        "runs.csv",
        ("not UTF-8",),
    ),
    "runs.csv a row of another width": (
        lambda o: _header_only_row(o / "runs.csv"),
        "runs.csv",
        (":8: a row that has 2 cells",),
    ),
    "runs.csv a cell not a number": (
        lambda o: _not_a_number(o / "runs.csv"),
        "runs.csv",
        (":2: J: 'lots' is not a number",),
    ),
    "runs.csv a NUL": (
        lambda o: _replace(o / "runs.csv", (o / "runs.csv").read_text().replace("polar", "po\0")),
        "runs.csv",
        ("holds '\\x00'",),
    ),
    "runs.csv an escape in a variant": (
        lambda o: _replace(o / "runs.csv", (o / "runs.csv").read_text().replace("polar", "\x1bc")),
        "runs.csv",
        ("holds '\\x1b'",),
    ),
    "runs.csv a repeated column": (
        lambda o: _replace(o / "runs.csv", "variant,run,run\na,1,1\n"),
        "runs.csv",
        ("repeats a column",),
    ),
    "runs.csv a link to /dev/zero": (
        lambda o: _link(o / "runs.csv", "/dev/zero"),
        "runs.csv",
        ("not a regular file",),
    ),
    "runs.csv a FIFO": (lambda o: _fifo(o / "runs.csv"), "runs.csv", ("not a regular file",)),
    "runs.csv a directory": (
        lambda o: ((o / "runs.csv").unlink(), (o / "runs.csv").mkdir()),
        "runs.csv",
        ("not a regular file",),
    ),
    "runs.csv over the bound": (
        lambda o: _sparse(o / "runs.csv", MAX_RESULTS_FILE_BYTES + 1),
        "runs.csv",
        ("bytes; a results file is at most",),
    ),
    "timing.csv garbage": (
        lambda o: _replace(o / "timing.csv", "step,us\n1,2,3\n"),
        "timing.csv",
        ("not a haic-mj header",),
    ),
    "timing.csv a link to /dev/zero": (
        lambda o: _link(o / "timing.csv", "/dev/zero"),
        "timing.csv",
        ("not a regular file",),
    ),
}


def _report(out: Path) -> None:
    """What ``haic-mj report DIR --no-figures`` reads, through the report's functions."""
    report.table(read_summary(out))
    report.extra_tables(out)


@pytest.mark.parametrize("case", list(DAMAGE))
def test_the_report_refuses_damaged_results_in_one_line(case, results):
    damage, name, words = DAMAGE[case]
    damage(results)
    with pytest.raises(ScenarioError) as err:
        _report(results)
    line = str(err.value)
    assert "\n" not in line and "\x1b" not in line and len(line) < 400, line
    assert line.startswith(str(results / name)), line
    for w in words:
        assert w in line, (w, line)


@pytest.mark.parametrize("case", ["truncated summary.json", "garbage runs.csv"])
def test_haic_mj_report_exits_2_on_damaged_results(case, results):
    DAMAGE[case][0](results)
    proc = run_cli("report", str(results), "--no-figures")
    assert proc.returncode == 2, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr


def test_the_api_refuses_damaged_results(results):
    (results / "runs.csv").write_text("the quick brown fox\n")
    with pytest.raises(ScenarioError, match=r"runs\.csv:1: not a haic-mj header"):
        assert haic_mj.read(results).runs is None
    _replace(results / "record.npz", b"PK\x03\x04 not a zip at all")
    with pytest.raises(ScenarioError, match=r"record\.npz: damaged"):
        haic_mj.read(results).series(0, "pose")
    _link(results / "record.npz", "/dev/zero")
    with pytest.raises(ScenarioError, match=r"record\.npz: not a regular file"):
        haic_mj.read(results).signals(0)


def test_intact_results_read_as_before(finished, results):
    """The checks refuse nothing a run wrote: the table, the rows and the series."""
    assert read_runs(results) == read_runs(finished) and len(read_runs(results)) == 6
    _report(results)
    assert haic_mj.read(results).series(1, "pose").shape[0] == 3


# ------------------------------------------------------------------------------ resume


def _assert_one_line(proc: subprocess.CompletedProcess, code: int, *words: str) -> str:
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == code, proc.stderr
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


def test_summary_json_holds_the_digest_of_each_file(finished):
    summary = read_summary(finished)
    assert summary["files"]["runs.csv"].pop("rows") == 6 == len(read_runs(finished))
    assert summary["files"] == file_digests(finished)
    # the results; not timing.csv, whose wall times differ from run to run (summary.json
    # stays the same for the same scenario and seed)
    assert set(summary["files"]) == {"runs.csv", "events.csv", "record.npz"}
    assert list(summary)[:2] == ["haic_mj_version", "scenario"]  # is_results reads the head


def test_resume_of_an_intact_complete_directory_has_nothing_to_do(results):
    proc = run_cli("run", "--resume", str(results), "--quiet")
    _assert_one_line(proc, 0, "is complete; nothing to resume")


def _last(path: Path) -> str:
    return path.read_text().splitlines(keepends=True)[-1]


def _flip_a_digit(path: Path) -> None:
    text = path.read_text()
    i = next(i for i, c in enumerate(text) if c.isdigit() and i > text.index("\n"))
    _replace(path, text[:i] + str((int(text[i]) + 1) % 10) + text[i + 1 :])


#: name -> (damage, words of the one line)
RESUME_DAMAGE = {
    "runs.csv a row that does not parse": (
        lambda o: _header_only_row(o / "runs.csv"),
        ("runs.csv:8: a row that has 2 cells",),
    ),
    "runs.csv a row more": (
        lambda o: _replace(o / "runs.csv", (o / "runs.csv").read_text() + _last(o / "runs.csv")),
        ("runs.csv: does not match summary.json (7 rows where summary.json says 6)",),
    ),
    "runs.csv a row fewer": (
        lambda o: _replace(o / "runs.csv", "".join((o / "runs.csv").open().readlines()[:-1])),
        ("runs.csv", "5 rows where summary.json says 6"),
    ),
    "runs.csv a digit changed": (
        lambda o: _flip_a_digit(o / "runs.csv"),
        ("runs.csv: does not match summary.json (its digest differs)", "--overwrite"),
    ),
    "runs.csv deleted": (lambda o: (o / "runs.csv").unlink(), ("runs.csv", "(missing)")),
    "runs.csv a link to /dev/zero": (
        lambda o: _link(o / "runs.csv", "/dev/zero"),
        ("runs.csv: not a regular file",),
    ),
    "events.csv edited": (
        lambda o: _replace(o / "events.csv", (o / "events.csv").read_text() + 'v,0,1.0,"x"\n'),
        ("events.csv: does not match summary.json",),
    ),
    "record.npz truncated": (
        lambda o: _replace(o / "record.npz", (o / "record.npz").read_bytes()[:100]),
        ("record.npz: does not match summary.json",),
    ),
    "summary.json truncated": (
        lambda o: _replace(o / "summary.json", (o / "summary.json").read_bytes()[:300]),
        ("summary.json: damaged", "cannot resume it"),
    ),
}


@pytest.mark.parametrize("case", list(RESUME_DAMAGE))
def test_resume_verifies_a_complete_directory(case, results):
    damage, words = RESUME_DAMAGE[case]
    damage(results)
    before = sorted((p.name, p.lstat().st_mtime_ns) for p in results.iterdir())
    proc = run_cli("run", "--resume", str(results), "--quiet")
    line = _assert_one_line(proc, 2, *words)
    assert str(results) in line
    assert sorted((p.name, p.lstat().st_mtime_ns) for p in results.iterdir()) == before


def test_resume_of_a_complete_directory_without_digests_trusts_it(results):
    """A summary.json written before it held digests cannot be checked: as before."""
    _summary(results, lambda s: s.pop("files"))
    proc = run_cli("run", "--resume", str(results), "--quiet")
    _assert_one_line(proc, 0, "is complete; nothing to resume")
