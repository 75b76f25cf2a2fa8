"""The Dask executor on a real ``LocalCluster``: the same bytes as the local pool, a
killed worker's batch run again, a run whose client died finished by ``--resume``, and
one clear line (exit code 2) for each way it cannot start.

Every cluster here has 2 single-threaded worker processes on 127.0.0.1; the workers
import this checkout's ``haic_mj`` through the inherited ``PYTHONPATH``.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from haic_mj.api import run_into
from haic_mj.record import ResultsWriter
from haic_mj.scenario import ScenarioError, load_scenario
from tests.conftest import REPO, alive, reap, run_cli, survivors

distributed = pytest.importorskip("distributed")

# 16 runs of 5 s at dt 0.01 (500 periods, about 0.3 s each on one core): enough batches
# (16 with workers=8, 4 with workers=2) that a worker can be killed while others remain.
SCENARIO = """\
description: a few short unicycle runs
plant: {type: unicycle}
dt: 0.01
controllers:
  - type: polar
starts:
  type: poses
  poses: [[1, 0.5, 0], [-0.5, 1, 1], [0.3, -1, 0], [0.8, 0.8, 2]]
repeats: 4
sensor: {sigma_xy: 0.01, sigma_theta: 0.01}
stop: {rule: duration, timeout: 5}
"""


@pytest.fixture
def scenario_file(tmp_path) -> Path:
    path = tmp_path / "few.yaml"
    path.write_text(SCENARIO)
    return path


@pytest.fixture
def local_csv(scenario_file, tmp_path) -> bytes:
    """runs.csv of the scenario run in this process (the local executor, one worker)."""
    out = tmp_path / "local"
    run_into(ResultsWriter.create(out, load_scenario(scenario_file)))
    return (out / "runs.csv").read_bytes()


def _env() -> dict[str, str]:
    return dict(os.environ, PYTHONPATH=str(REPO))


def _free_port() -> int:
    """A port on 127.0.0.1 that nothing listens on (bound, then released)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_dask_writes_the_bytes_of_a_local_run(scenario_file, local_csv, tmp_path):
    """haic_mj.run(executor="dask") on a new LocalCluster: runs.csv byte for byte, and
    the series of record.npz, as the local run in this process."""
    import haic_mj

    res = haic_mj.run(scenario_file, out=tmp_path / "dask", workers=2, executor="dask")
    assert res.complete
    assert (res.dir / "runs.csv").read_bytes() == local_csv
    local = haic_mj.read(tmp_path / "local")
    for name in ("pose", "u", "ctrl.rho"):
        np.testing.assert_array_equal(res.series(0, name), local.series(0, name))


def test_a_killed_worker_is_retried(scenario_file, local_csv, tmp_path):
    """SIGKILL of a busy worker once the first batch is in: its batch runs again on
    the other worker (or the one its nanny restarts); runs.csv is still the local one's."""
    from haic_mj.runner.dask_executor import DaskExecutor

    killed: list[tuple[int, int]] = []  # (pid, tasks it held)
    with DaskExecutor.open(workers=2) as ex:
        client = ex.client
        writer = ResultsWriter.create(tmp_path / "dask", load_scenario(scenario_file))
        add = writer.add

        def add_then_kill(part):
            add(part)
            if killed:
                return
            busy = {w: ks for w, ks in client.processing().items() if ks}
            assert busy, "no worker holds a batch: nothing left to kill"
            addr, keys = next(iter(busy.items()))
            pid = client.run(os.getpid, workers=[addr])[addr]
            os.kill(pid, signal.SIGKILL)
            killed.append((pid, len(keys)))

        writer.add = add_then_kill  # type: ignore[method-assign]
        ex.workers = 8  # 16 one-run batches: most are still to run at the kill
        run_into(writer, executor=ex)
        pids_after = set(client.run(os.getpid).values())
        # The executor stays open for another round (as a search over rounds uses it).
        again: list = []
        ex.map(writer.scenario, [(0, np.arange(3))], None, again.append)
    first = [r for r in writer.results().rows if r["run"] < 3]
    assert len(again[0].rows) == len(first) == 3
    for row, whole in zip(again[0].rows, first, strict=True):  # json: NaN equals NaN
        assert json.dumps(row) == json.dumps({k: whole[k] for k in row})
    assert killed and killed[0][1] >= 1
    assert not alive(killed[0][0]) and killed[0][0] not in pids_after
    assert (tmp_path / "dask" / "runs.csv").read_bytes() == local_csv


