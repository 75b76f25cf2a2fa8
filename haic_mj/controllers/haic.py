"""Hierarchical Active Inference Control (HAIC), thesis Algorithms 2 and 3.

Plain AIC cannot reach a full pose because its heading prior ignores x and y (3-3).
HAIC puts a second AIC layer on top whose only belief is a reference heading
``μ_r`` (written ``μ_{r,θ}`` in the thesis): it observes the direction of the bottom
layer's planned velocity, ``o_T = arctan(μ'_y / μ'_x)`` (3-32, 3-33), and feeds
``μ_ref = [0, 0, μ_r]`` back into the bottom layer's prior (3-38). A binary switch on
``n = |μ'_xy|`` against the decision parameter ``ε`` (3-36) hands the top layer from
"point at the goal" (``σ_oT⁻¹ = 1``) to "settle the heading to zero" (``σ_μr⁻¹ = 1``).

Equations are those of docs/equations.md: the thesis' (3-39) carries the same sign slip as
(3-24) in its belief update; the version here is the gradient of (3-22)/(3-34), checked
against finite differences in ``tests/test_controllers.py``. The arctan is deliberately
not atan2: its range ±π/2 lets the robot reverse, and its branch flip at ``μ'_x = 0`` is
the source of the jumps of Figure 4-2 (80°–105°).

Algorithm 2 (the default) carries every belief over when the goal changes;
``reset_on_goal=True`` gives Algorithm 3, which re-initialises them from the first
observation in the new frame. That is the thesis' remedy for the stale ``μ_r'`` of
traj-4 (section 5-2).

The same controller for one robot on plain Python floats, for a robot's own loop, is
:class:`~haic_mj.controllers.haic_single.HAICSingle`.

Robust HAIC
-----------
The thesis documents three failures of its HAIC. Each has a remedy here: an option of
:class:`HAICParams`, off by default (the defaults stay the thesis' controller, bit for
bit), usable alone; :class:`RobustHAICParams` (``HAICParams.robust()``, scenario type
``robust_haic``) turns all of them on. Why each works and what it costs, with the
figures measured on the sweep, the noise study and a kidnap, is in docs/robust-haic.md.

1. **Stale μ_r'** (5-2, (5-2)/(5-3), Fig. 5-11) — ``clear_rate_on_switch``. On the o_T
   branch F_T does not contain μ_r', so dμ_r'/dt = 0: μ_r' stays frozen at what the
   heading branch left, and μ_r settles at o_T + μ_r'/κ_r, off the line of travel. The
   remedy sets μ_r' = 0 in the period the switch returns to the o_T branch: there μ_r'
   has neither an observation nor a prior, and 0 is the prior mean of f_T. μ_r is kept,
   so the heading reference stays continuous.
2. **ε below the belief noise** (4-2, Figs. 4-15/4-16; 5-2 traj-3) — ``hysteresis``,
   ``eps_adapt``. At the goal n is the noise of μ'_xy; once its spread reaches ε the
   switch flips every few periods and θ never settles. *Hysteresis* h: enter the heading
   branch when n < ε, leave it only when n ≥ h·ε (entry, and so the arrival y offset,
   stay those of ε). *Adaptive ε* a: ε_eff = ε + a·ŝ_n, ŝ_n the running RMS (time
   constant ``eps_adapt_tau``) of the second difference n[k] − 2n[k−1] + n[k−2], which
   removes the smooth part of n and keeps its noise; it is learnt only on the heading
   branch, each sample clipped at ``ADAPT_CLIP``·ŝ_n + ``ADAPT_FLOOR``·ε/a so that a
   kidnap or a goal change does not read as noise.
3. **The arctan branch flip** (4-1, Figs. 4-2 and 4-7) — ``continuous_o_T``. o_T =
   arctan(μ'_y/μ'_x) jumps by π when μ'_x changes sign; μ_r must then swing by π and the
   robot turns about instead of reversing. The remedy takes o_T's other representative
   o_T ∓ π when it is nearer to μ_r and within ±(π/2 + ``o_T_margin``), so the reference
   flips only once the line of travel has turned the margin further. Not a fully
   continuous o_T: the thesis' range keeps the final turn on the heading branch within
   π/2.

The preset (:class:`RobustHAICParams`): ``clear_rate_on_switch=True``,
``hysteresis=ROBUST_HYSTERESIS``, ``eps_adapt=ROBUST_EPS_ADAPT`` (τ = ``EPS_ADAPT_TAU``),
``continuous_o_T=True`` (margin ``O_T_MARGIN``). It is meant for a small ε: it replaces
tuning ε up to the noise (docs/robust-haic.md, "The preset", says why these values).

Signals after :meth:`HAIC.step` at period ``k`` (leading axis ``B``). Beliefs and input
are the updated ones (``μ̃[k+1]``, ``u[k+1]``, the "save" line of Algorithm 2); the free
energies are evaluated where their gradients were taken, at ``(μ̃[k], õ[k])``:

================== =========== ================================================ ==========
name               symbol      meaning, unit                                    eq.
================== =========== ================================================ ==========
``o``              o           observed pose [x, y, θ] (goal frame), m, m, rad  (3-20)
``o_p``            o'          observed velocity [cos(o_θ)v, sin(o_θ)v, ω]      (3-20)
``mu``             μ           pose belief, m, m, rad                           (3-39)
``mu_p``           μ'          velocity belief, m/s, m/s, rad/s                 (3-39)
``mu_pp``          μ''         acceleration belief                              (3-39)
``mu_r``           μ_{r,θ}     reference-heading belief, rad                    (3-35)
``mu_r_p``         μ'_{r,θ}    its rate belief, rad/s                           (3-35)
``o_T``            o_T         top-layer observation arctan(μ'_y/(μ'_x+1e-5))   Alg. 2 l.6
                               (``continuous_o_T``: the representative used)
``n``              n           |μ'_xy| compared with the threshold, m/s         (3-36)
``sigma_oT_inv``   σ_oT⁻¹      precision of o_T: 1 while n ≥ threshold, else 0  (3-36)
``sigma_mur_inv``  σ_μr⁻¹      precision of the heading prior: 1 − σ_oT⁻¹       (3-36)
``u``              u           input [v, ω] for the next period, m/s, rad/s     (3-39)
``F``              F           bottom-layer free energy                         (3-22)
``F_T``            F_T         top-layer free energy                            (3-34)
``eps_eff``        —           threshold n met this period, m/s: ε_eff on the   (3-36)
                               o_T branch, h·ε_eff on the heading branch (ε
                               for the thesis)
``n_spread``       ŝ_n         running RMS of n's second difference used this   —
                               period, m/s (0 unless ``eps_adapt``)
================== =========== ================================================ ==========
"""

