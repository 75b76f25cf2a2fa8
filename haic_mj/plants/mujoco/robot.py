"""The MuJoCo plant: a Cody-like differential-drive robot, batched over B runs.

It implements the :class:`~haic_mj.plants.base.Plant` contract on ``models/cody/scene.xml``:

* ``apply(u, T)`` turns ``u = (v, ω)`` into wheel-speed commands of the two velocity servos,
  ``ω_R = (v + ω b/2)/r`` and ``ω_L = (v − ω b/2)/r``, and holds them for ``T / timestep``
  physics steps (T must be a whole multiple of the timestep, as in dm_control);
* ``pose`` is what the motion-capture system sees: x, y of the ``mocap`` site
  (``framepos`` sensor) and the yaw of its ``framequat``, wrapped to (−π, π];
* ``diagnostics`` says how far the robot is from the ideal unicycle during the last period
  (wheel slip, lateral slip, wheel speeds, MuJoCo warnings).

What the plant knows of its model (ids, ``r``, ``b``, the rest pose) is one
:class:`~haic_mj.plants.mujoco.model.ModelFacts`, built from the plant's parameters.

All B runs share one ``MjModel`` and each has its own ``MjData``; a disturbance that changes
the physics of some runs (friction, drivetrain, casters) gives those runs their own copy
of the model first, so the others are untouched. The methods disturbances call are those
of :data:`haic_mj.plants.base.CAPABILITIES`:

================ ===========================================================================
capability       methods
================ ===========================================================================
``friction``     :meth:`~MujocoRobot.set_floor_friction`, :meth:`~MujocoRobot.set_wheel_friction`,
                 :meth:`~MujocoRobot.set_friction_patches`
``drivetrain``   :meth:`~MujocoRobot.set_drivetrain`
``caster``       :meth:`~MujocoRobot.block_caster`
``push``         :meth:`~MujocoRobot.push`
================ ===========================================================================

The runs of a batch advance in lockstep, period by period, each stepped in C on its own
data (:mod:`~haic_mj.plants.mujoco.stepping`), so run ``i`` gives bitwise the same result
whatever ``B`` is and however many threads step the batch.
"""

from __future__ import annotations

import copy
from typing import ClassVar

import mujoco
import numpy as np

from haic_mj import constants as C
from haic_mj.plants.base import Contacts, Plant
from haic_mj.plants.mujoco.diagnostics import (
    MUJOCO_DIAGNOSTICS,
    MUJOCO_PANELS,
    SLIP_TINT,
    empty_diagnostics,
    summarise,
)
from haic_mj.plants.mujoco.geoms import geom_description
from haic_mj.plants.mujoco.model import ModelFacts, jam_caster, set_tyres
from haic_mj.plants.mujoco.params import MujocoParams
from haic_mj.plants.mujoco.stepping import Lockstep
from haic_mj.signals import Panel, SignalSpec, Tint

#: MuJoCo's warning types in index order of ``data.warning`` (mjWARN_INERTIA, ... BADCTRL).
_WARNING_NAMES = [
    name
    for name, value in sorted(mujoco.mjtWarning.__members__.items(), key=lambda kv: int(kv[1]))
    if name != "mjNWARNING"
]


