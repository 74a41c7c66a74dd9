"""The statistics of a campaign report, from ``scipy.stats``, seeded.

- :func:`wilson`: the Wilson score interval of a success rate ``k/n``
  (``scipy.stats.binomtest(k, n).proportion_ci(method="wilson")``; it stays inside
  ``[0, 1]`` and keeps close to its nominal coverage for small ``n`` and rates near 0
  or 1, where the normal-approximation interval fails);
- :func:`bootstrap_mean`: the mean of paired differences with a bias-corrected and
  accelerated (BCa) bootstrap interval (``scipy.stats.bootstrap``, resampling the
  samples with replacement, seeded); BCa corrects the percentile interval for the bias
  and skew of the bootstrap distribution, which skewed metrics (errors, times) have;
- :func:`bootstrap_mean_difference`: the difference of two group means (e.g. a parameter
  on failing and on passing samples) with a BCa bootstrap interval, each group resampled
  on its own;
- :func:`spearman`: Spearman's rank correlation (``scipy.stats.spearmanr``; ties given
  their average rank, :func:`ranks`).

What is ours: the edge cases a report meets (no trials, one distinct value, fewer than
three pairs) give a defined value instead of scipy's warning. Where the BCa interval is
undefined although the values differ (the observed mean outside every resample, which
two-valued data with few samples can give), the percentile interval of the same
resamples is returned.

>>> p, lo, hi = wilson(8, 10)
>>> round(lo, 4), round(hi, 4)
(0.4902, 0.9433)
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import stats as sps

__all__ = ["bootstrap_mean", "bootstrap_mean_difference", "ranks", "spearman", "wilson"]

FloatArray = NDArray[np.float64]
_BATCH = 256  # resamples (and jackknife samples) evaluated at once: memory _BATCH × n


def wilson(k: int, n: int, level: float = 0.95) -> tuple[float, float, float]:
    """The success rate ``k/n`` and its Wilson score interval at ``level``:
    ``(p̂ + z²/2n ± z √(p̂(1-p̂)/n + z²/4n²)) / (1 + z²/n)``, clamped to ``[0, 1]``.
    NaNs for ``n = 0``."""
    if not 0 <= k <= n:
        raise ValueError(f"need 0 <= k <= n, got k={k}, n={n}")
    if n == 0:
        return (math.nan, math.nan, math.nan)
    ci = sps.binomtest(k, n).proportion_ci(confidence_level=level, method="wilson")
    return (k / n, max(0.0, float(ci.low)), min(1.0, float(ci.high)))


def _mean(x: FloatArray, axis: int = -1) -> Any:
    return np.mean(x, axis=axis)


def _mean_difference(a: FloatArray, b: FloatArray, axis: int = -1) -> Any:
    return np.mean(a, axis=axis) - np.mean(b, axis=axis)


def _bca(
    samples: tuple[FloatArray, ...],
    statistic: Callable[..., Any],
    resamples: int,
    seed: int,
    level: float,
) -> tuple[float, float]:
    """The BCa interval of ``statistic`` over ``samples`` (each resampled on its own),
    or the percentile interval of the same resamples where BCa is undefined."""
    interval: tuple[float, float] = (math.nan, math.nan)
    for method in ("BCa", "percentile"):
        with warnings.catch_warnings():
            # Degenerate BCa intervals (NaN) are handled below.
            warnings.simplefilter("ignore", sps.DegenerateDataWarning)
            res = sps.bootstrap(
                samples,
                statistic,
                n_resamples=resamples,
                batch=_BATCH,
                vectorized=True,
                paired=False,
                confidence_level=level,
                method=method,
                rng=np.random.default_rng(seed),
            )
        interval = (float(res.confidence_interval.low), float(res.confidence_interval.high))
        if all(math.isfinite(v) for v in interval):
            break
    return interval


def bootstrap_mean(
    x: FloatArray, *, resamples: int = 2000, seed: int = 0, level: float = 0.95
) -> tuple[float, float, float]:
    """The mean of ``x`` and its BCa bootstrap interval at ``level`` (``resamples``
    resamples, ``numpy.random.default_rng(seed)``). NaNs for an empty ``x``; the mean
    three times if every value is the same."""
    x = np.asarray(x, dtype=np.float64)
    if x.size == 0:
        return (math.nan, math.nan, math.nan)
    mean = float(x.mean())
    if np.all(x == x[0]):
        return (mean, mean, mean)
    lo, hi = _bca((x,), _mean, resamples, seed, level)
    return (mean, lo, hi)


def bootstrap_mean_difference(
    a: FloatArray, b: FloatArray, *, resamples: int = 2000, seed: int = 0, level: float = 0.95
) -> tuple[float, float, float]:
    """``mean(a) - mean(b)`` of two independent groups and its BCa bootstrap interval
    (each group resampled on its own). NaNs if a group is empty. A group of one
    distinct value (one sample, say) does not vary under resampling: the interval is
    then the other group's, shifted (the difference three times if both are so)."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    if a.size == 0 or b.size == 0:
        return (math.nan, math.nan, math.nan)
    diff = float(a.mean() - b.mean())
    fixed_a, fixed_b = bool(np.all(a == a[0])), bool(np.all(b == b[0]))
    if fixed_b:
        _, lo, hi = bootstrap_mean(a, resamples=resamples, seed=seed, level=level)
        return (diff, lo - float(b[0]), hi - float(b[0]))
    if fixed_a:
        _, lo, hi = bootstrap_mean(b, resamples=resamples, seed=seed, level=level)
        return (diff, float(a[0]) - hi, float(a[0]) - lo)
    lo, hi = _bca((a, b), _mean_difference, resamples, seed, level)
    return (diff, lo, hi)


def ranks(x: FloatArray) -> FloatArray:
    """Ranks 1 … n of ``x``; tied values get the average of their ranks
    (``scipy.stats.rankdata``)."""
    out: FloatArray = sps.rankdata(np.asarray(x, dtype=np.float64)).astype(np.float64)
    return out


def spearman(x: FloatArray, y: FloatArray) -> float:
    """Spearman's rank correlation of ``x`` and ``y`` (``scipy.stats.spearmanr``; NaN if
    either is constant or fewer than 3 pairs)."""
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    if x.size < 3 or np.all(x == x[0]) or np.all(y == y[0]):
        return math.nan
    return float(sps.spearmanr(x, y).statistic)
