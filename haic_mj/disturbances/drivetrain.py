"""``drivetrain``: a drivetrain that ignores small inputs or a weak wheel (MuJoCo).

The thesis names a drivetrain that ignores small inputs among the real-world causes of
HAIC's weak spot (5-2, 5-3). Per wheel (left, right): the breakaway torque
``frictionloss`` (a deadband), a ``torque_limit``, and a ``gain`` scale (a weak wheel).
"""

from __future__ import annotations

import numpy as np
from pydantic import Field, model_validator
from pydantic.json_schema import JsonDict

from haic_mj.disturbances.base import DisturbanceParams, WorldContext, WorldDisturbance, nums
from haic_mj.params import FORCE_MAX, Num

#: Largest servo gain scale.
GAIN_SCALE_MAX = 100.0

NM: JsonDict = {"unit": "N·m"}


class DrivetrainParams(DisturbanceParams):
    """Per-wheel (left, right) breakaway torque, torque limit, gain scale (MuJoCo)."""

    frictionloss: tuple[Num, Num] | None = Field(
        None, description="breakaway torque: a deadband", json_schema_extra=NM
    )
    torque_limit: tuple[Num, Num] | None = Field(
        None, description="largest torque of the servo", json_schema_extra=NM
    )
    gain: tuple[Num, Num] | None = Field(None, description="servo gain scale (a weak wheel)")

    @model_validator(mode="after")
    def _bounded(self) -> DrivetrainParams:
        limits = (
            ("frictionloss", self.frictionloss, 0.0, FORCE_MAX),
            ("torque_limit", self.torque_limit, 0.0, FORCE_MAX),
            ("gain", self.gain, -GAIN_SCALE_MAX, GAIN_SCALE_MAX),
        )
        for name, values, low, high in limits:
            for x in values or ():
                if not low <= x <= high:
                    raise ValueError(f"{name}: {x:g} is out of range; allowed: {low:g} to {high:g}")
        return self

    def describe(self) -> str:
        """The change in a few words, per wheel (left, right), for events.csv."""
        items = (
            ("deadband", self.frictionloss, "N·m"),
            ("torque limit", self.torque_limit, "N·m"),
            ("gain ×", self.gain, ""),
        )
        return ", ".join(f"{k} {nums(v, unit)}" for k, v, unit in items if v)


class Drivetrain(WorldDisturbance):
    """Changes the wheel drives of each active run."""

    Params = DrivetrainParams
    params: DrivetrainParams
    requires = frozenset({"drivetrain"})

    def fire(self, ctx: WorldContext, idx: np.ndarray) -> None:
        """Set the drivetrain of rows ``idx``; one event per run."""
        s = self.params
        for i in idx:
            ctx.plant.set_drivetrain(int(i), s.frictionloss, s.torque_limit, s.gain)
        for i in idx:
            ctx.event(i, f"drivetrain: {self.describe()}")

    def describe(self) -> str:
        """Its change, as its parameters say it (a badge on the robot in the viewers)."""
        return self.params.describe()
