"""Tests of the Worthmann et al. (2016) MPC baseline, closed around an exact unicycle."""

from __future__ import annotations

import numpy as np
import pytest

from haic_mj.controllers.base import Observation
from haic_mj.controllers.mpc import (
    MPC,
    SOLVERS,
    STATUS_BAD_OBSERVATION,
    STATUS_CODES,
    STATUS_TEXT,
    MPCParams,
    discrete_model,
)
from haic_mj.frames import wrap_angle
from haic_mj.registry import controller_params
from tests.conftest import converged, unicycle_step
from tests.test_scenario_errors import assert_one_line_exit_2

T = 0.1
#: Every behaviour test runs with each NLP solver: each must give the same closed loop.
each_solver = pytest.mark.parametrize("solver", SOLVERS)


def sweep_starts(phi_deg) -> np.ndarray:
    """Thesis (4-1): z0 = [cos φ, sin φ, φ]."""
    phi = np.deg2rad(np.asarray(phi_deg, dtype=float))
    return np.stack([np.cos(phi), np.sin(phi), wrap_angle(phi)], axis=1)


def close_loop(ctrl, z0: np.ndarray, t_max: float = 60.0):
    """Run until every run has converged (or t_max). Return (t_conv, final z, last u)."""
    z = z0.copy()
    ctrl.reset(Observation.first(z))
    t_conv = np.full(len(z), np.nan)
    for k in range(round(t_max / T)):
        u = ctrl.step(Observation.first(z))
        assert np.all(np.isfinite(u))
        t_conv[np.isnan(t_conv) & converged(z, u)] = k * T
        if not np.isnan(t_conv).any():
            break
        z = unicycle_step(z, u)
    return t_conv, z, u


# -- model and parameters -----------------------------------------------------------
def test_discrete_model_is_the_exact_step_and_rk4_is_close():
    rng = np.random.default_rng(0)
    z = rng.uniform(-2, 2, (20, 3))
    u = np.column_stack([rng.uniform(-1, 1, 20), rng.uniform(-2, 2, 20)])
    u[0, 1] = 0.0  # straight line: the sinc branch at ω = 0
    exact, rk4 = discrete_model(T, "exact"), discrete_model(T, "rk4")
    ref = unicycle_step(z, u)
    for i in range(len(z)):
        zn = np.asarray(exact(z[i], u[i])).ravel()
        assert zn[:2] == pytest.approx(ref[i, :2], abs=1e-12)
        assert wrap_angle(zn[2] - ref[i, 2]) == pytest.approx(0.0, abs=1e-12)
        assert np.asarray(rk4(z[i], u[i])).ravel()[:2] == pytest.approx(ref[i, :2], abs=1e-6)


def test_params_are_validated():
    with pytest.raises(ValueError, match="horizon: unknown parameter"):
        controller_params("mpc", {"horizon": 10}, 0.1)
    with pytest.raises(ValueError, match="cost"):
        MPCParams(cost="cubic")
    with pytest.raises(ValueError, match="N must be a positive int"):
        MPCParams(N=0)
    with pytest.raises(ValueError, match="v_max"):
        MPCParams(v_max=-1.0)
    assert MPCParams(cost="quadratic", N=10).N == 10
    with pytest.raises(ValueError, match=r"solver must be one of \('ipopt', 'fatrop'\)"):
        MPCParams(solver="snopt")
    assert MPCParams().solver == "ipopt"  # the default every shipped result used


def test_an_unknown_solver_is_one_line_at_its_key(tmp_path):
    text = "description: x\ncontrollers:\n  - type: mpc\n    params: {solver: snopt}\n"
    text += "starts: {type: poses, poses: [[0, 1, 0]]}\n"
    where, what = ":4: controllers[0].params.solver:", "one of ('ipopt', 'fatrop'), got 'snopt'"
    assert_one_line_exit_2(tmp_path, "unknown_solver", text, where, what)


