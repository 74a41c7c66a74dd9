"""Every CLI subcommand in-process (mutation testing, TESTING.md): that each option
reaches the function doing the work (the fakes record what they are called with), the
exact result lines, the files written and every refusal with its exit status."""

from __future__ import annotations

import sys
import types
from pathlib import Path
from typing import Any

import pytest

from tests.cli.helpers import Recorder, raiser
from tests.helpers import run_cli_cli_commands
from uamkit.cli import main
from uamkit.output import OutputFolderError


# --- tune ----------------------------------------------------------------------------------
def tune_result(tmp_path: Path) -> Any:
    from uamkit.tune import TuneResult
    from uamkit.tune.objective import Score

    def score(v: float) -> Score:
        return Score(value=v, failed=0, samples=1, metric_mean=v)

    return TuneResult(
        folder=tmp_path,
        trials=5,
        ran=3,
        best_gains={},
        best=score(0.1234567),
        defaults=score(2.0),
        validation_best=score(0.5),
        validation_defaults=score(1e-7),
        report=tmp_path / "report.md",
    )


def test_tune_options_reach_the_tuner(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    import uamkit.tune

    rec = Recorder(tune_result(tmp_path))
    monkeypatch.setattr(uamkit.tune, "tune", rec)
    argv = ["tune", "se3", "--campaign", "gusty-wind", "--trials", "4", "--samples", "3"]
    argv += ["--validate", "2", "--out", str(tmp_path / "t"), "--resume", "--sampler", "cmaes"]
    argv += ["--seed", "9", "--gains", "k_x,,k_v", "--range", "k_x=1:2", "--range", "k_v=1:9:log"]
    argv += ["--parallel", "2", "--backend", "dask", "--scheduler", "tcp://h:1", "--workers", "6"]
    code, out, err = run_cli_cli_commands(capsys, *argv, "--progress")
    assert (code, err) == (0, "")
    assert rec.calls == [
        (
            ("se3",),
            {
                "out": tmp_path / "t",
                "campaign": "gusty-wind",
                "scenario": None,
                "trials": 4,
                "samples": 3,
                "validate": 2,
                "seed": 9,
                "sampler": "cmaes",
                "gains": ["k_x", "k_v"],
                "ranges": {"k_x": (1.0, 2.0), "k_v": (1.0, 9.0, "log")},
                "parallel": 2,
                "resume": True,
                "backend": "dask",
                "scheduler": "tcp://h:1",
                "workers": 6,
                "progress": True,
            },
        )
    ]
    assert out == (
        "tune se3: 5 trials (3 now); objective on the tuning samples: best 0.123457, "
        "defaults 2; on the validation samples: best 0.5, defaults 1e-07; "
        f"report in {tmp_path / 'report.md'}\n"
    )


def test_tune_defaults(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    import uamkit.tune

    rec = Recorder(tune_result(tmp_path))
    monkeypatch.setattr(uamkit.tune, "tune", rec)
    code, _, _ = run_cli_cli_commands(
        capsys, "tune", "pid", "--scenario", "hover", "--trials", "2", "--out", "t"
    )
    assert code == 0
    assert rec.calls == [
        (
            ("pid",),
            {
                "out": Path("t"),
                "campaign": None,
                "scenario": "hover",
                "trials": 2,
                "samples": None,
                "validate": None,
                "seed": 0,
                "sampler": "tpe",
                "gains": None,
                "ranges": {},
                "parallel": 1,
                "resume": False,
                "backend": "local",
                "scheduler": None,
                "workers": None,
                "progress": False,
            },
        )
    ]


def test_tune_scheduler_needs_dask(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    import uamkit.tune

    rec = Recorder(tune_result(tmp_path))
    monkeypatch.setattr(uamkit.tune, "tune", rec)
    argv = ["tune", "pid", "--scenario", "hover", "--out", "t", "--trials", "2"]
    argv += ["--scheduler", "tcp://h:1"]
    code, out, err = run_cli_cli_commands(capsys, *argv)
    assert (code, out, err) == (2, "", "uamkit: error: --scheduler needs --backend dask\n")
    assert rec.calls == []
    code, _, _ = run_cli_cli_commands(capsys, *argv, "--backend", "dask")
    assert code == 0 and rec.calls[0][1]["scheduler"] == "tcp://h:1"


def test_tune_controller_class(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    import uamkit.tune

    rec = Recorder(tune_result(tmp_path))
    monkeypatch.setattr(uamkit.tune, "tune", rec)
    mod = types.ModuleType("mut_cli_controllers")

    class Mine:
        pass

    mod.Mine = Mine  # type: ignore[attr-defined]
    mod.not_a_class = 3  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "mut_cli_controllers", mod)
    argv = ["--scenario", "hover", "--trials", "1", "--out", str(tmp_path / "t")]
    code, out, err = run_cli_cli_commands(capsys, "tune", "mut_cli_controllers:Mine", *argv)
    assert (code, err) == (0, "")
    assert rec.calls[0][0] == (Mine,)
    assert out.startswith("tune mut_cli_controllers:Mine: 5 trials")
    code, out, err = run_cli_cli_commands(capsys, "tune", "mut_cli_controllers:not_a_class", *argv)
    assert (code, out) == (2, "")
    assert err == "uamkit: error: 'mut_cli_controllers:not_a_class' is not a class\n"
    code, out, err = run_cli_cli_commands(capsys, "tune", "mut_cli_controllers:Gone", *argv)
    assert (code, out) == (2, "")
    assert err == (
        "uamkit: error: cannot load controller class 'mut_cli_controllers:Gone': module "
        "'mut_cli_controllers' has no attribute 'Gone'\n"
    )
    code, _, err = run_cli_cli_commands(capsys, "tune", "no_such_module_xyz:C", *argv)
    assert code == 2
    assert err == (
        "uamkit: error: cannot load controller class 'no_such_module_xyz:C': "
        "No module named 'no_such_module_xyz'\n"
    )


def test_tune_errors(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    import uamkit.tune
    from uamkit.study import StudyRunError
    from uamkit.tune import TuneError

    argv = ["tune", "se3", "--scenario", "hover", "--trials", "1", "--out", str(tmp_path)]
    cases: list[tuple[BaseException, int, str]] = [
        (TuneError("unknown gain `k_zz`\n (known: k_x)"), 2, "unknown gain `k_zz` (known: k_x)"),
        (OutputFolderError("folder holds another study"), 2, "folder holds another study"),
        (uamkit.ScenarioError("bad"), 2, "bad"),
        (StudyRunError("cannot reach\n it", usage=True), 2, "cannot reach it"),
        (StudyRunError("worker died"), 1, "worker died"),
    ]
    for exc, status, message in cases:
        monkeypatch.setattr(uamkit.tune, "tune", raiser(exc))
        code, out, err = run_cli_cli_commands(capsys, *argv)
        assert (code, out, err) == (status, "", f"uamkit: error: {message}\n")
    monkeypatch.setattr(uamkit.tune, "tune", raiser(ZeroDivisionError("bug")))
    with pytest.raises(ZeroDivisionError):
        main(argv)
    code, _, err = run_cli_cli_commands(
        capsys, *argv[:-2], "--out", str(tmp_path), "--range", "k_x"
    )
    assert code == 2
    assert err == (
        "uamkit: error: invalid --range 'k_x' (expected NAME=LOW:HIGH or NAME=LOW:HIGH:log)\n"
    )
