"""The contract of a disturbance: its parameters, its hook, and what the hook may touch.

A disturbance is a component class (registered by name, entry point or dotted path),
derived from :class:`Disturbance`, which gives each declaration its default:

* ``Params`` — a pydantic model derived from :class:`DisturbanceParams`, so it has ``at``,
  the run time in seconds when it fires;
* ``requires`` — the plant capabilities it needs (``"push"``, ``"friction"``, ...; none by
  default); the scenario loader rejects it on a plant that lacks one;
* ``stage`` — ``"world"`` (the default: acts on the plant or the goal before a control
  period) or ``"sensor"`` (acts on the observation; the sensor model owns those, see
  :mod:`haic_mj.sensors.faults`).

A world disturbance derives from :class:`WorldDisturbance`: the schedule builds one
instance per scenario entry, calls :meth:`~WorldDisturbance.fire` once, in the first
period at or after ``at``, for the runs still active then, and
:meth:`~WorldDisturbance.tick` in every later period before anything new fires (where a
push ends). Everything a hook may touch is in its :class:`WorldContext`; randomness comes
only from ``ctx.rngs[i]``, the world stream of the batch's row ``i``, so a run's
disturbances do not depend on its batch or worker.

This module imports only :mod:`haic_mj.params`; every disturbance module imports it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
from pydantic import Field

from haic_mj.params import Num, StrictModel

#: Slack on the firing time, so ``at: 0.3`` fires at period 3 of ``dt = 0.1`` despite rounding.
AT_TOL = 1e-9


class DisturbanceParams(StrictModel):
    """What every disturbance has: when it fires."""

    at: Num = Field(
        0.0, ge=0, description="run time when it fires", json_schema_extra={"unit": "s"}
    )


class Disturbance:
    """Base class of every disturbance: its declarations, with defaults (module docstring)."""

    Params: ClassVar[type[DisturbanceParams]] = DisturbanceParams
    requires: ClassVar[frozenset[str]] = frozenset()
    stage: ClassVar[str] = "world"


@dataclass
class Event:
    """One disturbance firing, for events.csv and the viewers."""

    k: int
    run: int
    text: str


@dataclass
class WorldContext:
    """What a world disturbance may touch in one control period.

    Attributes:
        k: the control period.
        t: its run time in seconds, ``k * dt``.
        dt: the control period in seconds.
        plant: the batch's plant (``B`` runs); its methods take the batch row ``i``.
        goal: ``(B, 3)`` global goal of each run's current attempt. A disturbance that
            moves the goal writes rows of it; the runner then tells the controller, as it
            does for a sequence's next goal.
        rngs: one generator per batch row: that run's world stream, never shared.
        events: ``(row i in the batch, text)`` of what happened, in order; add with
            :meth:`event`.
    """

    k: int
    t: float
    dt: float
    plant: Any
    goal: np.ndarray
    rngs: list[np.random.Generator]
    events: list[tuple[int, str]] = field(default_factory=list)

    def event(self, i: int, text: str) -> None:
        """Report that something happened to batch row ``i`` (events.csv, the viewers)."""
        self.events.append((int(i), text))


class WorldDisturbance(Disturbance):
    """Base class of the world-stage disturbances: subclass it and write :meth:`fire`.

    Args:
        params: this entry's validated ``Params``.
        dt: the control period in seconds.
    """

    def __init__(self, params: DisturbanceParams, dt: float) -> None:
        self.params = params
        self.dt = dt

    def fire(self, ctx: WorldContext, idx: np.ndarray) -> None:
        """Act once, in the first period with ``t + AT_TOL >= at``, on the active rows ``idx``."""
        raise NotImplementedError(f"{type(self).__name__} must define fire(ctx, idx)")

    def tick(self, ctx: WorldContext) -> None:
        """Called in every period after the firing one, before anything new fires.

        A disturbance that lasts (a push) ends itself here; the default does nothing.
        """
