"""The compiled Cody model and what the plant knows about it: one :class:`ModelFacts`.

:class:`ModelFacts` compiles a scene, writes the scenario's plant parameters into it
(floor friction, an ideal drive, the drivetrain, tyre and caster keys of
:class:`~haic_mj.plants.mujoco.params.MujocoParams`) and reads, by the names of
:mod:`haic_mj.constants`, everything the plant needs: ids and addresses, the wheel radius
``r`` and track width ``b`` (never restated in code, so editing the MJCF is enough), the
servos' command range, and the rest pose the robot settles to on the floor. It also
turns ``u = (v, ω)`` into wheel speeds, a control period into physics steps, and puts
one run at a pose.

The functions below it write a model's arrays by name, at build time and when a
disturbance changes one run's copy (the tyre and caster ones serve both).
"""

from __future__ import annotations

import mujoco
import numpy as np

from haic_mj import constants as C
from haic_mj.frames import quat_yaw, wrap_angle, yaw_quat
from haic_mj.plants.mujoco.params import MujocoParams, resolve_scene

#: Simulated time (s) the robot rests at the home keyframe to find its height on the floor.
SETTLE_TIME = 0.5
#: Relative tolerance on ``T / timestep`` being a whole number.
PERIOD_RTOL = 1e-9
#: The geom types a tire may have (a radius in ``size[0]``).
_TIRE_TYPES = tuple(
    int(t) for t in (mujoco.mjtGeom.mjGEOM_ELLIPSOID, mujoco.mjtGeom.mjGEOM_CYLINDER,
                     mujoco.mjtGeom.mjGEOM_SPHERE)
)  # fmt: skip


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The quaternion product ``a ⊗ b`` (w, x, y, z), by MuJoCo's ``mju_mulQuat``."""
    out = np.empty(4)
    mujoco.mju_mulQuat(out, a, b)
    return out


