"""A constant wind: a steady world-frame force on the chassis from ``at`` on.

Unlike the built-in ``push`` (a shove of a fraction of a second), the wind never stops,
so the controller has to hold the robot at its goal against it: a pose controller with
no integral action settles with an offset, which is what this disturbance shows.

The force acts through the plant capability ``push`` (the MuJoCo plant's
``push(i, force_xy, torque_z)``, a world-frame force that stays until changed), so the
scenario loader rejects it on a plant without that capability, such as the ideal
unicycle. It fires once, at ``at``, on the runs still active then; nothing ends it.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from pydantic import Field

from haic_mj.disturbances.base import DisturbanceParams, WorldContext, WorldDisturbance
from haic_mj.params import Num


class WindParams(DisturbanceParams):
    """A constant force on the chassis (scenario ``{type: wind, force: [fx, fy]}``)."""

    force: tuple[Num, Num] = Field(
        description="world-frame force on the chassis, from at on",
        json_schema_extra={"unit": "N"},
    )


class Wind(WorldDisturbance):
    """Apply :attr:`WindParams.force` to every active run's chassis, from ``at`` on."""

    Params: ClassVar[type[DisturbanceParams]] = WindParams
    requires: ClassVar[frozenset[str]] = frozenset({"push"})
    stage: ClassVar[str] = "world"

    def fire(self, ctx: WorldContext, idx: np.ndarray) -> None:
        """Start the wind on the rows ``idx``; it lasts to the end of the run."""
        fx, fy = (float(f) for f in self.params.force)
        for i in idx:
            ctx.plant.push(int(i), (fx, fy), 0.0)
            ctx.event(int(i), f"wind ({fx:g}, {fy:g}) N starts")
