"""Polar-coordinate pose controller (Astolfi 1999; Corke, "moving to a pose").

A classical, non-optimising baseline beside HAIC and MPC: A. Astolfi, "Exponential
stabilization of a wheeled mobile robot via discontinuous control", J. Dyn. Syst. Meas.
Control 121(1), 1999; P. Corke, *Robotics, Vision and Control* (RVC), §"Moving to a Pose".
The pose ``z = [x, y, θ]`` is in the goal frame, and the goal is the origin. In polar
coordinates:

    ρ = √(x² + y²)                                                      (P1)
    α = wrap(atan2(−y, −x) − θ)     bearing of the goal, seen from the robot   (P2)
    β = wrap(−θ − α)                                                     (P3)
    v = k_ρ ρ,   ω = k_α α + k_β β                                       (P4)

The linearisation about the goal, ``ρ̇ = −k_ρ ρ`` and ``(α̇, β̇) = ((k_ρ − k_α) α − k_β β,
−k_ρ α)``, is exponentially stable iff ``k_ρ > 0, k_β < 0, k_α − k_ρ > 0`` (RVC). The
controller enforces these conditions. The discontinuity of (P2) at ρ = 0 is what lets
a smooth-looking law get past Brockett's condition (thesis §2-2).

Reversing (as in Corke's RVC3 ``driveconfig`` model): if the goal is behind the robot,
i.e. α ∉ (−π/2, π/2] at the start, the robot drives backwards. It then uses the reversed
heading θ + π for the bearing, so

    α = wrap(atan2(y, x) − θ),   β = wrap(−θ − α),   v = −k_ρ ρ,   ω = k_α α + k_β β   (P5)

(the same law (P4) for a robot whose front is its back, with goal heading π). Like
Corke's model, the direction is decided once, from the first observation, and is kept
until the next :meth:`Polar.reset`. Unlike his model it is also decided again in the
first period after a goal switch (``Observation.goal_changed``), because the frame, and so
the geometry, has changed. Re-deciding it every step would chatter where α crosses ±π/2.
Also following Corke, α is clipped to [−π/2, π/2] (``clip_alpha``), because once the
direction is fixed α may leave that interval on the way. On the starts measured below the
clip never changed the outcome (``clip_alpha=False`` gave the same convergence times);
it is kept so the law stays Corke's.

Optional saturation: ``|v| ≤ v_max`` and ``|ω| ≤ ω_max``. Both are met by scaling v and ω
with one common factor ≤ 1, which keeps the curvature ω/v. The closed-loop path is then
that of the unsaturated law, only slower. Clipping v and ω each on its own bends the path
instead. Measured with v_max = 0.6 m/s and ω_max = π/4 rad/s on the thesis sweep, that
left 612 of 1801 starts unconverged after 60 s, some with |y| ≈ 1 m. Both bounds are off
by default, so the law is the textbook one.

Signals (after each :meth:`Polar.step`, leading axis B):

=========  ===========================================================  =====  ==========
name       meaning                                                      unit   source
=========  ===========================================================  =====  ==========
rho        distance to the goal ρ                                       m      (P1)
alpha      bearing of the goal relative to the (possibly reversed)     rad    (P2), (P5)
           heading, after the clip
beta       β = wrap(−θ − α) (unclipped α), heading error seen from      rad    (P3), (P5)
           the goal
reversing  True when the run drives backwards                           bool   (P5)
=========  ===========================================================  =====  ==========
"""

from __future__ import annotations

import math
from typing import Annotated, ClassVar

import numpy as np
from pydantic import Field, model_validator

from haic_mj.controllers.base import Controller, Observation, checked_pose
from haic_mj.frames import wrap_angle
from haic_mj.params import (
    GAIN_MAX,
    NUM_MAX,
    SPEED_MAX,
    ControllerParams,
    Flag,
    Real,
    in_range,
    rule,
)
from haic_mj.signals import Panel, SignalSpec

_FINITE = rule(math.isfinite, "PolarParams.{name} must be a finite number, got {value!r}")
#: A gain of the law, 1/s: finite, |k| at most GAIN_MAX (the signs are the model's rules).
PolarGain = Annotated[Real, _FINITE, in_range(-GAIN_MAX, GAIN_MAX)]
#: A limit on |v| or |ω|, or None for none.
Limit = Annotated[
    Real,
    rule(
        lambda x: math.isfinite(x) and x > 0,
        "PolarParams.{name} must be None or a number > 0, got {value!r}",
    ),
    in_range(0.0, SPEED_MAX, low_open=True),
]


