"""Reliability (issue 11) of the ``uamkit`` command in a child process: SIGINT and SIGTERM
during ``run``, ``sweep`` and ``reproduce`` (exit status, time to exit, the output
folder), a full disk for every command that writes, exit statuses and one-line errors.

The full disk is a file-size limit in the child (``RLIMIT_FSIZE`` with ``SIGXFSZ``
ignored): writes past it fail with ``EFBIG`` as writes on a full disk fail with
``ENOSPC``, through the same code paths.
"""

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

import pytest

from uamkit.output import MANIFEST, read_manifest

CLI = [sys.executable, "-m", "uamkit.cli"]
# Long native runs with a small log: 20000 s of hover at 1 kHz, one row per second.
LONG_RUN = ["--set", "duration=20000.0", "--set", "rates.log_dt=1.0"]


def _names(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def _cli(*argv: str, preexec: Callable[[], None] | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [*CLI, *argv], capture_output=True, text=True, timeout=120, preexec_fn=preexec
    )


def _one_error_line(err: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith("uamkit: error: "), err
    return lines[0]


@pytest.fixture(scope="module")
def old_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A complete result folder of a short hover run (the 'previous result')."""
    root = tmp_path_factory.mktemp("old")
    out = root / "res"
    proc = _cli("run", "hover", "--set", "duration=0.5", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    return out


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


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


@pytest.mark.parametrize(
    ("sig", "status", "line"),
    [(signal.SIGINT, 130, "uamkit: interrupted"), (signal.SIGTERM, 143, "uamkit: terminated")],
)
@pytest.mark.parametrize(
    "command",
    [
        ["run", "hover", *LONG_RUN],
        ["sweep", "hover", "--vary", "payload.mass=0:0.5", "--samples", "4", *LONG_RUN],
    ],
    ids=["run", "sweep"],
)
def test_a_signal_stops_a_native_run_at_once_and_keeps_the_old_result(
    tmp_path: Path, old_run: Path, command: list[str], sig: int, status: int, line: str
) -> None:
    out = _copy(old_run, tmp_path / "res", kind=command[0])
    before = _snapshot(out)
    code, err, took = _interrupt([*command, "--out", str(out)], sig, after=1.0)
    assert (code, err.strip()) == (status, line)
    assert took < 3.0, f"took {took:.2f} s to exit"
    assert _snapshot(out) == before  # the previous result, byte for byte
    assert _names(tmp_path) == ["res"]  # no staging folder, no temporary file


@pytest.mark.parametrize(("sig", "status"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_during_reproduce_leaves_no_partial_folder(
    tmp_path: Path, sig: int, status: int
) -> None:
    out = tmp_path / "paper"
    code, err, took = _interrupt(["reproduce", "--out", str(out)], sig, after=1.0)
    assert code == status, err
    assert took < 3.0, f"took {took:.2f} s to exit"
    assert _names(tmp_path) == []  # neither the result nor a staging folder


# --- full disk ----------------------------------------------------------------------


def _small_files(limit: int = 2000) -> Callable[[], None]:
    def setup() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    return setup


@pytest.mark.parametrize(
    "command",
    [
        ["run", "hover", "--set", "duration=1.0"],
        [
            "sweep",
            "hover",
            "--vary",
            "payload.mass=0:0.5",
            "--samples",
            "40",
            "--set",
            "duration=0.1",
        ],
        ["reproduce"],
    ],
    ids=["run", "sweep", "reproduce"],
)
def test_a_full_disk_is_one_line_exit_1_and_keeps_the_old_result(
    tmp_path: Path, old_run: Path, command: list[str]
) -> None:
    out = _copy(old_run, tmp_path / "res", kind=command[0])  # a result of the same kind
    before = _snapshot(out)
    proc = _cli(*command, "--out", str(out), preexec=_small_files())
    assert proc.returncode == 1, proc.stderr
    assert _one_error_line(proc.stderr) == (
        f"uamkit: error: writing '{out}' failed: File too large; nothing was written and "
        "any previous result there is intact"
    )
    assert _snapshot(out) == before
    assert _names(tmp_path) == ["res"]


def test_a_full_disk_during_animate_leaves_no_file(tmp_path: Path, old_run: Path) -> None:
    gif = tmp_path / "flight.gif"
    proc = _cli("animate", str(old_run), "--out", str(gif), "--fps", "5", preexec=_small_files())
    assert proc.returncode == 1, proc.stderr
    assert "File too large" in _one_error_line(proc.stderr)
    assert _names(tmp_path) == []


# --- exit statuses and messages ----------------------------------------------------------


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["reproduce", "--workers", "0"], "argument --workers: expected an integer >= 1, got 0"),
        (["sweep", "hover", "--vary", "payload.mass=0:1", "--workers", "-1"], "got -1"),
        (["sweep", "hover", "--vary", "payload.mass=0:1", "--samples", "0"], "--samples"),
        (["run", "hover", "--controller", ""], "--controller: the name is empty (known: "),
        (["run", "hover", "--set", "duration=2\nrates.log_dt=1"], "holds a line break"),
        (["run", "hover", "--set", "duration=1000000"], "UAMKIT_MAX_LOG_BYTES"),
        (["run", "hover", "--set", "initial.position=[0, 0, 1e5]"], "divergence bound"),
        (["run", "hover", "--set", "controller.beta=1e300"], "controller.beta"),
    ],
)
def test_bad_input_is_exit_2_with_one_line(argv: list[str], needle: str) -> None:
    proc = _cli(*argv)
    assert proc.returncode == 2, proc.stderr
    assert needle in _one_error_line(proc.stderr)


def test_a_read_only_parent_is_one_line(tmp_path: Path) -> None:
    if os.geteuid() == 0:
        pytest.skip("root writes anywhere")
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        proc = _cli("run", "hover", "--set", "duration=0.1", "--out", str(ro / "res"))
    finally:
        ro.chmod(0o700)
    assert proc.returncode == 2
    assert "cannot write into" in _one_error_line(proc.stderr)


def test_a_diverged_run_writes_its_partial_log_marked_diverged(
    tmp_path: Path, old_run: Path
) -> None:
    out = _copy(old_run, tmp_path / "res")
    # A 1e4 N push along x_W: |V_x| passes its bound 1e3 m/s after ~0.2 s.
    push = 'disturbance.force={type = "constant", value = [1e4, 0.0, 0.0]}'
    proc = _cli("run", "hover", "--set", push, "--out", str(out))
    assert proc.returncode == 1, proc.stderr
    assert "simulation diverged" in _one_error_line(proc.stderr)
    manifest = read_manifest(out)
    assert manifest is not None
    assert manifest["status"] == "diverged"
    assert "simulation diverged" in manifest["error"]
    assert sorted(manifest["files"]) == ["log.csv", "scenario.toml", "summary.json"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "diverged" and summary["error"] == manifest["error"]
    rows = (out / "log.csv").read_text().splitlines()
    assert 2 < len(rows) - 1 == summary["rows"]  # header + the rows up to the divergence
    assert _names(out) == sorted([*manifest["files"], MANIFEST])  # old figures are gone
    assert _names(tmp_path) == ["res"]
