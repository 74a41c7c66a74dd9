"""Definitions shared by the tests in this folder and below."""

from __future__ import annotations

import json
import os
import resource
import select
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from uamkit.cli import main
from uamkit.output import MANIFEST, read_manifest


def run_cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    """Runs ``main(argv)`` in-process; returns (exit status, stdout, stderr)."""
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def assert_one_line_error(err: str, *needles: str) -> str:
    """stderr is exactly one ``uamkit: error: …`` line containing every needle."""
    lines = err.strip("\n").splitlines()
    assert len(lines) == 1, f"expected one line on stderr, got: {err!r}"
    line = lines[0]
    assert line.startswith("uamkit: error: "), line
    for needle in needles:
        assert needle in line, f"{needle!r} not in {line!r}"
    return line


def raiser(exc: BaseException) -> Any:
    def fail(*args: Any, **kwargs: Any) -> Any:
        raise exc

    return fail


class Recorder:
    """A stand-in that records its calls and returns ``value`` (or calls ``value``)."""

    def __init__(self, value: Any = None) -> None:
        self.value = value
        self.calls: list[tuple[tuple[Any, ...], dict[str, Any]]] = []

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        self.calls.append((args, kwargs))
        return self.value(*args, **kwargs) if callable(self.value) else self.value


# --- study ---------------------------------------------------------------------------------
def study_summary(**changes: Any) -> Any:
    from uamkit.study import RunSummary

    fields: dict[str, Any] = {
        "folder": Path("x"),
        "chunks_run": 3,
        "chunks_skipped": 0,
        "rows": 18,
        "failed": 2,
        "status": "complete",
    }
    fields.update(changes)
    return RunSummary(**fields)


CLI = [sys.executable, "-m", "uamkit.cli"]


def _cli(*argv: str, preexec: Callable[[], None] | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [*CLI, *argv], capture_output=True, text=True, timeout=120, preexec_fn=preexec
    )


def _one_error_line(err: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith("uamkit: error: "), err
    return lines[0]


def _copy(src: Path, dst: Path, kind: str = "run") -> Path:
    """A copy of result folder ``src`` recorded as of ``kind`` (a command replaces only a
    folder of its own kind, issue 28)."""
    dst.mkdir()
    for p in src.iterdir():
        (dst / p.name).write_bytes(p.read_bytes())
    doc = read_manifest(dst)
    assert doc is not None
    (dst / MANIFEST).write_text(json.dumps({**doc, "kind": kind}, indent=2) + "\n")
    return dst


# --- signals ----------------------------------------------------------------------


def _interrupt(argv: list[str], sig: int, after: float) -> tuple[int, str, float]:
    """Starts the CLI with ``--progress``, waits for its first progress output (the
    imports are done, the work has begun), sends ``sig`` ``after`` s later; returns
    (status, stderr without the progress bars, seconds from the signal to the exit)."""
    proc = subprocess.Popen(
        [*CLI, *argv, "--progress"], stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    assert proc.stderr is not None
    ready, _, _ = select.select([proc.stderr], [], [], 60)
    assert ready, "no progress output within 60 s"
    first = os.read(proc.stderr.fileno(), 65536)
    time.sleep(after)
    assert proc.poll() is None, "the command ended before the signal: make it longer"
    sent = time.monotonic()
    proc.send_signal(sig)
    try:
        _, rest = proc.communicate(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()
        raise
    took = time.monotonic() - sent
    text = (first + rest).decode("utf-8", "replace")
    lines = [ln for ln in text.replace("\r", "\n").splitlines() if ln.startswith("uamkit")]
    return proc.returncode, "\n".join(lines), took


# --- full disk ----------------------------------------------------------------------
def _small_files(limit: int = 2000) -> Callable[[], None]:
    def setup() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    return setup
