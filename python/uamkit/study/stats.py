"""The statistics of a campaign report, small and explicit.

- :func:`wilson`: the Wilson score interval of a success rate ``k/n`` (it stays inside
  ``[0, 1]`` and keeps close to its nominal coverage for small ``n`` and rates near 0
  or 1, where the normal-approximation interval fails);
- :func:`bootstrap_mean`: the mean of paired differences with a percentile bootstrap
  interval (resampling the samples with replacement, seeded);
- :func:`bootstrap_mean_difference`: the difference of two group means (e.g. a parameter
  on failing and on passing samples) with a percentile bootstrap interval, each group
  resampled on its own;
- :func:`spearman`: Spearman's rank correlation (Pearson's correlation of the ranks,
  ties given their average rank).

>>> p, lo, hi = wilson(8, 10)
>>> round(lo, 4), round(hi, 4)
(0.4902, 0.9433)
"""

from __future__ import annotations

import math
from statistics import NormalDist

import numpy as np
from numpy.typing import NDArray

__all__ = ["bootstrap_mean", "bootstrap_mean_difference", "ranks", "spearman", "wilson"]

FloatArray = NDArray[np.float64]
_BATCH = 256  # bootstrap resamples drawn at once (memory: _BATCH × n indices)


def wilson(k: int, n: int, level: float = 0.95) -> tuple[float, float, float]:
    """The success rate ``k/n`` and its Wilson score interval at ``level``:
    ``(p̂ + z²/2n ± z √(p̂(1-p̂)/n + z²/4n²)) / (1 + z²/n)``. NaNs for ``n = 0``."""
    if not 0 <= k <= n:
        raise ValueError(f"need 0 <= k <= n, got k={k}, n={n}")
    if n == 0:
        return (math.nan, math.nan, math.nan)
    z = NormalDist().inv_cdf(0.5 + level / 2.0)
    p = k / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2.0 * n)) / denom
    half = z * math.sqrt(p * (1.0 - p) / n + z * z / (4.0 * n * n)) / denom
    return (p, max(0.0, centre - half), min(1.0, centre + half))


def _boot_means(x: FloatArray, resamples: int, rng: np.random.Generator) -> FloatArray:
    out = np.empty(resamples)
    done = 0
    while done < resamples:
        b = min(_BATCH, resamples - done)
        idx = rng.integers(0, x.size, (b, x.size))
        out[done : done + b] = x[idx].mean(axis=1)
        done += b
    return out


def bootstrap_mean(
    x: FloatArray, *, resamples: int = 2000, seed: int = 0, level: float = 0.95
) -> tuple[float, float, float]:
    """The mean of ``x`` and its percentile bootstrap interval at ``level``
    (``resamples`` resamples, ``numpy.random.default_rng(seed)``). NaNs for an empty
    ``x``."""
    x = np.asarray(x, dtype=np.float64)
    if x.size == 0:
        return (math.nan, math.nan, math.nan)
    means = _boot_means(x, resamples, np.random.default_rng(seed))
    lo, hi = np.quantile(means, [0.5 - level / 2.0, 0.5 + level / 2.0])
    return (float(x.mean()), float(lo), float(hi))


def bootstrap_mean_difference(
    a: FloatArray, b: FloatArray, *, resamples: int = 2000, seed: int = 0, level: float = 0.95
) -> tuple[float, float, float]:
    """``mean(a) - mean(b)`` of two independent groups and its percentile bootstrap
    interval (each group resampled on its own). NaNs if a group is empty."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    if a.size == 0 or b.size == 0:
        return (math.nan, math.nan, math.nan)
    rng = np.random.default_rng(seed)
    diffs = _boot_means(a, resamples, rng) - _boot_means(b, resamples, rng)
    lo, hi = np.quantile(diffs, [0.5 - level / 2.0, 0.5 + level / 2.0])
    return (float(a.mean() - b.mean()), float(lo), float(hi))


def ranks(x: FloatArray) -> FloatArray:
    """Ranks 1 … n of ``x``; tied values get the average of their ranks."""
    x = np.asarray(x, dtype=np.float64)
    order = np.argsort(x, kind="mergesort")
    sorted_x = x[order]
    r = np.empty(x.size)
    i = 0
    while i < x.size:
        j = i
        while j + 1 < x.size and sorted_x[j + 1] == sorted_x[i]:
            j += 1
        r[order[i : j + 1]] = 0.5 * (i + j) + 1.0
        i = j + 1
    return r


def spearman(x: FloatArray, y: FloatArray) -> float:
    """Spearman's rank correlation of ``x`` and ``y`` (NaN if either is constant or
    fewer than 3 pairs)."""
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    if x.size < 3:
        return math.nan
    rx, ry = ranks(x), ranks(y)
    rx -= rx.mean()
    ry -= ry.mean()
    denom = math.sqrt(float(rx @ rx) * float(ry @ ry))
    return math.nan if denom == 0.0 else float(rx @ ry) / denom
