"""Scheduled disturbances: what the world does to a run, and what the sensor does to it.

The thesis ends on HAIC's weak spot — it "is not robust against large sudden value
changes" (5-2, 5-3) — and names the real-world causes on Cody: wheels that slip,
casters that jam, a drivetrain that ignores small inputs, and a pose sensor over Wi-Fi.
Each disturbance here is one of those, configured in a scenario (``disturbances:`` for
every variant, or ``suite:`` for a matrix of classes × levels) with a start time ``at``
in seconds of run time:

========== ======= ==========================================================
type       plants  effect
========== ======= ==========================================================
kidnap     both    the robot is picked up and put down: global offset + spread
push       MuJoCo  a force (or impulse) on the chassis, robot or world frame
goal_change both   the current attempt's goal moves to a new pose
friction   MuJoCo  floor friction scale, per-tyre friction, low-friction patches
drivetrain MuJoCo  per-wheel breakaway torque (deadband), torque limit, weak wheel
caster     MuJoCo  a caster jams: its contact gets sliding friction
sensor     both    extra noise, bias, outliers, dropouts (hold last), latency
========== ======= ==========================================================

Randomness (kidnap spread, outliers, dropouts) comes from each run's own generator,
drawn in fixed blocks, so a run's disturbances do not depend on its batch or worker.
Every disturbance that fires is reported as an event (time, run, text).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar, Literal

import numpy as np
from pydantic import Field, model_validator

from haic_mj.disturbances.base import DisturbanceParams, Event, WorldContext, WorldDisturbance
from haic_mj.frames import wrap_angle
from haic_mj.params import Num, Pose, StrictModel

__all__ = ["DisturbanceParams", "Event", "WorldContext", "WorldDisturbance"]

# ---------------------------------------------------------------------------- parameters


class KidnapParams(DisturbanceParams):
    """The robot is picked up and put down (both plants)."""

    offset: Pose = (0.0, 0.0, 0.0)
    spread: Pose = Field((0.0, 0.0, 0.0), description="± uniform jitter per run")


class PushParams(DisturbanceParams):
    """A force on the chassis for ``duration`` (MuJoCo); ``impulse`` = force × duration."""

    duration: Num = Field(0.2, gt=0)
    force: tuple[Num, Num] | None = None
    impulse: tuple[Num, Num] | None = None
    torque: Num = 0.0
    frame: Literal["robot", "world"] = "robot"

    @model_validator(mode="after")
    def _one(self) -> PushParams:
        if (self.force is None) == (self.impulse is None):
            raise ValueError("give exactly one of force [N] or impulse [N·s]")
        return self


class GoalChangeParams(DisturbanceParams):
    """The current attempt's goal moves (both plants)."""

    goal: Pose


class Patch(StrictModel):
    center: tuple[Num, Num]
    radius: Num = Field(gt=0)
    friction: Num = Field(gt=0)


class FrictionParams(DisturbanceParams):
    """Floor friction scale, per-tyre friction, low-friction patches (MuJoCo)."""

    scale: Num | None = Field(None, gt=0)
    wheels: tuple[Num | None, Num | None] | None = None
    patches: list[Patch] = Field(default_factory=list)

    def describe(self) -> str:
        parts = []
        if self.scale:
            parts.append(f"scale {self.scale}")
        if self.wheels:
            parts.append(f"wheels {self.wheels}")
        if self.patches:
            parts.append(f"{len(self.patches)} patch(es)")
        return ", ".join(parts)


class DrivetrainParams(DisturbanceParams):
    """Per-wheel (left, right) breakaway torque, torque limit, gain scale (MuJoCo)."""

    frictionloss: tuple[Num, Num] | None = None
    torque_limit: tuple[Num, Num] | None = None
    gain: tuple[Num, Num] | None = None

    def describe(self) -> str:
        items = (
            ("frictionloss", self.frictionloss),
            ("torque_limit", self.torque_limit),
            ("gain", self.gain),
        )
        return ", ".join(f"{k} {v}" for k, v in items if v)


class CasterParams(DisturbanceParams):
    """A caster jammed by dirt (thesis 5-1) gets sliding friction (MuJoCo)."""

    which: Literal["front", "rear"] = "front"
    friction: Num = Field(0.5, gt=0)


class SensorFaultParams(DisturbanceParams):
    """What a real pose sensor adds, from ``at`` until ``until`` (both plants)."""

    until: Num | None = None
    noise: Num = Field(0.0, ge=0, description="extra variance on x, y, θ")
    bias: Pose = (0.0, 0.0, 0.0)
    outlier_prob: Num = Field(0.0, ge=0, le=1)
    outlier_size: Num = Field(0.0, ge=0, description="std of an outlier's jump")
    dropout_prob: Num = Field(0.0, ge=0, le=1, description="missing frame: hold the last")
    latency: int = Field(0, ge=0, le=1000, description="control periods")

    def describe(self) -> str:
        parts = [f"{k} {v}" for k, v in (("noise", self.noise), ("outlier_prob", self.outlier_prob),
                 ("dropout_prob", self.dropout_prob), ("latency", self.latency)) if v]  # fmt: skip
        if any(self.bias):
            parts.append(f"bias {tuple(self.bias)}")
        return ", ".join(parts) or "none"

    @model_validator(mode="after")
    def _window(self) -> SensorFaultParams:
        if self.until is not None and self.until <= self.at:
            raise ValueError(f"until ({self.until}) must be after at ({self.at})")
        return self


