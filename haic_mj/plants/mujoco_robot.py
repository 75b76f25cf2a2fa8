"""The MuJoCo plant: a Cody-like differential-drive robot, batched over B runs.

It implements the :class:`~haic_mj.plants.base.Plant` contract on ``models/cody/scene.xml``:

* ``apply(u, T)`` turns ``u = (v, ω)`` into wheel-speed commands of the two velocity servos,
  ``ω_R = (v + ω b/2)/r`` and ``ω_L = (v − ω b/2)/r``, and holds them for ``T / timestep``
  physics steps (T must be a whole multiple of the timestep, as in dm_control);
* ``pose`` is what the motion-capture system sees: x, y of the ``mocap`` site
  (``framepos`` sensor) and the yaw of its ``framequat``, wrapped to (−π, π];
* ``diagnostics`` says how far the robot is from the ideal unicycle during the last period
  (wheel slip, lateral slip, wheel speeds, MuJoCo warnings).

The wheel radius ``r`` and track width ``b`` are read from the compiled model (tire geom
size, tire centre distance), never restated here, so editing the MJCF is enough.

All B runs share one ``MjModel`` and each has its own ``MjData``; a disturbance that changes
the physics of some runs (friction, drivetrain, casters) gives those runs their own copy
of the model first, so the others are untouched. The runs of a batch advance in
lockstep, period by period, each stepped in C on its own data
(:mod:`~haic_mj.plants.mujoco_stepping`), so run ``i`` gives bitwise the same result
whatever ``B`` is and however many threads step the batch.

The plant is split by concern over the ``plants/mujoco_*`` modules, and every public name
of them is importable from here:

* :mod:`~haic_mj.plants.mujoco_spec`: what the plant declares (``MujocoParams``,
  ``MUJOCO_DIAGNOSTICS``, panels, capabilities, sampling constants), without ``mujoco``;
* :mod:`~haic_mj.plants.mujoco_stepping`: a period of the whole batch in lockstep;
* :mod:`~haic_mj.plants.mujoco_diagnostics`: slip and wheel speeds from sampled velocities;
* :mod:`~haic_mj.plants.mujoco_capabilities`: the methods disturbances call (a mixin);
* :mod:`~haic_mj.plants.mujoco_geoms`: ``geom_description``, the scene for viewers;
* this module: the plant itself (model facts, reset, stepping, pose, warnings).

Only this module, :mod:`~haic_mj.plants.mujoco_stepping` and
:mod:`~haic_mj.plants.mujoco_geoms` import ``mujoco``
(docs/architecture.md).
"""

from __future__ import annotations

from os import PathLike
from pathlib import Path
from typing import ClassVar

import mujoco
import numpy as np

from haic_mj import constants as C
from haic_mj.frames import quat_yaw, wrap_angle, yaw_quat
from haic_mj.plants.mujoco_capabilities import MujocoCapabilities
from haic_mj.plants.mujoco_diagnostics import empty_diagnostics, summarise
from haic_mj.plants.mujoco_drivetrain import apply_physical_params
from haic_mj.plants.mujoco_geoms import GEOM_TYPE_NAMES, geom_description, quat_mul
from haic_mj.plants.mujoco_spec import (
    DIAGNOSTIC_KEYS,
    MUJOCO_CAPABILITIES,
    MUJOCO_DIAGNOSTICS,
    MUJOCO_PANELS,
    PERIOD_RTOL,
    RIM_SPEED_EPS,
    SETTLE_TIME,
    MujocoParams,
    resolve_scene,
)
from haic_mj.plants.mujoco_stepping import Lockstep
from haic_mj.signals import Panel, SignalSpec

__all__ = [
    "DIAGNOSTIC_KEYS",
    "GEOM_TYPE_NAMES",
    "MUJOCO_CAPABILITIES",
    "MUJOCO_DIAGNOSTICS",
    "MUJOCO_PANELS",
    "RIM_SPEED_EPS",
    "SETTLE_TIME",
    "MujocoCapabilities",
    "MujocoParams",
    "MujocoRobot",
    "geom_description",
    "resolve_scene",
]

