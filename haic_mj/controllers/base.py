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

Hyperparameters live in one frozen dataclass per controller; :func:`make_params`
turns a mapping into it and rejects unknown names, so a typo in a scenario file is an
error and not a silently ignored key.
"""

from __future__ import annotations

import dataclasses
import typing
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar, Protocol, TypeVar

import numpy as np
from pydantic import TypeAdapter, ValidationError

from haic_mj.signals import Panel, ReferenceLine, SignalSpec

if TYPE_CHECKING:
    from _typeshed import DataclassInstance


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


class Controller(Protocol):
    """Structural type of every controller (see module docstring).

    ``Params``, ``batched`` and ``signal_specs`` are required (the registry checks them);
    ``panels`` (titles of the plot groups its signals use), ``plot_overlays`` (loop signals
    such as ``obs_goal_frame`` drawn in its panels) and ``reference_lines()`` (constants
    drawn beside its signals) are optional.
    """

    #: The frozen parameter dataclass (or pydantic model) the controller is built with.
    Params: ClassVar[type]
    #: True when :meth:`step` computes a whole batch with array operations; False when it
    #: loops over runs (MPC), so the runner gives each run its own batch.
    batched: ClassVar[bool]
    #: What :meth:`signals` returns, in its order.
    signal_specs: ClassVar[tuple[SignalSpec, ...]]

    def __init__(self, params: Any) -> None: ...

    def reset(self, obs: Observation) -> None: ...

    def step(self, obs: Observation) -> np.ndarray: ...

    def signals(self) -> dict[str, np.ndarray]: ...


P = TypeVar("P", bound="DataclassInstance")


def make_params(cls: type[P], values: dict[str, Any] | None) -> P:
    """Build the frozen parameter dataclass ``cls`` from ``values``.

    Raises:
        ValueError: naming the unknown key and the allowed ones.
    """
    values = dict(values or {})
    allowed = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(values) - allowed)
    if unknown:
        raise ValueError(
            f"unknown parameter {unknown[0]!r} for {cls.__name__}; "
            f"allowed: {', '.join(sorted(allowed))}"
        )
    return cls(**values)


def checked_pose(obs: Observation, batch: int | None = None) -> np.ndarray:
    """The observed pose as a float ``(B, 3)`` copy with θ wrapped to (−π, π].

    Args:
        batch: the B the controller was reset with; None while resetting.

    Raises:
        ValueError: on a wrong shape or a batch size other than ``batch``.
    """
    from haic_mj.frames import wrap_angle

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


def controller_class(name: str) -> type[Controller]:
    """The class a scenario's controller ``type`` names (built-in, entry point, dotted path)."""
    from haic_mj import registry

    return registry.get("controllers", name)


def panels(cls: type) -> tuple[Panel, ...]:
    """The plot panels a component declares (none: each signal gets a default panel)."""
    return tuple(getattr(cls, "panels", ()))


def plot_overlays(cls: type) -> tuple[SignalSpec, ...]:
    """The loop signals a controller wants drawn in its own panels."""
    return tuple(getattr(cls, "plot_overlays", ()))


def reference_lines(ctrl: Any) -> tuple[ReferenceLine, ...]:
    """Constants a controller instance draws beside its signals (HAIC's ε)."""
    fn = getattr(ctrl, "reference_lines", None)
    return tuple(fn()) if fn is not None else ()


def controller_params(name: str, values: dict[str, Any], dt: float) -> Any:
    """Validate ``values`` into the frozen params dataclass of controller ``name``.

    The control period ``T`` is the scenario's ``dt`` and cannot be set per controller,
    so controller and runner can never disagree about it.

    Raises:
        ValueError: one line naming the bad key and what is allowed.
    """
    from haic_mj.expr import parse_number

    params_cls = controller_class(name).Params
    if "T" in values:
        raise ValueError("T: the control period is the scenario's 'dt', not a controller key")
    allowed = {f.name for f in dataclasses.fields(params_cls)} - {"T"}
    unknown = sorted(set(values) - allowed)
    if unknown:
        raise ValueError(f"{unknown[0]}: unknown parameter; allowed: {', '.join(sorted(allowed))}")
    hints = typing.get_type_hints(params_cls)
    typed = {}
    for key, value in values.items():
        if hints[key] is bool and not isinstance(value, bool):  # lax pydantic takes 1 as true
            raise ValueError(f"{key}: must be true or false, got {value!r}")
        if _numeric(hints[key]):
            try:
                is_list = isinstance(value, list)
                value = [parse_number(v) for v in value] if is_list else parse_number(value)
            except ValueError as err:
                raise ValueError(f"{key}: {err}") from None
        size = _fixed_length(hints[key])
        if size is not None and (not isinstance(value, list | tuple) or len(value) != size):
            raise ValueError(f"{key}: must be a list of {size} numbers, got {value!r}")
        try:
            typed[key] = TypeAdapter(hints[key]).validate_python(value)
        except ValidationError as err:
            raise ValueError(f"{key}: {err.errors()[0]['msg']} (got {value!r})") from None
    return make_params(params_cls, {**typed, "T": float(dt)})


def _fixed_length(hint: Any) -> int | None:
    """The length of a fixed-size tuple hint (``tuple[float, float, float]``), else None."""
    args = typing.get_args(hint)
    if typing.get_origin(hint) is tuple and args and Ellipsis not in args:
        return len(args)
    return None


def _numeric(hint: Any) -> bool:
    """True for float fields and tuples of floats: those accept ``"pi/2"``-style strings."""
    if hint is float:
        return True
    args = typing.get_args(hint)
    return bool(args) and all(a is float or a is Ellipsis for a in args)


def make_controller(name: str, params: Any) -> Controller:
    """Instantiate controller ``name`` (any name the registry resolves) with its ``params``."""
    return controller_class(name)(params)
