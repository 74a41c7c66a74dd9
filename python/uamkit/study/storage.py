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
is ever counted twice. Only one process may write a campaign folder at a time: ``run``
holds its writer lock (:func:`uamkit.output.writer_lock`).

Nothing read back is trusted (:func:`check_manifest`, :func:`check_chunk`): the
manifest must describe a valid campaign whose ``n_chunks`` is ``ceil(samples /
chunk_size)``; a chunk entry's key must be one of its chunk numbers and its file name,
sample range and row count are derived from that number and the data (a manifest never
names a file outside ``data/``); the file must be a regular file with the checksum, be
Parquet with the campaign's columns and this chunk's metadata, and hold only this
chunk's samples, each controller at most once per sample. A resumed run recomputes
every chunk that fails a check (one notice line each, ``chunk 3: checksum mismatch,
recomputing``); the report refuses such a folder with one line naming the file.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import hashlib
import io
import json
import os
import stat
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from uamkit.output import (
    MANIFEST,
    MANIFEST_VERSION,
    OutputFolderError,
    check_kind,
    folder_kind,
    read_manifest,
    remove_stale_parts,
    write_atomic,
    write_manifest,
    writer_lock,
)
from uamkit.runs.metrics import all_columns
from uamkit.study.spec import IDENTITY_FIELDS, Campaign, CampaignError, difference, parse

__all__ = ["CampaignFolder", "ChunkError", "KIND", "check_chunk", "check_manifest", "read_rows"]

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


def chunk_range(campaign: Campaign, index: int) -> tuple[int, int]:
    """The samples ``[start, end)`` of chunk ``index``."""
    start = index * campaign.chunk_size
    return start, min(campaign.samples, start + campaign.chunk_size)