from __future__ import annotations

import math
from typing import Annotated, Any, ClassVar, cast

import numpy as np
from pydantic import Field, ValidationInfo, field_validator

from haic_mj.controllers.aic import (
    BOTTOM_OVERLAYS,
    BOTTOM_PANELS,
    BOTTOM_SIGNALS,
    AICParams,
    BottomState,
    Gain,
    bottom_init,
    bottom_step,
    observed_velocity,
)
from haic_mj.controllers.base import Controller, Observation
from haic_mj.params import Flag, Real, in_range, rule
from haic_mj.signals import Panel, ReferenceLine, SignalSpec

#: Algorithm 2 line 6: keeps arctan finite when μ'_x = 0.
ATAN_GUARD = 1e-5

#: How far past ±π/2 ``continuous_o_T`` lets o_T go before it flips, rad.
O_T_MARGIN = 0.15
#: Default time constant of the running RMS behind ``eps_adapt``, s.
EPS_ADAPT_TAU = 2.0
#: Outlier clip of the ``eps_adapt`` estimator, in running RMS.
ADAPT_CLIP = 3.0
#: ... plus this fraction of ε/a, so that the estimate can grow from zero.
ADAPT_FLOOR = 0.1
#: Largest ε, m/s: finite, and so large that the σ switch never picks the heading branch
#: (HAIC is then AIC with the o_T reference), the largest that still means something.
EPS_MAX = 1e9
#: Largest hysteresis factor h, largest ε adaptation gain a, longest ``eps_adapt_tau`` (s).
HYSTERESIS_MAX, EPS_ADAPT_MAX, EPS_ADAPT_TAU_MAX = 1e3, 1e4, 1e5
#: The robust preset's hysteresis factor h (module docstring, "The preset").
ROBUST_HYSTERESIS = 2.0
#: The robust preset's ε adaptation gain a (module docstring, "The preset").
ROBUST_EPS_ADAPT = 20.0

