"""The plant contract: the ideal unicycle and the MuJoCo robot are interchangeable.

A plant is batched over a leading run axis ``B`` and knows nothing about controllers,
goals or scenario files (docs/architecture.md: simulator and controller meet only in the runner).

* ``reset(pose0)``: place every run at its global pose ``(B, 3)`` = ``[x, y, θ]``, at rest;
* ``apply(u, T, active=None)``: hold ``u = (v, ω)`` of shape ``(B, 2)`` for ``T`` seconds;
  a plant that declares ``skips_inactive`` leaves the runs where the ``(B,)`` bool
  ``active`` is False (finished) standing; the runner calls ``apply(u, T)`` on any other;
* ``pose``: the true global pose ``(B, 3)``, θ wrapped to (−π, π];
* ``diagnostics``: named ``(B, …)`` arrays from the last ``apply`` (wheel slip, warnings);
* ``ok``: ``(B,)`` bool, False once a run's simulation is no longer trustworthy (a MuJoCo
  warning, a non-finite state); ``warnings(i)`` says why, and the runner ends that run
  with the reason in runs.csv's ``status`` column — never silently continued;
* ``set_pose(mask, pose)``: move the runs in ``mask`` (``(B,)`` bool) to the matching rows of
  ``pose`` (``(B, 3)``, global), at rest (a kidnap); the other runs are untouched.

Every plant derives from :class:`Plant`, which gives the optional declarations their
defaults, so the runner, the viewers and the report read them without probing.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from haic_mj.signals import Panel, SignalSpec, Tint


@dataclass(frozen=True)
class Contacts:
    """One run's contacts at one instant, in the world frame, for a viewer.

    Attributes:
        points: ``(n, 3)`` contact positions (m).
        normal: ``(n, 3)`` the normal force on the robot at each (N).
        friction: ``(n, 3)`` the tangential (friction) force on the robot at each (N).
    """

    points: np.ndarray
    normal: np.ndarray
    friction: np.ndarray


#: The physical capabilities a plant may offer, each with the method a disturbance calls.
CAPABILITIES: dict[str, str] = {
    "push": "push(i, force_xy, torque_z): an external force on run i's body until reset",
    "friction": "set_floor_friction / set_wheel_friction / set_friction_patches(i, ...)",
    "drivetrain": "set_drivetrain(i, frictionloss, torque_limit, gain)",
    "caster": "block_caster(i, which, friction)",
}


class Plant:
    """Base class of every plant (see module docstring); subclass it.

    A subclass declares ``Params`` (a pydantic model of its scenario section) and
    ``batched`` (True when a batch of runs steps together, with array operations or in
    lockstep; False when each run gets its own batch), and writes the methods of the
    contract. Everything else has a default here: the registry checks the declarations,
    the runner, record.npz, the viewers and the report read them.
    """

    Params: ClassVar[type]
    batched: ClassVar[bool]
    #: The most runs a batch should hold (None: as many as the planner likes).
    max_batch: ClassVar[int | None] = None
    #: Keys of :data:`CAPABILITIES` it offers (none: only a kidnap, which every plant can do).
    capabilities: ClassVar[frozenset[str]] = frozenset()
    #: What :attr:`diagnostics` holds, with per-attempt reductions for runs.csv.
    diagnostic_specs: ClassVar[tuple[SignalSpec, ...]] = ()
    #: Viewer panels (titles of the plot groups its diagnostics use).
    panels: ClassVar[tuple[Panel, ...]] = ()
    #: True when ``apply(u, T, active)`` leaves the inactive runs standing; the runner
    #: then passes ``active``, else it calls ``apply(u, T)`` and every run is stepped.
    skips_inactive: ClassVar[bool] = False
    #: Diagnostics the 3D view paints along the driven path (None: nothing).
    trajectory_tint: ClassVar[Tint | None] = None

    @classmethod
    def from_params(cls, params: Any) -> Plant:
        """The plant for a validated ``Params``: its constructor's one argument."""
        return cls(params)  # type: ignore[call-arg]

    @classmethod
    def scene_geoms(cls, params: Any) -> list[dict] | None:
        """The scene's geoms as plain data for viewers; None: draw the robot as a box."""
        return None

    def check_period(self, T: float) -> None:
        """ValueError when the control period ``T`` does not fit; any period does here."""

    if TYPE_CHECKING:  # what a subclass must write (the registry checks it has them)

        def reset(self, pose0: np.ndarray) -> None: ...

        def apply(self, u: np.ndarray, T: float, active: np.ndarray | None = None) -> None: ...

        @property
        def pose(self) -> np.ndarray: ...

        def set_pose(self, mask: np.ndarray, pose: np.ndarray) -> None: ...

    @property
    def diagnostics(self) -> dict[str, np.ndarray]:
        """Named ``(B, …)`` arrays of the last period; none by default."""
        return {}

    @property
    def ok(self) -> np.ndarray:
        """Only a non-finite pose makes a run untrustworthy by default."""
        return np.all(np.isfinite(self.pose), axis=1)

    def contacts(self, i: int) -> Contacts | None:
        """Run ``i``'s contact points and forces now (``--rerun-contacts``); None: this
        plant has no contacts to show."""
        return None

    def warnings(self, i: int) -> list[str]:
        """Why run ``i`` is not :attr:`ok` (empty while it is)."""
        return [] if self.ok[i] else ["non-finite pose"]
