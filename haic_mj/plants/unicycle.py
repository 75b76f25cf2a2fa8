"""The ideal unicycle of the thesis' chapter 4, batched over runs.

``ẋ = v cosθ, ẏ = v sinθ, θ̇ = ω`` (2-2), no slip, no dynamics: the input is the velocity.

Integration is *exact* for the zero-order-hold input the runner applies: with ``(v, ω)``
constant over ``T`` the robot moves on a circular arc, and

    Δθ = ωT,   Δx = vT·sinc(ωT/2)·cos(θ + ωT/2),   Δy = vT·sinc(ωT/2)·sin(θ + ωT/2)

is the closed form of that arc (``sinc(a) = sin a / a``, smooth through ``ω = 0``). So the
plant adds no discretisation error at all — the only error of a run is the controller's
own forward-Euler discretisation, which is what the thesis studies. ``substeps``
splits ``T`` into equal arcs; it changes nothing but rounding and exists so that a
disturbance can act inside a period.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from pydantic import Field

from haic_mj.frames import wrap_angle
from haic_mj.params import StrictModel
from haic_mj.plants.base import Plant


class UnicycleParams(StrictModel):
    """The ideal unicycle of chapter 4 (scenario ``plant: {type: unicycle}``)."""

    substeps: int = Field(1, ge=1, description="equal arcs per control period")


class Unicycle(Plant):
    """Exact-arc unicycle, ``B`` runs at once (the Plant contract of ``plants/base.py``).

    Any control period works (the arc is exact); it has only what every plant can do
    (place the robot: a kidnap), no physics to disturb and nothing to report, and only a
    non-finite pose (a diverging controller) makes a run untrustworthy: the defaults of
    :class:`~haic_mj.plants.base.Plant`.
    """

    Params: ClassVar[type] = UnicycleParams
    batched: ClassVar[bool] = True

    def __init__(self, params: UnicycleParams | None = None):
        self.substeps = (params or UnicycleParams()).substeps
        self._pose = np.zeros((0, 3))

    def reset(self, pose0: np.ndarray) -> None:
        pose0 = np.array(pose0, dtype=float, ndmin=2)
        self._pose = pose0.copy()
        self._pose[:, 2] = wrap_angle(self._pose[:, 2])

    def apply(self, u: np.ndarray, T: float, active: np.ndarray | None = None) -> None:
        # Every run is integrated (array operations: skipping the inactive buys nothing).
        u = np.asarray(u, dtype=float)
        v, w = u[:, 0], u[:, 1]
        h = T / self.substeps
        x, y, th = self._pose[:, 0].copy(), self._pose[:, 1].copy(), self._pose[:, 2].copy()
        half = 0.5 * w * h
        # np.sinc(x) = sin(πx)/(πx)
        chord = v * h * np.sinc(half / np.pi)
        for _ in range(self.substeps):
            mid = th + half
            x += chord * np.cos(mid)
            y += chord * np.sin(mid)
            th = th + w * h
        self._pose = np.stack([x, y, wrap_angle(th)], axis=1)

    @property
    def pose(self) -> np.ndarray:
        return self._pose.copy()

    def set_pose(self, mask: np.ndarray, pose: np.ndarray) -> None:
        """Teleport the runs in ``mask`` to the matching rows of ``pose`` ``(B, 3)``."""
        mask = np.asarray(mask, dtype=bool)
        self._pose[mask] = np.asarray(pose, dtype=float)[mask]
        self._pose[:, 2] = wrap_angle(self._pose[:, 2])
