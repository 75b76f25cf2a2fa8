"""Nonlinear MPC for point stabilisation of the unicycle, without terminal ingredients.

The baseline the thesis compares HAIC against (§4-1, Figure 4-2): K. Worthmann,
M. W. Mehrez, M. Zanon, G. K. I. Mann, R. G. Gosine and M. Diehl, "Model predictive
control of nonholonomic mobile robots without stabilizing constraints and costs",
IEEE Trans. Control Syst. Technol. 24(4):1394–1406, 2016 (the thesis' [23]).

Every control period the controller solves, for each run separately,

    min_{u_0..u_{N-1}}  Σ_{k=0}^{N-1} ℓ(z_k, u_k)                                  (M1)
    s.t.  z_0 = z(t),   z_{k+1} = F_T(z_k, u_k),   |v_k| ≤ v_max,  |ω_k| ≤ ω_max

and applies ``u_0`` over the next period. There is no terminal cost and no terminal
constraint: the point of the paper is that the *stage cost* alone makes the closed loop
asymptotically stable for a long enough horizon, provided it is shaped to the
nonholonomy. With ``cost="worthmann"``

    ℓ(z, u) = q_x x⁴ + q_y y² + q_θ θ⁴ + r_v v⁴ + r_ω ω⁴                           (M2)

(quartic in x, θ and the inputs, quadratic in y). A sideways offset y can only be
removed by turning by ~√|y| and driving ~√|y|; a quadratic penalty on x, θ, v, ω makes
that manoeuvre cost ~|y| ≫ y², so a finite-horizon optimum rather sits still. With the
quartic terms every part of the manoeuvre costs ~y², like the y term itself.
``cost="quadratic"`` is the plain ``q_x x² + q_y y² + q_θ θ² + r_v v² + r_ω ω²`` (M3),
kept for comparison: it stalls with a sideways offset (measured from the sweep starts
φ = 45°…180° with the default weights: |y| ≈ 2.3–2.7 cm left; the worthmann cost leaves
|y| < 1e-6). The thesis' convergence rule ignores y, so both count as converged there.

Transcription: multiple shooting, decision vector ``w = [z_0..z_N, u_0..u_{N-1}]``,
constraints ``g = [z_0 − z(t), z_{k+1} − F_T(z_k, u_k)]``. By default ``F_T`` is the exact
zero-order-hold step of the unicycle (u held over one period, which is what the runner
does). With ``a = ωT/2``:

    x⁺ = x + vT·sinc(a)·cos(θ + a),  y⁺ = y + vT·sinc(a)·sin(θ + a),  θ⁺ = θ + ωT   (M4)

(``sinc(a) = sin(a)/a``, its Taylor series for |a| < 1e-3 so it and its derivatives stay
finite at ω = 0). ``discretisation="rk4"`` uses one classical RK4 step instead. The NLP
is built once per controller and solved with CasADi ``nlpsol``: IPOPT by default, or
fatrop (``solver="fatrop"``), an interior-point method that exploits the stage
structure. fatrop finds it itself (``structure_detection: auto``): for it, and only for
it, w is ordered stage by stage, ``[z_0, u_0, z_1, u_1, …, z_N]``. The solve is
warm-started from the shifted previous solution: primal always, dual too (by default)
where the solver takes it, which IPOPT does and fatrop does not (it computes its
equality multipliers itself). θ is not
wrapped inside the NLP, because the cost (M2) is not periodic. The observation's θ is
wrapped to (−π, π] and the warm start is moved by a multiple of 2π to match it.

Objective scaling: the objective is multiplied by ``1/max(ℓ*(z(t)), 1e-12)``, where
``ℓ*(z) = min_u ℓ(z, u)`` is the state part of ℓ. The minimiser stays the same, but the
objective becomes O(1): the paper's analysis bounds the optimal value by ``γ ℓ*(z)``, so
the scaled optimum lies in [1, γ]. Without the scaling, IPOPT's absolute tolerances stop
it at once near the origin, where ℓ ~ |z|⁴ ~ 1e-12, and the closed loop stalls. Measured
from z0 = [1, 0, 0]: still not converged after 60 s, with a median of 0 IPOPT
iterations per step.

Solver failures are never silent. Each step records, per run, whether the solver returned
an acceptable solution, its iteration count and its return status, as a code that names
the solver and its reason (:data:`STATUS_TEXT`). A failed solve applies
the shifted previous plan instead (zero input once that is used up, or when there is
none). The applied input is clipped to the bounds, because an interior-point solver's bound
relaxation (IPOPT's 1e-8) can overshoot them by a hair.

Signals (after each :meth:`MPC.step`, leading axis B):

================  ===============================================  ======  ==========
name              meaning                                          unit    source
================  ===============================================  ======  ==========
solver_ok         the solve succeeded (status in :data:`OK_CODES`)  bool    —
solver_iters      solver iterations of this step's solve           —       —
solver_status     return status code, see :data:`STATUS_TEXT`      —       —
solver_failures   cumulative count of failed solves since reset    —       —
cost              optimal value V_N(z(t)) of (M1), unscaled;       —       (M1), (M2)
                  ``nan`` after a failed solve
================  ===============================================  ======  ==========

The applied input ``u = u_0`` is recorded by the runner itself; the whole predicted
trajectory of the last step is available from :meth:`MPC.plan`. In the first period
after a goal switch (``Observation.goal_changed``) the run's warm start is dropped,
because the frame it was expressed in has jumped, and the solve starts cold.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, ClassVar

import casadi as ca
import numpy as np
from pydantic import Field

from haic_mj.controllers.base import Controller, Observation, checked_pose
from haic_mj.params import (
    PRECISION_MAX,
    SPEED_MAX,
    THRESHOLD_MAX,
    ControllerParams,
    Flag,
    Real,
    in_range,
    rule,
)
from haic_mj.signals import Panel, SignalSpec

#: IPOPT return status → the small integer recorded in ``solver_status``.
#: Other codes: :data:`STATUS_NOT_SOLVED` (−1, after :meth:`MPC.reset`),
#: :data:`STATUS_OTHER` (10, any other IPOPT status), :data:`STATUS_EXCEPTION` (11,
#: CasADi's evaluation of the solver failed), :data:`STATUS_BAD_OBSERVATION` (12, the
#: observed pose was not finite, so no solve was attempted); fatrop's: :data:`FATROP_FLAGS`.
STATUS_CODES: dict[str, int] = {
    "Solve_Succeeded": 0,
    "Solved_To_Acceptable_Level": 1,
    "Maximum_Iterations_Exceeded": 2,
    "Maximum_CpuTime_Exceeded": 3,
    "Maximum_WallTime_Exceeded": 3,
    "Infeasible_Problem_Detected": 4,
    "Restoration_Failed": 5,
    "Search_Direction_Becomes_Too_Small": 6,
    "Diverging_Iterates": 7,
    "Invalid_Number_Detected": 8,
    "Error_In_Step_Computation": 9,
}
STATUS_NOT_SOLVED = -1
STATUS_OTHER = 10
STATUS_EXCEPTION = 11
STATUS_BAD_OBSERVATION = 12
#: fatrop's return flag (``fatrop::IpSolverReturnFlag``, by position) → its name; the
#: status recorded is ``FATROP_BASE + flag``.
FATROP_FLAGS = (
    "Success",
    "MaxIterExceeded",
    "StopAtAcceptablePoint",
    "LocalInfeasibility",
    "LineSearchFailed",
    "ErrorInStepComputation",
    "Unknown",
)
FATROP_BASE = 20
#: Codes that count as a successful solve: solved, or stopped at an acceptable point.
OK_CODES = frozenset({0, 1, FATROP_BASE, FATROP_BASE + 2})
#: Every code → what it says, naming the solver: ``"fatrop: MaxIterExceeded"``.
STATUS_TEXT: dict[int, str] = {
    **{c: f"ipopt: {name}" for name, c in reversed(STATUS_CODES.items())},
    **{FATROP_BASE + i: f"fatrop: {name}" for i, name in enumerate(FATROP_FLAGS)},
    STATUS_NOT_SOLVED: "not solved yet",
    STATUS_OTHER: "ipopt: another return status",
    STATUS_EXCEPTION: "CasADi's evaluation of the solver failed",
    STATUS_BAD_OBSERVATION: "observed pose not finite: not solved",
}
#: The NLP solvers ``MPCParams.solver`` may name (docs/mpc-deployable.md, "Solvers").
SOLVERS = ("ipopt", "fatrop")

_COSTS = ("worthmann", "quadratic")
_DISCRETISATIONS = ("exact", "rk4")
#: Lower bound on ℓ*(z) in the objective scale, so the scale stays finite at z = 0.
_SCALE_FLOOR = 1e-12


#: Longest horizon N (steps) and most IPOPT iterations per solve.
N_MAX, MAX_ITER_MAX = 1000, 100_000

_POSITIVE = rule(
    lambda x: math.isfinite(x) and x > 0,
    "MPCParams.{name} must be a finite number > 0, got {value!r}",
)
_NON_NEGATIVE = rule(
    lambda x: math.isfinite(x) and x >= 0,
    "MPCParams.{name} must be a finite number >= 0, got {value!r}",
)
#: A count (horizon, iterations): a positive int; its ``in_range`` gives the most.
Count = Annotated[
    int, rule(lambda n: n >= 1, "MPCParams.{name} must be a positive int, got {value!r}")
]
#: A state weight of the cost, > 0; an input weight, >= 0; a bound on |v| or |ω|.
StateWeight = Annotated[Real, _POSITIVE, in_range(0.0, PRECISION_MAX)]
InputWeight = Annotated[Real, _NON_NEGATIVE, in_range(0.0, PRECISION_MAX)]
SpeedLimit = Annotated[Real, _POSITIVE, in_range(0.0, SPEED_MAX, low_open=True)]


def _one_of(choices: tuple[str, ...]) -> Any:
    return rule(
        lambda v: v in choices, f"MPCParams.{{name}} must be one of {choices}, got {{value!r}}"
    )


class MPCParams(ControllerParams):
    """Hyperparameters of :class:`MPC`.

    Where the defaults come from: P means the paper's formulation. C means chosen here,
    by closed-loop runs on the thesis sweep z0 = [cos φ, sin φ, φ] with the exact
    unicycle, T = 0.1 s and the thesis' convergence rule. The paper's own weights and
    horizon could not be checked here, so none of the numbers below claims to be
    the paper's.

    Attributes:
        cost: ``"worthmann"`` (M2, P) or ``"quadratic"`` (M3, for comparison).
        N: prediction horizon in steps (C). With the default weights, φ ∈ {0, 45, 90,
            135, 180}° converge in [5.9, 12.6, 14.1, 13.1, 14.1] s with N = 5, in
            [5.7, 7.7, 9.0, 8.9, 10.0] s with N = 10, and in [5.7, 7.4, 8.0–8.1, 8.2, 9.2] s
            with N = 15, 20 or 30. N = 20 (a 2 s look-ahead) is past the point where a
            longer horizon stops helping, at about 2 ms per solve.
        T: sampling time of the model, in s. It must equal the runner's control period
            (0.1 s, thesis §4).
        q_x, q_y, q_theta: state weights of (M2)/(M3) (C: 1, 10, 1). With q_y = 1 the
            y offset, which the other terms make cost ~y² anyway, decays slowly. The
            closed loop then converges in about 50 s (φ = 45°…180°, r = 1), against
            12–14 s with q_y = 10 and 11–13 s with q_y = 100.
        r_v, r_omega: input weights (C: 0.1). They set how fast the loop may go: with
            q_y = 10, converging from φ = 0…180° takes 9.2–13.7 s at r = 1, 5.7–9.2 s at
            r = 0.1 and 3.9–7.2 s at r = 0.01.
        v_max, omega_max: input bounds |v| ≤ v_max (m/s) and |ω| ≤ ω_max (rad/s). C: 0.6 m/s
            and π/4 rad/s, the Pioneer 3-AT limits of the Mehrez et al. experiments
            with this MPC (recalled, not checked against the paper here).
        discretisation: ``"exact"`` ZOH step (M4) or one ``"rk4"`` step per period. They
            give the same convergence times at T = 0.1 s.
        scale_objective: multiply the objective by 1/ℓ*(z(t)) (module docstring). Without
            it the quartic cost stalls near the origin.
        dual_warm_start: also warm-start IPOPT's multipliers from the shifted previous
            solution (``warm_start_init_point``, ``mu_init = 1e-3``). The primal warm
            start is always on. Measured on the five sweep starts: median 5 IPOPT
            iterations (worst 25) with it, 6 (worst 14) without it, and the same
            closed loop. fatrop takes no dual guess: for it this changes nothing.
        max_iter: IPOPT's iteration limit per solve. Hitting it counts as a failure.
        tol: the solver's convergence tolerance (IPOPT's default, 1e-8).
        solver: the NLP solver, one of :data:`SOLVERS`: ``"ipopt"`` (the default, which
            every shipped result used) or ``"fatrop"`` (the same optimum, about 3× less
            time per step, docs/mpc-deployable.md, "Solvers"). fatrop keeps its own
            ``mu_init`` (0.1): with IPOPT's 1e-3 one step of the benchmark trajectory
            found another local optimum (|Δu| = 0.14), with 0.1 none (|Δu| < 1e-6).
    """

    cost: Annotated[str, _one_of(_COSTS)] = "worthmann"
    N: Annotated[Count, in_range(1, N_MAX)] = Field(20, json_schema_extra={"unit": "steps"})
    q_x: StateWeight = 1.0
    q_y: StateWeight = 10.0
    q_theta: StateWeight = 1.0
    r_v: InputWeight = 0.1
    r_omega: InputWeight = 0.1
    v_max: SpeedLimit = Field(0.6, json_schema_extra={"unit": "m/s"})
    omega_max: SpeedLimit = Field(math.pi / 4, json_schema_extra={"unit": "rad/s"})
    discretisation: Annotated[str, _one_of(_DISCRETISATIONS)] = "exact"
    scale_objective: Flag = True
    dual_warm_start: Flag = True
    max_iter: Annotated[Count, in_range(1, MAX_ITER_MAX)] = Field(
        200, json_schema_extra={"unit": "iterations"}
    )
    tol: Annotated[Real, _POSITIVE, in_range(0.0, THRESHOLD_MAX, low_open=True)] = Field(
        1e-8, json_schema_extra={"unit": "—"}
    )
    solver: Annotated[str, _one_of(SOLVERS)] = "ipopt"


def _sinc(a: ca.SX) -> ca.SX:
    """sin(a)/a, with its Taylor series near 0 so value and derivatives stay finite."""
    return ca.if_else(ca.fabs(a) < 1e-3, 1 - a**2 / 6 + a**4 / 120, ca.sin(a) / a)


def _unicycle(z: ca.SX, u: ca.SX) -> ca.SX:
    """Continuous unicycle (2-2): ż = [v cosθ, v sinθ, ω]."""
    return ca.vertcat(u[0] * ca.cos(z[2]), u[0] * ca.sin(z[2]), u[1])


def discrete_model(T: float, method: str = "exact") -> ca.Function:
    """Build the one-period model ``F_T(z, u)`` used in the shooting constraints.

    Args:
        T: period in s over which u is held.
        method: ``"exact"`` (M4) or ``"rk4"``.

    Returns:
        A CasADi function ``F(z[3], u[2]) -> z⁺[3]``.
    """
    z = ca.SX.sym("z", 3)
    u = ca.SX.sym("u", 2)
    if method == "exact":
        a = u[1] * T / 2
        d = u[0] * T * _sinc(a)
        zn = ca.vertcat(
            z[0] + d * ca.cos(z[2] + a),
            z[1] + d * ca.sin(z[2] + a),
            z[2] + u[1] * T,
        )
    elif method == "rk4":
        k1 = _unicycle(z, u)
        k2 = _unicycle(z + T / 2 * k1, u)
        k3 = _unicycle(z + T / 2 * k2, u)
        k4 = _unicycle(z + T * k3, u)
        zn = z + T / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    else:
        raise ValueError(f"unknown discretisation {method!r}; allowed: {_DISCRETISATIONS}")
    return ca.Function("F", [z, u], [zn], ["z", "u"], ["z_next"])


def _stage_cost(p: MPCParams, z: ca.SX, u: ca.SX) -> tuple[ca.SX, ca.SX]:
    """Return ``(ℓ(z, u), ℓ*(z))`` for the chosen cost, (M2) or (M3)."""
    e = 4 if p.cost == "worthmann" else 2
    state = p.q_x * z[0] ** e + p.q_y * z[1] ** 2 + p.q_theta * z[2] ** e
    return state + p.r_v * u[0] ** e + p.r_omega * u[1] ** e, state


def _bound(f: ca.Function) -> tuple[Any, Any, dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Bind numpy arrays to ``f``'s inputs and outputs, by name, for ``evaluate()``.

    Returns ``(buffer, evaluate, inputs, outputs)``; the caller keeps all four alive, as
    ``evaluate`` reads and writes them through pointers. Evaluating through the buffer
    skips CasADi's conversion of Python arguments and results, measured at about
    75 µs per call, and 3 × 40 µs to read a solution's vectors back.
    """
    buffer, evaluate = f.buffer()
    ins = {name: np.zeros(f.nnz_in(i)) for i, name in enumerate(f.name_in())}
    outs = {name: np.zeros(f.nnz_out(i)) for i, name in enumerate(f.name_out())}
    # The wheel's stubs ask for a size as well, which the binding itself refuses.
    for i, a in enumerate(ins.values()):
        buffer.set_arg(i, a.data)  # type: ignore[call-arg]
    for i, a in enumerate(outs.values()):
        buffer.set_res(i, a.data)  # type: ignore[call-arg]
    return buffer, evaluate, ins, outs


