"""``uamkit study ablation``: the options reach the ablation, the summary line, bad input
exits 2 with one line, a full disk exits 1."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from tests.cli.helpers import Recorder, assert_one_line_error, raiser, run_cli
from uamkit.study import ablation


def test_options_reach_the_ablation_and_the_line(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    doc: dict[str, Any] = {
        "table": {"none": {}, "all": {}}, "metric": "torque_variation", "reference": "proposed",
        "drivers": {"drives_alone": "noise", "drives_without": None},
    }  # fmt: skip
    rec = Recorder(ablation.AblationResult(tmp_path, 4, 2, tmp_path / "report.md", doc))
    monkeypatch.setattr(ablation, "run_ablation", rec)
    argv = ["study", "ablation", "sensor-ablation", "--out", str(tmp_path / "a"), "--samples",
            "3", "--resume", "--workers", "2"]  # fmt: skip
    code, out, err = run_cli(capsys, *argv)
    assert (code, err) == (0, "")
    ((args, kwargs),) = rec.calls
    assert args == ("sensor-ablation", tmp_path / "a")
    assert kwargs == {"samples": 3, "resume": True, "backend": "local", "scheduler": None,
                      "workers": 2, "timeout": 10.0, "progress": False}  # fmt: skip
    assert out == (
        "ablation sensor-ablation: 2 configurations, 4 chunks run, 2 finished before; "
        "torque_variation of proposed: largest alone noise, lowest when left out —; report in "
        f"{tmp_path / 'report.md'}\n"
    )


def test_bad_input_and_a_full_disk(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    out = str(tmp_path / "a")
    code, text, err = run_cli(capsys, "study", "ablation", "sensed-fair", "--out", out)
    assert (code, text) == (2, "")
    assert assert_one_line_error(err) == (
        "uamkit: error: campaign 'sensed-fair' has no `ablation` table (expected a table of "
        "configurations, each a table of `set` overrides)"
    )
    code, text, err = run_cli(capsys, "study", "ablation", "sensor-ablation", "--out", out,
                              "--samples", "0")  # fmt: skip
    assert (code, text) == (2, "")
    assert assert_one_line_error(err) == "uamkit: error: --samples must be an integer >= 1, got 0"
    monkeypatch.setattr(ablation, "run_ablation", raiser(OSError(28, "No space left on device")))
    code, text, err = run_cli(capsys, "study", "ablation", "sensor-ablation", "--out", out)
    assert (code, text) == (1, "")
    assert assert_one_line_error(err) == (
        "uamkit: error: writing the ablation failed: No space left on device; the finished "
        f"chunks are kept in '{out}' (continue with --resume)"
    )
    assert not Path(out).exists()
