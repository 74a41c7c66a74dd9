"""A batch of scenarios run natively: the one caller of the core's ``run_batch``.

The core runs the scenarios in parallel (rayon, GIL released) and returns them in input
order, each equal bit for bit to its sequential run. :func:`summaries` keeps only each
run's metrics and turns a run that fails (a divergence, a controller error) into a row
with its error instead of raising, as campaigns, sweeps, tuning and the claims checks
want; :func:`logs` keeps every run's log and raises at the first failure, as
:func:`uamkit.run_batch` does.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from uamkit import _core
from uamkit._core import Scenario

__all__ = ["Row", "chunk_size", "logs", "summaries"]


@dataclass(frozen=True)
class Row:
    """One run of a batch: its ``summary`` (the metrics of ``Result.summary()``), or, for
    a run that failed, ``None`` with ``error_type`` (the exception's class name, e.g.
    ``DivergenceError``) and ``error`` (its message on one line, without the batch's
    ``scenario #N:`` numbering: the caller says which run it was)."""

    summary: dict[str, Any] | None
    error_type: str | None = None
    error: str | None = None

    @property
    def failed(self) -> bool:
        """Whether the run failed (then ``summary`` is ``None``)."""
        return self.summary is None


def _error_text(exc: BaseException) -> str:
    # The core numbers the scenarios of its call ("scenario #3: ..."); the row says which.
    msg = " ".join(str(exc).split())
    return msg.split(": ", 1)[1] if msg.startswith("scenario #") and ": " in msg else msg


def _row(out: Any) -> Row:
    if isinstance(out, BaseException):
        return Row(None, type(out).__name__, _error_text(out))
    return Row(dict(out["summary"]))


def chunk_size(workers: int | None) -> int:
    """A chunk of a batch that shows progress: four runs per thread (``workers``, or
    every core when ``None``), so each chunk keeps every thread busy."""
    return max(1, (workers or os.cpu_count() or 1) * 4)


def summaries(
    scenarios: Sequence[Scenario],
    workers: int | None = None,
    *,
    chunk: int | None = None,
    tick: Callable[[int], object] | None = None,
) -> list[Row]:
    """Runs ``scenarios`` natively and returns one :class:`Row` per scenario, in input
    order; a run that fails is a row with its error, never an exception (a bad
    ``workers`` or an interrupt still raises). ``workers``: threads, 1 to 1024 (``None``:
    every core). ``chunk``: runs per call of the core (``None``: all at once), with
    ``tick(n)`` called after each chunk of ``n`` runs (progress bars)."""
    size = len(scenarios) if chunk is None else chunk
    rows: list[Row] = []
    for start in range(0, len(scenarios), max(1, size)):
        part = list(scenarios[start : start + max(1, size)])
        rows.extend(_row(out) for out in _core.run_batch(part, workers, True, True))
        if tick is not None:
            tick(len(part))
    return rows


def logs(
    scenarios: Sequence[Scenario], workers: int | None = None, indices: list[int] | None = None
) -> list[Any]:
    """Runs ``scenarios`` natively and returns every run's log (the dicts that
    :class:`uamkit.Result` wraps), in input order. The first failure raises, its message
    numbered ``scenario #N:`` with ``indices[i]`` for scenario ``i`` (default ``i``)."""
    return list(_core.run_batch(list(scenarios), workers, False, False, indices))
