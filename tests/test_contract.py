"""The component contract, checked on every registered controller, plant and disturbance.

Modelled on dm_control's ``suite_test.py``: one parametrised test per property, run over
every component the registry knows (built-ins, installed entry points) and the example
plugin's controller by dotted path. A new component passes these or it breaks the loop:

* determinism — two runs from the same inputs are bitwise equal;
* batch independence — a run is bitwise the same alone (batch of 1) and in a batch of 8;
* shapes — ``step`` gives ``(B, 2)``; ``pose`` is ``(B, 3)``;
* declared outputs — ``signals()`` holds exactly the declared specs, in their order and
  shapes, and a counter never decreases; ``diagnostics`` holds exactly the declared ones;
* validation — an unknown parameter is rejected.

Disturbances (the example's wind among them) are checked for their declarations: the
stage, the capabilities they need, a firing time ``at``, and unknown parameters rejected.

Each controller is closed around the exact unicycle for a few periods (MPC fewer: it
solves one NLP per run and period), with a goal change half way for some runs, so its
state evolves and ``goal_changed`` is exercised.
"""

from __future__ import annotations

import sys

import numpy as np
import pytest

from haic_mj import registry
from haic_mj.controllers.base import Observation
from haic_mj.frames import to_goal_frame
from haic_mj.plants.base import CAPABILITIES
from haic_mj.plants.unicycle import Unicycle
from haic_mj.registry import controller_params, make_controller
from tests.conftest import REPO

EXAMPLES = REPO / "examples" / "haic_mj_examples"
if str(EXAMPLES) not in sys.path:
    sys.path.insert(0, str(EXAMPLES))

#: The example plugin's components, named the way a scenario can without installing them.
EXAMPLE_CONTROLLER = "haic_mj_examples.aicardi:Aicardi"
EXAMPLE_DISTURBANCE = "haic_mj_examples.wind:Wind"

CONTROLLERS = [*registry.names("controllers"), EXAMPLE_CONTROLLER]
PLANTS = registry.names("plants")
DISTURBANCES = [*registry.names("disturbances"), EXAMPLE_DISTURBANCE]

T = 0.1
B = 8
#: The run that is compared alone and inside the batch.
PROBE = 5


def starts(n: int = B) -> np.ndarray:
    """Fixed global starts around the goal, the goal ahead, aside and behind."""
    rng = np.random.default_rng(1234)
    xy = rng.uniform(-1.5, 1.5, (n, 2))
    th = rng.uniform(-np.pi, np.pi, n)
    return np.column_stack([xy, th])


def closed_loop(name: str, ids: np.ndarray, steps: int) -> tuple[list, list]:
    """Run controller ``name`` around the unicycle from ``starts()[ids]``.

    The goal is the origin; at ``steps // 2`` the runs with an odd id get a new goal (and
    ``goal_changed``), as a goal sequence or a ``goal_change`` disturbance does. Returns
    the inputs and the signals of every step.
    """
    z0 = starts()[ids]
    ctrl = make_controller(name, controller_params(name, {}, T))
    plant = Unicycle()
    plant.reset(z0)
    n = len(z0)
    goal = np.zeros((n, 3))
    odd = ids % 2 == 1
    changed = np.zeros(n, dtype=bool)
    inputs, signals = [], []
    for k in range(steps):
        if k == steps // 2:
            goal[odd] = (0.3, -0.2, 0.5)
            changed = odd.copy()
        o = to_goal_frame(plant.pose, goal)
        if k == 0:
            ctrl.reset(Observation.first(o))
        u = ctrl.step(Observation(pose=o, goal_changed=changed))
        changed = np.zeros(n, dtype=bool)
        inputs.append(np.array(u, copy=True))
        signals.append({key: np.array(v, copy=True) for key, v in ctrl.signals().items()})
        plant.apply(u, T)
    return inputs, signals


def n_steps(name: str) -> int:
    return 4 if not registry.get("controllers", name).batched else 20


def bitwise_equal(a: np.ndarray, b: np.ndarray) -> bool:
    """Same shape, dtype and bytes (NaN equals NaN, −0.0 differs from 0.0)."""
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


@pytest.fixture(scope="module")
def runs():
    """Per controller: two batch-of-8 loops and the probe run alone (each run once)."""
    cache: dict[str, dict] = {}

    def get(name: str) -> dict:
        if name not in cache:
            every, steps = np.arange(B), n_steps(name)
            cache[name] = {
                "a": closed_loop(name, every, steps),
                "b": closed_loop(name, every, steps),
                "one": closed_loop(name, np.array([PROBE]), steps),
            }
        return cache[name]

    return get


