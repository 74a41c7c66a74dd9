"""``uamkit.study.parts``: the parts of one call share one cluster, reached before the
folder is touched, and one writer lock; a local part gets the threads, a part on the
cluster none; a part's campaign resumes in its own folder."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from uamkit.output import OutputFolderError, writer_lock
from uamkit.study import parts
from uamkit.study.parts import Parts
from uamkit.study.spec import load

#: Two samples of a half-second hover in one chunk each.
TINY: dict[str, Any] = {
    "name": "tiny-parts",
    "scenario": "hover",
    "controllers": ["proposed"],
    "samples": 2,
    "chunk_size": 1,
    "set": {"duration": 0.5},
    "vary": {"payload.mass": {"distribution": "uniform", "low": 0.0, "high": 0.5}},
}


def _parts(backend: str = "local", client: Any = None) -> Parts:
    return Parts(backend, "tcp://h:1" if backend == "dask" else None, client, 3, 2.5, False, None)


def test_a_local_part_gets_the_threads_a_part_on_the_cluster_none() -> None:
    assert _parts("local").part_workers == 3
    assert _parts("dask").part_workers is None


def test_the_folder_has_one_writer_while_the_parts_run(tmp_path: Path) -> None:
    p = _parts()
    with p.into(tmp_path / "out") as inside:
        assert inside is p  # locally: no client to reach
        with pytest.raises(OutputFolderError, match="being written by another uamkit process"):
            with writer_lock(tmp_path / "out"):
                pass
    with writer_lock(tmp_path / "out"):  # released at the end
        pass


class _Cluster:
    """Stands for ``dask_client(...)``: records its arguments, whether the folder was
    locked when it was entered, and whether it was closed."""

    made: list[tuple[Any, ...]] = []
    lock = Path()  # the lock file of the folder

    def __init__(self, *args: Any) -> None:
        self.made.append(args)
        self.closed = False

    def __enter__(self) -> _Cluster:
        self.locked_then = self.lock.exists()
        return self

    def __exit__(self, *exc: object) -> None:
        self.closed = True


def test_the_one_cluster_is_reached_before_the_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(parts, "dask_client", _Cluster)
    monkeypatch.setattr(_Cluster, "made", [])
    monkeypatch.setattr(_Cluster, "lock", tmp_path / ".out.uamkit-lock")
    p = _parts("dask")
    with p.into(tmp_path / "out") as inside:
        cluster = inside.client
        assert isinstance(cluster, _Cluster) and not cluster.locked_then
        assert (inside.backend, inside.workers, _Cluster.lock.exists()) == ("dask", 3, True)
        assert not cluster.closed
    assert _Cluster.made == [("tcp://h:1", None, 3, True, 2.5)]
    assert cluster.closed and p.client is None  # the call's own parts are unchanged


def test_a_part_campaign_resumes_in_its_folder(tmp_path: Path) -> None:
    p = _parts()
    first = p.campaign(load(TINY), tmp_path / "part")
    assert (first.chunks_run, first.chunks_skipped, first.rows) == (2, 0, 2)
    again = p.campaign(load(TINY), tmp_path / "part")
    assert (again.chunks_run, again.chunks_skipped, again.rows) == (0, 2, 2)
