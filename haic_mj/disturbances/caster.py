"""``caster``: a caster jammed by dirt (thesis 5-1) drags on the floor (MuJoCo, ``caster``)."""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from haic_mj.disturbances.base import DisturbanceParams, WorldContext, WorldDisturbance, num
from haic_mj.params import FRICTION_MAX, Num


class CasterParams(DisturbanceParams):
    """A caster jammed by dirt (thesis 5-1) gets sliding friction (MuJoCo)."""

    which: Literal["front", "rear"] = Field("front", description="the caster that jams")
    friction: Num = Field(0.5, gt=0, le=FRICTION_MAX, description="sliding friction of its contact")


class Caster(WorldDisturbance):
    """Blocks the ``which`` caster of each active run: its contact gets sliding friction."""

    Params = CasterParams
    params: CasterParams
    requires = frozenset({"caster"})

    def fire(self, ctx: WorldContext, idx: np.ndarray) -> None:
        """Block the caster of rows ``idx``; one event per run."""
        s = self.params
        for i in idx:
            ctx.plant.block_caster(int(i), s.which, s.friction)
        for i in idx:
            ctx.event(i, f"caster: {self.describe()}")

    def describe(self) -> str:
        """Which caster, and its friction (a badge on the robot in the viewers)."""
        return f"{self.params.which} caster blocked, μ {num(self.params.friction)}"
