"""Aggregation: IQM against its definition and SciPy, the bootstrap interval's coverage."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats as sps

from transboat_bench import stats


@pytest.mark.parametrize("n", [4, 5, 7, 8, 20, 101])
def test_iqm_equals_scipy_trim_mean(rng, n):
    x = rng.standard_normal(n) * 3 + 1
    assert stats.iqm(x) == pytest.approx(sps.trim_mean(x, 0.25), rel=1e-12)


def test_iqm_of_known_data_cuts_a_quarter_at_each_end():
    assert stats.iqm([1, 2, 3, 4, 5, 6, 7, 100]) == pytest.approx(4.5)  # (3 + 4 + 5 + 6) / 4
    assert stats.iqm([100.0, 1.0, 2.0]) == pytest.approx(103 / 3)  # fewer than 4: the mean
    assert stats.iqm([1.0, None, math.nan, 3.0]) == pytest.approx(2.0)  # missing left out
    assert math.isnan(stats.iqm([]))


def test_bootstrap_interval_is_seeded_and_brackets_the_mean(rng):
    x = rng.exponential(2.0, 40)
    a, b = stats.bootstrap_ci(x, seed=7), stats.bootstrap_ci(x, seed=7)
    assert a == b
    assert a != stats.bootstrap_ci(x, seed=8)
    assert a[0] < x.mean() < a[1]


def test_bootstrap_interval_degenerate_cases():
    assert stats.bootstrap_ci([2.5], seed=0) == (2.5, 2.5)
    assert stats.bootstrap_ci([1.0, 1.0, 1.0], seed=0) == (1.0, 1.0)
    assert all(math.isnan(v) for v in stats.bootstrap_ci([], seed=0))


def test_bootstrap_95_interval_covers_the_true_mean_about_95_percent():
    # percentile bootstrap of the mean of 40 normal draws: nominal 95 %, a little less in
    # practice (about 93-94 %); 400 independent data sets give a standard error of ~1.2 %
    trials, n = 400, 40
    gen = np.random.default_rng(123)
    covered = 0
    for k in range(trials):
        x = gen.normal(5.0, 2.0, n)
        lo, hi = stats.bootstrap_ci(x, seed=k, n_boot=1000)
        covered += lo <= 5.0 <= hi
    assert 0.89 <= covered / trials <= 0.985


def test_bootstrap_width_matches_the_standard_error(rng):
    x = rng.normal(0.0, 1.0, 200)
    lo, hi = stats.bootstrap_ci(x, seed=1, n_boot=4000)
    se = x.std(ddof=1) / math.sqrt(x.size)
    assert (hi - lo) == pytest.approx(2 * 1.96 * se, rel=0.1)


def test_aggregate_drops_missing_values_and_counts_the_rest():
    agg = stats.aggregate([1.0, None, 3.0, math.nan], seed=0)
    assert agg["mean"] == 2.0 and agg["n"] == 2 and agg["iqm"] == 2.0
    assert agg["ci95"][0] <= 2.0 <= agg["ci95"][1]
    assert stats.aggregate([None], seed=0) == {
        "mean": None, "iqm": None, "ci95": [None, None], "n": 0
    }  # fmt: skip
