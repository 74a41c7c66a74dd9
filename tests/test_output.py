"""The output rules: atomic files, staged result folders, nothing partial left behind."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.helpers import _names
from uamkit.output import (
    MANIFEST,
    OutputFolderError,
    atomic_path,
    open_resumable,
    read_manifest,
    staged_folder,
    write_atomic,
    write_manifest,
)


def test_write_manifest_is_what_read_manifest_reads(tmp_path: Path) -> None:
    doc = {"uamkit_manifest": 1, "kind": "sweep", "files": ["a", "b"], "mean": 0.5}
    assert write_manifest(tmp_path, doc) == tmp_path / MANIFEST
    assert (tmp_path / MANIFEST).read_text(encoding="utf-8") == (
        '{\n  "uamkit_manifest": 1,\n  "kind": "sweep",\n  "files": [\n    "a",\n    "b"\n'
        '  ],\n  "mean": 0.5\n}\n'
    )
    assert read_manifest(tmp_path) == doc
    assert _names(tmp_path) == [MANIFEST]


def test_write_atomic_replaces_and_leaves_no_temporary(tmp_path: Path) -> None:
    target = tmp_path / "a.txt"
    write_atomic(target, "old")
    write_atomic(target, b"new")
    assert target.read_text() == "new"
    assert _names(tmp_path) == ["a.txt"]


def test_write_atomic_failure_keeps_the_old_file(tmp_path: Path) -> None:
    target = tmp_path / "a.txt"
    write_atomic(target, "old")

    with pytest.raises(TypeError):
        write_atomic(target, 42)  # type: ignore[arg-type]
    assert target.read_text() == "old"
    assert _names(tmp_path) == ["a.txt"]


def test_staged_folder_writes_manifest_last_and_lists_files(tmp_path: Path) -> None:
    out = tmp_path / "res"
    with staged_folder(out, kind="run", info={"scenario": "hover"}) as st:
        assert not out.exists()  # nothing visible until the block succeeds
        (st / "log.csv").write_text("t\n")
        (st / "figs").mkdir()
        (st / "figs" / "a.png").write_bytes(b"x")
    doc = read_manifest(out)
    assert doc is not None
    assert doc["files"] == ["figs/a.png", "log.csv"]
    assert (doc["kind"], doc["status"], doc["scenario"]) == ("run", "complete", "hover")
    assert _names(tmp_path) == ["res"]


@pytest.mark.parametrize("exc", [RuntimeError("boom"), KeyboardInterrupt()])
def test_failure_inside_keeps_the_previous_result(tmp_path: Path, exc: BaseException) -> None:
    out = tmp_path / "res"
    with staged_folder(out, kind="run") as st:
        (st / "log.csv").write_text("first\n")
    before = (out / MANIFEST).read_text()
    with pytest.raises(type(exc)), staged_folder(out, kind="run") as st:
        (st / "log.csv").write_text("second, half-writ")
        (st / "other.png").write_bytes(b"x")
        raise exc
    assert (out / "log.csv").read_text() == "first\n"
    assert (out / MANIFEST).read_text() == before
    assert _names(out) == ["log.csv", MANIFEST]
    assert _names(tmp_path) == ["res"]  # no staging folder left


def test_a_new_result_replaces_every_old_file(tmp_path: Path) -> None:
    out = tmp_path / "res"
    with staged_folder(out, kind="run") as st:
        (st / "fig_old.png").write_bytes(b"x")
    with staged_folder(out, kind="run", info={"status": "diverged"}) as st:
        (st / "log.csv").write_text("t\n")
    assert _names(out) == ["log.csv", MANIFEST]
    assert read_manifest(out)["status"] == "diverged"  # type: ignore[index]


def test_foreign_files_are_never_replaced(tmp_path: Path) -> None:
    out = tmp_path / "res"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    with pytest.raises(OutputFolderError) as info, staged_folder(out, kind="run"):
        pass
    assert str(info.value) == (
        f"output folder '{out}' holds files uamkit did not write (notes.txt); "
        "choose a new or empty folder, or remove them"
    )
    assert (out / "notes.txt").read_text() == "mine"


def test_a_file_or_the_current_folder_is_refused(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (tmp_path / "f").write_text("")
    with pytest.raises(OutputFolderError, match="exists and is not a folder"):
        with staged_folder(tmp_path / "f", kind="run"):
            pass
    monkeypatch.chdir(tmp_path)
    with pytest.raises(OutputFolderError, match="is the current folder or holds it"):
        with staged_folder(".", kind="run"):
            pass


def test_staging_of_a_killed_process_is_cleaned(tmp_path: Path) -> None:
    dead = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"],
        capture_output=True,
        text=True,
        check=True,
    )
    stale = tmp_path / f".res.uamkit-staging-{dead.stdout.strip()}-abcd"
    stale.mkdir()
    (stale / "log.csv").write_text("partial")
    with staged_folder(tmp_path / "res", kind="run") as st:
        (st / "log.csv").write_text("t\n")
    assert _names(tmp_path) == ["res"]


def test_full_disk_leaves_the_previous_result(tmp_path: Path) -> None:
    """A file-size limit makes writes fail with EFBIG, as a full disk fails with ENOSPC."""
    out = tmp_path / "res"
    with staged_folder(out, kind="run") as st:
        (st / "log.csv").write_text("first\n")
    code = f"""
