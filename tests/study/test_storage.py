"""A campaign folder's stored state is verified, never trusted (issue 28, findings 5-7):
every hand-edit of the manifest or a chunk is refused by the report with one line naming
the file, and recomputed (or dropped) by a resume with one notice line per chunk;
nothing outside the folder is ever read.

A campaign folder, without simulations: file names, the manifest (every key), the
checksums, the chunk order, what resume keeps and removes, every refusal's message
(found by mutation testing).
"""

from __future__ import annotations

import hashlib
import json
import pickle
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from uamkit.output import OutputFolderError, read_manifest
from uamkit.runs.metrics import all_columns
from uamkit.study import storage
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


WRITTEN = re.compile(r"^\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\+00:00$")


def campaign_study_storage(**changes: Any) -> Campaign:
    doc: dict[str, Any] = {
        "name": "store",
        "scenario": "hover",
        "controllers": ["proposed", "pid"],
        "samples": 7,
        "chunk_size": 3,
        "vary": {
            "payload.mass": {"distribution": "uniform", "low": 0.0, "high": 1.0},
            "plant.thrust_line": {"distribution": "choice", "values": ["a", "b"]},
        },
    }
    doc.update(changes)
    return parse(doc)


def rows_study_storage(
    start: int, n: int, labels: tuple[str, ...] = ("proposed", "pid")
) -> dict[str, Any]:
    cols: dict[str, list[Any]] = {
        k: []
        for k in ["sample", "controller", "payload.mass", "plant.thrust_line", "error_type"]
        + ["error", *all_columns()]
    }
    for s in range(start, start + n):
        for label in labels:
            cols["sample"].append(s)
            cols["controller"].append(label)
            cols["payload.mass"].append(0.125 * s)
            cols["plant.thrust_line"].append("ab"[s % 2])
            failed = label == "pid" and s == 1
            cols["error_type"].append("DivergenceError" if failed else None)
            cols["error"].append("diverged" if failed else None)
            for j, c in enumerate(all_columns()):
                cols[c].append(float("nan") if failed else s + 0.001 * j)
    return cols


def refused(path: Path, c: Campaign, resume: bool = False) -> OutputFolderError:
    with pytest.raises(OutputFolderError) as e:
        CampaignFolder(path).open(c, resume=resume)
    assert e.value.path == str(path)
    return e.value


def test_names_and_times() -> None:
    assert (storage.KIND, storage.DATA, storage.REPORT) == ("study", "data", "report")
    assert storage._chunk_name(7) == "data/chunk-00007.parquet"
    assert storage._chunk_name(123456) == "data/chunk-123456.parquet"
    assert WRITTEN.match(storage._now())


def test_parameter_column_types() -> None:
    assert storage._param_type([True, False]) == pa.bool_()
    assert storage._param_type([1, 2]) == pa.int64()
    assert storage._param_type([1, 2.5]) == pa.float64()
    assert storage._param_type([2.5]) == pa.float64()
    assert storage._param_type([True, 1]) == pa.string()
    assert storage._param_type([True, 1.5]) == pa.string()
    assert storage._param_type(["a"]) == pa.string()


def test_a_new_folder_and_its_manifest(tmp_path: Path) -> None:
    c = campaign_study_storage()
    folder = CampaignFolder(tmp_path / "new" / "c")
    assert folder.open(c, resume=False) == set()
    doc = read_manifest(tmp_path / "new" / "c")
    assert doc is not None and doc == folder.manifest
    assert list(doc) == [
        "uamkit_manifest",
        "kind",
        "status",
        "written",
        "identity",
        "campaign",
        "n_chunks",
        "chunks",
        "files",
    ]
    assert (doc["uamkit_manifest"], doc["kind"], doc["status"]) == (1, "study", "incomplete")
    assert WRITTEN.match(doc["written"])
    assert doc["identity"] == c.identity() and doc["campaign"] == c.to_doc()
    assert (doc["n_chunks"], doc["chunks"], doc["files"]) == (3, {}, [])  # ceil(7 / 3)
    assert sorted(p.name for p in (tmp_path / "new" / "c").iterdir()) == ["data", "manifest.json"]
    assert list((tmp_path / "new" / "c" / "data").iterdir()) == []
    for samples, size, n in ((6, 3, 2), (1, 25, 1), (25, 25, 1), (26, 25, 2)):
        f = CampaignFolder(tmp_path / f"n{samples}-{size}")
        f.open(campaign_study_storage(samples=samples, chunk_size=size), resume=False)
        assert f.manifest["n_chunks"] == n
    # an empty folder, or one holding only the empty data/ of a killed run, is new
    (tmp_path / "empty").mkdir()
    assert CampaignFolder(tmp_path / "empty").open(c, resume=False) == set()
    (tmp_path / "killed" / "data").mkdir(parents=True)
    assert CampaignFolder(tmp_path / "killed").open(c, resume=True) == set()
    assert read_manifest(tmp_path / "killed") is not None


