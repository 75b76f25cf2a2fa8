"""runs.csv's declared columns: counters and plant reductions of components the runner
has never heard of become per-attempt columns, with the right values, and every runs.csv
keeps the same header whatever the scenario."""

from __future__ import annotations

import json
from types import SimpleNamespace
from typing import ClassVar

import numpy as np
import pytest

from haic_mj import registry
from haic_mj.api import run_into
from haic_mj.controllers.base import Observation
from haic_mj.controllers.polar import Polar
from haic_mj.metrics import CORE_COLUMNS, TAIL_COLUMNS, declared_columns, run_columns
from haic_mj.plants.unicycle import Unicycle
from haic_mj.record import ResultsWriter, read_runs
from haic_mj.scenario import load_scenario
from haic_mj.signals import Reduction, SignalSpec

FAST = 0.05  # m/s: TickingPolar counts the periods it commands more than this


class TickingPolar(Polar):
    """The polar controller with a counter: periods with |v| > FAST since reset."""

    signal_specs: ClassVar[tuple[SignalSpec, ...]] = (
        *Polar.signal_specs,
        SignalSpec("fast_steps", kind="counter", doc="periods with |v| > FAST since reset"),
    )

    def reset(self, obs: Observation) -> None:
        super().reset(obs)
        self._fast = np.zeros(self.batch, dtype=np.int64)

    def step(self, obs: Observation) -> np.ndarray:
        u = super().step(obs)
        active = np.ones(self.batch, bool) if obs.active is None else obs.active
        self._fast += active & (np.abs(u[:, 0]) > FAST)
        return u

    def signals(self) -> dict[str, np.ndarray]:
        return {**super().signals(), "fast_steps": self._fast.copy()}


class SpeedUnicycle(Unicycle):
    """The ideal unicycle reporting the speeds it was driven at, reduced per attempt."""

    diagnostic_specs: ClassVar[tuple[SignalSpec, ...]] = (
        SignalSpec("speed", unit="m/s", doc="|v| of the last period",
                   reduce=(Reduction("speed_mean", "mean"), Reduction("speed_peak", "peak"))),
        SignalSpec("turn", unit="rad/s", doc="|ω| of the last period",
                   reduce=(Reduction("turn_peak", "peak"),)),
    )  # fmt: skip

    def reset(self, pose0: np.ndarray) -> None:
        super().reset(pose0)
        B = self.pose.shape[0]
        self._diag = {"speed": np.zeros(B), "turn": np.zeros(B)}

    def apply(self, u: np.ndarray, T: float) -> None:
        super().apply(u, T)
        self._diag = {"speed": np.abs(u[:, 0]), "turn": np.abs(u[:, 1])}

    @property
    def diagnostics(self) -> dict[str, np.ndarray]:
        return {k: v.copy() for k, v in self._diag.items()}


SCENARIO = f"""
description: "declared per-attempt columns of a plugin controller and plant"
plant: {{type: "{__name__}:SpeedUnicycle"}}
dt: 0.1
controllers:
  - type: polar
  - type: "{__name__}:TickingPolar"
starts:
  type: poses
  poses: [[1.0, 1.0, 0.0], [-1.0, 0.5, 1.0], [0.3, -0.8, -2.0]]
goals: [[0, 0, 0], [0.5, 0.5, 1.5]]
laps: 2
stop: {{rule: tolerance, timeout: 12, hold: 0.5}}
record: {{enabled: true}}
"""


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    """The scenario run into a results directory, in this process."""
    tmp = tmp_path_factory.mktemp("columns")
    path = tmp / "columns.yaml"
    path.write_text(SCENARIO)
    sc = load_scenario(path)
    out = tmp / "res"
    res = run_into(ResultsWriter.create(out, sc))
    return sc, res, out


