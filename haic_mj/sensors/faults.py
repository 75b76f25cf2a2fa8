"""What a real pose sensor adds to the ideal one: noise, bias, outliers, dropouts, latency.

The thesis names a pose sensor over Wi-Fi among the real-world causes of HAIC's weak
spot (5-2, 5-3). The ``sensor`` disturbance (:class:`SensorFault`, stage ``"sensor"``)
configures such faults in a scenario, from ``at`` until ``until``; the sensor owns them:
:class:`SensorFaults` applies every fault of a variant to the observed global pose after
:class:`~haic_mj.sensors.pose.PoseSensor`.

Each fault draws :data:`WIDTH` uniforms per run and period from the run's own sensor-fault
stream (a :class:`~haic_mj.sensors.stream.BlockStream`), for every run, active or not, so
a run's faults depend neither on its batch nor on when the other runs finish.

This module imports :mod:`haic_mj.disturbances.base` (the base classes),
:mod:`haic_mj.params`, :mod:`haic_mj.frames` and :mod:`haic_mj.sensors.stream`.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import ClassVar

import numpy as np
from pydantic import Field, field_serializer, model_validator

from haic_mj.disturbances.base import (
    AT_TOL,
    Disturbance,
    DisturbanceParams,
    Mark,
    Track,
    num,
    pose_text,
)
from haic_mj.frames import wrap_angle
from haic_mj.params import NOISE_MAX, POSE_UNIT, Num, Pose
from haic_mj.sensors.stream import BlockStream

#: Largest standard deviation of an outlier's jump, m or rad.
OUTLIER_MAX = 10.0

#: Uniforms per sensor fault per period: 6 noise, 1 outlier hit, 6 outlier jump, 1 dropout.
WIDTH = 14


class SensorFaultParams(DisturbanceParams):
    """What a real pose sensor adds, from ``at`` until ``until`` (both plants)."""

    until: Num | None = Field(
        None, description="run time when it ends", json_schema_extra={"unit": "s"}
    )
    noise: Num = Field(
        0.0,
        ge=0,
        le=NOISE_MAX,
        description="extra variance on x, y, θ",
        json_schema_extra={"unit": "m², rad²"},
    )
    bias: Pose = Field((0.0, 0.0, 0.0), description="added to x, y, θ", json_schema_extra=POSE_UNIT)
    outlier_prob: Num = Field(0.0, ge=0, le=1, description="per period")
    outlier_size: Num = Field(
        0.0,
        ge=0,
        le=OUTLIER_MAX,
        description="std of an outlier's jump",
        json_schema_extra={"unit": "m, rad"},
    )
    dropout_prob: Num = Field(0.0, ge=0, le=1, description="missing frame: hold the last")
    latency: Num = Field(
        0,
        ge=0,
        le=1000,
        description="delay of a frame; a fraction of a period interpolates two frames",
        json_schema_extra={"unit": "periods"},
    )

    @field_serializer("latency")
    def _whole(self, latency: float) -> float | int:
        """A whole number of periods as an int, as summary.json has always written it."""
        return int(latency) if float(latency).is_integer() else latency

    def describe(self) -> str:
        """The fault in a few words with its units, for events.csv and the viewers."""
        parts = []
        if self.noise:
            parts.append(f"noise variance {num(self.noise, 'm² or rad²')}")
        if any(self.bias):
            parts.append(f"bias {pose_text(self.bias)}")
        if self.outlier_prob:
            parts.append(f"outliers {num(100 * self.outlier_prob, '%')} of std "
                         f"{num(self.outlier_size, 'm or rad')}")  # fmt: skip
        if self.dropout_prob:
            parts.append(f"dropouts {num(100 * self.dropout_prob, '%')}")
        if self.latency:
            parts.append(f"latency {num(self.latency, 'periods')}")
        return ", ".join(parts) or "none"

    @model_validator(mode="after")
    def _window(self) -> SensorFaultParams:
        if self.until is not None and self.until <= self.at:
            raise ValueError(f"until ({self.until}) must be after at ({self.at})")
        return self


class SensorFault(Disturbance):
    """The ``sensor`` disturbance component: its faults are applied by :class:`SensorFaults`."""

    Params: ClassVar[type[DisturbanceParams]] = SensorFaultParams
    stage: ClassVar[str] = "sensor"
    params: SensorFaultParams

    def describe(self) -> str:
        """What the sensor adds, with units (the events' text)."""
        return self.params.describe()

    def marks(self, track: Track) -> list[Mark]:
        """Markers on the observed pose while the fault is on: from ``at`` until ``until``."""
        until = self.params.until
        k1 = None if until is None else max(0, math.ceil((until - AT_TOL) / self.dt))
        return [replace(m, k1=k1) for m in super().marks(track)]


def _normals(u: np.ndarray) -> np.ndarray:
    """``(B, 3)`` standard normals from ``(B, 6)`` uniforms (Box–Muller, pairwise)."""
    return np.sqrt(-2.0 * np.log1p(-u[:, 0::2])) * np.cos(2.0 * np.pi * u[:, 1::2])


class SensorFaults:
    """The sensor faults of one variant, applied to a batch's observations period by period.

    Applied in this order: bias and extra noise, outliers, then the dropout (a missing
    frame holds the last delivered one, as a ROS subscriber keeps the last message) and
    the latency (the frame from ``latency`` periods ago is delivered).

    Args:
        specs: the variant's ``sensor`` entries (:class:`SensorFaultParams`).
        B: runs in the batch.
        rngs: one generator per run: its sensor-fault stream.
        dt: the control period in seconds.
    """

    def __init__(self, specs: list, B: int, rngs: list[np.random.Generator], dt: float):
        self.specs = specs
        self.dt = dt
        # Each fault has its own 14 uniforms per period, so two faults are independent.
        self._u = BlockStream(rngs, WIDTH * len(specs)) if specs else None
        depth = math.floor(max([s.latency for s in specs], default=0)) + 2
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
        delayed = self._delayed(latency, k)
        fresh = ~np.isnan(self._last[:, 0])
        out = np.where((drop & fresh)[:, None], self._last, delayed)
        self._last = out.copy()
        return out, events

    def _delayed(self, latency: float, k: int) -> np.ndarray:
        """The frame ``latency`` periods old: a stored one for a whole number; between
        the two around it, linearly (θ the shorter way round), for a fraction — a
        motion-capture stream much faster than the control period, delayed by a time that
        is no whole number of periods. Before the first frames exist, the oldest there is."""
        n = math.floor(latency)
        frac = latency - n
        if frac == 0.0 or n + 1 > k:
            return self._history[:, min(n, k)]
        newer, older = self._history[:, n], self._history[:, n + 1]
        out = newer + frac * (older - newer)
        out[:, 2] = wrap_angle(newer[:, 2] + frac * wrap_angle(older[:, 2] - newer[:, 2]))
        return out
