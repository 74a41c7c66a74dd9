"""Writing results so that an interruption never leaves a folder that lies.

Two rules, used by every command that writes (``run``, ``sweep``, ``reproduce``,
``study``, ``animate``):

- **One file**: :func:`write_atomic` writes into a hidden temporary sibling, flushes it
  to disk and renames it over the target. A reader sees the old file or the new one,
  never a truncated one; a failure (full disk, Ctrl-C) removes the temporary file and
  leaves the old file as it was.
- **A result folder**: :func:`staged_folder` hands out a hidden staging sibling of the
  folder; everything is written there; only when the block finishes without an error is
  :data:`MANIFEST` written into it and the staging folder swapped in place of the old
  one. On any failure (an exception, ``KeyboardInterrupt``, a full disk) the staging
  folder is removed and the previous result stays intact. A folder without a
  ``manifest.json`` is not a uamkit result; a folder whose manifest says
  ``"status": "diverged"`` holds the partial log of a run that diverged.

The swap is two renames (old → hidden, staging → final): a power cut between them
leaves the previous result under ``.NAME.uamkit-old-*`` beside an absent folder, never
a mixed one. Staging folders of killed processes (SIGKILL) are removed by the next
write to the same folder.

A folder that holds files uamkit did not write (no manifest, or files the manifest does
not list) is never replaced: :class:`OutputFolderError` names the files.

>>> import tempfile, pathlib
>>> root = pathlib.Path(tempfile.mkdtemp())
>>> with staged_folder(root / "run", kind="run") as tmp:
...     _ = (tmp / "log.csv").write_text("t\\n0\\n")
>>> sorted(p.name for p in (root / "run").iterdir())
['log.csv', 'manifest.json']
>>> read_manifest(root / "run")["status"]
'complete'
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import json
import os
import secrets
import shutil
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

from uamkit.errors import UamkitError

__all__ = [
    "MANIFEST",
    "OutputFolderError",
    "atomic_path",
    "check_replaceable",
    "read_manifest",
    "remove_stale_parts",
    "staged_folder",
    "write_atomic",
]

#: Name of the file written last into every result folder.
MANIFEST = "manifest.json"
#: Format version of :data:`MANIFEST`.
MANIFEST_VERSION = 1
_STAGING = ".uamkit-staging-"
_OLD = ".uamkit-old-"


class OutputFolderError(UamkitError):
    """An output path that cannot hold a uamkit result (``path`` and ``reason``)."""

    def __init__(self, message: str, *, path: str | None = None) -> None:
        super().__init__(message)
        self.path = path

    def __reduce__(self) -> tuple[Any, ...]:
        return (_rebuild, (str(self), self.path))


def _rebuild(message: str, path: str | None) -> OutputFolderError:
    return OutputFolderError(message, path=path)


def _tmp_sibling(path: Path, tag: str) -> Path:
    return path.with_name(f".{path.name}{tag}{os.getpid()}-{secrets.token_hex(4)}")


def _fsync_dir(folder: Path) -> None:
    with contextlib.suppress(OSError):  # not every file system syncs directories
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _fsync_file(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yields a hidden temporary sibling of ``path`` for a writer that wants a file name
    (``numpy.savetxt``, ``savefig``, Pillow, ffmpeg, pyarrow); when the block ends
    without an error the file is flushed to disk and renamed over ``path``.

    The temporary name keeps the suffix of ``path`` (``.x.part-PID-HEX.png``), so writers
    that pick the format by extension still do. Any failure (an exception,
    ``KeyboardInterrupt``, a full disk) removes it and re-raises; ``path`` keeps its
    previous content. The one rule behind :func:`write_atomic`.
    """
    target = Path(path)
    tmp = _tmp_sibling(target, ".part-")
    tmp = tmp.with_name(tmp.name + target.suffix)
    try:
        yield tmp
        if not tmp.is_file():
            raise OSError(f"the writer of '{target}' wrote no file")
        _fsync_file(tmp)
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
    _fsync_dir(target.parent)


def write_atomic(path: str | os.PathLike[str], data: str | bytes) -> Path:
    """Writes ``data`` (text is UTF-8) to ``path`` all or nothing; returns the path.

    The bytes go to a hidden sibling (:func:`atomic_path`), are flushed with ``fsync``
    and renamed over ``path``. Any failure (``OSError`` such as a full disk,
    ``KeyboardInterrupt``) removes the sibling and re-raises; ``path`` keeps its
    previous content.
    """
    target = Path(path)
    payload = data.encode("utf-8") if isinstance(data, str) else data
    with atomic_path(target) as tmp, open(tmp, "xb") as fh:
        fh.write(payload)
    return target


