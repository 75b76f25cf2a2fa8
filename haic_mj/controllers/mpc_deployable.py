"""A deployable MPC for Cody: the paper's MPC (controllers/mpc.py) plus a goal region.

The paper's MPC (``mpc``: the cost form of Worthmann et al. 2016 as a citing work states
it, with weights, horizon and a 1/ℓ* objective scaling chosen here) is left as it is.
On MuJoCo Cody it never holds a goal: its quartic cost is flat near the origin, and its unicycle
model knows no drivetrain deadband, so within about 1 cm of the goal it keeps asking for
a few cm/s that the wheels first ignore and then overdo, a limit cycle of about ±5 cm/s
(docs/mpc-deployable.md has the measured trace). This controller is what an engineer
would run on that robot instead. It adds two things, chosen by measurement
(docs/mpc-deployable.md compares the options):

* a goal region (D1): once ``ρ = √(x² + y²) < rho_stop`` the robot stops driving. Inside
  it only turns on the spot towards θ = 0, with ``ω = −k_theta θ``, until
  ``|θ| < theta_stop``; then it holds ``u = 0``. It stays in the region until ρ grows past
  ``rho_release`` (a hysteresis, so sensor noise at the border does not restart it) for
  ``confirm`` periods in a row (so a one-period outlier of the pose sensor does not
  either), or the goal changes. A turn, too, begins only after ``confirm`` observations
  in a row with ``|θ| ≥ theta_stop``. Inside the region no NLP is solved, which is also
  what makes this controller cheap once it has arrived.
* an optional terminal cost (D2): ``V_f(z_N) = w_f ℓ*(z_N)``, the state part of the
  stage cost weighted by ``terminal_weight`` and added to (M1). Off by default: the
  measurements showed it did not change the outcome (docs/mpc-deployable.md).

Outside the region the optimisation is that of :class:`~haic_mj.controllers.mpc.MPC`
with the parameters of :class:`MPCDeployableParams` (the same cost, bounds, NLP solver,
warm start and failure handling); its module docstring has the equations (M1)–(M4).

Signals: those of the paper's MPC, plus

===========  ==========================================================  ====  ======
name         meaning                                                     unit  source
===========  ==========================================================  ====  ======
goal_region  True while the run is inside its goal region (no solve)     bool  (D1)
===========  ==========================================================  ====  ======

Inside the region ``solver_status`` is :data:`STATUS_GOAL_REGION` (13), ``solver_ok``
False, ``solver_iters`` 0 and ``cost`` nan: nothing was solved, and nothing failed
(``solver_failures`` does not grow).
"""

from __future__ import annotations

import math
from typing import Annotated, ClassVar

import casadi as ca
import numpy as np
from pydantic import Field, model_validator

from haic_mj.controllers.base import Observation, checked_pose
from haic_mj.controllers.mpc import MPC, N_MAX, Count, MPCParams
from haic_mj.params import GAIN_MAX, NUM_MAX, PRECISION_MAX, Real, in_range, rule
from haic_mj.signals import Panel, SignalSpec

#: ``solver_status`` of a step taken inside the goal region, where nothing is solved.
STATUS_GOAL_REGION = 13


_NON_NEGATIVE = rule(
    lambda x: math.isfinite(x) and x >= 0,
    "MPCDeployableParams.{name} must be a finite number >= 0, got {value!r}",
)
_POSITIVE = rule(lambda x: x > 0, "MPCDeployableParams.{name} must be > 0, got {value}")
#: A distance (m) or angle (rad) of the goal region.
Tolerance = Annotated[Real, _NON_NEGATIVE, in_range(0.0, NUM_MAX)]


class MPCDeployableParams(MPCParams):
    """Hyperparameters of :class:`MPCDeployable`: the paper MPC's, plus the goal region.

    The MPC fields keep their meaning (:class:`~haic_mj.controllers.mpc.MPCParams`).
    The defaults below that differ from the paper MPC's, and the new ones, were chosen
    on the nominal robustness cell and the arena on MuJoCo Cody
    (docs/mpc-deployable.md has the numbers and commands).

    Attributes:
        N: prediction horizon (10 here, 20 in the paper MPC): inside 5 mm of the goal the
            region takes over, so the long look-ahead the quartic cost needs for the last
            millimetres buys nothing. Measured: N = 20 gave the same goals reached and
            arrival times.
        rho_stop: radius of the goal region in m (> 0). 5 mm: in the arena the robot
            enters it at 6.6 cm/s (median; at most 13 cm/s) and moves up to 1.5 mm more
            before it rests, so with 1 cm it once ended 11.4 mm off, outside the arena's
            1 cm tolerance on |x|.
        rho_release: the robot leaves the region only beyond this distance, m
            (≥ rho_stop): sensor noise near the border does not restart the MPC, while a
            push or kidnap that moves it further does.
        theta_stop: heading tolerance inside the region, rad: below it the robot holds
            u = 0. Half the arena's θ tolerance (0.05 rad).
        k_theta: heading gain inside the region, 1/s (ω = −k_theta θ, clipped to
            omega_max).
        terminal_weight: w_f of the terminal cost V_f = w_f ℓ*(z_N) (0: none, as in the
            paper).
        confirm: inside the region, how many periods in a row an observation must call
            for leaving it (ρ ≥ rho_release) or for turning (|θ| ≥ theta_stop) before the
            controller acts on it; meanwhile it holds still. A motion-capture outlier
            lasts one period, a push or a kidnap stays: with 1 (act at once) every
            outlier restarted the MPC and the robot never held the goal in the suite's
            outlier cells (docs/mpc-deployable.md).
    """

    N: Annotated[Count, in_range(1, N_MAX)] = Field(10, json_schema_extra={"unit": "steps"})
    rho_stop: Annotated[Tolerance, _POSITIVE] = Field(0.005, json_schema_extra={"unit": "m"})
    rho_release: Tolerance = Field(0.03, json_schema_extra={"unit": "m"})
    theta_stop: Tolerance = Field(0.025, json_schema_extra={"unit": "rad"})
    k_theta: Annotated[Real, _NON_NEGATIVE, _POSITIVE, in_range(0.0, GAIN_MAX, low_open=True)] = (
        Field(1.0, json_schema_extra={"unit": "1/s"})
    )
    terminal_weight: Annotated[Real, _NON_NEGATIVE, in_range(0.0, PRECISION_MAX)] = Field(
        0.0, json_schema_extra={"unit": "—"}
    )
    confirm: Annotated[int, in_range(1, N_MAX)] = Field(3, json_schema_extra={"unit": "periods"})

    @model_validator(mode="after")
    def _release_beyond_stop(self) -> MPCDeployableParams:
        if self.rho_release < self.rho_stop:
            raise ValueError(
                f"MPCDeployableParams: need rho_release >= rho_stop, got "
                f"{self.rho_release} < {self.rho_stop}"
            )
        return self


