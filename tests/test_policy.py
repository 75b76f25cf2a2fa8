"""The ``policy`` controller: a hand-written linear policy on a 2-seed cut of the suite.

The policy is defined here, and the scenario names it by dotted path
(``tests.test_policy:linear``), as a user names one trained elsewhere. Its gains are
large on purpose, so that the clip to the robot's limits (L2) is exercised.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import haic_mj
from haic_mj.controllers.policy import ACTION_HIGH, OBS_DIM, Policy, PolicyParams, mlp_policy
from haic_mj.scenario import ScenarioError

#: a = W obs + b, obs = (x, y, cos θ, sin θ).
W = np.array([[-3.0, 0.5, 0.2, 0.0], [1.0, -8.0, 0.0, -4.0]])
BIAS = np.array([0.05, 0.0])
HERE = "tests.test_policy"


def linear(obs: np.ndarray) -> np.ndarray:
    """Batched or not; the sums written out, so a row never depends on the batch."""
    cols = [sum(W[i, j] * obs[..., j] for j in range(OBS_DIM)) + BIAS[i] for i in range(2)]
    return np.stack(cols, axis=-1)


def linear_one(obs: np.ndarray) -> np.ndarray:
    """The same policy for one observation only (it refuses a batch)."""
    if np.shape(obs) != (OBS_DIM,):
        raise TypeError("one observation at a time")
    return linear(obs)


def cut(extra: list[str] = ()) -> haic_mj.Scenario:
    """The robustness suite cut to 2 seeds, 2 cells, 3 s, with both forms of the policy."""
    return haic_mj.load("robustness", [
        "controllers=[{type: policy, label: linear, params: {callable: '" + HERE + ":linear'}},"
        " {type: policy, label: one, params: {callable: '" + HERE + ":linear_one'}}]",
        "report.primary=null",
        "suite={nominal: {none: []}, floor: {hard: [{type: friction, scale: 0.08}]}}",
        "repeats=2", "stop.timeout=3", "record.enabled=true", *extra,
    ])  # fmt: skip


def test_linear_policy_runs_the_suite_cut(tmp_path):
    results = haic_mj.run(cut(), out=tmp_path / "w1", workers=1)
    assert len(results.runs) == 2 * 2 * 2 and all(r["status"] == "ok" for r in results.runs)
    for name in ("linear nominal:none", "linear floor:hard"):
        obs = results.series(name, "ctrl.observation")
        action = results.series(name, "ctrl.action")
        u = results.series(name, "u")
        pose = results.series(name, "obs_goal_frame")
        assert obs.shape == (2, 30, OBS_DIM) and action.shape == u.shape == (2, 30, 2)
        # What the policy saw is (L1) of the observed goal-frame pose, and it acted on it.
        np.testing.assert_allclose(obs[..., 2], np.cos(pose[..., 2]), atol=1e-12)
        np.testing.assert_array_equal(action, linear(obs))
        # The large gains leave the limits in some period; the plant never gets more.
        assert (np.abs(action) > ACTION_HIGH).any()
        assert (np.abs(u) <= ACTION_HIGH).all()
        np.testing.assert_array_equal(u, np.clip(action, -ACTION_HIGH, ACTION_HIGH))
        # The unbatched form is detected, called per run, and gives the same runs.
        one = name.replace("linear", "one")
        np.testing.assert_array_equal(results.series(one, "pose"), results.series(name, "pose"))
    # The policy moves the robot, and the slippery floor changes where it goes.
    nominal, floor = (results.series(f"linear {c}", "pose") for c in ("nominal:none", "floor:hard"))
    assert np.abs(nominal[:, -1] - nominal[:, 0]).max() > 0.05
    assert not np.array_equal(nominal, floor)
    two = haic_mj.run(cut(), out=tmp_path / "w2", workers=2)
    for name in results.variants:
        np.testing.assert_array_equal(two.series(name, "pose"), results.series(name, "pose"))


def test_bad_policy_sources_are_one_line_errors(tmp_path):
    def error(params: str) -> str:
        with pytest.raises(ScenarioError) as err:
            controllers = f"controllers=[{{type: policy, params: {params}}}]"
            suite = "suite={nominal: {none: []}}"
            haic_mj.load("robustness", [controllers, "report.primary=null", suite])
        assert "\n" not in str(err.value)
        return str(err.value)

    assert "dotted path" in error("{callable: '../evil.py'}")
    assert "cannot import 'tests.no_such_module:f'" in error("{callable: 'tests.no_such_module:f'}")
    assert "is not callable" in error("{callable: 'tests.test_policy:W'}")
    assert "existing .onnx file" in error(f"{{onnx: '{tmp_path / 'missing.onnx'}'}}")
    assert "existing .onnx file" in error(f"{{onnx: '{tmp_path}'}}")  # a directory
    (tmp_path / "p.onnx").write_bytes(b"")
    both = f"{{callable: 'tests.test_policy:linear', onnx: '{tmp_path / 'p.onnx'}'}}"
    assert "not callable and onnx" in error(both)
    assert "must be in [-10000, 10000]" in error("{linear: [[0, 0, 0, 0, 1e9], [0, 0, 0, 0, 0]]}")
    assert "at most 5 items" in error("{linear: [[0, 0, 0, 0, 0, 0], [0, 0, 0, 0, 0]]}")


def test_linear_weights_are_the_linear_policy():
    weights = np.column_stack([W, BIAS])
    ctrl = Policy(PolicyParams(T=0.1, linear=weights.tolist()))
    obs = haic_mj.controllers.base.Observation.first(np.array([[0.3, -0.2, 1.0], [1, 2, -3]]))
    ctrl.reset(obs)
    u = ctrl.step(obs)
    np.testing.assert_array_equal(ctrl.signals()["action"], linear(ctrl.signals()["observation"]))
    assert (np.abs(u) <= ACTION_HIGH).all()


def test_unbatched_policy_with_a_wrong_shape_is_named():
    ctrl = Policy(PolicyParams(T=0.1, callable="tests.test_policy:wrong"))
    obs = haic_mj.controllers.base.Observation.first(np.zeros((3, 3)))
    ctrl.reset(obs)
    with pytest.raises(ValueError, match=r"returned shape \(3,\) .* expected \(2,\)"):
        ctrl.step(obs)


def wrong(obs: np.ndarray) -> np.ndarray:
    return np.zeros(3)


def test_onnx_policy_runs_when_the_extra_is_installed(tmp_path):
    pytest.importorskip("onnxruntime", reason="the onnx extra is not installed")
    onnx = pytest.importorskip("onnx", reason="building a test model needs the onnx package")
    from onnx import TensorProto, helper, numpy_helper

    graph = helper.make_graph(
        [helper.make_node("Gemm", ["obs", "W", "b"], ["action"], transB=1)],
        "linear",
        [helper.make_tensor_value_info("obs", TensorProto.FLOAT, [None, OBS_DIM])],
        [helper.make_tensor_value_info("action", TensorProto.FLOAT, [None, 2])],
        [numpy_helper.from_array(W.astype(np.float32), "W"),
         numpy_helper.from_array(BIAS.astype(np.float32), "b")],
    )  # fmt: skip
    path = tmp_path / "linear.onnx"
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)], ir_version=8)
    onnx.save(model, str(path))  # a released opset and IR version, as exporters write
    ctrl = Policy(PolicyParams(T=0.1, onnx=str(path)))
    obs = haic_mj.controllers.base.Observation.first(np.array([[0.3, -0.2, 1.0]]))
    ctrl.reset(obs)
    ctrl.step(obs)
    expected = linear(ctrl.signals()["observation"])
    np.testing.assert_allclose(ctrl.signals()["action"], expected, rtol=1e-5, atol=1e-6)


#: A tiny MLP (L3), two tanh units: h = (tanh x, tanh(y + 0.5)), v from h₀, ω from h₁.
HIDDEN = [[1.0, 0.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0, 0.5]]
OUT = [[2.0, 0.0, 0.0], [0.0, -1.0, 0.25]]
MLP = f"{{type: policy, label: mlp, params: {{mlp: {{hidden: {HIDDEN}, out: {OUT}}}}}}}"
ONE = f"{{type: policy, label: one, params: {{callable: '{HERE}:mlp_one'}}}}"


def mlp_one(obs: np.ndarray) -> np.ndarray:
    """The tiny MLP for one observation only (it refuses a batch)."""
    if np.shape(obs) != (OBS_DIM,):
        raise TypeError("one observation at a time")
    return mlp_policy(HIDDEN, OUT)(obs)


def test_a_hand_written_mlp_gives_its_action():
    ctrl = Policy(PolicyParams(T=0.1, mlp={"hidden": HIDDEN, "out": OUT}))
    obs = haic_mj.controllers.base.Observation.first(np.array([[0.3, -0.2, np.pi / 2]]))
    ctrl.reset(obs)
    u = ctrl.step(obs)
    v = 1.0 * math.tanh(2.0 * math.tanh(0.3))  # V_MAX = 1 m/s
    omega = 2 * 0.05 * 20 / 0.27 * math.tanh(-math.tanh(-0.2 + 0.5) + 0.25)
    np.testing.assert_allclose(u, [[v, omega]], rtol=1e-14)
    np.testing.assert_allclose(ctrl.signals()["observation"], [[0.3, -0.2, 0.0, 1.0]], atol=1e-15)


def test_mlp_is_the_same_batched_and_per_run(tmp_path):
    """The controller's batch of 8 against each run alone, and a suite cut's runs
    against the same MLP called per run."""
    rng = np.random.default_rng(5)
    poses = rng.uniform(-2, 2, (8, 3))
    weights = {
        "hidden": rng.normal(0, 2, (8, 5)).tolist(),
        "out": rng.normal(0, 2, (2, 9)).tolist(),
    }
    ctrl = Policy(PolicyParams(T=0.1, mlp=weights))
    ctrl.reset(haic_mj.controllers.base.Observation.first(poses))
    batch = ctrl.step(haic_mj.controllers.base.Observation.first(poses))
    for i in range(8):
        one = haic_mj.controllers.base.Observation.first(poses[i : i + 1])
        ctrl.reset(one)
        np.testing.assert_array_equal(ctrl.step(one), batch[i : i + 1])
    scenario = haic_mj.load("robustness", [
        f"controllers=[{MLP}, {ONE}]",
        "report.primary=null", "suite={floor: {hard: [{type: friction, scale: 0.08}]}}",
        "repeats=3", "stop.timeout=3", "record.enabled=true",
    ])  # fmt: skip
    results = haic_mj.run(scenario, out=tmp_path / "run", workers=1)
    mlp, one = (results.series(f"{n} floor:hard", "pose") for n in ("mlp", "one"))
    assert mlp.shape[0] == 3 and np.abs(mlp[:, -1] - mlp[:, 0]).max() > 0.05
    np.testing.assert_array_equal(mlp, one)


def test_bad_mlp_shapes_are_one_line_errors():
    def error(mlp: str) -> str:
        with pytest.raises(ScenarioError) as err:
            controllers = f"controllers=[{{type: policy, params: {{mlp: {mlp}}}}}]"
            haic_mj.load("robustness", [controllers, "report.primary=null"])
        assert "\n" not in str(err.value)
        return str(err.value)

    assert "each row holds 3 numbers" in error(f"{{hidden: {HIDDEN}, out: [[1, 2], [3, 4]]}}")
    assert "1 to 64 rows" in error("{hidden: [], out: [[0], [0]]}")
    short_row = error("{hidden: [[1, 2, 3, 4, 5], [1, 2]], out: [[0, 0, 0], [0, 0, 0]]}")
    assert "params.mlp: hidden: each row holds 5 numbers" in short_row  # at its key
    assert short_row.endswith("row 1 holds 2")  # and which row does not
