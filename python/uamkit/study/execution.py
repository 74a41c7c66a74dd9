"""Running a campaign's samples: scenarios by the one override rule, chunks, backends.

A sample's scenario is the base scenario with, in one call of the override rule
(``Scenario.with_overrides``: the controller type first, then every override, then one
validation), the campaign's fixed ``set`` fields, the controller's gains and the
sample's values. The command that re-runs a row, ``uamkit run SCENARIO --controller
TYPE --set KEY=VALUE …``, passes exactly these items to the same rule
(:func:`rerun_command`), so it reproduces the row bit for bit.

A *chunk* is a range of samples times every controller (the pairs of a paired comparison
stay together). :func:`run_chunk` runs one chunk through the Rust ``run_batch`` (rayon,
GIL released, summaries only: no logs are kept) and returns its rows; a run that
diverges or whose controller fails is a row with its error and NaN metrics. Both
backends call :func:`run_chunk` on the same :class:`ChunkTask`, so a chunk's rows are
the same bit for bit wherever it runs:

- ``local``: in this process, one chunk after another, ``threads`` rayon threads each;
- ``dask``: each chunk is a task on a ``dask.distributed`` cluster (a scheduler address,
  a ``Client`` you made, e.g. from ``dask_jobqueue.SLURMCluster``, or a ``LocalCluster``
  started here); at most two chunks per worker thread are in flight, so memory is
  bounded by chunk size × workers. A chunk whose worker dies is rescheduled by the
  scheduler (``distributed.scheduler.allowed-failures``, default 3); an exception inside
  a task is retried twice.
"""

from __future__ import annotations

import contextlib
import math
import shlex
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

import uamkit
from uamkit import _core
from uamkit.study.metrics import all_columns, summary_row
from uamkit.study.spec import Campaign, CampaignError, ControllerSpec

__all__ = [
    "BACKENDS",
    "ChunkTask",
    "StudyRunError",
    "backend_problem",
    "chunk_tasks",
    "dask_client",
    "override_items",
    "rerun_command",
    "run_chunk",
    "run_chunks",
    "sample_items",
    "sample_scenario",
    "validate_samples",
]

BACKENDS = ("local", "dask")


def backend_problem(backend: str, scheduler: str | None, client: Any) -> str | None:
    """What is wrong with a choice of backend (``study.run``'s and ``tune``'s), or ``None``.

    ``backend`` one of :data:`BACKENDS`; a Dask ``scheduler`` address or ``client`` only
    with ``"dask"`` (with ``"local"`` they would be silently ignored)."""
    if backend not in BACKENDS:
        return f"invalid value for `backend`: {backend!r} (expected local or dask)"
    if backend == "local" and (scheduler is not None or client is not None):
        return "a scheduler or a client needs backend 'dask'"
    return None


class StudyRunError(uamkit.UamkitError):
    """A campaign could not run: an unreachable scheduler, a missing ``dask``, a chunk
    whose workers kept dying. ``usage`` is true for errors of the caller's input (an
    unreachable or malformed scheduler address): the CLI exits 2 for those, else 1."""

    def __init__(self, message: str, *, usage: bool = False) -> None:
        super().__init__(message)
        self.usage = usage

    def __reduce__(self) -> tuple[Any, ...]:
        return (StudyRunError, (str(self),), {"usage": self.usage})


def _py(value: Any) -> Any:
    return value.item() if isinstance(value, np.generic) else value


def sample_items(keys: Sequence[str], values: Sequence[Any]) -> list[tuple[str, str]]:
    """One sample's values as overrides (dotted key, TOML literal; floats in their
    shortest round-trip form), for ``Scenario.with_overrides`` (campaigns and sweeps)."""
    return [(k, _core.to_toml_literal(_py(v))) for k, v in zip(keys, values, strict=True)]


def override_items(
    controller: ControllerSpec,
    settings: Sequence[tuple[str, str]],
    keys: Sequence[str],
    values: Sequence[Any],
) -> list[tuple[str, str]]:
    """The overrides of one sample (dotted key, TOML literal): the fixed settings, the
    controller's gains (``controller.NAME``), then the sampled values."""
    items = list(settings)
    items += [(f"controller.{k}", _core.to_toml_literal(v)) for k, v in controller.gains]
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


def _error_text(exc: BaseException) -> str:
    # run_batch numbers the scenarios of its call ("scenario #3: ..."); the row says which.
    msg = " ".join(str(exc).split())
    return msg.split(": ", 1)[1] if msg.startswith("scenario #") and ": " in msg else msg


