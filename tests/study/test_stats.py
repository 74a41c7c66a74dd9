"""The campaign statistics (uamkit.study.stats) are scipy's, seeded, and have their
nominal coverage: over seeded repetitions from a known distribution, the Wilson and BCa
bootstrap intervals hold the true value about as often as their level says (within a
binomial band that a correct interval leaves with probability below 1e-6).

The campaign statistics, sampling and metric columns against independent computations:
scipy.stats.qmc with the same seed, scipy's seeded BCa bootstrap, Wilson and Spearman,
hand-derived inverse CDFs (found by mutation testing).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from scipy import stats as sps
from scipy.stats import qmc

from uamkit.runs import metrics, sampling
from uamkit.runs.sampling import Distribution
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


# --- Wilson ----------------------------------------------------------------------------
def test_wilson_limits_and_levels() -> None:
    for k, n in ((-1, 3), (4, 3)):
        with pytest.raises(ValueError) as e:
            wilson(k, n)
        assert str(e.value) == f"need 0 <= k <= n, got k={k}, n={n}"
    assert all(math.isnan(v) for v in wilson(0, 0))
    # the interval is clamped to [0, 1] where rounding would leave it
    assert wilson(0, 21)[1] == 0.0 and wilson(9, 9)[2] == 1.0
    assert wilson(3, 3) == (1.0, pytest.approx(0.4385, abs=1e-4), 1.0)
    for level in (0.9, 0.99):
        for k, n in ((0, 5), (2, 5), (5, 5), (13, 40)):
            p, lo, hi = wilson(k, n, level)
            ci = sps.binomtest(k, n).proportion_ci(confidence_level=level, method="wilson")
            assert p == k / n
            assert lo == pytest.approx(ci.low, abs=1e-12)
            assert hi == pytest.approx(ci.high, abs=1e-12)


# --- bootstrap: scipy's seeded BCa interval ---------------------------------------------


def _bca(data: tuple[np.ndarray, ...], statistic, resamples: int, seed: int, level: float):  # type: ignore[no-untyped-def]
    ci = sps.bootstrap(
        data,
        statistic,
        n_resamples=resamples,
        batch=stats._BATCH,  # the draws depend on the batch for two samples
        confidence_level=level,
        method="BCa",
        rng=np.random.default_rng(seed),
    ).confidence_interval
    return ci.low, ci.high


def test_bootstrap_mean_is_the_seeded_bca_bootstrap() -> None:
    x = np.random.default_rng(3).normal(1.0, 2.0, 37)
    for resamples, level in ((600, 0.95), (100, 0.9), (256, 0.95), (257, 0.8)):
        lo, hi = _bca((x,), np.mean, resamples, 11, level)
        got = bootstrap_mean(x, resamples=resamples, seed=11, level=level)
        assert got[0] == pytest.approx(x.mean(), abs=1e-15)
        assert got[1:] == pytest.approx((lo, hi), rel=1e-12)
    assert bootstrap_mean(x, seed=11) == bootstrap_mean(x, resamples=2000, seed=11, level=0.95)
    assert bootstrap_mean(x) == bootstrap_mean(x, seed=0)
    assert all(math.isnan(v) for v in bootstrap_mean(np.array([])))
    assert bootstrap_mean(np.array([2.5]), resamples=10) == (2.5, 2.5, 2.5)


def test_bootstrap_mean_difference_resamples_each_group() -> None:
    rng0 = np.random.default_rng(5)
    a, b = rng0.normal(1.0, 1.0, 23), rng0.normal(0.0, 1.0, 9)

    def diff(u: np.ndarray, v: np.ndarray, axis: int = -1) -> np.ndarray:
        return np.asarray(u.mean(axis=axis) - v.mean(axis=axis))

    for resamples, level in ((700, 0.95), (300, 0.9)):
        lo, hi = _bca((a, b), diff, resamples, 2, level)
        got = bootstrap_mean_difference(a, b, resamples=resamples, seed=2, level=level)
        assert got[0] == pytest.approx(a.mean() - b.mean(), abs=1e-15)
        assert got[1:] == pytest.approx((lo, hi), rel=1e-12)
    assert bootstrap_mean_difference(a, b) == bootstrap_mean_difference(
        a, b, resamples=2000, seed=0, level=0.95
    )
    for x, y in ((a, np.array([])), (np.array([]), b)):
        assert all(math.isnan(v) for v in bootstrap_mean_difference(x, y))


# --- ranks and Spearman -----------------------------------------------------------------


def test_ranks_average_ties() -> None:
    assert ranks(np.array([3.0, 1.0, 2.0])).tolist() == [3.0, 1.0, 2.0]
    assert ranks(np.array([2.0, 1.0, 2.0, 2.0, 0.5])).tolist() == [4.0, 2.0, 4.0, 4.0, 1.0]
    assert ranks(np.array([1.0, 1.0])).tolist() == [1.5, 1.5]
    assert ranks(np.array([5.0, 5.0, 1.0])).tolist() == [2.5, 2.5, 1.0]
    x = np.random.default_rng(0).integers(0, 4, 40).astype(float)
    assert ranks(x).tolist() == sps.rankdata(x).tolist()


def test_spearman_sizes_and_constants() -> None:
    x, y = np.array([1.0, 2.0, 3.0]), np.array([1.0, 3.0, 2.0])
    assert spearman(x, y) == pytest.approx(sps.spearmanr(x, y).statistic, abs=1e-15) == 0.5
    assert math.isnan(spearman(x[:2], y[:2]))
    assert math.isnan(spearman(x, np.ones(3))) and math.isnan(spearman(np.ones(3), y))
    assert spearman(x, -x) == pytest.approx(-1.0, abs=1e-15)
    assert spearman([1, 2, 3, 4], [1, 2, 2, 5]) == pytest.approx(  # type: ignore[arg-type]
        sps.spearmanr([1, 2, 3, 4], [1, 2, 2, 5]).statistic, abs=1e-15
    )


# --- sampling ---------------------------------------------------------------------------


def test_unit_samples_are_scipys_designs_with_the_seed() -> None:
    rng = np.random.default_rng
    assert np.array_equal(
        sampling.unit_samples(6, 3, seed=8, method="random"), rng(8).random((6, 3))
    )
    assert np.array_equal(
        sampling.unit_samples(6, 3, seed=8, method="lhs"),
        qmc.LatinHypercube(3, rng=rng(8)).random(6),
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref = qmc.Sobol(3, scramble=True, rng=rng(8)).random(6)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the power-of-two warning is silenced inside
        got = sampling.unit_samples(6, 3, seed=8, method="sobol")
    assert np.array_equal(got, ref)
    assert sampling.unit_samples(1, 1, seed=0, method="lhs").shape == (1, 1)


@pytest.mark.parametrize("n, d", [(0, 2), (2, 0), (-1, -1)])
def test_unit_samples_refuse_empty_designs(n: int, d: int) -> None:
    with pytest.raises(ValueError) as e:
        sampling.unit_samples(n, d, seed=0, method="lhs")
    assert str(e.value) == f"need n >= 1 samples and d >= 1 dimensions, got n={n}, d={d}"


def test_unknown_sampling_method() -> None:
    with pytest.raises(ValueError) as e:
        sampling.unit_samples(2, 2, seed=0, method="halton")
    assert str(e.value) == "unknown sampling method 'halton' (known: random, lhs, sobol)"


def test_inverse_cdfs() -> None:
    u = np.array([0.0, 0.25, 0.5, 0.975, 1.0])
    uni = sampling._inverse_cdf(Distribution("k", "uniform", low=2.0, high=6.0), u)
    assert uni.tolist() == [2.0, 3.0, 4.0, 5.9, 6.0]
    log = sampling._inverse_cdf(Distribution("k", "log-uniform", low=0.01, high=100.0), u)
    assert log == pytest.approx([0.01, 0.1, 1.0, 10**1.9, 100.0], rel=1e-12)
    normal = sampling._inverse_cdf(Distribution("k", "normal", mean=1.0, std=2.0), u)
    assert normal[2] == 1.0 and normal[3] == pytest.approx(1.0 + 2.0 * 1.959963984540054)
    assert normal[1] == pytest.approx(1.0 + 2.0 * sps.norm.ppf(0.25), abs=1e-12)
    # u = 0 and u = 1 are moved inside (0, 1): finite, far out
    assert normal[0] == pytest.approx(1.0 + 2.0 * sps.norm.ppf(np.finfo(float).tiny))
    assert normal[4] == pytest.approx(1.0 + 2.0 * sps.norm.ppf(1.0 - np.finfo(float).epsneg))
    assert np.isfinite(normal).all() and normal[0] < -70 and normal[4] > 16
    c = np.array([0.0, 0.33, 0.34, 0.66, 0.67, 0.999, 1.0])
    pick = sampling._inverse_cdf(Distribution("k", "choice", values=("a", "b", "c")), c)
    assert pick.tolist() == ["a", "a", "b", "b", "c", "c", "c"] and pick.dtype == object
    ints = sampling._inverse_cdf(Distribution("k", "choice", values=(1, 2)), c)
    assert ints.tolist() == [1, 1, 1, 2, 2, 2, 2] and ints.dtype == np.int64
    mixed = sampling._inverse_cdf(Distribution("k", "choice", values=(1, 2.5)), c)
    assert mixed.tolist() == [1.0, 1.0, 1.0, 2.5, 2.5, 2.5, 2.5] and mixed.dtype == np.float64
    assert type(mixed.tolist()[0]) is float
    flags = sampling._inverse_cdf(Distribution("k", "choice", values=(False, True)), c)
    assert flags.tolist() == [False, False, False, True, True, True, True]
    assert flags.dtype == bool


def test_draw_maps_each_dimension_through_its_distribution() -> None:
    dists = [
        Distribution("a", "uniform", low=-1.0, high=1.0),
        Distribution("b", "log-uniform", low=1.0, high=10.0),
        Distribution("c", "choice", values=("x", "y")),
    ]
    rows = sampling.draw(dists, 8, seed=2, method="sobol")
    u = sampling.unit_samples(8, 3, seed=2, method="sobol")
    assert list(rows) == ["a", "b", "c"]
    assert rows["a"].tolist() == (-1.0 + 2.0 * u[:, 0]).tolist()
    assert rows["b"] == pytest.approx(10.0 ** u[:, 1], rel=1e-12)
    assert rows["c"].tolist() == [("x", "y")[int(v * 2)] for v in u[:, 2]]


# --- metric columns ---------------------------------------------------------------------


def test_metric_columns_and_units() -> None:
    axes = {"x": "xyz", "euler": ("phi", "theta", "psi"), "torque": "xyz", "f_hat": "xyz"}
    expected: list[str] = []
    for name in metrics.VECTOR_METRICS:
        cols = [f"{name}_{a}" for a in axes[metrics.METRIC_AXES[name]]]
        assert metrics.metric_columns(name) == cols
        expected += cols
    expected += [
        "position_settling",
        "thrust_rms",
        "estimate_settling",
        "saturation_fraction",
        "saturation_longest",
        "joint_rmse",
        "joint_torque_peak",
        "joint_saturation_fraction",
    ]
    assert metrics.all_columns() == expected
    assert metrics.known_metrics() == [*metrics.VECTOR_METRICS, *expected]
    assert metrics.metric_columns("thrust_rms") == ["thrust_rms"]
    units = {
        "position_rmse_z": "m",
        "position_max": "m",
        "attitude_rmse_theta": "rad",
        "attitude_max_psi": "rad",
        "position_settling": "s",
        "thrust_rms": "N",
        "torque_rms_y": "N·m",
        "estimate_rmse": "N·m",
        "estimate_settling": "s",
        "torque_variation_x": "N·m/s",
        "torque_diff_rms": "N·m",
        "saturation_fraction": "-",
        "saturation_longest": "s",
        "speed": "",
        "position_rmse_w": "",
    }
    for name, unit in units.items():
        assert metrics.metric_unit(name) == unit, name


def test_summary_rows_and_metric_values() -> None:
    nan = metrics.summary_row(None)
    assert list(nan) == metrics.all_columns() and all(math.isnan(v) for v in nan.values())
    summary = {name: [1.0, 2.0, 3.0] for name in metrics.VECTOR_METRICS}
    summary["attitude_max"] = [0.5, None, 2]
    summary.update({"position_settling": None, "thrust_rms": 7, "estimate_settling": 1.5})
    row = metrics.summary_row(summary)
    assert row["position_rmse_x"] == 1.0 and row["position_rmse_z"] == 3.0
    assert math.isnan(row["attitude_max_theta"]) and row["attitude_max_psi"] == 2.0
    assert type(row["attitude_max_psi"]) is float and type(row["thrust_rms"]) is float
    assert math.isnan(row["position_settling"]) and row["thrust_rms"] == 7.0
    assert row["estimate_settling"] == 1.5
    cols = {
        "position_max_x": np.array([0.1, 0.5, np.nan]),
        "position_max_y": np.array([0.3, 0.2, 0.1]),
        "position_max_z": np.array([0.2, 0.4, 0.1]),
        "thrust_rms": [1, 2, 3],
    }
    v = metrics.metric_values(cols, "position_max")  # type: ignore[arg-type]
    assert v[:2].tolist() == [0.3, 0.5] and math.isnan(v[2])
    t = metrics.metric_values(cols, "thrust_rms")  # type: ignore[arg-type]
    assert t.tolist() == [1.0, 2.0, 3.0] and t.dtype == np.float64
    with pytest.raises(ValueError) as e:
        metrics.metric_values(cols, "speed")  # type: ignore[arg-type]
    assert str(e.value) == f"unknown metric 'speed' (known: {', '.join(metrics.known_metrics())})"
