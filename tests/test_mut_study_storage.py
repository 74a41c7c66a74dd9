"""A campaign folder, without simulations: file names, the manifest (every key), the
checksums, the chunk order, what resume keeps and removes, every refusal's message
(found by mutation testing)."""

from __future__ import annotations

import hashlib
import json
import re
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
from uamkit.study.storage import CampaignFolder, read_rows

WRITTEN = re.compile(r"^\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\+00:00$")


def campaign(**changes: Any) -> Campaign:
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


def rows(start: int, n: int, labels: tuple[str, ...] = ("proposed", "pid")) -> dict[str, Any]:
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
    c = campaign()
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
        f.open(campaign(samples=samples, chunk_size=size), resume=False)
        assert f.manifest["n_chunks"] == n
    # an empty folder, or one holding only the empty data/ of a killed run, is new
    (tmp_path / "empty").mkdir()
    assert CampaignFolder(tmp_path / "empty").open(c, resume=False) == set()
    (tmp_path / "killed" / "data").mkdir(parents=True)
    assert CampaignFolder(tmp_path / "killed").open(c, resume=True) == set()
    assert read_manifest(tmp_path / "killed") is not None


def test_chunks_are_written_then_listed_in_chunk_order(tmp_path: Path) -> None:
    c = campaign(samples=31, chunk_size=3)
    folder = CampaignFolder(tmp_path / "c")
    folder.open(c, resume=False)
    folder.write_chunk(10, 30, rows(30, 1))
    folder.write_chunk(2, 6, rows(6, 3))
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
    c = campaign(controllers=["pid"], samples=4, chunk_size=2)
    folder = CampaignFolder(tmp_path / "c")
    folder.open(c, resume=False)
    folder.write_chunk(0, 0, rows(0, 2, ("pid",)))
    folder.finish()
    assert read_manifest(tmp_path / "c")["status"] == "incomplete"  # type: ignore[index]
    assert folder.manifest["chunks"]["0"]["samples"] == [0, 2]
    folder.write_chunk(1, 2, rows(2, 2, ("pid",)))
    assert read_manifest(tmp_path / "c")["status"] == "incomplete"  # type: ignore[index]
    folder.finish()
    doc = read_manifest(tmp_path / "c")
    assert doc is not None and doc["status"] == "complete" and doc == folder.manifest
    _, cols = read_rows(tmp_path / "c")
    assert cols["error_type"].tolist() == [None, "DivergenceError", None, None]
    j = 0.001 * all_columns().index("thrust_rms")  # the value rows() gives sample 0
    assert np.isnan(cols["thrust_rms"][1]) and cols["thrust_rms"][0] == j


def test_resume_keeps_the_chunks_and_removes_partial_files(tmp_path: Path) -> None:
    c = campaign()
    path = tmp_path / "c"
    folder = CampaignFolder(path)
    folder.open(c, resume=False)
    folder.write_chunk(0, 0, rows(0, 3))
    folder.write_chunk(2, 6, rows(6, 1))
    before = read_manifest(path)
    assert before is not None
    # a killed writer's temporary chunk (a PID that is gone) and an unlisted chunk file
    stale = path / "data" / ".chunk-00001.parquet.part-999999999-abcd.parquet"
    stale.write_bytes(b"x")
    (path / "data" / "chunk-00001.parquet").write_bytes(b"not listed")
    (path / ".report.uamkit-staging-1-ab").mkdir()
    (path / ".manifest.json.part-1-ab.json").write_text("")
    renamed = campaign(name="renamed", description="now described")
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
    c = campaign()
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
    folder.write_chunk(1, 3, rows(3, 3))
    e = refused(camp, c)
    assert str(e) == (
        f"output folder '{camp}' holds a campaign (incomplete, 1 of 3 chunks); pass --resume "
        "to continue it, or choose a new folder"
    )
    e = refused(camp, campaign(samples=8), resume=True)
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
    folder.open(campaign(), resume=False)
    with pytest.raises(OutputFolderError) as e:
        read_rows(path)
    assert str(e.value) == f"campaign folder '{path}' has no finished chunk"
    assert e.value.path == str(path)
    folder.write_chunk(0, 0, rows(0, 3))
    chunk = path / "data" / "chunk-00000.parquet"
    data = chunk.read_bytes()
    chunk.write_bytes(data[:-1] + bytes([data[-1] ^ 1]))
    with pytest.raises(OutputFolderError) as e:
        read_rows(path)
    assert str(e.value) == f"chunk file '{chunk}': checksum mismatch"
    assert e.value.path == str(path)
