"""``goal_change``: the current attempt's goal moves to a new pose (both plants).

The runner sees the changed rows of the context's goal and tells the controller, as it
does for a sequence's next goal; the new goal holds until the attempt ends.
"""

from __future__ import annotations

import numpy as np
from pydantic import Field

from haic_mj.disturbances.base import DisturbanceParams, WorldContext, WorldDisturbance, pose_text
from haic_mj.params import POSE_UNIT, Pose


class GoalChangeParams(DisturbanceParams):
    """The current attempt's goal moves (both plants)."""

    goal: Pose = Field(description="the new global goal", json_schema_extra=POSE_UNIT)


class GoalChange(WorldDisturbance):
    """Writes the new goal into the rows of the active runs."""

    Params = GoalChangeParams
    params: GoalChangeParams

    def fire(self, ctx: WorldContext, idx: np.ndarray) -> None:
        """Move the goal of rows ``idx``; one event per run."""
        goal = self.params.goal
        ctx.goal[idx] = np.asarray(goal, dtype=float)
        for i in idx:
            ctx.event(i, f"goal changed: {self.describe()}")

    def describe(self) -> str:
        """The new goal with its units (a badge on the robot in the viewers)."""
        return f"new goal {pose_text(self.params.goal)}"
