"""The one random block stream: per-run numbers drawn a fixed block of periods at a time.

Every random number a sensor uses (pose noise, fault noise, outliers, dropouts) comes
from here. Run ``r`` draws from its own generator, :data:`BLOCK` periods at once, so its
sequence does not depend on which other runs share its batch or worker: the results are
bitwise identical for any batching. What is drawn (uniforms, standard normals) is a
parameter, so each user keeps the exact numbers it has always had.

This module imports only numpy.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

#: Periods of random numbers drawn at once per run (fixed, so streams are batch-independent).
BLOCK = 256

#: A draw: ``draw(rng, shape)`` -> an array of that shape, e.g. ``Generator.random``.
Draw = Callable[[np.random.Generator, tuple[int, int]], np.ndarray]


class BlockStream:
    """Per-run random numbers, ``width`` per period, drawn ``BLOCK`` periods at a time.

    Args:
        rngs: one generator per run (batch row).
        width: numbers per run and period.
        draw: what to draw, called as ``draw(rng, (BLOCK, width))``; uniforms on [0, 1)
            by default, :meth:`numpy.random.Generator.standard_normal` for Gaussian noise.
    """

    def __init__(
        self, rngs: list[np.random.Generator], width: int, draw: Draw = np.random.Generator.random
    ):
        self._rngs, self._width, self._draw = rngs, width, draw
        self._block = np.zeros((len(rngs), BLOCK, width))
        self._i = BLOCK

    def next(self) -> np.ndarray:
        """``(B, width)`` numbers for this period (a view, valid until the next call)."""
        if self._i == BLOCK:
            for r, rng in enumerate(self._rngs):
                self._block[r] = self._draw(rng, (BLOCK, self._width))
            self._i = 0
        out = self._block[:, self._i]
        self._i += 1
        return out