#: ε, m/s: > 0, at most EPS_MAX.
Threshold = Annotated[
    Real, rule(lambda x: x > 0, "must be > 0, got {value!r}"), in_range(0.0, EPS_MAX, low_open=True)
]
#: The hysteresis factor h: 1 (none) to HYSTERESIS_MAX.
Hysteresis = Annotated[
    Real, rule(lambda x: x >= 1, "must be >= 1, got {value!r}"), in_range(1.0, HYSTERESIS_MAX)
]
#: The ε adaptation gain a: 0 (none) to EPS_ADAPT_MAX.
EpsAdapt = Annotated[
    Real, rule(lambda x: x >= 0, "must be >= 0, got {value!r}"), in_range(0.0, EPS_ADAPT_MAX)
]


class HAICParams(AICParams):
    """HAIC hyperparameters: the bottom layer's (:class:`AICParams`) plus the top layer's.

    The defaults are the thesis' HAIC; the options after ``reset_on_goal`` are the remedies
    of the module docstring ("Robust HAIC"), each off by default and each usable alone.

    Attributes:
        eps: decision parameter ε of the σ switch (3-36), m/s; the thesis uses 1e-3 and
            1e-2 in simulation (4-1, 4-2), 0.05 and 0.005 on the robot (5-2).
        kappa_r: top-layer learning rate κ_{μ_r} (1 in the thesis, (4-1)).
        reset_on_goal: False is Algorithm 2 (beliefs carried over a goal change), True is
            Algorithm 3 (beliefs re-initialised from the first observation of the new goal).
        clear_rate_on_switch: remedy 1 (stale μ_r'): set μ_r' = 0 in the period the switch
            returns from the heading branch to the o_T branch.
        hysteresis: remedy 2a (chatter): h ≥ 1; the heading branch is entered when n < ε
            and left only when n ≥ h·ε. 1 is the thesis' single threshold.
        eps_adapt: remedy 2b (chatter): a ≥ 0; ε_eff = ε + a·ŝ_n, ŝ_n a running RMS of the
            second difference of n (its noise), learnt on the heading branch. 0 is the
            thesis' fixed ε.
        eps_adapt_tau: time constant of that running RMS, s (≥ T).
        continuous_o_T: remedy 3 (arctan branch flip): use the representative of o_T
            modulo π nearest to μ_r within ±(π/2 + o_T_margin) instead of arctan's value.
        o_T_margin: how far past ±π/2 ``continuous_o_T`` lets the reference go, rad, in
            [0, π/2] (0 is the thesis' arctan, π/2 a fully continuous o_T).
    """

    eps: Threshold = Field(1e-3, json_schema_extra={"unit": "m/s"})
    kappa_r: Gain = Field(1.0, json_schema_extra={"unit": "1/s"})
    reset_on_goal: Flag = False
    clear_rate_on_switch: Flag = False
    hysteresis: Hysteresis = Field(1.0, json_schema_extra={"unit": "—"})
    eps_adapt: EpsAdapt = Field(0.0, json_schema_extra={"unit": "—"})
    eps_adapt_tau: Annotated[Real, in_range(0.0, EPS_ADAPT_TAU_MAX)] = Field(
        EPS_ADAPT_TAU, validate_default=True, json_schema_extra={"unit": "s"}
    )
    continuous_o_T: Flag = False
    o_T_margin: Annotated[
        Real, rule(lambda x: 0 <= x <= 0.5 * math.pi, "must be in [0, pi/2], got {value!r}")
    ] = Field(O_T_MARGIN, json_schema_extra={"unit": "rad"})

    @field_validator("eps_adapt_tau")
    @classmethod
    def _no_shorter_than_a_period(cls, tau: float, info: ValidationInfo) -> float:
        T = info.data.get("T")  # missing when T itself was refused
        if T is not None and not tau >= T:
            raise ValueError(f"must be >= the control period {T}, got {tau!r}")
        return tau

    @property
    def robust_options(self) -> tuple[str, ...]:
        """Names of the remedies that are on (empty for the thesis' HAIC)."""
        on = {
            "clear_rate_on_switch": self.clear_rate_on_switch,
            "hysteresis": self.hysteresis != 1.0,
            "eps_adapt": self.eps_adapt != 0.0,
            "continuous_o_T": self.continuous_o_T,
        }
        return tuple(k for k, v in on.items() if v)

    @classmethod
    def robust(cls, **overrides: Any) -> RobustHAICParams:
        """The robust-HAIC preset (every remedy on, see :class:`RobustHAICParams`)."""
        return RobustHAICParams(**overrides)


