"""The baselines inside shipped scenarios: MPC on the thesis sweep, and compare.yaml."""

from __future__ import annotations

import numpy as np
import pytest

from haic_mj import SCENARIO_DIR
from haic_mj.runner.executors import run_scenario
from haic_mj.scenario import load_scenario
from tests.conftest import run_cli


def test_compare_scenario_resolves_every_controller():
    sc = load_scenario(SCENARIO_DIR / "compare.yaml")
    assert [v.name for v in sc.variants] == [
        "aic", "haic eps=0.001", "haic eps=0.01", "mpc", "polar", "mpc_deployable",
    ]  # fmt: skip
    assert len(sc.start_poses()) == 37


def test_string_parameters_reach_the_controller():
    sc = load_scenario(SCENARIO_DIR / "compare.yaml", ["controllers.2.params={cost: quadratic}"])
    assert sc.variants[3].params.cost == "quadratic"


@pytest.mark.slow
def test_sweep_mpc_converges_everywhere_and_beats_haic_on_J():
    """Figure 4-2: MPC converges from every start it runs, with lower J than HAIC (ε = 1e-3)
    on at least 90 % of the shared starts (measured: 181/181)."""
    res = run_scenario(load_scenario(SCENARIO_DIR / "thesis_sweep.yaml"), workers=2)
    mpc = {r["run"]: r for r in res.rows if r["variant"] == "mpc"}
    haic = {r["run"]: r for r in res.rows if r["variant"] == "haic eps=0.001"}
    assert len(mpc) == 181 and all(r["converged"] for r in mpc.values())
    lower = np.mean([mpc[r]["J"] < haic[r]["J"] for r in mpc])
    assert lower >= 0.9
    assert np.median([mpc[r]["t_conv"] for r in mpc]) < np.median([haic[r]["t_conv"] for r in mpc])


@pytest.mark.slow
def test_compare_runs_csv_identical_for_1_and_2_workers(tmp_path):
    texts = []
    for w in ("1", "2"):
        out = tmp_path / f"w{w}"
        proc = run_cli("run", "compare", "--workers", w, "--quiet", "--out", str(out))
        assert proc.returncode == 0, proc.stderr
        texts.append((out / "runs.csv").read_bytes())
    assert texts[0] == texts[1]


def test_failed_solves_are_counted_in_runs_csv_and_the_run_goes_on():
    sc = load_scenario(
        SCENARIO_DIR / "compare.yaml",
        ["controllers=[{type: mpc, params: {max_iter: 1}}, {type: haic}]", "stop.timeout=2",
         "starts.every=18"],
    )  # fmt: skip
    res = run_scenario(sc)
    mpc = [r for r in res.rows if r["variant"] == "mpc"]
    assert mpc and all(r["solver_failures"] > 0 and r["steps"] == 20 for r in mpc)
    assert all(r["status"] == "ok" for r in mpc)
    assert all(r["solver_failures"] is None for r in res.rows if r["variant"] == "haic")
