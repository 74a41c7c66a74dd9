"""The objective: a statistic of a per-sample score over a fixed set of samples.

A sample's score is its ``metric`` (a metric column or a vector metric's largest axis,
as in campaigns: ``position_rmse`` is the largest of ``position_rmse_x/y/z``, m) plus
the effort and saturation penalties; a sample whose run failed (diverged, controller
failure) or whose metric is NaN (a time that never settled) scores ``divergence``
instead. The objective is the ``statistic`` (``mean``, ``median``, ``p95``, ``max``) of
the scores; smaller is better.

- effort: ``effort × torque_rms`` (the largest axis, N·m) ``+ effort_thrust ×
  thrust_rms`` (N);
- saturation: ``saturation × max(0, torque_rms − torque_limit)`` (N·m): a soft limit on
  the RMS torque;
- chatter: ``chatter × torque_variation`` (the largest axis of the commanded torque's
  total variation per second over the window, N·m/s, SPEC §6b): a penalty on torque
  chatter, which the RMS torque does not see (a fast sign-switching torque can have a
  small RMS).

The ``[tune]`` table of a campaign file (or the ``objective=`` argument) sets any of
these fields; every value is checked (exact errors naming the field, the value and the
accepted range).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from uamkit.runs.metrics import known_metrics, metric_values
from uamkit.tune.errors import TuneError

__all__ = ["STATISTICS", "Objective", "Score", "parse_objective"]

STATISTICS = ("mean", "median", "p95", "max")


@dataclass(frozen=True)
class Objective:
    """What a trial minimises (see the module docs; units of ``metric``)."""

    metric: str = "position_rmse"
    statistic: str = "mean"
    divergence: float = 1.0
    effort: float = 0.0
    effort_thrust: float = 0.0
    saturation: float = 0.0
    torque_limit: float = 1.0
    chatter: float = 0.0

    def to_doc(self) -> dict[str, Any]:
        """The fields as a dict (what a tuning folder's identity records); ``chatter`` only
        when it is not 0, so that a study written before the term existed resumes."""
        doc = asdict(self)
        if not self.chatter:
            del doc["chatter"]
        return doc

    def scores(self, columns: Mapping[str, Any]) -> tuple[NDArray[np.float64], int]:
        """Per-row scores of a table of rows (campaign columns: ``error_type`` and the
        metric columns) and the number of failed rows."""
        metric = metric_values(columns, self.metric)
        failed = np.array([e is not None for e in columns["error_type"]], dtype=bool)
        failed |= ~np.isfinite(metric)
        torque = metric_values(columns, "torque_rms")
        thrust = np.asarray(columns["thrust_rms"], dtype=np.float64)
        score = metric.copy()
        if self.effort:
            score += self.effort * torque
        if self.effort_thrust:
            score += self.effort_thrust * thrust
        if self.saturation:
            score += self.saturation * np.maximum(0.0, torque - self.torque_limit)
        if self.chatter:
            score += self.chatter * metric_values(columns, "torque_variation")
        score[failed | ~np.isfinite(score)] = self.divergence
        return score, int(failed.sum())

    def describe(self) -> str:
        """The objective in words: ``mean of position_rmse + 1e-05 × torque_variation``
        (the statistic, the metric and every penalty with its weight)."""
        text = f"{self.statistic} of {self.metric}"
        for weight, name in (
            (self.effort, "torque_rms"),
            (self.effort_thrust, "thrust_rms"),
            (self.chatter, "torque_variation"),
        ):
            if weight:
                text += f" + {weight:g} × {name}"
        if self.saturation:
            text += f" + {self.saturation:g} × max(0, torque_rms − {self.torque_limit:g})"
        return text

    def statistic_of(self, scores: NDArray[np.float64]) -> float:
        """The objective's statistic of ``scores``."""
        if self.statistic == "mean":
            return float(np.mean(scores))
        if self.statistic == "median":
            return float(np.median(scores))
        if self.statistic == "p95":
            return float(np.percentile(scores, 95.0))
        return float(np.max(scores))

    def evaluate(self, columns: Mapping[str, Any]) -> Score:
        """The objective value of one trial's rows."""
        scores, failed = self.scores(columns)
        raw = metric_values(columns, self.metric)
        ok = raw[np.isfinite(raw)]
        return Score(
            value=self.statistic_of(scores),
            failed=failed,
            samples=len(scores),
            metric_mean=float(np.mean(ok)) if len(ok) else math.nan,
        )


@dataclass(frozen=True)
class Score:
    """One evaluation: the objective ``value``, how many of ``samples`` ``failed``, and the
    plain mean of the metric over the runs that finished (``metric_mean``)."""

    value: float
    failed: int
    samples: int
    metric_mean: float


_FIELDS = (
    "metric",
    "statistic",
    "divergence",
    "effort",
    "effort_thrust",
    "saturation",
    "chatter",
)


def _nonneg(name: str, value: Any) -> float:
    ok = isinstance(value, int | float) and not isinstance(value, bool)
    if not ok or not math.isfinite(value) or value < 0:
        raise TuneError(
            f"invalid value for `tune.{name}`: {value!r} (expected a finite number >= 0)"
        )
    return float(value)


def parse_objective(doc: Mapping[str, Any] | Objective | None) -> Objective:
    """An :class:`Objective` from a ``[tune]`` table (or one itself; ``None``: defaults)."""
    if doc is None:
        return Objective()
    if isinstance(doc, Objective):
        doc = doc.to_doc()
    known = (*_FIELDS, "torque_limit")
    for key in doc:
        if key not in known:
            raise TuneError(f"unknown field `tune.{key}` (known: {', '.join(known)})")
    metric = doc.get("metric", Objective.metric)
    if metric not in known_metrics():
        raise TuneError(
            f"invalid value for `tune.metric`: {metric!r} (expected a metric: "
            f"{', '.join(known_metrics())})"
        )
    statistic = doc.get("statistic", Objective.statistic)
    if statistic not in STATISTICS:
        raise TuneError(
            f"invalid value for `tune.statistic`: {statistic!r} "
            f"(expected one of {', '.join(STATISTICS)})"
        )
    numbers = {
        k: _nonneg(k, doc.get(k, getattr(Objective, k)))
        for k in ("divergence", "effort", "effort_thrust", "saturation", "torque_limit", "chatter")
    }
    return Objective(metric=str(metric), statistic=str(statistic), **numbers)