class RobustHAICParams(HAICParams):
    """The robust-HAIC preset: :class:`HAICParams` with every remedy on.

    Scenario name ``robust_haic``. The constants and why they were chosen are in the
    module docstring ("Robust HAIC", "The preset"); any of them can be overridden.
    """

    clear_rate_on_switch: Flag = True
    hysteresis: Hysteresis = Field(ROBUST_HYSTERESIS, json_schema_extra={"unit": "—"})
    eps_adapt: EpsAdapt = Field(ROBUST_EPS_ADAPT, json_schema_extra={"unit": "—"})
    continuous_o_T: Flag = True


def top_observation(mu_p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``o_T = arctan(μ'_y / (μ'_x + 1e-5))`` and ``n = |μ'_xy|`` (Alg. 2 line 6, (3-36))."""
    o_T = np.arctan(mu_p[:, 1] / (mu_p[:, 0] + ATAN_GUARD))
    n = np.hypot(mu_p[:, 0], mu_p[:, 1])
    return o_T, n


def top_step(
    mu_r: np.ndarray,
    mu_r_p: np.ndarray,
    o_T: np.ndarray,
    pi_oT: np.ndarray,
    pi_r: np.ndarray,
    kappa_r: float,
    T: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One Euler step of the top layer (3-35, docs/equations.md) and its free energy (3-34)."""
    e_T = o_T - mu_r
    e_r = mu_r + mu_r_p
    d_mu_r = mu_r_p - kappa_r * (-pi_oT * e_T + pi_r * e_r)
    d_mu_r_p = -kappa_r * (pi_r * e_r)
    F_T = 0.5 * (pi_oT * e_T**2 + pi_r * e_r**2)
    return mu_r + T * d_mu_r, mu_r_p + T * d_mu_r_p, F_T


def continuous_branch(o_T: np.ndarray, mu_r: np.ndarray, margin: float) -> np.ndarray:
    """The representative of ``o_T`` modulo π nearest to ``μ_r`` within ``±(π/2 + margin)``.

    ``o_T`` is arctan's value in (−π/2, π/2); its other representative in (−π, π) is
    ``o_T ∓ π``. That one is taken when it is allowed (``|o_T| ≥ π/2 − margin``) and
    nearer to ``μ_r``. Both mean the same line of travel (driven forwards or backwards),
    so the choice only decides whether the reference heading jumps by π when ``μ'_x``
    changes sign (the thesis' arctan) or carries on past ±π/2 (up to the margin).
    ``margin = 0`` is the thesis' arctan.
    """
    other = o_T - np.copysign(np.pi, o_T)
    take = (np.abs(other) <= 0.5 * np.pi + margin) & (np.abs(other - mu_r) < np.abs(o_T - mu_r))
    return np.where(take, other, o_T)


def _bottom(name: str) -> SignalSpec:
    return next(s for s in BOTTOM_SIGNALS if s.name == name)


def _scalar(name: str, unit: str, group: str, label: str, doc: str) -> SignalSpec:
    return SignalSpec(name, (), unit, group=group, labels=(label,), doc=doc)


#: HAIC's signals (module docstring's table), in the order :meth:`HAIC.signals` returns them.
HAIC_SIGNALS: tuple[SignalSpec, ...] = (
    *(_bottom(n) for n in ("o", "o_p", "mu", "mu_p", "mu_pp")),
    _scalar("mu_r", "rad", "top", "μ_r", "reference-heading belief μ_{r,θ}, (3-35)"),
    _scalar("mu_r_p", "rad/s", "top", "μ'_r", "its rate belief μ'_{r,θ}, (3-35)"),
    _scalar("o_T", "rad", "top", "o_T", "top-layer observation arctan(μ'_y/μ'_x), Alg. 2 l.6"),
    _scalar("n", "m/s", "n", "n", "n = |μ'_xy|, compared with ε, (3-36)"),
    _scalar("sigma_oT_inv", "", "switch", "σ_oT⁻¹", "precision of o_T, (3-36)"),
    _scalar("sigma_mur_inv", "", "switch", "σ_μr⁻¹", "precision of the heading prior, (3-36)"),
    _bottom("u"),
    _bottom("F"),
    _scalar("F_T", "", "free_energy", "F_T", "top-layer free energy, (3-34)"),
    _scalar("eps_eff", "m/s", "n", "ε_eff", "threshold n met this period, (3-36)"),
    _scalar("n_spread", "m/s", "n", "n spread", "running RMS of n's second difference"),
)
#: Loop signals drawn in HAIC's panels: the observation per axis, θ beside μ_r.
HAIC_OVERLAYS: tuple[SignalSpec, ...] = (
    *BOTTOM_OVERLAYS,
    SignalSpec("pose_goal_frame", (3,), "m, m, rad", group=(None, None, "top"),
               labels=("x", "y", "θ")),
)  # fmt: skip
HAIC_PANELS: tuple[Panel, ...] = (
    *BOTTOM_PANELS[:3],
    Panel("top", "top layer μ_r vs o_T and θ — Fig. 4-7"),
    Panel("n", "n = |μ'_xy| vs ε — (3-36), Fig. 4-14"),
    Panel("switch", "σ_oT⁻¹ and σ_μr⁻¹ — Fig. 4-14..4-17"),
    *BOTTOM_PANELS[3:],
)


class HAIC(Controller):
    """HAIC controller, batched over runs (see the module docstring for the signals)."""

    Params: ClassVar[type[HAICParams]] = HAICParams
    batched: ClassVar[bool] = True
    signal_specs: ClassVar[tuple[SignalSpec, ...]] = HAIC_SIGNALS
    panels: ClassVar[tuple[Panel, ...]] = HAIC_PANELS
    plot_overlays: ClassVar[tuple[SignalSpec, ...]] = HAIC_OVERLAYS
    #: Signals whose every change is an event of the run's log (viewers): the switch (3-36).
    event_signals: ClassVar[tuple[str, ...]] = ("sigma_oT_inv", "sigma_mur_inv")

    @classmethod
    def reference_lines(cls, params: HAICParams) -> tuple[ReferenceLine, ...]:
        """ε drawn beside n (3-36): the threshold the switch compares n with."""
        return (ReferenceLine("n", "ε", float(params.eps)),)

    def __init__(self, params: HAICParams | None = None):
        self.params = params or HAICParams()
        self._bottom: BottomState | None = None
        self._mu_r = np.zeros(0)
        self._mu_r_p = np.zeros(0)
        self._init_switch(0)
        self._signals: dict[str, np.ndarray] = {}

    def _init_switch(self, B: int) -> None:
        """State of the σ switch and of the ε adaptation, per run."""
        self._on_oT = np.ones(B, dtype=bool)  # branch of the previous period (o_T at start)
        self._n_hist = np.zeros((B, 2))  # n[k−1], n[k−2]
        self._n_seen = np.zeros(B, dtype=np.int64)  # periods of n since (re)initialisation
        self._spread2 = np.zeros(B)  # running mean square of the second difference of n

    def reset(self, obs: Observation) -> None:
        """Algorithm 3 line 2 with the robot at rest: ``μ = o``, ``μ' = o'``, rest zero."""
        pose = np.asarray(obs.pose, dtype=float)
        B = pose.shape[0]
        self._bottom = bottom_init(pose, np.zeros((B, 2)))
        self._mu_r = np.zeros(B)
        self._mu_r_p = np.zeros(B)
        self._init_switch(B)

    def _reinit(self, mask: np.ndarray, o: np.ndarray) -> None:
        """Algorithm 3: re-initialise the beliefs of the runs in ``mask``; keep their input."""
        s = cast(BottomState, self._bottom)  # step() has checked that reset() ran
        fresh = bottom_init(o[mask], s.u[mask])
        s.mu[mask], s.mu_p[mask], s.mu_pp[mask] = fresh.mu, fresh.mu_p, fresh.mu_pp
        self._mu_r[mask] = 0.0
        self._mu_r_p[mask] = 0.0
        self._on_oT[mask] = True
        self._n_hist[mask] = 0.0
        self._n_seen[mask] = 0
        self._spread2[mask] = 0.0

    def _switch(self, n: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The σ switch (3-36) with the robust options: ``(σ_oT⁻¹ as bool, threshold, ŝ_n)``.

        The thesis' rule is ``n ≥ ε``. ``eps_adapt`` raises ε by a multiple of the running
        RMS ``ŝ_n`` of ``n[k] − 2n[k−1] + n[k−2]``, learnt only in periods that stay on the
        heading branch (the robot is at the goal, n should be flat, so its second
        difference is noise); ``hysteresis`` multiplies the threshold by h while on the
        heading branch. With h = 1 and a = 0 the comparison is ``n ≥ ε`` bit for bit.
        """
        p = self.params
        spread = np.sqrt(self._spread2)
        eps_eff = p.eps + p.eps_adapt * spread if p.eps_adapt else np.full(n.shape, p.eps)
        thr = np.where(self._on_oT, eps_eff, p.hysteresis * eps_eff)
        on_oT = n >= thr
        if p.eps_adapt:
            d2 = n - 2.0 * self._n_hist[:, 0] + self._n_hist[:, 1]
            # A sample counts at most ADAPT_CLIP running RMS (plus a floor, so the estimate
            # can grow from zero): a kidnap or a goal switch is a burst of large samples
            # that must not read as noise, while persistent noise still builds it up.
            cap = ADAPT_CLIP * spread + ADAPT_FLOOR * p.eps / p.eps_adapt
            d2 = np.minimum(np.abs(d2), cap)
            learn = (~self._on_oT) & (~on_oT) & (self._n_seen >= 2)
            alpha = p.T / p.eps_adapt_tau
            self._spread2 = np.where(
                learn, self._spread2 + alpha * (d2 * d2 - self._spread2), self._spread2
            )
            self._n_hist = np.stack([n, self._n_hist[:, 0]], axis=1)
            self._n_seen = self._n_seen + 1
        return on_oT, thr, spread

    def step(self, obs: Observation) -> np.ndarray:
        """Algorithm 2 (or 3) for one control period; returns ``u[k+1]``, shape ``(B, 2)``."""
        if self._bottom is None:
            raise RuntimeError("HAIC.step called before reset")
        p = self.params
        o = np.asarray(obs.pose, dtype=float)
        if p.reset_on_goal and obs.goal_changed.any():
            self._reinit(np.asarray(obs.goal_changed, dtype=bool), o)
        o_p = observed_velocity(o[:, 2], self._bottom.u)
        mu_ref = np.zeros_like(o)
        mu_ref[:, 2] = self._mu_r
        # Lines 4-5 (bottom beliefs with μ_r[k]) and 9-10 (action from μ̃[k], õ[k]).
        self._bottom, F = bottom_step(self._bottom, o, o_p, mu_ref, p)
        # Line 6: o_T and the switch from the *updated* μ'.
        o_T, n = top_observation(self._bottom.mu_p)
        if p.continuous_o_T:
            o_T = continuous_branch(o_T, self._mu_r, p.o_T_margin)
        on_oT, thr, spread = self._switch(n)
        if p.clear_rate_on_switch:
            self._mu_r_p = np.where(on_oT & ~self._on_oT, 0.0, self._mu_r_p)
        self._on_oT = on_oT
        pi_oT = on_oT.astype(float)
        pi_r = 1.0 - pi_oT
        # Lines 7-8: top beliefs.
        self._mu_r, self._mu_r_p, F_T = top_step(
            self._mu_r, self._mu_r_p, o_T, pi_oT, pi_r, p.kappa_r, p.T
        )
        s = self._bottom
        self._signals = {
            "o": o, "o_p": o_p, "mu": s.mu, "mu_p": s.mu_p, "mu_pp": s.mu_pp,
            "mu_r": self._mu_r, "mu_r_p": self._mu_r_p, "o_T": o_T, "n": n,
            "sigma_oT_inv": pi_oT, "sigma_mur_inv": pi_r, "u": s.u, "F": F, "F_T": F_T,
            "eps_eff": thr, "n_spread": spread,
        }  # fmt: skip
        return s.u.copy()

    def signals(self) -> dict[str, np.ndarray]:
        return self._signals


class RobustHAIC(HAIC):
    """HAIC with every remedy on (:class:`RobustHAICParams`); scenario type ``robust_haic``."""

    Params: ClassVar[type[HAICParams]] = RobustHAICParams

    def __init__(self, params: HAICParams | None = None):
        super().__init__(params or RobustHAICParams())
