"""Intervals for the rates and medians a results directory reports.

"100 %" from 3 runs is not evidence: its 95 % Wilson interval is [44 %, 100 %]. So every
rate in summary.json carries a Wilson score interval and every median a percentile
bootstrap interval. The bootstrap draws from a generator seeded with a constant, so the
same rows give the same interval on every machine, with any number of workers.

A leaf module: it imports nothing from ``haic_mj``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

#: The normal quantile of a two-sided 95 % interval.
Z95 = 1.959963984540054
#: Bootstrap resamples per median.
BOOTSTRAP_RESAMPLES = 2000
#: The bootstrap generator's seed (a constant: intervals are part of the results).
BOOTSTRAP_SEED = 20230601


def wilson(successes: int, trials: int, z: float = Z95) -> tuple[float, float] | None:
    """The Wilson score interval of a success rate, as fractions; None without trials."""
    if trials <= 0:
        return None
    p = successes / trials
    denom = 1.0 + z * z / trials
    centre = (p + z * z / (2 * trials)) / denom
    half = z * math.sqrt(p * (1.0 - p) / trials + z * z / (4 * trials * trials)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


def bootstrap_median(
    values: Sequence[float | None],
    resamples: int = BOOTSTRAP_RESAMPLES,
    seed: int = BOOTSTRAP_SEED,
) -> tuple[float, float] | None:
    """The 95 % percentile-bootstrap interval of the median; None without values.

    NaN and None are left out. Deterministic: the generator is seeded with ``seed`` only.
    """
    x = np.asarray([v for v in values if v is not None], dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return None
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    medians = np.median(x[rng.integers(0, x.size, size=(resamples, x.size))], axis=1)
    lo, hi = np.percentile(medians, [2.5, 97.5])
    return float(lo), float(hi)
