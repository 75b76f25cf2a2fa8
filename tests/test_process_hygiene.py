"""Pool workers die with their parent, and Ctrl-C prints one line and exits 130.

``haic-mj run --workers 2`` on a scenario that takes several seconds: SIGKILL of the main
process leaves no worker alive (they are found through ``/proc``, while the main process
still lives); SIGINT to the whole process group, as a terminal sends it, ends the run
with exit code 130 and a single line on stderr, no worker traceback.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.conftest import REPO, reap, survivors

pytestmark = pytest.mark.skipif(
    not Path("/proc/self/task").is_dir(), reason="finds the workers through Linux's /proc"
)

# Two variants (AIC and HAIC), 10 000 periods each: two batches, a few seconds each.
LONG = ["run", "aic_limit", "--set", "stop.timeout=1000", "--quiet"]


def _children(pid: int) -> list[int]:
    kids = []
    for task in Path(f"/proc/{pid}/task").glob("*"):
        try:
            kids += [int(c) for c in (task / "children").read_text().split()]
        except OSError:
            pass
    return kids


def _workers(pid: int) -> list[int]:
    out = []
    for kid in _children(pid):
        try:
            cmd = Path(f"/proc/{kid}/cmdline").read_bytes()
        except OSError:
            continue
        if b"spawn_main" in cmd:
            out.append(kid)
    return out


def _start(tmp_path: Path, workers: int = 2) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(REPO))
    cmd = [sys.executable, "-m", "haic_mj", *LONG, "--workers", str(workers)]
    return subprocess.Popen(
        [*cmd, "--out", str(tmp_path / "out")],
        cwd=tmp_path,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # its own process group, as a terminal's job
    )


def _wait_workers(proc: subprocess.Popen, n: int) -> list[int]:
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        found = _workers(proc.pid)
        if len(found) >= n:
            time.sleep(1.0)  # let them start their batches
            return found
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.1)
    raise AssertionError("the pool workers never appeared")


def test_killing_the_main_process_leaves_no_worker(tmp_path):
    proc = _start(tmp_path)
    workers: list[int] = []
    try:
        workers = _wait_workers(proc, 2)
        os.kill(proc.pid, signal.SIGKILL)
        proc.communicate(timeout=30)
        assert not survivors(workers, 5.0), "orphaned pool workers"
    finally:
        if proc.poll() is None:
            proc.kill()
        reap(workers)


@pytest.mark.parametrize("workers", [2, 1])
def test_ctrl_c_prints_one_line_and_exits_130(tmp_path, workers):
    proc = _start(tmp_path, workers)
    pool: list[int] = []
    try:
        if workers > 1:
            pool = _wait_workers(proc, 2)
        else:
            time.sleep(3.0)  # imported and simulating
        os.killpg(proc.pid, signal.SIGINT)
        t0 = time.monotonic()
        _, err = proc.communicate(timeout=30)
        assert time.monotonic() - t0 < 10, "Ctrl-C waited for the running batches"
        assert proc.returncode == 130, err
        lines = err.strip().splitlines()
        assert len(lines) == 1 and "interrupted" in lines[0], err
        assert "Traceback" not in err and "KeyboardInterrupt" not in err
        assert "haic-mj run --resume" in lines[0]
        assert not survivors(pool, 5.0)
    finally:
        if proc.poll() is None:
            proc.kill()
        reap(pool)


def test_worker_exits_when_its_parent_is_gone():
    """The initializer's watchdog: a worker whose recorded parent is not its parent exits."""
    code = (
        "import os, sys, time\n"
        "from haic_mj.runner import executors\n"
        "executors._die_with_parent(os.getppid() + 10**6)\n"  # not its parent: exit at once
        "time.sleep(30)\n"
    )
    env = dict(os.environ, PYTHONPATH=str(REPO))
    t0 = time.monotonic()
    proc = subprocess.run([sys.executable, "-c", code], env=env, timeout=60)
    assert proc.returncode == 1 and time.monotonic() - t0 < 20


@pytest.mark.slow  # 17-29 s: CI reached 916 s of its 900 (session 8)
def test_a_killed_pool_worker_is_one_line_exit_1_and_resumable(tmp_path):
    """A pool process killed mid-run (the out-of-memory killer, a stray ``kill -9``)
    breaks the pool: one line naming a lost batch, exit code 1, no traceback; what
    finished stays and ``--resume`` completes the run to the uninterrupted bytes."""
    proc = _start(tmp_path)
    pool: list[int] = []
    try:
        pool = _wait_workers(proc, 2)
        os.kill(pool[0], signal.SIGKILL)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
        reap(pool)
    lines = err.strip().splitlines()
    assert proc.returncode == 1, err
    assert len(lines) == 1 and "Traceback" not in err, err
    assert "worker process of the local pool died" in lines[0]
    assert "the batch of variant" in lines[0] and "haic-mj run --resume" in lines[0]
    env = dict(os.environ, PYTHONPATH=str(REPO))
    out = tmp_path / "out"
    resumed = subprocess.run([sys.executable, "-m", "haic_mj", "run", "--resume", str(out),
                              "--quiet", "--workers", "2"], cwd=tmp_path, env=env,
                             capture_output=True, text=True, timeout=120)  # fmt: skip
    assert resumed.returncode == 0, resumed.stderr
    whole = subprocess.run([sys.executable, "-m", "haic_mj", *LONG, "--workers", "2", "--out",
                            str(tmp_path / "whole")], cwd=tmp_path, env=env,
                           capture_output=True, text=True, timeout=120)  # fmt: skip
    assert whole.returncode == 0, whole.stderr
    assert (out / "runs.csv").read_bytes() == (tmp_path / "whole" / "runs.csv").read_bytes()