class MPCDeployable(MPC):
    """The paper's MPC with a goal region (D1) and an optional terminal cost (D2).

    Args:
        params: the frozen hyperparameters (defaults: :class:`MPCDeployableParams`).
    """

    Params: ClassVar[type[MPCParams]] = MPCDeployableParams
    batched: ClassVar[bool] = False
    signal_specs: ClassVar[tuple[SignalSpec, ...]] = (
        *MPC.signal_specs,
        SignalSpec("goal_region", group="goal_region",
                   doc="inside the goal region: no solve, turn to θ = 0 then hold, (D1)"),
    )  # fmt: skip
    panels: ClassVar[tuple[Panel, ...]] = (
        *MPC.panels,
        Panel("goal_region", "inside the goal region — (D1)"),
    )

    params: MPCDeployableParams

    def __init__(self, params: MPCDeployableParams | None = None) -> None:
        super().__init__(params if params is not None else MPCDeployableParams())

    def _terminal_cost(self, z_N: ca.SX) -> ca.SX | None:
        """(D2): ``w_f ℓ*(z_N)``, or None when ``terminal_weight`` is 0."""
        w_f = self.params.terminal_weight
        return w_f * self._ell_star(z_N) if w_f > 0 else None

    def reset(self, obs: Observation) -> None:
        """Reset the MPC and start every run outside its goal region."""
        super().reset(obs)
        self._inside = np.zeros(self.batch, dtype=bool)
        self._turning = np.zeros(self.batch, dtype=bool)
        self._away = np.zeros(self.batch, dtype=int)  # periods in a row beyond rho_release
        self._off = np.zeros(self.batch, dtype=int)  # periods in a row with |θ| ≥ theta_stop

    def step(self, obs: Observation) -> np.ndarray:
        """Hold or turn inside the goal region; solve the MPC outside it. ``u``: (B, 2)."""
        checked_pose(obs, self.batch)
        changed = np.asarray(obs.goal_changed, dtype=bool).reshape(-1)
        if changed.shape == (self.batch,):  # a wrong shape: MPC.step raises
            self._inside[changed] = False  # a new goal, a new region
        return super().step(obs)

    def signals(self) -> dict[str, np.ndarray]:
        """The MPC's signals and ``goal_region`` (see the module docstring)."""
        return {**super().signals(), "goal_region": self._inside.copy()}

    def _step_one(self, b: int, z: np.ndarray) -> None:
        """Run b: inside the goal region turn to θ = 0 and hold, else solve the MPC."""
        p = self.params
        rho = math.hypot(z[0], z[1])  # nan for a non-finite pose: it counts as outside
        if not self._inside[b]:
            if not rho < p.rho_stop:
                super()._step_one(b, z)
                return
            self._inside[b], self._away[b], self._off[b] = True, 0, 0
            self._turning[b] = False
        else:
            self._away[b] = 0 if rho < p.rho_release else self._away[b] + 1
            if self._away[b] >= p.confirm:  # pushed, kidnapped: drive again
                self._inside[b] = False
                super()._step_one(b, z)
                return
        self._u[b] = (0.0, self._heading_rate(b, float(z[2])))
        # Nothing solved: the plan is dropped, so leaving the region starts cold.
        self._has_plan[b] = self._dual_ok[b] = False
        self._status[b], self._iters[b], self._ok[b] = STATUS_GOAL_REGION, 0, False
        self._cost[b] = np.nan

    def _heading_rate(self, b: int, theta: float) -> float:
        """ω inside the region: −k_θ θ once |θ| ≥ theta_stop was seen ``confirm`` times.

        While the last observation is beyond ``rho_release`` (not yet confirmed) it is
        not trusted for anything: ω = 0. A turn, once begun, goes on until |θ| <
        theta_stop.
        """
        p = self.params
        if self._away[b] > 0:
            return 0.0
        off = abs(theta) >= p.theta_stop
        self._off[b] = self._off[b] + 1 if off else 0
        self._turning[b] = off and (bool(self._turning[b]) or self._off[b] >= p.confirm)
        if not self._turning[b]:
            return 0.0
        return float(np.clip(-p.k_theta * theta, -p.omega_max, p.omega_max))