# ---------------------------------------------------------------------------- controllers


def test_the_example_controller_is_covered():
    assert EXAMPLE_CONTROLLER in CONTROLLERS
    for builtin in ("aic", "haic", "robust_haic", "mpc", "polar"):
        assert builtin in CONTROLLERS


@pytest.mark.parametrize("name", CONTROLLERS)
def test_controller_declares_its_contract(name):
    cls = registry.get("controllers", name)
    assert isinstance(cls.batched, bool)
    names = [s.name for s in cls.signal_specs]
    assert len(names) == len(set(names)), "signal names must be unique"
    for spec in cls.signal_specs:
        assert spec.kind in ("state", "counter")
    drawn = [s for s in cls.signal_specs if s.record] + list(cls.plot_overlays)
    groups = {g for s in drawn for g in s.panels() if g}
    declared = {p.group for p in cls.panels}
    assert declared <= groups, f"panels no signal is drawn in: {sorted(declared - groups)}"


@pytest.mark.parametrize("name", CONTROLLERS)
def test_controller_is_deterministic(name, runs):
    (u_a, s_a), (u_b, s_b) = runs(name)["a"], runs(name)["b"]
    for k, (ua, ub) in enumerate(zip(u_a, u_b, strict=True)):
        assert bitwise_equal(ua, ub), f"input differs at step {k}"
    for k, (sa, sb) in enumerate(zip(s_a, s_b, strict=True)):
        for key in sa:
            assert bitwise_equal(sa[key], sb[key]), f"signal {key!r} differs at step {k}"


@pytest.mark.parametrize("name", CONTROLLERS)
def test_controller_batch_independence(name, runs):
    (u_8, s_8), (u_1, s_1) = runs(name)["a"], runs(name)["one"]
    for k, (u8, u1) in enumerate(zip(u_8, u_1, strict=True)):
        assert bitwise_equal(u8[PROBE : PROBE + 1], u1), f"input differs at step {k}"
    for k, (s8, s1) in enumerate(zip(s_8, s_1, strict=True)):
        for key in s8:
            assert bitwise_equal(s8[key][PROBE : PROBE + 1], s1[key]), (
                f"signal {key!r} differs at step {k}"
            )


@pytest.mark.parametrize("name", CONTROLLERS)
def test_controller_output_and_signals_match_the_spec(name, runs):
    cls = registry.get("controllers", name)
    inputs, signals = runs(name)["a"]
    specs = cls.signal_specs
    for u in inputs:
        assert u.shape == (B, 2) and np.issubdtype(u.dtype, np.floating)
        assert np.isfinite(u).all()
    for sig in signals:
        assert list(sig) == [s.name for s in specs], "signals() must follow signal_specs"
        for spec in specs:
            assert sig[spec.name].shape == (B, *spec.shape), spec.name
    for spec in specs:
        if spec.kind == "counter":
            series = np.stack([sig[spec.name] for sig in signals])
            assert np.issubdtype(series.dtype, np.integer) or np.all(series == np.round(series))
            assert (np.diff(series, axis=0) >= 0).all(), f"counter {spec.name} decreased"


@pytest.mark.parametrize("name", CONTROLLERS)
def test_controller_rejects_an_unknown_parameter(name):
    with pytest.raises(ValueError, match="no_such_parameter"):
        controller_params(name, {"no_such_parameter": 1.0}, T)


# ---------------------------------------------------------------------------- plants


def plant_rollout(name: str, ids: np.ndarray, periods: int = 5) -> list[dict]:
    """Drive plant ``name`` from ``starts()[ids]`` with fixed random inputs (per run id).

    Returns the pose, ``ok`` and the diagnostics after every period.
    """
    cls = registry.get("plants", name)
    plant = cls.from_params(cls.Params())
    plant.check_period(T)
    plant.reset(starts()[ids])
    rng = np.random.default_rng(7)
    u_all = np.stack([rng.uniform(-0.3, 0.3, (B, periods)), rng.uniform(-1, 1, (B, periods))], -1)
    u_all = u_all[ids]
    out = []
    for k in range(periods):
        plant.apply(u_all[:, k], T)
        out.append(
            {
                "pose": plant.pose,
                "ok": np.asarray(plant.ok),
                **{f"diag.{key}": np.asarray(v) for key, v in plant.diagnostics.items()},
            }
        )
    return out


