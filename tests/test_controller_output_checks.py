"""A controller whose output is not what it declares is named at the first step: the
batch's runs end with the status ``error: <that line>`` (contained, not raised)."""

from __future__ import annotations

import re

import numpy as np
import pytest

from haic_mj.controllers.base import Controller
from haic_mj.params import ControllerParams
from haic_mj.runner.loop import simulate_batch
from haic_mj.scenario import from_mapping
from haic_mj.signals import SignalSpec


class _Params(ControllerParams):
    pass


class _Base(Controller):
    Params = _Params
    batched = True
    signal_specs = (SignalSpec("speed", unit="m/s"),)

    def __init__(self, params):
        self.B = 0

    def reset(self, obs):
        self.B = len(obs.pose)

    def step(self, obs):
        return np.zeros((self.B, 2))

    def signals(self):
        return {"speed": np.zeros(self.B)}


class NarrowInput(_Base):
    def step(self, obs):
        return np.zeros((self.B, 1))


class MissingSignal(_Base):
    def signals(self):
        return {}


class WrongSignalShape(_Base):
    def signals(self):
        return {"speed": np.zeros((self.B, 3))}


class UndeclaredSignal(_Base):
    def signals(self):
        return {"speed": np.zeros(self.B), "secret": np.zeros(self.B)}


def _scenario(cls: str):
    return from_mapping(
        {
            "description": "output checks",
            "controllers": [{"type": f"tests.test_controller_output_checks:{cls}"}],
            "starts": {"type": "poses", "poses": [[1, 0, 0], [0, 1, 0]]},
            "stop": {"timeout": 1},
        }
    )


def test_a_controller_that_meets_its_declaration_runs():
    res = simulate_batch(_scenario("_Base"), 0, np.arange(2))
    assert len(res.rows) == 2 and res.series["ctrl.speed"].shape[:2] == (2, 10)


@pytest.mark.parametrize(
    ("cls", "message"),
    [
        ("NarrowInput", r"step\(\) returned shape \(2, 1\), expected \(2, 2\)"),
        ("MissingSignal", r"signals\(\) lacks the declared signal 'speed'"),
        ("WrongSignalShape", r"signal 'speed' has shape \(2, 3\)"),
        ("UndeclaredSignal", r"signals\(\) returned the undeclared signal 'secret'"),
    ],
)
def test_output_that_breaks_the_declaration_names_the_controller(cls, message):
    res = simulate_batch(_scenario(cls), 0, np.arange(2))
    assert res.error is not None and re.search(message, res.error), res.error
    assert f"controller 'tests.test_controller_output_checks:{cls}'" in res.error
    assert [r["status"] for r in res.rows] == [f"error: {res.error}"] * 2
    assert "ctrl.secret" not in res.series