class MujocoRobot(Plant):
    """Cody in MuJoCo, behind the Plant contract (see module docstring).

    The batch size B is set by :meth:`reset` (the number of rows of ``pose0``), as for the
    ideal unicycle, so the two plants are interchangeable.

    Args:
        params: the scenario's plant section (default: every key at its default). Its
            ``scene`` (default ``models/cody/scene.xml``) is looked up among the shipped
            models when it does not exist from the working directory
            (:func:`~haic_mj.plants.mujoco.params.resolve_scene`); ``threads`` step the
            runs of a batch at once (results do not depend on it); the other keys are
            written into the model when it is built (:class:`ModelFacts`).

    Attributes:
        facts: the :class:`~haic_mj.plants.mujoco.model.ModelFacts` of the model.
        model: the shared, compiled ``mujoco.MjModel`` (parameters written).
        data: one ``mujoco.MjData`` per run (empty before :meth:`reset`).
    """

    Params: ClassVar[type] = MujocoParams
    #: A batch's runs step in lockstep (controller and metrics once per period for all).
    batched: ClassVar[bool] = True
    #: At most this many runs a batch, so an interrupted scenario loses little (--resume).
    max_batch: ClassVar[int | None] = 32
    capabilities: ClassVar[frozenset[str]] = frozenset({"push", "friction", "drivetrain", "caster"})
    diagnostic_specs: ClassVar[tuple[SignalSpec, ...]] = MUJOCO_DIAGNOSTICS
    panels: ClassVar[tuple[Panel, ...]] = MUJOCO_PANELS
    trajectory_tint: ClassVar[Tint | None] = SLIP_TINT
    #: Finished runs stand still: a lockstep period steps only the active ones.
    skips_inactive: ClassVar[bool] = True

    @classmethod
    def scene_geoms(cls, params: MujocoParams) -> list[dict]:
        """The scene's geoms as plain data for viewers (:func:`geom_description`)."""
        return geom_description(params.scene or None)

    def __init__(self, params: MujocoParams | None = None) -> None:
        self.params = params = params or MujocoParams()
        self.facts = ModelFacts(params)
        self.model = self.facts.model
        self._lockstep = Lockstep(self.model, params.threads)
        self.data: list[mujoco.MjData] = []
        self._diag: dict[str, np.ndarray] = {}
        self._warn_seen = self._warn_total = np.zeros((0, len(_WARNING_NAMES)), dtype=np.int64)

    def check_period(self, T: float) -> None:
        """ValueError unless ``T`` is a whole number of physics steps."""
        self.facts.substeps(T)

    @property
    def floor_friction(self) -> float:
        """The model's floor sliding friction (before per-run disturbances)."""
        return float(self.model.geom_friction[self.facts.floor, 0])

    @property
    def batch_size(self) -> int:
        """Number of runs B (0 before the first :meth:`reset`)."""
        return len(self.data)

    # --- Plant contract ------------------------------------------------------------------
    def reset(self, pose0: np.ndarray) -> None:
        """Put run i at rest on the floor at global pose ``pose0[i] = [x, y, θ]``.

        Creates B fresh ``MjData`` (time 0, warnings cleared). The chassis gets the height
        and tilt it settles to on the floor, so nothing is dropped; x, y, θ are then those
        of the mocap site, so ``pose`` reads back ``pose0`` exactly.
        """
        pose0 = self._as_poses(pose0)
        m = self.model
        self.data = [mujoco.MjData(m) for _ in range(pose0.shape[0])]
        self._models = [m] * pose0.shape[0]  # shared until a disturbance changes one run
        self._patches: dict[int, list] = {}
        self._wheel_base: dict[int, tuple] = {}  # per-tyre friction outside patches
        for d, p in zip(self.data, pose0, strict=True):
            mujoco.mj_resetDataKeyframe(m, d, m.key(C.HOME_KEY).id)
            d.ctrl[:] = 0.0
            self.facts.place(m, d, p)
        B = pose0.shape[0]
        self._warn_seen = np.zeros((B, len(_WARNING_NAMES)), dtype=np.int64)
        self._warn_total = np.zeros((B, len(_WARNING_NAMES)), dtype=np.int64)
        self._diag = empty_diagnostics(B)

    def set_pose(self, mask: np.ndarray, pose: np.ndarray) -> None:
        """Teleport the runs where ``mask`` is true (a kidnap), at rest, velocities zeroed.

        Args:
            mask: ``(B,)`` bool, the runs to move; the others are untouched.
            pose: ``(B, 3)`` (rows where ``mask`` is false are ignored) or ``(mask.sum(), 3)``
                global poses ``[x, y, θ]``.

        Time, commands and warning counters carry on (the robot was picked up and put
        down, the simulation did not restart).
        """
        self._require_reset()
        mask = np.asarray(mask, dtype=bool).reshape(-1)
        if mask.shape[0] != self.batch_size:
            raise ValueError(
                f"mask has {mask.shape[0]} entries, the plant has B = {self.batch_size}"
            )
        pose = self._as_poses(pose)
        if pose.shape[0] == self.batch_size:
            pose = pose[mask]
        elif pose.shape[0] != int(mask.sum()):
            raise ValueError(
                f"pose has {pose.shape[0]} rows; expected B = {self.batch_size} or "
                f"mask.sum() = {int(mask.sum())}"
            )
        for i, p in zip(np.flatnonzero(mask), pose, strict=True):
            self.facts.place(self._models[i], self.data[i], p)
            self._update_warnings(int(i))  # before the next period's rollout clears the counters

    def apply(self, u: np.ndarray, T: float, active: np.ndarray | None = None) -> None:
        """Hold ``u = (v, ω)`` ``(B, 2)`` for the control period ``T`` (s).

        The wheel-speed commands are clipped to the servos' range; every run in
        ``active`` (default: all) then takes ``T / timestep`` physics steps, all of them in
        lockstep (:mod:`~haic_mj.plants.mujoco.stepping`); the others stand still.
        Diagnostics are over every substep of the period (the rollout returns them all).

        Raises:
            ValueError: if ``T`` is not a whole multiple of the timestep, or ``u`` has the
                wrong shape.
        """
        self._require_reset()
        f = self.facts
        n = f.substeps(T)
        u = np.asarray(u, dtype=float)
        if u.shape != (self.batch_size, 2):
            raise ValueError(f"u must have shape ({self.batch_size}, 2), got {u.shape}")
        cmd = f.wheel_speeds(u)
        lo, hi = f.wheel_speed_limit
        saturated = np.any((cmd < lo) | (cmd > hi), axis=1).astype(float)
        cmd = np.clip(cmd, lo, hi)
        if self.params.wheel_speed_resolution is not None:  # a command of finite resolution
            step = self.params.wheel_speed_resolution
            cmd = np.clip(np.round(cmd / step) * step, lo, hi)
        rows = np.arange(self.batch_size) if active is None else np.flatnonzero(active)
        for i in rows.tolist():
            self.data[i].ctrl[f.act] = cmd[i]
            self._apply_patches(i)
        states = self._lockstep.step(
            [self._models[i] for i in rows], [self.data[i] for i in rows], n, rows
        )
        diag = empty_diagnostics(self.batch_size)
        diag["saturated"] = saturated
        qpos, qvel = self._lockstep.qpos(states), self._lockstep.qvel(states)
        qa, da = f.root_qpos, f.root_dof
        summarise(diag, rows, qpos[..., qa + 3 : qa + 7], qvel[..., da : da + 3],
                  qvel[..., da + 3 : da + 6], qvel[..., f.wheel_dofs], f.wheel_radius,
                  f.wheel_offsets)  # fmt: skip
        # Each period starts its runs' counters from zero, so this period's are new.
        now = self._lockstep.counts[:, : len(_WARNING_NAMES)]
        self._warn_total[rows] += now
        self._warn_seen[rows] = now
        diag["warnings"] = self._warn_total.sum(axis=1).astype(float)
        self._diag = diag

    @property
    def pose(self) -> np.ndarray:
        """True global pose ``(B, 3) = [x, y, θ]`` from the motion-capture sensors."""
        self._require_reset()
        return self.facts.pose(np.array([d.sensordata for d in self.data]))

    @property
    def diagnostics(self) -> dict[str, np.ndarray]:
        """Per-run ``(B,)`` float arrays over the last :meth:`apply` (zeros before one).

        ========================= ======================================================
        key                       meaning (over the ``T / timestep`` substeps)
        ========================= ======================================================
        ``slip_left``,            mean longitudinal slip ratio ``1 − v_ground / (r q̇)``
        ``slip_right``            of each wheel: ``v_ground`` the wheel centre's speed
                                  along the heading, ``r q̇`` its rim speed; 0 at a
                                  substep where ``|r q̇| < RIM_SPEED_EPS`` (1 cm/s). 0 = rolling,
                                  > 0 spinning (traction), < 0 skidding (braking).
        ``slip_left_peak``,       the largest ``|slip|`` of that wheel over the substeps
        ``slip_right_peak``
        ``lateral_slip``          mean ``|v_lat|`` (m/s), the axle midpoint's speed
                                  across the heading; 0 for the ideal unicycle
        ``lateral_slip_peak``     the largest ``|v_lat|`` (m/s)
        ``wheel_speed_left``,     mean wheel joint speed ``q̇`` (rad/s, + forward)
        ``wheel_speed_right``
        ``saturated``             1.0 if a wheel command was clipped to the servo range
        ``warnings``              MuJoCo warnings since :meth:`reset`, summed over all
                                  warning types (``data.warning[i].number``); > 0 means
                                  the run is unreliable, see :meth:`warnings`
        ========================= ======================================================
        """
        return {k: v.copy() for k, v in self._diag.items()}

    # --- MuJoCo health -------------------------------------------------------------------
    @property
    def ok(self) -> np.ndarray:
        """``(B,)`` bool: True where MuJoCo has raised no warning since :meth:`reset`."""
        return self._warn_total.sum(axis=1) == 0

    def warnings(self, i: int) -> list[str]:
        """The MuJoCo warnings of run ``i`` since reset, e.g. ``["mjWARN_BADQACC x1 (info 3)"]``.

        The runner ends a run whose list is not empty and keeps the text as the reason.
        The last info is MuJoCo's ``lastinfo`` (e.g. the offending dof index).
        """
        self._require_reset()
        d = self.data[i]
        return [
            f"{name} x{int(self._warn_total[i, k])} (info {int(d.warning[k].lastinfo)})"
            for k, name in enumerate(_WARNING_NAMES)
            if self._warn_total[i, k] > 0
        ]

    # --- capabilities: what disturbances change in one run -------------------------------
    def _own_model(self, i: int) -> mujoco.MjModel:
        """Run ``i``'s model, copied from the shared one the first time it is changed."""
        if self._models[i] is self.model:
            self._models[i] = copy.deepcopy(self.model)
        return self._models[i]

    def set_floor_friction(self, i: int, friction: float) -> None:
        """Sliding friction of the floor (and so of both tyres) in run ``i``."""
        self._own_model(i).geom_friction[self.facts.floor, 0] = float(friction)

    def set_wheel_friction(self, i: int, left: float | None, right: float | None) -> None:
        """Per-tyre sliding friction in run ``i``; ``None`` gives a tyre back to the floor's
        (:func:`~haic_mj.plants.mujoco.model.set_tyres`)."""
        self._wheel_base[i] = (left, right)
        set_tyres(self._own_model(i), self.model, left, right)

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
        left, right = (v if v is not None else b for v, b in zip(values, base, strict=True))
        set_tyres(self._own_model(i), self.model, left, right)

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
        m, dofs, act = self._own_model(i), self.facts.wheel_dofs, self.facts.act
        if frictionloss is not None:
            m.dof_frictionloss[dofs] = np.asarray(frictionloss, dtype=float)
        if torque_limit is not None:
            lim = np.asarray(torque_limit, dtype=float)
            m.actuator_forcerange[act, 0] = -lim
            m.actuator_forcerange[act, 1] = lim
        if gain is not None:
            # Velocity servo: force = kv (ctrl − qvel) = gainprm[0]·ctrl + biasprm[2]·qvel.
            g = np.asarray(gain, dtype=float)
            m.actuator_gainprm[act, 0] = self.model.actuator_gainprm[act, 0] * g
            m.actuator_biasprm[act, 2] = self.model.actuator_biasprm[act, 2] * g

    def block_caster(self, i: int, which: str, friction: float) -> None:
        """A caster jammed by dirt (thesis 5-1): its contact gets sliding friction."""
        name = C.FRONT_CASTER_GEOM if which == "front" else C.REAR_CASTER_GEOM
        jam_caster(self._own_model(i), name, friction)

    def push(self, i: int, force_xy: tuple[float, float], torque_z: float = 0.0) -> None:
        """Apply a world-frame force (N) and yaw torque (N·m) to the chassis of run ``i``
        until changed; ``push(i, (0, 0))`` ends it."""
        f = self.data[i].xfrc_applied[self.facts.chassis]
        f[:] = 0.0
        f[0], f[1], f[5] = float(force_xy[0]), float(force_xy[1]), float(torque_z)

    def contacts(self, i: int) -> Contacts:
        """Run ``i``'s active contacts as the last physics step of the period solved them
        (positions at that step's start, 2 ms before the period's end; the forces MuJoCo
        applied over it), each force the one acting on the robot, in the world frame."""
        m, d = self._models[i], self._lockstep.solved(i, self.data[i])
        n = d.ncon
        points, normal, friction = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3))
        f6 = np.zeros(6)
        for j in range(n):
            c = d.contact[j]
            if c.efc_address < 0:  # excluded or inactive: it exerted no force
                continue
            mujoco.mj_contactForce(m, d, j, f6)
            frame = c.frame.reshape(3, 3)  # rows: the normal (geom1 -> geom2), 2 tangents
            on_robot = 1.0 if m.body_rootid[m.geom_bodyid[c.geom2]] != 0 else -1.0
            points[j] = c.pos
            normal[j] = on_robot * f6[0] * frame[0]
            friction[j] = on_robot * (f6[1] * frame[1] + f6[2] * frame[2])
        return Contacts(points, normal, friction)

    # --- internals -----------------------------------------------------------------------
    def _require_reset(self) -> None:
        if not self.data:
            raise RuntimeError("MujocoRobot: call reset(pose0) before using the plant")

    @staticmethod
    def _as_poses(pose: np.ndarray) -> np.ndarray:
        pose = np.asarray(pose, dtype=float)
        if pose.ndim != 2 or pose.shape[1] != 3:
            raise ValueError(f"poses must have shape (B, 3) = [x, y, θ], got {pose.shape}")
        if not np.all(np.isfinite(pose)):
            raise ValueError("poses must be finite")
        return pose

    def _update_warnings(self, i: int) -> None:
        """Accumulate run i's warning counters (a rollout or MuJoCo's auto-reset zeroes them)."""
        now = np.array(self.data[i].warning.number, dtype=np.int64)  # vectorised: ~0.5 µs
        now = now[: len(_WARNING_NAMES)]
        seen = self._warn_seen[i]
        if not (now.any() or seen.any()):  # nearly every period: nothing to count
            return
        self._warn_total[i] += np.where(now >= seen, now - seen, now)
        self._warn_seen[i] = now
