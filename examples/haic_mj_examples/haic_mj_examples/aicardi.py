"""The Lyapunov pose controller of Aicardi, Casalino, Bicchi and Balestrino (1995).

M. Aicardi, G. Casalino, A. Bicchi, A. Balestrino, "Closed loop steering of unicycle-like
vehicles via Lyapunov techniques", IEEE Robotics & Automation Magazine 2(1), 1995. A
smooth law in polar coordinates that steers the unicycle to a pose, with the sign of the
speed free, so it drives backwards when the goal is behind it. None of the built-in
controllers is it: ``polar`` is Astolfi's law, which fixes the direction once and feeds
back a different angle.

The robot's pose ``(x, y, φ)`` is in the goal frame (the runner's frame change), so the
goal is the origin with heading 0. The labels (A1)–(A8) are this module's; the paper
writes the same quantities as e, α, θ, and its design is (A5)–(A6):

    e = √(x² + y²)                          distance to the goal               (A1)
    θ = atan2(−y, −x)                       direction of the error vector      (A2)
                                            (robot → goal) in the goal frame
    α = wrap(θ − φ)                         that direction seen from the robot (A3)

    ė = −u cos α,  α̇ = −ω + u sin α / e,  θ̇ = u sin α / e                      (A4)

(A4) is ``ẋ = u cos φ, ẏ = u sin φ, φ̇ = ω`` written in (A1)–(A3): with ``x = −e cos θ``,
``y = −e sin θ``, ``ė = (x ẋ + y ẏ)/e = −u cos(θ − φ)`` and ``θ̇ = (x ẏ − y ẋ)/e² =
u sin(θ − φ)/e``. The candidate Lyapunov function and the law that makes it decrease:

    V = ½ (λ e² + α² + h θ²),   λ, h > 0                                        (A5)
    u = γ cos α · e,   ω = k α + γ (cos α sin α / α)(α + h θ),   γ, k > 0       (A6)

Put in (A4), the closed loop is

    ė = −γ e cos² α,  α̇ = −k α − γ h θ cos α sin α / α,  θ̇ = γ cos α sin α      (A7)

and ``V̇ = −λ γ e² cos² α − k α² ≤ 0``                                            (A8)

(the cross terms ``α γ cos α sin α`` and ``h θ γ cos α sin α`` cancel). ``cos α sin α / α``
is smooth through α = 0 (``np.sinc``). Near the goal (A7) is linear with ``ė = −γ e`` and
``(α̇, θ̇) = (−k α − γ h θ, γ α)``, i.e. the characteristic polynomial ``s² + k s + γ² h``;
the defaults γ = 1, k = 3, h = 2 give the real roots −1 and −2.

Implementation choices (off by default, so the law is the paper's):

* ``v_max``/``omega_max`` bound ``|u|`` and ``|ω|`` with one common factor ``s ≤ 1``. That
  keeps the curvature, and multiplies both terms of (A8) by ``s``: V still decreases.
* ``e_stop``: at ``e → 0`` the angle (A2) is undefined, so a noisy pose makes ω jump.
  Inside the goal region the robot stops driving and only turns to φ = 0 (gain ``k_phi``).
* The law is static and applied as a zero-order hold over the period T, like every
  controller here; (A8) holds for the continuous-time loop, so with T = 0.1 s V may rise
  slightly in single periods.

Signals (after each :meth:`Aicardi.step`, leading axis B):

===============  ===================================================  =====  ==========
name             meaning                                              unit   source
===============  ===================================================  =====  ==========
``e``            distance to the goal                                 m      (A1)
``theta``        direction of the error vector in the goal frame      rad    (A2)
``alpha``        that direction relative to the heading               rad    (A3)
``V``            Lyapunov function with ``lyap_lambda``               —      (A5)
``sat_periods``  counter: periods in which the bound scaled (u, ω)    —      (A6)
``reversals``    counter: times the sign of u flipped (α crossed      —      (A6)
                 ±π/2)
===============  ===================================================  =====  ==========

The two counters are ``kind="counter"``: the runner writes each one's increase over a
goal attempt to a runs.csv column of the same name.
"""

from __future__ import annotations

import math
from typing import Annotated, ClassVar

import numpy as np
from pydantic import Field

from haic_mj.controllers.base import Controller, Observation, checked_pose
from haic_mj.frames import wrap_angle
from haic_mj.params import ControllerParams, Real, rule
from haic_mj.signals import Panel, SignalSpec

#: A gain: a finite number > 0 (``Real`` also takes ``"pi/2"``; the rule words the error).
Gain = Annotated[
    Real,
    rule(
        lambda x: math.isfinite(x) and x > 0,
        "AicardiParams.{name} must be a finite number > 0, got {value!r}",
    ),
]
#: A bound on |u| or |ω|; None (no bound) is written ``Bound | None``.
Bound = Annotated[
    Real,
    rule(
        lambda x: math.isfinite(x) and x > 0,
        "AicardiParams.{name} must be None or a number > 0, got {value!r}",
    ),
]


