"""The campaign statistics (uamkit.study.stats) are scipy's, seeded, and have their
nominal coverage: over seeded repetitions from a known distribution, the Wilson and BCa
bootstrap intervals hold the true value about as often as their level says (within a
binomial band that a correct interval leaves with probability below 1e-6)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats as sps

from uamkit.study import stats
from uamkit.study.stats import bootstrap_mean, bootstrap_mean_difference, ranks, spearman, wilson

#: Repetitions of each coverage experiment.
REPS = 400


def coverage_band(level: float, reps: int = REPS) -> tuple[int, int]:
    """The counts of covering repetitions a correct `level` interval gives with
    probability above 1 - 1e-6 (two-sided), allowing 3 points below nominal for the
    approximations themselves (Wilson and BCa are not exact for finite n)."""
    lo = int(sps.binom.ppf(5e-7, reps, level - 0.03))
    hi = int(sps.binom.isf(5e-7, reps, level))
    return lo, hi


def test_wilson_is_scipys_interval() -> None:
    for level in (0.8, 0.95):
        for k, n in ((0, 7), (1, 7), (6, 7), (7, 7), (31, 100)):
            ci = sps.binomtest(k, n).proportion_ci(confidence_level=level, method="wilson")
            assert wilson(k, n, level) == (k / n, ci.low, ci.high)


@pytest.mark.parametrize("level", [0.8, 0.95])
def test_wilson_covers_the_true_rate_at_its_level(level: float) -> None:
    rng = np.random.default_rng(2024)
    lo_band, hi_band = coverage_band(level)
    for p, n in ((0.5, 20), (0.9, 40), (0.3, 100)):
        covered = 0
        for k in rng.binomial(n, p, REPS):
            _, lo, hi = wilson(int(k), n, level)
            covered += lo <= p <= hi
        assert lo_band <= covered <= hi_band, (p, n, covered)


def test_bootstrap_mean_is_scipys_seeded_bca_interval() -> None:
    x = np.random.default_rng(3).lognormal(0.0, 1.0, 41)
    got = bootstrap_mean(x, resamples=999, seed=5, level=0.9)
    ref = sps.bootstrap(
        (x,),
        np.mean,
        n_resamples=999,
        batch=stats._BATCH,
        confidence_level=0.9,
        method="BCa",
        rng=np.random.default_rng(5),
    ).confidence_interval
    assert got[0] == pytest.approx(x.mean(), abs=1e-15)
    assert got[1:] == pytest.approx((ref.low, ref.high), rel=1e-12)
    # Seeded: the same seed, the same interval; another seed, another interval.
    assert bootstrap_mean(x, resamples=999, seed=5, level=0.9) == got
    assert bootstrap_mean(x, resamples=999, seed=6, level=0.9) != got
    # BCa, not the percentile interval: for this skewed sample they differ.
    pct = sps.bootstrap(
        (x,),
        np.mean,
        n_resamples=999,
        confidence_level=0.9,
        method="percentile",
        rng=np.random.default_rng(5),
    ).confidence_interval
    assert got[1:] != pytest.approx((pct.low, pct.high), rel=1e-6)


@pytest.mark.parametrize("level", [0.8, 0.95])
def test_bootstrap_mean_covers_the_true_mean_at_its_level(level: float) -> None:
    # A skewed distribution (exponential, mean 2), 30 samples a repetition.
    rng = np.random.default_rng(7)
    lo_band, hi_band = coverage_band(level)
    covered = 0
    for rep in range(REPS):
        x = rng.exponential(2.0, 30)
        _, lo, hi = bootstrap_mean(x, resamples=400, seed=rep, level=level)
        covered += lo <= 2.0 <= hi
    assert lo_band <= covered <= hi_band, covered


def test_bootstrap_mean_difference_covers_the_true_difference() -> None:
    # Two independent groups of different sizes: true difference 1.0 - 0.5 = 0.5.
    rng = np.random.default_rng(11)
    lo_band, hi_band = coverage_band(0.9)
    covered = 0
    for rep in range(REPS):
        a, b = rng.normal(1.0, 1.0, 25), rng.exponential(0.5, 15)
        _, lo, hi = bootstrap_mean_difference(a, b, resamples=400, seed=rep, level=0.9)
        covered += lo <= 0.5 <= hi
    assert lo_band <= covered <= hi_band, covered


def test_bootstrap_edge_cases() -> None:
    assert all(math.isnan(v) for v in bootstrap_mean(np.array([])))
    # One distinct value: no spread to resample.
    assert bootstrap_mean(np.array([2.5])) == (2.5, 2.5, 2.5)
    assert bootstrap_mean(np.full(6, -1.0)) == (-1.0, -1.0, -1.0)
    # Two-valued paired differences (success 0/1): always a finite interval around the mean.
    for pairs in ([0.0, -1.0, 0.0, 0.0, -1.0], [0.0] * 9 + [-1.0], [1.0, 0.0]):
        m, lo, hi = bootstrap_mean(np.array(pairs), resamples=200, seed=7)
        assert math.isfinite(lo) and math.isfinite(hi) and lo <= m <= hi and lo < hi, pairs
    a = np.random.default_rng(1).normal(0.0, 1.0, 12)
    for x, y in ((a, np.array([])), (np.array([]), a)):
        assert all(math.isnan(v) for v in bootstrap_mean_difference(x, y))
    # A group of one value shifts the other group's interval.
    _, lo, hi = bootstrap_mean(a, resamples=300, seed=4)
    d, dlo, dhi = bootstrap_mean_difference(a, np.array([1.0]), resamples=300, seed=4)
    assert (d, dlo, dhi) == (pytest.approx(a.mean() - 1.0), lo - 1.0, hi - 1.0)
    d, dlo, dhi = bootstrap_mean_difference(np.array([1.0, 1.0]), a, resamples=300, seed=4)
    assert (d, dlo, dhi) == (pytest.approx(1.0 - a.mean()), 1.0 - hi, 1.0 - lo)
    assert bootstrap_mean_difference(np.array([1.0]), np.array([3.0, 3.0])) == (-2.0, -2.0, -2.0)


def test_spearman_and_ranks_are_scipys() -> None:
    rng = np.random.default_rng(0)
    x = rng.integers(0, 5, 30).astype(float)
    y = x + rng.normal(0.0, 2.0, 30)
    assert spearman(x, y) == sps.spearmanr(x, y).statistic
    assert ranks(x).tolist() == sps.rankdata(x).tolist()
    assert ranks(x).dtype == np.float64
    # Fewer than three pairs, or a constant side: undefined, NaN (and no warning).
    with np.errstate(all="raise"):
        assert math.isnan(spearman(x[:2], y[:2]))
        assert math.isnan(spearman(np.ones(5), y[:5]))
        assert math.isnan(spearman(y[:5], np.ones(5)))
