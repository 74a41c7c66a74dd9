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

**Kinds.** Every result folder records its kind: ``manifest.json``'s ``kind`` (``"run"``,
``"sweep"``, ``"reproduce"``, ``"study"`` for a campaign, ``"study-report"``,
``"tune-report"``) or, for a tuning folder, ``tune.json``'s ``kind`` (``"tune"``); see
:data:`KINDS` and :func:`folder_kind`. A command replaces only a folder of its own kind
(:func:`check_replaceable`); a folder of another kind, or a non-empty folder without a
recognisable kind, is refused with one line naming the folder and both kinds. A folder
that holds files uamkit did not write (no manifest, or files the manifest does not
list) is never replaced: :class:`OutputFolderError` names the files.

**One writer.** :func:`writer_lock` takes an exclusive ``flock`` on ``.NAME.uamkit-lock``
beside the folder (beside, so that the swap does not remove it) for as long as a
command writes it; a second process that wants to write the same folder is refused at
once (:class:`OutputFolderError`, ``uamkit: error: … is being written by another uamkit
process (pid …)``, exit 2). The lock file holds the writer's pid and is removed on
release; the kernel drops the lock of a killed process.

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
import errno
import fcntl
import json
import os
import secrets
import shutil
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import Any

from uamkit.errors import UamkitError

__all__ = [
    "KINDS",
    "MANIFEST",
    "OutputFolderError",
    "atomic_path",
    "check_kind",
    "check_replaceable",
    "folder_kind",
    "open_resumable",
    "read_manifest",
    "remove_stale_parts",
    "staged_folder",
    "write_atomic",
    "write_manifest",
    "writer_lock",
]

#: Name of the file written last into every result folder.
MANIFEST = "manifest.json"
#: Format version of :data:`MANIFEST`.
MANIFEST_VERSION = 1
_STAGING = ".uamkit-staging-"
_OLD = ".uamkit-old-"
_LOCK = ".uamkit-lock"
#: The longest file name a folder may have: its temporary siblings
#: (``.NAME.uamkit-staging-PID-HEX``, 34 bytes more) must fit in 255 bytes.
NAME_MAX = 255 - 34

#: The kinds of folder uamkit writes, and what each holds (used in the refusals).
KINDS: dict[str, str] = {
    "run": "a run result ('uamkit run')",
    "sweep": "a sweep result ('uamkit sweep')",
    "reproduce": "a reproduction ('uamkit reproduce')",
    "study": "a campaign ('uamkit study run')",
    "study-report": "a campaign report ('uamkit study report')",
    "tune": "a tuning study ('uamkit tune')",
    "tune-report": "a tuning report ('uamkit tune')",
    "compare-tuned": "a fair comparison ('uamkit study compare-tuned')",
    "study-ablation": "a sensor ablation ('uamkit study ablation')",
}
#: The file that records the kind of a tuning folder (it has no ``manifest.json``).
_TUNE_CONFIG = "tune.json"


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


def write_manifest(folder: str | Path, doc: Mapping[str, Any]) -> Path:
    """Writes ``doc`` as the manifest of ``folder`` (JSON, indented by 2, a final line
    break; :func:`write_atomic`); returns its path. :func:`read_manifest` reads it."""
    return write_atomic(Path(folder) / MANIFEST, json.dumps(doc, indent=2) + "\n")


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


def _describe(kind: str) -> str:
    return KINDS.get(kind, f"a folder of kind '{kind}'")


def _checked_path(final: str | os.PathLike[str]) -> Path:
    """``final`` made absolute; refuses the current folder (or one that holds it) and a
    name too long for uamkit's temporary siblings (:data:`NAME_MAX` bytes)."""
    out = Path(os.path.abspath(final))
    here = Path.cwd()
    if out == here or out in here.parents:
        raise OutputFolderError(
            f"output folder '{final}' is the current folder or holds it; name a subfolder",
            path=str(final),
        )
    size = len(os.fsencode(out.name))
    if size > NAME_MAX:
        raise OutputFolderError(
            f"output folder name '{out.name[:40]}…' is too long ({size} bytes; at most "
            f"{NAME_MAX}, uamkit writes temporary names beside it); choose a shorter name",
            path=str(final),
        )
    return out


