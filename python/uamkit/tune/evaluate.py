"""Running trials: gain sets on a sample set, through the campaign execution.

A batch of trials is one campaign whose controllers are the trials (labels
``trial-K``, the same controller type, each with its gains as ``controller.*``
overrides): it runs through :func:`uamkit.study.run_chunks`, so the local
backend (rayon) and Dask work as for ``uamkit study``, and a run that diverges is a row
with its error, not an exception. A Python controller class runs in this process, one
run after another (each run a fresh instance with the trial's keyword arguments, and
``scenario=`` the sample's scenario if its constructor takes one).
"""

from __future__ import annotations

import dataclasses
import inspect
import math
from collections.abc import Mapping, Sequence
from typing import Any

import uamkit
from uamkit.runs.metrics import all_columns, summary_row
from uamkit.runs.overrides import ARM_GAIN_PREFIX
from uamkit.study import ChunkTask, ControllerSpec, chunk_tasks, run_chunks, sample_scenario
from uamkit.tune.samples import SampleSet

__all__ = ["evaluate"]

Columns = dict[str, list[Any]]


def _items(gains: Mapping[str, Any]) -> tuple[tuple[str, Any], ...]:
    return tuple((k, bool(v) if isinstance(v, bool) else v) for k, v in gains.items())


def evaluate(
    samples: SampleSet,
    controller: str | type,
    gain_sets: Sequence[Mapping[str, Any]],
    *,
    client: Any = None,
    workers: int | None = None,
    chunk_size: int | None = None,
    tag: str = "tune",
) -> list[Columns]:
    """The rows (campaign columns, sample order) of each gain set on ``samples``.
    ``workers``: rayon threads per chunk; ``client``: a ``distributed.Client`` (Dask)."""
    if not isinstance(controller, str):
        return [_evaluate_python(samples, controller, g) for g in gain_sets]
    specs = tuple(
        ControllerSpec(f"trial-{i}", controller, _items(g)) for i, g in enumerate(gain_sets)
    )
    spec = dataclasses.replace(
        samples.campaign,
        controllers=specs,
        samples=samples.samples,
        chunk_size=chunk_size or samples.samples,
    )
    tasks = chunk_tasks(spec, samples.params, workers)
    parts: dict[int, Columns] = {}

    def done(task: ChunkTask, cols: Columns) -> None:
        parts[task.index] = cols

    run_chunks(tasks, done, client=client, tag=tag)
    out: list[Columns] = [{} for _ in specs]
    for index in sorted(parts):
        cols = parts[index]
        for i, spec_i in enumerate(specs):
            rows = [j for j, label in enumerate(cols["controller"]) if label == spec_i.label]
            for name, values in cols.items():
                out[i].setdefault(name, []).extend(values[j] for j in rows)
    return out


def _evaluate_python(samples: SampleSet, cls: type, gains: Mapping[str, Any]) -> Columns:
    campaign = samples.campaign
    base = uamkit.load_scenario(campaign.scenario)
    keys = campaign.keys
    # Arm gains (``arm.controller.*``) are scenario overrides; the rest keyword arguments.
    arm = tuple((k, v) for k, v in gains.items() if k.startswith(ARM_GAIN_PREFIX))
    gains = {k: v for k, v in gains.items() if not k.startswith(ARM_GAIN_PREFIX)}
    native = ControllerSpec(base.controller, base.controller, arm)
    takes_scenario = "scenario" in inspect.signature(cls).parameters
    cols: Columns = {"sample": [], "error_type": [], "error": []}
    for name in all_columns():
        cols[name] = []
    for i in range(samples.samples):
        values = tuple(samples.params[k][i].item() for k in keys)
        scenario = sample_scenario(base, native, campaign.settings, keys, values)
        summary: Mapping[str, Any] | None
        try:
            obj = cls(scenario=scenario, **gains) if takes_scenario else cls(**gains)
            summary = uamkit.simulate(scenario, obj).summary()
            error = None
        except (uamkit.DivergenceError, uamkit.ControllerError) as exc:
            summary, error = None, exc
        cols["sample"].append(i)
        cols["error_type"].append(None if error is None else type(error).__name__)
        cols["error"].append(None if error is None else " ".join(str(error).split()))
        for name, v in summary_row(summary).items():
            cols[name].append(v if summary is not None else math.nan)
    return cols
