"""The results directory contract, determinism, and the CLI commands."""

from __future__ import annotations

import json

import numpy as np
import pytest

from haic_mj import SCENARIO_DIR
from haic_mj.metrics import run_columns
from haic_mj.record import read_runs
from tests.conftest import run_cli

QUICK_NOISE = ["--set", "repeats=3", "--set", "stop.timeout=30"]


# 22 s: CI reached 845 s of 900 (session 9); test_mujoco_lockstep keeps workers 1/2/Dask in CI
@pytest.mark.slow
def test_runs_csv_is_byte_identical_for_any_worker_count(tmp_path):
    outs = []
    for i, workers in enumerate(("1", "2", "2")):
        out = tmp_path / f"r{i}"
        proc = run_cli("run", "thesis_noise", *QUICK_NOISE, "--out", str(out),
                       "--workers", workers, "--quiet")  # fmt: skip
        assert proc.returncode == 0, proc.stderr
        outs.append(out)
    texts = [(o / "runs.csv").read_bytes() for o in outs]
    assert texts[0] == texts[1] == texts[2]
    a, b = np.load(outs[0] / "record.npz"), np.load(outs[1] / "record.npz")
    assert sorted(a.files) == sorted(b.files)
    for key in a.files:
        nan_ok = a[key].dtype.kind == "f"
        assert np.array_equal(a[key], b[key], equal_nan=nan_ok), key


def test_results_directory_contract(tmp_path):
    out = tmp_path / "res"
    proc = run_cli("run", "thesis_noise", *QUICK_NOISE, "--out", str(out), "--workers", "1")
    assert proc.returncode == 0, proc.stderr
    assert "haic eps=0.001 sigma_n=1e-05" in proc.stdout  # the table
    assert sorted(p.name for p in out.iterdir()) == [
        "events.csv", "record.npz", "runs.csv", "scenario.yaml", "summary.json", "timing.csv",
    ]  # fmt: skip
    header = (out / "runs.csv").read_text().splitlines()[0].split(",")
    assert tuple(header) == run_columns()
    rows = read_runs(out)
    assert len(rows) == 6 * 3
    assert {r["variant"] for r in rows} == {
        f"haic eps={e} sigma_n={s}" for e in ("0.001", "0.01") for s in ("1e-05", "0.0001", "0.001")
    }
    summary = json.loads((out / "summary.json").read_text())
    v = summary["variants"]["haic eps=0.01 sigma_n=1e-05"]
    for key in ("runs", "converged", "t_conv_median", "t_conv_max", "J_median", "c_N_median",
                "abs_y_N_median"):  # fmt: skip
        assert key in v
    assert summary["resolved"]["repeats"] == 3  # the scenario as resolved, overrides included
    rec = np.load(out / "record.npz")
    name = "haic eps=0.01 sigma_n=1e-05"
    assert rec[f"{name}/pose"].shape == (3, 300, 3)
    assert rec[f"{name}/ctrl.mu"].shape == (3, 300, 3)
    # record.npz and runs.csv agree: J is the sum of c[k] for k = 0..N (4-3).
    c = rec[f"{name}/c"]
    for run in range(3):
        row = next(r for r in rows if r["variant"] == name and r["run"] == run)
        n = round(row["t_conv"] / 0.1) if row["converged"] else c.shape[1] - 1
        assert np.sum(c[run, : n + 1]) == np.float64(row["J"]) or (
            abs(np.sum(c[run, : n + 1]) - row["J"]) < 1e-9 * row["J"]
        )
    timing = (out / "timing.csv").read_text().splitlines()
    assert timing[0] == "variant,step_us_median,step_us_p95,step_us_max,steps"
    assert len(timing) == 7


def test_rerun_replaces_results_atomically(tmp_path):
    out = tmp_path / "res"
    for _ in range(2):
        proc = run_cli("run", "aic_limit", "--out", str(out), "--quiet", "--workers", "1",
                       "--overwrite")  # fmt: skip
        assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["res"]  # no leftovers (nor the lock)


def test_list_shows_every_shipped_scenario():
    proc = run_cli("list")
    assert proc.returncode == 0
    names = [line.split()[0] for line in proc.stdout.strip().splitlines()]
    assert names == sorted(p.stem for p in SCENARIO_DIR.glob("*.yaml"))
    assert "thesis_sweep" in names


