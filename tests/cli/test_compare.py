"""``uamkit study compare-tuned``: the options reach the comparison, the summary line,
bad input exits 2 with one line, a failure while writing exits 1; one real tiny run."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import pytest

from tests.cli.helpers import Recorder, assert_one_line_error, raiser, run_cli
from uamkit.tune import compare
from uamkit.tune.compare import CompareResult


def _fake(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> Recorder:
    doc: dict[str, Any] = {
        "ranking": {"metric": "position_rmse", "rows": [
            {"controller": "pid", "mean": 0.0123456}, {"controller": "se3", "mean": None}]},
        "claim": {"verdict": "reversed"},
    }  # fmt: skip
    result = CompareResult(tmp_path, ("pid",), ("se3",), 3, 1, tmp_path / "report.md", doc)
    rec = Recorder(result)
    monkeypatch.setattr(compare, "compare_tuned", rec)
    return rec


def test_options_reach_the_comparison_and_the_line(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    rec = _fake(monkeypatch, tmp_path)
    argv = ["study", "compare-tuned", "sensed-fair", "--trials", "7", "--samples", "3",
            "--validate", "4", "--seed", "9", "--sampler", "cmaes", "--campaign-samples", "12",
            "--out", str(tmp_path / "o"), "--resume", "--workers", "2"]  # fmt: skip
    code, out, err = run_cli(capsys, *argv)
    assert (code, err) == (0, "")
    ((args, kwargs),) = rec.calls
    assert args == ("sensed-fair", tmp_path / "o")
    assert kwargs == {
        "trials": 7, "samples": 3, "validate": 4, "seed": 9, "sampler": "cmaes",
        "campaign_samples": 12, "resume": True, "backend": "local", "scheduler": None,
        "workers": 2, "timeout": 10.0, "progress": False,
    }  # fmt: skip
    assert out == (
        "compare-tuned sensed-fair: 1 controllers tuned now (1 tuned before); campaign 3 "
        "chunks run, 1 finished before; mean position_rmse: pid 0.01235, se3; verdict on the "
        f"paper's claim: reversed; report in {tmp_path / 'report.md'}\n"
    )


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--trials", "0"], "--trials must be an integer >= 1, got 0"),
        (["--trials", "1", "--samples", "0"], "--samples must be an integer >= 1, got 0"),
        (["--trials", "1", "--campaign-samples", "0"],
         "--campaign-samples must be an integer >= 1, got 0"),
        (["--trials", "1", "--seed", "-2"], "--seed must be an integer >= 0, got -2"),
        (["--trials", "1", "--scheduler", "tcp://x:1"], "--scheduler needs --backend dask"),
        (["--trials", "1", "--backend", "dask", "--connect-timeout", "0"],
         "--connect-timeout must be > 0 s, got 0"),
    ],
)  # fmt: skip
def test_bad_options_exit_2_with_one_line(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, argv: list[str], message: str
) -> None:
    code, out, err = run_cli(
        capsys, "study", "compare-tuned", "sensed-fair", "--out", str(tmp_path / "o"), *argv
    )
    assert (code, out) == (2, "")
    assert assert_one_line_error(err) == f"uamkit: error: {message}"
    assert not (tmp_path / "o").exists()


def test_a_bad_campaign_and_a_full_disk(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    bad = tmp_path / "c.toml"
    bad.write_text(
        'name = "c"\nscenario = "hover"\ncontrollers = [{type = "se3", gains = {k_x = 2.0}}]\n'
        'samples = 2\n[vary."payload.mass"]\ndistribution = "uniform"\nlow = 0.0\n'
        "high = 1.0\n"
    )
    code, out, err = run_cli(capsys, "study", "compare-tuned", str(bad), "--trials", "1",
                             "--out", str(tmp_path / "o"))  # fmt: skip
    assert (code, out) == (2, "")
    assert assert_one_line_error(err) == (
        'uamkit: error: invalid value for `controllers[0].gains`: {"k_x": 2.0} (expected no gains: '
        "compare-tuned tunes every controller from its defaults)"
    )
    full = OSError(28, "No space left on device")
    monkeypatch.setattr(compare, "compare_tuned", raiser(full))
    code, out, err = run_cli(capsys, "study", "compare-tuned", "sensed-fair", "--trials", "1",
                             "--out", str(tmp_path / "o"))  # fmt: skip
    assert (code, out) == (1, "")
    assert assert_one_line_error(err) == (
        "uamkit: error: writing the comparison failed: No space left on device; the finished "
        f"parts are kept in '{tmp_path / 'o'}' (continue with --resume)"
    )


def test_a_tiny_comparison_runs_from_the_command_line(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    campaign = tmp_path / "tiny.toml"
    campaign.write_text(
        'name = "tiny"\nscenario = "paper-attitude-s1-mocap"\n'
        'controllers = ["proposed", "baseline"]\nsamples = 3\nchunk_size = 2\nseed = 5\n'
        "[set]\nduration = 1.0\nmetrics = { from = 0.5 }\n"
        '[vary."payload.mass"]\ndistribution = "uniform"\nlow = 0.5\nhigh = 1.5\n'
        '[vary."sensors.seed"]\ndistribution = "choice"\nvalues = [1, 2, 3]\n'
        '[report]\nprimary = "position_rmse"\nbootstrap = 200\n',
        encoding="utf-8",
    )
    out = tmp_path / "o"
    argv = ["study", "compare-tuned", str(campaign), "--trials", "2", "--samples", "2",
            "--out", str(out)]  # fmt: skip
    code, text, err = run_cli(capsys, *argv)
    assert (code, err) == (0, "")
    assert text.startswith(f"compare-tuned {campaign}: 2 controllers tuned now; campaign 2 chunks")
    doc = json.loads((out / "report.json").read_text(encoding="utf-8"))
    assert doc["command"] == (
        f"uamkit study compare-tuned {campaign} --trials 2 --samples 2 --validate 2 --seed 0 "
        "--out DIR"
    )
    assert f"verdict on the paper's claim: {doc['claim']['verdict']};" in text
    code, text, err = run_cli(capsys, *argv)  # again, without --resume
    assert code == 2 and text == ""
    assert assert_one_line_error(err) == (
        f"uamkit: error: output folder '{out}' holds a comparison (complete); pass "
        "--resume to continue it, or choose a new folder"
    )


@pytest.mark.slow
@pytest.mark.subprocess
def test_a_comparison_killed_while_tuning_resumes_and_keeps_the_finished_tuning(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """SIGKILL as soon as the first controller's tuning is recorded (the second takes
    10 trials more, a second or more on any machine; the manifest is polled every 10 ms):
    the resumed comparison tunes only the other, and the first one's journal is
    untouched."""
    import os
    import signal
    import subprocess
    import time

    from tests.cli.helpers import CLI
    from uamkit.output import read_manifest

    campaign = tmp_path / "three.toml"
    campaign.write_text(
        'name = "three"\nscenario = "hover"\ncontrollers = ["se3", "pid"]\n'
        "samples = 2\n[set]\nduration = 0.5\n"
        '[vary."payload.mass"]\ndistribution = "uniform"\nlow = 0.0\nhigh = 0.5\n',
        encoding="utf-8",
    )
    out = tmp_path / "o"
    argv = [str(campaign), "--trials", "10", "--samples", "1", "--out", str(out)]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    proc = subprocess.Popen(
        [*CLI, "study", "compare-tuned", *argv], env=env,
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    deadline = time.monotonic() + 120
    doc: dict[str, Any] | None = None
    while time.monotonic() < deadline and proc.poll() is None:
        try:
            doc = read_manifest(out)
        except ValueError:  # a manifest being replaced: read it again
            doc = None
        if doc is not None and doc.get("tuned"):
            break
        time.sleep(0.01)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    assert doc is not None and list(doc["tuned"]) == ["se3"], doc
    journal = (out / "tune-se3" / "journal.log").read_bytes()
    code, text, err = run_cli(capsys, "study", "compare-tuned", *argv, "--resume")
    assert (code, err) == (0, "")
    assert "1 controllers tuned now (1 tuned before)" in text
    assert (out / "tune-se3" / "journal.log").read_bytes() == journal
    final = read_manifest(out)
    assert final is not None and final["status"] == "complete"
    assert final["tuned"]["se3"] == doc["tuned"]["se3"]