def test_chunks_are_written_then_listed_in_chunk_order(tmp_path: Path) -> None:
    c = campaign_study_storage(samples=31, chunk_size=3)
    folder = CampaignFolder(tmp_path / "c")
    folder.open(c, resume=False)
    folder.write_chunk(10, 30, rows_study_storage(30, 1))
    folder.write_chunk(2, 6, rows_study_storage(6, 3))
    doc = read_manifest(tmp_path / "c")
    assert doc is not None and doc == folder.manifest
    assert list(doc["chunks"]) == ["2", "10"]  # by number, not as text
    assert doc["files"] == ["data/chunk-00002.parquet", "data/chunk-00010.parquet"]
    data = (tmp_path / "c" / "data" / "chunk-00002.parquet").read_bytes()
    assert doc["chunks"]["2"] == {
        "file": "data/chunk-00002.parquet",
        "rows": 6,
        "samples": [6, 9],
        "sha256": hashlib.sha256(data).hexdigest(),
    }
    assert doc["chunks"]["10"]["samples"] == [30, 31] and doc["chunks"]["10"]["rows"] == 2
    assert doc["status"] == "incomplete"
    table = pq.read_table(tmp_path / "c" / "data" / "chunk-00002.parquet")
    assert table.column_names == [
        "sample",
        "controller",
        "payload.mass",
        "plant.thrust_line",
        "error_type",
        "error",
        *all_columns(),
    ]
    types = dict(zip(table.column_names, table.schema.types, strict=True))
    assert (types["sample"], types["controller"]) == (pa.int64(), pa.string())
    assert (types["payload.mass"], types["plant.thrust_line"]) == (pa.float64(), pa.string())
    assert (types["error_type"], types["error"]) == (pa.string(), pa.string())
    assert {types[k] for k in all_columns()} == {pa.float64()}
    meta = table.schema.metadata
    assert meta[b"uamkit.study.identity"] == c.identity().encode()
    assert meta[b"uamkit.chunk"] == b"2"
    # rows are read in chunk order, every column as numpy
    doc2, cols = read_rows(tmp_path / "c")
    assert doc2 == doc
    assert cols["sample"].tolist() == [6, 6, 7, 7, 8, 8, 30, 30]
    assert cols["sample"].dtype == np.int64
    assert cols["controller"].dtype == object and cols["error"].dtype == object
    assert cols["controller"].tolist() == ["proposed", "pid"] * 4
    assert cols["plant.thrust_line"].tolist() == ["a", "a", "b", "b", "a", "a", "a", "a"]
    assert cols["error_type"].tolist() == [None] * 8
    assert cols["payload.mass"].dtype == np.float64
    j = 0.001 * all_columns().index("thrust_rms")
    assert cols["thrust_rms"].tolist() == [s + j for s in (6, 6, 7, 7, 8, 8, 30, 30)]


def test_one_controller_chunks_and_finish(tmp_path: Path) -> None:
    c = campaign_study_storage(controllers=["pid"], samples=4, chunk_size=2)
    folder = CampaignFolder(tmp_path / "c")
    folder.open(c, resume=False)
    folder.write_chunk(0, 0, rows_study_storage(0, 2, ("pid",)))
    folder.finish()
    assert read_manifest(tmp_path / "c")["status"] == "incomplete"  # type: ignore[index]
    assert folder.manifest["chunks"]["0"]["samples"] == [0, 2]
    folder.write_chunk(1, 2, rows_study_storage(2, 2, ("pid",)))
    assert read_manifest(tmp_path / "c")["status"] == "incomplete"  # type: ignore[index]
    folder.finish()
    doc = read_manifest(tmp_path / "c")
    assert doc is not None and doc["status"] == "complete" and doc == folder.manifest
    _, cols = read_rows(tmp_path / "c")
    assert cols["error_type"].tolist() == [None, "DivergenceError", None, None]
    j = 0.001 * all_columns().index("thrust_rms")  # the value rows() gives sample 0
    assert np.isnan(cols["thrust_rms"][1]) and cols["thrust_rms"][0] == j


def test_resume_keeps_the_chunks_and_removes_partial_files(tmp_path: Path) -> None:
    c = campaign_study_storage()
    path = tmp_path / "c"
    folder = CampaignFolder(path)
    folder.open(c, resume=False)
    folder.write_chunk(0, 0, rows_study_storage(0, 3))
    folder.write_chunk(2, 6, rows_study_storage(6, 1))
    before = read_manifest(path)
    assert before is not None
    # a killed writer's temporary chunk (a PID that is gone) and an unlisted chunk file
    stale = path / "data" / ".chunk-00001.parquet.part-999999999-abcd.parquet"
    stale.write_bytes(b"x")
    (path / "data" / "chunk-00001.parquet").write_bytes(b"not listed")
    (path / ".report.uamkit-staging-1-ab").mkdir()
    (path / ".manifest.json.part-1-ab.json").write_text("")
    renamed = campaign_study_storage(name="renamed", description="now described")
    again = CampaignFolder(path)
    assert again.open(renamed, resume=True) == {0, 2}
    assert not stale.exists()
    doc = read_manifest(path)
    assert doc is not None and doc == again.manifest
    assert doc["campaign"] == renamed.to_doc() and doc["campaign"]["name"] == "renamed"
    assert doc["chunks"] == before["chunks"] and doc["identity"] == before["identity"]
    # the unlisted chunk is not part of the dataset
    _, cols = read_rows(path)
    assert cols["sample"].tolist() == [0, 0, 1, 1, 2, 2, 6, 6]