class AicardiParams(ControllerParams):
    """Gains and limits of :class:`Aicardi` (scenario ``params:``).

    ``T``, the control period, comes from ``ControllerParams`` and is set from the
    scenario's ``dt`` (the law does not use it).

    Attributes:
        gamma: γ of (A6), > 0: the speed gain, u = γ e at α = 0.
        k: k of (A6), > 0: the gain on α.
        h: h of (A5)–(A6), > 0: the weight of θ against α.
        lyap_lambda: λ of (A5), > 0; only the ``V`` signal uses it (the law does not).
        v_max: bound on |u| (None: no bound).
        omega_max: bound on |ω| (None: no bound).
        e_stop: goal region radius, 0 for none; inside it u = 0 and ω = −k_phi φ.
        k_phi: heading gain inside the goal region, > 0.
    """

    gamma: Gain = Field(1.0, json_schema_extra={"unit": "1/s"})
    k: Gain = Field(3.0, json_schema_extra={"unit": "1/s"})
    h: Gain = Field(2.0, json_schema_extra={"unit": ""})
    lyap_lambda: Gain = Field(1.0, json_schema_extra={"unit": "1/m²"})
    v_max: Bound | None = Field(None, json_schema_extra={"unit": "m/s"})
    omega_max: Bound | None = Field(None, json_schema_extra={"unit": "rad/s"})
    e_stop: Annotated[
        Real, rule(lambda x: x >= 0, "AicardiParams.e_stop must be >= 0, got {value!r}")
    ] = Field(0.0, json_schema_extra={"unit": "m"})
    k_phi: Gain = Field(1.0, json_schema_extra={"unit": "1/s"})


def polar_errors(pose: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(e, θ, α)`` of (A1)–(A3) for ``(B, 3)`` goal-frame poses ``[x, y, φ]``."""
    x, y, phi = pose[:, 0], pose[:, 1], pose[:, 2]
    e = np.hypot(x, y)
    theta = np.arctan2(-y, -x)
    alpha = wrap_angle(theta - phi)
    return e, theta, alpha


def aicardi_law(
    e: np.ndarray, theta: np.ndarray, alpha: np.ndarray, p: AicardiParams
) -> tuple[np.ndarray, np.ndarray]:
    """``(u, ω)`` of (A6), unbounded."""
    c = np.cos(alpha)
    sinc = np.sinc(alpha / np.pi)  # sin α / α, 1 at α = 0
    u = p.gamma * c * e
    w = p.k * alpha + p.gamma * c * sinc * (alpha + p.h * theta)
    return u, w


class Aicardi(Controller):
    """Batched Aicardi et al. (1995) pose controller: every run in one numpy pass.

    Args:
        params: gains and limits (defaults: :class:`AicardiParams`).
    """

    Params: ClassVar[type[AicardiParams]] = AicardiParams
    batched: ClassVar[bool] = True
    signal_specs: ClassVar[tuple[SignalSpec, ...]] = (
        SignalSpec("e", unit="m", group="aicardi_e", labels=("e",), doc="distance, (A1)"),
        SignalSpec("theta", unit="rad", group="aicardi", labels=("θ",),
                   doc="direction of the error vector, (A2)"),
        SignalSpec("alpha", unit="rad", group="aicardi", labels=("α",),
                   doc="error direction seen from the robot, (A3)"),
        SignalSpec("V", group="aicardi_lyapunov", labels=("V",),
                   doc="Lyapunov function ½(λe² + α² + hθ²), (A5)"),
        SignalSpec("sat_periods", kind="counter", group="aicardi_counts",
                   doc="periods in which v_max/omega_max scaled the input"),
        SignalSpec("reversals", kind="counter", group="aicardi_counts",
                   doc="sign changes of u = γ e cos α (α crossed ±π/2)"),
    )  # fmt: skip
    panels: ClassVar[tuple[Panel, ...]] = (
        Panel("aicardi_e", "Aicardi: distance e — (A1)"),
        Panel("aicardi", "Aicardi: angles α and θ — (A2), (A3)"),
        Panel("aicardi_lyapunov", "Aicardi: Lyapunov function V — (A5), (A8)"),
        Panel("aicardi_counts", "Aicardi: saturated periods and reversals"),
    )

    def __init__(self, params: AicardiParams | None = None) -> None:
        self.params = params if params is not None else AicardiParams()
        self.batch = 0

    def reset(self, obs: Observation) -> None:
        """Take B from ``obs``, zero the counters and take the first pose's errors."""
        pose = checked_pose(obs)
        self.batch = B = pose.shape[0]
        self._sat = np.zeros(B, dtype=np.int64)
        self._rev = np.zeros(B, dtype=np.int64)
        self._e, self._theta, self._alpha = polar_errors(pose)
        self._dir = np.where(np.cos(self._alpha) < 0, -1, 1)

    def step(self, obs: Observation) -> np.ndarray:
        """Apply (A6) to the observed poses and return ``(u, ω)``, shape (B, 2)."""
        p = self.params
        pose = checked_pose(obs, self.batch)
        e, theta, alpha = polar_errors(pose)
        u, w = aicardi_law(e, theta, alpha, p)
        # One common factor keeps the curvature ω/u and scales both terms of (A8) alike.
        scale = np.ones_like(u)
        with np.errstate(divide="ignore"):
            if p.v_max is not None:
                scale = np.minimum(scale, p.v_max / np.abs(u))
            if p.omega_max is not None:
                scale = np.minimum(scale, p.omega_max / np.abs(w))
        self._sat += scale < 1.0
        u, w = scale * u, scale * w
        if p.e_stop > 0:
            inside = e < p.e_stop
            u = np.where(inside, 0.0, u)
            w = np.where(inside, -p.k_phi * pose[:, 2], w)
        c = np.cos(alpha)
        direction = np.where(c < 0, -1, np.where(c > 0, 1, self._dir))
        self._rev += direction != self._dir
        self._dir = direction
        self._e, self._theta, self._alpha = e, theta, alpha
        return np.stack([u, w], axis=1)

    def signals(self) -> dict[str, np.ndarray]:
        """The errors, V and the counters of the last step (see the module docstring)."""
        p = self.params
        V = 0.5 * (p.lyap_lambda * self._e**2 + self._alpha**2 + p.h * self._theta**2)
        return {
            "e": self._e.copy(),
            "theta": self._theta.copy(),
            "alpha": self._alpha.copy(),
            "V": V,
            "sat_periods": self._sat.copy(),
            "reversals": self._rev.copy(),
        }
