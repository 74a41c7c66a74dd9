"""Running a campaign's samples: scenarios by the one override rule, chunks, backends.

A sample's scenario is the base scenario with, in one call of the override rule
(``Scenario.with_overrides``: the controller type first, then every override, then one
validation), the campaign's fixed ``set`` fields, the controller's gains and the
sample's values. The command that re-runs a row, ``uamkit run SCENARIO --controller
TYPE --set KEY=VALUE …``, passes exactly these items to the same rule
(:func:`rerun_command`), so it reproduces the row bit for bit.

A *chunk* is a range of samples times every controller (the pairs of a paired comparison
stay together). :func:`run_chunk` runs one chunk through the engine
(:func:`uamkit.runs.batch.summaries`: rayon, GIL released, summaries only, no logs kept)
and returns its rows; a run that diverges or whose controller fails is a row with its
error and NaN metrics. :func:`run_chunks` runs chunks on a backend
(:mod:`uamkit.runs.backends`: ``local`` or ``dask``), which call :func:`run_chunk` on
the same :class:`ChunkTask`, so a chunk's rows are the same bit for bit wherever it runs.
"""

from __future__ import annotations

import math
import shlex
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from numpy.typing import NDArray

import uamkit
from uamkit.runs import backends
from uamkit.runs.batch import summaries
from uamkit.runs.metrics import all_columns, summary_row
from uamkit.runs.overrides import gain_key, plain, sample_items
from uamkit.study.spec import Campaign, CampaignError, ControllerSpec

__all__ = [
    "ChunkTask",
    "campaign_rows",
    "chunk_tasks",
    "override_items",
    "rerun_command",
    "run_chunk",
    "run_chunks",
    "sample_scenario",
    "validate_samples",
]


def override_items(
    controller: ControllerSpec,
    settings: Sequence[tuple[str, str]],
    keys: Sequence[str],
    values: Sequence[Any],
) -> list[tuple[str, str]]:
    """The overrides of one sample (dotted key, TOML literal): the fixed settings, the
    controller's gains (``controller.NAME``, an arm gain ``arm.controller.NAME`` as
    itself: :func:`uamkit.runs.overrides.gain_key`), then the sampled values."""
    items = list(settings)
    items += sample_items(
        [gain_key(k) for k, _ in controller.gains], [v for _, v in controller.gains]
    )
    return items + sample_items(keys, values)


def sample_scenario(
    base: uamkit.Scenario,
    controller: ControllerSpec,
    settings: Sequence[tuple[str, str]],
    keys: Sequence[str],
    values: Sequence[Any],
) -> uamkit.Scenario:
    """The scenario of one sample and controller, by the one override rule."""
    return base.with_overrides(controller.type, override_items(controller, settings, keys, values))


def rerun_command(
    campaign: Campaign, controller: ControllerSpec, values: Sequence[Any]
) -> list[str]:
    """The ``uamkit run`` command (as argv) that re-runs one row exactly."""
    argv = ["uamkit", "run", campaign.scenario, "--controller", controller.type]
    for key, lit in override_items(controller, campaign.settings, campaign.keys, values):
        argv += ["--set", f"{key}={lit}"]
    return argv


def shell_command(argv: Sequence[str]) -> str:
    """``argv`` quoted for a POSIX shell."""
    return shlex.join(argv)


@dataclass(frozen=True)
class ChunkTask:
    """Everything a worker needs to run one chunk (picklable, no file access):
    ``source`` is :meth:`Campaign.scenario_source`; ``rows`` the chunk's parameter
    values, one tuple per sample, starting at sample ``start``; ``threads`` the rayon
    threads (``None``: all cores of the worker)."""

    index: int
    start: int
    source: tuple[str, str]
    settings: tuple[tuple[str, str], ...]
    controllers: tuple[ControllerSpec, ...]
    keys: tuple[str, ...]
    rows: tuple[tuple[Any, ...], ...]
    threads: int | None = None


def _load_source(source: tuple[str, str]) -> uamkit.Scenario:
    kind, text = source
    return uamkit.Scenario.builtin(text) if kind == "builtin" else uamkit.Scenario.from_toml(text)


