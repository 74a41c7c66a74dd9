"""Drawing samples (campaigns, sweeps, tuning sample sets): one parameter row per
sample, the same rows for every controller (a paired comparison).

The samples are first drawn in the unit hypercube ``[0, 1)^d`` (one dimension per varied
field), seeded with ``numpy.random.default_rng(seed)``:

- ``random``: plain Monte Carlo, independent uniform draws;
- ``lhs``: a Latin hypercube (``scipy.stats.qmc.LatinHypercube``): each dimension's
  ``n`` strata ``[k/n, (k+1)/n)`` hold exactly one sample;
- ``sobol``: a scrambled Sobol sequence (``scipy.stats.qmc.Sobol``); balanced (every
  dyadic stratum equally filled) when ``n`` is a power of two.

Each dimension is then mapped through its distribution's inverse CDF: ``uniform``
``low + u (high - low)``; ``log-uniform`` ``low (high/low)^u``; ``normal``
``mean + std Φ⁻¹(u)``; ``choice`` ``values[floor(u k)]`` of ``k`` values. The inverse
CDF keeps the stratification of LHS and Sobol in every distribution.

>>> d = [Distribution("payload.mass", "uniform", low=0.0, high=1.5)]
>>> rows = draw(d, 4, seed=1, method="lhs")
>>> sorted(int(m // 0.375) for m in rows["payload.mass"])
[0, 1, 2, 3]
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["Distribution", "draw", "unit_samples"]


@dataclass(frozen=True)
class Distribution:
    """How one scenario field is sampled. ``kind``: ``uniform`` on ``[low, high]``,
    ``normal`` (``mean``, ``std`` >= 0), ``log-uniform`` on ``[low, high]`` (0 < low),
    ``choice`` (equally likely ``values``: numbers, booleans or strings of one type)."""

    key: str
    kind: str
    low: float = 0.0
    high: float = 0.0
    mean: float = 0.0
    std: float = 0.0
    values: tuple[Any, ...] = ()

    def to_doc(self) -> dict[str, Any]:
        """The TOML/dict form."""
        if self.kind == "choice":
            return {"distribution": self.kind, "values": list(self.values)}
        if self.kind == "normal":
            return {"distribution": self.kind, "mean": self.mean, "std": self.std}
        return {"distribution": self.kind, "low": self.low, "high": self.high}


def unit_samples(n: int, d: int, *, seed: int, method: str) -> NDArray[np.float64]:
    """``n`` points in ``[0, 1)^d`` by ``method`` (``random``, ``lhs``, ``sobol``),
    seeded: the same arguments give the same points."""
    if n < 1 or d < 1:
        raise ValueError(f"need n >= 1 samples and d >= 1 dimensions, got n={n}, d={d}")
    rng = np.random.default_rng(seed)
    if method == "random":
        return rng.random((n, d))
    from scipy.stats import qmc

    if method == "lhs":
        out: NDArray[np.float64] = qmc.LatinHypercube(d, rng=rng).random(n)
        return out
    if method == "sobol":
        with warnings.catch_warnings():
            # scipy warns when n is not a power of two (the balance is then only
            # approximate); documented in docs/study.md.
            warnings.simplefilter("ignore", UserWarning)
            sobol: NDArray[np.float64] = qmc.Sobol(d, scramble=True, rng=rng).random(n)
        return sobol
    raise ValueError(f"unknown sampling method {method!r} (known: random, lhs, sobol)")


def _inverse_cdf(dist: Distribution, u: NDArray[np.float64]) -> NDArray[Any]:
    if dist.kind == "uniform":
        return dist.low + u * (dist.high - dist.low)
    if dist.kind == "log-uniform":
        lo, hi = math.log(dist.low), math.log(dist.high)
        return np.exp(lo + u * (hi - lo))
    if dist.kind == "normal":
        from scipy.special import ndtri

        # Φ⁻¹(0) = -inf: a draw of exactly 0 (possible for plain Monte Carlo) is moved to
        # the smallest positive double.
        z = np.asarray(
            ndtri(np.clip(u, np.finfo(np.float64).tiny, 1.0 - np.finfo(np.float64).epsneg)),
            dtype=np.float64,
        )
        return dist.mean + dist.std * z
    k = len(dist.values)
    idx = np.minimum((u * k).astype(np.int64), k - 1)
    values = list(dist.values)
    if all(isinstance(v, bool) for v in values):
        return np.array([values[i] for i in idx], dtype=bool)
    if all(isinstance(v, int) and not isinstance(v, bool) for v in values):
        return np.array([values[i] for i in idx], dtype=np.int64)
    if all(isinstance(v, int | float) and not isinstance(v, bool) for v in values):
        return np.array([float(values[i]) for i in idx], dtype=np.float64)
    return np.array([values[i] for i in idx], dtype=object)


def draw(
    vary: Sequence[Distribution], n: int, *, seed: int, method: str
) -> dict[str, NDArray[Any]]:
    """The ``n`` parameter rows of a campaign: ``{key: values}``, one array per varied
    field (float64, int64, bool or object for strings), in sample order."""
    u = unit_samples(n, len(vary), seed=seed, method=method)
    return {d.key: _inverse_cdf(d, u[:, j]) for j, d in enumerate(vary)}
