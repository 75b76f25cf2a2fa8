"""Tests of the deployable MPC: the paper's MPC plus a goal region (D1) and terminal cost (D2).

The contract (determinism, batch independence, declared signals) is checked for it by
tests/test_contract.py, as for every registered controller.
"""

from __future__ import annotations

import numpy as np
import pytest

from haic_mj import api
from haic_mj.controllers.base import Observation
from haic_mj.controllers.mpc import MPC, SOLVERS, STATUS_TEXT, MPCParams
from haic_mj.controllers.mpc_deployable import (
    STATUS_GOAL_REGION,
    MPCDeployable,
    MPCDeployableParams,
)
from haic_mj.registry import controller_params
from tests.conftest import unicycle_step

T = 0.1
#: The robustness suite's success rule (scenarios/robustness.yaml).
X_TOL, THETA_TOL, V_TOL, OMEGA_TOL = 0.02, 0.1, 0.01, 0.05


def drive(ctrl, z: np.ndarray, steps: int) -> tuple[np.ndarray, list, list]:
    """Close the loop around the exact unicycle. Return the final pose, inputs, signals."""
    ctrl.reset(Observation.first(z))
    inputs, signals = [], []
    for _ in range(steps):
        u = ctrl.step(Observation.first(z))
        inputs.append(u.copy())
        signals.append(ctrl.signals())
        z = unicycle_step(z, u)
    return z, inputs, signals


def test_params_are_validated():
    with pytest.raises(ValueError, match="rho_release >= rho_stop"):
        MPCDeployableParams(rho_stop=0.05, rho_release=0.01)
    with pytest.raises(ValueError, match="rho_stop must be > 0"):
        MPCDeployableParams(rho_stop=0.0)
    with pytest.raises(ValueError, match="terminal_weight"):
        MPCDeployableParams(terminal_weight=-1.0)
    with pytest.raises(ValueError, match="confirm"):
        MPCDeployableParams(confirm=0)
    with pytest.raises(ValueError, match="cost"):  # the MPC's own checks still apply
        MPCDeployableParams(cost="cubic")
    assert controller_params("mpc_deployable", {"rho_stop": 0.02}, T).rho_stop == 0.02


@pytest.mark.parametrize("solver", SOLVERS)
def test_reaches_the_goal_on_the_unicycle_and_holds_still(solver):
    """From the suite's start (goal 0.7 m away, 45° aside) it arrives and then stops dead."""
    ctrl = MPCDeployable(MPCDeployableParams(solver=solver))
    z, inputs, signals = drive(ctrl, np.array([[-0.5, -0.5, 0.0]]), 300)
    assert abs(z[0, 0]) < X_TOL and abs(z[0, 2]) < THETA_TOL
    inside = np.array([s["goal_region"][0] for s in signals])
    first = int(np.argmax(inside))
    assert inside[first:].all(), "it left the goal region again"
    assert first * T < 20.0  # measured: 4.0 s
    u_late = np.array(inputs[first + 50 :])
    assert np.array_equal(u_late, np.zeros_like(u_late))  # heading settled: u = 0 exactly
    late = signals[-1]
    assert late["solver_status"][0] == STATUS_GOAL_REGION and late["solver_iters"][0] == 0
    assert late["solver_failures"][0] == 0


def test_turns_to_the_goal_heading_inside_the_region():
    """At the goal but 0.5 rad off: no driving; after ``confirm`` observations ω = −k_θ θ."""
    p = MPCDeployableParams()
    ctrl = MPCDeployable(p)
    z, inputs, signals = drive(ctrl, np.array([[0.002, 0.0, 0.5]]), 100)
    assert all(u[0, 0] == 0.0 for u in inputs)
    assert all(u[0, 1] == 0.0 for u in inputs[: p.confirm - 1])  # not yet confirmed
    assert inputs[p.confirm - 1][0, 1] == pytest.approx(-p.k_theta * 0.5)
    assert abs(z[0, 2]) < p.theta_stop and np.array_equal(inputs[-1], np.zeros((1, 2)))
    assert all(s["goal_region"][0] for s in signals)


