"""Global ↔ goal (reference) frame, thesis (2-3), and angle wrapping.

All functions are vectorised over leading axes: a pose is ``[..., 3] = [x, y, θ]``.
The controllers always steer to the origin of the goal frame (2-7); the runner converts
the observed global pose into that frame every period with :func:`to_goal_frame`.
"""

from __future__ import annotations

import numpy as np


def wrap_angle(a: np.ndarray | float) -> np.ndarray:
    """Wrap angles to (−π, π].

    ``π`` maps to ``π`` and ``−π`` to ``π`` as well, so a goal heading of π (the thesis'
    z1) has a single representation.
    """
    a = np.asarray(a, dtype=float)
    return np.pi - np.mod(np.pi - a, 2.0 * np.pi)


def to_goal_frame(pose_g: np.ndarray, goal_g: np.ndarray) -> np.ndarray:
    """Express global poses in the frame of goal ``(x_B, y_B, θ_B)`` (2-3).

    ``x =  cosθ_B (x_g − x_B) + sinθ_B (y_g − y_B)``,
    ``y = −sinθ_B (x_g − x_B) + cosθ_B (y_g − y_B)``, ``θ = wrap(θ_g − θ_B)``.
    """
    pose_g = np.asarray(pose_g, dtype=float)
    goal_g = np.asarray(goal_g, dtype=float)
    dx = pose_g[..., 0] - goal_g[..., 0]
    dy = pose_g[..., 1] - goal_g[..., 1]
    c, s = np.cos(goal_g[..., 2]), np.sin(goal_g[..., 2])
    out = np.empty(np.broadcast_shapes(pose_g.shape, goal_g.shape))
    out[..., 0] = c * dx + s * dy
    out[..., 1] = -s * dx + c * dy
    out[..., 2] = wrap_angle(pose_g[..., 2] - goal_g[..., 2])
    return out


def to_global_frame(pose_r: np.ndarray, goal_g: np.ndarray) -> np.ndarray:
    """Inverse of :func:`to_goal_frame`: a goal-frame pose back in the global frame."""
    pose_r = np.asarray(pose_r, dtype=float)
    goal_g = np.asarray(goal_g, dtype=float)
    c, s = np.cos(goal_g[..., 2]), np.sin(goal_g[..., 2])
    out = np.empty(np.broadcast_shapes(pose_r.shape, goal_g.shape))
    out[..., 0] = goal_g[..., 0] + c * pose_r[..., 0] - s * pose_r[..., 1]
    out[..., 1] = goal_g[..., 1] + s * pose_r[..., 0] + c * pose_r[..., 1]
    out[..., 2] = wrap_angle(pose_r[..., 2] + goal_g[..., 2])
    return out


# --------------------------------------------------------------------------- quaternions
# Quaternions here are MuJoCo's order ``(w, x, y, z)``; Rerun wants ``(x, y, z, w)``
# (:func:`xyzw`).


def yaw_quat(theta: np.ndarray | float) -> np.ndarray:
    """Unit quaternions ``[..., (w, x, y, z)]`` of rotations by ``theta`` about world z."""
    half = np.asarray(theta, dtype=float) / 2.0
    zeros = np.zeros_like(half)
    return np.stack([np.cos(half), zeros, zeros, np.sin(half)], axis=-1)


def quat_yaw(q: np.ndarray) -> np.ndarray:
    """Yaw (rotation about world z) of unit quaternions ``[..., (w, x, y, z)]``.

    Exact for a tilted body too: the yaw is the heading of the body x axis projected
    on the floor, ``atan2(2(wz + xy), 1 − 2(y² + z²))``.
    """
    q = np.asarray(q, dtype=float)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def quat_rows(q: np.ndarray) -> tuple[tuple[np.ndarray, ...], ...]:
    """The rotation matrix entries ``R[row][col]`` of unit quaternions ``[..., (w, x, y, z)]``,
    each an array over the leading axes (elementwise, so no batch changes the rounding)."""
    q = np.asarray(q, dtype=float)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return (
        (1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
        (2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
        (2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)),
    )


def quat_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices ``[..., 3, 3]`` of unit quaternions ``[..., (w, x, y, z)]``."""
    return np.stack([np.stack(row, axis=-1) for row in quat_rows(q)], axis=-2)


def xyzw(q: np.ndarray) -> np.ndarray:
    """Quaternions ``[..., (w, x, y, z)]`` reordered to ``[..., (x, y, z, w)]`` (Rerun)."""
    return np.asarray(q, dtype=float)[..., [1, 2, 3, 0]]
