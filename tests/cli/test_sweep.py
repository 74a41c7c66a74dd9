"""Exact CLI text the other tests only sample (found by mutation testing, TESTING.md).

Every CLI subcommand in-process (mutation testing, TESTING.md): that each option
reaches the function doing the work (the fakes record what they are called with), the
exact result lines, the files written and every refusal with its exit status.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import uamkit
from tests.cli.helpers import Recorder, raiser
from tests.helpers import run_cli_cli_commands
from uamkit.cli import common, main
from uamkit.output import read_manifest


def test_sweep_prints_its_exact_summary_and_header(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["sweep", "hover", "--vary", "payload.mass=0:0.5", "--vary", "payload.t_grasp=0:1"]
    code = main([*argv, "--samples", "2", "--seed", "3", "--set", "duration=0.2"])
    out = capsys.readouterr().out.splitlines()
    assert code == 0
    ctrl = uamkit.load_scenario("hover").to_dict()["controller"]["type"]
    assert out[0] == (
        f"sweep of hover, controller {ctrl}: 2 samples (seed 3), 0 failed; "
        "varied: payload.mass, payload.t_grasp"
    )
    assert out[1] == f"{'metric':<26}{'mean':>14}{'p95':>14}{'max':>14}"


# --- sweep ---------------------------------------------------------------------------------
def test_sweep_options_reach_the_sweep_and_the_files(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    import uamkit.sweep

    rec = Recorder(uamkit.sweep.sweep)
    monkeypatch.setattr(uamkit.sweep, "sweep", rec)
    out_dir = tmp_path / "sw"
    argv = ["sweep", "hover", "--vary", "payload.mass=0:0.5", "--vary", "plant.body_mass=1.5,2"]
    argv += ["--samples", "3", "--seed", "7", "--workers", "1", "--controller", "se3"]
    argv += ["--set", "duration=0.1", "--progress", "--out", str(out_dir)]
    code, out, err = run_cli_cli_commands(capsys, *argv)
    assert code == 0, err
    [(args, kwargs)] = rec.calls
    scenario, vary, samples = args
    assert scenario.duration == 0.1 and scenario.to_dict()["controller"]["type"] == "se3"
    assert vary == {"payload.mass": (0.0, 0.5), "plant.body_mass": [1.5, 2.0]}
    assert samples == 3 and kwargs == {"seed": 7, "workers": 1, "progress": True}
    expected = uamkit.sweep.sweep(scenario, vary, 3, seed=7)
    stats = expected.stats()
    lines = out.splitlines()
    assert lines[0] == (
        "sweep of hover, controller se3: 3 samples (seed 7), 0 failed; "
        "varied: payload.mass, plant.body_mass"
    )
    assert lines[1] == f"{'metric':<26}{'mean':>14}{'p95':>14}{'max':>14}"
    assert lines[2:-1] == [
        f"{n:<26}{s['mean']:>14.6g}{s['p95']:>14.6g}{s['max']:>14.6g}" for n, s in stats.items()
    ]
    assert lines[-1] == f"wrote sweep.csv, sweep.json, scenario.toml into {out_dir}"
    text = (out_dir / "sweep.json").read_text(encoding="utf-8")
    doc = json.loads(text)
    assert text == json.dumps(doc, indent=2) + "\n"
    assert doc == {
        "scenario": "hover",
        "controller": "se3",
        "samples": 3,
        "seed": 7,
        "vary": {"payload.mass": [0.0, 0.5], "plant.body_mass": [1.5, 2.0]},
        "failed": 0,
        "stats": json.loads(json.dumps(common.jsonable(stats))),
        "settings": ["duration=0.1"],
    }
    rows = (out_dir / "sweep.csv").read_text(encoding="utf-8").splitlines()
    assert len(rows) == 4
    assert uamkit.load_scenario(str(out_dir / "scenario.toml")).to_toml() == scenario.to_toml()
    manifest = read_manifest(out_dir)
    assert manifest is not None
    assert (manifest["kind"], manifest["scenario"], manifest["samples"], manifest["failed"]) == (
        "sweep",
        "hover",
        3,
        0,
    )
    assert sorted(manifest["files"]) == ["scenario.toml", "sweep.csv", "sweep.json"]


def test_sweep_defaults(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import uamkit.sweep

    class Stop(Exception):
        pass

    rec = Recorder(raiser(Stop()))
    monkeypatch.setattr(uamkit.sweep, "sweep", rec)
    with pytest.raises(Stop):
        main(["sweep", "hover", "--vary", "payload.mass=0:1"])
    [(args, kwargs)] = rec.calls
    assert args[2] == 100 and kwargs == {"seed": 0, "workers": None, "progress": False}
    assert args[0].to_toml() == uamkit.load_scenario("hover").to_toml()


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["sweep", "hover"], "sweep needs at least one --vary KEY=LOW:HIGH (or KEY=A,B,C)"),
        (["sweep", "nope", "--vary", "a=0:1"], "unknown scenario 'nope'"),
    ],
)
def test_sweep_refusals(capsys: pytest.CaptureFixture[str], argv: list[str], message: str) -> None:
    code, out, err = run_cli_cli_commands(capsys, *argv)
    assert (code, out) == (2, "")
    assert err.startswith(f"uamkit: error: {message}") and err.count("\n") == 1


def test_sweep_bad_vary_messages(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    from uamkit.sweep import parse_vary

    with pytest.raises(ValueError) as info:
        parse_vary("payload.mass")
    code, out, err = run_cli_cli_commands(capsys, "sweep", "hover", "--vary", "payload.mass")
    assert (code, out, err) == (2, "", f"uamkit: error: {info.value}\n")
    import uamkit.sweep

    monkeypatch.setattr(uamkit.sweep, "sweep", raiser(uamkit.ScenarioError("no\n field")))
    code, out, err = run_cli_cli_commands(capsys, "sweep", "hover", "--vary", "payload.mass=0:1")
    assert (code, out, err) == (2, "", "uamkit: error: --vary: no field\n")


def test_sweep_checks_the_out_folder_first(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    import uamkit.sweep

    rec = Recorder()
    monkeypatch.setattr(uamkit.sweep, "sweep", rec)
    blocker = tmp_path / "f"
    blocker.write_text("x")
    code, out, err = run_cli_cli_commands(
        capsys, "sweep", "hover", "--vary", "payload.mass=0:1", "--out", str(blocker / "o")
    )
    assert (code, out) == (2, "") and str(blocker) in err and rec.calls == []