class ModelFacts:
    """The shared, compiled model of a plant and the facts read from it.

    Args:
        params: the plant's parameters (scene and the keys written into the model).

    Raises:
        FileNotFoundError: no such scene. ValueError: a scene without Cody's parts (by
        the names of haic_mj/constants.py), or whose parts do not fit together.

    Attributes:
        model: the compiled ``mujoco.MjModel``, parameters written.
        timestep: physics step (s).
        chassis, floor: body and geom ids; ``root_qpos``, ``root_dof``: the free joint's
            addresses; ``wheel_dofs``, ``act``: ``(2,)`` left/right wheel dofs and servos;
            ``pos_adr``, ``quat_adr``: the mocap sensors' addresses in ``sensordata``.
        wheel_offsets: ``(2, 3)`` wheel-body positions in the chassis frame (lever arms).
        wheel_radius: tire radius r (m), from the tire geoms' size.
        track_width: distance b between the tire centres (m), from the kinematics.
        wheel_speed_limit: ``(low, high)`` wheel-speed command range (rad/s), the servos'
            ``ctrlrange``; commands beyond it are clipped and flagged as ``saturated``.
        rest_z, rest_tilt: chassis height and tilt (yaw removed) at rest on the floor,
            reused by every reset and kidnap.
    """

    def __init__(self, params: MujocoParams) -> None:
        path = resolve_scene(params.scene or None)
        try:
            self._read(path, params)
        except KeyError as err:  # MuJoCo's lookup by name: a scene without Cody's parts
            raise ValueError(
                f"scene {path}: {err.args[0]} (the plant reads the robot's parts by the names "
                f"of haic_mj/constants.py)"
            ) from None

    def _read(self, path, params: MujocoParams) -> None:
        self.model = m = compile_scene(path, params)
        write_numerics(m, params)
        self.timestep = float(m.opt.timestep)
        self.chassis = m.body(C.CHASSIS_BODY).id
        self.floor = m.geom(C.FLOOR_GEOM).id
        root = m.joint(C.ROOT_JOINT)
        if int(root.type[0]) != int(mujoco.mjtJoint.mjJNT_FREE):
            raise ValueError(f"joint {C.ROOT_JOINT!r} in {path} must be a free joint")
        self.root_qpos = int(root.qposadr[0])
        self.root_dof = int(root.dofadr[0])
        self.wheel_dofs = wheel_dofs(m)
        self.act = np.array(
            [m.actuator(C.LEFT_WHEEL_ACTUATOR).id, m.actuator(C.RIGHT_WHEEL_ACTUATOR).id]
        )
        self.pos_adr = int(m.sensor_adr[m.sensor(C.MOCAP_POS_SENSOR).id])
        self.quat_adr = int(m.sensor_adr[m.sensor(C.MOCAP_QUAT_SENSOR).id])
        wheel_bodies = (m.body(C.LEFT_WHEEL_BODY).id, m.body(C.RIGHT_WHEEL_BODY).id)
        for b in wheel_bodies:
            if int(m.body_parentid[b]) != self.chassis:
                raise ValueError(f"wheel body {m.body(b).name!r} must be a child of the chassis")
        self.wheel_offsets = np.array([m.body_pos[b] for b in wheel_bodies])

        if params.floor_friction is not None:
            m.geom_friction[self.floor, 0] = float(params.floor_friction)
        write_params(m, params)

        self.wheel_radius = self._tire_radius()
        lo, hi = m.actuator_ctrlrange[self.act, 0], m.actuator_ctrlrange[self.act, 1]
        self.wheel_speed_limit = (float(np.max(lo)), float(np.min(hi)))
        self._settle()

    def _tire_radius(self) -> float:
        """Tire radius r from the tire geoms' sizes (left and right must agree)."""
        radii = []
        for name in (C.LEFT_TIRE_GEOM, C.RIGHT_TIRE_GEOM):
            g = self.model.geom(name)
            size, gtype = g.size, int(g.type[0])
            if gtype == int(mujoco.mjtGeom.mjGEOM_ELLIPSOID) and not np.isclose(size[0], size[1]):
                raise ValueError(f"tire {name!r}: ellipsoid radii {size[:2]} must be equal")
            if gtype not in _TIRE_TYPES:
                raise ValueError(f"tire {name!r}: unsupported geom type {gtype}")
            radii.append(float(size[0]))
        if not np.isclose(radii[0], radii[1]):
            raise ValueError(f"left and right tire radii differ: {radii}")
        return radii[0]

    def _settle(self) -> None:
        """Track width at the home keyframe, then the rest state after settling there."""
        m, qa = self.model, self.root_qpos
        scratch = mujoco.MjData(m)
        mujoco.mj_resetDataKeyframe(m, scratch, m.key(C.HOME_KEY).id)
        mujoco.mj_forward(m, scratch)
        left, right = m.geom(C.LEFT_TIRE_GEOM).id, m.geom(C.RIGHT_TIRE_GEOM).id
        self.track_width = float(np.linalg.norm(scratch.geom_xpos[left] - scratch.geom_xpos[right]))
        mujoco.mj_step(m, scratch, round(SETTLE_TIME / self.timestep))
        q_rest = scratch.qpos[qa + 3 : qa + 7].copy()
        self.rest_z = float(scratch.qpos[qa + 2])
        self.rest_tilt = quat_mul(yaw_quat(-float(quat_yaw(q_rest))), q_rest)

    @property
    def mass(self) -> float:
        """Total mass of the robot (kg), for push impulses."""
        return float(np.sum(self.model.body_mass))  # the world body has no mass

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

    def pose(self, sensordata: np.ndarray) -> np.ndarray:
        """Global poses ``(B, 3) = [x, y, θ]`` of the mocap site from ``(B, nsensordata)``."""
        out = np.empty((len(sensordata), 3))
        out[:, :2] = sensordata[:, self.pos_adr : self.pos_adr + 2]
        out[:, 2] = wrap_angle(quat_yaw(sensordata[:, self.quat_adr : self.quat_adr + 4]))
        return out

    def place(self, m: mujoco.MjModel, d: mujoco.MjData, pose: np.ndarray) -> None:
        """Put one run at rest with its mocap site at global ``pose``, then ``mj_forward``."""
        qa, pa, sa = self.root_qpos, self.pos_adr, self.quat_adr
        x, y, theta = (float(p) for p in pose)
        d.qpos[qa : qa + 3] = (x, y, self.rest_z)
        d.qpos[qa + 3 : qa + 7] = quat_mul(yaw_quat(theta), self.rest_tilt)
        d.qvel[:] = 0.0
        d.act[:] = 0.0  # a lagged servo's setpoint at rest too (no activations: nothing)
        d.qacc_warmstart[:] = 0.0
        mujoco.mj_forward(m, d)
        # The mocap site sits above the chassis origin, so a rest tilt moves it a little:
        # shift the chassis until the site (what `pose` reads) is exactly at (x, y, θ).
        for _ in range(3):
            s = d.sensordata
            ex, ey = x - s[pa], y - s[pa + 1]
            eth = float(wrap_angle(theta - quat_yaw(s[sa : sa + 4])))
            if max(abs(ex), abs(ey), abs(eth)) < 1e-12:
                break
            d.qpos[qa + 3 : qa + 7] = quat_mul(yaw_quat(eth), d.qpos[qa + 3 : qa + 7])
            mujoco.mj_forward(m, d)
            d.qpos[qa] += x - d.sensordata[pa]
            d.qpos[qa + 1] += y - d.sensordata[pa + 1]
            mujoco.mj_forward(m, d)