def _status_code(solver: str, stats: dict[str, Any]) -> int:
    """The ``solver_status`` code of a finished solve, from the solver's own stats."""
    status = stats.get("return_status")
    if solver == "fatrop":  # its return flag, an int (FATROP_FLAGS)
        flag = status if isinstance(status, int) and 0 <= status < len(FATROP_FLAGS) else -1
        return FATROP_BASE + (flag % len(FATROP_FLAGS))
    return STATUS_CODES.get(str(status), STATUS_OTHER)


def _stage_order(N: int) -> np.ndarray:
    """Indices that take ``w = [z_0..z_N, u_0..u_{N-1}]`` to ``[z_0, u_0, …, z_N]``."""
    nz = 3 * (N + 1)
    stages = [np.r_[3 * k : 3 * k + 3, nz + 2 * k : nz + 2 * k + 2] for k in range(N)]
    return np.concatenate([*stages, np.arange(3 * N, nz)])


def _solver_options(p: MPCParams, ng: int) -> dict[str, Any]:
    """The ``nlpsol`` options of ``p.solver``, with its iteration limit and tolerance."""
    if p.solver == "fatrop":
        return {
            "print_time": False,
            "structure_detection": "auto",
            "equality": [True] * ng,  # every constraint of (M1) is an equality
            "fatrop": {"print_level": 0, "max_iter": p.max_iter, "tol": p.tol},
        }
    opts: dict[str, Any] = {
        "print_time": False,
        "ipopt.print_level": 0,
        "ipopt.sb": "yes",
        "ipopt.max_iter": p.max_iter,
        "ipopt.tol": p.tol,
    }
    if p.dual_warm_start:
        opts.update(
            {
                "ipopt.warm_start_init_point": "yes",
                "ipopt.warm_start_bound_push": 1e-9,
                "ipopt.warm_start_mult_bound_push": 1e-9,
                "ipopt.mu_init": 1e-3,
            }
        )
    return opts