def test_refusals_name_the_folder_and_why(tmp_path: Path) -> None:
    c = campaign_study_storage()
    (tmp_path / "file").write_text("x")
    e = refused(tmp_path / "file", c)
    assert str(e) == f"output folder '{tmp_path / 'file'}' exists and is not a folder"
    e = refused(tmp_path / "file" / "sub", c)
    assert str(e) == f"cannot create output folder '{tmp_path / 'file' / 'sub'}': Not a directory"
    # foreign files, the first five by name, data/ files included
    mine = tmp_path / "mine"
    (mine / "data").mkdir(parents=True)
    for name in ("g", "f", "e", "d", "c", "b"):
        (mine / name).write_text("")
    (mine / "data" / "notes").write_text("")
    e = refused(mine, c)
    assert str(e) == (
        f"output folder '{mine}' holds files uamkit did not write (b, c, d, e, f); choose a "
        "new or empty folder, or remove them"
    )
    only_data = tmp_path / "only-data"
    (only_data / "data").mkdir(parents=True)
    (only_data / "data" / "notes").write_text("")
    e = refused(only_data, c)
    assert "holds files uamkit did not write (data/notes);" in str(e)
    # uamkit's own names, but no study manifest
    other = tmp_path / "other"
    (other / "data").mkdir(parents=True)
    (other / "data" / "chunk-00000.parquet").write_bytes(b"")
    (other / "manifest.json").write_text(json.dumps({"kind": "sweep"}))
    e = refused(other, c, resume=True)
    assert str(e) == (  # issue 28: the refusal names both kinds
        f"output folder '{other}' holds a sweep result ('uamkit sweep'), not a campaign "
        "('uamkit study run'): a folder of kind 'sweep' is never replaced by one of kind "
        "'study'; choose a new or empty folder"
    )
    (other / "manifest.json").unlink()
    assert "is not a campaign folder (no study manifest)" in str(refused(other, c, resume=True))
    # a campaign folder: resume needed, the same campaign needed, no foreign files
    camp = tmp_path / "camp"
    folder = CampaignFolder(camp)
    folder.open(c, resume=False)
    folder.write_chunk(1, 3, rows_study_storage(3, 3))
    e = refused(camp, c)
    assert str(e) == (
        f"output folder '{camp}' holds a campaign (incomplete, 1 of 3 chunks); pass --resume "
        "to continue it, or choose a new folder"
    )
    e = refused(camp, campaign_study_storage(samples=8), resume=True)
    assert str(e) == (  # issue 28: the refusal names the field that differs
        f"output folder '{camp}' holds a different campaign ('store'): its `samples` "
        "(stored 7, now 8) differs; choose a new folder"
    )
    (camp / "data" / "extra.csv").write_text("")
    e = refused(camp, c, resume=True)
    assert "holds files uamkit did not write (data/extra.csv)" in str(e)
    assert read_manifest(camp) == folder.manifest  # untouched by the refusals


def test_read_rows_refusals(tmp_path: Path) -> None:
    with pytest.raises(OutputFolderError) as e:
        read_rows(tmp_path)
    assert (
        str(e.value) == f"'{tmp_path}' is not a campaign folder (no manifest.json of kind 'study')"
    )
    assert e.value.path == str(tmp_path)
    (tmp_path / "manifest.json").write_text(json.dumps({"kind": "run"}))
    with pytest.raises(OutputFolderError, match="is not a campaign folder"):
        read_rows(tmp_path)
    path = tmp_path / "c"
    folder = CampaignFolder(path)
    folder.open(campaign_study_storage(), resume=False)
    with pytest.raises(OutputFolderError) as e:
        read_rows(path)
    assert str(e.value) == f"campaign folder '{path}' has no finished chunk"
    assert e.value.path == str(path)
    folder.write_chunk(0, 0, rows_study_storage(0, 3))
    chunk = path / "data" / "chunk-00000.parquet"
    data = chunk.read_bytes()
    chunk.write_bytes(data[:-1] + bytes([data[-1] ^ 1]))
    with pytest.raises(OutputFolderError) as e:
        read_rows(path)
    assert str(e.value) == f"chunk file '{chunk}': checksum mismatch"
    assert e.value.path == str(path)
