"""Campaigns: paired controller comparisons over sampled scenarios, chunked, resumable,
on one machine or a Dask cluster, with a report (``docs/study.md``).

>>> import tempfile, pathlib
>>> from uamkit import study
>>> campaign = {
...     "name": "demo", "scenario": "hover", "controllers": ["proposed", "se3"],
...     "samples": 4, "chunk_size": 2, "set": {"duration": 0.5},
...     "vary": {"payload.mass": {"distribution": "uniform", "low": 0.0, "high": 0.5}},
... }
>>> out = pathlib.Path(tempfile.mkdtemp()) / "demo"
>>> summary = study.run(campaign, out)
>>> summary.rows, summary.chunks_run, summary.status
(8, 2, 'complete')

The pieces: :mod:`~uamkit.study.spec` (the campaign as data, validated),
:mod:`~uamkit.study.execution` (a campaign's samples as chunks of runs), on the engine
layer :mod:`uamkit.runs` (sampling: Monte Carlo, Latin hypercube, Sobol, the same samples
for every controller; the Rust batch; metric columns; backends ``local`` and ``dask``),
:mod:`~uamkit.study.storage` (the
Parquet dataset and its manifest, resume), :mod:`~uamkit.study.report` (success rates,
distributions, paired differences, worst samples, sensitivity),
:mod:`~uamkit.study.ablation` (a campaign once per sensor configuration:
``uamkit study ablation``). Tuning every controller of a campaign before comparing them
(``uamkit study compare-tuned``) is :mod:`uamkit.tune.compare`, which builds on both;
the two run their parts on one execution (one cluster, one writer of the folder:
:mod:`~uamkit.study.parts`).
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from uamkit import limits
from uamkit.progress import progress_bar
from uamkit.runs.backends import BACKENDS, StudyRunError, check_backend, dask_client
from uamkit.runs.sampling import draw
from uamkit.study.execution import (
    ChunkTask,
    chunk_tasks,
    rerun_command,
    run_chunk,
    run_chunks,
    sample_scenario,
    validate_samples,
)
from uamkit.study.report import write_report
from uamkit.study.spec import (
    Campaign,
    CampaignError,
    ControllerSpec,
    builtin_campaigns,
    load,
    parse,
)
from uamkit.study.storage import CampaignFolder, read_rows

__all__ = [
    "BACKENDS",
    "Campaign",
    "CampaignError",
    "ChunkTask",
    "ControllerSpec",
    "RunSummary",
    "StudyRunError",
    "builtin_campaigns",
    "chunk_tasks",
    "load",
    "parse",
    "read_rows",
    "rerun_command",
    "run",
    "run_chunk",
    "run_chunks",
    "sample_scenario",
    "validate_samples",
    "write_report",
]


@dataclass(frozen=True)
class RunSummary:
    """What :func:`run` did: ``chunks_run`` now, ``chunks_skipped`` (finished before, on
    resume), ``rows`` in the dataset, ``failed`` rows (a run that diverged or whose
    controller failed), the folder's ``status``."""

    folder: Path
    chunks_run: int
    chunks_skipped: int
    rows: int
    failed: int
    status: str


def _to_stderr(line: str) -> None:
    print(f"uamkit: {line}", file=sys.stderr, flush=True)


def run(
    campaign: Campaign | Mapping[str, Any] | str | os.PathLike[str],
    out: str | os.PathLike[str],
    *,
    backend: str = "local",
    scheduler: str | None = None,
    client: Any = None,
    workers: int | None = None,
    threads: int | None = None,
    chunk_size: int | None = None,
    samples: int | None = None,
    resume: bool = False,
    processes: bool = True,
    timeout: float = 10.0,
    progress: bool = False,
    notice: Callable[[str], None] | None = None,
) -> RunSummary:
    """Runs ``campaign`` (a :class:`Campaign`, dict, shipped name or TOML path) into the
        folder ``out``.

        ``backend``: ``"local"`` (this process; ``workers`` rayon threads per chunk, default
        all cores) or ``"dask"`` (``client``: a ``distributed.Client``; else ``scheduler``: a
        scheduler address such as ``tcp://10.0.0.1:8786``; else a ``LocalCluster`` of
        ``workers`` processes (threads with ``processes=False``) on 127.0.0.1); ``timeout``: how
    long to wait for the scheduler, s; it is reached before the folder is touched).
    ``threads``:
        rayon threads per chunk on a Dask worker (default 1). ``chunk_size`` / ``samples``
        override the campaign's. ``resume``: continue the campaign in ``out``, skipping the
        finished chunks; every listed chunk is verified first and a bad one (missing,
        truncated, a checksum or an entry that does not match) is computed again, with a
        line passed to ``notice`` (default: printed to stderr), e.g. ``chunk 3: checksum
        mismatch, recomputing``. The campaign may differ from the stored one only in what
        does not change the rows (compared by meaning: ``50`` is ``50.0``). Every
        finished chunk is on disk before the next is started; an interruption keeps
        them. The folder is locked against a second writer for the whole call
        (:func:`uamkit.output.writer_lock`). Raises :class:`CampaignError`,
        :class:`uamkit.output.OutputFolderError` or :class:`StudyRunError`.
    """
    spec = load(campaign)
    sizes = {"chunk_size": chunk_size, "samples": samples}  # the campaign's, if given
    bad = limits.outside({**sizes, "workers": workers, "threads": threads})
    if bad is not None:  # before anything is drawn or started
        name, value, _ = bad
        try:
            limits.check(name, value, limits.COUNTS[name])
        except limits.LimitError as exc:
            raise CampaignError(
                str(exc), field=exc.field, value=exc.value, expected=exc.expected
            ) from None
    changes: dict[str, Any] = {k: v for k, v in sizes.items() if v is not None}
    check_backend(backend, scheduler, client)
    spec = dataclasses.replace(spec, **changes)
    params = draw(spec.vary, spec.samples, seed=spec.seed, method=spec.method)
    validate_samples(spec, params)  # every sampled scenario is valid before anything runs
    with contextlib.ExitStack() as stack:
        if backend == "dask":  # reach the scheduler before the folder is touched
            client = stack.enter_context(
                dask_client(scheduler, client, workers, processes, timeout)
            )
        folder = CampaignFolder(out)
        stack.enter_context(folder.lock())
        finished = folder.open(spec, resume=resume, notice=notice or _to_stderr)
        per_chunk = (threads or 1) if backend == "dask" else workers
        todo = [t for t in chunk_tasks(spec, params, per_chunk) if t.index not in finished]
        counts = {"failed": 0}
        with progress_bar(
            folder.manifest["n_chunks"],
            f"campaign {spec.name}",
            "chunk",
            progress,
            initial=len(finished),
        ) as bar:

            def done(task: ChunkTask, cols: dict[str, list[Any]]) -> None:
                folder.write_chunk(task.index, task.start, cols)
                counts["failed"] += sum(e is not None for e in cols["error_type"])
                bar.update()

            run_chunks(todo, done, client=client, tag=spec.identity()[:12])
        folder.finish()
    return RunSummary(
        folder=Path(out),
        chunks_run=len(todo),
        chunks_skipped=len(finished),
        rows=folder.rows(),
        failed=counts["failed"],
        status=str(folder.manifest["status"]),
    )