def _attempts(res, vi: int):
    """(row, periods of its attempt in the record) of every row of variant ``vi``."""
    series, runs = res.series[vi], list(res.series_runs[vi])
    name = res.scenario.variants[vi].name
    n_goals = len(res.scenario.model.goals)
    for row in (r for r in res.rows if r["variant"] == name):
        j = runs.index(row["run"])
        a = (row["lap"] - 1) * n_goals + row["goal"] - 1
        yield row, series, j, np.flatnonzero(series["attempt"][j] == a)


def test_header_is_core_builtins_then_the_scenarios_own_columns(results):
    sc, _, out = results
    header = tuple((out / "runs.csv").read_text().splitlines()[0].split(","))
    builtin = tuple(declared_columns())
    own = ("speed_mean", "speed_peak", "turn_peak", "fast_steps")  # plants first, then controllers
    assert header == CORE_COLUMNS + builtin + own + TAIL_COLUMNS == run_columns(sc)


def test_a_custom_counter_is_its_increase_over_each_attempt(results):
    _, res, out = results
    rows = read_runs(out)
    assert len(rows) == 2 * 3 * 4  # variants × runs × (2 goals × 2 laps)
    assert all(r["fast_steps"] is None for r in rows if r["controller"] == "polar")
    counted = list(_attempts(res, 1))
    assert len(counted) == 12
    for row, series, j, idx in counted:
        assert len(idx) == row["steps"]
        assert row["fast_steps"] == int(np.sum(np.abs(series["u"][j, idx, 0]) > FAST))
    assert any(row["fast_steps"] > 0 for row, *_ in counted)
    assert any(row["lap"] == 2 and row["fast_steps"] > 0 for row, *_ in counted)
    disk = {(r["run"], r["lap"], r["goal"]): r["fast_steps"] for r in rows if r["fast_steps"]}
    assert disk == {(r["run"], r["lap"], r["goal"]): r["fast_steps"]
                    for r, *_ in counted if r["fast_steps"]}  # fmt: skip
    summary = json.loads((out / "summary.json").read_text())["variants"]
    name = res.scenario.variants[1].name
    assert summary[name]["fast_steps"] == sum(r["fast_steps"] for r, *_ in counted)
    assert summary["polar"]["fast_steps"] is None
    assert summary[name]["solver_failures"] is None  # a built-in counter it does not declare


def test_plant_reductions_are_mean_and_peak_over_the_attempts_periods(results):
    _, res, _ = results
    for vi in (0, 1):
        for row, series, j, idx in _attempts(res, vi):
            # Period k's input drives the plant over period k: its diagnostics belong to k.
            v, w = np.abs(series["u"][j, idx, 0]), np.abs(series["u"][j, idx, 1])
            assert row["speed_mean"] == sum(float(x) for x in v) / len(v)
            assert row["speed_peak"] == float(v.max())
            assert row["turn_peak"] == float(w.max())
            assert row["slip_left_mean"] is None  # a built-in plant's column, not this plant's


def test_builtin_header_is_todays():
    """The header every built-in-only scenario had before the columns were declared."""
    assert run_columns() == (
        *CORE_COLUMNS,
        "slip_left_mean", "slip_left_peak", "slip_right_mean", "slip_right_peak",
        "lateral_slip_peak", "solver_failures", "steps", "status",
    )  # fmt: skip


class CountsJ(Polar):
    signal_specs: ClassVar[tuple[SignalSpec, ...]] = (SignalSpec("J", kind="counter"),)


class VectorCounter(Polar):
    signal_specs: ClassVar[tuple[SignalSpec, ...]] = (SignalSpec("n", (2,), kind="counter"),)


@pytest.mark.parametrize(
    ("cls", "message"), [(CountsJ, "is a core column"), (VectorCounter, "needs a scalar signal")]
)
def test_a_column_that_cannot_be_a_column_is_a_component_error(cls, message):
    scenario = SimpleNamespace(variants=[
        SimpleNamespace(plant=SimpleNamespace(type="unicycle"),
                        controller=f"{__name__}:{cls.__name__}"),
    ])  # fmt: skip
    with pytest.raises(registry.ComponentError, match=message):
        declared_columns(scenario)
