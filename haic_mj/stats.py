"""Intervals for the rates and medians a results directory reports.

"100 %" from 3 runs is not evidence: its 95 % Wilson interval is [44 %, 100 %]. So every
rate in summary.json carries a Wilson score interval and every median a percentile
bootstrap interval. The bootstrap draws from a generator seeded with a constant, so the
same rows give the same interval on every machine, with any number of workers.

Whether two rates differ is Fisher's exact test (:func:`fisher_exact`), with Holm's
correction (:func:`holm`) where one table makes several comparisons; paired comparisons
on shared starts (which variant's J is lower) use the sign test (:func:`sign_test`).
Written here with exact binomial coefficients, so scipy is not a dependency.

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
#: Runs in a 2×2 table up to which Fisher's test sums exact integer probabilities.
FISHER_EXACT_LIMIT = 20_000
#: Relative tolerance for equally probable tables in the log-space sum (as R and scipy).
FISHER_TIE_TOLERANCE = 1e-7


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


def fisher_exact(a: int, b: int, c: int, d: int) -> float:
    """The two-sided p-value of Fisher's exact test on the 2×2 table ``[[a, b], [c, d]]``.

    Rows are the two groups (say, successes ``a`` and failures ``b`` of one controller,
    ``c`` and ``d`` of another). With every margin fixed, ``a`` is hypergeometric; the
    p-value sums the probabilities of every table no more probable than the one observed.
    Up to :data:`FISHER_EXACT_LIMIT` runs in all the probabilities are exact integers
    (their common denominator left out), so "no more probable" needs no floating-point
    tolerance for ties; larger tables, where big integers get slow, are summed in log
    space with the relative tolerance R and scipy use (1e-7).
    """
    if min(a, b, c, d) < 0:
        raise ValueError(f"a 2x2 table holds counts >= 0, not {[[a, b], [c, d]]}")
    n1, n2, k = a + b, c + d, a + c
    lo, hi = max(0, k - n2), min(k, n1)
    if n1 + n2 > FISHER_EXACT_LIMIT:
        return _fisher_log_space(n1, n2, k, lo, hi, a)
    weights = _hypergeometric_weights(n1, n2, k, lo, hi)
    observed = weights[a - lo]
    tail = sum(w for w in weights if w <= observed)
    return min(1.0, tail / math.comb(n1 + n2, k))


def _fisher_log_space(n1: int, n2: int, k: int, lo: int, hi: int, a: int) -> float:
    """:func:`fisher_exact` for large tables: log probabilities from ``math.lgamma``."""

    def log_comb(n: int, r: int) -> float:
        return math.lgamma(n + 1) - math.lgamma(r + 1) - math.lgamma(n - r + 1)

    total = log_comb(n1 + n2, k)
    logs = [log_comb(n1, x) + log_comb(n2, k - x) - total for x in range(lo, hi + 1)]
    bound = logs[a - lo] + math.log1p(FISHER_TIE_TOLERANCE)
    return min(1.0, math.fsum(math.exp(v) for v in logs if v <= bound))


def _hypergeometric_weights(n1: int, n2: int, k: int, lo: int, hi: int) -> list[int]:
    """``comb(n1, x) * comb(n2, k - x)`` for x = lo..hi, each from the last (exact integers)."""
    w = math.comb(n1, lo) * math.comb(n2, k - lo)
    out = [w]
    for x in range(lo, hi):
        w = w * (n1 - x) * (k - x) // ((x + 1) * (n2 - k + x + 1))
        out.append(w)
    return out


def holm(pvalues: Sequence[float]) -> list[float]:
    """Holm's step-down adjusted p-values, in the order given.

    Rejecting where an adjusted value is below α keeps the chance of any false rejection
    among the family below α, whatever the dependence between the tests.
    """
    m = len(pvalues)
    order = sorted(range(m), key=lambda i: pvalues[i])
    out = [0.0] * m
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * pvalues[i]))
        out[i] = running
    return out


def sign_test(wins: int, losses: int) -> float:
    """The two-sided exact binomial (sign) test of ``wins`` against ``losses``, p = 1/2.

    For paired comparisons (two variants on the same starts), ties left out beforehand.
    """
    n = wins + losses
    if min(wins, losses) < 0:
        raise ValueError(f"counts >= 0, not {wins}, {losses}")
    if n == 0:
        return 1.0
    tail = sum(math.comb(n, i) for i in range(min(wins, losses) + 1))
    return min(1.0, 2 * tail / 2**n)
