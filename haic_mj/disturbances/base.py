"""The contract of a disturbance: its parameters, its hook, and what the hook may touch.

A disturbance is a component class (registered by name, entry point or dotted path),
derived from :class:`Disturbance`, which gives each declaration its default:

* ``Params`` — a pydantic model derived from :class:`DisturbanceParams`, so it has ``at``,
  the run time in seconds when it fires;
* ``requires`` — the plant capabilities it needs (``"push"``, ``"friction"``, ...; none by
  default); the scenario loader rejects it on a plant that lacks one;
* ``stage`` — ``"world"`` (the default: acts on the plant or the goal before a control
  period) or ``"sensor"`` (acts on the observation; the sensor model owns those, see
  :mod:`haic_mj.sensors.faults`);
* ``describe()`` — the entry in a few words, plain numbers with units (events.csv and the
  viewers' labels); by default its parameters but ``at``;
* ``marks(track)`` — what a viewer draws of it in one run (:class:`Mark`, plain data, from
  the run's :class:`Track`); by default a badge on the robot (world stage) or markers on
  the observed pose (sensor stage) from the first period it is on. A viewer draws the
  marks of every component alike and knows none by name.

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

import math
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


def num(x: float, unit: str = "") -> str:
    """A number as events.csv and the viewers print it: ``0.472``, ``25 N``."""
    return f"{float(x):.4g} {unit}".strip()


def nums(xs, unit: str = "") -> str:
    """Numbers (``None``: unchanged) as one tuple with its unit: ``(0.472, 25) N``."""
    inner = ", ".join("unchanged" if x is None else num(x) for x in xs)
    return f"({inner}) {unit}".strip()


def pose_text(pose) -> str:
    """A global pose with its units: ``(0.8 m, 0.5 m, 0 rad)``."""
    x, y, th = (float(v) for v in pose)
    return f"({num(x, 'm')}, {num(y, 'm')}, {num(th, 'rad')})"


@dataclass(frozen=True)
class Track:
    """One run as a viewer holds it, what the marks are drawn from.

    Attributes:
        k: the control period of each sample ``(N,)``, increasing.
        pose: the true global pose at each sample ``(N, 3)`` (after the world
            disturbances of its period: a kidnap's landing pose).
        obs: the observed global pose at each sample ``(N, 3)``.
    """

    k: np.ndarray
    pose: np.ndarray
    obs: np.ndarray

    def at(self, k: int) -> int | None:
        """The index of the first sample at or after period ``k``; None if there is none."""
        j = int(np.searchsorted(self.k, k))
        return j if j < len(self.k) else None


@dataclass(frozen=True)
class Mark:
    """One thing a viewer draws of a disturbance in one run, from period ``k0`` on.

    Attributes:
        kind: ``arrow`` (a force at the robot: ``vector`` in N, world frame), ``jump``
            (from ``points[0]`` to ``points[1]``, global x, y), ``disc`` (a floor region:
            ``points[0]`` its centre, ``radius``), ``floor`` (the whole floor), ``badge``
            (text on the robot), ``trace`` (markers on the observed pose).
        label: its text, plain numbers with units.
        k0: the first period it is drawn in.
        k1: the period after the last it acts in (None: to the run's end): the span of
            an arrow or a trace and of the timeline's "disturbance active" series; what
            was drawn stays in the 3D view afterwards, as the trajectory does.
    """

    kind: str
    label: str
    k0: int
    k1: int | None = None
    vector: tuple[float, float] = (0.0, 0.0)
    points: tuple[tuple[float, float], ...] = ()
    radius: float = 0.0


class Disturbance:
    """Base class of every disturbance: its declarations, with defaults (module docstring).

    Args:
        params: this entry's validated ``Params``.
        dt: the control period in seconds.
    """

    Params: ClassVar[type[DisturbanceParams]] = DisturbanceParams
    requires: ClassVar[frozenset[str]] = frozenset()
    stage: ClassVar[str] = "world"

    def __init__(self, params: DisturbanceParams, dt: float) -> None:
        self.params = params
        self.dt = dt

    @property
    def k0(self) -> int:
        """The period it fires in: the first with ``k * dt + AT_TOL >= at``."""
        return max(0, math.ceil((self.params.at - AT_TOL) / self.dt))

    def describe(self) -> str:
        """The entry in a few words: its parameters but ``at``, as ``name value``."""
        values = self.params.model_dump(exclude={"at"})
        return ", ".join(f"{k} {v}" for k, v in values.items() if v)

    def marks(self, track: Track) -> list[Mark]:
        """What a viewer draws of this entry in the run ``track``: a badge on the robot, or
        for a sensor fault markers on the observed pose, from the firing period on."""
        if track.at(self.k0) is None:
            return []
        kind = "trace" if self.stage == "sensor" else "badge"
        return [Mark(kind, f"{type(self).__name__.lower()}: {self.describe()}", self.k0)]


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

    Built, as every :class:`Disturbance`, from its ``params`` and the control period ``dt``.

    """

    def fire(self, ctx: WorldContext, idx: np.ndarray) -> None:
        """Act once, in the first period with ``t + AT_TOL >= at``, on the active rows ``idx``."""
        raise NotImplementedError(f"{type(self).__name__} must define fire(ctx, idx)")

    def tick(self, ctx: WorldContext) -> None:
        """Called in every period after the firing one, before anything new fires.

        A disturbance that lasts (a push) ends itself here; the default does nothing.
        """
