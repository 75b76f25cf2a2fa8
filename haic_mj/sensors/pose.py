"""The ideal pose sensor with white Gaussian noise, independent of the plant.

The thesis observes the pose directly (Assumption 3) and, in section 4-2, adds white
Gaussian noise of variance ``σ_n`` to each of x, y and θ (4-5). This module does that
for a batch of runs, each with its own :class:`numpy.random.Generator`, drawing from a
:class:`~haic_mj.sensors.stream.BlockStream` of standard normals, so a run's noise does
not depend on which other runs share its batch or worker.

This module imports only :mod:`haic_mj.frames` and :mod:`haic_mj.sensors.stream`.
"""

from __future__ import annotations

import numpy as np

from haic_mj.frames import wrap_angle
from haic_mj.sensors.stream import BlockStream


class PoseSensor:
    """Additive white Gaussian pose noise, seeded per run.

    Args:
        variance: the noise variance on each of x, y, θ (the thesis' σ_n, (4-5)), or three
            variances, one per dimension.
        rngs: one generator per run.
    """

    def __init__(self, variance, rngs: list[np.random.Generator]):
        var = np.broadcast_to(np.asarray(variance, dtype=float), (3,))
        if np.any(var < 0):
            raise ValueError(f"variance: must be >= 0, got {variance}")
        self._std = np.sqrt(var)
        self._noise = BlockStream(rngs, 3, np.random.Generator.standard_normal)

    def observe(self, pose: np.ndarray) -> np.ndarray:
        """Observed global pose ``(B, 3)`` for the true global pose ``pose``."""
        if not self._std.any():
            return pose.copy()
        o = pose + self._std * self._noise.next()
        o[:, 2] = wrap_angle(o[:, 2])
        return o
