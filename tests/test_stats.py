"""Intervals, Fisher's exact test, Holm and the sign test (haic_mj.stats); summary intervals;
the paired tests (McNemar, Wilcoxon, paired bootstrap, Newcombe), the seed-pooled bootstrap
and the rliable views, against textbook values, scipy and rliable's stored values."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest
import scipy.stats

from haic_mj import stats
from haic_mj.stats import (
    bootstrap_median,
    fisher_exact,
    holm,
    mcnemar,
    paired_bootstrap,
    paired_rate_difference,
    performance_profile,
    probability_of_improvement,
    profile_band,
    seed_pooled,
    sign_test,
    wilcoxon,
    wilson,
)


@pytest.mark.parametrize(
    ("k", "n", "lo", "hi"),
    [
        (3, 3, 0.4385, 1.0),  # "100 %" of 3 runs: the issue's [44 %, 100 %]
        (0, 10, 0.0, 0.2775),
        (20, 20, 0.8389, 1.0),
        (5, 10, 0.2366, 0.7634),
    ],
)
def test_wilson_matches_the_textbook_values(k, n, lo, hi):
    got = wilson(k, n)
    assert got is not None
    assert got[0] == pytest.approx(lo, abs=1e-4) and got[1] == pytest.approx(hi, abs=1e-4)


def test_wilson_without_trials_is_none():
    assert wilson(0, 0) is None


def test_bootstrap_median_is_deterministic_and_brackets_the_median():
    x = np.random.default_rng(1).normal(size=101)
    a, b = bootstrap_median(list(x)), bootstrap_median(list(x))
    assert a == b
    assert a is not None and a[0] < float(np.median(x)) < a[1]
    # More data, a narrower interval.
    big = bootstrap_median(list(np.random.default_rng(1).normal(size=2001)))
    assert big is not None and big[1] - big[0] < a[1] - a[0]


def test_bootstrap_median_leaves_out_missing_values():
    assert bootstrap_median([None, float("nan")]) is None
    assert bootstrap_median([2.0, None, 2.0, float("nan")]) == (2.0, 2.0)
    assert bootstrap_median([2.0, None, float("nan")]) is None  # one value: no interval


def test_a_finished_summary_has_an_interval_on_every_rate_and_median(tmp_path):
    import haic_mj

    sc = haic_mj.load("aic_limit")
    res = haic_mj.run(sc, out=tmp_path / "r", workers=1)
    for v in res.summary["variants"].values():
        for key in ("reached", "converged", "t_conv_median", "J_median", "c_N_median",
                    "abs_y_N_median"):  # fmt: skip
            assert f"{key}_ci95" in v
        lo, hi = v["converged_ci95"]
        assert 0.0 <= lo <= v["converged"] / v["attempts"] <= hi <= 1.0
        if v["settle_assessed"]:
            lo, hi = v["settled_ci95"]
            assert lo <= v["settled"] / v["settle_assessed"] <= hi
        else:
            assert v["settled_ci95"] is None
        if v["attempts"] == 1:  # one value has no interval (stats.bootstrap_median)
            assert v["J_median_ci95"] is None and v["J_median"] is not None
        else:
            lo, hi = v["J_median_ci95"]
            assert lo <= v["J_median"] <= hi


@pytest.mark.parametrize(
    ("table", "p"),
    [
        ((3, 1, 1, 3), 0.4857142857),  # Fisher's lady tasting tea: 3 of 4 cups right
        ((1, 9, 11, 3), 0.0027594562),  # the dieting example of Fisher's test's literature
        ((8, 2, 1, 5), 0.0349650350),
        ((20, 0, 0, 20), 1.4508889104e-11),
        ((15, 5, 20, 0), 0.0471240471),
        ((10, 10, 10, 10), 1.0),
        ((0, 5, 0, 5), 1.0),  # nobody succeeds: no evidence either way
        ((0, 0, 0, 0), 1.0),
    ],
)
def test_fisher_exact_matches_known_values(table, p):
    got = fisher_exact(*table)
    assert got == pytest.approx(p, rel=1e-8)
    a, b, c, d = table
    # The test is symmetric in the two rows and in the two columns.
    assert fisher_exact(c, d, a, b) == pytest.approx(got, rel=1e-12)
    assert fisher_exact(b, a, d, c) == pytest.approx(got, rel=1e-12)


def test_fisher_exact_agrees_with_scipy():
    scipy_stats = pytest.importorskip("scipy.stats")
    rng = np.random.default_rng(7)
    for a, b, c, d in rng.integers(0, 25, size=(200, 4)):
        ours = fisher_exact(int(a), int(b), int(c), int(d))
        theirs = scipy_stats.fisher_exact([[a, b], [c, d]]).pvalue
        assert ours == pytest.approx(theirs, rel=1e-9, abs=1e-300), (a, b, c, d)


def test_the_log_space_sum_of_large_tables_agrees_with_the_exact_one(monkeypatch):
    tables = [(3, 1, 1, 3), (1, 9, 11, 3), (100, 900, 130, 870), (12, 5, 3, 20)]
    exact = [fisher_exact(*t) for t in tables]
    monkeypatch.setattr(stats, "FISHER_EXACT_LIMIT", 0)
    assert [fisher_exact(*t) for t in tables] == pytest.approx(exact, rel=1e-9)
    monkeypatch.undo()
    # Above the limit: 200 000 runs in well under a second, R's and scipy's value.
    assert fisher_exact(50_000, 50_000, 49_000, 51_000) == pytest.approx(7.8983e-06, rel=1e-4)


def test_fisher_exact_refuses_negative_counts():
    with pytest.raises(ValueError, match="counts >= 0"):
        fisher_exact(1, -1, 2, 3)


def test_holm_adjusts_step_down_and_keeps_the_order():
    assert holm([0.01, 0.04, 0.03, 0.005]) == pytest.approx([0.03, 0.06, 0.06, 0.02])
    assert holm([0.5, 0.9]) == [1.0, 1.0]  # capped at 1
    assert holm([0.02]) == [0.02]  # one test: nothing to adjust
    assert holm([]) == []


def test_sign_test_matches_the_binomial():
    assert sign_test(37, 0) == pytest.approx(2 / 2**37)
    assert sign_test(5, 5) == 1.0
    assert sign_test(0, 0) == 1.0
    assert sign_test(26, 11) == pytest.approx(0.0200738519, rel=1e-8)
    assert sign_test(11, 26) == sign_test(26, 11)


def test_wilson_is_scipys_wilson_interval():
    """The hand-written interval is scipy's ``binomtest(k, n).proportion_ci("wilson")`` to
    the last bits (kept hand-written: summary.json keeps its bytes)."""
    for n in (1, 2, 3, 7, 10, 20, 50, 137):
        for k in range(n + 1):
            ci = scipy.stats.binomtest(k, n).proportion_ci(0.95, "wilson")
            assert wilson(k, n) == pytest.approx((ci.low, ci.high), abs=1e-15), (k, n)


def _pairs(b: int, c: int, a: int = 0, d: int = 0) -> tuple[list[bool], list[bool]]:
    """Paired success records with a both, b x only, c y only, d neither."""
    x = [True] * a + [True] * b + [False] * c + [False] * d
    y = [True] * a + [False] * b + [True] * c + [False] * d
    return x, y


def test_mcnemar_matches_the_textbook_example_and_scipy():
    # Armitage and Berry's two culture media on 50 specimens: 20 both, 12 A only, 2 B only,
    # 16 neither; the exact (binomial) McNemar test gives P = 0.0129 (212 / 2^14).
    got = mcnemar(*_pairs(12, 2, a=20, d=16))
    assert got.pvalue == pytest.approx(212 / 2**14, rel=1e-12) and got.n == 50
    assert got.test == "McNemar exact" and got.note == "discordant 12 vs 2"
    for b, c in [(0, 5), (3, 4), (9, 1), (17, 30)]:
        theirs = scipy.stats.binomtest(b, b + c).pvalue
        assert mcnemar(*_pairs(b, c, a=3, d=2)).pvalue == pytest.approx(theirs, rel=1e-12)


def test_mcnemar_without_discordant_pairs_is_p_one():
    got = mcnemar(*_pairs(0, 0, a=20))  # 20/20 against 20/20: no evidence either way
    assert (got.pvalue, got.note, got.n) == (1.0, "no discordant pairs", 20)
    # a seed missing on either side is left out of the pairs
    assert mcnemar([True, None, False], [False, True, None]).n == 1


def test_wilcoxon_matches_the_exact_textbook_value_and_scipy():
    # Hollander and Wolfe's paired depression scores (n = 9): the negative differences
    # have ranks 2 and 3, T- = 5; 10 of the 2^9 sign patterns give T- <= 5, so the exact
    # two-sided p = 2 * 10 / 512.
    x = [1.83, 0.50, 1.62, 2.48, 1.68, 1.88, 1.55, 3.06, 1.30]
    y = [0.878, 0.647, 0.598, 2.05, 1.06, 1.29, 1.06, 3.14, 1.29]
    got = wilcoxon(x, y)
    assert got.pvalue == pytest.approx(20 / 512, rel=1e-12)
    assert (got.test, got.n) == ("Wilcoxon signed-rank", 9)
    rng = np.random.default_rng(4)
    for n in (5, 20, 80):
        a, b = rng.normal(size=n), rng.normal(0.3, size=n)
        assert wilcoxon(a, b).pvalue == pytest.approx(scipy.stats.wilcoxon(a - b).pvalue)


def test_wilcoxon_all_ties_is_p_one_without_a_warning():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        got = wilcoxon([0.13] * 20, [0.13] * 20)
    assert (got.pvalue, got.note, got.n) == (1.0, "all differences zero", 20)
    assert wilcoxon([1.0, None], [None, 2.0]).pvalue == 1.0  # no complete pair
    with pytest.raises(ValueError, match="one value per seed"):
        wilcoxon([1.0, 2.0], [1.0])


def test_paired_bootstrap_keeps_the_pairing():
    """Each seed's own difficulty varies a lot, the difference little: the paired interval
    is narrow around the difference, the medians' intervals each wide."""
    rng = np.random.default_rng(2)
    difficulty = rng.normal(0.0, 5.0, size=40)
    x, y = difficulty + 1.0 + rng.normal(0, 0.1, 40), difficulty
    got = paired_bootstrap(list(x), list(y))
    assert got is not None and got == paired_bootstrap(list(x), list(y))  # seeded
    assert got.estimate == pytest.approx(float(np.median(x - y))) and got.n == 40
    assert got.ci[0] < got.estimate < got.ci[1] and got.ci[1] - got.ci[0] < 0.2
    wide = bootstrap_median(list(x))
    assert wide is not None and wide[1] - wide[0] > 1.0
    mean = paired_bootstrap(list(x), list(y), statistic="mean")
    assert mean is not None and mean.estimate == pytest.approx(float(np.mean(x - y)))


