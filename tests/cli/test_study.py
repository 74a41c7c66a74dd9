"""Every CLI subcommand in-process (mutation testing, TESTING.md): that each option
reaches the function doing the work (the fakes record what they are called with), the
exact result lines, the files written and every refusal with its exit status."""

from __future__ import annotations

import errno
import json
from pathlib import Path

import pytest

import uamkit
from tests.cli.helpers import Recorder, raiser, study_summary
from tests.helpers import run_cli_cli_commands
from uamkit.cli import common
from uamkit.output import OutputFolderError


def test_study_run_options_reach_the_run(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    from uamkit import study

    rec = Recorder(study_summary(chunks_skipped=2, status="incomplete"))
    monkeypatch.setattr(study, "run", rec)
    dest = tmp_path / "c"
    argv = ["study", "run", "gusty-wind", "--out", str(dest), "--backend", "dask"]
    argv += ["--scheduler", "tcp://127.0.0.1:1", "--connect-timeout", "2.5", "--workers", "4"]
    argv += ["--threads", "5", "--chunk-size", "6", "--samples", "7", "--resume", "--progress"]
    code, out, err = run_cli_cli_commands(capsys, *argv)
    assert (code, err) == (0, "")
    assert rec.calls == [
        (
            ("gusty-wind", dest),
            {
                "backend": "dask",
                "scheduler": "tcp://127.0.0.1:1",
                "workers": 4,
                "threads": 5,
                "chunk_size": 6,
                "samples": 7,
                "resume": True,
                "timeout": 2.5,
                "progress": True,
            },
        )
    ]
    assert out == (
        "campaign gusty-wind: 3 chunks run, 2 finished before; 18 rows, 2 runs failed in "
        f"this call; status incomplete; dataset in {dest}\n"
    )


def test_study_run_defaults(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    from uamkit import study

    rec = Recorder(study_summary())
    monkeypatch.setattr(study, "run", rec)
    code, out, _ = run_cli_cli_commands(
        capsys, "study", "run", "c.toml", "--out", "o", "--workers", "1"
    )
    assert code == 0
    assert rec.calls == [
        (
            ("c.toml", Path("o")),
            {
                "backend": "local",
                "scheduler": None,
                "workers": 1,
                "threads": None,
                "chunk_size": None,
                "samples": None,
                "resume": False,
                "timeout": 10.0,
                "progress": False,
            },
        )
    ]
    assert out == (
        "campaign c.toml: 3 chunks run; 18 rows, 2 runs failed in this call; "
        "status complete; dataset in o\n"
    )


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--scheduler", "tcp://h:1"], "--scheduler needs --backend dask"),
        (["--connect-timeout", "0"], "--connect-timeout must be > 0 s, got 0"),
        (["--connect-timeout", "-1.5"], "--connect-timeout must be > 0 s, got -1.5"),
        (["--connect-timeout", "nan"], "--connect-timeout must be > 0 s, got nan"),
        (["--workers", "0"], "--workers must be an integer >= 1, got 0"),
        (["--threads", "0"], "--threads must be an integer >= 1, got 0"),
        (["--chunk-size", "-2"], "--chunk-size must be an integer >= 1, got -2"),
        (["--samples", "0"], "--samples must be an integer >= 1, got 0"),
    ],
)
def test_study_run_refusals(
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    extra: list[str],
    message: str,
) -> None:
    from uamkit import study

    rec = Recorder(study_summary())
    monkeypatch.setattr(study, "run", rec)
    code, out, err = run_cli_cli_commands(
        capsys, "study", "run", "gusty-wind", "--out", "o", *extra
    )
    assert (code, out, err) == (2, "", f"uamkit: error: {message}\n")
    assert rec.calls == []


