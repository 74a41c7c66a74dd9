"""The metrics of a run as table columns (SPEC §6), the one naming used by campaigns,
sweeps and the CLI.

A run's :meth:`uamkit.Result.summary` has vector metrics (three axes) and scalar ones
(:data:`METRIC_DOCS` says what each is; SPEC §6 and, for the study metrics, §6b: the
window ``[metrics] from``, torque chatter and saturation, measured at the inner rate).
In a table every axis is its own float64 column, named by
:func:`uamkit.component_names`: ``position_rmse_x``, ``attitude_max_theta``, …; a
scalar metric is its own column (``thrust_rms``). A settling time that never settled
and every metric of a run that failed is NaN.

A *metric* in a campaign (success criteria, report) is a column name or a vector
metric's name, which stands for its largest axis (``position_max`` = the largest of
``position_max_x/y/z``, m).

>>> metric_columns("attitude_rmse")
['attitude_rmse_phi', 'attitude_rmse_theta', 'attitude_rmse_psi']
>>> import numpy as np
>>> cols = {"position_max_x": np.array([0.1]), "position_max_y": np.array([0.3]),
...         "position_max_z": np.array([0.2])}
>>> metric_values(cols, "position_max").tolist()
[0.3]
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from uamkit.log_columns import component_names

__all__ = [
    "METRIC_AXES",
    "METRIC_DOCS",
    "METRIC_UNITS",
    "SCALAR_METRICS",
    "VECTOR_METRICS",
    "all_columns",
    "known_metrics",
    "metric_columns",
    "metric_values",
    "metrics_markdown",
    "summary_row",
]

#: Summary metrics with three axes, and scalar ones (see ``Result.summary()``).
VECTOR_METRICS = (
    "position_rmse",
    "position_max",
    "attitude_rmse",
    "attitude_max",
    "torque_rms",
    "estimate_rmse",
    "torque_variation",
    "torque_diff_rms",
)
SCALAR_METRICS = (
    "position_settling",
    "thrust_rms",
    "estimate_settling",
    "saturation_fraction",
    "saturation_longest",
    "joint_rmse",
    "joint_torque_peak",
    "joint_saturation_fraction",
)
#: The log column whose axes a vector metric has (its components' names).
METRIC_AXES = {
    "position_rmse": "x",
    "position_max": "x",
    "attitude_rmse": "euler",
    "attitude_max": "euler",
    "torque_rms": "torque",
    "estimate_rmse": "f_hat",
    "torque_variation": "torque",
    "torque_diff_rms": "torque",
}
#: SI unit of each metric.
METRIC_UNITS = {
    "position_rmse": "m",
    "position_max": "m",
    "attitude_rmse": "rad",
    "attitude_max": "rad",
    "position_settling": "s",
    "thrust_rms": "N",
    "torque_rms": "N·m",
    "estimate_rmse": "N·m",
    "estimate_settling": "s",
    "torque_variation": "N·m/s",
    "torque_diff_rms": "N·m",
    "saturation_fraction": "-",
    "saturation_longest": "s",
    "joint_rmse": "rad",
    "joint_torque_peak": "N·m",
    "joint_saturation_fraction": "-",
}
#: What each metric is (docs/results.md's metric table). "Window": the rows (inner
#: steps) with ``t ≥ [metrics] from``, every row without the table.
METRIC_DOCS = {
    "position_rmse": "RMSE of the position error X - X_d per axis over the window (Table 2)",
    "position_max": "largest absolute position error per axis over the window",
    "attitude_rmse": (
        "RMSE of Φ - Φ_r per axis over the window, against the controller's own reference"
        " Φ_r (Tables 3-4; not comparable across controllers whose references differ)"
    ),
    "attitude_max": "largest absolute Φ - Φ_r per axis over the window",
    "torque_rms": "RMS of the applied torque per axis over the window (effort)",
    "estimate_rmse": (
        "RMSE of the moment estimate f̂ against the true external moment per axis over the window"
    ),
    "torque_variation": (
        "chatter: total variation of the commanded torque per second per axis,"
        " Σ|τ_{k+1} - τ_k| / T over the inner steps of the window"
    ),
    "torque_diff_rms": (
        "chatter: RMS of the first difference τ_{k+1} - τ_k of the commanded torque per"
        " axis over the inner steps of the window"
    ),
    "position_settling": (
        "settling time of |X - X_d| into 0.05 m, from t = 0 (NaN: never settled)"
    ),
    "thrust_rms": "RMS of the applied thrust over the window (effort)",
    "estimate_settling": (
        "settling time of the roll moment estimate into 10 % of the mean |τ_ext,1|"
        " (at least 0.01 N·m), from t = 0 (Fig. 5; NaN: never settled)"
    ),
    "saturation_fraction": (
        "fraction of the inner steps of the window in which an actuator limit (rotor"
        " thrust) was active"
    ),
    "saturation_longest": "longest run of consecutive saturated inner steps in the window",
    "joint_rmse": (
        "torque-actuated arm (SPEC §11): RMS of θ - θ_r over every joint and row of the"
        " window (NaN with a prescribed arm)"
    ),
    "joint_torque_peak": (
        "torque-actuated arm: largest applied joint torque |τ_j| over the inner steps of"
        " the window (NaN with a prescribed arm)"
    ),
    "joint_saturation_fraction": (
        "torque-actuated arm: fraction of the inner steps of the window with a joint drive"
        " saturated, |τ_cmd| > τ_max (NaN with a prescribed arm)"
    ),
}


def metric_columns(name: str) -> list[str]:
    """The per-axis column names of a metric (:func:`uamkit.component_names`):
    ``position_rmse_x, position_rmse_y, position_rmse_z``; ``attitude_rmse_phi, …``; a
    scalar metric is its own name."""
    if name not in METRIC_AXES:
        return [name]
    column = METRIC_AXES[name]
    return [f"{name}_{c[len(column) + 1 :]}" for c in component_names(column)]


def all_columns() -> list[str]:
    """Every metric column of a result table, in order."""
    out: list[str] = []
    for name in VECTOR_METRICS:
        out.extend(metric_columns(name))
    out.extend(SCALAR_METRICS)
    return out


def known_metrics() -> list[str]:
    """Every name a campaign may use as a metric: vector metrics, then every column."""
    return [*VECTOR_METRICS, *all_columns()]


def metric_unit(name: str) -> str:
    """The SI unit of a metric or column name (``""`` if unknown)."""
    for base, unit in METRIC_UNITS.items():
        if name == base or name in metric_columns(base):
            return unit
    return ""


def summary_row(summary: Mapping[str, Any] | None) -> dict[str, float]:
    """One run's summary as metric columns (NaN for ``None``: a failed run or a time
    that never settled; NaN too for a metric the summary lacks, one written before the
    metric existed)."""
    got: Mapping[str, Any] = summary if summary is not None else {}
    row: dict[str, float] = {}
    for name in VECTOR_METRICS:
        values = got.get(name)
        if values is None:
            values = [None, None, None]
        for column, v in zip(metric_columns(name), values, strict=True):
            row[column] = math.nan if v is None else float(v)
    for name in SCALAR_METRICS:
        v = got.get(name)
        row[name] = math.nan if v is None else float(v)
    return row


def metric_values(columns: Mapping[str, NDArray[Any]], name: str) -> NDArray[np.float64]:
    """The values of metric ``name`` over the rows of ``columns``: the column itself, or
    for a vector metric the largest of its axes (NaN if any axis is NaN)."""
    if name in METRIC_AXES:
        stacked = np.vstack(
            [np.asarray(columns[c], dtype=np.float64) for c in metric_columns(name)]
        )
        out: NDArray[np.float64] = stacked.max(axis=0)  # NaN propagates
        return out
    if name not in columns:
        raise ValueError(f"unknown metric {name!r} (known: {', '.join(known_metrics())})")
    return np.asarray(columns[name], dtype=np.float64)


def metrics_markdown() -> str:
    """The metric table of ``docs/results.md``: every summary metric with its table
    columns, unit and meaning, in the order of :func:`all_columns`."""
    lines = ["| metric | columns | unit | meaning |", "|---|---|---|---|"]
    for name in (*VECTOR_METRICS, *SCALAR_METRICS):
        columns = ", ".join(f"`{c}`" for c in metric_columns(name))
        meaning = METRIC_DOCS[name].replace("|", "\\|")  # a bar inside a cell
        lines.append(f"| `{name}` | {columns} | {METRIC_UNITS[name]} | {meaning} |")
    return "\n".join(lines) + "\n"