#: MuJoCo's warning types in index order of ``data.warning`` (mjWARN_INERTIA, ... BADCTRL).
_WARNING_NAMES = [
    name
    for name, value in sorted(mujoco.mjtWarning.__members__.items(), key=lambda kv: int(kv[1]))
    if name != "mjNWARNING"
]


class MujocoRobot(MujocoCapabilities):
    """Cody in MuJoCo, behind the Plant contract (see module docstring).

    The batch size B is set by :meth:`reset` (the number of rows of ``pose0``), as for the
    ideal unicycle, so the two plants are interchangeable.

    Args:
        scene: MJCF scene to load; default ``models/cody/scene.xml``. A relative path that
            does not exist from the working directory is looked up among the models
            shipped with the package, so scenario files can say
            ``models/cody/scene.xml`` from anywhere.
        floor_friction: sliding friction of the floor, which is the tire–floor friction
            (the floor's geom priority beats the tires'); ``None`` keeps the model's 0.8.
        threads: Python threads stepping the runs of a batch at once (results do not
            depend on it).
        drivetrain_resistance: ``False`` zeroes the wheel joints' ``frictionloss`` and
            ``damping`` (the gearbox resistance the thesis reports), leaving an almost
            ideal drive for comparisons with the unicycle.
        physical: the scenario's plant parameters; their drivetrain, tyre and caster keys
            (``plants/mujoco_drivetrain.py``) are written into the model when it is built.

    Attributes:
        model: the shared, compiled ``mujoco.MjModel`` (overrides applied).
        data: one ``mujoco.MjData`` per run (empty before :meth:`reset`).
        timestep: physics step (s).
        wheel_radius: tire radius r (m), from the left tire geom's size.
        track_width: distance b between the tire centres (m), from the kinematics.
        wheel_speed_limit: ``(low, high)`` wheel-speed command range (rad/s), the servos'
            ``ctrlrange``; commands beyond it are clipped and flagged as ``saturated``.
    """

    Params: ClassVar[type] = MujocoParams
    #: A batch's runs step in lockstep (controller and metrics once per period for all).
    batched: ClassVar[bool] = True
    #: At most this many runs a batch, so an interrupted scenario loses little (--resume).
    max_batch: ClassVar[int] = 32
    capabilities: ClassVar[frozenset[str]] = MUJOCO_CAPABILITIES
    diagnostic_specs: ClassVar[tuple[SignalSpec, ...]] = MUJOCO_DIAGNOSTICS
    panels: ClassVar[tuple[Panel, ...]] = MUJOCO_PANELS

    @classmethod
    def from_params(cls, params: MujocoParams) -> MujocoRobot:
        return cls(
            params.scene or None,
            floor_friction=params.floor_friction,
            drivetrain_resistance=params.drivetrain_resistance,
            threads=params.threads,
            physical=params,
        )

    @classmethod
    def scene_geoms(cls, params: MujocoParams) -> list[dict]:
        """The scene's geoms as plain data for viewers (:func:`geom_description`)."""
        return geom_description(params.scene or None)

    def check_period(self, T: float) -> None:
        """ValueError unless ``T`` is a whole number of physics steps."""
        self.substeps(T)

    def __init__(
        self,
        scene: str | PathLike[str] | None = None,
        *,
        floor_friction: float | None = None,
        drivetrain_resistance: bool = True,
        wheel_frictionloss: float | None = None,
        threads: int = 1,
        physical: MujocoParams | None = None,
    ) -> None:
        path = resolve_scene(scene)
        try:
            self._build(path, floor_friction, drivetrain_resistance, wheel_frictionloss, physical)
            self._lockstep = Lockstep(self.model, threads)
        except KeyError as err:  # MuJoCo's lookup by name: a scene without Cody's parts
            raise ValueError(
                f"scene {path}: {err.args[0]} (the plant reads the robot's parts by the names "
                f"of haic_mj/constants.py)"
            ) from None

    def _build(
        self,
        path: Path,
        floor_friction: float | None,
        drivetrain_resistance: bool,
        wheel_frictionloss: float | None,
        physical: MujocoParams | None = None,
    ) -> None:
        self.model = mujoco.MjModel.from_xml_path(str(path))
        m = self.model
        self.timestep = float(m.opt.timestep)

        self._chassis = m.body(C.CHASSIS_BODY).id
        self._floor = m.geom(C.FLOOR_GEOM).id
        root = m.joint(C.ROOT_JOINT)
        if int(root.type[0]) != int(mujoco.mjtJoint.mjJNT_FREE):
            raise ValueError(f"joint {C.ROOT_JOINT!r} in {path} must be a free joint")
        self._root_qpos = int(root.qposadr[0])
        self._root_dof = int(root.dofadr[0])
        wheels = (m.joint(C.LEFT_WHEEL_JOINT), m.joint(C.RIGHT_WHEEL_JOINT))
        self._wheel_dofs = np.array([int(j.dofadr[0]) for j in wheels])
        self._act = np.array(
            [m.actuator(C.LEFT_WHEEL_ACTUATOR).id, m.actuator(C.RIGHT_WHEEL_ACTUATOR).id]
        )
        self._pos_adr = int(m.sensor_adr[m.sensor(C.MOCAP_POS_SENSOR).id])
        self._quat_adr = int(m.sensor_adr[m.sensor(C.MOCAP_QUAT_SENSOR).id])
        # Wheel-body offsets in the chassis frame: the lever arms of the wheel centres.
        wheel_bodies = (m.body(C.LEFT_WHEEL_BODY).id, m.body(C.RIGHT_WHEEL_BODY).id)
        for b in wheel_bodies:
            if int(m.body_parentid[b]) != self._chassis:
                raise ValueError(f"wheel body {m.body(b).name!r} must be a child of the chassis")
        self._wheel_offsets = np.array([m.body_pos[b] for b in wheel_bodies])

        if floor_friction is not None:
            if not floor_friction > 0.0:
                raise ValueError(f"floor_friction must be > 0, got {floor_friction!r}")
            m.geom_friction[self._floor, 0] = float(floor_friction)
        if not drivetrain_resistance:
            m.dof_frictionloss[self._wheel_dofs] = 0.0
            m.dof_damping[self._wheel_dofs] = 0.0
        elif wheel_frictionloss is not None:
            # The drivetrain's breakaway torque (N·m): with the velocity servo's gain kv a
            # wheel stays put until the speed error exceeds frictionloss / kv.
            if not wheel_frictionloss >= 0.0:
                raise ValueError(f"wheel_frictionloss must be >= 0, got {wheel_frictionloss!r}")
            m.dof_frictionloss[self._wheel_dofs] = float(wheel_frictionloss)
        if physical is not None:  # the calibration keys (plants/mujoco_drivetrain.py)
            apply_physical_params(m, physical, drivetrain=drivetrain_resistance)

        self.wheel_radius = self._tire_radius()
        lo, hi = m.actuator_ctrlrange[self._act, 0], m.actuator_ctrlrange[self._act, 1]
        self.wheel_speed_limit = (float(np.max(lo)), float(np.min(hi)))

        # Rest state on the floor: the home keyframe, left to settle with zero commands.
        scratch = mujoco.MjData(m)
        mujoco.mj_resetDataKeyframe(m, scratch, m.key(C.HOME_KEY).id)
        mujoco.mj_forward(m, scratch)
        left, right = m.geom(C.LEFT_TIRE_GEOM).id, m.geom(C.RIGHT_TIRE_GEOM).id
        self.track_width = float(np.linalg.norm(scratch.geom_xpos[left] - scratch.geom_xpos[right]))
        mujoco.mj_step(m, scratch, round(SETTLE_TIME / self.timestep))
        q_rest = scratch.qpos[self._root_qpos + 3 : self._root_qpos + 7].copy()
        #: Chassis height and tilt at rest (yaw removed), reused by every reset / kidnap.
        self._rest_z = float(scratch.qpos[self._root_qpos + 2])
        self._rest_tilt = quat_mul(yaw_quat(-float(quat_yaw(q_rest))), q_rest)

        self.data: list[mujoco.MjData] = []
        self._diag: dict[str, np.ndarray] = {}
        self._warn_seen: np.ndarray = np.zeros((0, len(_WARNING_NAMES)), dtype=np.int64)
        self._warn_total: np.ndarray = np.zeros((0, len(_WARNING_NAMES)), dtype=np.int64)

    # --- model facts ---------------------------------------------------------------------
    def _tire_radius(self) -> float:
        """Tire radius r from the tire geoms' sizes (left and right must agree)."""
        m = self.model
        radii = []
        for name in (C.LEFT_TIRE_GEOM, C.RIGHT_TIRE_GEOM):
            g = m.geom(name)
            size, gtype = g.size, int(g.type[0])
            if gtype == int(mujoco.mjtGeom.mjGEOM_ELLIPSOID) and not np.isclose(size[0], size[1]):
                raise ValueError(f"tire {name!r}: ellipsoid radii {size[:2]} must be equal")
            if gtype not in (
                int(mujoco.mjtGeom.mjGEOM_ELLIPSOID),
                int(mujoco.mjtGeom.mjGEOM_CYLINDER),
                int(mujoco.mjtGeom.mjGEOM_SPHERE),
            ):
                raise ValueError(f"tire {name!r}: unsupported geom type {gtype}")
            radii.append(float(size[0]))
        if not np.isclose(radii[0], radii[1]):
            raise ValueError(f"left and right tire radii differ: {radii}")
        return radii[0]

    @property
    def floor_friction(self) -> float:
        """The model's floor sliding friction (before per-run disturbances)."""
        return float(self.model.geom_friction[self._floor, 0])

    @property
    def mass(self) -> float:
        """Total mass of the robot (kg), for push impulses."""
        return float(np.sum(self.model.body_mass))  # the world body has no mass

    @property
    def batch_size(self) -> int:
        """Number of runs B (0 before the first :meth:`reset`)."""
        return len(self.data)

    def wheel_speeds(self, u: np.ndarray) -> np.ndarray:
        """Wheel-speed commands ``(B, 2) = [ω_L, ω_R]`` (rad/s) for ``u = (v, ω)``, unclipped."""
        u = np.asarray(u, dtype=float)
        v, w = u[..., 0], u[..., 1]
        half_b, r = 0.5 * self.track_width, self.wheel_radius
        return np.stack([(v - w * half_b) / r, (v + w * half_b) / r], axis=-1)

    def substeps(self, T: float) -> int:
        """Physics steps in a control period ``T``; ValueError unless a whole number ≥ 1."""
        n = round(T / self.timestep)
        if n < 1 or abs(n * self.timestep - T) > PERIOD_RTOL * max(1.0, abs(T)):
            raise ValueError(
                f"control period T = {T!r} s is not a whole multiple of the physics timestep "
                f"{self.timestep} s (T/timestep = {T / self.timestep:.6g}); use T = n × "
                f"{self.timestep} s with an integer n ≥ 1, e.g. 0.1 s = "
                f"{round(0.1 / self.timestep)} steps"
            )
        return n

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
            self._place(d, p)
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
            self._place(self.data[i], p, self._models[i])
            self._update_warnings(int(i))  # before the next period's rollout clears the counters

    def apply(self, u: np.ndarray, T: float, active: np.ndarray | None = None) -> None:
        """Hold ``u = (v, ω)`` ``(B, 2)`` for the control period ``T`` (s).

        The wheel-speed commands are clipped to the servos' range; every run in
        ``active`` (default: all) then takes ``T / timestep`` physics steps, all of them in
        lockstep (:mod:`~haic_mj.plants.mujoco_stepping`); the others stand still.
        Diagnostics are over every substep of the period (the rollout returns them all).

        Raises:
            ValueError: if ``T`` is not a whole multiple of the timestep, or ``u`` has the
                wrong shape.
        """
        self._require_reset()
        n = self.substeps(T)
        u = np.asarray(u, dtype=float)
        if u.shape != (self.batch_size, 2):
            raise ValueError(f"u must have shape ({self.batch_size}, 2), got {u.shape}")
        cmd = self.wheel_speeds(u)
        lo, hi = self.wheel_speed_limit
        saturated = np.any((cmd < lo) | (cmd > hi), axis=1).astype(float)
        cmd = np.clip(cmd, lo, hi)
        rows = np.arange(self.batch_size) if active is None else np.flatnonzero(active)
        for i in rows.tolist():
            self.data[i].ctrl[self._act] = cmd[i]
            self._apply_patches(i)
        states = self._lockstep.step(
            [self._models[i] for i in rows], [self.data[i] for i in rows], n
        )
        diag = empty_diagnostics(self.batch_size)
        diag["saturated"] = saturated
        qpos, qvel = self._lockstep.qpos(states), self._lockstep.qvel(states)
        qa, da = self._root_qpos, self._root_dof
        summarise(diag, rows, qpos[..., qa + 3 : qa + 7], qvel[..., da : da + 3],
                  qvel[..., da + 3 : da + 6], qvel[..., self._wheel_dofs], self.wheel_radius,
                  self._wheel_offsets)  # fmt: skip
        self._warn_seen[rows] = 0  # each rollout starts its run's counters from zero
        for i in rows.tolist():
            self._update_warnings(i)
        diag["warnings"] = self._warn_total.sum(axis=1).astype(float)
        self._diag = diag

    @property
    def pose(self) -> np.ndarray:
        """True global pose ``(B, 3) = [x, y, θ]`` from the motion-capture sensors."""
        self._require_reset()
        s = np.array([d.sensordata for d in self.data])
        out = np.empty((self.batch_size, 3))
        out[:, :2] = s[:, self._pos_adr : self._pos_adr + 2]
        out[:, 2] = wrap_angle(quat_yaw(s[:, self._quat_adr : self._quat_adr + 4]))
        return out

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

    def _place(self, d: mujoco.MjData, pose: np.ndarray, m: mujoco.MjModel | None = None) -> None:
        """Put one run at rest with its mocap site at global ``pose``, then ``mj_forward``."""
        m, qa = m or self.model, self._root_qpos
        x, y, theta = (float(p) for p in pose)
        d.qpos[qa : qa + 3] = (x, y, self._rest_z)
        d.qpos[qa + 3 : qa + 7] = quat_mul(yaw_quat(theta), self._rest_tilt)
        d.qvel[:] = 0.0
        d.qacc_warmstart[:] = 0.0
        mujoco.mj_forward(m, d)
        # The mocap site sits above the chassis origin, so a rest tilt moves it a little:
        # shift the chassis until the site (what `pose` reads) is exactly at (x, y, θ).
        for _ in range(3):
            s = d.sensordata
            ex = x - s[self._pos_adr]
            ey = y - s[self._pos_adr + 1]
            eth = float(wrap_angle(theta - quat_yaw(s[self._quat_adr : self._quat_adr + 4])))
            if max(abs(ex), abs(ey), abs(eth)) < 1e-12:
                break
            d.qpos[qa + 3 : qa + 7] = quat_mul(yaw_quat(eth), d.qpos[qa + 3 : qa + 7])
            mujoco.mj_forward(m, d)
            d.qpos[qa] += x - d.sensordata[self._pos_adr]
            d.qpos[qa + 1] += y - d.sensordata[self._pos_adr + 1]
            mujoco.mj_forward(m, d)

    def _update_warnings(self, i: int) -> None:
        """Accumulate run i's warning counters (a rollout or MuJoCo's auto-reset zeroes them)."""
        now = np.array(self.data[i].warning.number, dtype=np.int64)  # vectorised: ~0.5 µs
        now = now[: len(_WARNING_NAMES)]
        seen = self._warn_seen[i]
        if not (now.any() or seen.any()):  # nearly every period: nothing to count
            return
        self._warn_total[i] += np.where(now >= seen, now - seen, now)
        self._warn_seen[i] = now