def n_chunks(campaign: Campaign) -> int:
    """How many chunks ``campaign`` has: ``ceil(samples / chunk_size)``."""
    return -(-campaign.samples // campaign.chunk_size)


class ChunkError(OutputFolderError):
    """A listed chunk that fails a check: ``path`` the campaign folder, ``file`` the
    file that is wrong (the chunk file, or ``manifest.json`` for a bad entry), ``key``
    (the manifest's key), ``index`` (``None`` for a key that is not a chunk number),
    ``reason`` (a few words, e.g. ``"checksum mismatch"``)."""

    def __init__(
        self, message: str, *, path: str, file: str, key: str, index: int | None, reason: str
    ) -> None:
        super().__init__(message, path=path)
        self.file = file
        self.key = key
        self.index = index
        self.reason = reason

    def __reduce__(self) -> tuple[Any, ...]:
        fields = (str(self), self.path, self.file, self.key, self.index, self.reason)
        return (_rebuild_chunk, fields)


def _rebuild_chunk(
    message: str, path: str | None, file: str, key: str, index: int | None, reason: str
) -> ChunkError:
    return ChunkError(message, path=path or "", file=file, key=key, index=index, reason=reason)


def _manifest_error(folder: Path, what: str) -> OutputFolderError:
    return OutputFolderError(f"campaign manifest '{folder / MANIFEST}': {what}", path=str(folder))


def check_manifest(folder: str | os.PathLike[str], doc: Any) -> Campaign:
    """The campaign of the manifest ``doc`` of campaign folder ``folder``; raises
    :class:`OutputFolderError` naming ``manifest.json`` and the field when the manifest
    is not a campaign's (see the module doc; the chunk entries are checked by
    :func:`check_entry`)."""
    path = Path(folder)
    if not isinstance(doc, dict):
        raise _manifest_error(path, "not a JSON object")
    if doc.get("kind") != KIND:
        raise _manifest_error(path, f'`kind` is {json.dumps(doc.get("kind"))}, not "{KIND}"')
    if "campaign" not in doc:
        raise _manifest_error(path, "no `campaign` (the campaign it holds)")
    try:
        campaign = parse(doc["campaign"])
    except CampaignError as exc:
        raise _manifest_error(path, f"`campaign` is not a valid campaign: {exc}") from exc
    identity = doc.get("identity")
    if not isinstance(identity, str) or len(identity) != 64:
        raise _manifest_error(path, "`identity` is not a SHA-256 (64 hexadecimal digits)")
    expected = n_chunks(campaign)
    count = doc.get("n_chunks")
    if type(count) is not int or count != expected:
        raise _manifest_error(
            path,
            f"`n_chunks` is {json.dumps(count)} (expected {expected} = ceil(samples "
            f"{campaign.samples} / chunk_size {campaign.chunk_size}))",
        )
    if not isinstance(doc.get("chunks"), dict):
        raise _manifest_error(path, "`chunks` is not a table of chunk number to chunk")
    return campaign


def _bad_entry(folder: Path, key: str, index: int | None, reason: str) -> ChunkError:
    path = folder / MANIFEST
    return ChunkError(
        f"campaign manifest '{path}': chunk entry {json.dumps(key)}: {reason}",
        path=str(folder),
        file=str(path),
        key=key,
        index=index,
        reason=reason,
    )


def check_entry(folder: str | os.PathLike[str], campaign: Campaign, key: str, entry: Any) -> int:
    """The chunk number of the manifest's entry ``key`` → ``entry``; raises
    :class:`ChunkError` when the key is not one of the campaign's chunk numbers (in the
    canonical form ``"3"``), or the entry's ``file`` is not the name derived from it
    (``data/chunk-00003.parquet``), its ``samples`` not the chunk's range, its ``sha256``
    not a SHA-256, its ``rows`` not a count or it has other keys."""
    path = Path(folder)
    count = n_chunks(campaign)
    if not (key.isdigit() and key.isascii() and str(int(key)) == key and int(key) < count):
        raise _bad_entry(path, key, None, f"not a chunk number of this campaign (0 … {count - 1})")
    index = int(key)
    if not isinstance(entry, dict) or set(entry) != {"file", "rows", "samples", "sha256"}:
        raise _bad_entry(path, key, index, "not a table of file, rows, samples and sha256")
    name = _chunk_name(index)
    if entry["file"] != name:
        raise _bad_entry(path, key, index, f"file {json.dumps(entry['file'])} is not '{name}'")
    span = list(chunk_range(campaign, index))
    if entry["samples"] != span or not all(type(v) is int for v in entry["samples"]):
        shown = json.dumps(entry["samples"])
        raise _bad_entry(path, key, index, f"samples {shown} are not the chunk's {span}")
    sha = entry["sha256"]
    if not isinstance(sha, str) or len(sha) != 64 or any(c not in "0123456789abcdef" for c in sha):
        raise _bad_entry(path, key, index, "sha256 is not a SHA-256 (64 hexadecimal digits)")
    rows = entry["rows"]
    if type(rows) is not int or not 1 <= rows <= (span[1] - span[0]) * len(campaign.controllers):
        raise _bad_entry(path, key, index, f"rows {json.dumps(rows)} is not a row count")
    return index


def _expected_columns(campaign: Campaign) -> list[str]:
    return ["sample", "controller", *campaign.keys, "error_type", "error", *all_columns()]


def check_chunk(
    folder: str | os.PathLike[str],
    campaign: Campaign,
    identity: str,
    index: int,
    entry: Mapping[str, Any],
) -> Any:
    """The rows of chunk ``index`` (a ``pyarrow.Table``) after every check of the module
    doc (the entry itself: :func:`check_entry`); raises :class:`ChunkError` naming the
    file and why (``reason``: ``"missing"``, ``"checksum mismatch"``, ``"not a Parquet
    file"``, …). Reads only ``folder/data/chunk-NNNNN.parquet``, a regular file."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    path = Path(folder) / _chunk_name(index)

    def bad(reason: str) -> ChunkError:
        return ChunkError(
            f"chunk file '{path}': {reason}",
            path=str(folder),
            file=str(path),
            key=str(index),
            index=index,
            reason=reason,
        )

    try:
        info = os.lstat(path)
        if not stat.S_ISREG(info.st_mode):
            raise bad("not a regular file")
        data = path.read_bytes()
    except FileNotFoundError:
        raise bad("missing") from None
    except OSError as exc:
        raise bad(f"unreadable ({exc.strerror or exc})") from exc
    if hashlib.sha256(data).hexdigest() != entry["sha256"]:
        raise bad("checksum mismatch")
    try:
        table = pq.read_table(pa.BufferReader(data))
    except (pa.ArrowException, OSError, ValueError):
        raise bad("not a Parquet file") from None
    meta = table.schema.metadata or {}
    if meta.get(b"uamkit.study.identity") != identity.encode():
        raise bad("rows of another campaign (its identity differs)")
    if meta.get(b"uamkit.chunk") != str(index).encode():
        raise bad(f"the rows of another chunk (not chunk {index})")
    expected = _expected_columns(campaign)
    if table.column_names != expected:
        raise bad(f"columns {table.column_names[:4]}… are not the campaign's")
    types = {
        "sample": pa.int64(),
        "controller": pa.string(),
        "error_type": pa.string(),
        "error": pa.string(),
        **{c: pa.float64() for c in all_columns()},
    }
    for name, t in types.items():
        if table.schema.field(name).type != t:
            raise bad(f"column `{name}` is {table.schema.field(name).type}, not {t}")
    if table.num_rows != entry["rows"]:
        raise bad(f"{table.num_rows} rows, the manifest says {entry['rows']}")
    start, end = chunk_range(campaign, index)
    samples = table.column("sample").to_pylist()
    labels = table.column("controller").to_pylist()
    pairs = set(zip(samples, labels, strict=True))
    if (
        len(pairs) != len(samples)
        or not all(s is not None and start <= s < end for s in samples)
        or not set(labels) <= set(campaign.labels)
    ):
        raise bad(f"rows that are not chunk {index}'s (samples {start} … {end - 1}, once each)")
    return table


def _rows_fields(campaign: Campaign) -> dict[str, Any]:
    """The fields of ``campaign.to_doc()`` that determine the rows."""
    doc = campaign.to_doc()
    return {k: doc[k] for k in IDENTITY_FIELDS}


class CampaignFolder:
    """The output folder of one campaign; see the module doc for the layout."""

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        self.manifest: dict[str, Any] = {}

    def lock(self) -> contextlib.AbstractContextManager[Path]:
        """The folder's writer lock (:func:`uamkit.output.writer_lock`), held by
        :func:`uamkit.study.run` from before :meth:`open` to the end."""
        return writer_lock(self.path)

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

    def open(
        self,
        campaign: Campaign,
        *,
        resume: bool,
        notice: Callable[[str], None] | None = None,
    ) -> set[int]:
        """Prepares the folder for ``campaign``; returns the finished chunks (none for a
        new campaign). Raises :class:`OutputFolderError` for a file in the way, foreign
        files, a folder of another kind, a campaign folder without ``resume``, a
        different campaign or a manifest that is not a campaign's. On resume every
        listed chunk is checked (:func:`check_entry`, :func:`check_chunk`); a bad one is
        dropped from the manifest, to be computed again, with a ``notice`` line
        (``chunk 3: checksum mismatch, recomputing``)."""
        try:
            return self._open(campaign, resume, notice or (lambda _line: None))
        except OutputFolderError:
            raise
        except OSError as exc:  # unreadable, a name too long, …
            raise OutputFolderError(
                f"cannot use output folder '{self.path}': {exc.strerror or exc}",
                path=str(self.path),
            ) from exc

    def _open(self, campaign: Campaign, resume: bool, notice: Callable[[str], None]) -> set[int]:
        if self.path.exists() and not self.path.is_dir():
            raise OutputFolderError(
                f"output folder '{self.path}' exists and is not a folder", path=str(self.path)
            )
        if self.path.is_dir() and not self._fresh():
            doc = read_manifest(self.path)
            if doc is None or doc.get("kind") != KIND:
                if folder_kind(self.path) is not None:
                    check_kind(self.path, KIND)  # a folder of another kind: names both
                self._check_entries()  # names the foreign files
                raise OutputFolderError(
                    f"output folder '{self.path}' is not a campaign folder (no study manifest); "
                    "choose a new or empty folder",
                    path=str(self.path),
                )
            self._check_entries()
            stored = check_manifest(self.path, doc)
            chunks = doc["chunks"]
            if not resume:
                raise OutputFolderError(
                    f"output folder '{self.path}' holds a campaign ({doc.get('status')}, "
                    f"{len(chunks)} of {doc.get('n_chunks')} chunks); pass --resume to continue "
                    "it, or choose a new folder",
                    path=str(self.path),
                )
            self._check_identity(doc, stored, campaign)
            # name, description, success criteria and report options may have changed
            # (they do not change the rows): the manifest records the campaign as resumed,
            # with the stored form of what determines the rows (``50`` stays ``50`` when
            # resumed with ``50.0``), so that it still matches the stored identity.
            doc["campaign"] = {**campaign.to_doc(), **_rows_fields(stored)}
            doc["chunks"] = dict(self._verified(stored, doc, notice))
            doc["files"] = sorted(c["file"] for c in doc["chunks"].values())
            if len(doc["chunks"]) < doc["n_chunks"]:
                doc["status"] = "incomplete"
            self.manifest = doc
            self._write_manifest()
            self._remove_partials()
            return {int(k) for k in doc["chunks"]}
        try:
            (self.path / DATA).mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutputFolderError(
                f"cannot create output folder '{self.path}': {exc.strerror or exc}",
                path=str(self.path),
            ) from exc
        self.manifest = {
            "uamkit_manifest": MANIFEST_VERSION,
            "kind": KIND,
            "status": "incomplete",
            "written": _now(),
            "identity": campaign.identity(),
            "campaign": campaign.to_doc(),
            "n_chunks": n_chunks(campaign),
            "chunks": {},
            "files": [],
        }
        self._write_manifest()
        return set()

    def _check_identity(self, doc: Mapping[str, Any], stored: Campaign, now: Campaign) -> None:
        """Refuses ``now`` unless it gives the rows of the stored campaign, compared by
        meaning (:func:`uamkit.study.spec.difference`); the refusal names the field."""
        if doc["identity"] == now.identity():
            return
        where = f"output folder '{self.path}' holds a different campaign ('{stored.name}')"
        changed = difference(stored, now)
        if changed is not None:
            raise OutputFolderError(
                f"{where}: its {changed} differs; choose a new folder", path=str(self.path)
            )
        if stored.identity() != doc["identity"]:
            what = (
                f"the scenario file '{stored.scenario}' changed since it began"
                if stored.scenario_source()[0] == "toml"
                else "its recorded identity does not match its campaign (an edited manifest)"
            )
            raise OutputFolderError(f"{where}: {what}; choose a new folder", path=str(self.path))
        # the same rows by meaning (e.g. ``duration = 50`` then ``50.0``): the stored
        # identity stays, the chunks' metadata records it

    def _verified(
        self, campaign: Campaign, doc: Mapping[str, Any], notice: Callable[[str], None]
    ) -> Iterator[tuple[str, dict[str, Any]]]:
        """The manifest's chunk entries that pass every check, in chunk order; a notice
        for each one that does not (it is computed again)."""
        good: dict[int, dict[str, Any]] = {}
        for key, entry in doc["chunks"].items():
            try:
                index = check_entry(self.path, campaign, key, entry)
                check_chunk(self.path, campaign, doc["identity"], index, entry)
            except ChunkError as exc:
                label = f"chunk {exc.index}" if exc.index is not None else f"chunk entry {key!r}"
                again = "recomputing" if exc.index is not None else "dropped"
                notice(f"{label}: {exc.reason}, {again}")
                continue
            good[index] = dict(entry)
        for index in sorted(good):
            yield str(index), good[index]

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
        write_manifest(self.path, self.manifest)

    def write_chunk(self, index: int, start: int, cols: Mapping[str, list[Any]]) -> None:
        """Writes chunk ``index`` (first sample ``start``), then the manifest listing it
        (its sample range derived from ``index``, its rows counted in ``cols``)."""
        campaign = self.manifest["campaign"]
        size, samples = int(campaign["chunk_size"]), int(campaign["samples"])
        if start != index * size:
            raise ValueError(f"chunk {index} starts at sample {index * size}, not {start}")
        keys = list(campaign["vary"])
        meta = {"uamkit.study.identity": self.manifest["identity"], "uamkit.chunk": str(index)}
        data = _to_parquet(cols, keys, meta)
        name = _chunk_name(index)
        write_atomic(self.path / name, data)
        self.manifest["chunks"][str(index)] = {
            "file": name,
            "rows": len(cols["sample"]),
            "samples": [start, min(samples, start + size)],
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

    def rows(self) -> int:
        """The rows of the listed chunks (each verified on resume or counted when written)."""
        return sum(int(c["rows"]) for c in self.manifest["chunks"].values())


def read_rows(folder: str | os.PathLike[str]) -> tuple[dict[str, Any], dict[str, NDArray[Any]]]:
    """The manifest and the rows of a campaign folder (every chunk the manifest lists,
    in chunk order), as numpy columns. Every chunk is checked (:func:`check_entry`,
    :func:`check_chunk`); the manifest's ``status`` is recomputed (``complete`` when
    every chunk is listed). Raises :class:`OutputFolderError` (one line naming the file)
    if ``folder`` is not a campaign folder, its manifest is not a campaign's, or a chunk
    fails a check."""
    import pyarrow as pa

    path = Path(folder)
    doc = read_manifest(path)
    if doc is None or doc.get("kind") != KIND:
        raise OutputFolderError(
            f"'{path}' is not a campaign folder (no manifest.json of kind 'study')",
            path=str(path),
        )
    campaign = check_manifest(path, doc)
    tables = {}
    for key, entry in doc["chunks"].items():
        index = check_entry(path, campaign, key, entry)
        tables[index] = check_chunk(path, campaign, doc["identity"], index, entry)
    if not tables:
        raise OutputFolderError(f"campaign folder '{path}' has no finished chunk", path=str(path))
    doc["status"] = "complete" if len(tables) == doc["n_chunks"] else "incomplete"
    try:
        table = pa.concat_tables([tables[k] for k in sorted(tables)])
    except pa.ArrowException as exc:  # a varied field's type differs between chunks
        raise OutputFolderError(
            f"campaign folder '{path}': its chunks do not share one schema ({exc})",
            path=str(path),
        ) from None
    cols: dict[str, NDArray[Any]] = {}
    for name in table.column_names:
        col = table.column(name)
        if pa.types.is_string(col.type):
            cols[name] = np.array(col.to_pylist(), dtype=object)
        else:
            cols[name] = col.to_numpy()
    return doc, cols
