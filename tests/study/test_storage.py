"""A campaign folder's stored state is verified, never trusted (issue 28, findings 5-7):
every hand-edit of the manifest or a chunk is refused by the report with one line naming
the file, and recomputed (or dropped) by a resume with one notice line per chunk;
nothing outside the folder is ever read."""

from __future__ import annotations

import hashlib
import json
import pickle
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from uamkit.output import OutputFolderError, read_manifest
from uamkit.runs.metrics import all_columns
from uamkit.study.spec import Campaign, parse
from uamkit.study.storage import CampaignFolder, ChunkError, read_rows

LABELS = ("proposed", "pid")


def campaign(**changes: Any) -> Campaign:
    doc: dict[str, Any] = {
        "name": "store",
        "scenario": "hover",
        "controllers": list(LABELS),
        "samples": 7,
        "chunk_size": 3,
        "vary": {"payload.mass": {"distribution": "uniform", "low": 0.0, "high": 1.0}},
    }
    doc.update(changes)
    return parse(doc)


def rows(start: int, end: int) -> dict[str, list[Any]]:
    cols: dict[str, list[Any]] = {
        k: [] for k in ["sample", "controller", "payload.mass", "error_type", "error"]
    }
    cols.update({c: [] for c in all_columns()})
    for s in range(start, end):
        for label in LABELS:
            cols["sample"].append(s)
            cols["controller"].append(label)
            cols["payload.mass"].append(0.1 * s)
            cols["error_type"].append(None)
            cols["error"].append(None)
            for c in all_columns():
                cols[c].append(float(s))
    return cols


def complete(path: Path, c: Campaign | None = None) -> CampaignFolder:
    c = c or campaign()
    folder = CampaignFolder(path)
    folder.open(c, resume=False)
    for k, (a, b) in enumerate(((0, 3), (3, 6), (6, 7))):
        folder.write_chunk(k, a, rows(a, b))
    folder.finish()
    return folder


def edit_manifest(path: Path, change: Callable[[dict[str, Any]], None]) -> None:
    doc = read_manifest(path)
    assert doc is not None
    change(doc)
    (path / "manifest.json").write_text(json.dumps(doc))


def fix_checksum(path: Path, key: str) -> None:
    data = (path / "data" / f"chunk-{int(key):05d}.parquet").read_bytes()
    edit_manifest(path, lambda d: d["chunks"][key].update(sha256=hashlib.sha256(data).hexdigest()))


def report_refusal(path: Path) -> str:
    with pytest.raises(OutputFolderError) as info:
        read_rows(path)
    assert info.value.path == str(path)
    assert "\n" not in str(info.value)
    return str(info.value)


def resume(path: Path) -> tuple[set[int], list[str]]:
    notes: list[str] = []
    finished = CampaignFolder(path).open(campaign(), resume=True, notice=notes.append)
    return finished, notes


def _chunk(path: Path, k: int) -> Path:
    return path / "data" / f"chunk-{k:05d}.parquet"


# --- one bad chunk: the report refuses it, a resume recomputes it -----------------------


def _truncate(path: Path) -> None:
    f = _chunk(path, 1)
    f.write_bytes(f.read_bytes()[:100])


def _zero(path: Path) -> None:
    f = _chunk(path, 1)
    f.write_bytes(bytes(f.stat().st_size))


def _delete(path: Path) -> None:
    _chunk(path, 1).unlink()


def _checksum(path: Path) -> None:
    edit_manifest(path, lambda d: d["chunks"]["1"].update(sha256="0" * 64))


def _not_parquet(path: Path) -> None:  # the checksum fixed up to match garbage
    _chunk(path, 1).write_bytes(b"PAR1 but not really" * 10)
    fix_checksum(path, "1")


def _foreign(path: Path) -> None:  # another campaign's chunk 1, checksum fixed up
    other = complete(path.parent / "other", campaign(seed=5))
    _chunk(path, 1).write_bytes(_chunk(other.path, 1).read_bytes())
    fix_checksum(path, "1")


def _swapped(path: Path) -> None:  # chunk 0's file as chunk 1, checksum fixed up
    _chunk(path, 1).write_bytes(_chunk(path, 0).read_bytes())
    fix_checksum(path, "1")


