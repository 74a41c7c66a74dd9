"""``uamkit study run`` / ``study report`` and the folders of other commands (issue 28):
a campaign is never replaced by another command, resume repairs bad chunks, an edited
campaign is compared by meaning, one writer at a time, and every refusal is one line."""

from __future__ import annotations

import hashlib
import json
import os
import resource
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from uamkit import study
from uamkit.cli import main
from uamkit.output import read_manifest

CAMPAIGN = """name = "folders"
scenario = "hover"
controllers = ["proposed"]
samples = 4
chunk_size = 2
[set]
duration = {duration}
[vary."payload.mass"]
distribution = "uniform"
low = 0.0
high = 0.5
"""


def write_campaign(path: Path, duration: str = "1", name: str = "folders") -> Path:
    text = CAMPAIGN.format(duration=duration).replace('"folders"', json.dumps(name))
    path.write_text(text, encoding="utf-8")
    return path


def cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def snapshot(folder: Path) -> dict[str, str]:
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


@pytest.fixture(scope="module")
def campaign_folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A complete campaign folder (two chunks), never modified: copy it."""
    root = tmp_path_factory.mktemp("campaign")
    summary = study.run(write_campaign(root / "c.toml"), root / "C")
    assert summary.status == "complete"
    return root / "C"


def copy_of(src: Path, dst: Path) -> Path:
    for p in src.rglob("*"):
        target = dst / p.relative_to(src)
        if p.is_dir():
            target.mkdir(parents=True, exist_ok=True)
        else:
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(p.read_bytes())
    return dst


@pytest.mark.parametrize(
    "argv",
    [
        ["run", "hover", "--set", "duration=0.1"],
        [
            "sweep",
            "hover",
            "--vary",
            "payload.mass=0:0.5",
            "--samples",
            "2",
            "--set",
            "duration=0.1",
        ],
        ["reproduce"],
    ],
    ids=["run", "sweep", "reproduce"],
)
def test_a_campaign_is_never_replaced_by_another_command(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, campaign_folder: Path, argv: list[str]
) -> None:
    out = copy_of(campaign_folder, tmp_path / "C")
    before = snapshot(out)
    code, stdout, err = cli(capsys, *argv, "--out", str(out))
    kind = {"run": "a run result ('uamkit run')", "sweep": "a sweep result ('uamkit sweep')"}
    kind["reproduce"] = "a reproduction ('uamkit reproduce')"
    assert (code, stdout) == (2, "")
    assert err == (
        f"uamkit: error: output folder '{out}' holds a campaign ('uamkit study run'), not "
        f"{kind[argv[0]]}: a folder of kind 'study' is never replaced by one of kind "
        f"'{argv[0]}'; choose a new or empty folder\n"
    )
    assert snapshot(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["C"]


def test_a_run_folder_is_not_taken_for_a_campaign(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    out = tmp_path / "R"
    assert cli(capsys, "run", "hover", "--set", "duration=0.1", "--out", str(out))[0] == 0
    before = snapshot(out)
    code, _, err = cli(
        capsys,
        "study",
        "run",
        str(write_campaign(tmp_path / "c.toml")),
        "--out",
        str(out),
        "--resume",
    )
    assert code == 2 and err == (
        f"uamkit: error: output folder '{out}' holds a run result ('uamkit run'), not a "
        "campaign ('uamkit study run'): a folder of kind 'run' is never replaced by one of "
        "kind 'study'; choose a new or empty folder\n"
    )
    assert snapshot(out) == before


def test_resume_recomputes_a_bad_chunk_with_a_notice(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, campaign_folder: Path
) -> None:
    out = copy_of(campaign_folder, tmp_path / "C")
    camp = write_campaign(tmp_path / "c.toml")
    chunk = out / "data" / "chunk-00001.parquet"
    chunk.write_bytes(chunk.read_bytes()[:50])
    code, _, err = cli(capsys, "study", "report", str(out))
    assert (code, err) == (2, f"uamkit: error: chunk file '{chunk}': checksum mismatch\n")
    code, stdout, err = cli(capsys, "study", "run", str(camp), "--out", str(out), "--resume")
    assert code == 0, err
    assert err == "uamkit: chunk 1: checksum mismatch, recomputing\n"
    assert "1 chunks run, 1 finished before; 4 rows" in stdout
    assert snapshot(out / "data") == snapshot(campaign_folder / "data")  # bit-identical
    assert read_manifest(out)["status"] == "complete"  # type: ignore[index]
    code, _, err = cli(capsys, "study", "report", str(out))
    assert code == 0, err


def test_an_edited_campaign_is_compared_by_meaning(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, campaign_folder: Path
) -> None:
    out = copy_of(campaign_folder, tmp_path / "C")
    same = write_campaign(tmp_path / "same.toml", duration="1.0")  # was `duration = 1`
    code, stdout, err = cli(capsys, "study", "run", str(same), "--out", str(out), "--resume")
    assert (code, err) == (0, "")
    assert "0 chunks run, 2 finished before; 4 rows" in stdout
    manifest = read_manifest(out)
    original = read_manifest(campaign_folder)
    assert manifest is not None and original is not None
    assert manifest["identity"] == original["identity"]
    assert manifest["campaign"]["set"] == original["campaign"]["set"]  # the stored form stays
    code, stdout, err = cli(capsys, "study", "run", str(same), "--out", str(out), "--resume")
    assert (code, err) == (0, "") and "0 chunks run, 2 finished before" in stdout  # again
    other = write_campaign(tmp_path / "other.toml", duration="2.0")
    before = snapshot(out)
    code, _, err = cli(capsys, "study", "run", str(other), "--out", str(out), "--resume")
    assert (code, err) == (
        2,
        f"uamkit: error: output folder '{out}' holds a different campaign ('folders'): its "
        "`set.duration` (stored 1, now 2.0) differs; choose a new folder\n",
    )
    assert snapshot(out) == before


def test_a_name_with_a_line_break_is_one_line(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    camp = write_campaign(tmp_path / "c.toml", name="two\nlines")
    code, _, err = cli(capsys, "study", "run", str(camp), "--out", str(tmp_path / "o"))
    assert (code, err) == (
        2,
        'uamkit: error: invalid value for `name`: "two\\nlines" (expected one line of text '
        "without control characters)\n",
    )
    assert not (tmp_path / "o").exists()


def test_an_output_name_too_long_is_exit_2_and_claims_nothing(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    camp = write_campaign(tmp_path / "c.toml")
    long = tmp_path / ("x" * 300)
    code, stdout, err = cli(capsys, "study", "run", str(camp), "--out", str(long))
    assert (code, stdout) == (2, "")
    assert err == (
        f"uamkit: error: output folder name '{'x' * 40}…' is too long (300 bytes; at most 221, "
        "uamkit writes temporary names beside it); choose a shorter name\n"
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.toml"]


def test_a_second_writer_of_a_campaign_is_refused(tmp_path: Path) -> None:
    """Another process holds the folder's writer lock (as a running ``study run`` does):
    ``study run`` on the same folder is refused at once and writes nothing."""
    out = tmp_path / "C"
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import sys\nfrom uamkit.output import writer_lock\n"
            f"with writer_lock({str(out)!r}):\n"
            "    print('locked', flush=True)\n    sys.stdin.readline()\n",
        ],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    assert holder.stdout is not None and holder.stdin is not None
    camp = write_campaign(tmp_path / "c.toml")
    try:
        assert holder.stdout.readline() == "locked\n"
        proc = subprocess.run(
            [sys.executable, "-m", "uamkit.cli", "study", "run", str(camp), "--out", str(out)],
            capture_output=True,
            text=True,
            timeout=300,
        )
    finally:
        holder.stdin.close()
        holder.wait(timeout=60)
    assert (proc.returncode, proc.stdout) == (2, ""), proc.stderr
    assert proc.stderr == (
        f"uamkit: error: output folder '{out}' is being written by another uamkit process "
        f"(pid {holder.pid}); wait for it to finish, or choose another folder\n"
    )
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.toml"]  # the lock file is gone


def test_a_full_disk_during_the_report_keeps_everything(
    tmp_path: Path, campaign_folder: Path
) -> None:
    out = copy_of(campaign_folder, tmp_path / "C")
    assert main(["study", "report", str(out)]) == 0
    before = snapshot(out)

    def small_files() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (2000, 2000))

    proc = subprocess.run(
        [sys.executable, "-m", "uamkit.cli", "study", "report", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
        preexec_fn=small_files,
    )
    assert (proc.returncode, proc.stdout) == (1, ""), proc.stderr
    assert proc.stderr == (
        f"uamkit: error: writing the report into '{out}' failed: File too large; the campaign "
        "and any previous report are intact\n"
    )
    assert snapshot(out) == before
    assert sorted(os.listdir(out)) == ["data", "manifest.json", "report"]