class PolarParams(ControllerParams):
    """Gains and limits of :class:`Polar`.

    The default gains (1, 5, −2) are those of Corke's RVC3 example. They were kept after
    measuring closed loops with T = 0.1 s, the exact unicycle and the thesis' rule
    (|x|, |v cosθ|, |θ|, |ω| < 1e-3) on two sets of starts. The first is the full thesis
    sweep, 1801 starts; all of them reverse. The second is a grid of 960 starts: x, y on
    a 9 × 9 grid over [−2, 2]² without the origin, in 12 headings, half of them
    reversing. Results (worst/median convergence time, starts not converged in 60 s):

    * (1, 5, −2): 14.6/13.0 s on the sweep and 14.7/13.0 s on the grid, all converged;
    * (0.3, 0.8, −0.15): 1400 of 1801 sweep starts not converged within 60 s;
    * (0.5, 2, −0.5): at most 44 s;
    * (3, 8, −1.5): at most 6 s, but v = 3ρ, i.e. 3 m/s at 1 m;
    * (1, 5, −2) with v_max = 0.6 and ω_max = π/4: at most 16.6 s on the sweep and
      18.7 s on the grid, all converged.

    The linearised modes are ``−k_ρ`` (ρ) and the roots of ``s² + (k_α − k_ρ)s − k_ρ k_β``
    (α, β). For (1, 5, −2) those are −1, −0.59 and −3.41.

    Attributes:
        T: control period in s. The law is static and does not use it; the field is
            here because every controller's params carry the period, which the registry
            sets from the scenario's ``dt``.
        k_rho: gain on ρ, > 0.
        k_alpha: gain on α, with k_alpha − k_rho > 0.
        k_beta: gain on β, < 0.
        v_max: optional bound on |v| in m/s (None: no bound).
        omega_max: optional bound on |ω| in rad/s (None: no bound).
        rho_stop: goal region radius in m (0: none, the pure law). At ρ → 0 the angle α
            = atan2(−y, −x) − θ is undefined, so with a noisy pose the law spins the robot
            on the spot (measured on MuJoCo Cody with motion-capture noise: |ω| up to
            12.9 rad/s, θ wandering to 3.1 rad). Inside the region the robot stops driving
            and only turns to θ = 0 with gain ``k_theta`` — the usual practical fix.
        k_theta: heading gain inside the goal region, > 0.
        allow_reverse: drive backwards when the goal starts behind the robot (P5).
            Turning this off always drives forwards, which is the pure Astolfi law.
        clip_alpha: clip α to [−π/2, π/2], as in Corke's implementation.
    """

    k_rho: PolarGain = Field(1.0, json_schema_extra={"unit": "1/s"})
    k_alpha: PolarGain = Field(5.0, json_schema_extra={"unit": "1/s"})
    k_beta: PolarGain = Field(-2.0, json_schema_extra={"unit": "1/s"})
    v_max: Limit | None = Field(None, json_schema_extra={"unit": "m/s"})
    omega_max: Limit | None = Field(None, json_schema_extra={"unit": "rad/s"})
    rho_stop: Annotated[Real, in_range(0.0, NUM_MAX)] = 0.0
    k_theta: Annotated[Real, in_range(-GAIN_MAX, GAIN_MAX)] = 1.0
    allow_reverse: Flag = True
    clip_alpha: Flag = True

    @model_validator(mode="after")
    def _stable(self) -> PolarParams:
        """The conditions of the model docstring, which tie several gains together."""
        if not (self.rho_stop >= 0 and self.k_theta > 0):
            raise ValueError(f"PolarParams: need rho_stop >= 0 and k_theta > 0, got "
                             f"{self.rho_stop}, {self.k_theta}")  # fmt: skip
        if not self.k_rho > 0:
            raise ValueError(f"PolarParams: stability needs k_rho > 0, got {self.k_rho}")
        if not self.k_beta < 0:
            raise ValueError(f"PolarParams: stability needs k_beta < 0, got {self.k_beta}")
        if not self.k_alpha - self.k_rho > 0:
            raise ValueError(
                "PolarParams: stability needs k_alpha - k_rho > 0, got "
                f"k_alpha={self.k_alpha}, k_rho={self.k_rho}"
            )
        return self


