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
    # YAML's true is not the number 1, nor 1 a bool (pydantic's lax mode would take both)
    "bool_for_timeout": (OK + "stop: {timeout: true}\n", ":6: stop.timeout:", "got 'true'"),
    "bool_for_laps": (OK + "laps: true\n", ":6: laps:", "valid integer"),
    "bool_for_param": (OK.replace("0.001", "true"), ":4: controllers[0].params.eps:", "not true"),
    "bool_in_pose": (
        OK.replace("[[0, 1, 0]]", "[[0, true, 0]]"),
        ":5: starts.poses[0][1]",
        "not true",
    ),
    "short_param_vector": (
        OK.replace("type: haic\n    params: {eps: 0.001}", "type: aic\n    params: {pi_o: [1, 2]}"),
        ":4: controllers[0].params.pi_o:",
        "must be a list of 3 numbers, got [1, 2]",
    ),
    "number_for_bool": (OK + "record: {enabled: 1}\n", ":6: record.enabled:", "valid boolean"),
    "number_for_bool_param": (
        OK.replace("{eps: 0.001}", "{eps: 0.001, reset_on_goal: 1}"),
        ":4: controllers[0].params.reset_on_goal:",
        "must be true or false, got 1",
    ),
    # A value of the wrong type: the line says what the key allows and what it got, on
    # every path that words a pydantic error (schema, scenario-wide grid, frontier class).
    "list_for_timeout": (
        OK + "stop: {timeout: [1]}\n",
        ":6: stop.timeout:",
        "valid number (got [1])",
    ),
    "list_for_laps": (OK + "laps: [1]\n", ":6: laps:", "valid integer (got [1])"),
    "text_for_laps": (OK + "laps: many\n", ":6: laps:", "(got 'many')"),
    "number_for_section": (
        OK + "stop: 5\n",
        ":6: stop:",
        "valid dictionary or instance of Stop (got 5)",
    ),
    "number_for_list": (OK.replace("[[0, 1, 0]]", "5"), ":5: starts.poses:", "valid list (got 5)"),
    "list_in_pose": (
        OK.replace("[[0, 1, 0]]", "[[0, [1], 0]]"),
        ":5: starts.poses[0][1]:",
        "valid number (got [1])",
    ),
    "list_for_string": (OK + "name: [x]\n", ":6: name:", "valid string (got ['x'])"),
    "unknown_choice": (OK + "stop: {rule: foo}\n", ":6: stop.rule:", "or 'tolerance' (got 'foo')"),
    "number_for_bool_got": (OK + "record: {enabled: 1}\n", ":6: record.enabled:", "(got 1)"),
    "long_value_is_cut": (
        OK + "dt: {" + ", ".join(f"k{i}: {i}" for i in range(40)) + "}\n",
        ":6: dt:",
        "valid number (got {'k0': 0, 'k1': 1,",
    ),
    "list_in_grid_point": (
        OK + "grid: {stop.timeout: [[1]]}\n",
        ":6: grid.stop.timeout:",
        "valid number (got [1])",
    ),
    "grid_point_has_no_prefix": (
        OK + "grid: {stop.timeout: [abc]}\n",
        ":6: grid.stop.timeout: a number",
        "(got 'abc')",
    ),
    "list_in_frontier_template": (
        OK + "frontier:\n  classes:\n    kid:\n"
        "      disturbance: {type: kidnap, at: [1], offset: [$m, 0, 0]}\n      range: [0, 1]\n",
        ":9: frontier.classes.kid.disturbance: at $m = 0.0: at:",
        "valid number (got [1])",
    ),
    "list_for_frontier_key": (
        OK + "frontier:\n  seeds_per_probe: [2]\n  classes:\n    kid:\n"
        "      disturbance: {type: kidnap, at: 1, offset: [$m, 0, 0]}\n      range: [0, 1]\n",
        ":7: frontier.seeds_per_probe:",
        "valid integer (got [2])",
    ),
    "number_for_extends": (OK + "extends: 5\n", ":6: extends:", "scenario file (got 5)"),
    "list_for_frontier_type": (
        OK + "frontier:\n  classes:\n    kid:\n"
        "      disturbance: {type: [kidnap], at: 1, offset: [$m, 0, 0]}\n      range: [0, 1]\n",
        ":9: frontier.classes.kid.disturbance:",
        "type: must be a disturbance name, got ['kidnap']",
    ),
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
    # A dotted path "package.module:Class" that does not import, or names a class that does
    # not meet its kind's contract: reported at the `type` key, naming the module or the
    # missing attribute.
    "controller_does_not_import": (
        OK.replace("type: haic", 'type: "nosuch.mod:X"'),
        ":3: controllers[0].type: controller 'nosuch.mod:X'",
        "cannot import module 'nosuch.mod' (ModuleNotFoundError",
    ),
    "controller_no_such_class": (
        OK.replace("type: haic", 'type: "collections:NoSuchClass"'),
        ":3: controllers[0].type:",
        "module 'collections' has no attribute 'NoSuchClass'",
    ),
    "controller_not_a_controller": (
        OK.replace("type: haic", 'type: "collections:OrderedDict"'),
        ":3: controllers[0].type:",
        "collections:OrderedDict does not meet the controller contract: it has no 'Params'",
    ),
    "plant_does_not_import": (
        OK + 'plant: {type: "nosuch.mod:X"}\n',
        ":6: plant.type: plant 'nosuch.mod:X'",
        "cannot import module 'nosuch.mod'",
    ),
    "plant_not_a_plant": (
        OK + 'plant: {type: "collections:OrderedDict"}\n',
        ":6: plant.type:",
        "does not meet the plant contract: it has no 'Params'",
    ),
    # found by the property test: a null class beside a drawn entry reached the end copy
    "suite_class_null_beside_a_distribution": (
        OK + "suite:\n  a:\n    b: [{type: kidnap, at: {uniform: [1, 2]}, offset: [0.1, 0, 0]}]\n"
        "  c: null\n",
        ":9: suite.c:",
        "valid dictionary",
    ),
    "cells_matching_nothing": (
        OK + 'suite:\n  kid:\n    low: []\n    high: []\ncells: ["kid:*", "kidd:*"]\n',
        ":10: cells[1]: 'kidd:*' matches no suite cell",
        "they are kid:low, kid:high",
    ),
    "cells_without_a_suite": (OK + 'cells: ["a:b"]\n', ":6: cells:", "has no suite"),
    "primary_not_a_controller": (
        OK + "report: {primary: [haic, polar]}\n",
        ":6: report.primary[1]: 'polar' is not a controller",
        "its labels: haic",
    ),
    "primary_against_itself": (
        OK + "report: {primary: [haic, haic]}\n",
        ":6: report.primary:",
        "two different controllers",
    ),
    "primary_one_name": (OK + "report: {primary: [haic]}\n", ":6: report.primary:", "at least 2"),
    "disturbance_does_not_import": (
        OK + 'disturbances:\n  - {type: "nosuch.mod:X", at: 1}\n',
        ":7: disturbances[0].type: disturbance 'nosuch.mod:X'",
        "cannot import module 'nosuch.mod'",
    ),
    "disturbance_not_a_disturbance": (
        OK + 'suite:\n  odd:\n    low:\n      - {type: "collections:OrderedDict"}\n',
        ":9: suite.odd.low[0].type:",
        "does not meet the disturbance contract: it has no 'Params'",
    ),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_scenario_is_one_line_exit_2_and_leaves_nothing(case, tmp_path):
    path = assert_one_line_exit_2(tmp_path, case, *CASES[case])
    assert [p.name for p in tmp_path.iterdir()] == [path.name]


