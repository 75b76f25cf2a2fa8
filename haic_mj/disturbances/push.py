"""``push``: a force (or an impulse) on the chassis for a while (MuJoCo, capability ``push``).

The force is given in the robot frame (rotated by each run's heading when it fires) or
the world frame, and lasts ``duration`` rounded to whole control periods (at least one);
``impulse`` is spread over that time. The push ends in the first period after it.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from haic_mj.disturbances.base import (
    DisturbanceParams,
    Mark,
    Track,
    WorldContext,
    WorldDisturbance,
    num,
    nums,
)
from haic_mj.params import FORCE_MAX, Num


class PushParams(DisturbanceParams):
    """A force on the chassis for ``duration`` (MuJoCo); ``impulse`` = force × duration."""

    duration: Num = Field(
        0.2,
        gt=0,
        description="rounded to whole periods, at least one",
        json_schema_extra={"unit": "s"},
    )
    force: tuple[Num, Num] | None = Field(
        None, description="(x, y) in frame", json_schema_extra={"unit": "N"}
    )
    impulse: tuple[Num, Num] | None = Field(
        None, description="(x, y) in frame, instead of force", json_schema_extra={"unit": "N·s"}
    )
    torque: Num = Field(0.0, description="about the vertical", json_schema_extra={"unit": "N·m"})
    frame: Literal["robot", "world"] = Field("robot", description="of force or impulse")

    @model_validator(mode="after")
    def _one(self) -> PushParams:
        if (self.force is None) == (self.impulse is None):
            raise ValueError("give exactly one of force [N] or impulse [N·s]")
        values = {"force": self.force, "impulse": self.impulse, "torque": self.torque}
        for name, value in values.items():
            for x in (value,) if isinstance(value, float) else value or ():
                if abs(x) > FORCE_MAX:
                    raise ValueError(
                        f"{name}: {x:g} is out of range; allowed: -{FORCE_MAX:g} to {FORCE_MAX:g}"
                    )
        return self


class Push(WorldDisturbance):
    """Pushes the chassis of each active run, and releases it ``duration`` later."""

    Params = PushParams
    params: PushParams
    requires = frozenset({"push"})

    def __init__(self, params: PushParams, dt: float) -> None:
        super().__init__(params, dt)
        self._until_k = 0
        self._runs: np.ndarray | None = None  # the pushed rows, until the push ends

    @property
    def periods(self) -> int:
        """How many control periods the push lasts (at least one)."""
        return max(1, round(self.params.duration / self.dt))

    def force(self, heading: float) -> tuple[float, float]:
        """The world-frame force (N) on a robot heading ``heading`` (rad) when it fires."""
        s = self.params
        if s.force is not None:
            f = np.asarray(s.force, dtype=float)
        else:
            f = np.asarray(s.impulse, dtype=float) / (self.periods * self.dt)
        if s.frame == "robot":
            c, sn = np.cos(heading), np.sin(heading)
            f = np.array([c * f[0] - sn * f[1], sn * f[0] + c * f[1]])
        return float(f[0]), float(f[1])

    def fire(self, ctx: WorldContext, idx: np.ndarray) -> None:
        """Start the push on rows ``idx``; one event per run with its world-frame force."""
        heading = ctx.plant.pose[:, 2]
        for i in idx:
            f = self.force(heading[i])
            ctx.plant.push(int(i), f, float(self.params.torque))
            ctx.event(i, f"push {nums(np.round(f, 3), 'N')} for {num(self.periods * self.dt, 's')}")
        self._until_k, self._runs = ctx.k + self.periods, idx

    def marks(self, track: Track) -> list[Mark]:
        """A force arrow at the robot while the push lasts, labelled with its size in N."""
        j = track.at(self.k0)
        if j is None:
            return []
        f = self.force(track.pose[j, 2])
        label = f"push {num(np.hypot(*f), 'N')}"
        return [Mark("arrow", label, self.k0, self.k0 + self.periods, vector=f)]

    def tick(self, ctx: WorldContext) -> None:
        """End the push once its periods are over (on every pushed run, active or not)."""
        if self._runs is not None and ctx.k >= self._until_k:
            for i in self._runs:
                ctx.plant.push(int(i), (0.0, 0.0), 0.0)
            self._runs = None