# ---------------------------------------------------------------------------- components


class _Component:
    Params: ClassVar[type[DisturbanceParams]]
    requires: ClassVar[frozenset[str]] = frozenset()
    stage: ClassVar[str] = "world"


class Kidnap(_Component):
    Params = KidnapParams


class Push(_Component):
    Params = PushParams
    requires = frozenset({"push"})


class GoalChange(_Component):
    Params = GoalChangeParams


class Friction(_Component):
    Params = FrictionParams
    requires = frozenset({"friction"})


class Drivetrain(_Component):
    Params = DrivetrainParams
    requires = frozenset({"drivetrain"})


class Caster(_Component):
    Params = CasterParams
    requires = frozenset({"caster"})


class SensorFault(_Component):
    Params = SensorFaultParams
    stage = "sensor"


#: Periods of random numbers drawn at once per run (fixed, so streams are batch-independent).
BLOCK = 256
#: Uniforms per sensor fault per period: 6 noise, 1 outlier hit, 6 outlier jump, 1 dropout.
WIDTH = 14


class BlockStream:
    """Per-run uniform random numbers, ``width`` per period, drawn ``BLOCK`` periods at a time."""

    def __init__(self, rngs: list[np.random.Generator], width: int):
        self._rngs, self._width = rngs, width
        self._block = np.zeros((len(rngs), BLOCK, width))
        self._i = BLOCK

    def next(self) -> np.ndarray:
        """``(B, width)`` uniforms on [0, 1) for this period."""
        if self._i == BLOCK:
            for r, rng in enumerate(self._rngs):
                self._block[r] = rng.random((BLOCK, self._width))
            self._i = 0
        out = self._block[:, self._i]
        self._i += 1
        return out


def _normals(u: np.ndarray) -> np.ndarray:
    """``(B, 3)`` standard normals from ``(B, 6)`` uniforms (Box–Muller, pairwise)."""
    return np.sqrt(-2.0 * np.log1p(-u[:, 0::2])) * np.cos(2.0 * np.pi * u[:, 1::2])


class SensorFaults:
    """What a real pose sensor adds to the ideal one: noise, bias, outliers, dropouts, latency.

    Applied to the observed global pose after :class:`~haic_mj.sensors.PoseSensor`, in this
    order: bias and extra noise, outliers, then the dropout (a missing frame holds the last
    delivered one, as a ROS subscriber keeps the last message) and the latency (the
    frame from ``latency`` periods ago is delivered).
    """

    def __init__(self, specs: list, B: int, rngs: list[np.random.Generator], dt: float):
        self.specs = specs
        self.dt = dt
        # Each fault has its own 14 uniforms per period, so two faults are independent.
        self._u = BlockStream(rngs, WIDTH * len(specs)) if specs else None
        depth = max([s.latency for s in specs], default=0) + 1
        self._history = np.full((B, depth, 3), np.nan)
        self._last = np.full((B, 3), np.nan)
        self._open = [False] * len(specs)

    def __call__(
        self, k: int, o: np.ndarray, active: np.ndarray | None = None
    ) -> tuple[np.ndarray, list[tuple[int, str]]]:
        """The delivered observation for period ``k`` and the events of the active runs.

        Random numbers are drawn for every run, active or not, so a run's stream never
        depends on when the others finish.
        """
        if self._u is None:
            return o, []
        t = k * self.dt
        u_all = self._u.next()
        active = np.ones(len(o), dtype=bool) if active is None else active
        idx = np.flatnonzero(active)
        o = o.copy()
        events: list[tuple[int, str]] = []
        latency = 0
        drop = np.zeros(len(o), dtype=bool)
        for n, s in enumerate(self.specs):
            on = s.at <= t + 1e-9 and (s.until is None or t < s.until - 1e-9)
            if on != self._open[n]:
                self._open[n] = on
                what = "starts" if on else "ends"
                events += [(int(i), f"sensor fault {what}: {s.describe()}") for i in idx]
            if not on:
                continue
            u = u_all[:, WIDTH * n : WIDTH * (n + 1)]
            o += np.asarray(s.bias)
            if s.noise > 0:
                o += np.sqrt(s.noise) * _normals(u[:, 0:6])
            if s.outlier_prob > 0:
                hit = u[:, 6] < s.outlier_prob
                o[hit] += (s.outlier_size * _normals(u[:, 7:13]))[hit]
                events += [(int(i), "sensor outlier") for i in np.flatnonzero(hit & active)]
            if s.dropout_prob > 0:
                drop |= u[:, 13] < s.dropout_prob
            latency = max(latency, s.latency)
        o[:, 2] = wrap_angle(o[:, 2])
        self._history = np.roll(self._history, 1, axis=1)
        self._history[:, 0] = o
        delayed = self._history[:, min(latency, k)]
        fresh = ~np.isnan(self._last[:, 0])
        out = np.where((drop & fresh)[:, None], self._last, delayed)
        self._last = out.copy()
        return out, events


