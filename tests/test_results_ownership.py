"""Results directories are never lost or mixed (issue 13, items 1, 2, 3, 5 and 7).

Hostile cases: bad ``--out`` targets, ``--overwrite``/``--resume`` misuse, budget
refusals, damaged results directories and locks held by a live run. Each asserts exit 2,
one line on stderr, no traceback, and that nothing in the test's directory changed.
"""

from __future__ import annotations

import errno
import json
import os
import shutil
import stat
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from haic_mj.api import run_into
from haic_mj.record import ResultsWriter, read_summary
from haic_mj.runner.loop import simulate_batch
from haic_mj.scenario import ScenarioError, load_scenario
from tests.conftest import REPO, run_cli

TINY = """\
description: tiny
plant: {type: unicycle}
dt: 0.1
controllers:
  - type: polar
starts:
  type: poses
  poses: [[1, 0.5, 0], [-0.5, 1, 1], [0.3, -1, 0]]
stop: {rule: duration, timeout: 1}
"""


def snapshot(root: Path) -> dict[str, tuple]:
    """Every entry under ``root``: kind, mode, size, mtime and content of files."""
    out = {}
    for p in sorted(root.rglob("*")):
        st = p.lstat()
        body = p.read_bytes() if stat.S_ISREG(st.st_mode) else None
        link = os.readlink(p) if p.is_symlink() else None
        out[str(p.relative_to(root))] = (st.st_mode, st.st_size, st.st_mtime_ns, body, link)
    return out


def assert_refused(proc: subprocess.CompletedProcess, before: dict, root: Path, *words: str):
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2, proc.stderr
    assert len(lines) == 1, proc.stderr
    assert "Traceback" not in proc.stderr and lines[0].startswith("haic-mj")
    assert "error: " in lines[0]
    for w in words:
        assert w in lines[0], lines[0]
    assert snapshot(root) == before, "a refused run changed files"


@pytest.fixture
def tiny(tmp_path) -> Path:
    path = tmp_path / "tiny.yaml"
    path.write_text(TINY)
    return path


def _results(tmp_path: Path, name: str = "res") -> Path:
    """A complete results directory of TINY, written in this process (fast)."""
    sc = load_scenario(tmp_path / "tiny.yaml")
    out = tmp_path / name
    run_into(ResultsWriter.create(out, sc))
    return out


def _partial(tmp_path: Path, name: str = "cut", overrides=()) -> Path:
    """An interrupted results directory of TINY: run 0 finished, runs 1 and 2 missing."""
    sc = load_scenario(tmp_path / "tiny.yaml", list(overrides))
    out = tmp_path / name
    writer = ResultsWriter.create(out, sc)
    writer.add(simulate_batch(sc, 0, np.arange(1)))
    writer.close(keep=True)
    return out


# ------------------------------------------------------------------ bad --out targets


def _out_file(t):
    (t / "f").write_text("x")
    return ["--out", str(t / "f")]


def _parent_file(t):
    (t / "f").write_text("x")
    return ["--out", str(t / "f" / "res")]


def _grandparent_file(t):
    (t / "f").write_text("x")
    return ["--out", str(t / "f" / "a" / "res")]


def _user_dir(t):
    (t / "mine").mkdir()
    (t / "mine" / "notes.txt").write_text("keep")
    return ["--out", str(t / "mine")]


def _user_dir_overwrite(t):
    return [*_user_dir(t), "--overwrite"]


def _summary_and_tex(t):
    (t / "thesis").mkdir()
    (t / "thesis" / "summary.json").write_text('{"haic_mj_version": "0"}')
    (t / "thesis" / "thesis.tex").write_text("\\documentclass{article}")
    return ["--out", str(t / "thesis"), "--overwrite"]


def _foreign_summary(t):
    (t / "d").mkdir()
    (t / "d" / "summary.json").write_text("{}")
    (t / "d" / "scenario.yaml").write_text("x: 1")
    return ["--out", str(t / "d"), "--overwrite"]


def _results_no_overwrite(t):
    return ["--out", str(_results(t))]


def _symlink_to_results(t):
    (t / "link").symlink_to(_results(t))
    return ["--out", str(t / "link"), "--overwrite"]


def _dangling_symlink(t):
    (t / "link").symlink_to(t / "nowhere")
    return ["--out", str(t / "link")]


