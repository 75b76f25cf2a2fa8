"""Hostile scenario input (issue 13, items 3 and 4): every case is refused before any work
with exit 2 and one line naming the file or flag, the key and what is allowed; no
traceback, nothing on stdout, and no file in the test's directory created or changed.

Cases that fail at validation are fast (one fresh interpreter each, about half a second).
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from haic_mj.expr import MAX_EXPR_CHARS
from haic_mj.scenario.limits import MAX_FILE_BYTES, MAX_YAML_DEPTH
from tests.conftest import run_cli

OK = """description: x
controllers:
  - type: haic
    params: {eps: 0.001}
starts: {type: poses, poses: [[0, 1, 0]]}
"""
ARC = OK.replace("{type: poses, poses: [[0, 1, 0]]}", "{type: arc, phi_step_deg: 45}")


def _bomb(levels: int, width: int = 10) -> str:
    """A billion-laughs document: ``width ** levels`` nodes from a few lines."""
    out = "a0: &a0 [" + ", ".join(["x"] * width) + "]\n"
    for i in range(1, levels):
        out += f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * width) + "]\n"
    return out


def _ctrl(params: str, type_: str = "haic") -> str:
    return OK.replace("type: haic", f"type: {type_}").replace("{eps: 0.001}", params)


def _dist(item: str, plant: str = "") -> str:
    return OK + plant + f"disturbances:\n  - {item}\n"


MUJOCO = "plant: {type: mujoco}\n"

#: name -> (scenario text, extra CLI args, substrings of the one error line).
#: Texts may be a dict of file name -> content; the scenario is ``s.yaml``.
CASES: dict[str, tuple[str | dict[str, str | bytes], tuple[str, ...], tuple[str, ...]]] = {
    # --- YAML: size, depth, aliases, duplicate keys --------------------------------------
    "alias_bomb": (OK + _bomb(6), (), ("once aliases are expanded", "at most 100000")),
    "alias_bomb_wide": (OK + _bomb(3, 100), (), ("once aliases are expanded",)),
    "alias_bomb_in_mapping": (
        OK
        + "m0: &m0 {a: 1, b: 2, c: 3, d: 4}\n"
        + "".join(
            f"m{i}: &m{i} {{a: *m{i - 1}, b: *m{i - 1}, c: *m{i - 1}}}\n" for i in range(1, 12)
        ),
        (),
        ("once aliases are expanded",),
    ),
    "recursive_anchor": (OK + "x: &a [1, *a]\n", (), ("recursive anchor",)),
    "deep_lists": (OK + "x: " + "[" * 10_000 + "]" * 10_000 + "\n", (), ("nested more than",)),
    "deep_mappings": (OK + "x: " + "{a: " * 200 + "1" + "}" * 200 + "\n", (), ("nested more",)),
    "deep_block": (
        OK + "".join("  " * i + f"k{i}:\n" for i in range(60)) + "  " * 60 + "v: 1\n",
        (),
        ("nested more than", f"at most {MAX_YAML_DEPTH}"),
    ),
    "deep_via_aliases": (
        OK + "a0: &a0 [1]\n" + "".join(f"a{i}: &a{i} [*a{i - 1}]\n" for i in range(1, 40)),
        (),
        ("aliases expanded", f"at most {MAX_YAML_DEPTH}"),
    ),
    "duplicate_top_key": (OK + "dt: 0.1\ndt: 0.2\n", (), (":7:", "duplicate key", "6 and 7")),
    "duplicate_nested_key": (
        OK + "stop:\n  timeout: 5\n  timeout: 6\n",
        (),
        (":8:", "timeout: duplicate key", "7 and 8"),
    ),
    "duplicate_flow_key": (
        OK.replace("{eps: 0.001}", "{eps: 0.001, eps: 0.01}"),
        (),
        (":4:", "eps: duplicate key"),
    ),
    "duplicate_description": (OK + "description: y\n", (), (":6:", "duplicate key", "1 and 6")),
    "too_large_file": (OK + "#" * (MAX_FILE_BYTES + 10) + "\n", (), (f"{MAX_FILE_BYTES}",)),
    "binary_file": ({"s.yaml": b"\x7fELF\x02\x01\x01\x00" + bytes(range(256))}, (), ("binary",)),
    "not_utf8": ({"s.yaml": OK.encode() + b"x: \xff\xfe\n"}, (), ("not UTF-8",)),
    "python_tag": (OK + "x: !!python/object/apply:os.system [echo hi]\n", (), ("malformed YAML",)),
    "unhashable_key": (OK + "? [a, b]\n: 1\n", (), ("malformed YAML",)),
    "tab_indent": (OK + "stop:\n\ttimeout: 1\n", (), ("malformed YAML",)),
    # --- extends: ------------------------------------------------------------------------
    "extends_binary": ("extends: /bin/sh\n", (), ("extends: /bin/sh", "binary")),
    "extends_dev_zero": ("extends: /dev/zero\n", (), ("/dev/zero", "not a regular file")),
    "extends_dev_urandom": ("extends: /dev/urandom\n", (), ("not a regular file",)),
    "extends_directory": ("extends: sub\n", (), ("extends: sub", "directory")),
    "extends_fifo": ("extends: pipe.yaml\n", (), ("pipe.yaml", "not a regular file")),
    "extends_missing": (
        "extends: nosuch_base\n",
        (),
        ("extends: nosuch_base: no such file (tried", "nosuch_base", "no shipped scenario"),
    ),
    "extends_missing_path": ("extends: ./nope/base.yaml\n", (), ("tried", "nope/base.yaml")),
    "extends_large": (
        {"s.yaml": "extends: big.yaml\n", "big.yaml": OK + "#" * (MAX_FILE_BYTES + 1)},
        (),
        ("extends: big.yaml", f"{MAX_FILE_BYTES}"),
    ),
    "extends_not_utf8": (
        {"s.yaml": "extends: b.yaml\n", "b.yaml": OK.encode() + b"\xff\n"},
        (),
        ("b.yaml", "not UTF-8"),
    ),
    "extends_cycle": (
        {"s.yaml": "extends: b.yaml\n", "b.yaml": "extends: s.yaml\n" + OK},
        (),
        ("a cycle",),
    ),
    "extends_self": ("extends: s.yaml\n" + OK, (), ("a cycle",)),
    "extends_not_string": ("extends: [a.yaml]\n" + OK, (), ("extends: must be the path",)),
    "extends_empty_string": ("extends: ''\n" + OK, (), ("extends: must be the path",)),
    "extends_base_unknown_key": (
        {"s.yaml": "extends: b.yaml\nlaps: 2\n", "b.yaml": OK + "colour: red\n"},
        (),
        ("b.yaml:6: colour: unknown key",),
    ),
    "extends_base_bad_value": (
        {"s.yaml": "extends: b.yaml\nlaps: 2\n", "b.yaml": OK + "stop:\n  timeout: -3\n"},
        (),
        ("b.yaml:7: stop.timeout", "> 0"),
    ),
    "extends_base_of_base": (
        {
            "s.yaml": "extends: b.yaml\nlaps: 2\n",
            "b.yaml": "extends: c.yaml\nseed: 1\n",
            "c.yaml": OK + "sensor: {sigma: 1}\n",
        },
        (),
        ("c.yaml:6: sensor.sigma: unknown key", "sigma_n, sigma_xy, sigma_theta"),
    ),
    "extends_base_duplicate_key": (
        {"s.yaml": "extends: b.yaml\n", "b.yaml": OK + "laps: 1\nlaps: 2\n"},
        (),
        ("b.yaml:7:", "duplicate key"),
    ),
    "extends_base_alias_bomb": (
        {"s.yaml": "extends: b.yaml\n", "b.yaml": OK + _bomb(6)},
        (),
        ("b.yaml", "once aliases are expanded"),
    ),
    "extends_base_not_mapping": (
        {"s.yaml": "extends: b.yaml\n", "b.yaml": "- 1\n- 2\n"},
        (),
        ("b.yaml:1", "top level must be a mapping"),
    ),
    "extends_shipped_bad_override": (
        "extends: thesis_noise\nlaps: 0\n",
        (),
        ("s.yaml:2: laps", ">= 1"),
    ),
    # --- expressions ---------------------------------------------------------------------
    "expr_too_long": (
        OK.replace("[[0, 1, 0]]", '[["' + "+".join(["1"] * 200_000) + '", 1, 0]]'),
        (),
        ("starts.poses[0]", f"at most {MAX_EXPR_CHARS} characters"),
    ),
    "expr_just_too_long": (
        OK.replace("0.001", '"' + "0" * MAX_EXPR_CHARS + '1"'),
        (),
        ("params.eps", "at most"),
    ),
    "expr_nested_parens": (
        OK.replace("[[0, 1, 0]]", '[["' + "(" * 150 + "1" + ")" * 150 + '", 1, 0]]'),
        (),
        ("starts.poses[0]", "expression"),
    ),
    "expr_many_terms": (
        OK.replace("0.001", '"' + "+".join(["1"] * 90) + '"'),
        (),
        ("params.eps", "expression"),
    ),
    "expr_overflow": (OK.replace("0.001", '"9**9**9"'), (), ("params.eps", "expression")),
    "expr_complex": (OK.replace("0.001", '"(-8)**(1/3)"'), (), ("params.eps", "expression")),
    "expr_sqrt_negative": (OK + 'dt: "sqrt(-1)"\n', (), (":6: dt:", "expression")),
    "expr_import": (OK + "dt: \"__import__('os')\"\n", (), (":6: dt:", "expression")),
    "expr_attribute": (OK + 'dt: "pi.real"\n', (), (":6: dt:", "expression")),
    "expr_lambda": (OK + 'dt: "(lambda: 1)()"\n', (), (":6: dt:", "expression")),
    "expr_huge_result": (OK + 'seed: 1\ndt: "10**300"\n', (), (":7: dt:",)),
    "expr_division_by_zero": (OK + 'dt: "1/0"\n', (), (":6: dt:", "expression")),
    # --- work bounds in the schema ---------------------------------------------------------
    "dt_tiny": (OK + "dt: 1.0e-9\n", (), (":6: dt:", ">= 0.0001")),
    "dt_huge": (OK + "dt: 1.0e+300\n", (), (":6: dt:", "<= 1")),
    "dt_inf": (OK + "dt: .inf\n", (), (":6: dt:", "allowed", "inf")),
    "dt_nan": (OK + "dt: .nan\n", (), (":6: dt:", "nan")),
    "laps_huge": (OK + "laps: 1000000000\n", (), (":6: laps:", "<= 1000")),
    "laps_float": (OK + "laps: 1.0e+9\n", (), (":6: laps:",)),
    "repeats_huge": (OK + "repeats: 1000000000\n", (), (":6: repeats:", "<= 10000")),
    "phi_step_tiny": (ARC.replace("45", "1.0e-12"), (), ("starts.phi_step_deg", ">= 0.001")),
    "phi_to_huge": (ARC.replace("phi_step_deg: 45", "phi_to_deg: 1e300"), (), ("phi_to_deg",)),
    "radius_huge": (ARC.replace("phi_step_deg: 45", "radius: 1e9"), (), ("starts.radius",)),
    "starts_every_huge": (ARC.replace("phi_step_deg: 45", "every: 10000000000"), (), ("every",)),
    "seed_huge": (OK + "seed: 100000000000000000000\n", (), (":6: seed:", "<=")),
    "record_every_huge": (OK + "record: {every: 10000000000}\n", (), ("record.every", "<=")),
    "runs_every_huge": (
        OK.replace("params:", "runs_every: 10000000000\n    params:"),
        (),
        ("runs_every", "<="),
    ),
    "pose_huge": (OK.replace("[[0, 1, 0]]", "[[1e300, 1, 0]]"), (), ("starts.poses[0]", "range")),
    "goal_huge": (OK + "goals: [[0, 0, 1e12]]\n", (), ("goals[0]", "out of range")),
    "grid_too_many_values": (
        OK.replace("params: {eps: 0.001}", "grid: {eps: [" + ", ".join(["0.1"] * 1001) + "]}"),
        (),
        ("controllers[0].grid", "at most 1000"),
    ),
    # --- noise levels, tolerances, physical values ---------------------------------------
    "sigma_n_huge": (OK + "sensor: {sigma_n: 1e300}\n", (), ("sensor.sigma_n", "<= 1")),
    "sigma_xy_inf": (OK + "sensor: {sigma_xy: .inf}\n", (), ("sensor.sigma_xy", "finite")),
    "sigma_theta_big": (OK + "sensor: {sigma_theta: 5}\n", (), ("sensor.sigma_theta", "<= 1")),
    "sigma_negative": (OK + "sensor: {sigma_n: -1}\n", (), ("sensor.sigma_n", ">= 0")),
    "x_tol_huge": (OK + "stop: {rule: tolerance, x_tol: 1e9}\n", (), ("stop.x_tol", "<= 10")),
    "timeout_huge": (OK + "stop: {timeout: 1e300}\n", (), ("stop.timeout",)),
    "conv_tol_huge": (OK + "metrics: {conv_tol: 1e6}\n", (), ("metrics.conv_tol", "<= 10")),
    "settle_window_inf": (OK + "metrics: {settle_window: .inf}\n", (), ("settle_window",)),
    "kidnap_offset_huge": (
        _dist("{type: kidnap, at: 1, offset: [1e300, 0, 0]}"),
        (),
        ("disturbances[0].offset", "out of range"),
    ),
    "disturbance_at_huge": (
        _dist("{type: kidnap, at: 1e300, offset: [1, 0, 0]}"),
        (),
        ("disturbances[0].at", "out of range"),
    ),
    "sensor_fault_noise_huge": (
        _dist("{type: sensor, noise: 1e6}"),
        (),
        ("disturbances[0].noise", "<= 1"),
    ),
    "sensor_fault_outlier_huge": (
        _dist("{type: sensor, outlier_size: 1e5}"),
        (),
        ("disturbances[0].outlier_size", "<= 10"),
    ),
    "sensor_fault_latency_huge": (
        _dist("{type: sensor, latency: 100000000}"),
        (),
        ("disturbances[0].latency", "<= 1000"),
    ),
    "sensor_fault_prob": (_dist("{type: sensor, outlier_prob: 2}"), (), ("outlier_prob", "<= 1")),
    "push_force_huge": (
        _dist("{type: push, at: 1, force: [1e5, 0]}", MUJOCO),
        (),
        ("disturbances[0]", "force", "out of range"),
    ),
    "push_torque_huge": (
        _dist("{type: push, at: 1, force: [1, 0], torque: -1e5}", MUJOCO),
        (),
        ("torque", "out of range"),
    ),
    "friction_patch_huge": (
        _dist("{type: friction, patches: [{center: [0, 0], radius: 1, friction: 1e3}]}", MUJOCO),
        (),
        ("patches[0].friction", "less than or equal to 10"),
    ),
    "friction_scale_huge": (_dist("{type: friction, scale: 1e4}", MUJOCO), (), ("scale", "<= 10")),
    "caster_friction_huge": (_dist("{type: caster, friction: 1e3}", MUJOCO), (), ("friction",)),
    "drivetrain_gain_huge": (
        _dist("{type: drivetrain, gain: [1, 1e5]}", MUJOCO),
        (),
        ("gain", "out of range"),
    ),
    "drivetrain_negative_friction": (
        _dist("{type: drivetrain, frictionloss: [-1, 0]}", MUJOCO),
        (),
        ("frictionloss", "out of range"),
    ),
    "plant_floor_friction_huge": (
        OK + "plant: {type: mujoco, floor_friction: 100}\n",
        (),
        ("plant.floor_friction", "<= 10"),
    ),
    "plant_frictionloss_inf": (
        OK + "plant: {type: mujoco, wheel_frictionloss: .inf}\n",
        (),
        ("plant.wheel_frictionloss", "finite"),
    ),
    # --- controller gains and thresholds -------------------------------------------------
    "eps_inf": (_ctrl("{eps: .inf}"), (), ("controllers[0].params.eps", "(0, 1e+09]", "inf")),
    "eps_nan": (_ctrl("{eps: .nan}"), (), ("controllers[0].params.eps",)),
    "eps_1e300": (_ctrl("{eps: 1e300}"), (), ("controllers[0].params.eps", "1e+09")),
    "eps_grid_inf": (
        OK.replace("params: {eps: 0.001}", "grid: {eps: [0.1, .inf]}"),
        (),
        ("controllers[0].grid.eps", "must be in"),
    ),
    "kappa_mu_huge": (_ctrl("{kappa_mu: 1e300}"), (), ("params.kappa_mu", "(0, 10000]")),
    "kappa_u_inf": (_ctrl("{kappa_u: .inf}"), (), ("params.kappa_u", "10000")),
    "kappa_r_huge": (_ctrl("{kappa_r: 1e5}"), (), ("params.kappa_r", "10000")),
    "pi_o_huge": (_ctrl("{pi_o: [1, 1, 1e300]}"), (), ("params.pi_o", "1e+08")),
    "pi_mu_inf": (_ctrl("{pi_mu: .inf}"), (), ("params.pi_mu",)),
    "hysteresis_huge": (_ctrl("{hysteresis: 1e300}"), (), ("params.hysteresis", "[1, 1000]")),
    "eps_adapt_huge": (_ctrl("{eps_adapt: 1e300}"), (), ("params.eps_adapt", "10000")),
    "eps_adapt_tau_huge": (_ctrl("{eps_adapt_tau: 1e300}"), (), ("params.eps_adapt_tau",)),
    "aic_kappa_inf": (_ctrl("{kappa_mu: .inf}", "aic"), (), ("params.kappa_mu", "10000")),
    "mpc_horizon_huge": (_ctrl("{N: 100000000}", "mpc"), (), ("params.N", "1000")),
    "mpc_weight_huge": (_ctrl("{q_x: 1e300}", "mpc"), (), ("params.q_x", "1e+08")),
    "mpc_v_max_huge": (_ctrl("{v_max: 1e9}", "mpc"), (), ("params.v_max", "100")),
    "polar_gain_huge": (_ctrl("{k_alpha: 1e300}", "polar"), (), ("params.k_alpha", "10000")),
    "polar_v_max_huge": (_ctrl("{v_max: 1e6}", "polar"), (), ("params.v_max", "100")),
    # --- a key set where a grid overrides it ---------------------------------------------
    "grid_overrides_param": (
        OK.replace("params: {eps: 0.001}", "params: {eps: 0.001}\n    grid: {eps: [0.1, 0.2]}"),
        (),
        (":4: controllers[0].params.eps", "also varied by this controller's grid"),
    ),
    "grid_overrides_sensor": (
        OK + "sensor: {sigma_n: 0.1}\ngrid: {sensor.sigma_n: [0.1, 0.2]}\n",
        (),
        (":6: sensor.sigma_n", "also varied by the scenario's grid"),
    ),
    "grid_overrides_stop": (
        OK + "stop:\n  timeout: 5\ngrid:\n  stop.timeout: [1, 2]\n",
        (),
        (":7: stop.timeout", "also varied"),
    ),
    # --- messages that name the right thing ----------------------------------------------
    "sensor_section_keys": (
        OK + "sensor: {sigma: 1}\n",
        (),
        (":6: sensor.sigma: unknown key", "allowed: sigma_n, sigma_xy, sigma_theta"),
    ),
    "set_grid_key": (
        OK,
        ("--set", "grid.sensor.sigma_n=[0.1, -1]"),
        (
            "--set grid.sensor.sigma_n=[0.1, -1]",
            "grid.sensor.sigma_n",
            "greater than or equal to 0",
        ),
    ),
    "set_controller_grid": (
        OK.replace("params: {eps: 0.001}", "label: h"),
        ("--set", "controllers.0.grid.eps=[0.1, -1]"),
        ("--set controllers.0.grid.eps=[0.1, -1]", "> 0"),
    ),
    "set_dt": (OK, ("--set", "dt=1e300"), ("--set dt=1e300", "dt:", "<= 1")),
    "set_laps": (OK, ("--set", "laps=1e9"), ("--set laps=1e9", "laps")),
    "set_superscript_index": (OK, ("--set", "controllers.²=1"), ("--set", "'²' is not an index")),
    "set_arabic_index": (OK, ("--set", "controllers.٣.params.eps=1"), ("--set", "not an index")),
    "set_index_out_of_range": (OK, ("--set", "controllers.7=1"), ("--set", "0 to 0")),
    "set_empty_part": (OK, ("--set", "stop..timeout=1"), ("--set", "empty part")),
    "set_no_equals": (OK, ("--set", "stop.timeout"), ("--set", "key=value")),
    "set_bad_yaml": (OK, ("--set", "stop={a: [}"), ("--set", "malformed YAML")),
    "set_alias_bomb": (
        OK,
        (
            "--set",
            "x=" + "{a: &a [1,1,1,1,1,1,1,1,1,1], b: &b [*a,*a,*a,*a,*a,*a,*a,*a,*a,*a], "
            "c: &c [*b,*b,*b,*b,*b,*b,*b,*b,*b,*b], d: &d [*c,*c,*c,*c,*c,*c,*c,*c,*c,*c], "
            "e: &e [*d,*d,*d,*d,*d,*d,*d,*d,*d,*d], f: [*e,*e,*e,*e,*e,*e,*e,*e,*e,*e]}",
        ),
        ("--set", "once aliases are expanded"),
    ),
    "set_deep": (OK, ("--set", "x=" + "[" * 1000 + "]" * 1000), ("--set", "nested more than")),
    "set_too_long": (OK, ("--set", "description=" + "x" * 20_000), ("--set", "at most 10000")),
    "set_through_scalar": (OK, ("--set", "description.x=1"), ("--set", "description is not a")),
    "set_unknown_sensor_key": (
        OK,
        ("--set", "sensor.sigma=1"),
        ("--set sensor.sigma=1", "allowed: sigma_n, sigma_xy, sigma_theta"),
    ),
    # --- names that become file names (issue 21, item 7) ---------------------------------
    "name_dotdot": (OK + 'name: "../../x"\n', (), (":6: name:", "holds '/'", "allowed: 1 to 200")),
    "name_absolute": (OK + "name: /tmp/haic_mj_abs_name\n", (), (":6: name:", "holds '/'")),
    "name_backslash": (OK + 'name: "a\\\\b"\n', (), (":6: name:", "holds '\\\\'")),
    "name_dot": (OK + "name: ..\n", (), (":6: name:", "names a directory")),
    "name_nul": (OK + 'name: "a\\0b"\n', (), (":6: name:", "holds '\\x00'")),
    "name_escape": (OK + 'name: "\\e[2J\\e[31mred"\n', (), (":6: name:", "holds '\\x1b'")),
    "name_newline": (OK + 'name: "a\\nb"\n', (), (":6: name:", "holds '\\n'")),
    "name_bidi_override": (OK + 'name: "a\\u202eb"\n', (), (":6: name:", "holds '\\u202e'")),
    "name_empty": (OK + 'name: ""\n', (), (":6: name:", "is empty")),
    "name_blank": (OK + 'name: "   "\n', (), (":6: name:", "is empty")),
    "name_too_long": (OK + "name: " + "x" * 256 + "\n", (), (":6: name:", "256 bytes long")),
    "name_too_long_utf8": (OK + "name: " + "é" * 101 + "\n", (), (":6: name:", "202 bytes")),
    "name_not_text": (OK + "name: [a]\n", (), (":6: name:",)),
    "label_dotdot": (
        OK.replace("params: {eps: 0.001}", 'label: "../up"'),
        (),
        (":4: controllers[0].label:", "holds '/'"),
    ),
    "label_escape": (
        OK.replace("params: {eps: 0.001}", 'label: "\\e]0;title\\a"'),
        (),
        ("controllers[0].label:", "holds '\\x1b'"),
    ),
    "label_too_long": (
        OK.replace("params: {eps: 0.001}", "label: " + "y" * 300),
        (),
        ("controllers[0].label:", "300 bytes long"),
    ),
    "suite_class_dotdot": (
        OK + "suite:\n  ..:\n    low: [{type: sensor, noise: 0.1}]\n",
        (),
        (":7: suite...:", "names a directory"),
    ),
    "suite_level_slash": (
        OK + "suite:\n  noise:\n    a/b: [{type: sensor, noise: 0.1}]\n",
        (),
        (":8: suite.noise.a/b:", "holds '/'"),
    ),
    "frontier_class_too_long": (
        OK
        + "frontier:\n  classes:\n    "
        + "k" * 250
        + ":\n      disturbance: {type: sensor, latency: $m}\n      range: [0, 20]\n",
        (),
        ("frontier.classes.", "250 bytes long"),
    ),
    "frontier_name_leaves_room_for_rounds": (
        OK
        + "name: "
        + "n" * 190
        + "\nfrontier:\n  classes:\n    lat:\n      disturbance: {type: sensor, latency: $m}"
        + "\n      range: [0, 20]\n",
        (),
        (":6: name:", "190 bytes long", "1 to 184 bytes"),
    ),
    "grid_value_with_separator": (
        OK.replace("params: {eps: 0.001}", 'grid: {eps: ["1/1000"]}'),
        (),
        (":4: controllers[0].grid:", "holds '/'", "write it as a number"),
    ),
    "set_name_dotdot": (OK, ("--set", "name=../../x"), ("--set name=../../x", "name:", "'/'")),
    "set_name_absolute": (OK, ("--set", "name=/etc"), ("--set name=/etc", "holds '/'")),
}


def _snapshot(root: Path) -> dict[str, tuple[int, int]]:
    """Every path under ``root`` with its size and modification time."""
    out = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for name in dirnames + filenames:
            p = Path(dirpath) / name
            st = p.lstat()
            out[str(p.relative_to(root))] = (st.st_size, st.st_mtime_ns)
    return out


def _write(tmp_path: Path, text: str | dict[str, str | bytes]) -> Path:
    files = text if isinstance(text, dict) else {"s.yaml": text}
    for name, content in files.items():
        path = tmp_path / name
        if isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content)
    (tmp_path / "sub").mkdir()
    os.mkfifo(tmp_path / "pipe.yaml")
    return tmp_path / "s.yaml"


@pytest.mark.parametrize("case", sorted(CASES))
def test_hostile_scenario_is_one_line_exit_2_and_changes_nothing(case, tmp_path):
    text, args, expected = CASES[case]
    path = _write(tmp_path, text)
    before = _snapshot(tmp_path)
    out = tmp_path / "results"
    proc = run_cli("run", str(path), *args, "--out", str(out), "--quiet", "--workers", "1")
    assert proc.returncode == 2, proc.stderr[-2000:]
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr[-2000:]
    assert "Traceback" not in proc.stderr and proc.stdout == ""
    line = lines[0]
    assert len(line) < 1000, line[:300]
    assert "--set" in line or "s.yaml" in line or ".yaml" in line, line
    for part in expected:
        assert part in line, (part, line)
    assert _snapshot(tmp_path) == before
    assert not out.exists()


def test_extends_a_shipped_scenario_by_name(tmp_path):
    """``extends: thesis_noise`` (no such file beside it) is the shipped scenario."""
    from haic_mj.scenario import load_scenario

    for name in ("thesis_noise", "thesis_noise.yaml"):
        path = tmp_path / "mine.yaml"
        path.write_text(f"extends: {name}\nrepeats: 2\n")
        scenario = load_scenario(path)
        assert scenario.model.repeats == 2
        assert scenario.model.grid["sensor.sigma_n"] == [1.0e-5, 1.0e-4, 1.0e-3]


def test_extends_prefers_a_file_beside_the_extending_file(tmp_path):
    from haic_mj.scenario import load_scenario

    (tmp_path / "thesis_noise.yaml").write_text(OK + "laps: 3\n")
    path = tmp_path / "mine.yaml"
    path.write_text("extends: thesis_noise.yaml\n")
    assert load_scenario(path).model.laps == 3


def test_shipped_scenarios_are_within_every_bound():
    from haic_mj.api import shipped_scenarios
    from haic_mj.scenario import load_scenario

    for path in shipped_scenarios():
        assert load_scenario(path).variants


# ------------------------------------------------------------- names are never paths


@pytest.mark.parametrize("name", ["../../x", "/tmp/haic_mj_abs_name", "..", "a/../../b"])
def test_a_name_writes_nothing_outside_results_without_out(name, tmp_path):
    """Without ``--out`` a run writes ``results/<name>``: a name that is a path is refused
    at its key, and nothing is written anywhere (not two levels up, not at /tmp)."""
    work = tmp_path / "a" / "b"
    work.mkdir(parents=True)
    (work / "s.yaml").write_text(OK + f"name: {name!r}\n".replace("'", '"'))
    before = _snapshot(tmp_path)
    absolute = Path(name) if Path(name).is_absolute() else None
    existed = absolute is not None and absolute.exists()
    proc = run_cli("run", "s.yaml", "--quiet", "--workers", "1", cwd=work)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert "s.yaml:6: name:" in lines[0]
    assert _snapshot(tmp_path) == before
    assert absolute is None or absolute.exists() == existed


def test_an_escape_in_a_name_never_reaches_the_terminal(tmp_path):
    """The error line shows a control character escaped, never as the character."""
    path = tmp_path / "s.yaml"
    path.write_text(OK + 'name: "\\e[2J\\e]0;pwned\\a"\n')
    proc = run_cli("run", str(path), "--out", str(tmp_path / "o"), "--quiet")
    assert proc.returncode == 2
    assert "\x1b" not in proc.stderr and "\x07" not in proc.stderr
    assert "\\x1b" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def test_a_mapping_from_code_is_refused_at_its_name():
    from haic_mj.api import load
    from haic_mj.scenario import ScenarioError

    raw = {"description": "x", "controllers": [{"type": "polar"}],
           "starts": {"type": "poses", "poses": [[0, 1, 0]]}}  # fmt: skip
    for name in ("../x", "/abs", "", "a\x00b", "x" * 300):
        with pytest.raises(ScenarioError, match=r"^<mapping>: name: ") as err:
            load({**raw, "name": name})
        assert "\n" not in str(err.value)


def test_a_file_name_becomes_a_safe_scenario_name(tmp_path):
    """A scenario without ``name:`` is named by its file: made safe, never refused."""
    from haic_mj.scenario import load_scenario
    from haic_mj.scenario.limits import MAX_NAME_BYTES, name_problem

    for stem in ("plain", "\x1b[31mred", "x" * 250, "é" * 120):
        path = tmp_path / f"{stem}.yaml"
        path.write_text(OK)
        name = load_scenario(path).name
        assert name_problem(name) is None, (stem, name)
        assert len(name.encode()) <= MAX_NAME_BYTES
    assert load_scenario(tmp_path / "plain.yaml").name == "plain"


def test_safe_name_keeps_good_names_and_keeps_long_ones_apart():
    from haic_mj.scenario.limits import MAX_NAME_BYTES, name_problem, safe_name

    assert safe_name("haic eps=0.001 kidnap:hard") == "haic eps=0.001 kidnap:hard"
    for bad in ("", ".", "..", "a/b", "a\\b", "a\x00b", "\x1b", "   ", "\udcff"):
        assert name_problem(safe_name(bad)) is None, bad
    long_a, long_b = "v" * 300 + "a", "v" * 300 + "b"
    assert safe_name(long_a) != safe_name(long_b)
    assert all(len(safe_name(n).encode()) <= MAX_NAME_BYTES for n in (long_a, "é" * 300))


def test_default_out_is_checked_to_lie_in_results(tmp_path, monkeypatch):
    """The one place a name becomes a results directory: resolved, it is a child of
    ``results/``; a name that is a path, or a link out of results/, is refused."""
    from haic_mj.ownership import default_out
    from haic_mj.scenario import ScenarioError

    monkeypatch.chdir(tmp_path)
    assert default_out("thesis arena") == Path("results") / "thesis arena"
    for name in ("../x", "/abs", "..", ".", "", "a\x00b", "x" * 300):
        with pytest.raises(ScenarioError, match="cannot name a results directory"):
            default_out(name)
    (tmp_path / "results").mkdir()
    (tmp_path / "results" / "out").symlink_to(tmp_path)
    with pytest.raises(ScenarioError, match="a link out of results/"):
        default_out("out")


def test_out_whose_name_is_too_long_is_refused(tmp_path):
    out = tmp_path / ("o" * 240)
    proc = run_cli("run", "--out", str(out), "--quiet", "--set", "laps=1", cwd=tmp_path)
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert "240 bytes long; at most 200 allowed" in proc.stderr
    assert not out.exists()


@pytest.mark.parametrize("arg", ["x" * 300, "x" * 300 + ".yaml"])
def test_a_scenario_argument_too_long_for_a_file_name(arg, tmp_path):
    proc = run_cli("run", arg, "--quiet", cwd=tmp_path)
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert "cannot be a scenario file (File name too long)" in proc.stderr
    assert "Traceback" not in proc.stderr and not any(tmp_path.iterdir())
