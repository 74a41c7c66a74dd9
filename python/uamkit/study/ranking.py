"""How a campaign ranks its controllers (SPEC §6b): by one declared primary metric,
never by an own-reference attitude metric.

The attitude metrics of Tables 3–4 (``attitude_rmse``, ``attitude_max`` and their axes)
measure each controller against its *own* attitude reference Φ_r, which every
controller computes from its own position loop (and disturbance compensation), so the
references differ between controllers and a smaller attitude error does not say that a
controller flies better. A campaign ranks by its primary metric (``[report] primary``:
the position error over the window, effort, chatter, saturation, …; lower is better)
and shows the attitude metrics beside it, with :data:`NOTE`.

>>> own_reference("attitude_rmse_phi"), own_reference("position_rmse")
(True, False)
>>> default_primary(["attitude_rmse_phi", "torque_variation"])
'torque_variation'
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from uamkit.runs.metrics import metric_columns, metric_unit, metric_values
from uamkit.study.stats import bootstrap_mean


class _Criterion(Protocol):
    @property
    def metric(self) -> str: ...


class Ranked(Protocol):
    """What the ranking reads of a campaign (:class:`uamkit.study.spec.Campaign`)."""

    @property
    def primary(self) -> str: ...
    @property
    def labels(self) -> list[str]: ...
    @property
    def success(self) -> Sequence[_Criterion]: ...
    @property
    def metrics(self) -> Sequence[str]: ...
    @property
    def bootstrap(self) -> int: ...
    @property
    def seed(self) -> int: ...


__all__ = [
    "FALLBACK",
    "NOTE",
    "OWN_REFERENCE",
    "WHY",
    "beside_metrics",
    "default_primary",
    "own_reference",
    "rank",
]

#: The metrics measured against each controller's own reference (with their axes).
OWN_REFERENCE = ("attitude_rmse", "attitude_max")
#: The footnote of every report table that shows an own-reference metric.
NOTE = (
    "attitude errors are measured against each controller's own reference Φ_r and do not "
    "rank controllers"
)
#: Why such a metric cannot be a primary metric (the end of the refusal's message).
WHY = (
    "a metric that is not an own-reference attitude metric: attitude errors are measured "
    "against each controller's own reference Φ_r, which differs between controllers, so "
    "they do not rank controllers"
)
#: The primary metric when no criterion or report metric can be one (m, over the window).
FALLBACK = "position_rmse"


def own_reference(name: str) -> bool:
    """Whether metric ``name`` (a vector metric or a column) is an own-reference
    attitude metric (:data:`OWN_REFERENCE`)."""
    return any(name == base or name in metric_columns(base) for base in OWN_REFERENCE)


def default_primary(candidates: Sequence[str]) -> str:
    """The primary metric of a campaign that declares none: the first of ``candidates``
    (its success metrics, then its report metrics) that is not an own-reference
    attitude metric, else :data:`FALLBACK`."""
    for name in candidates:
        if not own_reference(name):
            return name
    return FALLBACK


def beside_metrics(campaign: Ranked) -> list[str]:
    """The attitude metrics shown beside the ranking: ``attitude_rmse`` (the largest
    axis, the metric of Tables 3–4), then every other own-reference metric the campaign
    names (success criteria, report metrics), in campaign order."""
    out = ["attitude_rmse"]
    for name in [*(c.metric for c in campaign.success), *campaign.metrics]:
        if own_reference(name) and name not in out:
            out.append(name)
    return out


def _f(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _per_sample(
    cols: Mapping[str, NDArray[Any]], label: str, values: NDArray[np.float64]
) -> dict[int, float]:
    mask = cols["controller"] == label
    return dict(zip(cols["sample"][mask].tolist(), values[mask].tolist(), strict=True))


def rank(campaign: Ranked, cols: Mapping[str, NDArray[Any]]) -> dict[str, Any]:
    """The ranking of ``campaign``'s controllers by its primary metric over the rows
    ``cols``, as a JSON-able dict.

    The samples ranked on are those on which every controller's primary metric is finite
    (every controller finished; the same samples for all: a paired comparison). The
    controllers are ordered by the mean of the primary metric over them, lowest first
    (ties, and no samples at all, in campaign order); each after the first has the mean
    of its per-sample difference to the first with a seeded 95 % bootstrap interval
    (``report.bootstrap`` resamples, seed ``seed``). The attitude metrics of
    :func:`beside_metrics` have their means over the same samples (NaNs left out)."""
    primary = campaign.primary
    labels = campaign.labels
    values = metric_values(cols, primary)
    by_label = {label: _per_sample(cols, label, values) for label in labels}
    sets = [{s for s, v in by_label[label].items() if math.isfinite(v)} for label in labels]
    common = sorted(set.intersection(*sets)) if sets else []
    data = {
        label: np.array([by_label[label][s] for s in common], dtype=np.float64) for label in labels
    }
    means = {label: float(np.mean(d)) if d.size else math.nan for label, d in data.items()}
    # with common samples every mean is finite; without, campaign order
    order = sorted(range(len(labels)), key=lambda i: (means[labels[i]] if common else 0.0, i))
    beside = beside_metrics(campaign)
    beside_values = {m: metric_values(cols, m) for m in beside}
    first = labels[order[0]]
    rows = []
    for place, i in enumerate(order):
        label = labels[i]
        d = data[label]
        difference: dict[str, Any] | None = None
        if label != first and common:
            diff = d - data[first]
            mean, lo, hi = bootstrap_mean(diff, resamples=campaign.bootstrap, seed=campaign.seed)
            difference = {"mean": _f(mean), "ci": [_f(lo), _f(hi)]}
        shown: dict[str, float | None] = {}
        for m in beside:
            per = _per_sample(cols, label, beside_values[m])
            v = np.array([per[s] for s in common], dtype=np.float64)
            v = v[np.isfinite(v)]
            shown[m] = _f(float(np.mean(v))) if v.size else None
        rows.append(
            {
                "rank": place + 1,
                "controller": label,
                "mean": _f(means[label]),
                "median": _f(float(np.median(d))) if d.size else None,
                "difference": difference,
                "beside": shown,
            }
        )
    return {
        "metric": primary,
        "unit": metric_unit(primary),
        "samples": len(common),
        "rows": rows,
        "beside": beside,
        "note": NOTE,
    }