def _symlink_to_file(t):
    (t / "f").write_text("x")
    (t / "link").symlink_to(t / "f")
    return ["--out", str(t / "link"), "--overwrite"]


def _fifo(t):
    os.mkfifo(t / "pipe")
    return ["--out", str(t / "pipe")]


def _dev_null(t):
    return ["--out", "/dev/null"]


def _cwd(t):
    return ["--out", str(t)]


def _above_cwd(t):
    return ["--out", str(t.parent)]


def _cwd_overwrite(t):
    return ["--out", str(t), "--overwrite"]


def _overwrite_with_resume(t):
    return ["--resume", str(_partial(t)), "--overwrite"]


def _locked_fresh(t):
    (t / ".res.lock").write_text(f"{os.getppid()}\n")  # a live process: pytest's parent
    return ["--out", str(t / "res")]


def _locked_overwrite(t):
    out = _results(t)
    (t / ".res.lock").write_text(f"{os.getppid()}\n")
    return ["--out", str(out), "--overwrite"]


def _locked_resume(t):
    out = _partial(t)
    (t / ".cut.lock").write_text(f"{os.getppid()}\n")
    return ["--resume", str(out)]


BAD_OUT = {
    "out is a file": (_out_file, "not a directory"),
    "parent is a file": (_parent_file, "is a file"),
    "grandparent is a file": (_grandparent_file, "is a file"),
    "a user's directory": (_user_dir, "not haic-mj results"),
    "a user's directory, --overwrite": (_user_dir_overwrite, "not haic-mj results"),
    "summary.json beside thesis.tex": (_summary_and_tex, "not haic-mj results"),
    "a summary.json not ours": (_foreign_summary, "not haic-mj results"),
    "results without --overwrite": (_results_no_overwrite, "--overwrite"),
    "a symlink to results": (_symlink_to_results, "not a directory"),
    "a dangling symlink": (_dangling_symlink, "not a directory"),
    "a symlink to a file": (_symlink_to_file, "not a directory"),
    "a FIFO": (_fifo, "not a directory"),
    "/dev/null": (_dev_null, "not a directory"),
    "the working directory": (_cwd, "working directory"),
    "above the working directory": (_above_cwd, "working directory"),
    "the working directory, --overwrite": (_cwd_overwrite, "working directory"),
    "--overwrite with --resume": (_overwrite_with_resume, "--overwrite"),
    "locked by a live run": (_locked_fresh, "another haic-mj run"),
    "locked by a live run, --overwrite": (_locked_overwrite, "another haic-mj run"),
    "locked by a live run, --resume": (_locked_resume, "another haic-mj run"),
}


