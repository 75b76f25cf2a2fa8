"""Each rule of :mod:`haic_mj.testing` catches a class that breaks it, in one line.

Every broken class below is a built-in with one thing wrong. Each must raise a
:class:`~haic_mj.testing.ContractError` whose one line names the component and the rule.
Then the first-use check: a run with a broken plugin is refused (exit 2, one line, nothing
written), built-ins are not checked, and a good plugin's results are the same bytes with
and without the check. The check's cost is measured in docs/extending.md.
"""

from __future__ import annotations

import subprocess
import sys
from typing import ClassVar

import numpy as np
import pytest
import yaml
from pydantic import ConfigDict

import haic_mj
from haic_mj import registry, testing
from haic_mj.controllers.polar import Polar
from haic_mj.disturbances.base import Disturbance, WorldDisturbance
from haic_mj.disturbances.kidnap import Kidnap
from haic_mj.plants.unicycle import Unicycle
from haic_mj.scenario import ScenarioError
from haic_mj.signals import Panel, SignalSpec
from tests.conftest import REPO

# ---------------------------------------------------------------------------- controllers


class WrongShape(Polar):
    def step(self, obs):
        return np.zeros((len(obs.pose), 3))


class Transposed(Polar):
    def step(self, obs):
        return np.ascontiguousarray(super().step(obs).T)


class Raises(Polar):
    def step(self, obs):
        raise RuntimeError("boom")


class NonFinite(Polar):
    def step(self, obs):
        return super().step(obs) * np.inf


class LacksSignal(Polar):
    def signals(self):
        return dict(list(super().signals().items())[1:])


class Undeclared(Polar):
    def signals(self):
        return {**super().signals(), "extra": np.zeros(self.B)}

    def reset(self, obs):
        super().reset(obs)
        self.B = len(obs.pose)


class CoreColumn(Polar):
    signal_specs = (*Polar.signal_specs, SignalSpec("J", kind="counter"))

    def signals(self):
        return {**super().signals(), "J": np.zeros(len(self._u))}

    def step(self, obs):
        self._u = super().step(obs)
        return self._u


class Decreasing(CoreColumn):
    signal_specs = (*Polar.signal_specs, SignalSpec("fails", kind="counter"))

    def signals(self):
        self._n = getattr(self, "_n", 0) - 1
        return {**Polar.signals(self), "fails": np.full(len(self._u), self._n)}


class Mixes(Polar):
    def step(self, obs):
        u = super().step(obs)
        return u + 1e-3 * u.mean(axis=0)


class GlobalRng(Polar):
    def step(self, obs):
        return super().step(obs) + 0.0 * np.random.rand()  # noqa: NPY002 (what it tests)


class Nondeterministic(Polar):
    built: ClassVar[int] = 0

    def reset(self, obs):
        super().reset(obs)
        type(self).built += 1

    def step(self, obs):  # from the third one built on, each differs a little
        return super().step(obs) + (1e-9 if type(self).built >= 3 else 0.0)


class LooseParams(Polar):
    class Params(Polar.Params):
        model_config = ConfigDict(extra="allow")


class UndrawnPanel(Polar):
    panels = (Panel("nowhere", "Nothing"),)


class BatchedNotBool(Polar):
    batched = "yes"


class NoSpecs:
    """Nothing of the contract at all."""


CONTROLLER_BREAKS = [
    (WrongShape, "runs", "step()'s input has shape (8, 3), expected (8, 2)"),
    (Transposed, "runs", "step()'s input has shape (2, 8), expected (8, 2)"),
    (Raises, "runs", "step() raised RuntimeError: boom"),
    (NonFinite, "input dtype and finiteness", "non-finite"),
    (LacksSignal, "declared signals", "signals() lacks the declared signal 'rho'"),
    (Undeclared, "declared signals", "returns the undeclared signal 'extra'"),
    (CoreColumn, "declarations", "runs.csv column 'J' is a core column"),
    (Decreasing, "counters", "counter 'fails' decreased"),
    (Mixes, "no mixing", "of run 5 differs alone and in a batch of 8"),
    (GlobalRng, "global RNG", "np.random's global state"),
    (Nondeterministic, "determinism", "differs between two runs"),
    (LooseParams, "unknown parameter", "accepts an unknown key"),
    (UndrawnPanel, "declarations", "panels no signal is drawn in: ['nowhere']"),
    (BatchedNotBool, "declarations", "batched must be a bool"),
    (NoSpecs, "contract", "does not meet the controller contract"),
]