def test_a_batch_whose_worker_dies_too_often_is_one_line_exit_1(
    scenario_file, local_csv, tmp_path, monkeypatch, capsys
):
    """distributed.scheduler.allowed-failures = 0 and a busy worker SIGKILLed once the
    first batch is in: Dask gives up on its batch (KilledWorker). The command says which
    batch and why in one line, exits 1 (a runtime failure), keeps the finished batches,
    and --resume finishes the directory to the local run's bytes."""
    import dask

    from haic_mj import cli, record
    from haic_mj.runner.dask_executor import DaskExecutor

    opened: list[DaskExecutor] = []  # the command's executor, to find its workers
    real_open = DaskExecutor.open.__func__  # type: ignore[attr-defined]

    def open_and_keep(cls, *args, **kwargs):
        opened.append(real_open(cls, *args, **kwargs))
        return opened[-1]

    killed: list[int] = []
    real_add = record.ResultsWriter.add

    def add_then_kill(self, part):
        real_add(self, part)
        if killed:
            return
        client = opened[0].client
        busy = [w for w, keys in client.processing().items() if keys]
        assert busy, "no worker holds a batch: nothing left to kill"
        pid = client.run(os.getpid, workers=busy[:1])[busy[0]]
        os.kill(pid, signal.SIGKILL)
        killed.append(pid)

    monkeypatch.setattr(DaskExecutor, "open", classmethod(open_and_keep))
    monkeypatch.setattr(record.ResultsWriter, "add", add_then_kill)
    out = tmp_path / "dask"
    argv = ["run", str(scenario_file), "--out", str(out), "--executor", "dask", "--workers", "2",
            "--quiet"]  # fmt: skip
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
        rc = cli.main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 1 and len(err) == 1, err
    assert err[0].startswith("haic-mj: error: the batch of variant 'polar', runs "), err[0]
    assert "its Dask worker died 1 time(s)" in err[0] and "allowed-failures = 0" in err[0]
    assert f"kept in {out}; continue with: haic-mj run --resume {out}" in err[0]
    summary = json.loads((out / "summary.json").read_text())
    assert not summary["complete"] and 0 < summary["runs_done"] < summary["runs_expected"]
    assert killed and not alive(killed[0])

    rc = cli.main(["run", "--resume", str(out), "--executor", "dask", "--workers", "2", "--quiet"])
    assert rc == 0, capsys.readouterr().err
    assert (out / "runs.csv").read_bytes() == local_csv


def _runs_done(out: Path) -> int:
    try:
        return json.loads((out / "summary.json").read_text())["runs_done"]
    except (FileNotFoundError, json.JSONDecodeError, KeyError):
        return 0


def _descendants(pid: int) -> list[int]:
    import psutil

    try:
        return [p.pid for p in psutil.Process(pid).children(recursive=True)]
    except psutil.NoSuchProcess:
        return []


