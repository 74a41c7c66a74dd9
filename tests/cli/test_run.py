"""The ``uamkit`` command line (``uamkit.cli.main``), in-process plus one console-script run.

The CLI's helpers, ``run``, the parser and ``main``'s exit handling, in-process
(mutation testing, TESTING.md): exact messages, exit statuses, result lines and files.

Reliability (issue 11) of the ``uamkit`` command in a child process: SIGINT and SIGTERM
during ``run``, ``sweep`` and ``reproduce`` (exit status, time to exit, the output
folder), a full disk for every command that writes, exit statuses and one-line errors.

The full disk is a file-size limit in the child (``RLIMIT_FSIZE`` with ``SIGXFSZ``
ignored): writes past it fail with ``EFBIG`` as writes on a full disk fail with
``ENOSPC``, through the same code paths.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path
from typing import Any

import pytest

import uamkit
from tests.cli.helpers import _cli, _copy, _one_error_line, assert_one_line_error, run_cli
from tests.helpers import _names, run_cli_cli_core
from uamkit import progress
from uamkit.cli import run as cli_run
from uamkit.output import MANIFEST, read_manifest

RUN_FILES = (
    "log.csv",
    "summary.json",
    "scenario.toml",
    "position.png",
    "attitude.png",
    "estimate.png",
    "path3d.png",
)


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


def test_divergence_exits_1(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    def diverge(*args: Any, **kwargs: Any) -> Any:
        raise uamkit.DivergenceError("simulation diverged at t = 1.2300 s: omega[1] = inf")

    monkeypatch.setattr(uamkit, "simulate", diverge)
    code, out, err = run_cli(capsys, "run", "hover")
    assert code == 1 and out == ""
    assert_one_line_error(err, "simulation failed", "diverged at t = 1.2300 s")


PUSH = 'disturbance.force={type = "constant", value = [1e4, 0.0, 0.0]}'


def test_empty_controller_name(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run_cli_cli_core(capsys, "run", "hover", "--controller", "  ")
    known = ", ".join(uamkit.controllers())
    assert (code, out) == (2, "")
    assert err == f"uamkit: error: --controller: the name is empty (known: {known})\n"


# --- the summary table -------------------------------------------------------------------


def test_format_summary_exact() -> None:
    summary = {
        "position_rmse": [1.0, 0.5, 1234567.0],
        "position_settling": None,
        "thrust_rms": 35.599595,
        "n": 3,
        "ok": True,
        "label": "x",
        "pair": [1.0, 2.0],
        "position_max": 2.0,
    }
    text = cli_run.format_summary(summary, title="T")
    width = len("position_settling (s)")
    rows = [
        ("position_rmse_x (m)", "1"),
        ("position_rmse_y (m)", "0.5"),
        ("position_rmse_z (m)", "1.23457e+06"),
        ("position_settling (s)", "—"),
        ("thrust_rms (N)", "35.5996"),
        ("n", "3"),
        ("ok", "True"),
        ("label", "x"),
        ("pair_0", "1"),
        ("pair_1", "2"),
        ("position_max (m)", "2"),
    ]
    expected = ["T", f"{'metric':<{width}}  {'value':>12}"]
    expected += [f"{name:<{width}}  {cell:>12}" for name, cell in rows]
    assert text.split("\n") == expected
    # no title: no title line; the width is at least that of "metric"
    assert cli_run.format_summary({"a": 1.0}).split("\n") == [
        f"{'metric':<6}  {'value':>12}",
        f"{'a':<6}  {'1':>12}",
    ]


# --- run -----------------------------------------------------------------------------------


def fake_figures(monkeypatch: pytest.MonkeyPatch) -> list[tuple[Any, Path]]:
    """Replaces the figure set (tested in test_cli.py) by one small file, recording calls."""
    from uamkit import plots

    calls: list[tuple[Any, Path]] = []

    def run_figures(result: Any, out: Path) -> list[Path]:
        calls.append((result, Path(out)))
        path = Path(out) / "fig.png"
        path.write_bytes(b"png")
        return [path]

    monkeypatch.setattr(plots, "run_figures", run_figures)
    return calls


def test_run_prints_exact_lines_and_writes_the_run(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    calls = fake_figures(monkeypatch)
    out_dir = tmp_path / "res"
    code, out, err = run_cli_cli_core(
        capsys,
        "run",
        "hover",
        "--set",
        "duration=0.3",
        "--controller",
        "se3",
        "--out",
        str(out_dir),
    )
    assert (code, err) == (0, "")
    expected = uamkit.simulate("hover", "se3", duration=0.3)
    title = f"scenario hover, controller se3, {len(expected.t)} rows, 0.3 s"
    table = cli_run.format_summary(expected.summary(), title=title)
    names = ["log.csv", "summary.json", "scenario.toml", "fig.png"]
    [(result, stage)] = calls
    assert result.controller == "se3" and len(result.t) == len(expected.t)
    assert stage.parent == tmp_path and stage != out_dir  # the staging folder
    assert out == f"{table}\nwrote {', '.join(names)} into {out_dir}\n"
    text = (out_dir / "summary.json").read_text(encoding="utf-8")
    doc = json.loads(text)
    assert text == json.dumps(doc, indent=2) + "\n"
    assert doc == {
        "scenario": "hover",
        "controller": "se3",
        "status": "complete",
        "error": None,
        "settings": ["duration=0.3"],
        "rows": len(expected.t),
        "summary": doc["summary"],
        "rmse": doc["rmse"],
    }
    assert doc["summary"]["thrust_rms"] == pytest.approx(expected.summary()["thrust_rms"])
    assert doc["rmse"]["position"] == pytest.approx(list(expected.rmse()["position"]))
    manifest = read_manifest(out_dir)
    assert manifest is not None
    assert manifest["kind"] == "run" and manifest["status"] == "complete"
    assert manifest["scenario"] == "hover" and manifest["controller"] == "se3"
    assert sorted(manifest["files"]) == sorted(names)
    assert uamkit.load_scenario(str(out_dir / "scenario.toml")).duration == 0.3


def test_run_without_out_prints_only_the_table(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run_cli_cli_core(
        capsys, "run", "hover", "--set", "duration=0.1", "--no-progress"
    )
    expected = uamkit.simulate("hover", duration=0.1)
    title = f"scenario hover, controller {expected.controller}, 11 rows, 0.1 s"
    assert (code, err) == (0, "")
    assert out == cli_run.format_summary(expected.summary(), title=title) + "\n"


class FakeBar:
    """Records what ``_cmd_run`` asks of its progress bar."""

    made: list[FakeBar] = []

    def __init__(self, **kwargs: Any) -> None:
        self.kwargs = kwargs
        self.updates = 0
        FakeBar.made.append(self)

    def __enter__(self) -> FakeBar:
        return self

    def __exit__(self, *exc: object) -> None:
        pass

    def update(self, n: int = 1) -> None:
        self.updates += n


@pytest.mark.parametrize(("extra", "total"), [([], 1), (["--out", "o"], 4)])
@pytest.mark.parametrize(("flag", "disable"), [("--progress", False), ("--no-progress", True)])
def test_run_progress_bar_counts_its_stages(
    capsys: pytest.CaptureFixture[str],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    extra: list[str],
    total: int,
    flag: str,
    disable: bool,
) -> None:
    monkeypatch.chdir(tmp_path)
    fake_figures(monkeypatch)
    monkeypatch.setattr(progress, "tqdm", FakeBar)
    FakeBar.made = []
    code, _, _ = run_cli_cli_core(capsys, "run", "hover", "--set", "duration=0.1", flag, *extra)
    assert code == 0
    [bar] = FakeBar.made
    assert bar.kwargs == {
        "total": total,
        "initial": 0,
        "desc": "run hover",
        "unit": "step",
        "file": sys.stderr,
        "disable": disable,
        "leave": False,
    }
    assert bar.updates == total


def test_run_diverged_writes_the_partial_log(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    out_dir = tmp_path / "res"
    code, out, err = run_cli_cli_core(capsys, "run", "hover", "--set", PUSH, "--out", str(out_dir))
    assert code == 1
    line = err.removesuffix("\n")
    assert line.startswith("uamkit: error: simulation failed: simulation diverged")
    assert "\n" not in line
    summary = json.loads((out_dir / "summary.json").read_text(encoding="utf-8"))
    rows = summary["rows"]
    assert rows == len((out_dir / "log.csv").read_text().splitlines()) - 1 > 2
    assert out == (
        f"wrote the partial log ({rows} rows up to the divergence): log.csv, summary.json, "
        f"scenario.toml into {out_dir} (marked diverged)\n"
    )
    error = line.removeprefix("uamkit: error: ")
    assert summary["status"] == "diverged" and summary["error"] == error
    assert summary["settings"] == [PUSH]
    manifest = read_manifest(out_dir)
    assert manifest is not None
    assert (manifest["status"], manifest["error"]) == ("diverged", error)
    assert sorted(manifest["files"]) == ["log.csv", "scenario.toml", "summary.json"]
    # without --out: the same error, nothing written
    code, out, err2 = run_cli_cli_core(capsys, "run", "hover", "--set", PUSH)
    assert (code, out, err2) == (1, "", err)


@pytest.mark.parametrize(
    ("exc", "message", "status"),
    [
        (uamkit.DivergenceError("went\n away"), "simulation failed: went away", 1),
        (uamkit.ControllerError("gain bad"), "simulation failed: gain bad", 1),
        (uamkit.ScenarioError("bad field"), "bad field", 2),
        (uamkit.UamkitError("other"), "simulation failed: other", 1),
    ],
)
@pytest.mark.parametrize("with_out", [False, True])
def test_simulation_errors_map_to_statuses(
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    tmp_path: Path,
    exc: Exception,
    message: str,
    status: int,
    with_out: bool,
) -> None:
    def fail(*args: Any, **kwargs: Any) -> Any:
        raise exc

    monkeypatch.setattr(uamkit, "simulate", fail)
    extra = ["--out", str(tmp_path / "o")] if with_out else []
    code, out, err = run_cli_cli_core(capsys, "run", "hover", *extra)
    assert (code, out, err) == (status, "", f"uamkit: error: {message}\n")
    assert not (tmp_path / "o").exists()


@pytest.mark.subprocess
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


@pytest.mark.subprocess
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