def test_study_run_accepts_one_of_each(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    from uamkit import study

    rec = Recorder(study_summary())
    monkeypatch.setattr(study, "run", rec)
    argv = ["study", "run", "g", "--out", "o", "--workers", "1", "--threads", "1"]
    argv += ["--chunk-size", "1", "--samples", "1", "--connect-timeout", "0.001"]
    assert run_cli_cli_commands(capsys, *argv)[0] == 0
    assert rec.calls[0][1]["timeout"] == 0.001


def _study_errors() -> list[tuple[BaseException, int, str]]:
    from uamkit.study import CampaignError, StudyRunError

    return [
        (StudyRunError("a scheduler or a client needs backend 'dask'", usage=True), 2, ""),
        (StudyRunError("worker\n died"), 1, "worker died"),
        (CampaignError("invalid value for `samples`: 0"), 2, ""),
        (OutputFolderError("folder 'o' holds files uamkit did not write"), 2, ""),
        (uamkit.ScenarioError("bad field"), 2, ""),
        (
            OSError(errno.ENOSPC, "No space left on device"),
            1,
            "writing the campaign failed: No space left on device; the finished chunks are "
            "kept (continue with --resume)",
        ),
        (
            OSError("quota"),
            1,
            "writing the campaign failed: quota; the finished chunks are kept "
            "(continue with --resume)",
        ),
    ]


@pytest.mark.parametrize("case", range(7))
def test_study_run_errors(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, case: int
) -> None:
    from uamkit import study

    exc, status, message = _study_errors()[case]
    monkeypatch.setattr(study, "run", raiser(exc))
    code, out, err = run_cli_cli_commands(capsys, "study", "run", "gusty-wind", "--out", "o")
    assert (code, out, err) == (status, "", f"uamkit: error: {message or exc}\n")


def test_study_error_of_anything_else_is_a_failure() -> None:
    exc = common._study_error(RuntimeError("odd\n thing"))
    assert (str(exc), exc.status) == ("odd thing", 1)


REPORT = {
    "controllers": {
        "proposed": {"success_ci": [0.5, 0.9876], "success_rate": 0.75, "successes": 3, "runs": 4},
        "pid": {"success_ci": [None, None], "success_rate": None, "successes": 0, "runs": 0},
    }
}


def test_study_report_lines_and_option(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    from uamkit import study

    def write_report(folder: str, *, animate_worst: bool) -> Path:
        report = Path(folder) / "report"
        report.mkdir()
        (report / "report.json").write_text(json.dumps(REPORT), encoding="utf-8")
        return report / "report.md"

    rec = Recorder(write_report)
    monkeypatch.setattr(study, "write_report", rec)
    for flags, worst in (([], False), (["--animate-worst"], True)):
        folder = tmp_path / f"c{worst}"
        folder.mkdir()
        code, out, err = run_cli_cli_commands(capsys, "study", "report", str(folder), *flags)
        assert (code, err) == (0, "")
        assert rec.calls[-1] == ((str(folder),), {"animate_worst": worst})
        assert out.splitlines() == [
            "proposed: success 3/4 = 0.750, 95 % CI [0.500, 0.988]",
            "pid: success 0/0 = —, 95 % CI —",
            f"wrote {folder / 'report' / 'report.md'} and its figures",
        ]


def test_study_report_refusals(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    from uamkit import study

    missing = tmp_path / "missing"
    code, out, err = run_cli_cli_commands(capsys, "study", "report", str(missing))
    assert (code, out, err) == (2, "", f"uamkit: error: campaign folder '{missing}' not found\n")
    afile = tmp_path / "f"
    afile.write_text("x")
    code, _, err = run_cli_cli_commands(capsys, "study", "report", str(afile))
    assert (code, err) == (2, f"uamkit: error: campaign folder '{afile}' not found\n")
    for exc, status, message in _study_errors()[2:4]:
        monkeypatch.setattr(study, "write_report", raiser(exc))
        code, out, err = run_cli_cli_commands(capsys, "study", "report", str(tmp_path))
        assert (code, out, err) == (status, "", f"uamkit: error: {message or exc}\n")
    # a failed write of the report never speaks of the campaign's chunks (issue 28)
    kept = "the campaign and any previous report are intact"
    for exc, status, reason in (
        (OSError(errno.ENOSPC, "No space left on device"), 1, "No space left on device"),
        (OSError("quota"), 1, "quota"),
        (OSError(errno.EROFS, "Read-only file system"), 2, "Read-only file system"),
        (PermissionError(errno.EACCES, "Permission denied"), 2, "Permission denied"),
    ):
        monkeypatch.setattr(study, "write_report", raiser(exc))
        code, out, err = run_cli_cli_commands(capsys, "study", "report", str(tmp_path))
        assert (code, out, err) == (
            status,
            "",
            f"uamkit: error: writing the report into '{tmp_path}' failed: {reason}; {kept}\n",
        )


def test_study_list_exact(capsys: pytest.CaptureFixture[str]) -> None:
    from uamkit import study

    code, out, err = run_cli_cli_commands(capsys, "study", "list")
    assert (code, err) == (0, "")
    names = study.builtin_campaigns()
    assert names and out.splitlines() == [
        f"{n}  {study.load(n).description}".rstrip() for n in names
    ]