def run_chunk(task: ChunkTask) -> dict[str, list[Any]]:
    """Runs one chunk (every sample × every controller, sample-major) and returns its
    rows as columns: ``sample``, ``controller`` (label), the varied fields,
    ``error_type`` and ``error`` (``None`` for a run that finished), then every metric
    column (:func:`uamkit.runs.metrics.all_columns`; NaN for a failed run)."""
    base = _load_source(task.source)
    scenarios = []
    index: list[tuple[int, int]] = []
    for j, values in enumerate(task.rows):
        for c, ctrl in enumerate(task.controllers):
            scenarios.append(sample_scenario(base, ctrl, task.settings, task.keys, values))
            index.append((j, c))
    rows = summaries(scenarios, task.threads)
    cols: dict[str, list[Any]] = {"sample": [], "controller": []}
    for k in task.keys:
        cols[k] = []
    cols["error_type"] = []
    cols["error"] = []
    for name in all_columns():
        cols[name] = []
    for (j, c), row in zip(index, rows, strict=True):
        cols["sample"].append(task.start + j)
        cols["controller"].append(task.controllers[c].label)
        for k, v in zip(task.keys, task.rows[j], strict=True):
            cols[k].append(v)
        cols["error_type"].append(row.error_type)
        cols["error"].append(row.error)
        for name, v in summary_row(row.summary).items():
            cols[name].append(v)
    return cols


def _row(params: dict[str, NDArray[Any]], keys: Sequence[str], i: int) -> tuple[Any, ...]:
    return tuple(plain(params[k][i]) for k in keys)


def validate_samples(campaign: Campaign, params: dict[str, NDArray[Any]]) -> None:
    """Builds every sample's scenario for every controller before anything runs; an
    invalid sampled value raises :class:`CampaignError` naming the sample, the
    controller, the field, the value and the range."""
    base = uamkit.load_scenario(campaign.scenario)
    keys = campaign.keys
    for i in range(campaign.samples):
        values = _row(params, keys, i)
        for ctrl in campaign.controllers:
            try:
                sample_scenario(base, ctrl, campaign.settings, keys, values)
            except uamkit.ScenarioError as exc:
                raise CampaignError(
                    f"sample {i}, controller {ctrl.label}: {' '.join(str(exc).split())}",
                    field=exc.field,
                    value=exc.value,
                    expected=exc.expected,
                ) from exc


def chunk_tasks(
    campaign: Campaign, params: dict[str, NDArray[Any]], threads: int | None
) -> list[ChunkTask]:
    """The campaign's chunks, in order (chunk ``k`` holds samples ``[k·size, (k+1)·size)``)."""
    source = campaign.scenario_source()
    keys = tuple(campaign.keys)
    size = campaign.chunk_size
    tasks = []
    for k in range(math.ceil(campaign.samples / size)):
        start = k * size
        stop = min(campaign.samples, start + size)
        rows = tuple(_row(params, keys, i) for i in range(start, stop))
        tasks.append(
            ChunkTask(
                k, start, source, campaign.settings, campaign.controllers, keys, rows, threads
            )
        )
    return tasks


Done = Callable[[ChunkTask, dict[str, list[Any]]], None]


def run_chunks(
    tasks: Sequence[ChunkTask], done: Done, *, client: Any = None, tag: str = "campaign"
) -> None:
    """Runs ``tasks`` (:func:`run_chunk`) and calls ``done(task, rows)`` in this process
    as each chunk finishes: here, in order, without a ``client`` (backend ``local``); on
    the Dask cluster of ``client`` (:func:`uamkit.runs.backends.dask_client`), as they
    complete, otherwise (:func:`uamkit.runs.backends.run_chunks`)."""
    backends.run_chunks(tasks, run_chunk, done, client=client, tag=tag)


def campaign_rows(campaign: Campaign, threads: int | None = None) -> dict[str, NDArray[Any]]:
    """Every row of ``campaign`` run here, in memory (no folder: for a short campaign
    inside another command, e.g. ``uamkit reproduce``), as numpy columns in sample order
    (the columns of :func:`run_chunk`; the rows a folder of ``uamkit study run`` holds)."""
    import numpy as np

    from uamkit.runs.sampling import draw

    params = draw(campaign.vary, campaign.samples, seed=campaign.seed, method=campaign.method)
    validate_samples(campaign, params)
    got: dict[str, list[Any]] = {}

    def done(task: ChunkTask, cols: dict[str, list[Any]]) -> None:
        for k, v in cols.items():
            got.setdefault(k, []).extend(v)

    run_chunks(chunk_tasks(campaign, params, threads), done)
    return {
        k: np.array(v, dtype=object) if k in ("controller", "error_type", "error") else np.array(v)
        for k, v in got.items()
    }
