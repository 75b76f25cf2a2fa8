"""``friction``: a slippery floor, worn tyres, low-friction patches (MuJoCo, ``friction``).

The thesis names wheels that slip among the real-world causes of HAIC's weak spot
(5-2, 5-3). ``scale`` multiplies the floor's sliding friction, ``wheels`` sets each tyre's
(left, right; ``null`` keeps one), and ``patches`` are discs of their own friction.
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
    nums,
)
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
            ctx.event(i, f"friction: {self.describe()}")

    def _patch(self, p: Patch) -> str:
        x, y = p.center
        return f"patch μ {num(p.friction)} within {num(p.radius, 'm')} of ({num(x)}, {num(y)}) m"

    def describe(self) -> str:
        """The change in a few words (friction coefficients are dimensionless)."""
        s, parts = self.params, []
        if s.scale is not None:
            parts.append(f"floor μ × {num(s.scale)}")
        if s.wheels is not None:
            parts.append(f"tyre μ (left, right) {nums(s.wheels)}")
        return ", ".join(parts + [self._patch(p) for p in s.patches])

    def marks(self, track: Track) -> list[Mark]:
        """Each patch as a floor disc, a floor change over the whole floor, new tyres as a
        badge; each labelled with its friction."""
        s, k0 = self.params, self.k0
        if track.at(k0) is None:
            return []
        out = [Mark("disc", f"μ {num(p.friction)}", k0, points=(p.center,),
                    radius=p.radius) for p in s.patches]  # fmt: skip
        if s.scale is not None:
            out.append(Mark("floor", f"floor μ × {num(s.scale)}", k0))
        if s.wheels is not None:
            out.append(Mark("badge", f"tyre μ {nums(s.wheels)}", k0))
        return out