def run_chunk(task: ChunkTask) -> dict[str, list[Any]]:
    """Runs one chunk (every sample × every controller, sample-major) and returns its
    rows as columns: ``sample``, ``controller`` (label), the varied fields,
    ``error_type`` and ``error`` (``None`` for a run that finished), then every metric
    column (:func:`uamkit.study.metrics.all_columns`; NaN for a failed run)."""
    base = _load_source(task.source)
    scenarios = []
    index: list[tuple[int, int]] = []
    for j, values in enumerate(task.rows):
        for c, ctrl in enumerate(task.controllers):
            scenarios.append(sample_scenario(base, ctrl, task.settings, task.keys, values))
            index.append((j, c))
    outs = _core.run_batch(scenarios, task.threads, True, True)
    cols: dict[str, list[Any]] = {"sample": [], "controller": []}
    for k in task.keys:
        cols[k] = []
    cols["error_type"] = []
    cols["error"] = []
    for name in all_columns():
        cols[name] = []
    for (j, c), out in zip(index, outs, strict=True):
        cols["sample"].append(task.start + j)
        cols["controller"].append(task.controllers[c].label)
        for k, v in zip(task.keys, task.rows[j], strict=True):
            cols[k].append(v)
        failed = isinstance(out, BaseException)
        cols["error_type"].append(type(out).__name__ if failed else None)
        cols["error"].append(_error_text(out) if failed else None)
        for name, v in summary_row(None if failed else out["summary"]).items():
            cols[name].append(v)
    return cols


def _row(params: dict[str, NDArray[Any]], keys: Sequence[str], i: int) -> tuple[Any, ...]:
    return tuple(_py(params[k][i]) for k in keys)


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


def _run_local(tasks: Sequence[ChunkTask], done: Done) -> None:
    for task in tasks:
        done(task, run_chunk(task))


@contextlib.contextmanager
def dask_client(
    scheduler: str | None = None,
    client: Any = None,
    workers: int | None = None,
    processes: bool = True,
    timeout: float = 10.0,
) -> Iterator[Any]:
    """A ``distributed.Client``: ``client`` itself if given; else connected to
    ``scheduler`` (waiting at most ``timeout`` s; :class:`StudyRunError` with
    ``usage=True`` if it cannot be reached); else of a new ``LocalCluster`` of
    ``workers`` (default 2) single-threaded workers on 127.0.0.1 (processes, or threads
    with ``processes=False``), closed on exit."""
    if client is not None:
        yield client
        return
    try:
        from distributed import Client, LocalCluster
    except ImportError as exc:
        raise StudyRunError(
            "backend 'dask' needs dask.distributed: pip install 'uamkit[dask]'", usage=True
        ) from exc
    if scheduler is not None:
        try:
            made = Client(scheduler, timeout=f"{timeout}s")
        except (OSError, TimeoutError, ValueError, TypeError) as exc:
            raise StudyRunError(
                f"cannot reach the Dask scheduler at '{scheduler}': {' '.join(str(exc).split())}",
                usage=True,
            ) from exc
        with made:
            yield made
        return
    with (
        LocalCluster(
            n_workers=workers or 2,
            threads_per_worker=1,
            processes=processes,
            host="127.0.0.1",
            dashboard_address=":0",
        ) as cluster,
        Client(cluster) as made,
    ):
        yield made


def _run_dask(tasks: Sequence[ChunkTask], done: Done, client: Any, tag: str) -> None:
    from distributed import as_completed
    from distributed.scheduler import KilledWorker

    threads = max(1, sum(client.nthreads().values()))
    window = 2 * threads
    queue = list(tasks)
    by_key: dict[str, ChunkTask] = {}

    def submit(task: ChunkTask) -> Any:
        fut = client.submit(
            run_chunk, task, key=f"uamkit-study-{tag}-chunk-{task.index}", pure=False, retries=2
        )
        by_key[fut.key] = task
        return fut

    pending = as_completed([submit(t) for t in queue[:window]])
    queue = queue[window:]
    for fut in pending:
        task = by_key.pop(fut.key)
        try:
            rows = fut.result()
        except KilledWorker as exc:
            raise StudyRunError(
                f"chunk {task.index}: its workers kept dying ({exc}); the finished chunks are "
                "kept, continue with --resume"
            ) from exc
        done(task, rows)
        fut.release()
        if queue:
            pending.add(submit(queue.pop(0)))


def run_chunks(
    tasks: Sequence[ChunkTask], done: Done, *, client: Any = None, tag: str = "campaign"
) -> None:
    """Runs ``tasks`` and calls ``done(task, rows)`` in this process as each chunk
    finishes: here, in order, without a ``client`` (backend ``local``); on the Dask
    cluster of ``client`` (see :func:`dask_client`), as they complete, otherwise. ``tag``
    makes the task keys unique on a shared cluster (``uamkit-study-TAG-chunk-K``)."""
    if client is None:
        _run_local(tasks, done)
    else:
        _run_dask(tasks, done, client, tag)
