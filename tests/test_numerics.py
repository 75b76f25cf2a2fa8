"""The numerics study's table (haic_mj/report/numerics.py) on a real, tiny grid."""

from __future__ import annotations

from haic_mj.record import read_runs, read_summary
from haic_mj.report.figures import figures
from haic_mj.report.numerics import REFERENCE, verdicts
from tests.conftest import run_cli

GRID = """
description: "numerics cut: three timesteps, two seeds, one goal"
plant: {type: mujoco}
dt: 0.1
controllers: [{type: haic, params: {eps: 0.05}}]
starts: {type: poses, poses: [[0.5, 0.3, 0.5]]}
goals: [[0, 0, 0]]
grid:
  plant.timestep: [0.001, 0.002, 0.004]
repeats: 2
sensor: {sigma_xy: 2.5e-7, sigma_theta: 9.0e-6}
stop: {rule: duration, timeout: 6}
report: {figures: [numerics]}
"""


def test_each_setting_is_judged_against_the_reference(tmp_path, write_scenario):
    """Settings are read from the resolved plant parameters, attempts paired by run, and
    the margins come from today's 2 ms shift (or the declared floors)."""
    out = tmp_path / "num"
    proc = run_cli("run", str(write_scenario(GRID)), "--out", str(out), "--quiet")
    assert proc.returncode == 0, proc.stderr
    found = verdicts(read_runs(out), read_summary(out), out)
    assert [v.setting.split(" ms")[0] for v in found] == ["2", "4"]  # 1 ms is the reference
    assert REFERENCE["timestep"] == 0.001
    for v in found:
        assert v.n == 2 and v.cell == "haic"
        assert v.margins["y_N"] >= 1e-3 and v.margins["t_reached"] >= 0.1
        assert v.shifts["y_N"] is not None and v.intervals["y_N"] is not None
    today = found[0]
    assert today.margins["y_N"] == max(1e-3, 2 * abs(today.shifts["y_N"]))
    (table,) = [p for p in figures(out) if p.name == "numerics.md"]
    text = table.read_text()
    summary, table = text.split("\n\n")
    assert table.count("\n") == 4 and "| haic | 2 ms implicitfast" in table
    assert summary.count("\n") == 3  # a header, its rule and one row per setting
    for v, line in zip(found, summary.splitlines()[2:], strict=True):
        broken = ", ".join(f"{b} 1" for b in v.breaks) or "—"
        assert line == (f"| {v.setting} | {int(v.equivalent)} of 1 cells | "
                        f"{v.reached}/2 ({v.reached_ref}) | {broken} |")  # fmt: skip
        assert v.equivalent == (not v.breaks)


def test_the_suite_part_runs_the_suites_medium_and_hard_cells_as_the_suite_does():
    """numerics_suite.yaml extends robustness.yaml and picks its cells: every cell but the
    mild ones, with the suite's own disturbances, tasks, sensor and stop rule, so a
    change to the suite reaches the study."""
    from haic_mj.scenario import load_scenario
    from tests.conftest import REPO

    suite = load_scenario(REPO / "scenarios" / "robustness.yaml")
    study = load_scenario(REPO / "scenarios" / "numerics_suite.yaml")
    cells = lambda sc: {(v.disturbance, v.level): v.disturbances for v in sc.variants}  # noqa: E731
    wanted = {cell: d for cell, d in cells(suite).items() if cell[1] != "mild"}
    assert cells(study) == wanted and len(wanted) == 25
    for key in ("dt", "starts", "repeats", "seed", "goals", "sensor", "stop"):
        assert getattr(study.model, key) == getattr(suite.model, key), key
    assert (study.start_poses() == suite.start_poses()).all()
    assert [c.params for c in study.model.controllers] == [
        next(c.params for c in suite.model.controllers if c.label == "haic alg2"),
        next(c.params for c in suite.model.controllers if c.type == "robust_haic"),
    ]
