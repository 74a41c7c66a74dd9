"""Runs of several parts into one folder: ``uamkit study ablation`` (a campaign per
configuration, :mod:`uamkit.study.ablation`) and ``uamkit study compare-tuned`` (a
tuning per controller, then a campaign, :mod:`uamkit.tune.compare`).

Every part runs on the same execution: with backend ``"dask"`` one cluster for the whole
call, reached before the folder is touched; locally, each part with ``workers`` rayon
threads. The folder has one writer for the whole call (:func:`uamkit.output.writer_lock`).
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from uamkit.output import writer_lock
from uamkit.runs.backends import dask_client

if TYPE_CHECKING:
    from uamkit.study import RunSummary
    from uamkit.study.spec import Campaign

__all__ = ["Parts"]


@dataclass(frozen=True)
class Parts:
    """How the parts of one call execute (the keyword arguments of the same names of
    :func:`uamkit.study.run`): ``backend`` ``"local"`` or ``"dask"`` (``client``, else
    ``scheduler`` reached within ``timeout`` s, else a ``LocalCluster`` of ``workers``
    processes); ``workers`` rayon threads per local part; ``progress`` bars and
    ``notice`` lines as there."""

    backend: str
    scheduler: str | None
    client: Any
    workers: int | None
    timeout: float
    progress: bool
    notice: Callable[[str], None] | None

    @property
    def part_workers(self) -> int | None:
        """The ``workers`` of one part: its rayon threads locally; ``None`` on the
        cluster (whose workers it runs on)."""
        return None if self.backend == "dask" else self.workers

    @contextlib.contextmanager
    def into(self, folder: str | Path) -> Iterator[Parts]:
        """For the duration: these parts with the client of the one cluster (backend
        ``"dask"``: reached first, closed at the end if made here) and ``folder`` locked
        against a second writer (after the cluster: an unreachable scheduler leaves the
        folder untouched)."""
        with contextlib.ExitStack() as stack:
            parts = self
            if self.backend == "dask":
                client = dask_client(self.scheduler, self.client, self.workers, True, self.timeout)
                parts = replace(self, client=stack.enter_context(client))
            stack.enter_context(writer_lock(folder))
            yield parts

    def campaign(self, spec: Campaign, folder: Path) -> RunSummary:
        """Runs the campaign ``spec`` into its own campaign folder ``folder``
        (:func:`uamkit.study.run`; resumed when the folder exists: a finished chunk is
        never run again)."""
        from uamkit import study

        return study.run(
            spec,
            folder,
            backend=self.backend,
            client=self.client,
            workers=self.part_workers,
            resume=folder.is_dir(),
            progress=self.progress,
            notice=self.notice,
        )