def folder_kind(path: str | os.PathLike[str]) -> str | None:
    """The kind a folder records (see the module doc): the ``kind`` of its
    ``manifest.json``, else of its ``tune.json``; ``None`` when it records none (absent,
    not a folder, no such file, unreadable or not a JSON object with a string ``kind``)."""
    folder = Path(path)
    doc = read_manifest(folder)
    if doc is None:
        try:
            raw = json.loads((folder / _TUNE_CONFIG).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return None
        doc = raw if isinstance(raw, dict) else None
    kind = doc.get("kind") if doc is not None else None
    return kind if isinstance(kind, str) and kind else None


def _visible(out: Path) -> list[str]:
    """The names in folder ``out`` (an unreadable folder raises :class:`OutputFolderError`)."""
    try:
        return sorted(p.name for p in out.iterdir())
    except OSError as exc:
        raise OutputFolderError(
            f"cannot read output folder '{out}': {exc.strerror or exc}", path=str(out)
        ) from exc


def _foreign(out: Path, names: list[str], shown_as: str) -> OutputFolderError:
    shown = ", ".join(names[:5]) + (f" and {len(names) - 5} more" if len(names) > 5 else "")
    return OutputFolderError(
        f"output folder '{shown_as}' holds files uamkit did not write ({shown}); "
        "choose a new or empty folder, or remove them",
        path=shown_as,
    )


def check_kind(final: str | os.PathLike[str], kind: str) -> Path:
    """Checks that ``final`` is absent, empty or a folder of ``kind``; returns it made
    absolute. For the commands that continue a folder (``study run --resume``,
    ``tune --resume``). Raises :class:`OutputFolderError` for a file, a folder of another
    kind (the message names both kinds) or a non-empty folder that records no kind."""
    out = _checked_path(final)
    if out.exists() and not out.is_dir():
        raise OutputFolderError(f"output folder '{out}' exists and is not a folder", path=str(out))
    if not out.is_dir():
        return out
    names = _visible(out)
    if not names:
        return out
    found = folder_kind(out)
    if found is None:
        raise _foreign(out, names, str(out))
    if found != kind:
        raise OutputFolderError(
            f"output folder '{out}' holds {_describe(found)}, not {_describe(kind)}: a "
            f"folder of kind '{found}' is never replaced by one of kind '{kind}'; "
            "choose a new or empty folder",
            path=str(out),
        )
    return out


def check_replaceable(final: str | os.PathLike[str], kind: str) -> Path:
    """Checks that ``final`` may become a result folder of ``kind``; returns it made
    absolute.

    ``final`` may be absent, empty, or a uamkit result of the same ``kind`` whose every
    file its manifest lists (it is then replaced whole). Raises
    :class:`OutputFolderError` for a regular file, a folder of another kind (see
    :func:`check_kind`), or a folder with files the manifest does not list (they would
    be lost by the swap).
    """
    out = check_kind(final, kind)
    if not out.is_dir():
        return out
    names = set(_visible(out))
    if not names:
        return out
    manifest = read_manifest(out)
    listed = set(manifest.get("files", [])) | {MANIFEST} if manifest else set()
    foreign = sorted(n for n in names - listed if not _all_listed(out / n, out, listed))
    if foreign:
        raise _foreign(out, foreign, str(out))
    return out


def open_resumable(
    out: Path, kind: str, what: str, ours: Callable[[str], bool], resume: bool
) -> dict[str, Any] | None:
    """The manifest stored in ``out``, a resumable folder of ``kind`` (a sensor
    ablation, a fair comparison), or ``None`` when ``out`` is absent or empty (nothing is
    created). Refuses (:class:`OutputFolderError`) a file, a folder of another kind, one
    holding files uamkit did not write (the visible names for which ``ours`` is false)
    and, without ``resume``, a folder that holds ``what`` (``"a comparison"``, named
    with its status). The caller checks that the stored configuration is its own."""
    if out.exists() and not out.is_dir():
        raise OutputFolderError(f"output folder '{out}' exists and is not a folder", path=str(out))
    names = (
        sorted(p.name for p in out.iterdir() if not p.name.startswith(".")) if out.is_dir() else []
    )
    if not names:
        return None
    if folder_kind(out) != kind:
        check_kind(out, kind)  # another kind: names both; no kind: names the files
    foreign = [n for n in names if not ours(n)]
    if foreign:
        raise OutputFolderError(
            f"output folder '{out}' holds files uamkit did not write "
            f"({', '.join(foreign[:5])}); choose a new or empty folder, or remove them",
            path=str(out),
        )
    doc = read_manifest(out) or {}
    if not resume:
        raise OutputFolderError(
            f"output folder '{out}' holds {what} ({doc.get('status')}); pass "
            "--resume to continue it, or choose a new folder",
            path=str(out),
        )
    return doc


def _lock_holder(fd: int) -> str:
    with contextlib.suppress(OSError, ValueError):
        text = os.pread(fd, 32, 0).decode("ascii").strip()
        if text.isdigit():
            return text
    return "unknown"


@contextlib.contextmanager
def writer_lock(final: str | os.PathLike[str]) -> Iterator[Path]:
    """Holds the writer lock of folder ``final`` for the block; yields ``final`` made
    absolute. Creates the parent folder.

    The lock is an exclusive ``flock`` on ``.NAME.uamkit-lock`` beside the folder; it is
    never waited for: a second writer gets :class:`OutputFolderError` ("… is being
    written by another uamkit process (pid …)") at once. Released (and the lock file
    removed) when the block ends, however it ends; a killed process's lock is released
    by the kernel. A file system without ``flock`` support is written unlocked. A lock
    file that cannot be created (a read-only parent) is an :class:`OutputFolderError`.
    """
    out = _checked_path(final)
    out.parent.mkdir(parents=True, exist_ok=True)
    lock = out.with_name(f".{out.name}{_LOCK}")
    fd = _acquire(lock, out)
    try:
        if fd is not None:
            with contextlib.suppress(OSError):
                os.ftruncate(fd, 0)
                os.pwrite(fd, f"{os.getpid()}\n".encode("ascii"), 0)
        yield out
    finally:
        if fd is not None:
            with contextlib.suppress(OSError):
                os.unlink(lock)
            os.close(fd)


def _acquire(lock: Path, out: Path) -> int | None:
    """The descriptor of ``lock``, locked; ``None`` where ``flock`` is not supported."""
    while True:
        try:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
        except OSError as exc:
            raise OutputFolderError(
                f"output folder '{out}': cannot write into '{lock.parent}': {exc.strerror or exc}",
                path=str(out),
            ) from exc
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            busy = exc.errno in (errno.EAGAIN, errno.EWOULDBLOCK, errno.EACCES)
            holder = _lock_holder(fd)
            os.close(fd)
            if not busy:
                return None  # no flock on this file system: written unlocked
            raise OutputFolderError(
                f"output folder '{out}' is being written by another uamkit process "
                f"(pid {holder}); wait for it to finish, or choose another folder",
                path=str(out),
            ) from None
        # A releasing writer removes the file after its last use: lock only the file
        # that is still at the path, or two writers could hold two different files.
        try:
            st, mine = os.stat(lock), os.fstat(fd)
            if (st.st_dev, st.st_ino) == (mine.st_dev, mine.st_ino):
                return fd
        except FileNotFoundError:
            pass
        os.close(fd)


@contextlib.contextmanager
def staged_folder(
    final: str | Path, *, kind: str, info: Mapping[str, Any] | None = None
) -> Iterator[Path]:
    """Yields a staging folder; on success it replaces ``final`` with a manifest.

    ``kind`` names what the folder holds (one of :data:`KINDS`): ``final`` must be
    absent, empty or a folder of the same kind (:func:`check_replaceable`). ``info`` goes
    into the manifest (e.g. ``{"status": "diverged"}`` overrides the default status
    ``"complete"``). Files written into the staging folder are listed in the manifest
    (sorted, relative paths). The writer lock of ``final`` (:func:`writer_lock`) is held
    for the block. The staging folder is removed on any exception, which is re-raised;
    ``final`` is then unchanged.
    """
    check_replaceable(final, kind)  # before anything is created
    with writer_lock(final) as out:
        check_replaceable(out, kind)  # again, now that no other writer can change it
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
            write_manifest(stage, doc)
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