# ---------------------------------------------------------------------------- plants


class PushWithoutPush(Unicycle):
    capabilities = frozenset({"push"})


class UnknownCapability(Unicycle):
    capabilities = frozenset({"teleport"})


class FlatPose(Unicycle):
    @property
    def pose(self):
        return super().pose[:, :2]


class UndeclaredDiagnostic(Unicycle):
    @property
    def diagnostics(self):
        return {"slip": np.zeros(len(self.z))}

    def reset(self, pose0):
        super().reset(pose0)
        self.z = pose0


class MixingPlant(Unicycle):
    def apply(self, u, T, active=None):
        super().apply(u + 1e-3 * u.mean(axis=0), T)


class MovesEveryone(Unicycle):
    def set_pose(self, mask, pose):
        super().set_pose(np.ones_like(mask), pose)


class NaNPlant(Unicycle):
    @property
    def pose(self):
        return super().pose * np.nan


PLANT_BREAKS = [
    (PushWithoutPush, "capabilities", "declares 'push' but has no method push()"),
    (UnknownCapability, "declarations", "unknown capabilities ['teleport']"),
    (FlatPose, "pose shape and finiteness", "pose has shape (8, 2), expected (8, 3)"),
    (UndeclaredDiagnostic, "declared diagnostics", "holds the undeclared diagnostic 'slip'"),
    (MixingPlant, "no mixing", "pose of run 5 differs alone and in a batch of 8"),
    (MovesEveryone, "set_pose", "moved unmasked runs"),
    (NaNPlant, "pose shape and finiteness", "pose is not finite"),
]

# ---------------------------------------------------------------------------- disturbances


class SensorStage(Kidnap):
    stage = "sensor"


class AirStage(Kidnap):
    stage = "air"


class NoFire(Disturbance):
    pass


class NeedsWings(Kidnap):
    requires = frozenset({"wings"})


class GlobalRngKidnap(Kidnap):
    def fire(self, ctx, idx):
        np.random.rand()  # noqa: NPY002 (what it tests)
        super().fire(ctx, idx)


class MeanGoal(WorldDisturbance):
    def fire(self, ctx, idx):
        ctx.goal[idx] = ctx.plant.pose[idx].mean(axis=0)


DISTURBANCE_BREAKS = [
    (SensorStage, "stage", "KidnapParams must derive from SensorFaultParams (sensor)"),
    (AirStage, "contract", "stage must be 'world' or 'sensor', got 'air'"),
    (NoFire, "stage", "NoFire must derive from WorldDisturbance (world)"),
    (NeedsWings, "requires", "requires unknown capabilities ['wings']"),
    (GlobalRngKidnap, "global RNG", "fire() changed np.random's global state"),
    (MeanGoal, "no mixing", "goal of run 0 differs alone and in a batch of 4"),
]

BREAKS = [
    *[("controllers", *b) for b in CONTROLLER_BREAKS],
    *[("plants", *b) for b in PLANT_BREAKS],
    *[("disturbances", *b) for b in DISTURBANCE_BREAKS],
]


@pytest.mark.parametrize(
    ("kind", "cls", "rule", "what"), BREAKS, ids=[f"{b[1].__name__}" for b in BREAKS]
)
def test_each_rule_catches_a_class_that_breaks_it(kind, cls, rule, what):
    with pytest.raises(testing.ContractError) as caught:
        testing.CHECKS[kind](cls, name="broken")
    text = str(caught.value)
    assert "\n" not in text
    assert text.startswith(f"{registry.NOUN[kind]} 'broken': {rule}: "), text
    assert what in text, text
    assert caught.value.__cause__ is None and caught.value.__suppress_context__


def test_the_quick_check_catches_a_transposed_input_and_mixing():
    for cls, rule in ((Transposed, "runs"), (Mixes, "no mixing"), (GlobalRng, "global RNG")):
        with pytest.raises(testing.ContractError, match=f": {rule}: "):
            testing.check_controller(cls, quick=True)


# ---------------------------------------------------------------------------- first use

SCENARIO = {
    "description": "first use",
    "plant": {"type": "unicycle"},
    "dt": 0.1,
    "controllers": [{"type": "polar"}],
    "starts": {"type": "arc", "phi_from_deg": 0, "phi_to_deg": 180, "phi_step_deg": 60},
    "goals": [[0, 0, 0]],
    "stop": {"rule": "converged", "timeout": 5},
}


def scenario(*controllers: str) -> dict:
    return {**SCENARIO, "controllers": [{"type": c} for c in controllers]}


