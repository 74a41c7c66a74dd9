"""Where chunks of runs execute: the backends ``local`` and ``dask``.

A *chunk* is a task (anything picklable with an ``index``) and a function that runs it
in one call (for a campaign, :func:`uamkit.study.execution.run_chunk`: its runs through
:func:`uamkit.runs.batch.summaries`). Both backends call the same function on the same
task, so a chunk's rows are the same bit for bit wherever it runs:

- ``local``: in this process, one chunk after another;
- ``dask``: each chunk is a task on a ``dask.distributed`` cluster (a scheduler address,
  a ``Client`` you made, e.g. from ``dask_jobqueue.SLURMCluster``, or a ``LocalCluster``
  started here); at most two chunks per worker thread are in flight, so memory is
  bounded by chunk size × workers. A chunk whose worker dies is rescheduled by the
  scheduler (``distributed.scheduler.allowed-failures``, default 3); an exception inside
  a task is retried twice.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator, Sequence
from typing import Any, Protocol, TypeVar

from uamkit.errors import UamkitError

__all__ = [
    "BACKENDS",
    "Chunk",
    "StudyRunError",
    "backend_problem",
    "check_backend",
    "dask_client",
    "run_chunks",
]

BACKENDS = ("local", "dask")


class Chunk(Protocol):
    """A chunk of runs: picklable, numbered ``index`` (unique among one call's chunks)."""

    @property
    def index(self) -> int: ...


T = TypeVar("T", bound=Chunk)
R = TypeVar("R")


def backend_problem(backend: str, scheduler: str | None, client: Any) -> str | None:
    """What is wrong with a choice of backend (``study.run``'s and ``tune``'s), or ``None``.

    ``backend`` one of :data:`BACKENDS`; a Dask ``scheduler`` address or ``client`` only
    with ``"dask"`` (with ``"local"`` they would be silently ignored)."""
    if backend not in BACKENDS:
        return f"invalid value for `backend`: {backend!r} (expected local or dask)"
    if backend == "local" and (scheduler is not None or client is not None):
        return "a scheduler or a client needs backend 'dask'"
    return None


class StudyRunError(UamkitError):
    """Chunks of runs (a campaign, a tuning batch) could not run: an unreachable
    scheduler, a missing ``dask``, a chunk whose workers kept dying. ``usage`` is true
    for errors of the caller's input (an unreachable or malformed scheduler address):
    the CLI exits 2 for those, else 1."""

    def __init__(self, message: str, *, usage: bool = False) -> None:
        super().__init__(message)
        self.usage = usage

    def __reduce__(self) -> tuple[Any, ...]:
        return (StudyRunError, (str(self),), {"usage": self.usage})


def check_backend(backend: str, scheduler: str | None, client: Any) -> None:
    """Raises :func:`backend_problem`'s answer as a :class:`StudyRunError` with
    ``usage=True`` (the caller's input: the CLI exits 2); nothing when the choice is
    sound."""
    problem = backend_problem(backend, scheduler, client)
    if problem is not None:
        raise StudyRunError(problem, usage=True)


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


def _run_dask(
    tasks: Sequence[T], run: Callable[[T], R], done: Callable[[T, R], None], client: Any, tag: str
) -> None:
    from distributed import as_completed
    from distributed.scheduler import KilledWorker

    threads = max(1, sum(client.nthreads().values()))
    window = 2 * threads
    queue = list(tasks)
    by_key: dict[str, T] = {}

    def submit(task: T) -> Any:
        fut = client.submit(
            run, task, key=f"uamkit-study-{tag}-chunk-{task.index}", pure=False, retries=2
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
    tasks: Sequence[T],
    run: Callable[[T], R],
    done: Callable[[T, R], None],
    *,
    client: Any = None,
    tag: str = "campaign",
) -> None:
    """Runs ``run(task)`` for every task and calls ``done(task, rows)`` in this process
    as each chunk finishes: here, in order, without a ``client`` (backend ``local``); on
    the Dask cluster of ``client`` (see :func:`dask_client`), as they complete, otherwise.
    ``tag`` makes the task keys unique on a shared cluster (``uamkit-study-TAG-chunk-K``)."""
    if client is None:
        for task in tasks:
            done(task, run(task))
    else:
        _run_dask(tasks, run, done, client, tag)
