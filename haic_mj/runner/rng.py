"""The random generators of a run: derived from the scenario seed and the run index only."""

from __future__ import annotations

import numpy as np

#: Stream of each consumer (:func:`run_rng`).
SENSOR_NOISE, WORLD, SENSOR_FAULTS = 0, 1, 2


def run_rng(seed: int, run: int, stream: int = SENSOR_NOISE) -> np.random.Generator:
    """Generator ``stream`` of run ``run``: independent of variant, batch and worker.

    Stream 0 is the sensor noise, 1 the world disturbances (kidnap spread), 2 the sensor
    faults, so adding a disturbance never changes the noise a run sees. The same run
    index gets the same numbers in every variant (common random numbers), so variants
    are compared on identical disturbances.
    """
    key = (run,) if stream == 0 else (run, stream)
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=key))


def run_rngs(seed: int, runs: np.ndarray, stream: int = SENSOR_NOISE) -> list[np.random.Generator]:
    """:func:`run_rng` of each run of a batch."""
    return [run_rng(seed, int(r), stream) for r in runs]