@pytest.fixture
def registered():
    """Register broken and good plugins for one test, then forget them."""
    names = {"t_mixes": Mixes, "t_good": type("Good", (Polar,), {})}
    for name, cls in names.items():
        registry.register("controllers", name, cls)
    yield names
    for name in names:
        registry._REGISTERED["controllers"].pop(name)
        registry._RESOLVED.pop(("controllers", name), None)
    testing._CHECKED.difference_update(names.values())


def test_a_broken_plugin_is_refused_before_anything_is_written(registered, tmp_path):
    out = tmp_path / "res"
    with pytest.raises(ScenarioError) as caught:
        haic_mj.run(scenario("polar", "t_mixes"), out=out, workers=1)
    assert "controller 't_mixes': no mixing: " in str(caught.value)
    assert "batch of 4" in str(caught.value)
    assert not out.exists()


@pytest.mark.parametrize(
    ("kind", "cls", "entry", "rule"),
    [
        ("plants", PushWithoutPush, {"plant": {"type": "t_broken"}}, "capabilities"),
        ("disturbances", SensorStage, {"disturbances": [{"type": "t_broken"}]}, "stage"),
    ],
)
def test_a_broken_plant_or_disturbance_is_refused_on_first_use(kind, cls, entry, rule, tmp_path):
    registry.register(kind, "t_broken", cls)
    try:
        with pytest.raises(ScenarioError) as caught:
            haic_mj.run({**SCENARIO, **entry}, out=tmp_path / "res", workers=1)
    finally:
        registry._REGISTERED[kind].pop("t_broken")
        registry._RESOLVED.pop((kind, "t_broken"), None)
    assert f"{registry.NOUN[kind]} 't_broken': {rule}: " in str(caught.value)
    assert not (tmp_path / "res").exists()


def test_builtins_are_not_checked(monkeypatch, tmp_path):
    def fail(*_args, **_kw):
        raise AssertionError("a built-in was checked")

    monkeypatch.setattr(testing, "CHECKS", dict.fromkeys(testing.CHECKS, fail))
    haic_mj.run(scenario("polar", "haic"), out=tmp_path / "res", workers=1)


def test_the_check_changes_no_result(registered, tmp_path, monkeypatch):
    checked = haic_mj.run(scenario("t_good"), out=tmp_path / "a", workers=1)
    assert registered["t_good"] in testing._CHECKED
    testing._CHECKED.clear()
    monkeypatch.setattr(testing, "CHECKS", {})  # a KeyError if the check ran again
    monkeypatch.setattr("haic_mj.runner.loop.first_use", lambda _s: None)
    plain = haic_mj.run(scenario("t_good"), out=tmp_path / "b", workers=1)
    assert (checked.dir / "runs.csv").read_bytes() == (plain.dir / "runs.csv").read_bytes()


def test_the_command_line_refuses_a_broken_plugin(tmp_path):
    (tmp_path / "brk.py").write_text(
        "from haic_mj.controllers.polar import Polar\n"
        "class Mixes(Polar):\n"
        "    def step(self, obs):\n"
        "        u = super().step(obs)\n"
        "        return u + 1e-3 * u.mean(axis=0)\n"
    )
    (tmp_path / "s.yaml").write_text(yaml.safe_dump(scenario("brk:Mixes")))
    env = {"PYTHONPATH": f"{REPO}:{tmp_path}", "PATH": "/usr/bin:/bin"}
    cmd = [sys.executable, "-m", "haic_mj"]
    run = subprocess.run(
        [*cmd, "run", "s.yaml", "--out", "res", "--workers", "1", "--quiet"],
        capture_output=True, text=True, cwd=tmp_path, env=env, timeout=300,
    )  # fmt: skip
    assert run.returncode == 2, run.stderr
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and "controller 'brk:Mixes': no mixing: " in lines[0], run.stderr
    assert not (tmp_path / "res").exists()
    check = subprocess.run([*cmd, "check", "brk:Mixes"], capture_output=True, text=True,
                           cwd=tmp_path, env=env, timeout=300)  # fmt: skip
    assert check.returncode == 2 and len(check.stderr.strip().splitlines()) == 1
    assert "Traceback" not in check.stderr and ": no mixing: " in check.stderr
    good = subprocess.run([*cmd, "check", "polar"], capture_output=True, text=True,
                          cwd=tmp_path, env=env, timeout=300)  # fmt: skip
    assert good.returncode == 0, good.stderr
    assert good.stdout.splitlines()[-1] == "controller 'polar': determinism: ok"