@pytest.mark.slow  # about 19 s here on 2 shared cores: three processes, two clusters
def test_resume_after_the_client_dies(scenario_file, local_csv, tmp_path):
    """SIGKILL of ``haic-mj run --executor dask`` once a batch is on disk: its cluster's
    workers go with it, and ``--resume`` on another (running) cluster, given by
    ``--scheduler``, finishes the directory to the local run's bytes."""
    cut = tmp_path / "cut"
    cmd = [sys.executable, "-m", "haic_mj", "run", str(scenario_file), "--out", str(cut),
           "--executor", "dask", "--workers", "2", "--quiet"]  # fmt: skip
    proc = subprocess.Popen(cmd, env=_env(), cwd=tmp_path, stderr=subprocess.PIPE, text=True)
    workers: list[int] = []
    try:
        deadline = time.monotonic() + 120
        while _runs_done(cut) < 1 and time.monotonic() < deadline:
            assert proc.poll() is None, proc.communicate()
            workers = _descendants(proc.pid) or workers
            time.sleep(0.05)
        os.kill(proc.pid, signal.SIGKILL)
        proc.communicate(timeout=30)
        summary = json.loads((cut / "summary.json").read_text())
        assert not summary["complete"] and 0 < summary["runs_done"] < summary["runs_expected"]
        assert workers and not survivors(workers, 20), "orphaned Dask workers"
    finally:
        if proc.poll() is None:
            proc.kill()
        reap(workers)

    # --rerun save: the recording is made from the results, so it works with dask too.
    resume = ["run", "--resume", str(cut), "--executor", "dask", "--quiet", "--rerun", "save",
              "--scheduler"]  # fmt: skip
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, host="127.0.0.1",
                                  dashboard_address=None) as cluster:  # fmt: skip
        done = run_cli(*resume, cluster.scheduler_address, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert (cut / "runs.csv").read_bytes() == local_csv
    assert json.loads((cut / "summary.json").read_text())["complete"]
    assert (cut / "recording.rrd").read_bytes()[:3] == b"RRF"


def test_ctrl_c_prints_one_line_and_stops_the_cluster(scenario_file, tmp_path):
    """SIGINT to the process group, as a terminal's Ctrl-C: exit 130, the one line of the
    local executor, no Dask log or traceback, and the cluster's workers gone."""
    # 4 batches of 4 runs of 10 min: each batch takes far longer than the test waits.
    out = tmp_path / "o"
    cmd = [sys.executable, "-m", "haic_mj", "run", str(scenario_file), "--out", str(out), "--quiet",
           "--executor", "dask", "--workers", "2", "--set", "stop.timeout=600"]  # fmt: skip
    proc = subprocess.Popen(cmd, env=_env(), cwd=tmp_path, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)  # fmt: skip
    workers: list[int] = []
    try:
        # The results directory is made once the cluster has started (Ctrl-C is ignored
        # while it starts, so that its workers start ignoring it).
        deadline = time.monotonic() + 60
        while not (out / "summary.json").exists() and time.monotonic() < deadline:
            assert proc.poll() is None, proc.communicate()
            time.sleep(0.1)
        workers = _descendants(proc.pid)
        assert len(workers) >= 2, workers
        time.sleep(1.0)  # the workers import haic_mj and start their batches
        os.killpg(proc.pid, signal.SIGINT)
        t0 = time.monotonic()
        _, err = proc.communicate(timeout=120)
        assert time.monotonic() - t0 < 20, f"Ctrl-C waited for the running batches: {err}"
        lines = err.strip().splitlines()
        assert proc.returncode == 130 and len(lines) == 1, err
        assert "interrupted" in lines[0] and "haic-mj run --resume" in lines[0]
        assert not survivors(workers, 10), "Dask workers outlived the run"
    finally:
        if proc.poll() is None:
            proc.kill()
        reap(workers)


def _one_line(proc: subprocess.CompletedProcess, *words: str) -> str:
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr
    assert "Traceback" not in proc.stderr and lines[0].startswith("haic-mj: error: ")
    for w in words:
        assert w in lines[0], lines[0]
    return lines[0]


def test_an_unreachable_scheduler_is_one_line_and_writes_nothing(scenario_file, tmp_path):
    address = f"tcp://127.0.0.1:{_free_port()}"
    t0 = time.monotonic()
    proc = run_cli("run", str(scenario_file), "--out", str(tmp_path / "res"),
                   "--executor", "dask", "--scheduler", address, cwd=tmp_path)  # fmt: skip
    _one_line(proc, address, "cannot reach a Dask scheduler")
    assert time.monotonic() - t0 < 30
    assert not (tmp_path / "res").exists()


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--executor", "dask", "--scheduler", "nohost"], ["--scheduler", "tcp://HOST:PORT"]),
        (["--executor", "dask", "--scheduler", "tcp://h:70000"], ["a port 1-65535"]),
        (["--scheduler", "tcp://127.0.0.1:8786"], ["--scheduler: needs --executor dask"]),
        (["--executor", "dask", "--rerun", "spawn"], ["--rerun spawn", "--executor local"]),
        (["--executor", "ray"], ["--executor", "invalid choice"]),
    ],
)
def test_bad_executor_flags_are_one_line(args, words, scenario_file, tmp_path, capsys):
    from haic_mj import cli

    out = tmp_path / "res"
    try:
        rc = cli.main(["run", str(scenario_file), "--out", str(out), "--quiet", *args])
    except SystemExit as stop:  # argparse's usage error
        rc = stop.code
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "Traceback" not in err[0], err
    for w in words:
        assert w in err[0], err[0]
    assert not out.exists()


def test_without_dask_installed_it_says_how_to_install(scenario_file, tmp_path, monkeypatch):
    """``import distributed`` failing (None in sys.modules makes it raise ImportError)."""
    import haic_mj

    monkeypatch.setitem(sys.modules, "distributed", None)
    with pytest.raises(ScenarioError, match=r"pip install 'haic-mj\[dask\]'") as err:
        haic_mj.run(scenario_file, out=tmp_path / "res", executor="dask")
    assert len(str(err.value).splitlines()) == 1
    assert not (tmp_path / "res").exists()


def test_a_listener_that_is_no_scheduler_times_out_in_one_line(
    scenario_file, tmp_path, monkeypatch
):
    """A port that accepts connections but never speaks Dask: refused after the timeout."""
    import haic_mj
    from haic_mj.runner import dask_executor

    monkeypatch.setattr(dask_executor, "CONNECT_TIMEOUT_S", 1.0)
    with socket.socket() as server:
        server.bind(("127.0.0.1", 0))
        server.listen()
        address = f"tcp://127.0.0.1:{server.getsockname()[1]}"
        with pytest.raises(ScenarioError, match="no Dask scheduler answered") as err:
            haic_mj.run(scenario_file, out=tmp_path / "res", executor="dask", scheduler=address)
    assert address in str(err.value) and not (tmp_path / "res").exists()