# -- behaviour ----------------------------------------------------------------------
@each_solver
@pytest.mark.parametrize(("z0", "sign"), [([-1.0, 0.0, 0.0], 1.0), ([1.0, 0.0, 0.0], -1.0)])
def test_plans_a_straight_drive_on_the_x_axis(z0, sign, solver):
    """On the x axis, heading along it, the optimum drives straight, forwards or backwards."""
    ctrl = MPC(MPCParams(solver=solver))
    z = np.array([z0])
    ctrl.reset(Observation.first(z))
    u = ctrl.step(Observation.first(z))
    plan = ctrl.plan()
    assert ctrl.signals()["solver_ok"][0]
    assert sign * u[0, 0] > 0.1  # towards the goal
    assert np.abs(plan["inputs"][0, :, 1]).max() < 1e-6  # ω ≈ 0 all along the plan
    assert np.abs(plan["states"][0, :, 1:]).max() < 1e-6  # y and θ stay 0
    assert np.all(sign * np.diff(plan["states"][0, :, 0]) >= -1e-9)  # x heads to 0
    assert abs(plan["states"][0, -1, 0]) < abs(z0[0])


def test_forced_solver_failure_is_counted_and_the_run_survives():
    ctrl = MPC(MPCParams(max_iter=1))
    z = sweep_starts([45.0, 90.0])
    ctrl.reset(Observation.first(z))
    for k in range(1, 6):
        u = ctrl.step(Observation.first(z))
        s = ctrl.signals()
        assert np.all(np.isfinite(u))
        assert np.array_equal(u, np.zeros((2, 2)))  # no plan ever: u = 0
        assert not s["solver_ok"].any()
        assert np.all(s["solver_status"] == STATUS_CODES["Maximum_Iterations_Exceeded"])
        assert np.all(s["solver_iters"] == 1)
        assert np.all(s["solver_failures"] == k)
        assert np.all(np.isnan(s["cost"]))
        z = unicycle_step(z, u)


@pytest.mark.parametrize(
    ("solver", "text"),
    [("ipopt", "ipopt: Maximum_Iterations_Exceeded"), ("fatrop", "fatrop: MaxIterExceeded")],
)
def test_a_failed_solve_says_which_solver_and_why(solver, text):
    ctrl = MPC(MPCParams(max_iter=1, solver=solver))
    z = sweep_starts([45.0])
    ctrl.reset(Observation.first(z))
    ctrl.step(Observation.first(z))
    s = ctrl.signals()
    assert not s["solver_ok"][0] and s["solver_failures"][0] == 1
    assert STATUS_TEXT[int(s["solver_status"][0])] == text


@each_solver
def test_a_failed_step_falls_back_on_the_shifted_plan(solver):
    ctrl = MPC(MPCParams(solver=solver))
    z = sweep_starts([45.0, 90.0])
    ctrl.reset(Observation.first(z))
    ctrl.step(Observation.first(z))
    planned = ctrl.plan()["inputs"].copy()
    z = unicycle_step(z, planned[:, 0])
    bad = z.copy()
    bad[0, 0] = np.nan  # a dropped observation for run 0 only
    u = ctrl.step(Observation.first(bad))
    s = ctrl.signals()
    assert s["solver_status"][0] == STATUS_BAD_OBSERVATION
    assert list(s["solver_ok"]) == [False, True]
    assert list(s["solver_failures"]) == [1, 0]
    # The second input of the old plan, clipped to the bounds as every applied input is.
    u_max = np.array([ctrl.params.v_max, ctrl.params.omega_max])
    assert np.array_equal(u[0], np.clip(planned[0, 1], -u_max, u_max))
    z = unicycle_step(z, u)
    ctrl.step(Observation.first(z))  # it recovers at the next good observation
    s = ctrl.signals()
    assert s["solver_ok"].all()
    assert list(s["solver_failures"]) == [1, 0]


