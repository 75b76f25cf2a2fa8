"""Bad input gets one line naming file, line, key and what is allowed; exit code 2;
no traceback; no results directory."""

from __future__ import annotations

import pytest

from tests.conftest import run_cli

OK = """description: x
controllers:
  - type: haic
    params: {eps: 0.001}
starts: {type: poses, poses: [[0, 1, 0]]}
"""

CASES = {
    "malformed": ("description: x\ncontrollers: [\n  - type: haic\n", ":3:", "malformed YAML"),
    "empty": ("", "empty scenario file", "description"),
    "not_a_mapping": ("- a\n- b\n", ":1:", "must be a mapping"),
    "unknown_key": (OK + "colour: red\n", ":6: colour: unknown key", "allowed: name"),
    "wrong_type": (OK + "laps: many\n", ":6: laps:", "valid integer"),
    "negative_eps": (OK.replace("0.001", "-0.001"), ":4: controllers[0].params.eps:", "> 0"),
    "negative_eps_grid": (
        OK.replace("params: {eps: 0.001}", "grid: {eps: [0.001, -1]}"),
        ":4: controllers[0].grid.eps:",
        "> 0",
    ),
    "dict_for_number": (OK + "dt: {a: 1}\n", ":6: dt:", "valid number"),
    "dict_for_param": (OK.replace("0.001", "{a: 1}"), ":4: controllers[0].params.eps:", "number"),
    "unknown_controller": (OK.replace("type: haic", "type: lqr"), ":3:", "allowed: aic, haic"),
    "unknown_param": (OK.replace("eps:", "epsilon:"), ":4:", ", eps, "),
    "short_pose": (OK.replace("[[0, 1, 0]]", "[[0, 1]]"), ":5: starts.poses[0]", "3 numbers"),
    "bad_expression": (OK.replace("[[0, 1, 0]]", '[["sqrt(", 1, 0]]'), ":5:", "expression"),
    "unknown_starts": (OK.replace("type: poses", "type: circle"), ":5: starts:", "'arc'"),
    "disturbance_unknown_key": (
        OK + "disturbances:\n  - {type: kidnap, offest: [1, 0, 0]}\n",
        ":7: disturbances[0].offest: unknown key",
        "allowed: type, at, offset, spread",
    ),
    "suite_location": (
        OK + "suite:\n  kid:\n    low:\n      - type: kidnap\n        at: -1\n",
        ":10: suite.kid.low[0].at:",
        "greater than or equal to 0",
    ),
    "param_not_a_number": (
        OK.replace("0.001", "abc"),
        ":4: controllers[0].params.eps:",
        "expression",
    ),
    "physics_on_unicycle": (
        OK + "disturbances:\n  - {type: push, force: [1, 0]}\n",
        ":7: disturbances[0].type:",
        "needs the plant capability 'push', which plant 'unicycle' lacks",
    ),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_scenario_is_one_line_exit_2_and_leaves_nothing(case, tmp_path):
    text, where, what = CASES[case]
    path = tmp_path / f"{case}.yaml"
    path.write_text(text)
    out = tmp_path / "results"
    proc = run_cli("run", str(path), "--out", str(out), "--quiet", "--workers", "1")
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert "Traceback" not in proc.stderr and proc.stdout == ""
    assert str(path) in lines[0] and where in lines[0] and what in lines[0], lines[0]
    assert not out.exists()
    assert [p.name for p in tmp_path.iterdir()] == [path.name]


def test_missing_file(tmp_path):
    proc = run_cli("run", str(tmp_path / "nope.yaml"), "--out", str(tmp_path / "r"))
    assert proc.returncode == 2
    assert proc.stderr.strip() == f"haic-mj: error: {tmp_path / 'nope.yaml'}: no such scenario file"
    assert not (tmp_path / "r").exists()


def test_bad_override_names_the_set(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(OK)
    proc = run_cli("run", str(path), "--set", "stop.timeout=-1", "--out", str(tmp_path / "r"))
    assert proc.returncode == 2
    assert "--set stop.timeout=-1: stop.timeout:" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_bad_flag_is_one_line(tmp_path):
    proc = run_cli("run", "--workers", "many")
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1