def test_report_writes_the_figures(tmp_path):
    out = tmp_path / "sweep"
    proc = run_cli("run", "thesis_sweep", "--set", "starts.every=30", "--out", str(out),
                   "--quiet", "--report")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    proc = run_cli("report", str(out))
    assert proc.returncode == 0, proc.stderr
    assert "haic eps=0.001" in proc.stdout and "61/61" in proc.stdout
    for name in ("fig4-2_J_tconv.png", "fig4-3_cN.png", "fig4-4_J_split.png"):
        png = out / "figures" / name
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.slow  # 14 s: CI reached 845 s of its 900 (session 9)
def test_noise_report_draws_figures_4_14_to_4_17(tmp_path):
    out = tmp_path / "noise"
    proc = run_cli("run", "thesis_noise", *QUICK_NOISE, "--out", str(out), "--quiet", "--report")
    assert proc.returncode == 0, proc.stderr
    assert len(list((out / "figures").glob("noise_*.png"))) == 6


@pytest.mark.slow  # 17-29 s: CI reached 916 s of its 900 (session 8)
def test_killed_run_resumes_to_the_same_runs_csv(tmp_path):
    """Kill `haic-mj run` once some runs are on disk; --resume completes it identically."""
    import signal
    import subprocess
    import sys
    import time

    args = ["thesis_arena", "--set", "laps=1", "--workers", "1", "--quiet"]
    full = tmp_path / "full"
    assert run_cli("run", *args, "--out", str(full)).returncode == 0

    cut = tmp_path / "cut"
    proc = subprocess.Popen([sys.executable, "-m", "haic_mj.cli", "run", *args, "--out", str(cut)])
    deadline = time.monotonic() + 120

    def runs_done() -> int:
        try:  # summary.json is replaced atomically, but may not exist yet
            return json.loads((cut / "summary.json").read_text())["runs_done"]
        except (FileNotFoundError, json.JSONDecodeError):
            return 0

    while runs_done() < 1 and time.monotonic() < deadline:
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    summary = json.loads((cut / "summary.json").read_text())
    assert not summary["complete"] and 0 < summary["runs_done"] < summary["runs_expected"]
    partial = read_runs(cut)  # what is on disk after the kill is valid and whole
    assert 0 < len(partial) < 25 and len(partial) % 5 == 0

    # Resumed with 2 workers: the finished directory must not depend on that either.
    proc = run_cli("run", "--resume", str(cut), "--workers", "2", "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert (cut / "runs.csv").read_bytes() == (full / "runs.csv").read_bytes()
    assert json.loads((cut / "summary.json").read_text())["complete"]
    assert not (cut / "parts").exists()
    proc = run_cli("run", "--resume", str(cut), "--quiet")
    assert proc.returncode == 0 and "nothing to resume" in proc.stderr


def test_resume_with_interleaved_batches_keeps_record_rows_in_run_order(tmp_path):
    """Only runs 5-9 finished; the resumed batch is 0-4 + 10-18: rows must still be 0..18."""
    from haic_mj.api import run, run_into
    from haic_mj.record import ResultsWriter
    from haic_mj.runner.loop import simulate_batch
    from haic_mj.scenario import load_scenario

    sc = load_scenario(SCENARIO_DIR / "thesis_noise.yaml",
                       ["repeats=19", "stop.timeout=5", "grid.sensor.sigma_n=[1.0e-4]",
                        "controllers.0.grid.eps=[0.01]"])  # fmt: skip
    whole = tmp_path / "whole"
    run_into(ResultsWriter.create(whole, sc))
    cut = tmp_path / "cut"
    writer = ResultsWriter.create(cut, sc)
    writer.add(simulate_batch(sc, 0, np.arange(5, 10)))
    run(out=cut, resume=True, workers=1)
    a, b = np.load(whole / "record.npz"), np.load(cut / "record.npz")
    name = sc.variants[0].name
    assert b[f"{name}/run"].tolist() == list(range(19))
    assert np.array_equal(a[f"{name}/pose"], b[f"{name}/pose"], equal_nan=True)
    assert (whole / "runs.csv").read_bytes() == (cut / "runs.csv").read_bytes()
