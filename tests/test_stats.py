"""Intervals on rates and medians (haic_mj.stats) and their place in summary.json."""

from __future__ import annotations

import numpy as np
import pytest

from haic_mj.stats import bootstrap_median, wilson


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