def test_paired_bootstrap_edge_cases():
    same = paired_bootstrap([2.0, 3.0, 5.0], [1.0, 2.0, 4.0])  # every difference 1: known
    assert same is not None and (same.estimate, same.ci) == (1.0, (1.0, 1.0))
    assert paired_bootstrap([None, 1.0], [1.0, float("nan")]) is None


def test_paired_rate_difference_is_newcombes_interval():
    # Agresti's presidential approval (n = 1600: 794 both, 150 first only, 86 second only,
    # 570 neither): difference 0.04, Wald interval [0.021, 0.059]; at this n the score
    # interval is the same to three decimals.
    got = paired_rate_difference(*_pairs(150, 86, a=794, d=570))
    assert got is not None and got.estimate == pytest.approx(0.04) and got.n == 1600
    assert got.ci == pytest.approx((0.021, 0.059), abs=1e-3)
    # Swapping the sides negates it.
    back = paired_rate_difference(*reversed(_pairs(150, 86, a=794, d=570)))
    assert back is not None and back.ci == pytest.approx((-got.ci[1], -got.ci[0]))
    # 20/20 against 20/20 is no difference, but not "exactly 0": the Wilson half-widths.
    tie = paired_rate_difference(*_pairs(0, 0, a=20))
    lo, _ = wilson(20, 20) or (0.0, 0.0)
    assert tie is not None and tie.estimate == 0.0
    assert tie.ci == pytest.approx((-(1 - lo), 1 - lo))
    assert paired_rate_difference([], []) is None