@pytest.fixture(scope="module")
def rollouts():
    cache: dict[str, dict] = {}

    def get(name: str) -> dict:
        if name not in cache:
            cache[name] = {
                "a": plant_rollout(name, np.arange(B)),
                "b": plant_rollout(name, np.arange(B)),
                "one": plant_rollout(name, np.array([PROBE])),
            }
        return cache[name]

    return get


def test_the_builtin_plants_are_covered():
    assert {"unicycle", "mujoco"} <= set(PLANTS)


@pytest.mark.parametrize("name", PLANTS)
def test_plant_declares_its_contract(name):
    cls = registry.get("plants", name)
    assert isinstance(cls.batched, bool)
    assert cls.capabilities <= set(CAPABILITIES), (
        f"unknown capabilities {sorted(cls.capabilities - set(CAPABILITIES))}"
    )
    names = [s.name for s in cls.diagnostic_specs]
    assert len(names) == len(set(names))


@pytest.mark.parametrize("name", PLANTS)
def test_plant_shapes_and_diagnostics_match_the_spec(name, rollouts):
    specs = registry.get("plants", name).diagnostic_specs
    for frame in rollouts(name)["a"]:
        assert frame["pose"].shape == (B, 3) and np.isfinite(frame["pose"]).all()
        assert np.all(np.abs(frame["pose"][:, 2]) <= np.pi)
        assert frame["ok"].shape == (B,) and frame["ok"].all()
        diag = [key.removeprefix("diag.") for key in frame if key.startswith("diag.")]
        # The same names; the order may differ (specs follow runs.csv's column order).
        assert sorted(diag) == sorted(s.name for s in specs), "diagnostics != diagnostic_specs"
        for spec in specs:
            assert frame[f"diag.{spec.name}"].shape == (B, *spec.shape), spec.name


@pytest.mark.parametrize("name", PLANTS)
def test_plant_is_deterministic(name, rollouts):
    for k, (fa, fb) in enumerate(zip(rollouts(name)["a"], rollouts(name)["b"], strict=True)):
        for key in fa:
            assert bitwise_equal(fa[key], fb[key]), f"{key} differs in period {k}"


@pytest.mark.parametrize("name", PLANTS)
def test_plant_batch_independence(name, rollouts):
    for k, (f8, f1) in enumerate(zip(rollouts(name)["a"], rollouts(name)["one"], strict=True)):
        for key in f8:
            assert bitwise_equal(f8[key][PROBE : PROBE + 1], f1[key]), f"{key} differs in {k}"


@pytest.mark.parametrize("name", PLANTS)
def test_plant_set_pose_moves_only_the_masked_runs(name):
    cls = registry.get("plants", name)
    plant = cls.from_params(cls.Params())
    z0 = starts()
    plant.reset(z0)
    mask = np.arange(B) % 3 == 0
    target = z0 + np.array([0.2, -0.1, 0.4])
    target[:, 2] = np.angle(np.exp(1j * target[:, 2]))
    plant.set_pose(mask, target)
    pose = plant.pose
    np.testing.assert_allclose(pose[mask], target[mask], atol=1e-6)
    np.testing.assert_allclose(pose[~mask], z0[~mask], atol=1e-6)


@pytest.mark.parametrize("name", PLANTS)
def test_plant_rejects_an_unknown_parameter(name):
    from pydantic import ValidationError

    with pytest.raises(ValidationError, match="no_such_parameter"):
        registry.get("plants", name).Params(no_such_parameter=1.0)


# ---------------------------------------------------------------------------- disturbances


@pytest.mark.parametrize("name", DISTURBANCES)
def test_disturbance_declares_its_contract(name):
    from pydantic import ValidationError

    cls = registry.get("disturbances", name)
    assert cls.stage in ("world", "sensor")
    assert cls.requires <= set(CAPABILITIES), sorted(cls.requires - set(CAPABILITIES))
    assert "at" in cls.Params.model_fields, "every disturbance fires at a run time 'at'"
    if cls.stage == "world":
        assert callable(getattr(cls, "fire", None)), "a world disturbance has fire(ctx, idx)"
    with pytest.raises(ValidationError, match="no_such_parameter"):
        cls.Params.model_validate({"no_such_parameter": 1.0})
