"""Active Inference Control (AIC), thesis Algorithm 1, and the bottom layer HAIC reuses.

The bottom layer infers the generalised pose ``μ̃ = (μ, μ', μ'')`` of the robot in the goal
frame from the observed pose and the velocity implied by the applied input, under prior
dynamics that pull the belief to a reference ``μ_ref`` (``f(μ) = μ_ref − μ``, (3-21),
(3-38)); the action then descends the same free energy through the observation of the
velocity (3-15). The equations are those of docs/equations.md — the thesis' (3-24) prints a
sign slip (its ``−κ_μ(...)`` applied to ``o − μ``), the version here is the gradient of
(3-22) and is checked against finite differences in ``tests/test_controllers.py``.

Signals (all per run, leading axis ``B``; evaluated at step ``k``, see :meth:`signals`):

=========== ======== ========================================================= =========
name        symbol   meaning                                                   eq.
=========== ======== ========================================================= =========
``o``       o        observed pose [x, y, θ] (goal frame), m, m, rad           (3-20)
``o_p``     o'       observed velocity [cos(o_θ)v, sin(o_θ)v, ω], m/s, rad/s   (3-20)
``mu``      μ        belief of the pose, m, m, rad                             (3-24)
``mu_p``    μ'       belief of the velocity, m/s, m/s, rad/s                   (3-24)
``mu_pp``   μ''      belief of the acceleration                                (3-24)
``u``       u        input [v, ω] to apply next period, m/s, rad/s             (3-26)
``F``       F        bottom-layer free energy at (μ̃[k], õ[k]), dimensionless  (3-22)
=========== ======== ========================================================= =========

Discretisation is forward Euler with period ``T`` (3-16); defaults are the thesis'
(4-1): ``κ_μ = κ_u = 1``, every precision the identity, ``T = 0.1 s``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated, ClassVar

import numpy as np
from pydantic import BeforeValidator, Field

from haic_mj.controllers.base import Controller, Observation
from haic_mj.params import (
    GAIN_MAX,
    PRECISION_MAX,
    ControllerParams,
    Real,
    in_range,
    parse_numbers,
    rule,
)
from haic_mj.signals import Panel, SignalSpec

Vec3 = tuple[float, float, float]
_ONES: Vec3 = (1.0, 1.0, 1.0)


def _three(value: object) -> object:
    value = parse_numbers(value)
    if not isinstance(value, list | tuple) or len(value) != 3:
        raise ValueError(f"must be a list of 3 numbers, got {value!r}")
    return value


#: A learning rate κ, 1/s: > 0 and at most GAIN_MAX.
Gain = Annotated[
    Real,
    rule(lambda x: x > 0, "must be > 0, got {value!r}"),
    in_range(0.0, GAIN_MAX, low_open=True),
]
#: The diagonal of a precision matrix Π, three entries in [0, PRECISION_MAX].
Precisions = Annotated[
    Vec3,
    BeforeValidator(_three),
    rule(
        lambda v: all(0.0 <= x <= PRECISION_MAX for x in v),
        f"must be 3 precisions in [0, {PRECISION_MAX:g}], got {{value!r}}",
    ),
]


class AICParams(ControllerParams):
    """Hyperparameters of the bottom layer (thesis section 3-2, defaults (4-1)).

    Attributes:
        kappa_mu: belief learning rate κ_μ.
        kappa_u: action learning rate κ_u.
        pi_o: diagonal of Π_o = Σ_o⁻¹, precision of the observed pose [x, y, θ].
        pi_o_p: diagonal of Π_o', precision of the observed velocity.
        pi_mu: diagonal of Π_μ, precision of the prior dynamics f(μ) = μ_ref − μ.
        pi_mu_p: diagonal of Π_μ', precision of f'(μ') = −μ'.
    """

    kappa_mu: Gain = Field(1.0, json_schema_extra={"unit": "1/s"})
    kappa_u: Gain = Field(1.0, json_schema_extra={"unit": "1/s"})
    pi_o: Precisions = Field(_ONES, json_schema_extra={"unit": "1/m², 1/m², 1/rad²"})
    pi_o_p: Precisions = Field(_ONES, json_schema_extra={"unit": "s²/m², s²/m², s²/rad²"})
    pi_mu: Precisions = Field(_ONES, json_schema_extra={"unit": "s²/m², s²/m², s²/rad²"})
    pi_mu_p: Precisions = Field(_ONES, json_schema_extra={"unit": "s⁴/m², s⁴/m², s⁴/rad²"})


def observed_velocity(o_theta: np.ndarray, u: np.ndarray) -> np.ndarray:
    """``o' = [cos(o_θ) v, sin(o_θ) v, ω]`` (3-20): the velocity implied by the input."""
    v = u[:, 0]
    return np.stack([np.cos(o_theta) * v, np.sin(o_theta) * v, u[:, 1]], axis=1)


@dataclass
class BottomState:
    """Beliefs and input of the bottom layer, each ``(B, 3)`` (``u``: ``(B, 2)``)."""

    mu: np.ndarray
    mu_p: np.ndarray
    mu_pp: np.ndarray
    u: np.ndarray


def bottom_errors(s: BottomState, o: np.ndarray, o_p: np.ndarray, mu_ref: np.ndarray):
    """Prediction errors (docs/equations.md): ``e_o, e_o', e_μ, e_μ'``."""
    e_o = o - s.mu
    e_o_p = o_p - s.mu_p
    e_mu = s.mu_p + s.mu - mu_ref
    e_mu_p = s.mu_pp + s.mu_p
    return e_o, e_o_p, e_mu, e_mu_p


def _weighted_sq(e: np.ndarray, pi: Vec3) -> np.ndarray:
    """``eᵀ diag(pi) e`` per run, summed term by term (no BLAS, so no batch-size effects)."""
    return pi[0] * e[:, 0] ** 2 + pi[1] * e[:, 1] ** 2 + pi[2] * e[:, 2] ** 2


def bottom_free_energy(errors, p: AICParams) -> np.ndarray:
    """``F = ½ Σ eᵀ Π e`` over the four errors (3-22), per run."""
    e_o, e_o_p, e_mu, e_mu_p = errors
    return 0.5 * (
        _weighted_sq(e_o, p.pi_o)
        + _weighted_sq(e_o_p, p.pi_o_p)
        + _weighted_sq(e_mu, p.pi_mu)
        + _weighted_sq(e_mu_p, p.pi_mu_p)
    )


def bottom_step(
    s: BottomState, o: np.ndarray, o_p: np.ndarray, mu_ref: np.ndarray, p: AICParams
) -> tuple[BottomState, np.ndarray]:
    """One forward-Euler step of beliefs (3-13, 3-39) and input (3-15, 3-26).

    The action uses the beliefs *before* this step's update (Algorithm 1 line 6 takes
    ``μ̃[k]``), so both updates are evaluated at the same point.

    Returns:
        The new state and the free energy ``F`` at the old one.
    """
    errors = bottom_errors(s, o, o_p, mu_ref)
    e_o, e_o_p, e_mu, e_mu_p = errors
    pi_o, pi_o_p = np.asarray(p.pi_o), np.asarray(p.pi_o_p)
    pi_mu, pi_mu_p = np.asarray(p.pi_mu), np.asarray(p.pi_mu_p)
    k, T = p.kappa_mu, p.T
    d_mu = s.mu_p + k * (pi_o * e_o - pi_mu * e_mu)
    d_mu_p = s.mu_pp + k * (pi_o_p * e_o_p - pi_mu * e_mu - pi_mu_p * e_mu_p)
    d_mu_pp = -k * (pi_mu_p * e_mu_p)

    c, sn = np.cos(o[:, 2]), np.sin(o[:, 2])
    v, w = s.u[:, 0], s.u[:, 1]
    dv = -p.kappa_u * (
        c * pi_o_p[0] * (c * v - s.mu_p[:, 0]) + sn * pi_o_p[1] * (sn * v - s.mu_p[:, 1])
    )
    dw = -p.kappa_u * pi_o_p[2] * (w - s.mu_p[:, 2])
    new = BottomState(
        mu=s.mu + T * d_mu,
        mu_p=s.mu_p + T * d_mu_p,
        mu_pp=s.mu_pp + T * d_mu_pp,
        u=s.u + T * np.stack([dv, dw], axis=1),
    )
    return new, bottom_free_energy(errors, p)


def bottom_init(o: np.ndarray, u: np.ndarray) -> BottomState:
    """Algorithm 3 line 2 (and Algorithm 1 line 1): ``μ = o``, ``μ' = o'``, ``μ'' = 0``."""
    o = np.asarray(o, dtype=float)
    return BottomState(
        mu=o.copy(),
        mu_p=observed_velocity(o[:, 2], u),
        mu_pp=np.zeros_like(o),
        u=np.array(u, dtype=float),
    )


_AXES = ("mu_x", "mu_y", "mu_theta")


def _per_axis(name: str, symbol: str, unit: str, doc: str, record: bool = True) -> SignalSpec:
    """A goal-frame 3-vector plotted one axis per panel, as in Fig. 4-11."""
    labels = tuple(f"{symbol}_{ax}" for ax in ("x", "y", "θ"))
    return SignalSpec(name, (3,), unit, group=_AXES, labels=labels, record=record, doc=doc)


#: The bottom layer's signals (module docstring), shared with HAIC.
BOTTOM_SIGNALS: tuple[SignalSpec, ...] = (
    SignalSpec("o", (3,), "m, m, rad", record=False, doc="observed pose (goal frame), (3-20)"),
    _per_axis("o_p", "o'", "m/s, m/s, rad/s", "observed velocity, (3-20)"),
    _per_axis("mu", "μ", "m, m, rad", "pose belief, (3-24)"),
    _per_axis("mu_p", "μ'", "m/s, m/s, rad/s", "velocity belief, (3-24)"),
    _per_axis("mu_pp", "μ''", "m/s², m/s², rad/s²", "acceleration belief, (3-24)"),
    SignalSpec("u", (2,), "m/s, rad/s", record=False, doc="input for the next period, (3-26)"),
    SignalSpec("F", (), "", group="free_energy", labels=("F",), doc="free energy, (3-22)"),
)
#: The observation drawn beside the beliefs, axis by axis (the loop records it).
BOTTOM_OVERLAYS: tuple[SignalSpec, ...] = (
    SignalSpec("obs_goal_frame", (3,), "m, m, rad", group=_AXES, labels=("o_x", "o_y", "o_θ")),
)
BOTTOM_PANELS: tuple[Panel, ...] = (
    Panel("mu_x", "μ_x, μ'_x, μ''_x vs o_x, o'_x — Fig. 4-11"),
    Panel("mu_y", "μ_y, μ'_y, μ''_y vs o_y, o'_y — Fig. 4-11"),
    Panel("mu_theta", "μ_θ, μ'_θ, μ''_θ vs o_θ, o'_θ — Fig. 4-11"),
    Panel("free_energy", "free energy F, F_T — (3-22), (3-34)"),
)


class AIC(Controller):
    """Plain AIC, thesis Algorithm 1: the bottom layer with ``μ_ref = 0``.

    It cannot stabilise a full pose: from ``z = [0, 1, 0]`` at rest the action gradient
    is exactly zero (3-27, 3-28), which ``scenarios/aic_limit.yaml`` reproduces.
    """

    Params: ClassVar[type] = AICParams
    batched: ClassVar[bool] = True
    signal_specs: ClassVar[tuple[SignalSpec, ...]] = BOTTOM_SIGNALS
    panels: ClassVar[tuple[Panel, ...]] = BOTTOM_PANELS
    plot_overlays: ClassVar[tuple[SignalSpec, ...]] = BOTTOM_OVERLAYS

    def __init__(self, params: AICParams | None = None):
        self.params = params or AICParams()
        self._state: BottomState | None = None
        self._signals: dict[str, np.ndarray] = {}

    def reset(self, obs: Observation) -> None:
        """Initialise beliefs from the first observation with the robot at rest (u = 0)."""
        pose = np.asarray(obs.pose, dtype=float)
        self._state = bottom_init(pose, np.zeros((pose.shape[0], 2)))

    def step(self, obs: Observation) -> np.ndarray:
        if self._state is None:
            raise RuntimeError("AIC.step called before reset")
        o = np.asarray(obs.pose, dtype=float)
        o_p = observed_velocity(o[:, 2], self._state.u)
        self._state, F = bottom_step(self._state, o, o_p, np.zeros_like(o), self.params)
        s = self._state
        self._signals = {
            "o": o, "o_p": o_p, "mu": s.mu, "mu_p": s.mu_p, "mu_pp": s.mu_pp, "u": s.u, "F": F,
        }  # fmt: skip
        return s.u.copy()

    def signals(self) -> dict[str, np.ndarray]:
        return self._signals
