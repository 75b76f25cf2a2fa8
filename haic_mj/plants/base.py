"""The plant contract: the ideal unicycle and the MuJoCo robot are interchangeable.

A plant is batched over a leading run axis ``B`` and knows nothing about controllers,
goals or scenario files (docs/architecture.md: simulator and controller meet only in the runner).

* ``reset(pose0)``: place every run at its global pose ``(B, 3)`` = ``[x, y, θ]``, at rest;
* ``apply(u, T, active=None)``: hold ``u = (v, ω)`` of shape ``(B, 2)`` for ``T`` seconds;
  runs where the ``(B,)`` bool ``active`` is False (finished) may be left standing
  (``active`` is optional: a plant whose ``apply(u, T)`` lacks it has all runs stepped);
* ``pose``: the true global pose ``(B, 3)``, θ wrapped to (−π, π];
* ``diagnostics``: named ``(B, …)`` arrays from the last ``apply`` (wheel slip, warnings);
* ``ok``: ``(B,)`` bool, False once a run's simulation is no longer trustworthy (a MuJoCo
  warning, a non-finite state); ``warnings(i)`` says why, and the runner ends that run
  with the reason in runs.csv's ``status`` column — never silently continued;
* ``set_pose(mask, pose)``: move the runs in ``mask`` (``(B,)`` bool) to the matching rows of
  ``pose`` (``(B, 3)``, global), at rest (a kidnap); the other runs are untouched.
"""

from __future__ import annotations

from typing import Any, ClassVar, Protocol

import numpy as np

from haic_mj.signals import SignalSpec

#: The physical capabilities a plant may offer, each with the method a disturbance calls.
CAPABILITIES: dict[str, str] = {
    "push": "push(i, force_xy, torque_z): an external force on run i's body until reset",
    "friction": "set_floor_friction / set_wheel_friction / set_friction_patches(i, ...)",
    "drivetrain": "set_drivetrain(i, frictionloss, torque_limit, gain)",
    "caster": "block_caster(i, which, friction)",
}


class Plant(Protocol):
    """Structural type of every plant (see module docstring).

    Class attributes the registry checks: ``Params`` (a pydantic model of its scenario
    section), ``from_params``, ``batched`` (True when a batch of runs steps together, with
    array operations or in lockstep; False when each run gets its own batch), an optional
    ``max_batch`` (the most runs a batch should hold),
    ``capabilities`` (keys of :data:`CAPABILITIES` it offers) and ``diagnostic_specs``
    (what :attr:`diagnostics` holds, with per-attempt reductions for runs.csv).
    """

    Params: ClassVar[type]
    batched: ClassVar[bool]
    capabilities: ClassVar[frozenset[str]]
    diagnostic_specs: ClassVar[tuple[SignalSpec, ...]]

    @classmethod
    def from_params(cls, params: Any) -> Plant: ...

    def check_period(self, T: float) -> None: ...

    def reset(self, pose0: np.ndarray) -> None: ...

    def apply(self, u: np.ndarray, T: float, active: np.ndarray | None = None) -> None: ...

    @property
    def pose(self) -> np.ndarray: ...

    @property
    def diagnostics(self) -> dict[str, np.ndarray]: ...

    @property
    def ok(self) -> np.ndarray: ...

    def warnings(self, i: int) -> list[str]: ...

    def set_pose(self, mask: np.ndarray, pose: np.ndarray) -> None: ...