def test_probability_of_improvement_matches_hand_counts():
    # task 1: x = 1, 1, 0 against y = 1, 0, 0: of 9 pairs 4 wins and 4 ties: 6/9;
    # task 2: x never beats y; the mean over tasks is 1/3.
    got = probability_of_improvement([[1, 1, 0], [0, 0]], [[1, 0, 0], [1, 1]])
    assert got.estimate == pytest.approx(1 / 3) and got.n == 2
    assert got.ci[0] <= got.estimate <= got.ci[1]
    same = probability_of_improvement([[1, 0, 1]], [[1, 0, 1]])
    assert same.estimate == 0.5
    with pytest.raises(ValueError, match="one score list per task"):
        probability_of_improvement([[1.0]], [])


def test_performance_profile_counts_cells_at_or_above():
    assert performance_profile([0.0, 0.5, 1.0, 1.0], [0.0, 0.5, 0.75, 1.0]) == [1, 0.75, 0.5, 0.5]
    assert performance_profile([], [0.5]) == [0.0]


REFERENCE = json.loads((Path(__file__).parent / "data" / "rliable_reference.json").read_text())


@pytest.mark.parametrize("case", ["success", "scored"])
def test_probability_of_improvement_agrees_with_rliable(case):
    """rliable's values on the same data, stored with the script that computed them
    (tests/data/rliable_reference.py: rliable is too heavy to be a dependency, and does
    not import in a fresh environment today)."""
    ref = REFERENCE[case]
    x, y = np.array(ref["x"]), np.array(ref["y"])  # runs x tasks, as rliable takes them
    ours = probability_of_improvement(list(x.T), list(y.T))
    assert ours.estimate == pytest.approx(ref["poi"], rel=1e-12) and ours.n == x.shape[1]
    # Two bootstraps with their own generators: equal up to their Monte-Carlo error.
    assert ours.ci == pytest.approx(ref["poi_ci"], abs=0.01)