def read_manifest(folder: str | Path) -> dict[str, Any] | None:
    """The manifest of a result folder, or ``None`` when it has none (not a result)."""
    path = Path(folder) / MANIFEST
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return doc if isinstance(doc, dict) else None


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _writer_gone(name: str, prefix: str, tag: str) -> bool:
    """Whether ``name`` is a temporary ``{prefix}{tag}PID-HEX…`` of a dead process."""
    if not name.startswith(prefix + tag):
        return False
    pid_text = name[len(prefix + tag) :].split("-", 1)[0]
    return pid_text.isdigit() and not _pid_alive(int(pid_text))


def _remove_stale(final: Path) -> None:
    """Removes staging/old siblings of ``final`` left by processes that are gone."""
    prefix = f".{final.name}"
    with contextlib.suppress(OSError):
        for entry in final.parent.iterdir():
            if any(_writer_gone(entry.name, prefix, tag) for tag in (_STAGING, _OLD)):
                shutil.rmtree(entry, ignore_errors=True)


def remove_stale_parts(folder: str | os.PathLike[str], stem: str = "") -> None:
    """Removes the temporary files of :func:`write_atomic`/:func:`atomic_path` in
    ``folder`` whose writer process is gone (``stem``: only those of files whose name
    starts with it, e.g. ``"chunk-"``)."""
    with contextlib.suppress(OSError):
        for entry in Path(folder).iterdir():
            name = entry.name
            if not name.startswith(f".{stem}") or ".part-" not in name:
                continue
            prefix = name[: name.index(".part-")]
            if entry.is_file() and _writer_gone(name, prefix, ".part-"):
                with contextlib.suppress(OSError):
                    entry.unlink()


def _all_listed(path: Path, root: Path, listed: set[str]) -> bool:
    """Whether ``path`` is a subfolder whose every file the manifest lists (a result
    folder may hold subfolders, e.g. the tuning studies of ``reproduce --tuned``)."""
    if not path.is_dir() or path.is_symlink():
        return False
    files = [q.relative_to(root).as_posix() for q in path.rglob("*") if not q.is_dir()]
    return bool(files) and all(f in listed for f in files)


def check_replaceable(final: str | Path) -> Path:
    """Checks that ``final`` is absent, empty or a uamkit result; returns it.

    Raises :class:`OutputFolderError` for a regular file, or a folder with files the
    manifest does not list (they would be lost by the swap).
    """
    out = Path(os.path.abspath(final))
    here = Path.cwd()
    if out == here or out in here.parents:
        raise OutputFolderError(
            f"output folder '{final}' is the current folder or holds it; name a subfolder",
            path=str(final),
        )
    if out.exists() and not out.is_dir():
        raise OutputFolderError(f"output folder '{out}' exists and is not a folder", path=str(out))
    if not out.is_dir():
        return out
    names = {p.name for p in out.iterdir()}
    if not names:
        return out
    manifest = read_manifest(out)
    listed = set(manifest.get("files", [])) | {MANIFEST} if manifest else set()
    foreign = sorted(n for n in names - listed if not _all_listed(out / n, out, listed))
    if foreign:
        shown = ", ".join(foreign[:5]) + (
            f" and {len(foreign) - 5} more" if len(foreign) > 5 else ""
        )
        raise OutputFolderError(
            f"output folder '{out}' holds files uamkit did not write ({shown}); "
            "choose a new or empty folder, or remove them",
            path=str(out),
        )
    return out


@contextlib.contextmanager
def staged_folder(
    final: str | Path, *, kind: str, info: Mapping[str, Any] | None = None
) -> Iterator[Path]:
    """Yields a staging folder; on success it replaces ``final`` with a manifest.

    ``kind`` names what the folder holds (``"run"``, ``"sweep"``, ``"reproduce"``, …);
    ``info`` goes into the manifest (e.g. ``{"status": "diverged"}`` overrides the
    default status ``"complete"``). Files written into the staging folder are listed
    in the manifest (sorted, relative paths). The staging folder is removed on any
    exception, which is re-raised; ``final`` is then unchanged.
    """
    out = check_replaceable(final)
    out.parent.mkdir(parents=True, exist_ok=True)
    _remove_stale(out)
    stage = _tmp_sibling(out, _STAGING)
    stage.mkdir()
    try:
        yield stage
        files = sorted(str(p.relative_to(stage)) for p in stage.rglob("*") if p.is_file())
        doc: dict[str, Any] = {
            "uamkit_manifest": MANIFEST_VERSION,
            "kind": kind,
            "status": "complete",
            "written": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
            "files": files,
        }
        doc.update(info or {})
        write_atomic(stage / MANIFEST, json.dumps(doc, indent=2) + "\n")
        _swap_in(stage, out)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise


def _swap_in(stage: Path, out: Path) -> None:
    old: Path | None = None
    if out.exists():
        old = _tmp_sibling(out, _OLD)
        os.replace(out, old)
    try:
        os.replace(stage, out)
    except BaseException:
        if old is not None:
            os.replace(old, out)
        raise
    _fsync_dir(out.parent)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
