"""How far the MuJoCo robot is from the ideal unicycle: its diagnostics, declared and computed.

:data:`MUJOCO_DIAGNOSTICS` declares them and their runs.csv columns, :data:`MUJOCO_PANELS`
their viewer panels (their meaning is in :attr:`MujocoRobot.diagnostics
<haic_mj.plants.mujoco.robot.MujocoRobot.diagnostics>`). :meth:`MujocoRobot.apply
<haic_mj.plants.mujoco.robot.MujocoRobot.apply>` takes the chassis orientation and
velocities and the wheel speeds after every substep of a control period from the states
:mod:`~haic_mj.plants.mujoco.stepping` returns; :func:`summarise` turns them into the
batch's entries (mean and peak slip per wheel, lateral slip, wheel speeds). Plain numpy
on the samples: no ``mujoco`` here.
"""

from __future__ import annotations

import numpy as np

from haic_mj.frames import quat_rows
from haic_mj.signals import Panel, Reduction, SignalSpec, Tint

#: Below this rim speed (m/s) the longitudinal slip ratio is reported as 0: at a few mm/s
#: the ratio 1 − ground/rim measures the servo's and tyre's compliance, not slip (a wheel
#: starting from rest read 1.8 at 2.5 mm/s).
RIM_SPEED_EPS = 1e-2


def _diag(name: str, unit: str, group: str, label: str, doc: str, *reduce: Reduction):
    return SignalSpec(name, (), unit, group=group, labels=(label,), reduce=reduce, doc=doc)


#: The diagnostics of :attr:`MujocoRobot.diagnostics` and their runs.csv columns: mean and
#: peak slip per wheel, peak lateral slip speed per attempt. Listed in runs.csv's column
#: order (each wheel's mean, then its peak), which differs from the dict's key order
#: (:data:`DIAGNOSTIC_KEYS`).
MUJOCO_DIAGNOSTICS: tuple[SignalSpec, ...] = (
    _diag("slip_left", "", "slip", "slip_left", "mean longitudinal slip ratio, left",
          Reduction("slip_left_mean", "mean")),
    _diag("slip_left_peak", "", "plant", "slip_left_peak", "largest |slip| of the left wheel",
          Reduction("slip_left_peak", "peak")),
    _diag("slip_right", "", "slip", "slip_right", "mean longitudinal slip ratio, right",
          Reduction("slip_right_mean", "mean")),
    _diag("slip_right_peak", "", "plant", "slip_right_peak", "largest |slip|, right wheel",
          Reduction("slip_right_peak", "peak")),
    _diag("lateral_slip", "m/s", "slip", "lateral_slip", "mean sideways speed of the axle"),
    _diag("lateral_slip_peak", "m/s", "plant", "lateral_slip_peak", "largest sideways speed",
          Reduction("lateral_slip_peak", "peak")),
    _diag("wheel_speed_left", "rad/s", "wheels", "left", "mean wheel joint speed, left"),
    _diag("wheel_speed_right", "rad/s", "wheels", "right", "mean wheel joint speed, right"),
    _diag("saturated", "", "plant", "saturated", "1 if a wheel command was clipped"),
    _diag("warnings", "", "plant", "warnings", "MuJoCo warnings since reset"),
)  # fmt: skip

#: The keys of :attr:`MujocoRobot.diagnostics` in the dict's order (recorded series follow it).
DIAGNOSTIC_KEYS: tuple[str, ...] = (
    "slip_left",
    "slip_right",
    "slip_left_peak",
    "slip_right_peak",
    "lateral_slip",
    "lateral_slip_peak",
    "wheel_speed_left",
    "wheel_speed_right",
    "saturated",
    "warnings",
)

#: The slip the 3D view paints along the path: the larger wheel's peak slip ratio per
#: period, full red at 0.5 (the ground moving at half the rim's speed).
SLIP_TINT = Tint(("slip_left_peak", "slip_right_peak"), 0.5, "peak wheel slip ratio")

#: The viewer panels of the plant's diagnostics (their ``group``).
MUJOCO_PANELS: tuple[Panel, ...] = (
    Panel("wheels", "wheel speeds (rad/s) — MuJoCo"),
    Panel("slip", "wheel and lateral slip — MuJoCo"),
    Panel("plant", "other plant diagnostics — MuJoCo"),
)


def empty_diagnostics(B: int) -> dict[str, np.ndarray]:
    """Zeroed diagnostics for ``B`` runs, keyed in :data:`DIAGNOSTIC_KEYS` order."""
    return {k: np.zeros(B) for k in DIAGNOSTIC_KEYS}


def summarise(
    diag: dict[str, np.ndarray],
    rows: np.ndarray,
    quat: np.ndarray,
    v_world: np.ndarray,
    w_local: np.ndarray,
    wheel_qvel: np.ndarray,
    r: float,
    wheel_offsets: np.ndarray,
) -> None:
    """Fill ``diag[...][rows]`` from the sampled chassis and wheel velocities of those runs.

    Args:
        diag: the diagnostics being filled (:func:`empty_diagnostics`).
        rows: ``(R,)`` the runs the samples belong to.
        quat: ``(R, n, 4)`` chassis orientations (w, x, y, z) after each of the ``n`` substeps.
        v_world: ``(R, n, 3)`` chassis linear velocities, world frame (m/s).
        w_local: ``(R, n, 3)`` chassis angular velocities, chassis frame (rad/s).
        wheel_qvel: ``(R, n, 2)`` wheel joint speeds ``[left, right]`` (rad/s).
        r: wheel radius (m).
        wheel_offsets: ``(2, 3)`` wheel-body positions in the chassis frame (lever arms).

    Written out component by component on ``(R, n)`` arrays: the same rigid-body
    kinematics as rotation matrices and cross products, elementwise, so each run's
    numbers do not depend on which other runs share the call; means and peaks reduce
    each run's own contiguous samples.
    """
    R = quat_rows(quat)  # the chassis orientation's rotation matrix entries
    yaw = np.arctan2(R[1][0], R[0][0])
    hx, hy = np.cos(yaw), np.sin(yaw)  # heading on the floor
    wl = (w_local[..., 0], w_local[..., 1], w_local[..., 2])
    ww = [R[j][0] * wl[0] + R[j][1] * wl[1] + R[j][2] * wl[2] for j in range(3)]
    vx, vy = v_world[..., 0], v_world[..., 1]
    v_lat = np.abs(-hy * vx + hx * vy)
    for side, col in (("left", 0), ("right", 1)):
        o = wheel_offsets[col]
        lev = [R[j][0] * o[0] + R[j][1] * o[1] + R[j][2] * o[2] for j in range(3)]
        # v_centre = v + ω × lever (x and y components: the floor plane)
        cx = vx + ww[1] * lev[2] - ww[2] * lev[1]
        cy = vy + ww[2] * lev[0] - ww[0] * lev[2]
        ground = hx * cx + hy * cy
        speed = np.ascontiguousarray(wheel_qvel[..., col])
        rim = r * speed
        rolling = np.abs(rim) >= RIM_SPEED_EPS
        slip = np.where(rolling, 1.0 - ground / np.where(rolling, rim, 1.0), 0.0)
        diag[f"slip_{side}"][rows] = slip.mean(axis=-1)
        diag[f"slip_{side}_peak"][rows] = np.abs(slip).max(axis=-1)
        diag[f"wheel_speed_{side}"][rows] = speed.mean(axis=-1)
    diag["lateral_slip"][rows] = v_lat.mean(axis=-1)
    diag["lateral_slip_peak"][rows] = v_lat.max(axis=-1)
