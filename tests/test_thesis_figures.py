"""The thesis' chapter-5 figures (haic_mj/report/thesis_figures.py) from a real recorded
arena: every figure in its place, the thesis' counts beside the model's."""

from __future__ import annotations

from haic_mj.reader import read_runs
from haic_mj.report.thesis_figures import THESIS_COUNTS, count_label
from tests.conftest import run_cli

#: The thesis' arena (5-1) on the unicycle, one lap, both ε; 40 s per goal so that some
#: attempts fail and the failure figures (5-8, 5-11) are drawn too.
ARENA = """
description: the thesis arena, one quick lap
plant: {type: unicycle}
controllers:
  - type: haic
    grid: {eps: [0.05, 0.005]}
starts: {type: poses, poses: [[0, 0, 0]]}
goals: [[-0.5, -0.5, pi], [0.5, 0.5, 0], [0.5, -0.5, pi/2], [-0.5, 0.5, -pi/2], [0, 0, 0]]
stop: {rule: tolerance, x_tol: 0.01, theta_tol: 0.05, v_tol: 0.005, omega_tol: 0.02,
       hold: 1.0, timeout: 40}
report: {figures: [thesis]}
"""


def test_the_thesis_figures_are_drawn_with_both_counts(tmp_path):
    path, out = tmp_path / "arena.yaml", tmp_path / "out"
    path.write_text(ARENA)
    proc = run_cli("run", str(path), "--out", str(out), "--workers", "1", "--report")
    assert proc.returncode == 0, proc.stderr
    rows = read_runs(out)
    drawn = sorted(p.name for p in (out / "figures").glob("fig5-*.png"))
    expected = []
    for eps in (0.05, 0.005):
        name = f"haic eps={eps}"
        mine = [r for r in rows if r["variant"] == name]
        reached = sum(bool(r["reached"]) for r in mine)
        tag = name.replace(" ", "_")
        expected += [f"fig{'5-5' if eps == 0.05 else '5-7'}_{tag}.png", f"fig5-9_{tag}.png",
                     f"fig5-10_{tag}.png"]  # fmt: skip
        if 0 < reached < len(mine):
            expected.append(f"fig5-8_{tag}.png")
        if not next(r for r in mine if r["goal"] == 4)["reached"]:
            expected.append(f"fig5-11_{tag}.png")
    assert drawn == sorted(expected)
    assert any(n.startswith("fig5-8") for n in drawn) and any("5-11" in n for n in drawn)
    for p in (out / "figures").glob("fig5-*.png"):
        assert p.stat().st_size > 10_000, p.name


def test_a_count_label_puts_the_thesis_count_beside_the_models():
    rows = [{"goal": 3, "reached": r < 2} for r in range(3)] + [{"goal": 1, "reached": True}]
    assert count_label(rows, 0.005, 3) == "model 2/3, thesis 1/10"
    assert count_label(rows, 0.05, 3) == "model 2/3, thesis 10/10"
    assert count_label(rows, 0.01, 1) == "model 1/1, thesis –"
    assert THESIS_COUNTS[0.005] == {1: 10, 2: 10, 3: 1, 4: 5, 5: 10}


def test_figure_5_11_shows_a_traj4_failure_after_a_failed_traj3_where_there_is_one():
    import numpy as np

    from haic_mj.report.calibration import Attempt
    from haic_mj.report.thesis_figures import failed_traj4

    t = np.arange(3.0)
    atts = [Attempt(run, 4, reached, t, {}, lap)
            for run, lap, reached in ((0, 1, False), (0, 2, True), (0, 3, False))]  # fmt: skip
    rows = [{"goal": 3, "run": 0, "lap": lap, "reached": lap != 3} for lap in (1, 2, 3)]
    assert failed_traj4(rows, atts) is atts[2]  # lap 3: traj-3 failed before it
    rows[2]["reached"] = True
    assert failed_traj4(rows, atts) is atts[0]  # no such lap: the first failure
    assert failed_traj4(rows, [atts[1]]) is None
