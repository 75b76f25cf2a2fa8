"""The controller contract shared by HAIC, AIC, MPC and the polar pose controller.

Every controller is batched over a leading *run* axis ``B`` and speaks numpy only:

* ``reset(obs)`` initialises the internal state from the first observation;
* ``step(obs) -> u`` reads the observation of period ``k`` and returns the input
  ``u = (v, ω)`` of shape ``(B, 2)`` that the runner applies over the next period
  (the thesis' ``u[k+1]``, Algorithms 1–3);
* ``signals()`` returns named arrays describing the state after the last step
  (beliefs, switches, free energy, solver status...), each with leading axis ``B``.

Observations are already in the current goal's frame (docs/architecture.md: the runner does the
frame change), so a controller never knows where the goal is in the world — it always
steers to the origin, as in the thesis (2-7).

Hyperparameters live in one pydantic model per controller, a subclass of
:class:`~haic_mj.params.ControllerParams` whose fields declare their ranges;
:func:`controller_params` validates a scenario's mapping into it, so a typo in a scenario
file is an error and not a silently ignored key.

Every controller subclasses :class:`Controller`, which gives the optional attributes
(``panels``, ``plot_overlays``, ``event_signals``, :meth:`Controller.reference_lines`)
their defaults: a viewer reads them from the class, never from a built controller.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from haic_mj.frames import wrap_angle
from haic_mj.params import ControllerParams
from haic_mj.signals import Panel, ReferenceLine, SignalSpec


@dataclass(frozen=True)
class Observation:
    """What a controller sees each control period.

    Attributes:
        pose: ``(B, 3)`` observed pose ``[o_x, o_y, o_θ]`` in the goal frame (2-3), θ wrapped
            to (−π, π].
        goal_changed: ``(B,)`` bool, True in the first period after the goal switched (the
            frame of ``pose`` jumped). HAIC's Algorithm 2 ignores it, Algorithm 3
            re-initialises on it.
        active: ``(B,)`` bool or None (all active). Runs that have finished their last goal
            are inactive: their input is discarded, so an expensive controller (MPC) may
            skip them. Cheap batched controllers simply compute them anyway.
    """

    pose: np.ndarray
    goal_changed: np.ndarray
    active: np.ndarray | None = None

    @classmethod
    def first(cls, pose: np.ndarray) -> Observation:
        pose = np.asarray(pose, dtype=float)
        return cls(pose=pose, goal_changed=np.zeros(pose.shape[0], dtype=bool))


class Controller(ABC):
    """Base class of every controller (see module docstring).

    ``Params``, ``batched`` and ``signal_specs`` are required (the registry checks them),
    as are :meth:`reset`, :meth:`step` and :meth:`signals`. The rest have defaults here:
    ``panels`` (titles of the plot groups its signals use; none: each group is titled by
    its name), ``plot_overlays`` (loop signals such as ``obs_goal_frame`` drawn in its
    panels), ``event_signals`` (scalar signals whose every change is an event of the run's
    log) and :meth:`reference_lines` (constants drawn beside its signals).
    """

    #: The parameter model the controller is built with (a ControllerParams subclass).
    Params: ClassVar[type[ControllerParams]]
    #: True when :meth:`step` computes a whole batch with array operations; False when it
    #: loops over runs (MPC), so the runner gives each run its own batch.
    batched: ClassVar[bool]
    #: What :meth:`signals` returns, in its order.
    signal_specs: ClassVar[tuple[SignalSpec, ...]]
    panels: ClassVar[tuple[Panel, ...]] = ()
    plot_overlays: ClassVar[tuple[SignalSpec, ...]] = ()
    event_signals: ClassVar[tuple[str, ...]] = ()

    def __init__(self, params: Any) -> None:
        self.params = params

    @classmethod
    def reference_lines(cls, params: Any) -> tuple[ReferenceLine, ...]:
        """Constants drawn beside its signals for these ``params`` (HAIC's ε beside n)."""
        return ()

    @abstractmethod
    def reset(self, obs: Observation) -> None: ...

    @abstractmethod
    def step(self, obs: Observation) -> np.ndarray: ...

    @abstractmethod
    def signals(self) -> dict[str, np.ndarray]: ...


def checked_pose(obs: Observation, batch: int | None = None) -> np.ndarray:
    """The observed pose as a float ``(B, 3)`` copy with θ wrapped to (−π, π].

    Args:
        batch: the B the controller was reset with; None while resetting.

    Raises:
        ValueError: on a wrong shape or a batch size other than ``batch``.
    """
    pose = np.array(obs.pose, dtype=float)
    if pose.ndim != 2 or pose.shape[1] != 3:
        raise ValueError(f"expected a pose of shape (B, 3), got {pose.shape}")
    if batch is not None and (batch == 0 or pose.shape[0] != batch):
        raise ValueError(
            f"pose has {pose.shape[0]} runs but the controller was reset with "
            f"{batch} (call reset() first)"
        )
    pose[:, 2] = wrap_angle(pose[:, 2])
    return pose
