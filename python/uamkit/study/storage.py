"""A campaign's output folder: a Parquet dataset written chunk by chunk, and a manifest.

Layout of ``DIR``::

    DIR/manifest.json              kind "study"; status "incomplete" until the last chunk
    DIR/data/chunk-00000.parquet   the rows of chunk 0 (samples 0 … chunk_size-1)
    DIR/data/chunk-00001.parquet   …
    DIR/report/                    written by ``uamkit study report DIR``

Every file is written with :func:`uamkit.output.write_atomic`. After each finished
chunk its Parquet file is written, then the manifest (listing the chunk, its rows and
the SHA-256 of its file) is rewritten: the manifest is the truth. A chunk file the
manifest does not list (the process was killed between the two writes) is not part of
the dataset: a resumed run computes the chunk again and replaces the file, so no chunk
is ever counted twice. Only one process may write a campaign folder at a time.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import io
import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from uamkit.output import (
    MANIFEST,
    MANIFEST_VERSION,
    OutputFolderError,
    read_manifest,
    remove_stale_parts,
    write_atomic,
)
from uamkit.study.metrics import all_columns
from uamkit.study.spec import Campaign

__all__ = ["CampaignFolder", "KIND", "read_rows"]

#: ``kind`` of a campaign folder's manifest.
KIND = "study"
DATA = "data"
REPORT = "report"


def _chunk_name(index: int) -> str:
    return f"{DATA}/chunk-{index:05d}.parquet"


def _now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


def _param_type(values: list[Any]) -> Any:
    import pyarrow as pa

    if all(isinstance(v, bool) for v in values):
        return pa.bool_()
    if all(isinstance(v, int) and not isinstance(v, bool) for v in values):
        return pa.int64()
    if all(isinstance(v, float | int) and not isinstance(v, bool) for v in values):
        return pa.float64()
    return pa.string()


def _to_parquet(cols: Mapping[str, list[Any]], keys: list[str], meta: Mapping[str, str]) -> bytes:
    import pyarrow as pa
    import pyarrow.parquet as pq

    types: dict[str, Any] = {"sample": pa.int64(), "controller": pa.string()}
    types.update({k: _param_type(cols[k]) for k in keys})
    types.update({"error_type": pa.string(), "error": pa.string()})
    types.update({c: pa.float64() for c in all_columns()})
    arrays = [pa.array(cols[name], type=t) for name, t in types.items()]
    schema = pa.schema([pa.field(n, t) for n, t in types.items()], metadata=dict(meta))
    buf = io.BytesIO()
    pq.write_table(pa.Table.from_arrays(arrays, schema=schema), buf)
    return buf.getvalue()


class CampaignFolder:
    """The output folder of one campaign; see the module doc for the layout."""

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        self.manifest: dict[str, Any] = {}

    # --- opening ---------------------------------------------------------------------

    def _check_entries(self) -> None:
        allowed = {MANIFEST, DATA, REPORT}
        foreign = sorted(
            p.name
            for p in self.path.iterdir()
            if p.name not in allowed
            and not p.name.startswith(f".{REPORT}.")
            and not p.name.startswith(f".{MANIFEST}.")
        )
        data = self.path / DATA
        if data.is_dir():
            foreign += sorted(
                f"{DATA}/{p.name}"
                for p in data.iterdir()
                if not (p.name.startswith("chunk-") or p.name.startswith(".chunk-"))
            )
        if foreign:
            raise OutputFolderError(
                f"output folder '{self.path}' holds files uamkit did not write "
                f"({', '.join(foreign[:5])}); choose a new or empty folder, or remove them",
                path=str(self.path),
            )

    def open(self, campaign: Campaign, *, resume: bool) -> set[int]:
        """Prepares the folder for ``campaign``; returns the finished chunks (none for a
        new campaign). Raises :class:`OutputFolderError` for a file in the way, foreign
        files, a campaign folder without ``resume`` or a different campaign."""
        if self.path.exists() and not self.path.is_dir():
            raise OutputFolderError(
                f"output folder '{self.path}' exists and is not a folder", path=str(self.path)
            )
        if self.path.is_dir() and not self._fresh():
            doc = read_manifest(self.path)
            if doc is None or doc.get("kind") != KIND:
                self._check_entries()  # names the foreign files
                raise OutputFolderError(
                    f"output folder '{self.path}' is not a campaign folder (no study manifest); "
                    "choose a new or empty folder",
                    path=str(self.path),
                )
            self._check_entries()
            chunks = doc.get("chunks", {})
            if not resume:
                raise OutputFolderError(
                    f"output folder '{self.path}' holds a campaign ({doc.get('status')}, "
                    f"{len(chunks)} of {doc.get('n_chunks')} chunks); pass --resume to continue "
                    "it, or choose a new folder",
                    path=str(self.path),
                )
            if doc.get("identity") != campaign.identity():
                raise OutputFolderError(
                    f"output folder '{self.path}' holds a different campaign "
                    f"('{doc.get('campaign', {}).get('name')}': another scenario, controllers, "
                    "varied fields, samples, seed, method or chunk size); choose a new folder",
                    path=str(self.path),
                )
            # name, description, success criteria and report options may have changed
            # (they do not change the rows): the manifest records the campaign as resumed.
            doc["campaign"] = campaign.to_doc()
            self.manifest = doc
            self._write_manifest()
            self._remove_partials()
            return {int(k) for k in chunks}
        try:
            (self.path / DATA).mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutputFolderError(
                f"cannot create output folder '{self.path}': {exc.strerror or exc}",
                path=str(self.path),
            ) from exc
        n_chunks = -(-campaign.samples // campaign.chunk_size)
        self.manifest = {
            "uamkit_manifest": MANIFEST_VERSION,
            "kind": KIND,
            "status": "incomplete",
            "written": _now(),
            "identity": campaign.identity(),
            "campaign": campaign.to_doc(),
            "n_chunks": n_chunks,
            "chunks": {},
            "files": [],
        }
        self._write_manifest()
        return set()

    def _fresh(self) -> bool:
        """Empty, or only the empty ``data/`` of a run killed before its first manifest."""
        entries = list(self.path.iterdir())
        if not entries:
            return True
        data = self.path / DATA
        return [p.name for p in entries] == [DATA] and data.is_dir() and not any(data.iterdir())

    def _remove_partials(self) -> None:
        """Removes temporary chunk files of killed writers (``.chunk-….part-PID-…``)."""
        remove_stale_parts(self.path / DATA, "chunk-")

    # --- writing ---------------------------------------------------------------------

    def _write_manifest(self) -> None:
        self.manifest["written"] = _now()
        write_atomic(self.path / MANIFEST, json.dumps(self.manifest, indent=2) + "\n")

    def write_chunk(self, index: int, start: int, cols: Mapping[str, list[Any]]) -> None:
        """Writes chunk ``index`` (first sample ``start``), then the manifest listing it."""
        keys = list(self.manifest["campaign"]["vary"])
        meta = {"uamkit.study.identity": self.manifest["identity"], "uamkit.chunk": str(index)}
        data = _to_parquet(cols, keys, meta)
        name = _chunk_name(index)
        write_atomic(self.path / name, data)
        rows = len(cols["sample"])
        self.manifest["chunks"][str(index)] = {
            "file": name,
            "rows": rows,
            "samples": [
                start,
                start + rows // max(1, len(self.manifest["campaign"]["controllers"])),
            ],
            "sha256": hashlib.sha256(data).hexdigest(),
        }
        # listed in chunk order, whatever order they finished in (Dask)
        chunks = self.manifest["chunks"]
        self.manifest["chunks"] = {k: chunks[k] for k in sorted(chunks, key=int)}
        self.manifest["files"] = sorted(c["file"] for c in chunks.values())
        self._write_manifest()

    def finish(self) -> None:
        """Marks the campaign complete (every chunk is listed)."""
        if len(self.manifest["chunks"]) == self.manifest["n_chunks"]:
            self.manifest["status"] = "complete"
            self._write_manifest()


def read_rows(folder: str | os.PathLike[str]) -> tuple[dict[str, Any], dict[str, NDArray[Any]]]:
    """The manifest and the rows of a campaign folder (every chunk the manifest lists,
    in chunk order), as numpy columns. Raises :class:`OutputFolderError` if ``folder`` is
    not a campaign folder or a chunk file does not match its checksum."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    path = Path(folder)
    doc = read_manifest(path)
    if doc is None or doc.get("kind") != KIND:
        raise OutputFolderError(
            f"'{path}' is not a campaign folder (no manifest.json of kind 'study')",
            path=str(path),
        )
    tables = []
    for key in sorted(doc["chunks"], key=int):
        entry = doc["chunks"][key]
        data = (path / entry["file"]).read_bytes()
        if hashlib.sha256(data).hexdigest() != entry["sha256"]:
            raise OutputFolderError(
                f"chunk file '{path / entry['file']}' does not match its checksum in the manifest",
                path=str(path),
            )
        tables.append(pq.read_table(pa.BufferReader(data)))
    if not tables:
        raise OutputFolderError(f"campaign folder '{path}' has no finished chunk", path=str(path))
    table = pa.concat_tables(tables)
    cols: dict[str, NDArray[Any]] = {}
    for name in table.column_names:
        col = table.column(name)
        if pa.types.is_string(col.type):
            cols[name] = np.array(col.to_pylist(), dtype=object)
        else:
            cols[name] = col.to_numpy()
    return doc, cols
