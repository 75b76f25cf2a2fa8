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
    assert text.count("\n") == 4 and "| haic | 2 ms implicitfast" in text