import resource, signal, sys
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
resource.setrlimit(resource.RLIMIT_FSIZE, (1000, 1000))
from uamkit.output import staged_folder, write_atomic
try:
    with staged_folder({str(out)!r}, kind="run") as st:
        write_atomic(st / "log.csv", "x" * 100_000)
except OSError as exc:
    print(exc.errno)
    sys.exit(0)
sys.exit(1)
"""
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert int(proc.stdout) == 27  # EFBIG
    assert (out / "log.csv").read_text() == "first\n"
    assert _names(tmp_path) == ["res"]
    assert json.loads((out / MANIFEST).read_text())["files"] == ["log.csv"]


def test_manifest_missing_means_not_a_result(tmp_path: Path) -> None:
    assert read_manifest(tmp_path) is None
    (tmp_path / MANIFEST).write_text("{not json")
    assert read_manifest(tmp_path) is None
    os.remove(tmp_path / MANIFEST)


def test_atomic_path_keeps_the_suffix_and_the_old_file_on_failure(tmp_path: Path) -> None:
    target = tmp_path / "fig.png"
    target.write_bytes(b"old")
    seen: list[Path] = []
    with pytest.raises(KeyboardInterrupt), atomic_path(target) as tmp:
        seen.append(tmp)
        assert tmp.parent == tmp_path and tmp.name.startswith(".fig.png.part-")
        assert tmp.suffix == ".png"  # writers that choose the format by extension
        tmp.write_bytes(b"half")
        raise KeyboardInterrupt
    assert target.read_bytes() == b"old" and not seen[0].exists()
    with atomic_path(target) as tmp:
        tmp.write_bytes(b"new")
    assert target.read_bytes() == b"new"
    with pytest.raises(OSError, match="wrote no file"), atomic_path(target):
        pass
    assert target.read_bytes() == b"new"
    assert _names(tmp_path) == ["fig.png"]


def test_stale_parts_of_dead_writers_are_removed_live_ones_kept(tmp_path: Path) -> None:
    from uamkit.output import remove_stale_parts

    dead = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    stale = tmp_path / f".chunk-00001.parquet.part-{dead}-abcd.parquet"
    live = tmp_path / f".chunk-00002.parquet.part-{os.getpid()}-abcd.parquet"
    other = tmp_path / f".report.md.part-{dead}-abcd.md"
    for p in (stale, live, other):
        p.write_text("x")
    remove_stale_parts(tmp_path, "chunk-")
    assert _names(tmp_path) == sorted([live.name, other.name])
    remove_stale_parts(tmp_path)
    assert _names(tmp_path) == [live.name]


# --- kinds and the writer lock (issue 28) ---------------------------------------------


def _result(out: Path, kind: str) -> Path:
    with staged_folder(out, kind=kind) as st:
        (st / "a.txt").write_text(kind)
    return out


def test_folder_kind_reads_the_manifest_or_tune_json(tmp_path: Path) -> None:
    from uamkit.output import KINDS, folder_kind

    assert set(KINDS) == {"run", "sweep", "reproduce", "study", "study-report", "tune"} | {
        "tune-report",
        "compare-tuned",
        "study-ablation",
    }
    assert folder_kind(tmp_path / "absent") is None
    assert folder_kind(_result(tmp_path / "s", "sweep")) == "sweep"
    tune = tmp_path / "t"
    tune.mkdir()
    (tune / "tune.json").write_text(json.dumps({"kind": "tune"}))
    assert folder_kind(tune) == "tune"
    odd = tmp_path / "odd"
    odd.mkdir()
    for text in ("[1]", '{"kind": 3}', '{"kind": ""}', "{"):
        (odd / MANIFEST).write_text(text)
        assert folder_kind(odd) is None, text


@pytest.mark.parametrize(
    "old", ["study", "sweep", "tune", "reproduce", "compare-tuned", "study-ablation"]
)
def test_a_folder_of_another_kind_is_never_replaced(tmp_path: Path, old: str) -> None:
    from uamkit.output import check_replaceable

    out = tmp_path / "res"
    if old == "tune":
        out.mkdir()
        (out / "tune.json").write_text(json.dumps({"kind": "tune"}))
    else:
        _result(out, old)
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    what = {
        "study": "a campaign ('uamkit study run')",
        "sweep": "a sweep result ('uamkit sweep')",
        "tune": "a tuning study ('uamkit tune')",
        "reproduce": "a reproduction ('uamkit reproduce')",
        "compare-tuned": "a fair comparison ('uamkit study compare-tuned')",
        "study-ablation": "a sensor ablation ('uamkit study ablation')",
    }[old]
    expected = (
        f"output folder '{out}' holds {what}, not a run result ('uamkit run'): a folder of "
        f"kind '{old}' is never replaced by one of kind 'run'; choose a new or empty folder"
    )
    with pytest.raises(OutputFolderError) as info:
        check_replaceable(out, "run")
    assert str(info.value) == expected and info.value.path == str(out)
    with pytest.raises(OutputFolderError) as info, staged_folder(out, kind="run"):
        raise AssertionError("never reached")
    assert str(info.value) == expected
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert _names(tmp_path) == ["res"]  # no staging folder, no lock file left


def test_same_kind_replaced_empty_and_absent_accepted(tmp_path: Path) -> None:
    from uamkit.output import check_kind, check_replaceable

    out = _result(tmp_path / "res", "sweep")
    assert check_replaceable(out, "sweep") == out
    _result(out, "sweep")  # replaced whole, as before
    assert (out / "a.txt").read_text() == "sweep"
    (tmp_path / "empty").mkdir()
    assert check_replaceable(tmp_path / "empty", "run") == tmp_path / "empty"
    assert check_kind(tmp_path / "none", "study") == tmp_path / "none"
    # a non-empty folder that records no kind: its files are named
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("")
    with pytest.raises(OutputFolderError, match=r"holds files uamkit did not write \(notes.txt\)"):
        check_kind(tmp_path / "mine", "study")


def test_an_output_name_too_long_for_the_temporaries_is_refused(tmp_path: Path) -> None:
    from uamkit.output import NAME_MAX, check_replaceable, writer_lock

    assert NAME_MAX == 221
    ok = tmp_path / ("a" * NAME_MAX)
    _result(ok, "run")  # the longest name works: its staging sibling fits in 255 bytes
    assert read_manifest(ok) is not None
    long = tmp_path / ("b" * 300)
    expected = (
        f"output folder name '{'b' * 40}…' is too long (300 bytes; at most 221, uamkit writes "
        "temporary names beside it); choose a shorter name"
    )
    for attempt in (
        lambda: check_replaceable(long, "run"),
        lambda: writer_lock(long).__enter__(),
    ):
        with pytest.raises(OutputFolderError) as info:
            attempt()
        assert str(info.value) == expected
    assert _names(tmp_path) == [ok.name]


def test_a_second_writer_is_refused_and_the_lock_released(tmp_path: Path) -> None:
    from uamkit.output import writer_lock

    out = tmp_path / "res"
    with writer_lock(out) as held:
        assert held == out
        lock = tmp_path / ".res.uamkit-lock"
        assert lock.read_text() == f"{os.getpid()}\n"
        # flock locks belong to an open file: a second open in this process conflicts
        # exactly as another process would
        expected = (
            f"output folder '{out}' is being written by another uamkit process (pid "
            f"{os.getpid()}); wait for it to finish, or choose another folder"
        )
        with pytest.raises(OutputFolderError) as info, writer_lock(out):
            raise AssertionError("never reached")
        assert str(info.value) == expected
        with pytest.raises(OutputFolderError, match="is being written by another"):
            with staged_folder(out, kind="run"):
                raise AssertionError("never reached")
        assert not out.exists()
    assert _names(tmp_path) == []  # released: the lock file is gone
    with pytest.raises(RuntimeError), writer_lock(out):
        raise RuntimeError("boom")
    with writer_lock(out):  # released after a failure too
        pass
    assert _names(tmp_path) == []


def test_a_lock_that_cannot_be_created_is_one_error(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import errno

    import uamkit.output as output

    real = os.open

    def read_only(path: str, flags: int, mode: int = 0o777) -> int:
        if str(path).endswith(".uamkit-lock"):
            raise PermissionError(errno.EACCES, "Permission denied", str(path))
        return real(path, flags, mode)

    monkeypatch.setattr(output.os, "open", read_only)
    with pytest.raises(OutputFolderError) as info, output.writer_lock(tmp_path / "res"):
        raise AssertionError("never reached")
    assert str(info.value) == (
        f"output folder '{tmp_path / 'res'}': cannot write into '{tmp_path}': Permission denied"
    )


def test_a_lock_held_by_another_process(tmp_path: Path) -> None:
    out = tmp_path / "res"
    code = (
        "import sys, time\nfrom uamkit.output import writer_lock\n"
        f"with writer_lock({str(out)!r}):\n"
        "    print('locked', flush=True)\n    sys.stdin.readline()\n"
    )
    child = subprocess.Popen(
        [sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
    )
    assert child.stdout is not None and child.stdin is not None
    try:
        assert child.stdout.readline() == "locked\n"
        with pytest.raises(OutputFolderError) as info, staged_folder(out, kind="run"):
            raise AssertionError("never reached")
        assert f"is being written by another uamkit process (pid {child.pid});" in str(info.value)
    finally:
        child.stdin.close()
        child.wait(timeout=60)
    assert child.returncode == 0
    _result(out, "run")  # released when the holder exits
    assert _names(tmp_path) == ["res"]


def test_open_resumable_refuses_what_it_cannot_continue(tmp_path: Path) -> None:
    def ours(name: str) -> bool:
        return name in (MANIFEST, "report.md")

    out = tmp_path / "abl"
    assert open_resumable(out, "study-ablation", "an ablation", ours, False) is None
    out.mkdir()
    (out / ".hidden").write_text("", encoding="utf-8")  # hidden names are not looked at
    assert open_resumable(out, "study-ablation", "an ablation", ours, False) is None
    doc = {"uamkit_manifest": 1, "kind": "study-ablation", "status": "incomplete"}
    (out / MANIFEST).write_text(json.dumps(doc), encoding="utf-8")
    with pytest.raises(OutputFolderError) as e:
        open_resumable(out, "study-ablation", "an ablation", ours, False)
    assert str(e.value) == (
        f"output folder '{out}' holds an ablation (incomplete); pass --resume to continue "
        "it, or choose a new folder"
    )
    assert open_resumable(out, "study-ablation", "an ablation", ours, True) == doc
    (out / "notes.txt").write_text("", encoding="utf-8")
    with pytest.raises(OutputFolderError, match=r"did not write \(notes.txt\)"):
        open_resumable(out, "study-ablation", "an ablation", ours, True)
    with pytest.raises(OutputFolderError, match="study-ablation"):
        open_resumable(out, "compare-tuned", "a comparison", ours, True)
    with pytest.raises(OutputFolderError, match="exists and is not a folder"):
        open_resumable(out / "notes.txt", "study-ablation", "an ablation", ours, True)
