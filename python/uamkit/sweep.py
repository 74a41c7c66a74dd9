"""Monte Carlo parameter sweeps (SPEC §8): sample scenario fields, run the samples in
parallel in Rust (``run_batch``, GIL released), collect every run's metrics.

>>> import uamkit
>>> from uamkit.sweep import sweep
>>> s = sweep("hover", {"payload.mass": (0.0, 0.5)}, samples=4, seed=1, duration=1.0)
>>> len(s), s.params["payload.mass"].shape
(4, (4,))

A varied field is a dotted scenario key holding a number, a boolean or a string (the
same keys as ``--set``; array elements by index, e.g. ``disturbance.torque.value[0]``).
A range ``(low, high)`` samples uniformly in ``[low, high]``; a list samples its values
uniformly. A sample whose run diverges or whose controller fails
is recorded with its error (metrics NaN), not raised: finding where a controller breaks
is what a robustness sweep is for. Invalid sampled values (a negative mass, say) are
reported before anything runs, naming the field.

A sweep is the one-controller, in-memory front of the campaigns of :mod:`uamkit.study`
(``uamkit study run``: several controllers on the same samples, Latin hypercube and
Sobol sampling, a resumable Parquet dataset, Dask, a report): the samples are drawn by
the same code (:func:`uamkit.runs.sampling.draw`, plain Monte Carlo), the metric
columns are named by the same rule (:mod:`uamkit.runs.metrics`), a sample's values
become overrides by the same function (:func:`uamkit.runs.overrides.sample_items`) and
the runs go through the same batch (:func:`uamkit.runs.batch.summaries`).
"""

from __future__ import annotations

import csv
import io
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

import uamkit
from uamkit import limits
from uamkit.output import write_atomic
from uamkit.progress import progress_bar
from uamkit.runs.batch import chunk_size, summaries
from uamkit.runs.metrics import SCALAR_METRICS, VECTOR_METRICS, metric_columns
from uamkit.runs.overrides import sample_items, with_overrides
from uamkit.runs.sampling import Distribution, draw

__all__ = [
    "SCALAR_METRICS",
    "VECTOR_METRICS",
    "SweepResult",
    "metric_columns",
    "parse_vary",
    "sweep",
]

Spec = tuple[float, float] | Sequence[Any]


def parse_vary(text: str) -> tuple[str, Spec]:
    """``KEY=LOW:HIGH`` (a uniform range) or ``KEY=A,B,C`` (values) → ``(key, spec)``.

    Values in a list are TOML literals (numbers, ``true``/``false``) or bare words
    (strings). Raises ``ValueError`` naming the item.
    """
    key, sep, rest = text.partition("=")
    key, rest = key.strip(), rest.strip()
    if not sep or not key or not rest:
        raise ValueError(f"--vary {text!r}: expected KEY=LOW:HIGH or KEY=A,B,C")
    if ":" in rest:
        lo_text, _, hi_text = rest.partition(":")
        try:
            low, high = float(lo_text), float(hi_text)
        except ValueError:
            raise ValueError(f"--vary {key}: range bounds must be numbers, got {rest!r}") from None
        if not (math.isfinite(low) and math.isfinite(high) and low <= high):
            raise ValueError(f"--vary {key}: need finite LOW <= HIGH, got {rest!r}")
        return key, (low, high)
    values: list[Any] = [_literal(v.strip()) for v in rest.split(",") if v.strip()]
    if not values:
        raise ValueError(f"--vary {key}: no values in {rest!r}")
    return key, values


def _literal(text: str) -> Any:
    if text in ("true", "false"):
        return text == "true"
    try:
        return int(text)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        return text


