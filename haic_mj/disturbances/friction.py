"""``friction``: a slippery floor, worn tyres, low-friction patches (MuJoCo, ``friction``).

The thesis names wheels that slip among the real-world causes of HAIC's weak spot
(5-2, 5-3). ``scale`` multiplies the floor's sliding friction, ``wheels`` sets each tyre's
(left, right; ``null`` keeps one), and ``patches`` are discs of their own friction.
"""

from __future__ import annotations

import numpy as np
from pydantic import Field

from haic_mj.disturbances.base import DisturbanceParams, WorldContext, WorldDisturbance
from haic_mj.params import FRICTION_MAX, Num, StrictModel

#: Largest radius of a friction patch, m.
PATCH_RADIUS_MAX = 1e3


class Patch(StrictModel):
    """A disc of the floor with its own sliding friction."""

    center: tuple[Num, Num] = Field(json_schema_extra={"unit": "m"})
    radius: Num = Field(gt=0, le=PATCH_RADIUS_MAX, json_schema_extra={"unit": "m"})
    friction: Num = Field(gt=0, le=FRICTION_MAX, description="sliding friction coefficient")


class FrictionParams(DisturbanceParams):
    """Floor friction scale, per-tyre friction, low-friction patches (MuJoCo)."""

    scale: Num | None = Field(
        None, gt=0, le=FRICTION_MAX, description="factor on the floor's sliding friction"
    )
    wheels: tuple[Num | None, Num | None] | None = Field(
        None, description="(left, right) tyre sliding friction; null keeps one"
    )
    patches: list[Patch] = Field(
        default_factory=list, description="discs {center, radius, friction} of the floor"
    )

    def describe(self) -> str:
        """The change in a few words, for events.csv."""
        parts = []
        if self.scale:
            parts.append(f"scale {self.scale}")
        if self.wheels:
            parts.append(f"wheels {self.wheels}")
        if self.patches:
            parts.append(f"{len(self.patches)} patch(es)")
        return ", ".join(parts)


class Friction(WorldDisturbance):
    """Changes the floor and tyre friction of each active run."""

    Params = FrictionParams
    params: FrictionParams
    requires = frozenset({"friction"})

    def fire(self, ctx: WorldContext, idx: np.ndarray) -> None:
        """Set the friction of rows ``idx``; one event per run."""
        s, plant = self.params, ctx.plant
        for i in idx:
            if s.scale is not None:
                plant.set_floor_friction(int(i), plant.floor_friction * s.scale)
            if s.wheels is not None:
                plant.set_wheel_friction(int(i), *s.wheels)
            if s.patches:
                patches = [(*p.center, p.radius, p.friction) for p in s.patches]
                plant.set_friction_patches(int(i), patches)
        for i in idx:
            ctx.event(i, f"friction: {s.describe()}")