def polar_coordinates(
    pose: np.ndarray, reverse: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return ``(ρ, α, β)`` of (P1)–(P3), or of (P5) where ``reverse`` is set, unclipped.

    Args:
        pose: ``(B, 3)`` goal-frame poses ``[x, y, θ]``.
        reverse: ``(B,)`` bool, True for runs that drive backwards.
    """
    x, y, th = pose[:, 0], pose[:, 1], pose[:, 2]
    rho = np.hypot(x, y)
    sign = np.where(reverse, 1.0, -1.0)  # forwards: bearing of −(x, y); backwards: of (x, y)
    alpha = wrap_angle(np.arctan2(sign * y, sign * x) - th)
    beta = wrap_angle(-th - alpha)
    return rho, alpha, beta


class Polar(Controller):
    """Batched polar pose controller. Pure numpy: every run is updated in one go.

    Args:
        params: gains and limits (defaults: :class:`PolarParams`).
    """

    Params: ClassVar[type[PolarParams]] = PolarParams
    batched: ClassVar[bool] = True
    signal_specs: ClassVar[tuple[SignalSpec, ...]] = (
        SignalSpec("rho", unit="m", group="polar", labels=("ρ",), doc="distance to the goal, (P1)"),
        SignalSpec("alpha", unit="rad", group="polar", labels=("α",), doc="bearing, (P2), (P5)"),
        SignalSpec("beta", unit="rad", group="polar", labels=("β",), doc="heading error, (P3)"),
        SignalSpec("reversing", group="polar", doc="True while driving backwards, (P5)"),
    )
    panels: ClassVar[tuple[Panel, ...]] = (Panel("polar", "polar coordinates ρ, α, β — (P1)-(P5)"),)

    def __init__(self, params: PolarParams | None = None) -> None:
        self.params = params if params is not None else PolarParams()
        self.batch = 0

    def reset(self, obs: Observation) -> None:
        """Take B from ``obs`` and decide each run's direction from its first pose."""
        pose = checked_pose(obs)
        self.batch = B = pose.shape[0]
        self._reverse = np.zeros(B, dtype=bool)
        self._decide(pose, np.ones(B, dtype=bool))
        self._rho, self._alpha, self._beta = polar_coordinates(pose, self._reverse)
        if self.params.clip_alpha:
            self._alpha = np.clip(self._alpha, -np.pi / 2, np.pi / 2)

    def step(self, obs: Observation) -> np.ndarray:
        """Apply (P4)/(P5) to the observed poses and return ``u = (v, ω)``, (B, 2)."""
        p = self.params
        pose = checked_pose(obs, self.batch)
        changed = np.asarray(obs.goal_changed, dtype=bool).reshape(-1)
        if changed.shape != (self.batch,):
            raise ValueError(f"goal_changed must have shape ({self.batch},), got {changed.shape}")
        if changed.any():
            self._decide(pose, changed)
        rho, alpha, beta = polar_coordinates(pose, self._reverse)
        if p.clip_alpha:
            alpha = np.clip(alpha, -np.pi / 2, np.pi / 2)
        v = np.where(self._reverse, -p.k_rho, p.k_rho) * rho
        w = p.k_alpha * alpha + p.k_beta * beta
        # One common factor for v and ω keeps the curvature ω/v, so the path is that of
        # the unsaturated law, only traversed more slowly.
        scale = np.ones_like(v)
        with np.errstate(divide="ignore"):
            if p.v_max is not None:
                scale = np.minimum(scale, p.v_max / np.abs(v))
            if p.omega_max is not None:
                scale = np.minimum(scale, p.omega_max / np.abs(w))
        v, w = scale * v, scale * w
        if p.rho_stop > 0:
            inside = rho < p.rho_stop
            v = np.where(inside, 0.0, v)
            w = np.where(inside, -p.k_theta * wrap_angle(pose[:, 2]), w)
        self._rho, self._alpha, self._beta = rho, alpha, beta
        return np.stack([v, w], axis=1)

    def signals(self) -> dict[str, np.ndarray]:
        """Return ρ, α, β and the direction of the last step (see the module docstring)."""
        return {
            "rho": self._rho.copy(),
            "alpha": self._alpha.copy(),
            "beta": self._beta.copy(),
            "reversing": self._reverse.copy(),
        }

    # -- internals ------------------------------------------------------------------
    def _decide(self, pose: np.ndarray, mask: np.ndarray) -> None:
        """Set the direction of the runs in ``mask``: backwards iff α ∉ (−π/2, π/2]."""
        if not self.params.allow_reverse:
            self._reverse[mask] = False
            return
        _, alpha_fwd, _ = polar_coordinates(pose, np.zeros(pose.shape[0], dtype=bool))
        behind = (alpha_fwd <= -np.pi / 2) | (alpha_fwd > np.pi / 2)
        self._reverse[mask] = behind[mask]