@dataclass
class SweepResult:
    """Samples and metrics of a sweep, one entry per sample (in sample order).

    ``params[key]`` is the array of sampled values of each varied field; ``summaries[i]``
    is sample i's metrics dict (``None`` if it failed) and ``errors[i]`` its error
    message (``None`` if it ran).
    """

    scenario: uamkit.Scenario
    controller: str
    seed: int
    params: dict[str, NDArray[Any]]
    summaries: list[dict[str, Any] | None]
    errors: list[str | None] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.summaries)

    @property
    def failed(self) -> int:
        """Number of samples that diverged or whose controller failed."""
        return sum(e is not None for e in self.errors)

    def metric(self, name: str, axis: int | None = None) -> NDArray[np.float64]:
        """One metric over the samples (NaN for failed samples and unsettled times)."""
        if name not in VECTOR_METRICS + SCALAR_METRICS:
            known = ", ".join(VECTOR_METRICS + SCALAR_METRICS)
            raise ValueError(f"unknown metric {name!r} (known: {known})")
        if name in VECTOR_METRICS and axis not in (0, 1, 2):
            raise ValueError(f"metric {name!r} has three axes: give axis=0, 1 or 2")
        out = np.full(len(self), np.nan)
        for i, s in enumerate(self.summaries):
            # NaN for a failed sample, and for a metric its summary lacks (one written
            # before the metric existed), as in uamkit.runs.metrics.summary_row.
            v = None if s is None else s.get(name)
            if v is not None and axis is not None and name in VECTOR_METRICS:
                v = v[axis]
            out[i] = np.nan if v is None else float(v)
        return out

    def columns(self) -> dict[str, NDArray[Any]]:
        """Every per-sample column: the parameters, then each metric (and axis)."""
        cols: dict[str, NDArray[Any]] = {"sample": np.arange(len(self))}
        cols.update(self.params)
        cols["failed"] = np.array([e is not None for e in self.errors])
        for name in VECTOR_METRICS:
            for axis, column in enumerate(metric_columns(name)):
                cols[column] = self.metric(name, axis)
        for name in SCALAR_METRICS:
            cols[name] = self.metric(name)
        return cols

    def stats(self) -> dict[str, dict[str, float]]:
        """Mean, 95th percentile and maximum of every metric over the samples that ran."""
        out: dict[str, dict[str, float]] = {}
        for name, col in self.columns().items():
            if name in ("sample", "failed") or name in self.params:
                continue
            ok = col[np.isfinite(col)]
            out[name] = {
                "mean": float(ok.mean()) if ok.size else math.nan,
                "p95": float(np.percentile(ok, 95)) if ok.size else math.nan,
                "max": float(ok.max()) if ok.size else math.nan,
            }
        return out

    def to_csv(self, path: str | os.PathLike[str]) -> Path:
        """Writes one row per sample (parameters, failed flag, metrics, error)."""
        cols = self.columns()
        names = [*cols, "error"]
        buf = io.StringIO(newline="")
        w = csv.writer(buf)
        w.writerow(names)
        for i in range(len(self)):
            w.writerow([_cell(cols[n][i]) for n in cols] + [self.errors[i] or ""])
        return write_atomic(path, buf.getvalue())


def _cell(v: Any) -> Any:
    if isinstance(v, np.bool_ | bool):
        return "true" if v else "false"
    if isinstance(v, np.floating | float):
        return repr(float(v))
    return v.item() if isinstance(v, np.generic) else v


def _samples(vary: Mapping[str, Spec], n: int, seed: int) -> dict[str, Any]:
    """The sweep's samples by the campaigns' sampling (:func:`uamkit.runs.sampling.draw`,
    plain Monte Carlo): a range is a uniform distribution, a list a choice."""
    dists: list[Distribution] = []
    for key, spec in vary.items():
        is_range = (
            isinstance(spec, tuple)
            and len(spec) == 2
            and all(isinstance(v, int | float) and not isinstance(v, bool) for v in spec)
        )
        if is_range:
            low, high = float(spec[0]), float(spec[1])
            if not (math.isfinite(low) and math.isfinite(high) and low <= high):
                raise ValueError(f"vary[{key!r}]: need finite low <= high, got {spec!r}")
            dists.append(Distribution(key, "uniform", low=low, high=high))
        else:
            values = tuple(spec)
            if not values:
                raise ValueError(f"vary[{key!r}]: no values")
            dists.append(Distribution(key, "choice", values=values))
    return draw(dists, n, seed=seed, method="random")


def sweep(
    scenario: uamkit.ScenarioLike,
    vary: Mapping[str, Spec],
    samples: int = 100,
    *,
    seed: int = 0,
    controller: str | uamkit.NativeController | None = None,
    workers: int | None = None,
    progress: bool = False,
    **overrides: Any,
) -> SweepResult:
    """Samples ``vary`` ``samples`` times (seeded) and runs every sample in Rust.

    ``scenario`` and ``overrides`` as for :func:`uamkit.simulate`; ``controller`` a
    controller name or a native controller object with its gains; the overrides and the
    sampled fields apply to it (the one override rule of :func:`uamkit.simulate`). Same
    seed, same samples, same results.
    """
    if samples < 1:
        raise ValueError(f"samples must be >= 1, got {samples}")
    if not vary:
        raise ValueError("vary must name at least one field")
    limits.check("samples", samples, limits.SAMPLES)  # before anything is drawn
    if workers is not None:
        limits.check("workers", workers, limits.WORKERS)
    base = with_overrides(uamkit.load_scenario(scenario), overrides, controller)
    params = _samples(vary, samples, seed)
    scs = []
    for i in range(samples):
        # Every sampled field at once, by the one override rule (order never matters).
        items = sample_items(list(params), [col[i] for col in params.values()])
        try:
            sc = base.with_overrides(None, items)
        except uamkit.ScenarioError as exc:
            raise uamkit.ScenarioError(
                f"sample {i}: {exc}", field=exc.field, value=exc.value, expected=exc.expected
            ) from exc
        scs.append(sc)
    with progress_bar(samples, "sweep", "run", progress) as bar:
        rows = summaries(scs, workers, chunk=chunk_size(workers), tick=bar.update)
    # the batch numbers nothing; the error names the sample
    errors = [
        f"sample {i}: {r.error_type}: {r.error}" if r.failed else None for i, r in enumerate(rows)
    ]
    return SweepResult(base, base.controller, seed, params, [r.summary for r in rows], errors)
