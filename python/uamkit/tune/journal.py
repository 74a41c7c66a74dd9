"""The tuning journal, ``DIR/journal.log``: the optuna study as an append-only file, one
JSON operation per line (optuna's journal format, so ``JournalFileBackend`` reads it),
written so that nothing finished is lost and verified before it is trusted.

Writing: every batch of operations is appended as whole lines by one ``write`` loop and
``fsync``-ed before optuna sees it; a write that fails (a full disk, a file-size limit)
is rolled back to the last complete line and raised as one ``OSError`` naming the
journal: the file then holds exactly the operations before it, every finished trial
with them.

Reading (on ``--resume``): every line must be a JSON object with a known ``op_code``; a
last line without its newline is the trace of a write cut short (a crash) and is
dropped, with a notice on stderr; anything else (garbage, binary content, an unknown
operation, a record optuna cannot replay) is refused with one line naming the file and
the line, never skipped. ``tune.json`` records how many trials had finished (updated
after every batch): a journal that holds fewer — emptied, deleted, cut — is refused
instead of silently restarting the study from trial 0.
"""

from __future__ import annotations

import json
import os
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from optuna.storages.journal import BaseJournalBackend
from optuna.storages.journal._storage import JournalOperation

from uamkit.tune.errors import TuneError

__all__ = ["Journal", "JournalError", "check_finished", "open_journal"]

_OPS = {int(op) for op in JournalOperation}


class JournalError(TuneError):
    """A journal that cannot be trusted (garbage, a bad operation, fewer finished trials
    than ``tune.json`` records, a folder in its place): bad input, the CLI exits 2."""


class Journal(BaseJournalBackend):
    """The journal file ``path`` holding ``logs`` in its first ``size`` bytes (verified
    by :func:`open_journal`). One writer: the operations are kept in memory and appended
    to the file; bytes past ``size`` (an incomplete record) are cut before the first
    append. ``dropped``: the line number of such a record, else ``None``."""

    def __init__(
        self, path: Path, logs: list[dict[str, Any]], size: int, dropped: int | None = None
    ) -> None:
        self.path = path
        self.logs = logs
        self.size = size
        self.dropped = dropped
        #: Index of the last operation handed to optuna (a replay error's line).
        self.last_read = -1

    def read_logs(self, log_number_from: int) -> Iterator[dict[str, Any]]:
        for i in range(log_number_from, len(self.logs)):
            self.last_read = i
            yield self.logs[i]

    def append_logs(self, logs: list[dict[str, Any]]) -> None:
        data = "".join(json.dumps(log, separators=(",", ":")) + "\n" for log in logs).encode()
        fd = os.open(self.path, os.O_WRONLY | os.O_APPEND)
        try:
            try:
                if os.fstat(fd).st_size != self.size:  # an incomplete record: cut it
                    os.ftruncate(fd, self.size)
                view = memoryview(data)
                while view:
                    view = view[os.write(fd, view) :]
                os.fsync(fd)
            except OSError as exc:
                _roll_back(fd, self.size)
                raise OSError(exc.errno, exc.strerror, str(self.path)) from exc
        finally:
            os.close(fd)
        self.size += len(data)
        self.logs.extend(logs)


def _roll_back(fd: int, end: int) -> None:
    """Cuts the journal back to its last complete line (best effort: if even that
    fails, the incomplete line is dropped when the study is resumed)."""
    try:
        os.ftruncate(fd, end)
        os.fsync(fd)
    except OSError:
        pass


def _record(path: Path, number: int, line: bytes) -> dict[str, Any]:
    where = f"tuning journal '{path}' line {number}"
    try:
        log = json.loads(line.decode("utf-8"))
    except UnicodeDecodeError:
        raise JournalError(f"{where} is not text (expected one JSON record per line)") from None
    except json.JSONDecodeError as exc:
        raise JournalError(f"{where} is not a JSON record ({exc.msg})") from None
    if not isinstance(log, dict):
        raise JournalError(f"{where} is not a JSON object (expected an optuna operation)")
    op = log.get("op_code")
    if isinstance(op, bool) or op not in _OPS or not isinstance(log.get("worker_id"), str):
        raise JournalError(
            f"{where} has op_code {json.dumps(op)} (expected an optuna journal operation, "
            f"0 to {max(_OPS)}, with a worker_id)"
        )
    return log


def open_journal(path: Path, finished: int) -> Journal:
    """The verified journal at ``path`` (created if absent and nothing has finished);
    ``finished``: the trials ``tune.json`` records as finished (compared with the
    replayed study by :func:`check_finished`). Nothing is changed in the file here.
    Raises :class:`JournalError` (see the module docs)."""
    if path.exists() and not path.is_file():
        raise JournalError(f"tuning journal '{path}' is not a file (expected the study's journal)")
    if not path.exists():
        if finished:
            raise JournalError(
                f"tuning journal '{path}' is missing but '{path.with_name('tune.json')}' "
                f"records {finished} finished trials (restore the journal, or start a new "
                "study in another folder)"
            )
        path.touch()
        return Journal(path, [], 0)
    data = path.read_bytes()
    lines = data.split(b"\n")
    tail = lines.pop()  # after the last newline: b"" for a complete journal
    logs = [_record(path, i + 1, line) for i, line in enumerate(lines)]
    journal = Journal(path, logs, len(data) - len(tail), len(lines) + 1 if tail else None)
    if finished and not any(log["op_code"] == JournalOperation.CREATE_STUDY for log in logs):
        check_finished(journal, 0, finished)  # refused before optuna writes a new study
    return journal


def check_finished(journal: Journal, held: int, finished: int) -> None:
    """Refuses a journal whose study holds fewer finished trials (``held``) than
    ``tune.json`` records (``finished``); notes a dropped incomplete last line."""
    if held < finished:
        state = "is empty" if not journal.logs else f"holds {held} finished trials"
        raise JournalError(
            f"tuning journal '{journal.path}' {state} but '{journal.path.with_name('tune.json')}' "
            f"records {finished} finished trials (restore the journal, or start a new study "
            "in another folder)"
        )
    if journal.dropped is not None:
        print(
            f"uamkit: notice: dropped the incomplete last line {journal.dropped} of "
            f"'{journal.path}' (a write cut short); {held} finished trials kept",
            file=sys.stderr,
        )