def compile_scene(path, params: MujocoParams) -> mujoco.MjModel:
    """The scene compiled, with what only the compiler can add: a ``wheel_servo_tau``
    gives both wheel servos first-order command dynamics (``filterexact``: the setpoint
    ``a`` follows the command ``c`` by ``ȧ = (c − a) / τ``, integrated exactly), which
    need an activation state per servo. Without it the file is loaded as it is, so the
    default model is bitwise the one compiled before the key existed."""
    if params.wheel_servo_tau is None:
        return mujoco.MjModel.from_xml_path(str(path))
    spec = mujoco.MjSpec.from_file(str(path))
    for name in (C.LEFT_WHEEL_ACTUATOR, C.RIGHT_WHEEL_ACTUATOR):
        servo = spec.actuator(name)
        servo.dyntype = mujoco.mjtDyn.mjDYN_FILTEREXACT
        servo.dynprm[0] = float(params.wheel_servo_tau)
    return spec.compile()


# --- writing a model's arrays ----------------------------------------------------------------


def wheel_dofs(m: mujoco.MjModel) -> np.ndarray:
    """``(2,)`` dof addresses of the left and right wheel joints."""
    return np.array([int(m.joint(n).dofadr[0]) for n in (C.LEFT_WHEEL_JOINT, C.RIGHT_WHEEL_JOINT)])


def side_scales(imbalance: float | None) -> np.ndarray:
    """Per-wheel factors ``(1 − a, 1 + a)`` of ``wheel_imbalance`` ``a`` (left, right).

    One number so a grid can vary how unequal the wheels are at the same mean resistance:
    ``a = 0.5`` makes the right wheel's breakaway torque and damping three times the left's.
    """
    a = 0.0 if imbalance is None else float(imbalance)
    return np.array([1.0 - a, 1.0 + a])


def _pair(value: float | tuple[float, float]) -> np.ndarray:
    """A number for both sides or a pair, as a float array of two."""
    arr = np.asarray(value, dtype=float)
    return np.repeat(arr, 2) if arr.ndim == 0 else arr


_INTEGRATORS = {
    "Euler": mujoco.mjtIntegrator.mjINT_EULER,
    "RK4": mujoco.mjtIntegrator.mjINT_RK4,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
}