@dataclass
class _Push:
    until_k: int
    runs: np.ndarray


@dataclass
class DisturbanceSchedule:
    """Fires the world disturbances of one variant on a batch of runs, period by period."""

    specs: list
    runs: np.ndarray
    rngs: list[np.random.Generator]
    dt: float
    _fired: set = field(default_factory=set)
    _pushes: list = field(default_factory=list)

    def before_period(self, k: int, plant, goal: np.ndarray, active: np.ndarray):
        """Apply what is due at period ``k``; returns ``(new_goal_or_None, events)``.

        ``goal`` is the ``(B, 3)`` global goal of each run's current attempt; a
        ``goal_change`` returns a copy with the changed rows (the runner tells the
        controller, as it does for a sequence's next goal).
        """
        t = k * self.dt
        events: list[tuple[int, str]] = []
        new_goal = None
        for p in [p for p in self._pushes if k >= p.until_k]:
            for i in p.runs:
                plant.push(int(i), (0.0, 0.0), 0.0)
            self._pushes.remove(p)
        for n, s in enumerate(self.specs):
            if n in self._fired or t + 1e-9 < s.at:
                continue
            self._fired.add(n)
            idx = np.flatnonzero(active)
            if s.type == "kidnap":
                self._kidnap(s, plant, idx, events)
            elif s.type == "goal_change":
                new_goal = goal.copy() if new_goal is None else new_goal
                new_goal[idx] = np.asarray(s.goal, dtype=float)
                events += [(int(i), f"goal changed to {tuple(s.goal)}") for i in idx]
            elif s.type == "push":
                self._push(s, k, plant, idx, events)
            elif s.type == "friction":
                for i in idx:
                    if s.scale is not None:
                        plant.set_floor_friction(int(i), plant.floor_friction * s.scale)
                    if s.wheels is not None:
                        plant.set_wheel_friction(int(i), *s.wheels)
                    if s.patches:
                        patches = [(*p.center, p.radius, p.friction) for p in s.patches]
                        plant.set_friction_patches(int(i), patches)
                events += [(int(i), f"friction: {s.describe()}") for i in idx]
            elif s.type == "drivetrain":
                for i in idx:
                    plant.set_drivetrain(int(i), s.frictionloss, s.torque_limit, s.gain)
                events += [(int(i), f"drivetrain: {s.describe()}") for i in idx]
            elif s.type == "caster":
                for i in idx:
                    plant.block_caster(int(i), s.which, s.friction)
                events += [(int(i), f"{s.which} caster blocked (mu={s.friction})") for i in idx]
        return new_goal, events

    def _kidnap(self, s, plant, idx: np.ndarray, events: list) -> None:
        pose = plant.pose
        spread = np.asarray(s.spread, dtype=float)
        for i in idx:
            jitter = (2.0 * self.rngs[i].random(3) - 1.0) * spread
            pose[i] = pose[i] + np.asarray(s.offset, dtype=float) + jitter
            pose[i, 2] = wrap_angle(pose[i, 2])
            events.append((int(i), f"kidnapped to ({pose[i, 0]:.3f}, {pose[i, 1]:.3f}, "
                                   f"{pose[i, 2]:.3f})"))  # fmt: skip
        mask = np.zeros(len(pose), dtype=bool)
        mask[idx] = True
        plant.set_pose(mask, pose)

    def _push(self, s, k: int, plant, idx: np.ndarray, events: list) -> None:
        periods = max(1, round(s.duration / self.dt))
        if s.force is not None:
            force = np.asarray(s.force, dtype=float)
        else:
            force = np.asarray(s.impulse, dtype=float) / (periods * self.dt)
        heading = plant.pose[:, 2]
        for i in idx:
            f = force
            if s.frame == "robot":
                c, sn = np.cos(heading[i]), np.sin(heading[i])
                f = np.array([c * force[0] - sn * force[1], sn * force[0] + c * force[1]])
            plant.push(int(i), (float(f[0]), float(f[1])), float(s.torque))
            events.append((int(i), f"push {tuple(np.round(f, 3))} N for {periods * self.dt:g} s"))
        self._pushes.append(_Push(until_k=k + periods, runs=idx))