@each_solver
def test_runs_are_independent_of_the_batch(solver):
    """Each run keeps its own warm start: a run's inputs do not depend on its neighbours."""
    z_pair = sweep_starts([30.0, 150.0])
    pair, solo = MPC(MPCParams(solver=solver)), MPC(MPCParams(solver=solver))
    pair.reset(Observation.first(z_pair))
    solo.reset(Observation.first(z_pair[1:]))
    for _ in range(10):
        u_pair = pair.step(Observation.first(z_pair))
        u_solo = solo.step(Observation.first(z_pair[1:]))
        assert np.array_equal(u_pair[1:], u_solo)
        z_pair = unicycle_step(z_pair, u_pair)


@each_solver
def test_signals_have_the_declared_names_and_shapes(solver):
    ctrl = MPC(MPCParams(N=5, solver=solver))
    z = sweep_starts([0.0, 60.0, 120.0])
    ctrl.reset(Observation.first(z))
    ctrl.step(Observation.first(z))
    s = ctrl.signals()
    assert tuple(s) == tuple(spec.name for spec in MPC.signal_specs)
    assert all(a.shape == (3,) for a in s.values())
    assert s["solver_ok"].dtype == bool and s["solver_iters"].dtype.kind == "i"


@each_solver
def test_converges_from_the_thesis_sweep_starts(solver):
    """φ = 0, 45, 90, 135, 180° by the thesis' rule well inside 60 s, with no failure."""
    ctrl = MPC(MPCParams(solver=solver))
    t_conv, z, _ = close_loop(ctrl, sweep_starts([0.0, 45.0, 90.0, 135.0, 180.0]))
    assert not np.isnan(t_conv).any(), t_conv
    assert t_conv.max() < 20.0, t_conv  # measured: 5.7, 7.4, 8.0, 8.2, 9.2 s
    assert ctrl.signals()["solver_failures"].sum() == 0
    assert np.abs(z[:, 1]).max() < 1e-4  # the quartic cost also removes y


@each_solver
def test_quadratic_cost_stalls_with_a_sideways_offset(solver):
    """The paper's point: a quadratic stage cost does not stabilise y without terminal terms."""
    t_conv, z, _ = close_loop(MPC(MPCParams(cost="quadratic", solver=solver)), sweep_starts([90.0]))
    assert not np.isnan(t_conv).any()  # converged by the thesis' rule, which ignores y
    assert abs(z[0, 1]) > 1e-2  # measured: 2.6 cm left over


@pytest.mark.slow
@each_solver
def test_converges_on_a_denser_sweep(solver):
    ctrl = MPC(MPCParams(solver=solver))
    t_conv, _, _ = close_loop(ctrl, sweep_starts(np.arange(0.0, 180.1, 7.5)))
    assert not np.isnan(t_conv).any(), t_conv
    assert ctrl.signals()["solver_failures"].sum() == 0


def test_the_paper_mpc_has_no_terminal_cost():
    """(M1) as published: the terminal-cost hook (used by mpc_deployable) adds nothing."""
    assert MPC(MPCParams(N=5))._terminal_cost(np.zeros(3)) is None


def test_fatrop_finds_the_optimum_ipopt_finds():
    """Same NLP, other solver: the same plan (to the tolerance) and the same optimal value."""
    z = sweep_starts([30.0, 120.0])
    plans = []
    for solver in SOLVERS:
        ctrl = MPC(MPCParams(solver=solver))
        ctrl.reset(Observation.first(z))
        for _ in range(5):  # warm-started steps too
            ctrl.step(Observation.first(z))
        plans.append((ctrl.plan()["inputs"], ctrl.signals()["cost"]))
    (u_ip, v_ip), (u_fa, v_fa) = plans
    assert np.abs(u_ip - u_fa).max() < 1e-5  # measured: 2e-6 (both stop at tol = 1e-8)
    assert v_fa == pytest.approx(v_ip, rel=1e-6)