def write_numerics(m: mujoco.MjModel, params: MujocoParams) -> None:
    """The simulator's numerics of ``params`` into ``m.opt`` (in place); ``None`` keeps
    the MJCF's: ``timestep``, ``integrator``, ``solver_iterations``, ``solver_tolerance``
    (the settings docs/numerics.md studies)."""
    if params.timestep is not None:
        m.opt.timestep = float(params.timestep)
    if params.integrator is not None:
        m.opt.integrator = int(_INTEGRATORS[params.integrator])
    if params.solver_iterations is not None:
        m.opt.iterations = int(params.solver_iterations)
    if params.solver_tolerance is not None:
        m.opt.tolerance = float(params.solver_tolerance)


def write_params(m: mujoco.MjModel, params: MujocoParams) -> None:
    """Write ``params``' drivetrain, tyre and caster keys into ``m`` (in place).

    * ``drivetrain_resistance: false``: the wheel joints' ``frictionloss`` and ``damping``
      zeroed (the gearbox resistance the thesis reports), an almost ideal drive for
      comparisons with the unicycle; the three wheel keys below are then left out;
    * ``wheel_frictionloss`` / ``wheel_damping``: the wheel joints' ``frictionloss``
      (breakaway torque, N·m: with the servo's gain kv a wheel stays put until the speed
      error exceeds frictionloss / kv) and ``damping`` (N·m·s/rad); ``None`` keeps the model's;
    * ``wheel_imbalance``: both of them scaled per wheel by :func:`side_scales`;
    * ``tire_friction``: per-tyre sliding friction (:func:`set_tyres`);
    * ``caster_friction``: ``(front, rear)`` sliding friction of the caster contacts
      (:func:`jam_caster`), an omni roller that drags instead of rolling; 0 keeps it
      frictionless.
    """
    dofs = wheel_dofs(m)
    if not params.drivetrain_resistance:
        m.dof_frictionloss[dofs] = 0.0
        m.dof_damping[dofs] = 0.0
    else:
        if params.wheel_frictionloss is not None:
            m.dof_frictionloss[dofs] = _pair(params.wheel_frictionloss)
        if params.wheel_damping is not None:
            m.dof_damping[dofs] = _pair(params.wheel_damping)
        if params.wheel_imbalance is not None:
            scale = side_scales(params.wheel_imbalance)
            m.dof_frictionloss[dofs] = m.dof_frictionloss[dofs] * scale
            m.dof_damping[dofs] = m.dof_damping[dofs] * scale
    if params.tire_friction is not None:
        set_tyres(m, m, *_pair(params.tire_friction))
    if params.caster_friction is not None:
        casters = (C.FRONT_CASTER_GEOM, C.REAR_CASTER_GEOM)
        for name, value in zip(casters, _pair(params.caster_friction), strict=True):
            if value > 0.0:
                jam_caster(m, name, value)


def set_tyres(m: mujoco.MjModel, base: mujoco.MjModel, left, right) -> None:
    """Per-tyre sliding friction in ``m``; ``None`` gives a tyre back ``base``'s priority.

    A tyre with its own friction gets a geom priority above the floor's, so MuJoCo uses
    the tyre's value for the tyre–floor pair instead of the floor's.
    """
    floor_priority = int(base.geom_priority[base.geom(C.FLOOR_GEOM).id])
    for name, value in ((C.LEFT_TIRE_GEOM, left), (C.RIGHT_TIRE_GEOM, right)):
        g = m.geom(name).id
        if value is None:
            m.geom_priority[g] = base.geom_priority[g]
        else:
            m.geom_priority[g] = floor_priority + 1
            m.geom_friction[g, 0] = float(value)


def jam_caster(m: mujoco.MjModel, name: str, friction: float) -> None:
    """Caster geom ``name`` drags: its contact gets sliding friction (condim 3)."""
    g = m.geom(name).id
    m.geom_condim[g] = 3
    m.geom_friction[g, 0] = float(friction)
