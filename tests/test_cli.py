"""The ``uamkit`` command line (``uamkit.cli.main``), in-process plus one console-script run."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import types
from pathlib import Path
from typing import Any

import pytest

import uamkit
from uamkit.cli import main

PAPER_SCENARIOS = ("paper-position", "paper-attitude-s1", "paper-attitude-s2")
RUN_FILES = (
    "log.csv",
    "summary.json",
    "scenario.toml",
    "position.png",
    "attitude.png",
    "estimate.png",
    "path3d.png",
)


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


@pytest.fixture
def no_simulation(monkeypatch: pytest.MonkeyPatch) -> None:
    """Makes any simulation fail the test (for errors that must come before running)."""

    def boom(*args: Any, **kwargs: Any) -> Any:
        raise AssertionError("a simulation ran before the input was checked")

    monkeypatch.setattr(uamkit, "simulate", boom)
    monkeypatch.setattr(uamkit, "run_batch", boom)


# --- scenarios, help, version --------------------------------------------------------


def test_scenarios_lists_the_paper_scenarios(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run_cli(capsys, "scenarios")
    assert code == 0 and err == ""
    names = [line.split()[0] for line in out.splitlines()]
    assert names == uamkit.scenarios()
    for name in PAPER_SCENARIOS:
        assert name in names
    line = next(line for line in out.splitlines() if line.startswith("paper-attitude-s1"))
    assert line.split(maxsplit=1)[1] == uamkit.load_scenario("paper-attitude-s1").description


@pytest.mark.parametrize(
    "argv",
    [
        ["--help"],
        ["run", "--help"],
        ["reproduce", "--help"],
        ["scenarios", "--help"],
        ["fmu", "--help"],
        ["fmu", "build", "--help"],
    ],
)
def test_help_exits_0(capsys: pytest.CaptureFixture[str], argv: list[str]) -> None:
    code, out, err = run_cli(capsys, *argv)
    assert code == 0 and err == ""
    assert out.startswith("usage: uamkit")


def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run_cli(capsys, "--version")
    assert code == 0
    assert out.strip() == f"uamkit {uamkit.__version__}"


@pytest.mark.parametrize(
    "argv", [[], ["frobnicate"], ["run"], ["fmu"], ["fmu", "build", "--fmi", "4"]]
)
def test_bad_usage_is_one_line_and_exit_2(
    capsys: pytest.CaptureFixture[str], argv: list[str]
) -> None:
    code, out, err = run_cli(capsys, *argv)
    assert code == 2 and out == ""
    assert_one_line_error(err)


# --- run -------------------------------------------------------------------------


def test_run_hover_writes_the_files(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    out_dir = tmp_path / "new" / "run"  # created, parents included
    code, out, err = run_cli(capsys, "run", "hover", "--out", str(out_dir))
    assert code == 0, err
    assert err == ""  # stderr is not a terminal: no progress bar
    for name in RUN_FILES:
        assert (out_dir / name).stat().st_size > 0, name
    expected = uamkit.simulate("hover")
    doc = json.loads((out_dir / "summary.json").read_text(encoding="utf-8"))
    assert doc["scenario"] == "hover" and doc["controller"] == expected.controller
    assert doc["rows"] == len(expected.t)
    assert doc["summary"]["position_rmse"] == pytest.approx(
        list(expected.summary()["position_rmse"])
    )
    lines = (out_dir / "log.csv").read_text(encoding="utf-8").splitlines()
    assert len(lines) == len(expected.t) + 1  # header + one row per sample
    assert lines[0].split(",")[0] == "t"
    reloaded = uamkit.load_scenario(str(out_dir / "scenario.toml"))
    assert reloaded.to_toml() == expected.scenario.to_toml()
    assert "position_rmse_x (m)" in out and "scenario hover" in out
    assert (out_dir / "path3d.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_run_prints_the_summary_table(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run_cli(
        capsys, "run", "paper-attitude-s1", "--controller", "baseline", "--set", "duration=2"
    )
    assert code == 0 and err == ""
    assert "controller baseline" in out and "201 rows" in out
    expected = uamkit.simulate("paper-attitude-s1", "baseline", duration=2.0).summary()
    # One line per axis, named as in CSV and sweep files (attitude_rmse_phi, ...).
    rows = {line.split()[0]: line for line in out.splitlines() if line.startswith("attitude_rmse")}
    names = ["attitude_rmse_phi", "attitude_rmse_theta", "attitude_rmse_psi"]
    assert sorted(rows) == sorted(names)
    numbers = [float(rows[n].split()[-1]) for n in names]
    assert numbers == pytest.approx(list(expected["attitude_rmse"]), rel=1e-5)
    settling = next(line for line in out.splitlines() if line.startswith("estimate_settling"))
    if expected["estimate_settling"] is None:
        assert settling.split()[-1] == "—"


def test_run_from_a_toml_path(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    path = tmp_path / "short.toml"
    path.write_text(
        uamkit.load_scenario("hover").with_override("duration", "1").to_toml(), encoding="utf-8"
    )
    code, out, err = run_cli(capsys, "run", str(path))
    assert code == 0, err
    assert "101 rows" in out


def test_progress_bar_on_request(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run_cli(capsys, "run", "hover", "--set", "duration=1", "--progress")
    assert code == 0
    assert "run hover" in err


@pytest.mark.parametrize(
    "setting, key",
    [
        ("plant.no_such_field=1", "plant.no_such_field"),
        ("no_such_table.x=1", "no_such_table"),
        ("plant.body_mass=-1", "plant.body_mass"),
        ("plant.body_mass=heavy", "plant.body_mass"),
        ("plant.body_mass", "plant.body_mass"),
        ("plant.body_mass=", "plant.body_mass"),
        ("=2.0", "=2.0"),
    ],
)
def test_bad_set_exits_2_naming_the_key(
    capsys: pytest.CaptureFixture[str], setting: str, key: str, no_simulation: None
) -> None:
    code, out, err = run_cli(capsys, "run", "hover", "--set", setting)
    assert code == 2 and out == ""
    assert_one_line_error(err, "--set", key)


def test_unknown_scenario_lists_the_known_names(
    capsys: pytest.CaptureFixture[str], no_simulation: None
) -> None:
    code, out, err = run_cli(capsys, "run", "no-such-scenario")
    assert code == 2 and out == ""
    assert_one_line_error(err, "no-such-scenario", *uamkit.scenarios())


def test_missing_scenario_file(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, no_simulation: None
) -> None:
    missing = tmp_path / "missing.toml"
    code, _, err = run_cli(capsys, "run", str(missing))
    assert code == 2
    assert_one_line_error(err, str(missing))


def test_invalid_scenario_file(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, no_simulation: None
) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "bad"\nduration = -5.0\n', encoding="utf-8")
    code, _, err = run_cli(capsys, "run", str(bad))
    assert code == 2
    assert_one_line_error(err, "duration")


def test_unknown_controller(capsys: pytest.CaptureFixture[str], no_simulation: None) -> None:
    code, _, err = run_cli(capsys, "run", "hover", "--controller", "no-such-controller")
    assert code == 2
    assert_one_line_error(err, "no-such-controller")


@pytest.mark.parametrize("command", ["run", "reproduce"])
@pytest.mark.parametrize("under", ["", "sub"])
def test_unusable_out_dir_exits_2_before_running(
    capsys: pytest.CaptureFixture[str],
    tmp_path: Path,
    no_simulation: None,
    command: str,
    under: str,
) -> None:
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder\n", encoding="utf-8")
    target = blocker / under if under else blocker
    argv = ["run", "hover"] if command == "run" else ["reproduce"]
    code, out, err = run_cli(capsys, *argv, "--out", str(target))
    assert code == 2 and out == ""
    assert_one_line_error(err, str(target))
    assert blocker.read_text(encoding="utf-8") == "not a folder\n"


def test_divergence_exits_1(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    def diverge(*args: Any, **kwargs: Any) -> Any:
        raise uamkit.DivergenceError("simulation diverged at t = 1.2300 s: omega[1] = inf")

    monkeypatch.setattr(uamkit, "simulate", diverge)
    code, out, err = run_cli(capsys, "run", "hover")
    assert code == 1 and out == ""
    assert_one_line_error(err, "simulation failed", "diverged at t = 1.2300 s")


# --- fmu build -------------------------------------------------------------------


@pytest.mark.parametrize(("fmi", "model"), [(3, "controller"), (2, "trivial")])
def test_fmu_build_calls_build_fmu(
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    tmp_path: Path,
    fmi: int,
    model: str,
) -> None:
    calls: list[tuple[Any, ...]] = []

    def build_fmu(fmi_version: int, model: str, out_dir: Path) -> Path:
        calls.append((fmi_version, model, out_dir))
        return Path(out_dir) / f"uamkit_{model}.fmu"

    fake = types.ModuleType("uamkit.fmu")
    fake.build_fmu = build_fmu  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "uamkit.fmu", fake)
    monkeypatch.setattr(uamkit, "fmu", fake, raising=False)
    code, out, err = run_cli(
        capsys,
        "fmu",
        "build",
        "--fmi",
        str(fmi),
        "--model",
        model,
        "--out",
        str(tmp_path / "fmus"),
    )
    assert code == 0, err
    assert calls == [(fmi, model, tmp_path / "fmus")]
    assert f"uamkit_{model}.fmu" in out


def test_fmu_build_without_the_fmu_module(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.setitem(sys.modules, "uamkit.fmu", None)  # makes the import fail
    monkeypatch.delattr(uamkit, "fmu", raising=False)
    code, out, err = run_cli(capsys, "fmu", "build", "--out", str(tmp_path))
    assert code == 1 and out == ""
    assert_one_line_error(err, "FMU support is not available")


# --- the installed console script --------------------------------------------------


def test_console_script(tmp_path: Path) -> None:
    exe = shutil.which("uamkit", path=str(Path(sys.executable).parent))
    assert exe is not None, f"no `uamkit` console script next to {sys.executable}"
    ok = subprocess.run(
        [exe, "run", "hover", "--set", "duration=1", "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert ok.returncode == 0, ok.stderr
    assert ok.stderr == "" and "101 rows" in ok.stdout
    assert (tmp_path / "o" / "log.csv").is_file()
    bad = subprocess.run(
        [exe, "run", "no-such-scenario"], capture_output=True, text=True, timeout=120, check=False
    )
    assert bad.returncode == 2 and bad.stdout == ""
    assert_one_line_error(bad.stderr, "no-such-scenario")


# --- issue 28: `fmu system` bad input exits 2; no 0/0 in the comparison ------------------


def test_fmu_system_bad_scenario_is_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "f"
    assert main(["fmu", "system", "nope", "--out", str(out)]) == 2
    known = ", ".join(uamkit.scenarios())
    assert capsys.readouterr().err == (f"uamkit: error: unknown scenario `nope` (known: {known})\n")
    bad = tmp_path / "bad.toml"
    bad.write_text("x = [", encoding="utf-8")
    assert main(["fmu", "system", str(bad), "--out", str(out)]) == 2
    assert capsys.readouterr().err == (
        "uamkit: error: cannot parse scenario: line 1, column 6 (`x = [`): unclosed array, "
        "expected `]`\n"
    )
    text = uamkit.load_scenario("hover").to_toml()
    start = text.index("body_inertia = [")
    end = text.index("]", start) + 1
    four = tmp_path / "four.toml"
    four.write_text(text[:start] + "body_inertia = [0.02, 0.02, 0.04, 1.0]" + text[end:])
    assert main(["fmu", "system", str(four), "--out", str(out)]) == 2
    assert capsys.readouterr().err == (
        "uamkit: error: invalid value for `plant.body_inertia`: [0.02, 0.02, 0.04, 1.0] "
        "(expected an array of exactly 3 entries (got 4))\n"
    )
    assert not list(out.iterdir())


def test_fmu_system_relative_difference_has_no_zero_division() -> None:
    import warnings

    import numpy as np

    from uamkit.cli.fmu import _relative

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert _relative(np.float64(0.0), np.float64(0.0)) == 0.0
        assert _relative(np.float64(1e-9), np.float64(0.0)) == 1.0
        assert _relative(np.float64(1.5), np.float64(1.0)) == 0.5
        assert _relative(0.25, 0.5) == 0.5
