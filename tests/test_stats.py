"""Intervals, Fisher's exact test, Holm and the sign test (haic_mj.stats); summary intervals."""

from __future__ import annotations

import numpy as np
import pytest

from haic_mj import stats
from haic_mj.stats import bootstrap_median, fisher_exact, holm, sign_test, wilson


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