@pytest.mark.parametrize("solver", SOLVERS)
def test_a_push_out_of_the_region_restarts_the_mpc_but_an_outlier_does_not(solver):
    p = MPCDeployableParams(solver=solver)
    ctrl = MPCDeployable(p)
    z = np.array([[0.0, 0.0, 0.0]])
    ctrl.reset(Observation.first(z))
    ctrl.step(Observation.first(z))
    assert ctrl.signals()["goal_region"][0]
    near = np.array([[0.02, 0.0, 0.0]])  # outside rho_stop, inside rho_release: stays
    assert np.array_equal(ctrl.step(Observation.first(near)), np.zeros((1, 2)))
    far = np.array([[0.3, 0.2, 0.4]])
    for _ in range(p.confirm - 1):  # an outlier, or the first periods of a push: hold
        assert np.array_equal(ctrl.step(Observation.first(far)), np.zeros((1, 2)))
        assert ctrl.signals()["goal_region"][0]
    ctrl.step(Observation.first(z))  # the outlier is gone: still at rest, the count anew
    u = ctrl.step(Observation.first(far))
    assert ctrl.signals()["goal_region"][0] and np.array_equal(u, np.zeros((1, 2)))
    for _ in range(p.confirm - 1):  # pushed away for good: the MPC solves again
        u = ctrl.step(Observation.first(far))
    s = ctrl.signals()
    assert not s["goal_region"][0] and s["solver_ok"][0] and u[0, 0] != 0.0
    ctrl.step(Observation.first(z))  # back at the goal
    assert ctrl.signals()["goal_region"][0]
    ctrl.step(Observation(pose=near, goal_changed=np.array([True])))  # a new goal frame
    assert not ctrl.signals()["goal_region"][0]


def test_terminal_cost_is_optional():
    assert MPCDeployable(MPCDeployableParams(N=5))._terminal_cost(np.zeros(3)) is None
    with_vf = MPCDeployable(MPCDeployableParams(N=5, terminal_weight=10.0))
    vf = float(with_vf._terminal_cost(np.array([0.1, 0.2, 0.3])))
    ell_star = 0.1**4 + 10.0 * 0.2**2 + 0.3**4  # w_f ℓ*(z) with the default weights
    assert vf == pytest.approx(10.0 * ell_star)


@pytest.mark.parametrize("solver", SOLVERS)
def test_outside_the_region_it_solves_like_the_paper_mpc_with_its_params(solver):
    """Far from the goal the first input is exactly that of ``mpc`` with the same params."""
    z = np.array([[-0.5, -0.5, 0.0], [0.8, 0.3, 2.0]])
    dep = MPCDeployable(MPCDeployableParams(N=10, solver=solver))
    ref = MPC(MPCParams(N=10, solver=solver))
    for c in (dep, ref):
        c.reset(Observation.first(z))
    assert np.array_equal(dep.step(Observation.first(z)), ref.step(Observation.first(z)))


@pytest.mark.parametrize("solver", SOLVERS)
def test_reaches_the_nominal_goal_on_mujoco_cody(tmp_path, solver):
    """The robustness suite's nominal cell, one seed: success, where ``mpc`` has 0 %."""
    scenario = api.load(
        "robustness",
        [f"controllers=[{{type: mpc_deployable, params: {{solver: {solver}}}}}]",
         "suite={nominal: {none: []}}", "repeats=1", "stop.timeout=30", "report.primary=null"],
    )  # fmt: skip
    res = api.run(scenario, out=tmp_path / "results", workers=1)
    (row,) = res.runs
    assert row["reached"], row
    assert abs(row["x_end"]) < X_TOL and abs(row["theta_end"]) < THETA_TOL
    assert row["solver_failures"] == 0


def test_a_failed_solve_outside_the_region_names_the_solver():
    ctrl = MPCDeployable(MPCDeployableParams(solver="fatrop", max_iter=1))
    z = np.array([[-0.5, -0.5, 0.0]])
    ctrl.reset(Observation.first(z))
    assert np.array_equal(ctrl.step(Observation.first(z)), np.zeros((1, 2)))  # no plan: u = 0
    s = ctrl.signals()
    assert not s["solver_ok"][0] and s["solver_failures"][0] == 1
    assert STATUS_TEXT[int(s["solver_status"][0])] == "fatrop: MaxIterExceeded"
