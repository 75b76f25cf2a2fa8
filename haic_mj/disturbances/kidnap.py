"""``kidnap``: the robot is picked up and put down elsewhere (both plants).

The new pose is the old one plus a global ``offset`` plus a uniform jitter within
``± spread``, drawn per run from its world stream (three uniforms per run, in spec
order), so a run's landing pose does not depend on its batch. The robot lands at rest.
"""

from __future__ import annotations

import numpy as np
from pydantic import Field

from haic_mj.disturbances.base import (
    DisturbanceParams,
    Mark,
    Track,
    WorldContext,
    WorldDisturbance,
    num,
    pose_text,
)
from haic_mj.frames import wrap_angle
from haic_mj.params import POSE_UNIT, Pose


class KidnapParams(DisturbanceParams):
    """The robot is picked up and put down (both plants)."""

    offset: Pose = Field(
        (0.0, 0.0, 0.0), description="added to the global pose", json_schema_extra=POSE_UNIT
    )
    spread: Pose = Field(
        (0.0, 0.0, 0.0), description="± uniform jitter per run", json_schema_extra=POSE_UNIT
    )


class Kidnap(WorldDisturbance):
    """Moves each active run's robot by ``offset`` plus its own jitter, at rest."""

    Params = KidnapParams
    params: KidnapParams

    def fire(self, ctx: WorldContext, idx: np.ndarray) -> None:
        """Teleport the robots of rows ``idx``; one event per run with the new pose."""
        s = self.params
        pose = ctx.plant.pose
        spread = np.asarray(s.spread, dtype=float)
        for i in idx:
            jitter = (2.0 * ctx.rngs[i].random(3) - 1.0) * spread
            was = pose_text(pose[i])
            pose[i] = pose[i] + np.asarray(s.offset, dtype=float) + jitter
            pose[i, 2] = wrap_angle(pose[i, 2])
            ctx.event(i, f"kidnapped from {was} to {pose_text(pose[i])}")
        mask = np.zeros(len(pose), dtype=bool)
        mask[idx] = True
        ctx.plant.set_pose(mask, pose)

    def marks(self, track: Track) -> list[Mark]:
        """The jump: from the last sample before the kidnap to where the robot landed."""
        j = track.at(self.k0)
        if j is None or j == 0:
            return []
        a, b = track.pose[j - 1, :2], track.pose[j, :2]
        label = f"kidnap {num(np.hypot(*(b - a)), 'm')}"
        return [Mark("jump", label, self.k0, self.k0 + 1, points=(tuple(a), tuple(b)))]
