"""Intervals for the rates and medians a results directory reports, and paired comparisons.

"100 %" from 3 runs is not evidence: its 95 % Wilson interval is [44 %, 100 %]. So every
rate in summary.json carries a Wilson score interval and every median a percentile
bootstrap interval. The bootstrap draws from a generator seeded with a constant, so the
same rows give the same interval on every machine, with any number of workers.

Whether two rates of independent samples differ is Fisher's exact test
(:func:`fisher_exact`), with Holm's correction (:func:`holm`) where one table makes
several comparisons. Controllers that see the same random numbers per seed (common random
numbers) are compared *paired*, seed against seed: success by McNemar's exact test on the
discordant pairs (:func:`mcnemar`), a metric by the Wilcoxon signed-rank test
(:func:`wilcoxon`) or a paired bootstrap of the difference (:func:`paired_bootstrap`), a
declared primary comparison's success rates by their paired difference with Newcombe's
interval (:func:`paired_rate_difference`). Pooled over cells that share their seeds (one
drawn task per seed), a difference's interval resamples seeds whole (:func:`seed_pooled`).
Across cells, the aggregate views of Agarwal et al. 2021 (the ``rliable`` package): the
probability of improvement (:func:`probability_of_improvement`) and the performance
profile (:func:`performance_profile`, its band :func:`profile_band`), both tested against
rliable's own values (tests/data/rliable_reference.py).

The exact tests (Fisher, sign test, McNemar) sum exact binomial coefficients, and the
Wilson interval is the textbook formula: they agree with scipy.stats to the last bits or
better, and every summary.json keeps its bytes. The Wilcoxon test is scipy's: its exact
and normal-approximation branches, ties and zeros are scipy's business.

A leaf module: it imports nothing from ``haic_mj``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

#: The normal quantile of a two-sided 95 % interval.
Z95 = 1.959963984540054
#: Bootstrap resamples per median.
BOOTSTRAP_RESAMPLES = 2000
#: The bootstrap generator's seed (a constant: intervals are part of the results).
BOOTSTRAP_SEED = 20230601
#: What a paired bootstrap may summarise the differences by.
STATISTICS: dict[str, Callable[..., Any]] = {"median": np.median, "mean": np.mean}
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
    """The 95 % percentile-bootstrap interval of the median; None with fewer than 2 values.

    NaN and None are left out. One value has no interval: every resample of it is that
    value, and the zero-width [x, x] would read as an outcome shown to be deterministic
    (several equal values still give [x, x]: that one is). Deterministic: the generator
    is seeded with ``seed`` only.
    """
    x = np.asarray([v for v in values if v is not None], dtype=float)
    x = x[np.isfinite(x)]
    return _bootstrap(x, np.median, resamples, seed) if x.size >= 2 else None


def _bootstrap(
    x: np.ndarray, statistic: Callable[..., Any], resamples: int, seed: int
) -> tuple[float, float] | None:
    """The 95 % percentile interval of ``statistic`` over resamples of ``x`` (None: empty)."""
    if x.size == 0:
        return None
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    values = statistic(x[rng.integers(0, x.size, size=(resamples, x.size))], axis=1)
    lo, hi = np.percentile(values, [2.5, 97.5])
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


# ------------------------------------------------------------------ paired comparisons


@dataclass(frozen=True)
class Paired:
    """One paired test, named, with the number of pairs it compared and why p is what it is."""

    test: str
    #: pairs with a value on both sides (a pair missing either side is left out)
    n: int
    pvalue: float
    #: what decided the p-value, for the table: the discordant counts, or an edge case
    note: str


@dataclass(frozen=True)
class Effect:
    """An effect size (x against y) with its 95 % interval and the number of pairs."""

    estimate: float
    ci: tuple[float, float]
    n: int


def _pairs(x: Sequence[float | None], y: Sequence[float | None]) -> tuple[np.ndarray, np.ndarray]:
    """The pairs with a finite value on both sides, as two float arrays."""
    if len(x) != len(y):
        raise ValueError(f"paired samples have one value per seed each, not {len(x)} and {len(y)}")
    a = np.asarray([np.nan if v is None else v for v in x], dtype=float)
    b = np.asarray([np.nan if v is None else v for v in y], dtype=float)
    keep = np.isfinite(a) & np.isfinite(b)
    return a[keep], b[keep]


def mcnemar(x: Sequence[bool | None], y: Sequence[bool | None]) -> Paired:
    """McNemar's exact test of two paired success records (one entry per seed, each side).

    Only the discordant pairs carry evidence: ``b`` seeds where x succeeds and y fails,
    ``c`` the other way. Under no difference b is Binomial(b + c, 1/2), so the test is
    the exact two-sided binomial test of b against c (:func:`sign_test`, equal to scipy's
    ``binomtest(b, b + c).pvalue``). No discordant pair: no evidence either way, p = 1.
    """
    a, b_ = _pairs(x, y)
    b, c = int(np.sum((a > 0) & (b_ == 0))), int(np.sum((a == 0) & (b_ > 0)))
    note = f"discordant {b} vs {c}" if b + c else "no discordant pairs"
    return Paired("McNemar exact", int(a.size), sign_test(b, c), note)


def wilcoxon(x: Sequence[float | None], y: Sequence[float | None]) -> Paired:
    """The Wilcoxon signed-rank test of paired values x - y (scipy's, two-sided).

    Zero differences are left out (scipy's ``zero_method="wilcox"``). Where every
    difference is zero (every pair tied) there is nothing to rank: p = 1, said so.
    """
    import scipy.stats  # about 1 s to import: every run's summary imports this module

    a, b = _pairs(x, y)
    d = a - b
    if not np.any(d != 0):
        return Paired("Wilcoxon signed-rank", int(d.size), 1.0, "all differences zero")
    p = float(scipy.stats.wilcoxon(d).pvalue)
    return Paired("Wilcoxon signed-rank", int(d.size), p, f"{int(np.sum(d != 0))} non-zero")


def paired_bootstrap(
    x: Sequence[float | None],
    y: Sequence[float | None],
    statistic: str = "median",
    resamples: int = BOOTSTRAP_RESAMPLES,
    seed: int = BOOTSTRAP_SEED,
) -> Effect | None:
    """The median (or mean) of the paired differences x - y with its 95 % bootstrap interval.

    Pairs are resampled whole, so the interval keeps what the pairing removes (the seed's
    own difficulty). Seeded like :func:`bootstrap_median`; None without a complete pair.
    """
    stat = STATISTICS[statistic]
    a, b = _pairs(x, y)
    ci = _bootstrap(a - b, stat, resamples, seed)
    return None if ci is None else Effect(float(stat(a - b)), ci, int(a.size))


def paired_rate_difference(
    x: Sequence[bool | None], y: Sequence[bool | None], z: float = Z95
) -> Effect | None:
    """The difference of two paired success rates, x's minus y's, with Newcombe's interval.

    Newcombe's method 10 (Statistics in Medicine 17, 2635-2650, 1998): each rate's
    Wilson interval, combined through the correlation φ of the 2×2 table of pairs. Unlike
    a bootstrap of 0/1 differences it has width where every pair agrees (20/20 against
    20/20 is not "exactly 0"). None without a complete pair.
    """
    a_, b_ = _pairs(x, y)
    n = int(a_.size)
    if n == 0:
        return None
    s, f = a_ > 0, b_ > 0
    a, b, c, d = (int(np.sum(s & f)), int(np.sum(s & ~f)), int(np.sum(~s & f)),
                  int(np.sum(~s & ~f)))  # fmt: skip
    p1, p2 = (a + b) / n, (a + c) / n
    (l1, u1), (l2, u2) = wilson(a + b, n, z) or (0.0, 1.0), wilson(a + c, n, z) or (0.0, 1.0)
    margins = (a + b) * (c + d) * (a + c) * (b + d)
    phi = 0.0
    if margins:
        phi = max(a * d - b * c - n / 2, 0.0) if a * d > b * c else a * d - b * c
        phi /= math.sqrt(margins)
    lo = math.sqrt(max(0.0, (p1 - l1) ** 2 - 2 * phi * (p1 - l1) * (u2 - p2) + (u2 - p2) ** 2))
    hi = math.sqrt(max(0.0, (u1 - p1) ** 2 - 2 * phi * (u1 - p1) * (p2 - l2) + (p2 - l2) ** 2))
    return Effect(p1 - p2, (max(-1.0, p1 - p2 - lo), min(1.0, p1 - p2 + hi)), n)


# ---------------------------------------------------- aggregate views across cells (rliable)


def probability_of_improvement(
    x: Sequence[Sequence[float]],
    y: Sequence[Sequence[float]],
    resamples: int = BOOTSTRAP_RESAMPLES,
    seed: int = BOOTSTRAP_SEED,
) -> Effect:
    """P(X > Y): the chance that controller x beats y on a random run of a random task.

    ``x[m]`` and ``y[m]`` are the scores of task (cell) m, one per run (1.0/0.0 for
    success, or a metric where larger is better). Per task, the Mann-Whitney probability
    P(x > y) + P(x = y) / 2 over every pair of runs; averaged over tasks, as rliable's
    ``metrics.probability_of_improvement`` (Agarwal et al. 2021). The 95 % interval is its
    stratified bootstrap: within each task, x's runs and y's runs resampled apart
    (rliable's ``StratifiedIndependentBootstrap``), with this module's seeded generator.
    ``n`` is the number of tasks.
    """
    if len(x) != len(y) or not x:
        raise ValueError(f"one score list per task on both sides, not {len(x)} and {len(y)}")
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    point, boot = 0.0, np.zeros(resamples)
    for xm, ym in zip(x, y, strict=True):
        values, codes = np.unique(np.concatenate([xm, ym]).astype(float), return_inverse=True)
        a, b = codes[: len(xm)], codes[len(xm) :]
        # wins[i, j]: value i beats value j (2), ties (1); twice P = counts_x @ wins @ counts_y
        wins = 2 * (values[:, None] > values[None, :]) + np.eye(values.size, dtype=int)
        point += float(_beats(a[None, :], b[None, :], wins)[0])
        ra = a[rng.integers(0, a.size, size=(resamples, a.size))]
        rb = b[rng.integers(0, b.size, size=(resamples, b.size))]
        boot += _beats(ra, rb, wins)
    lo, hi = np.percentile(boot / len(x), [2.5, 97.5])
    return Effect(point / len(x), (float(lo), float(hi)), len(x))


def _beats(a: np.ndarray, b: np.ndarray, wins: np.ndarray) -> np.ndarray:
    """Per row, P(a > b) + P(a = b) / 2 over all pairs of a row of ``a`` and one of ``b``.

    ``a`` and ``b`` hold codes of the distinct values; each row becomes the count of every
    value, so the cost grows with the number of distinct values, not runs squared. The
    counts are integers, divided once: a tie is exactly 0.5.
    """
    ca, cb = _counts(a, wins.shape[0]), _counts(b, wins.shape[0])
    return ((ca @ wins) * cb).sum(axis=1) / (2 * a.shape[1] * b.shape[1])


def _counts(codes: np.ndarray, k: int) -> np.ndarray:
    """Per row of ``codes`` (values 0..k-1), how often each value occurs: one bincount."""
    rows = codes.shape[0]
    flat = (codes + k * np.arange(rows)[:, None]).ravel()
    return np.bincount(flat, minlength=rows * k).reshape(rows, k)


def performance_profile(rates: Sequence[float], taus: Sequence[float]) -> list[float]:
    """The fraction of cells whose success rate is at or above each ``tau`` (rliable's
    average-score distribution, with ``>=`` where rliable counts ``>``)."""
    r = np.asarray(rates, dtype=float)
    if r.size == 0:
        return [0.0 for _ in taus]
    return [float(np.mean(r >= t)) for t in taus]


def profile_band(
    x: Sequence[Sequence[float]],
    taus: Sequence[float],
    resamples: int = BOOTSTRAP_RESAMPLES,
    seed: int = BOOTSTRAP_SEED,
) -> tuple[list[float], list[float]]:
    """The 95 % band of :func:`performance_profile` over the cells' runs ``x[m]``, per tau.

    The stratified bootstrap of rliable's ``create_performance_profile``: within each
    cell its runs are resampled, the cells kept (``StratifiedBootstrap``, no task
    bootstrap); each resample's rates give one profile, and the band is their 2.5 and
    97.5 percentiles.
    """
    if not x:
        return [0.0 for _ in taus], [0.0 for _ in taus]
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    rates = np.stack([np.asarray(xm, dtype=float)[rng.integers(0, len(xm), (resamples, len(xm)))]
                      .mean(axis=1) for xm in x], axis=1)  # fmt: skip
    profiles = (rates[:, :, None] >= np.asarray(taus, dtype=float)).mean(axis=1)
    lo, hi = np.percentile(profiles, [2.5, 97.5], axis=0)
    return [float(v) for v in lo], [float(v) for v in hi]


# -------------------------------------------------- pooled over cells: seeds resampled whole


def seed_pooled(
    d: np.ndarray,
    statistic: str = "mean",
    resamples: int = BOOTSTRAP_RESAMPLES,
    seed: int = BOOTSTRAP_SEED,
) -> Effect | None:
    """The mean (or median) of paired differences pooled over cells, with a seed bootstrap.

    ``d[s, m]`` is the difference on seed ``s`` in cell ``m`` (NaN where either side has
    no value). A seed is one drawn task that every cell shares, so the cells of one seed
    are not independent: the bootstrap resamples seeds (rows) whole, each seed's cells
    together, and the interval keeps what a task does to every cell alike. ``n`` is the
    number of seeds with a pair; None without one. One seed gives a zero-width interval
    (nothing to resample): the caller says so.
    """
    d = np.asarray(d, dtype=float)
    d = d[np.isfinite(d).any(axis=1)] if d.ndim == 2 else d.reshape(0, 0)
    if d.size == 0:
        return None
    stat: Callable[..., Any] = np.nanmedian if statistic == "median" else np.nanmean
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    flat = d[rng.integers(0, d.shape[0], size=(resamples, d.shape[0]))].reshape(resamples, -1)
    keep = np.isfinite(flat).any(axis=1)  # a resample of seeds can miss every pair
    lo, hi = np.percentile(stat(flat[keep], axis=1), [2.5, 97.5])
    return Effect(float(stat(d)), (float(lo), float(hi)), int(d.shape[0]))
