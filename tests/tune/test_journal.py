"""The tuning journal (uamkit.tune.journal): whole lines, rolled back on a failed write,
verified on resume; a full disk keeps the finished trials; a damaged, emptied or lost
journal is refused with one line, never silently restarted from trial 0."""

from __future__ import annotations

import json
import os
import resource
import shutil
import signal
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest

from tests.helpers import run_cli
from uamkit.cli import main
from uamkit.tune.journal import Journal, JournalError, open_journal

ARGS = ["tune", "se3", "--scenario", "hover", "--gains", "k_x"]


def finished(journal: Path) -> int:
    n = 0
    for line in journal.read_bytes().splitlines():
        try:
            n += json.loads(line).get("state") == 1 and json.loads(line).get("op_code") == 6
        except ValueError:
            pass
    return n


@pytest.fixture(scope="module")
def study3(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A finished study of 3 trials (hover, se3, k_x)."""
    out = tmp_path_factory.mktemp("journal") / "t"
    assert main([*ARGS, "--trials", "3", "--out", str(out)]) == 0
    return out


def copy(study3: Path, tmp_path: Path) -> Path:
    out = tmp_path / "t"
    shutil.copytree(study3, out)
    return out


def resume(capsys: pytest.CaptureFixture[str], out: Path, trials: int = 4) -> tuple[int, str, str]:
    return run_cli(capsys, *ARGS, "--trials", str(trials), "--out", str(out), "--resume")


def test_tune_json_records_the_finished_trials(study3: Path) -> None:
    assert json.loads((study3 / "tune.json").read_text())["finished"] == 3
    assert finished(study3 / "journal.log") == 3
    assert (study3 / "journal.log").read_bytes().endswith(b"\n")


def test_a_cut_last_line_is_dropped_with_a_notice(
    study3: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = copy(study3, tmp_path)
    journal = out / "journal.log"
    data = journal.read_bytes()
    n_lines = data.count(b"\n")
    journal.write_bytes(data + b'{"op_code":4,"worker_id":"w","stu')  # a write cut short
    code, stdout, err = resume(capsys, out)
    assert code == 0, err
    assert err == (
        f"uamkit: notice: dropped the incomplete last line {n_lines + 1} of '{journal}' "
        "(a write cut short); 3 finished trials kept\n"
    )
    assert "4 trials (1 now)" in stdout
    lines = journal.read_bytes().split(b"\n")
    assert lines[-1] == b"" and all(json.loads(line) for line in lines[:-1])
    assert journal.read_bytes().startswith(data)


@pytest.mark.parametrize(
    ("damage", "message"),
    [
        (
            lambda lines: [*lines[:4], b"garbage", *lines[5:]],
            "line 5 is not a JSON record (Expecting value)",
        ),
        (
            lambda lines: [*lines[:4], b"\xff\xfe\x00binary", *lines[5:]],
            "line 5 is not text (expected one JSON record per line)",
        ),
        (
            lambda lines: [*lines[:4], b"[1, 2]", *lines[5:]],
            "line 5 is not a JSON object (expected an optuna operation)",
        ),
        (
            lambda lines: [*lines[:4], b'{"op_code": 99, "worker_id": "w"}', *lines[5:]],
            "line 5 has op_code 99 (expected an optuna journal operation, 0 to 10, with a "
            "worker_id)",
        ),
        (
            lambda lines: [*lines[:4], b'{"op_code": 5}', *lines[5:]],
            "line 5 has op_code 5 (expected an optuna journal operation, 0 to 10, with a "
            "worker_id)",
        ),
        (
            lambda lines: [*lines, b'{"op_code": 4, "worker_id": "w"}'],
            "line {n} cannot be replayed (KeyError: 'study_id'); expected the records optuna wrote",
        ),
    ],
    ids=["garbage", "binary", "not-an-object", "bad-op", "no-worker", "unreplayable"],
)
def test_a_damaged_journal_is_refused_naming_the_line(
    study3: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    damage: Callable[[list[bytes]], list[bytes]],
    message: str,
) -> None:
    out = copy(study3, tmp_path)
    journal = out / "journal.log"
    lines = damage(journal.read_bytes().split(b"\n")[:-1])
    journal.write_bytes(b"\n".join(lines) + b"\n")
    before = journal.read_bytes()
    code, stdout, err = resume(capsys, out)
    assert (code, stdout) == (2, "")
    assert err == f"uamkit: error: tuning journal '{journal}' {message.format(n=len(lines))}\n"
    assert journal.read_bytes() == before  # refused: nothing written


@pytest.mark.parametrize("how", ["emptied", "deleted", "cut"])
def test_a_lost_journal_is_refused_not_restarted(
    study3: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], how: str
) -> None:
    out = copy(study3, tmp_path)
    journal = out / "journal.log"
    if how == "emptied":
        journal.write_bytes(b"")
        state = "is empty"
    elif how == "deleted":
        journal.unlink()
        state = "is missing"
    else:  # the last told trial's record and everything after it gone
        lines = journal.read_bytes().split(b"\n")
        last = max(i for i, line in enumerate(lines) if b'"state":1' in line)
        journal.write_bytes(b"\n".join(lines[:last]) + b"\n")
        state = "holds 2 finished trials"
    code, stdout, err = resume(capsys, out)
    assert (code, stdout) == (2, "")
    assert err == (
        f"uamkit: error: tuning journal '{journal}' {state} but '{out / 'tune.json'}' records 3 "
        "finished trials (restore the journal, or start a new study in another folder)\n"
    )
    assert not journal.exists() if how == "deleted" else journal.stat().st_size >= 0
    if how == "emptied":
        assert journal.read_bytes() == b""  # no new study written into it


def test_a_folder_in_place_of_the_journal_or_a_cut_tune_json(
    study3: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = copy(study3, tmp_path)
    journal = out / "journal.log"
    journal.unlink()
    journal.mkdir()
    code, _, err = resume(capsys, out)
    assert code == 2
    assert err == (
        f"uamkit: error: tuning journal '{journal}' is not a file (expected the study's journal)\n"
    )
    out = tmp_path / "u"
    shutil.copytree(study3, out)
    config = out / "tune.json"
    config.write_text(config.read_text()[:40])
    code, _, err = resume(capsys, out)
    assert code == 2
    assert err.startswith(f"uamkit: error: cannot read '{config}': Unterminated string")
    assert err.endswith("(expected the study's identity, as written by uamkit tune)\n")
    config.write_text("[1, 2]\n")
    code, _, err = resume(capsys, out)
    assert err == (
        f"uamkit: error: cannot read '{config}': not a tuning study's identity (expected a JSON "
        'object with "kind": "tune")\n'
    )
    stored = json.loads((study3 / "tune.json").read_text())
    config.write_text(json.dumps({**stored, "finished": -1}))
    code, _, err = resume(capsys, out)
    assert err == (
        f"uamkit: error: cannot read '{config}': `finished` is -1 (expected an integer >= 0)\n"
    )


def test_a_failed_append_rolls_back_to_the_last_complete_line(tmp_path: Path) -> None:
    path = tmp_path / "journal.log"
    journal = open_journal(path, 0)
    journal.append_logs([{"op_code": 0, "worker_id": "w", "study_name": "s", "directions": [1]}])
    good = path.read_bytes()
    assert good == b'{"op_code":0,"worker_id":"w","study_name":"s","directions":[1]}\n'
    real_write = os.write

    def short_then_full(fd: int, data: bytes | memoryview) -> int:  # a disk filling up
        if len(data) > 10:
            return real_write(fd, bytes(data[:10]))
        raise OSError(28, "No space left on device")

    os_write = os.write
    try:
        os.write = short_then_full
        with pytest.raises(OSError) as e:
            journal.append_logs([{"op_code": 4, "worker_id": "w", "study_id": 0}])
    finally:
        os.write = os_write
    assert (e.value.errno, e.value.strerror, e.value.filename) == (
        28,
        "No space left on device",
        str(path),
    )
    assert path.read_bytes() == good  # rolled back: whole lines only
    assert len(journal.logs) == 1 and journal.size == len(good)
    journal.append_logs([{"op_code": 4, "worker_id": "w", "study_id": 0}])
    assert path.read_bytes() == good + b'{"op_code":4,"worker_id":"w","study_id":0}\n'
    again = open_journal(path, 0)
    assert again.logs == journal.logs and again.dropped is None


def test_an_incomplete_record_is_cut_before_the_next_append(tmp_path: Path) -> None:
    path = tmp_path / "journal.log"
    path.write_bytes(b'{"op_code":0,"worker_id":"w"}\n{"op_co')
    journal = open_journal(path, 0)
    assert isinstance(journal, Journal)
    assert (journal.dropped, journal.size, len(journal.logs)) == (2, 30, 1)
    assert path.read_bytes().endswith(b'{"op_co')  # nothing changed until a write
    journal.append_logs([{"op_code": 1, "worker_id": "w"}])
    assert path.read_bytes() == b'{"op_code":0,"worker_id":"w"}\n{"op_code":1,"worker_id":"w"}\n'
    with pytest.raises(JournalError) as e:
        open_journal(tmp_path / "absent.log", 2)
    assert str(e.value) == (
        f"tuning journal '{tmp_path / 'absent.log'}' is missing but '{tmp_path / 'tune.json'}' "
        "records 2 finished trials (restore the journal, or start a new study in another folder)"
    )


def _small_files(limit: int) -> Callable[[], None]:
    def setup() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    return setup


def test_a_full_disk_is_one_line_exit_1_and_keeps_the_finished_trials(tmp_path: Path) -> None:
    out = tmp_path / "t"
    argv = [sys.executable, "-m", "uamkit.cli", *ARGS, "--trials", "40", "--out", str(out)]
    res = subprocess.run(
        argv, preexec_fn=_small_files(6000), capture_output=True, text=True, timeout=300
    )
    journal = out / "journal.log"
    assert res.returncode == 1, res.stderr
    assert res.stderr == (
        f"uamkit: error: writing the tuning study '{journal}' failed: File too large; the "
        f"finished trials are kept in '{out}' (continue with --resume)\n"
    )
    data = journal.read_bytes()
    assert data.endswith(b"\n") and all(json.loads(line) for line in data.splitlines())
    kept = finished(journal)
    assert kept >= 1
    assert json.loads((out / "tune.json").read_text())["finished"] == kept
    res = subprocess.run(
        [*argv[:-4], "--trials", str(kept + 1), "--out", str(out), "--resume"],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert f"{kept + 1} trials (1 now)" in res.stdout
    assert res.stderr == ""
