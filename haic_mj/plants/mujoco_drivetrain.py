"""Physical parameters of Cody's drivetrain, tyres and casters, applied at build time.

The thesis names the disturbances its model lacks (5-1, 5-2): wheels that "do not move
when small amounts of control input are applied" (a breakaway torque and viscous loss in
the gearbox, possibly unequal left and right), wheels that lose grip (three rubber bands
per 3D-printed wheel: the tyre friction) and omni rollers blocked by dirt (caster
resistance). These are the optional scenario keys of
:class:`~haic_mj.plants.mujoco_spec.MujocoParams` read here; the calibration study
(``scenarios/thesis_calibration.yaml``, docs/calibration.md) grids over them.

:func:`per_wheel` validates one key (a number for both sides or a ``[left, right]``
pair) and is what ``MujocoParams`` calls, so a bad value is reported at its key;
:func:`apply_physical_params` writes the values into a compiled ``MjModel``. A key left at
``None`` leaves the model as compiled, so the default model is bitwise unchanged. This
module does not import ``mujoco``: it only writes arrays of the model it is given.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from haic_mj import constants as C

if TYPE_CHECKING:
    import mujoco

__all__ = ["PHYSICAL_KEYS", "apply_physical_params", "per_wheel", "side_scales"]

#: The MujocoParams fields applied here, in the order they are applied.
PHYSICAL_KEYS = (
    "wheel_frictionloss",
    "wheel_damping",
    "wheel_imbalance",
    "tire_friction",
    "caster_friction",
)


def per_wheel(value: Any, low: float, high: float, *, low_open: bool = False):
    """``value`` as ``None``, a number or a ``(first, second)`` pair, each in range.

    Raises:
        ValueError: one line saying what is allowed (the scenario loader adds the key).
    """
    if value is None:
        return None
    pair = isinstance(value, Sequence) and not isinstance(value, str)
    items = list(value) if pair else [value]
    if pair and len(items) != 2:
        raise ValueError(f"a number or a pair [left, right], got {len(items)} values")
    out = []
    for x in items:
        if isinstance(x, bool) or not isinstance(x, int | float) or not np.isfinite(x):
            raise ValueError(f"must be a finite number, got {x!r}")
        ok = (low < x if low_open else low <= x) and x <= high
        if not ok:
            bracket = "(" if low_open else "["
            raise ValueError(f"must be in {bracket}{low:g}, {high:g}], got {x!r}")
        out.append(float(x))
    return tuple(out) if pair else out[0]


def _pair(value: float | Sequence[float]) -> np.ndarray:
    """A number for both sides or a pair, as a float array of two."""
    arr = np.asarray(value, dtype=float)
    return np.repeat(arr, 2) if arr.ndim == 0 else arr


def side_scales(imbalance: float | None) -> np.ndarray:
    """Per-wheel factors ``(1 − a, 1 + a)`` of ``wheel_imbalance`` ``a`` (left, right).

    One number so a grid can vary how unequal the wheels are at the same mean resistance:
    ``a = 0.5`` makes the right wheel's breakaway torque and damping three times the left's.
    """
    a = 0.0 if imbalance is None else float(imbalance)
    return np.array([1.0 - a, 1.0 + a])


def apply_physical_params(model: mujoco.MjModel, params: Any, *, drivetrain: bool = True) -> None:
    """Write ``params``' drivetrain, tyre and caster keys into ``model`` (in place).

    * ``wheel_frictionloss`` / ``wheel_damping``: the wheel joints' ``frictionloss``
      (breakaway torque, N·m) and ``damping`` (N·m·s/rad); ``None`` keeps the model's;
    * ``wheel_imbalance``: both of them scaled per wheel by :func:`side_scales`;
    * ``tire_friction``: per-tyre sliding friction; the tyre's geom priority is raised
      above the floor's, so MuJoCo takes the tyre's value for the tyre–floor pair (the
      mechanism of ``set_wheel_friction``);
    * ``caster_friction``: ``(front, rear)`` sliding friction of the caster contacts
      (condim 3), an omni roller that drags instead of rolling; 0 keeps it frictionless.

    ``params`` is a :class:`~haic_mj.plants.mujoco_spec.MujocoParams` (or anything with
    these attributes), validated already. With ``drivetrain=False`` (the plant's
    ``drivetrain_resistance: false``, an ideal drive) the three wheel keys are left out.
    """
    dofs = np.array(
        [int(model.joint(n).dofadr[0]) for n in (C.LEFT_WHEEL_JOINT, C.RIGHT_WHEEL_JOINT)]
    )
    loss = getattr(params, "wheel_frictionloss", None)
    damping = getattr(params, "wheel_damping", None)
    imbalance = getattr(params, "wheel_imbalance", None)
    if not drivetrain:
        loss = damping = imbalance = None
    if loss is not None:
        model.dof_frictionloss[dofs] = _pair(loss)
    if damping is not None:
        model.dof_damping[dofs] = _pair(damping)
    if imbalance is not None:
        scale = side_scales(imbalance)
        model.dof_frictionloss[dofs] = model.dof_frictionloss[dofs] * scale
        model.dof_damping[dofs] = model.dof_damping[dofs] * scale
    _apply_tyres(model, getattr(params, "tire_friction", None))
    _apply_casters(model, getattr(params, "caster_friction", None))


def _apply_tyres(model: mujoco.MjModel, friction: float | Sequence[float] | None) -> None:
    if friction is None:
        return
    floor_priority = int(model.geom_priority[model.geom(C.FLOOR_GEOM).id])
    for name, value in zip((C.LEFT_TIRE_GEOM, C.RIGHT_TIRE_GEOM), _pair(friction), strict=True):
        g = model.geom(name).id
        model.geom_priority[g] = floor_priority + 1
        model.geom_friction[g, 0] = float(value)


def _apply_casters(model: mujoco.MjModel, friction: float | Sequence[float] | None) -> None:
    if friction is None:
        return
    for name, value in zip((C.FRONT_CASTER_GEOM, C.REAR_CASTER_GEOM), _pair(friction), strict=True):
        if value > 0.0:
            g = model.geom(name).id
            model.geom_condim[g] = 3
            model.geom_friction[g, 0] = float(value)
