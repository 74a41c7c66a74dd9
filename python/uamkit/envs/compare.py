"""Policies in a paired campaign: a campaign's samples flown by its native controllers
(the campaign's own chunks, :func:`uamkit.study.run_chunk`) and by Python controllers
such as :class:`~uamkit.envs.PolicyController` — the same sampled scenarios for all,
the same metric columns, the campaign report's numbers (:func:`uamkit.study.report.analyse`).

Campaign files name native controllers only (a TOML file cannot hold a trained model);
here each extra controller is a ``factory(scenario) -> controller`` run by
:func:`uamkit.simulate` on every sample's scenario, built by the campaign's one override
rule (the ``set`` table, then the sample's values; no gains), so a policy's hover thrust
is that sample's vehicle's (``PolicyController(policy, task, scenario=sc)``).

>>> from uamkit.envs import PolicyController, compare
>>> campaign = {"name": "demo", "scenario": "hover", "controllers": ["se3"], "samples": 2,
...     "set": {"duration": 0.5, "initial.position": [0.0, 0.0, 1.0]},
...     "vary": {"payload.mass": {"distribution": "uniform", "low": 0.0, "high": 0.5}}}
>>> spec, cols = compare.paired_rows(
...     campaign, {"zero": lambda sc: PolicyController(lambda o: [0.0] * 4, scenario=sc)})
>>> list(cols["controller"]), spec.labels
(['se3', 'zero', 'se3', 'zero'], ['se3', 'zero'])
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

import uamkit
from uamkit.errors import UamkitError
from uamkit.runs.metrics import all_columns, summary_row
from uamkit.runs.sampling import draw
from uamkit.study.execution import chunk_tasks, override_items, run_chunk, validate_samples
from uamkit.study.report import analyse
from uamkit.study.spec import Campaign, CampaignError, ControllerSpec, load

__all__ = ["PYTHON_TYPE", "Factory", "paired_report", "paired_rows"]

Factory = Callable[[uamkit.Scenario], Any]
"""Builds the Python controller that flies one sample's scenario."""

PYTHON_TYPE = "python"
"""The ``type`` of a Python controller in the returned campaign (not a native one: its
rows have no ``uamkit run`` re-run command)."""


def _spec(
    campaign: Campaign | Mapping[str, Any] | str | os.PathLike[str],
    labels: list[str],
    samples: int | None,
) -> Campaign:
    spec = load(campaign)
    if samples is not None:
        spec = dataclasses.replace(spec, samples=samples)
    for label in labels:
        if not isinstance(label, str) or not label or label in spec.labels:
            raise CampaignError(
                f"invalid value for `controllers`: {label!r} (expected a new, non-empty "
                f"label; the campaign has {', '.join(spec.labels)})",
                field="controllers",
                value=repr(label),
                expected="a new, non-empty label",
            )
    extra = tuple(ControllerSpec(label, PYTHON_TYPE) for label in labels)
    return dataclasses.replace(spec, controllers=spec.controllers + extra)


def _python_row(factory: Factory, sc: uamkit.Scenario) -> dict[str, Any]:
    try:
        res = uamkit.simulate(sc, factory(sc))
    except UamkitError as exc:  # a divergence, a controller failure: a failed row
        return {"error_type": type(exc).__name__, "error": " ".join(str(exc).split())}
    return {"error_type": None, "error": None, **summary_row(res.summary())}


def paired_rows(
    campaign: Campaign | Mapping[str, Any] | str | os.PathLike[str],
    controllers: Mapping[str, Factory],
    *,
    samples: int | None = None,
    workers: int | None = None,
) -> tuple[Campaign, dict[str, NDArray[Any]]]:
    """Runs ``campaign`` (a :class:`~uamkit.study.Campaign`, dict, shipped name or TOML
    path; ``samples`` overrides its count) with its native controllers (``workers``
    rayon threads) and the Python ``controllers`` (label → factory, run one after
    another) on the same samples. Returns the campaign with the extra labels (type
    :data:`PYTHON_TYPE`) and the rows as a campaign's columns (``sample``,
    ``controller``, the varied fields, ``error_type``, ``error``, every metric column),
    sample-major, the native controllers first. A run that fails is a row with its error;
    a bad campaign or label raises :class:`~uamkit.study.CampaignError`."""
    labels = list(controllers)
    spec = _spec(campaign, labels, samples)
    native = dataclasses.replace(spec, controllers=spec.controllers[: -len(labels) or None])
    params = draw(native.vary, native.samples, seed=native.seed, method=native.method)
    validate_samples(native, params)
    keys = list(native.keys)
    base = uamkit.load_scenario(native.scenario)
    rows: list[dict[str, Any]] = []
    for task in chunk_tasks(native, params, workers):
        cols = run_chunk(task)
        per = len(native.controllers)
        for j, values in enumerate(task.rows):
            rows += [{k: cols[k][j * per + c] for k in cols} for c in range(per)]
            for label in labels:
                items = override_items(
                    ControllerSpec(label, PYTHON_TYPE), native.settings, keys, values
                )
                sc = base.with_overrides(None, items)
                row = {"sample": task.start + j, "controller": label}
                row.update(zip(keys, values, strict=True))
                rows.append({**row, **_python_row(controllers[label], sc)})
    names = ["sample", "controller", *keys, "error_type", "error", *all_columns()]
    out: dict[str, NDArray[Any]] = {}
    for name in names:
        values_of = [r.get(name, np.nan) for r in rows]
        if name == "sample":
            out[name] = np.asarray(values_of, dtype=np.int64)
        elif name in ("controller", "error_type", "error"):
            out[name] = np.asarray(values_of, dtype=object)
        else:
            out[name] = np.asarray(values_of)
    return spec, out


def paired_report(
    campaign: Campaign | Mapping[str, Any] | str | os.PathLike[str],
    controllers: Mapping[str, Factory],
    *,
    samples: int | None = None,
    workers: int | None = None,
) -> dict[str, Any]:
    """:func:`paired_rows`, then every number of the campaign report
    (:func:`uamkit.study.report.analyse`: success rates with Wilson intervals, metric
    distributions, paired differences against the campaign's reference controller with
    bootstrap intervals, the worst samples, the ranking by the primary metric). A worst
    sample of a Python controller has no re-run ``command`` (``None``)."""
    spec, cols = paired_rows(campaign, controllers, samples=samples, workers=workers)
    out = analyse(spec, cols)
    for row in out["worst"]:
        if row["controller"] in controllers:
            row["command"] = None
    return out