class MPC(Controller):
    """Batched nonlinear MPC (Worthmann et al. 2016) with one warm start per run.

    The NLP and its solver instance are built once, in the constructor, and shared by all
    runs. The runs are solved one after another and each keeps its own warm start, so a
    run's inputs do not depend on the other runs in the batch. The batch size B is
    taken from the observation passed to :meth:`reset`.

    Args:
        params: the frozen hyperparameters (defaults: :class:`MPCParams`).
    """

    Params: ClassVar[type[MPCParams]] = MPCParams
    #: The runs are solved one after another: big batches buy nothing.
    batched: ClassVar[bool] = False
    signal_specs: ClassVar[tuple[SignalSpec, ...]] = (
        SignalSpec("solver_ok", group="solver", doc="the solve succeeded (status in OK_CODES)"),
        SignalSpec("solver_iters", group="solver", doc="solver iterations of this step's solve"),
        SignalSpec("solver_status", group="solver",
                   doc="return status; STATUS_TEXT names the solver and its reason"),
        SignalSpec("solver_failures", kind="counter", group="solver",
                   doc="failed solves since reset; runs.csv counts them per attempt"),
        SignalSpec("cost", group="cost_mpc", labels=("V_N",),
                   doc="optimal value V_N(z(t)) of (M1), nan after a failed solve"),
    )  # fmt: skip
    panels: ClassVar[tuple[Panel, ...]] = (
        Panel("solver", "NLP solver status per step (IPOPT or fatrop: params.solver)"),
        Panel("cost_mpc", "MPC optimal value V_N — (M1)"),
    )

    def __init__(self, params: MPCParams | None = None) -> None:
        self.params = p = params if params is not None else MPCParams()
        self.batch = 0
        N = p.N
        F = discrete_model(p.T, p.discretisation)

        Z = ca.SX.sym("Z", 3, N + 1)
        U = ca.SX.sym("U", 2, N)
        P = ca.SX.sym("P", 4)  # z(t) and the objective scale
        zs, us = ca.SX.sym("zs", 3), ca.SX.sym("us", 2)
        ell, ell_star = _stage_cost(p, zs, us)
        ell_f = ca.Function("ell", [zs, us], [ell])
        self._ell_star = ca.Function("ell_star", [zs], [ell_star], ["z"], ["ell_star"])
        J: ca.SX | int = 0
        g = [Z[:, 0] - P[:3]]
        for k in range(N):
            J += ell_f(Z[:, k], U[:, k])
            g.append(Z[:, k + 1] - F(Z[:, k], U[:, k]))
        terminal = self._terminal_cost(Z[:, N])
        if terminal is not None:  # none here: (M1) has no terminal cost
            J += terminal
        # vec stacks columns (z_0, z_1, …, then u_0, u_1, …): a row-major reshape to
        # (N+1, 3) and (N, 2) reads the blocks back. fatrop gets the same entries stage
        # by stage: w = w_vec[order], and w_vec = w[argsort(order)].
        w = ca.vertcat(ca.vec(Z), ca.vec(U))
        self._nz = 3 * (N + 1)
        self._order = _stage_order(N) if p.solver == "fatrop" else np.arange(self._nz + 2 * N)
        self._unorder = np.argsort(self._order)
        if p.solver == "fatrop":
            w = w[self._order.tolist()]
        nlp = {"x": w, "f": P[3] * J, "g": ca.vertcat(*g), "p": P}
        self._solver = ca.nlpsol("mpc", p.solver, nlp, _solver_options(p, 3 * (N + 1)))
        self._u_max = np.array([p.v_max, p.omega_max])
        ub = np.tile(self._u_max, N)
        self._buffer, self._evaluate, self._args, self._out = _bound(self._solver)
        self._args["lbx"][:] = np.concatenate([np.full(self._nz, -np.inf), -ub])[self._order]
        self._args["ubx"][:] = np.concatenate([np.full(self._nz, np.inf), ub])[self._order]
        # lbg = ubg = 0: every constraint is an equality; their arrays stay zero.
        self._ell_buffer, self._ell_eval, self._ell_in, self._ell_out = _bound(self._ell_star)

    def _terminal_cost(self, z_N: ca.SX) -> ca.SX | None:
        """A terminal cost V_f(z_N) added to (M1); None: the paper's MPC has none.

        A hook for variants of this MPC (controllers/mpc_deployable.py); returning None
        leaves the NLP, and so every result, exactly as (M1).
        """
        return None

    # -- contract -------------------------------------------------------------------
    def reset(self, obs: Observation) -> None:
        """Take B from ``obs``, forget all plans and warm starts, and zero the counters."""
        pose = checked_pose(obs)
        self.batch = B = pose.shape[0]
        N = self.params.N
        self._Zp = np.repeat(np.nan_to_num(pose)[:, None, :], N + 1, axis=1)  # (B, N+1, 3)
        self._Up = np.zeros((B, N, 2))  # (B, N, 2) plan inputs
        self._lam_g = np.zeros((B, 3 * (N + 1)))
        self._lam_x = np.zeros((B, self._nz + 2 * N))
        self._has_plan = np.zeros(B, dtype=bool)
        self._dual_ok = np.zeros(B, dtype=bool)
        self._ok = np.zeros(B, dtype=bool)
        self._iters = np.zeros(B, dtype=int)
        self._status = np.full(B, STATUS_NOT_SOLVED, dtype=int)
        self._failures = np.zeros(B, dtype=int)
        self._cost = np.full(B, np.nan)
        self._u = np.zeros((B, 2))

    def step(self, obs: Observation) -> np.ndarray:
        """Solve (M1) for every run from its observed pose and return ``u = (v, ω)``, (B, 2)."""
        pose = checked_pose(obs, self.batch)
        changed = np.asarray(obs.goal_changed, dtype=bool).reshape(-1)
        if changed.shape != (self.batch,):
            raise ValueError(f"goal_changed must have shape ({self.batch},), got {changed.shape}")
        # A new goal frame: the old plan is in the old frame, so start cold.
        self._has_plan[changed] = False
        self._dual_ok[changed] = False
        active = np.ones(self.batch, bool) if obs.active is None else np.asarray(obs.active)
        for b in np.flatnonzero(active):
            self._step_one(int(b), pose[b])
        self._u[~active] = 0.0  # finished runs: no solve, no input
        return self._u.copy()

    def signals(self) -> dict[str, np.ndarray]:
        """Per-run solver diagnostics of the last step (see the module docstring)."""
        return {
            "solver_ok": self._ok.copy(),
            "solver_iters": self._iters.copy(),
            "solver_status": self._status.copy(),
            "solver_failures": self._failures.copy(),
            "cost": self._cost.copy(),
        }

    def plan(self) -> dict[str, np.ndarray]:
        """Return the plan applied at the last step: ``states`` (B, N+1, 3), ``inputs`` (B, N, 2).

        After a failed solve this is the shifted fallback plan. The states are in the
        goal frame and θ is unwrapped along the plan.
        """
        return {"states": self._Zp.copy(), "inputs": self._Up.copy()}

    # -- internals ------------------------------------------------------------------

    def _shifted(self, b: int, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return run b's previous plan moved one period on, with a zero input appended.

        With no previous plan, the result stands still at ``z``. The θ of the plan is
        moved by a multiple of 2π so its first state is on the observation's branch, and
        that first state is replaced by ``z``. Both are skipped when ``z`` is not finite.
        """
        N = self.params.N
        finite = bool(np.all(np.isfinite(z)))
        if not self._has_plan[b]:
            z0 = z if finite else self._Zp[b, 0]
            return np.repeat(z0[None, :], N + 1, axis=0), np.zeros((N, 2))
        U = np.vstack([self._Up[b, 1:], np.zeros((1, 2))])
        Z = np.vstack([self._Zp[b, 1:], self._Zp[b, -1:]])  # a zero input keeps z_N
        if finite:
            Z[:, 2] += 2 * np.pi * np.round((z[2] - Z[0, 2]) / (2 * np.pi))
            Z[0] = z
        return Z, U

    def _solve(
        self, b: int, z: np.ndarray, Zg: np.ndarray, Ug: np.ndarray
    ) -> tuple[dict | None, int, int]:
        """Solve once for run b. Return ``(solution or None, status code, iterations)``.

        The solution's ``x`` and ``lam_x`` come back in the layout of ``w_vec``.
        """
        p, N = self.params, self.params.N
        scale = 1.0
        if p.scale_objective:
            self._ell_in["z"][:] = z
            self._ell_eval()
            scale = 1.0 / max(float(self._ell_out["ell_star"][0]), _SCALE_FLOOR)
        args = self._args
        args["x0"][:] = np.concatenate([Zg.ravel(), Ug.ravel()])[self._order]
        args["p"][:] = (*z, scale)
        args["lam_g0"][:] = args["lam_x0"][:] = 0.0  # CasADi's default: no dual guess
        if p.dual_warm_start and self._dual_ok[b]:
            # Costates shift like the states; the bound multipliers of u like the inputs.
            lg = self._lam_g[b].reshape(N + 1, 3)
            args["lam_g0"][:] = np.vstack([lg[1:], np.zeros((1, 3))]).ravel()
            lu = self._lam_x[b, self._nz :].reshape(N, 2)
            lx = np.zeros_like(self._lam_x[b])
            lx[self._nz :] = np.vstack([lu[1:], np.zeros((1, 2))]).ravel()
            args["lam_x0"][:] = lx[self._order]
        try:
            self._evaluate()
            failed = self._buffer.ret() != 0  # the evaluation's return code
        except RuntimeError:
            failed = True
        if failed:
            return None, STATUS_EXCEPTION, 0
        stats = self._buffer.stats()
        sol = {k: self._out[k].copy() for k in ("x", "lam_x", "lam_g")}
        sol["cost"] = float(self._out["f"][0]) / scale
        return sol, _status_code(p.solver, stats), int(stats.get("iter_count", 0))

    def _step_one(self, b: int, z: np.ndarray) -> None:
        """Solve for run b, or fall back on its shifted plan, and set its input."""
        N = self.params.N
        Zg, Ug = self._shifted(b, z)
        if np.all(np.isfinite(z)):
            sol, status, iters = self._solve(b, z, Zg, Ug)
        else:
            sol, status, iters = None, STATUS_BAD_OBSERVATION, 0
        ok = False
        if sol is not None and status in OK_CODES:
            w = np.asarray(sol["x"]).ravel()[self._unorder]
            ok = bool(np.all(np.isfinite(w)))
        self._status[b], self._iters[b], self._ok[b] = status, iters, ok
        if ok and sol is not None:  # ok implies a solution; said again for the type checker
            self._Zp[b] = w[: self._nz].reshape(N + 1, 3)
            self._Up[b] = w[self._nz :].reshape(N, 2)
            self._lam_g[b] = np.asarray(sol["lam_g"]).ravel()
            self._lam_x[b] = np.asarray(sol["lam_x"]).ravel()[self._unorder]
            self._cost[b] = sol["cost"]
            self._dual_ok[b] = True
        else:
            # Fall back on the shifted plan. It becomes the plan that is shifted again
            # at the next step, so repeated failures walk through it and then hold u = 0.
            self._failures[b] += 1
            self._Zp[b], self._Up[b] = Zg, Ug
            self._cost[b] = np.nan
            self._dual_ok[b] = False
        self._has_plan[b] = True
        self._u[b] = np.clip(self._Up[b, 0], -self._u_max, self._u_max)