def test_performance_profile_and_its_band_agree_with_rliable():
    x = np.array(REFERENCE["success"]["x"])
    ref, taus = REFERENCE["profile"], REFERENCE["taus"]
    assert performance_profile(x.mean(axis=0), taus) == pytest.approx(ref["point"], abs=1e-12)
    lo, hi = profile_band(list(x.T), taus)
    step = 1 / x.shape[1]  # a profile moves in steps of one task: a bound may be one off
    assert lo == pytest.approx(ref["lo"], abs=step + 1e-9)
    assert hi == pytest.approx(ref["hi"], abs=step + 1e-9)
    assert all(a <= p <= b for a, p, b in zip(lo, ref["point"], hi, strict=True))


def test_profile_band_edge_cases():
    # A controller that never succeeds: its profile is 0 above tau = 0 with no width.
    lo, hi = profile_band([[0.0] * 5] * 3, [0.0, 0.5, 1.0])
    assert (lo, hi) == ([1.0, 0.0, 0.0], [1.0, 0.0, 0.0])
    assert profile_band([], [0.5]) == ([0.0], [0.0])
    # One run per cell: the cells' rates are fixed, so is the band.
    assert profile_band([[1.0], [0.0]], [0.5]) == ([0.5], [0.5])


def test_probability_of_improvement_edge_cases():
    never = [[0.0] * 20] * 4
    always = [[1.0] * 20] * 4
    assert probability_of_improvement(always, never).estimate == 1.0
    assert probability_of_improvement(never, never).ci == (0.5, 0.5)  # all ties
    one = probability_of_improvement([[1.0]], [[0.0]])  # one seed, one cell
    assert (one.estimate, one.ci, one.n) == (1.0, (1.0, 1.0), 1)


def test_seed_pooled_resamples_seeds_whole():
    """A seed's cells share its task: where seeds differ a lot and cells alike, the
    interval of seeds resampled whole is wider than one that treats every cell as its
    own sample would be, and it brackets the pooled mean."""
    rng = np.random.default_rng(5)
    seed_effect = rng.normal(0.0, 1.0, size=(20, 1))
    d = seed_effect + rng.normal(0.0, 0.05, size=(20, 30))  # 20 seeds x 30 cells
    got = seed_pooled(d)
    assert got is not None and got == seed_pooled(d) and got.n == 20
    assert got.estimate == pytest.approx(float(d.mean()))
    assert got.ci[0] < got.estimate < got.ci[1]
    naive = stats._bootstrap(d.ravel(), np.mean, 2000, stats.BOOTSTRAP_SEED)
    assert naive is not None and got.ci[1] - got.ci[0] > 3 * (naive[1] - naive[0])
    med = seed_pooled(d, "median")
    assert med is not None and med.estimate == pytest.approx(float(np.median(d)))


def test_seed_pooled_edge_cases():
    nan = float("nan")
    # Missing pairs are left out; a seed with none is no seed.
    got = seed_pooled(np.array([[1.0, nan], [nan, nan], [3.0, 1.0]]))
    assert got is not None and got.n == 2 and got.estimate == pytest.approx(5 / 3)
    assert seed_pooled(np.full((3, 2), nan)) is None
    assert seed_pooled(np.zeros((0, 4))) is None
    # All ties, and one seed: nothing to resample, a zero-width interval (the report says so).
    assert seed_pooled(np.zeros((5, 3))) == stats.Effect(0.0, (0.0, 0.0), 5)
    assert seed_pooled(np.array([[2.0, 4.0]])) == stats.Effect(3.0, (3.0, 3.0), 1)
