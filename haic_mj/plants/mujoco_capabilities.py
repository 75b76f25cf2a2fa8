"""The MuJoCo plant's capabilities: the methods disturbances call to change one run.

:class:`MujocoCapabilities` is a mixin of :class:`~haic_mj.plants.mujoco_robot.MujocoRobot`
holding the methods behind :data:`~haic_mj.plants.mujoco_spec.MUJOCO_CAPABILITIES`
(names and signatures in :data:`haic_mj.plants.base.CAPABILITIES`):

================ ===========================================================================
capability       methods
================ ===========================================================================
``friction``     :meth:`~MujocoCapabilities.set_floor_friction`,
                 :meth:`~MujocoCapabilities.set_wheel_friction`,
                 :meth:`~MujocoCapabilities.set_friction_patches`
``drivetrain``   :meth:`~MujocoCapabilities.set_drivetrain`
``caster``       :meth:`~MujocoCapabilities.block_caster`
``push``         :meth:`~MujocoCapabilities.push`
================ ===========================================================================

A change to the physics of run ``i`` first gives that run its own copy of the shared
model (:meth:`~MujocoCapabilities._own_model`), so the other runs are untouched. The
mixin only uses the plant's state, set by ``MujocoRobot.__init__`` and ``reset``: ``model``
(the shared ``MjModel``), ``data`` (one ``MjData`` per run), ``_models`` (each run's model),
``_patches`` and ``_wheel_base`` (per-run friction patches and per-tyre friction), and the
ids ``_floor``, ``_chassis``, ``_wheel_dofs``, ``_act``. It imports ``mujoco`` only for
type checkers (annotations), never at run time.
"""

from __future__ import annotations

import copy
from typing import TYPE_CHECKING

import numpy as np

from haic_mj import constants as C

if TYPE_CHECKING:
    import mujoco


class MujocoCapabilities:
    """Per-run friction, drivetrain, caster and push changes (see the module docstring)."""

    model: mujoco.MjModel
    data: list[mujoco.MjData]
    _models: list[mujoco.MjModel]
    _patches: dict[int, list]
    _wheel_base: dict[int, tuple]
    _floor: int
    _chassis: int
    _wheel_dofs: np.ndarray
    _act: np.ndarray

    def _own_model(self, i: int) -> mujoco.MjModel:
        """Run ``i``'s model, copied from the shared one the first time it is changed."""
        if self._models[i] is self.model:
            self._models[i] = copy.deepcopy(self.model)
        return self._models[i]

    # --- friction ------------------------------------------------------------------------
    def set_floor_friction(self, i: int, friction: float) -> None:
        """Sliding friction of the floor (and so of both tyres) in run ``i``."""
        self._own_model(i).geom_friction[self._floor, 0] = float(friction)

    def set_wheel_friction(self, i: int, left: float | None, right: float | None) -> None:
        """Per-tyre sliding friction in run ``i``; ``None`` gives a tyre back to the floor's.

        A tyre with its own friction gets a geom priority above the floor's, so MuJoCo
        uses the tyre's value for that contact pair instead of the floor's.
        """
        self._wheel_base[i] = (left, right)
        self._set_tyres(i, left, right)

    def _set_tyres(self, i: int, left: float | None, right: float | None) -> None:
        m = self._own_model(i)
        floor_priority = int(self.model.geom_priority[self._floor])
        for name, value in ((C.LEFT_TIRE_GEOM, left), (C.RIGHT_TIRE_GEOM, right)):
            g = m.geom(name).id
            if value is None:
                m.geom_priority[g] = self.model.geom_priority[g]
            else:
                m.geom_priority[g] = floor_priority + 1
                m.geom_friction[g, 0] = float(value)

    def set_friction_patches(self, i: int, patches: list[tuple[float, float, float, float]]):
        """Low-friction patches ``(x, y, radius, friction)`` on the floor of run ``i``.

        Checked once per control period at each tyre's contact point: a tyre inside a patch
        takes the patch's friction (the robot moves at most a few cm per period).
        """
        self._own_model(i)
        self._patches[i] = list(patches)

    def _apply_patches(self, i: int) -> None:
        """Give run ``i``'s tyres the friction of the patch they are on (before a period)."""
        patches = self._patches.get(i)
        if not patches:
            return
        d = self.data[i]
        values = []
        for name in (C.LEFT_TIRE_GEOM, C.RIGHT_TIRE_GEOM):
            xy = d.geom_xpos[self.model.geom(name).id, :2]
            inside = [f for (px, py, rad, f) in patches if np.hypot(xy[0] - px, xy[1] - py) < rad]
            values.append(min(inside) if inside else None)
        base = self._wheel_base.get(i, (None, None))
        self._set_tyres(i, *(v if v is not None else b for v, b in zip(values, base, strict=True)))

    # --- drivetrain and casters ----------------------------------------------------------
    def set_drivetrain(
        self,
        i: int,
        frictionloss: tuple[float, float] | None = None,
        torque_limit: tuple[float, float] | None = None,
        gain: tuple[float, float] | None = None,
    ) -> None:
        """Drivetrain of run ``i``, per wheel ``(left, right)``: breakaway torque (N·m, a
        deadband), motor torque limit (N·m) and servo gain scale (1 = as modelled; below 1
        a weaker wheel that lags its command)."""
        m = self._own_model(i)
        if frictionloss is not None:
            m.dof_frictionloss[self._wheel_dofs] = np.asarray(frictionloss, dtype=float)
        if torque_limit is not None:
            lim = np.asarray(torque_limit, dtype=float)
            m.actuator_forcerange[self._act, 0] = -lim
            m.actuator_forcerange[self._act, 1] = lim
        if gain is not None:
            # Velocity servo: force = kv (ctrl − qvel) = gainprm[0]·ctrl + biasprm[2]·qvel.
            g = np.asarray(gain, dtype=float)
            m.actuator_gainprm[self._act, 0] = self.model.actuator_gainprm[self._act, 0] * g
            m.actuator_biasprm[self._act, 2] = self.model.actuator_biasprm[self._act, 2] * g

    def block_caster(self, i: int, which: str, friction: float) -> None:
        """A caster jammed by dirt (thesis 5-1): its contact gets sliding friction."""
        m = self._own_model(i)
        g = m.geom(C.FRONT_CASTER_GEOM if which == "front" else C.REAR_CASTER_GEOM).id
        m.geom_condim[g] = 3
        m.geom_friction[g, 0] = float(friction)

    # --- external forces -----------------------------------------------------------------
    def push(self, i: int, force_xy: tuple[float, float], torque_z: float = 0.0) -> None:
        """Apply a world-frame force (N) and yaw torque (N·m) to the chassis of run ``i``
        until changed; ``push(i, (0, 0))`` ends it."""
        f = self.data[i].xfrc_applied[self._chassis]
        f[:] = 0.0
        f[0], f[1], f[5] = float(force_xy[0]), float(force_xy[1]), float(torque_z)