def _rows(path: Path) -> None:
    edit_manifest(path, lambda d: d["chunks"]["1"].update(rows=5))


def _symlink(path: Path) -> None:  # a link to a copy outside the folder
    outside = path.parent / "outside.parquet"
    outside.write_bytes(_chunk(path, 1).read_bytes())
    _chunk(path, 1).unlink()
    _chunk(path, 1).symlink_to(outside)


def _duplicate_rows(path: Path) -> None:  # a chunk that repeats sample 3, checksum fixed up
    table = pq.read_table(_chunk(path, 1))
    meta = table.schema.metadata
    table = pa.concat_tables([table.slice(0, 2), table.slice(0, 4)]).replace_schema_metadata(meta)
    pq.write_table(table, _chunk(path, 1))
    fix_checksum(path, "1")


CASES = {
    "truncated": (_truncate, "checksum mismatch"),
    "zeroed": (_zero, "checksum mismatch"),
    "deleted": (_delete, "missing"),
    "checksum edited": (_checksum, "checksum mismatch"),
    "not parquet": (_not_parquet, "not a Parquet file"),
    "foreign": (_foreign, "rows of another campaign (its identity differs)"),
    "swapped": (_swapped, "the rows of another chunk (not chunk 1)"),
    "rows edited": (_rows, "6 rows, the manifest says 5"),
    "symlink": (_symlink, "not a regular file"),
    "duplicate rows": (_duplicate_rows, "rows that are not chunk 1's (samples 3 … 5, once each)"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_a_bad_chunk_is_refused_by_the_report_and_recomputed_on_resume(
    tmp_path: Path, case: str
) -> None:
    spoil, reason = CASES[case]
    path = tmp_path / "c"
    complete(path)
    spoil(path)
    assert report_refusal(path) == f"chunk file '{_chunk(path, 1)}': {reason}"
    finished, notes = resume(path)
    assert finished == {0, 2}
    assert notes == [f"chunk 1: {reason}, recomputing"]
    doc = read_manifest(path)
    assert doc is not None
    assert list(doc["chunks"]) == ["0", "2"] and doc["status"] == "incomplete"
    assert doc["files"] == ["data/chunk-00000.parquet", "data/chunk-00002.parquet"]
    # the recomputed chunk is accepted again; the folder is whole
    folder = CampaignFolder(path)
    folder.open(campaign(), resume=True)
    folder.write_chunk(1, 3, rows(3, 6))
    folder.finish()
    doc2, cols = read_rows(path)
    assert doc2["status"] == "complete" and folder.rows() == 14
    assert cols["sample"].tolist() == [s for s in range(7) for _ in LABELS]


def test_a_chunk_error_names_its_parts_and_pickles(tmp_path: Path) -> None:
    path = tmp_path / "c"
    complete(path)
    _checksum(path)
    with pytest.raises(ChunkError) as info:
        read_rows(path)
    e = info.value
    assert (e.path, e.file, e.key, e.index, e.reason) == (
        str(path),
        str(_chunk(path, 1)),
        "1",
        1,
        "checksum mismatch",
    )
    again = pickle.loads(pickle.dumps(e))
    assert (str(again), again.file, again.index, again.reason) == (str(e), e.file, 1, e.reason)


# --- bad entries: never a file outside data/ -------------------------------------------


def _entry(change: dict[str, Any]) -> Callable[[dict[str, Any]], None]:
    return lambda d: d["chunks"]["1"].update(change)


ENTRIES = {
    "parent path": (
        _entry({"file": "../victim.parquet"}),
        "1",
        "file \"../victim.parquet\" is not 'data/chunk-00001.parquet'",
    ),
    "absolute path": (
        _entry({"file": "/etc/passwd"}),
        "1",
        "file \"/etc/passwd\" is not 'data/chunk-00001.parquet'",
    ),
    "samples": (_entry({"samples": [3, 5]}), "1", "samples [3, 5] are not the chunk's [3, 6]"),
    "rows": (_entry({"rows": 999}), "1", "rows 999 is not a row count"),
    "sha": (_entry({"sha256": 5}), "1", "sha256 is not a SHA-256 (64 hexadecimal digits)"),
    "extra field": (
        _entry({"note": 1}),
        "1",
        "not a table of file, rows, samples and sha256",
    ),
    "extra chunk": (
        lambda d: d["chunks"].update({"3": d["chunks"]["2"]}),
        "3",
        "not a chunk number of this campaign (0 … 2)",
    ),
    "odd key": (
        lambda d: d["chunks"].update({"01": d["chunks"]["1"]}),
        "01",
        "not a chunk number of this campaign (0 … 2)",
    ),
}


@pytest.mark.parametrize("case", list(ENTRIES))
def test_a_bad_entry_is_refused_by_the_report_and_dropped_on_resume(
    tmp_path: Path, case: str
) -> None:
    change, key, reason = ENTRIES[case]
    victim = tmp_path / "victim.parquet"
    path = tmp_path / "c"
    complete(path)
    victim.write_bytes(_chunk(path, 1).read_bytes())  # a valid file outside: never read
    edit_manifest(path, change)
    assert report_refusal(path) == (
        f"campaign manifest '{path / 'manifest.json'}': chunk entry \"{key}\": {reason}"
    )
    finished, notes = resume(path)
    if key == "1":
        assert finished == {0, 2} and notes == [f"chunk 1: {reason}, recomputing"]
    else:
        assert finished == {0, 1, 2} and notes == [f"chunk entry {key!r}: {reason}, dropped"]
    doc = read_manifest(path)
    assert doc is not None and key not in doc["chunks"]
    assert victim.exists()


# --- a manifest that is not a campaign's: one line, for the report and for resume -------


MANIFESTS = {
    "chunks a list": (
        lambda d: d.update(chunks=[]),
        "`chunks` is not a table of chunk number to chunk",
    ),
    "no campaign": (lambda d: d.pop("campaign"), "no `campaign` (the campaign it holds)"),
    "bad campaign": (
        lambda d: d["campaign"].update(samples=0),
        "`campaign` is not a valid campaign: invalid value for `samples`: 0 (expected an "
        "integer >= 1)",
    ),
    "n_chunks 0": (
        lambda d: d.update(n_chunks=0),
        "`n_chunks` is 0 (expected 3 = ceil(samples 7 / chunk_size 3))",
    ),
    "n_chunks text": (
        lambda d: d.update(n_chunks="3"),
        '`n_chunks` is "3" (expected 3 = ceil(samples 7 / chunk_size 3))',
    ),
    "identity": (
        lambda d: d.update(identity=None),
        "`identity` is not a SHA-256 (64 hexadecimal digits)",
    ),
}


@pytest.mark.parametrize("case", list(MANIFESTS))
def test_a_manifest_that_is_not_a_campaigns_is_refused(tmp_path: Path, case: str) -> None:
    change, what = MANIFESTS[case]
    path = tmp_path / "c"
    complete(path)
    edit_manifest(path, change)
    before = (path / "manifest.json").read_bytes()
    expected = f"campaign manifest '{path / 'manifest.json'}': {what}"
    assert report_refusal(path) == expected
    with pytest.raises(OutputFolderError) as info:
        resume(path)
    assert str(info.value) == expected
    assert (path / "manifest.json").read_bytes() == before  # untouched


def test_status_and_rows_are_recomputed_from_the_data(tmp_path: Path) -> None:
    path = tmp_path / "c"
    complete(path)
    edit_manifest(path, lambda d: d.update(status="incomplete"))
    doc, cols = read_rows(path)
    assert doc["status"] == "complete" and len(cols["sample"]) == 14
    edit_manifest(path, lambda d: (d["chunks"].pop("2"), d.update(status="complete")))
    doc, _ = read_rows(path)
    assert doc["status"] == "incomplete"


def test_write_chunk_derives_the_sample_range(tmp_path: Path) -> None:
    folder = CampaignFolder(tmp_path / "c")
    folder.open(campaign(), resume=False)
    with pytest.raises(ValueError, match="chunk 1 starts at sample 3, not 4"):
        folder.write_chunk(1, 4, rows(4, 6))
    folder.write_chunk(2, 6, rows(6, 7))
    assert folder.manifest["chunks"]["2"]["samples"] == [6, 7]