def assert_one_line_exit_2(tmp_path, case, text, where, what, cwd=None):
    """Run the scenario ``text``: exit 2, one line naming file, ``where`` and ``what``,
    nothing on stdout, no results directory. Returns the scenario's path."""
    path = tmp_path / f"{case}.yaml"
    path.write_text(text)
    out = tmp_path / "results"
    proc = run_cli("run", str(path), "--out", str(out), "--quiet", "--workers", "1", cwd=cwd)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert "Traceback" not in proc.stderr and proc.stdout == ""
    assert str(path) in lines[0] and where in lines[0] and what in lines[0], lines[0]
    assert not out.exists()
    return path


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


#: An out-of-tree module, importable by the dotted paths below (the CLI runs beside it).
PLUGIN = """
from haic_mj.controllers.haic import HAIC
from haic_mj.params import Num, StrictModel
from haic_mj.plants.unicycle import Unicycle


class MyHAIC(HAIC):
    \"\"\"HAIC under a name of its own.\"\"\"


class MyUnicycle(Unicycle):
    \"\"\"The unicycle under a name of its own.\"\"\"


class Wind:
    \"\"\"A disturbance that declares its parameters and needs nothing of the plant.\"\"\"

    class Params(StrictModel):
        at: Num = 0.0
        force: Num = 0.0

    requires = frozenset()
    stage = "world"
"""

#: Parameters of a dotted-path component are validated by its own model, as a built-in's.
PLUGIN_CASES = {
    "controller_unknown_param": (
        OK.replace("type: haic", 'type: "myplug:MyHAIC"').replace("eps:", "epsilon:"),
        ":4: controllers[0].params.epsilon: unknown parameter",
        "allowed: clear_rate_on_switch, continuous_o_T, eps,",
    ),
    "plant_unknown_param": (
        OK + 'plant: {type: "myplug:MyUnicycle", substep: 2}\n',
        ":6: plant.substep: unknown key",
        "allowed: type, substeps",
    ),
    "disturbance_unknown_param": (
        OK + 'disturbances:\n  - type: "myplug:Wind"\n    at: 1\n    froce: 2\n',
        ":9: disturbances[0].froce: unknown key",
        "allowed: type, at, force",
    ),
    "disturbance_bad_value": (
        OK + 'disturbances:\n  - {type: "myplug:Wind", force: strong}\n',
        ":7: disturbances[0].force:",
        "expression",
    ),
}


@pytest.mark.parametrize("case", sorted(PLUGIN_CASES))
def test_bad_parameter_of_a_dotted_path_component_is_one_line_exit_2(case, tmp_path):
    plugin_dir = tmp_path / "plugin"
    plugin_dir.mkdir()
    (plugin_dir / "myplug.py").write_text(PLUGIN)
    assert_one_line_exit_2(tmp_path, case, *PLUGIN_CASES[case], cwd=plugin_dir)