@pytest.mark.parametrize("case", list(BAD_OUT))
def test_a_bad_out_is_refused_in_one_line(case, tiny, tmp_path):
    make, word = BAD_OUT[case]
    args = make(tmp_path)
    scenario = [] if "--resume" in args else [str(tiny)]
    before = snapshot(tmp_path)
    proc = run_cli("run", *scenario, *args, "--quiet", "--workers", "1", cwd=tmp_path)
    assert_refused(proc, before, tmp_path, word)


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only directories")
def test_a_read_only_parent_is_refused(tiny, tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        before = snapshot(tmp_path)
        proc = run_cli("run", str(tiny), "--out", str(ro / "res"), "--quiet", cwd=tmp_path)
        assert_refused(proc, before, tmp_path, "permission denied", str(ro))
    finally:
        ro.chmod(0o755)


# ------------------------------------------------------------------ flags


BAD_FLAGS = {
    "--overwrite=yes": (["--overwrite=yes"], "--overwrite"),
    "--force=1": (["--force=1"], "--force"),
    "--workers 0": (["--workers", "0"], "--workers"),
    "--workers -3": (["--workers", "-3"], "--workers"),
    "--workers two": (["--workers", "two"], "--workers"),
    "--resume with a scenario": (["--resume", "X"], "--resume"),
    "--resume with --set": (["--resume", "X", "--set", "seed=1"], "--resume"),
    "--resume with --out": (["--resume", "X", "--out", "Y"], "--resume"),
    "--resume of nothing": (["--resume", "nowhere"], "not a results directory"),
}


@pytest.mark.parametrize("case", list(BAD_FLAGS))
def test_a_bad_flag_is_refused_in_one_line(case, tiny, tmp_path):
    args, word = BAD_FLAGS[case]
    args = [str(_partial(tmp_path)) if a == "X" else a for a in args]
    if case == "--resume with a scenario":
        args = [str(tiny), *args]
    elif not args[0].startswith("--resume"):
        args = [str(tiny), "--out", str(tmp_path / "res"), *args]
    before = snapshot(tmp_path)
    proc = run_cli("run", *args, "--quiet", cwd=tmp_path)
    assert_refused(proc, before, tmp_path, word)


# ------------------------------------------------------------------ budgets


# Values inside the schema's bounds (scenario/limits.py) whose product is over the budget.
ARC_1E3 = "starts={type: arc, phi_step_deg: 1.0e-3}"
BUDGET = {
    "laps 1000 x repeats 10000": (["laps=1000", "repeats=10000"], "starts x repeats x laps"),
    "repeats 1e4 at dt 1e-4": (["repeats=10000", "dt=1.0e-4"], "bytes in memory"),
    "timeout 1e5 at dt 1e-4": (["stop.timeout=100000", "dt=1.0e-4"], "bytes in memory"),
    "arc of 1.8e5 starts x 1e4 repeats": ([ARC_1E3, "repeats=10000"], "bytes in memory"),
    "work over the limit": (
        ["repeats=3000", "stop.timeout=20000", "record.enabled=false"],
        "--force",
    ),
    "work over the limit, laps": (
        ["laps=50", "repeats=1000", "stop.timeout=2000", "record.enabled=false"],
        "--force",
    ),
    "record.every does not save rows": (
        [ARC_1E3, "repeats=10000", "record.every=1000"],
        "the runs.csv rows",
    ),
}


@pytest.mark.parametrize("case", list(BUDGET))
@pytest.mark.parametrize("force", [False, True])
def test_a_scenario_over_the_budget_is_refused_before_anything_is_written(
    case, force, tiny, tmp_path
):
    sets, word = BUDGET[case]
    if force and word == "--force":
        pytest.skip("--force lifts the work limit: see the next test")
    args = [a for s in sets for a in ("--set", s)] + (["--force"] if force else [])
    before = snapshot(tmp_path)
    proc = run_cli("run", str(tiny), "--out", str(tmp_path / "res"), *args, "--quiet",
                   cwd=tmp_path)  # fmt: skip
    assert_refused(proc, before, tmp_path, word, "over the limit")


def test_force_lifts_the_work_limit_but_not_the_memory_one(tiny):
    from haic_mj.runner.batches import check_budget, estimate
    from haic_mj.scenario.limits import MAX_RUN_PERIODS

    sc = load_scenario(tiny, ["repeats=3000", "stop.timeout=20000", "record.enabled=false"])
    assert estimate(sc)[0] > MAX_RUN_PERIODS
    with pytest.raises(ScenarioError, match="--force"):
        check_budget(sc)
    check_budget(sc, force=True)
    big = load_scenario(tiny, ["laps=1000", "repeats=10000"])
    with pytest.raises(ScenarioError, match="bytes in memory"):
        check_budget(big, force=True)


def test_the_api_refuses_the_same_way(tiny, tmp_path):
    import haic_mj

    with pytest.raises(ScenarioError, match="force=True"):
        haic_mj.run(haic_mj.load(tiny, ["repeats=3000", "stop.timeout=20000",
                                        "record.enabled=false"]), out=tmp_path / "x")  # fmt: skip
    out = _results(tmp_path)
    with pytest.raises(ScenarioError, match="overwrite=True"):
        haic_mj.run(haic_mj.load(tiny), out=out, workers=1)
    assert haic_mj.run(haic_mj.load(tiny), out=out, workers=1, overwrite=True).complete
    assert not (tmp_path / "x").exists()


# ------------------------------------------------------------------ damaged results


def _truncate(path: Path, keep: float = 0.5):
    data = path.read_bytes()
    path.write_bytes(data[: int(len(data) * keep)])


def _one_part(out: Path) -> Path:
    (part,) = sorted((out / "parts").glob("*.npz"))
    return part


def _rewrite_part(out: Path, **changes):
    part = _one_part(out)
    with np.load(part) as z:
        arrays = {k: z[k] for k in z.files}
    for k, v in changes.items():
        if v is None:
            arrays.pop(k)
        else:
            arrays[k] = v
    with open(part, "wb") as f:
        np.savez(f, **arrays)


def _foreign_part(t, out):
    other = _partial(t, "other", ["seed=7"])
    shutil.copy(_one_part(other), out / "parts" / "000-0000001.npz")


def _rows_of_other_runs(out):
    part = _one_part(out)
    with np.load(part) as z:
        rows = json.loads(str(z["rows"]))
    rows[0]["run"] = 2
    _rewrite_part(out, rows=json.dumps(rows))


DAMAGE = {
    "truncated part": (lambda t, o: _truncate(_one_part(o)), "damaged part"),
    "part cut to 10 bytes": (lambda t, o: _truncate(_one_part(o), 0.01), "damaged part"),
    "empty part": (lambda t, o: _one_part(o).write_bytes(b""), "damaged part"),
    "garbage part": (lambda t, o: _one_part(o).write_bytes(os.urandom(300)), "damaged part"),
    "part is a zip of text": (
        lambda t, o: shutil.copy(REPO / "pyproject.toml", _one_part(o)),
        "damaged part",
    ),
    "part of another scenario": (_foreign_part, "another scenario"),
    "part without a digest": (lambda t, o: _rewrite_part(o, digest=None), "another scenario"),
    "part with a wrong digest": (
        lambda t, o: _rewrite_part(o, digest=np.array("0" * 32)),
        "another scenario",
    ),
    "part of variant 9": (lambda t, o: _rewrite_part(o, variant=np.array(9)), "not in the"),
    "part of run 99": (lambda t, o: _rewrite_part(o, runs=np.array([99])), "part"),
    "part of no run": (
        lambda t, o: _rewrite_part(o, runs=np.array([], dtype=int), lengths=np.array([])),
        "part",
    ),
    "part with the same run twice": (
        lambda t, o: _rewrite_part(o, runs=np.array([0, 0])),
        "damaged part",
    ),
    "part lacking rows": (lambda t, o: _rewrite_part(o, rows=None), "damaged part"),
    "part with lengths of other runs": (
        lambda t, o: _rewrite_part(o, lengths=np.array([1, 2, 3])),
        "damaged part",
    ),
    "part whose rows are of another run": (lambda t, o: _rows_of_other_runs(o), "damaged"),
    "duplicated part": (
        lambda t, o: shutil.copy(_one_part(o), o / "parts" / "000-0000002.npz"),
        "also in",
    ),
    "truncated summary.json": (lambda t, o: _truncate(o / "summary.json"), "summary.json"),
    "summary.json is a list": (
        lambda t, o: (o / "summary.json").write_text('["haic_mj_version"]'),
        "summary.json",
    ),
    "empty summary.json": (lambda t, o: (o / "summary.json").write_text(""), "summary.json"),
    "summary.json not UTF-8": (
        lambda t, o: (o / "summary.json").write_bytes(b"\xff\xfe{"),
        "summary.json",
    ),
    "summary.json deleted": (
        lambda t, o: (o / "summary.json").unlink(),
        "not a results directory",
    ),
    "scenario.yaml deleted": (
        lambda t, o: (o / "scenario.yaml").unlink(),
        "not a results directory",
    ),
    "scenario.yaml edited": (
        lambda t, o: (o / "scenario.yaml").write_text(TINY.replace("timeout: 1", "timeout: 2")),
        "edited after the run",
    ),
    "scenario.yaml edited: seed": (
        lambda t, o: (o / "scenario.yaml").write_text(TINY + "seed: 5\n"),
        "edited after the run",
    ),
    "scenario.yaml made invalid": (
        lambda t, o: (o / "scenario.yaml").write_text("controllers: [\n"),
        "scenario.yaml",
    ),
    "scenario.yaml made binary": (
        lambda t, o: (o / "scenario.yaml").write_bytes(b"\x00\x01\x02\xff"),
        "scenario.yaml",
    ),
    "the directory is a file": (
        lambda t, o: (shutil.rmtree(o), o.write_text("x")),
        "not a results directory",
    ),
}


@pytest.mark.parametrize("case", list(DAMAGE))
def test_resume_refuses_a_damaged_directory_in_one_line(case, tiny, tmp_path):
    damage, word = DAMAGE[case]
    out = _partial(tmp_path)
    damage(tmp_path, out)
    before = snapshot(tmp_path)
    proc = run_cli("run", "--resume", str(out), "--quiet", "--workers", "1", cwd=tmp_path)
    assert_refused(proc, before, tmp_path, word)


def test_resume_refuses_a_complete_directory_whose_scenario_was_edited(tiny, tmp_path):
    out = _results(tmp_path)
    (out / "scenario.yaml").write_text(TINY.replace("timeout: 1", "timeout: 3"))
    before = snapshot(tmp_path)
    proc = run_cli("run", "--resume", str(out), "--quiet", cwd=tmp_path)
    assert_refused(proc, before, tmp_path, "edited after the run")


def test_finish_never_marks_complete_with_a_run_missing(tiny, tmp_path):
    sc = load_scenario(tiny)
    writer = ResultsWriter.create(tmp_path / "r", sc)
    writer.add(simulate_batch(sc, 0, np.arange(2)))
    with pytest.raises(RuntimeError, match="run 2 is missing"):
        writer.finish()
    writer.add(simulate_batch(sc, 0, np.arange(1, 3)))  # run 1 twice
    with pytest.raises(RuntimeError, match="run 1 is missing or there twice"):
        writer.finish()
    assert read_summary(tmp_path / "r")["complete"] is False


# ------------------------------------------------------------------ ownership


def test_overwrite_keeps_the_files_the_run_did_not_write(tiny, tmp_path):
    out = _results(tmp_path)
    (out / "notes.txt").write_text("mine")
    (out / "figures").mkdir()
    (out / "figures" / "fig.png").write_bytes(b"png")
    proc = run_cli("run", str(tiny), "--out", str(out), "--overwrite", "--quiet",
                   "--set", "seed=3", "--workers", "1", cwd=tmp_path)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert (out / "notes.txt").read_text() == "mine"
    assert (out / "figures" / "fig.png").read_bytes() == b"png"
    assert read_summary(out)["complete"] and read_summary(out)["resolved"]["seed"] == 3
    assert sorted(p.name for p in tmp_path.iterdir()) == ["res", "tiny.yaml"]  # no leftovers


def test_overwrite_takes_away_an_old_runs_errors_log(tiny, tmp_path):
    """errors.log (a run's tracebacks of a broken component) is the run's own: an
    --overwrite does not carry an old one into the new results."""
    out = _results(tmp_path)
    (out / "errors.log").write_text("controller 'x': step() raised\n")
    proc = run_cli("run", str(tiny), "--out", str(out), "--overwrite", "--quiet",
                   "--workers", "1", cwd=tmp_path)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert not (out / "errors.log").exists() and read_summary(out)["complete"]


def test_an_interrupted_overwrite_leaves_a_resumable_partial_with_the_users_files(tiny, tmp_path):
    whole = _results(tmp_path, "whole")
    out = _results(tmp_path)
    (out / "notes.txt").write_text("mine")
    sc = load_scenario(tiny)
    writer = ResultsWriter.create(out, sc, overwrite=True)
    assert writer.dir != out and read_summary(out)["complete"]  # the old results, intact
    writer.add(simulate_batch(sc, 0, np.arange(1)))
    writer.close(keep=True)  # what run_into does on Ctrl-C
    assert not read_summary(out)["complete"] and (out / "notes.txt").read_text() == "mine"
    proc = run_cli("run", "--resume", str(out), "--quiet", "--workers", "1", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert (out / "runs.csv").read_bytes() == (whole / "runs.csv").read_bytes()
    assert (out / "notes.txt").read_text() == "mine"


def _enospc(real):
    def replace(src, dst, *a, **k):
        if str(dst).endswith(".npz"):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(dst))
        return real(src, dst, *a, **k)

    return replace


@pytest.mark.parametrize("overwrite", [False, True])
def test_a_full_disk_names_the_path_and_keeps_earlier_results(
    overwrite, tiny, tmp_path, monkeypatch, capsys
):
    """Fault injection: os.replace fails with ENOSPC once the run writes its first part."""
    from haic_mj import cli

    out = tmp_path / "res"
    if overwrite:
        _results(tmp_path)
        (out / "notes.txt").write_text("mine")
    before = snapshot(tmp_path)
    monkeypatch.setattr(os, "replace", _enospc(os.replace))
    args = ["run", str(tiny), "--out", str(out), "--quiet", "--workers", "1"]
    rc = cli.main([*args, "--overwrite"] if overwrite else args)
    monkeypatch.undo()
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "No space left on device" in err[0], err
    assert "Traceback" not in err[0] and str(tmp_path) in err[0]
    if overwrite:
        assert snapshot(tmp_path) == before, "the old results changed"
        assert "is as it was" in err[0]
    else:
        assert sorted(p.name for p in tmp_path.iterdir()) == ["res", "tiny.yaml"]
    assert not list(tmp_path.glob(".res*")), "a lock or a temporary sibling was left"


def test_a_permission_error_names_the_path(tiny, tmp_path, monkeypatch, capsys):
    from haic_mj import cli, record

    _results(tmp_path)
    before = snapshot(tmp_path)
    real = record.atomic_write

    def denied(path, data):
        if path.name == "summary.json":
            raise PermissionError(errno.EACCES, os.strerror(errno.EACCES), str(path))
        return real(path, data)

    monkeypatch.setattr(record, "atomic_write", denied)
    rc = cli.main(["run", str(tiny), "--out", str(tmp_path / "res"), "--overwrite", "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "Permission denied" in err[0], err
    assert snapshot(tmp_path) == before


def _mount_tmpfs(path: Path) -> bool:
    path.mkdir()
    try:
        done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=200k", "tmpfs", str(path)],
                              capture_output=True)  # fmt: skip
    except OSError:
        return False
    return done.returncode == 0


def test_a_full_tmpfs_is_one_line(tiny, tmp_path):
    disk = tmp_path / "disk"
    if not _mount_tmpfs(disk):
        pytest.skip("cannot mount a tmpfs here (needs root); the fault injection covers it")
    try:
        proc = run_cli("run", str(tiny), "--out", str(disk / "res"), "--quiet", "--workers", "1",
                       "--set", "repeats=400", cwd=tmp_path)  # fmt: skip
        lines = proc.stderr.strip().splitlines()
        assert proc.returncode == 2 and len(lines) == 1, proc.stderr
        assert "No space left on device" in lines[0] and "Traceback" not in proc.stderr
        assert not list(disk.glob(".res*"))  # no lock, no temporary sibling left behind
    finally:
        subprocess.run(["umount", str(disk)], check=False)


@pytest.mark.parametrize("mask", [0o022, 0o027, 0o002])
def test_results_follow_the_umask(mask, tiny, tmp_path):
    old = os.umask(mask)
    try:
        proc = run_cli("run", str(tiny), "--out", str(tmp_path / "res"), "--quiet",
                       "--workers", "1", cwd=tmp_path)  # fmt: skip
    finally:
        os.umask(old)
    assert proc.returncode == 0, proc.stderr
    out = tmp_path / "res"
    assert stat.S_IMODE(out.stat().st_mode) == 0o777 & ~mask
    for f in out.iterdir():
        assert stat.S_IMODE(f.stat().st_mode) == 0o666 & ~mask, f.name


# ------------------------------------------------------------------ concurrent runs


def test_a_second_run_into_the_same_directory_is_refused(tiny, tmp_path):
    out = tmp_path / "res"
    slow = ["--set", "repeats=2000", "--set", "stop.timeout=60", "--set", "record.enabled=false"]
    first = subprocess.Popen(
        [sys.executable, "-m", "haic_mj", "run", str(tiny), "--out", str(out), "--quiet",
         "--workers", "1", *slow],
        cwd=tmp_path, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 60
        while not (tmp_path / ".res.lock").exists() and time.monotonic() < deadline:
            time.sleep(0.02)
        assert (tmp_path / ".res.lock").read_text().strip() == str(first.pid)
        for extra in ([], ["--overwrite"]):
            proc = run_cli("run", str(tiny), "--out", str(out), "--quiet", *extra, cwd=tmp_path)
            lines = proc.stderr.strip().splitlines()
            assert proc.returncode == 2 and len(lines) == 1, proc.stderr
            assert f"another haic-mj run (pid {first.pid})" in lines[0]
    finally:
        _, err = first.communicate(timeout=300)
    assert first.returncode == 0, err
    assert read_summary(out)["complete"] and read_summary(out)["resolved"]["repeats"] == 2000
    assert not (tmp_path / ".res.lock").exists()


def test_a_stale_lock_is_taken_over(tiny, tmp_path):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    (tmp_path / ".res.lock").write_text(f"{dead.pid}\n")
    proc = run_cli("run", str(tiny), "--out", str(tmp_path / "res"), "--quiet", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert read_summary(tmp_path / "res")["complete"]
    assert not (tmp_path / ".res.lock").exists()
