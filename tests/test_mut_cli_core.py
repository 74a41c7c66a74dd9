"""The CLI's helpers, ``run``, the parser and ``main``'s exit handling, in-process
(mutation testing, TESTING.md): exact messages, exit statuses, result lines and files."""

from __future__ import annotations

import errno
import json
import signal
import sys
import tempfile
import threading
from pathlib import Path
from typing import Any

import pytest

import uamkit
from uamkit import cli
from uamkit.cli import common, main, scenario_args
from uamkit.cli import run as cli_run
from uamkit.cli import scenarios as cli_scenarios
from uamkit.cli.common import CliError
from uamkit.output import OutputFolderError, read_manifest

PUSH = 'disturbance.force={type = "constant", value = [1e4, 0.0, 0.0]}'


def run_cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def error_of(fn: Any, *args: Any, **kwargs: Any) -> CliError:
    with pytest.raises(CliError) as info:
        fn(*args, **kwargs)
    return info.value


_TEMP_DIRS: list[Any] = []


def _refuse_tempfile(*args: Any, **kwargs: Any) -> Any:
    _TEMP_DIRS.append(kwargs.get("dir"))
    raise OSError(errno.EACCES, "Permission denied")


def _refuse_bare(*args: Any, **kwargs: Any) -> Any:
    raise OSError("no reason given")


# --- output folders ------------------------------------------------------------------


def test_prepare_out_dir_creates_parents_and_refuses_files(tmp_path: Path) -> None:
    made = common.prepare_out_dir(str(tmp_path / "a" / "b"))
    assert made == tmp_path / "a" / "b" and made.is_dir()
    assert common.prepare_out_dir(made) == made  # an existing folder is fine
    blocker = tmp_path / "file"
    blocker.write_text("x")
    exc = error_of(common.prepare_out_dir, blocker)
    assert (str(exc), exc.status) == (f"output folder '{blocker}' exists and is not a folder", 2)
    under = blocker / "sub"
    exc = error_of(common.prepare_out_dir, under)
    assert (str(exc), exc.status) == (
        f"cannot create output folder '{under}': Not a directory",
        2,
    )


def test_prepare_out_dir_read_only(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(tempfile, "TemporaryFile", _refuse_tempfile)
    _TEMP_DIRS.clear()
    exc = error_of(common.prepare_out_dir, tmp_path)
    assert (str(exc), exc.status) == (
        f"output folder '{tmp_path}' is not writable: Permission denied",
        2,
    )
    assert _TEMP_DIRS == [tmp_path]  # the probe is written into the folder itself
    monkeypatch.setattr(tempfile, "TemporaryFile", _refuse_bare)
    exc = error_of(common.prepare_out_dir, tmp_path)
    assert str(exc) == f"output folder '{tmp_path}' is not writable: no reason given"


def test_prepare_out_dir_mkdir_failure_without_strerror(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(Path, "mkdir", _refuse_bare)
    exc = error_of(common.prepare_out_dir, tmp_path / "new")
    assert str(exc) == f"cannot create output folder '{tmp_path / 'new'}': no reason given"


def test_prepare_result_dir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    target = tmp_path / "p" / "q" / "res"
    assert common.prepare_result_dir(str(target)) == target
    assert target.parent.is_dir() and not target.exists()  # only the parent is made
    assert common.prepare_result_dir(target) == target  # the parent exists now
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    exc = error_of(common.prepare_result_dir, foreign)
    assert exc.status == 2 and "notes.txt" in str(exc) and "\n" not in str(exc)
    blocker = tmp_path / "file"
    blocker.write_text("x")
    under = blocker / "res"
    exc = error_of(common.prepare_result_dir, under)
    assert (str(exc), exc.status) == (
        f"cannot create output folder '{under}': File exists ('{blocker}')",
        2,
    )
    monkeypatch.setattr(tempfile, "TemporaryFile", _refuse_tempfile)
    _TEMP_DIRS.clear()
    exc = error_of(common.prepare_result_dir, str(target))
    assert (str(exc), exc.status) == (
        f"output folder '{target}': cannot write into '{target.parent}': Permission denied",
        2,
    )
    assert _TEMP_DIRS == [target.parent]
    monkeypatch.setattr(tempfile, "TemporaryFile", _refuse_bare)
    exc = error_of(common.prepare_result_dir, str(target))
    assert str(exc) == (
        f"output folder '{target}': cannot write into '{target.parent}': no reason given"
    )


def test_prepare_result_dir_mkdir_without_strerror(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(Path, "mkdir", _refuse_bare)
    target = tmp_path / "new" / "res"
    exc = error_of(common.prepare_result_dir, target)
    assert str(exc) == (
        f"cannot create output folder '{target}': no reason given ('{tmp_path / 'new'}')"
    )


def test_writing_turns_failures_into_one_line() -> None:
    with pytest.raises(CliError) as info, common._writing("out/x"):
        raise OSError(errno.ENOSPC, "No space left on device")
    assert (str(info.value), info.value.status) == (
        "writing 'out/x' failed: No space left on device; nothing was written and any "
        "previous result there is intact",
        1,
    )
    with pytest.raises(CliError) as info, common._writing(Path("o")):
        raise OSError("two\n  lines")
    assert str(info.value).startswith("writing 'o' failed: two lines; nothing")
    with pytest.raises(CliError) as info, common._writing("o"):
        raise OutputFolderError("folder 'o'\n  holds files")
    assert (str(info.value), info.value.status) == ("folder 'o' holds files", 2)
    with common._writing("o"):
        pass  # no failure, no error


def test_progress_enabled(monkeypatch: pytest.MonkeyPatch) -> None:
    class Tty:
        def __init__(self, tty: bool) -> None:
            self.tty = tty

        def isatty(self) -> bool:
            return self.tty

    monkeypatch.setattr(sys, "stderr", Tty(True))
    assert common._progress_enabled(None) is True
    assert common._progress_enabled(False) is False
    monkeypatch.setattr(sys, "stderr", Tty(False))
    assert common._progress_enabled(None) is False
    assert common._progress_enabled(True) is True


# --- scenario arguments ------------------------------------------------------------------


def test_looks_like_path() -> None:
    assert scenario_args._looks_like_path("x.toml")
    assert scenario_args._looks_like_path("dir/x")
    assert not scenario_args._looks_like_path("hover")
    assert not scenario_args._looks_like_path("x.tom")


def test_load_scenario_arg_messages(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    assert scenario_args.load_scenario_arg("hover").name == "hover"
    known = ", ".join(uamkit.scenarios())
    exc = error_of(scenario_args.load_scenario_arg, "nope")
    assert (str(exc), exc.status) == (
        f"unknown scenario 'nope' (known: {known}; or a .toml path)",
        2,
    )
    for missing in ("gone.toml", str(tmp_path / "gone"), str(tmp_path)):
        exc = error_of(scenario_args.load_scenario_arg, missing)
        assert (str(exc), exc.status) == (f"scenario file '{missing}' not found", 2)
    # a bare name that exists as a file in the current folder is loaded as a file
    monkeypatch.chdir(tmp_path)
    Path("mine").write_text(uamkit.load_scenario("hover").to_toml(), encoding="utf-8")
    loaded = scenario_args.load_scenario_arg("mine")
    assert loaded.to_toml() == uamkit.load_scenario("hover").to_toml()
    Path("bad.toml").write_text('name = "bad"\nduration = -5.0\n', encoding="utf-8")
    exc = error_of(scenario_args.load_scenario_arg, "bad.toml")
    assert exc.status == 2 and str(exc).startswith("scenario 'bad.toml': ")
    assert "duration" in str(exc) and "\n" not in str(exc)


@pytest.mark.parametrize(
    ("item", "message"),
    [
        ("a=1\nb=2", "--set a=1...: the setting holds a line break; give one KEY=VALUE per --set"),
        ("\n", "--set ...: the setting holds a line break; give one KEY=VALUE per --set"),
        ("a=1\rb", "--set a=1...: the setting holds a line break; give one KEY=VALUE per --set"),
        (
            " plant.body_mass ",
            "--set plant.body_mass: expected KEY=VALUE, e.g. plant.body_mass=2.0 (no '=')",
        ),
        (" =2", "--set  =2: the key before '=' is empty"),
        ("plant.x = ", "--set plant.x: the value after '=' is empty"),
    ],
)
def test_split_setting_messages(item: str, message: str) -> None:
    exc = error_of(scenario_args.split_setting, item)
    assert (str(exc), exc.status) == (message, 2)


def test_split_setting_strips() -> None:
    assert scenario_args.split_setting(" plant.body_mass = 2.0 ") == ("plant.body_mass", "2.0")
    assert scenario_args.split_setting("a=b=c") == ("a", "b=c")


def test_blame_names_the_flag() -> None:
    pairs = [("duration", "1"), ("plant.body_mass", "-1")]
    assert scenario_args._blame("bad `plant` table", pairs, "se3") == "--set plant.body_mass=-1"
    assert scenario_args._blame("plant.body_mass < 0", pairs, None) == "--set plant.body_mass=-1"
    assert scenario_args._blame("duration bad", pairs, None) == "--set duration=1"
    assert scenario_args._blame("unknown gain", pairs, "se3") == "--controller se3"
    assert scenario_args._blame("unknown gain", pairs, "") == "--set"
    assert scenario_args._blame("unknown gain", [], None) == "--set"


def test_apply_settings_error_names_flag_and_key() -> None:
    hover = uamkit.load_scenario("hover")
    exc = error_of(scenario_args.apply_settings, hover, ["plant.body_mass=-1"])
    assert exc.status == 2 and str(exc).startswith("--set plant.body_mass=-1: ")
    exc = error_of(scenario_args.apply_settings, hover, [], "no-such")
    assert str(exc).startswith("--controller no-such: ")
    done = scenario_args.apply_settings(hover, ["duration=0.5"], "baseline")
    assert done.duration == 0.5 and done.to_dict()["controller"]["type"] == "baseline"


def test_empty_controller_name(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run_cli(capsys, "run", "hover", "--controller", "  ")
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
    code, out, err = run_cli(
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
    code, out, err = run_cli(capsys, "run", "hover", "--set", "duration=0.1", "--no-progress")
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
    monkeypatch.setattr(cli_run, "tqdm", FakeBar)
    FakeBar.made = []
    code, _, _ = run_cli(capsys, "run", "hover", "--set", "duration=0.1", flag, *extra)
    assert code == 0
    [bar] = FakeBar.made
    assert bar.kwargs == {
        "total": total,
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
    code, out, err = run_cli(capsys, "run", "hover", "--set", PUSH, "--out", str(out_dir))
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
    code, out, err2 = run_cli(capsys, "run", "hover", "--set", PUSH)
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
    code, out, err = run_cli(capsys, "run", "hover", *extra)
    assert (code, out, err) == (status, "", f"uamkit: error: {message}\n")
    assert not (tmp_path / "o").exists()


# --- the parser ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        ([], "the following arguments are required: COMMAND (see 'uamkit --help')"),
        (["fmu"], "the following arguments are required: COMMAND (see 'uamkit fmu --help')"),
        (["study"], "the following arguments are required: COMMAND (see 'uamkit study --help')"),
        (["run"], "the following arguments are required: SCENARIO (see 'uamkit run --help')"),
        (
            ["study", "report"],
            "the following arguments are required: DIR (see 'uamkit study report --help')",
        ),
        (
            ["tune", "se3", "--trials", "1", "--out", "o"],
            "one of the arguments --campaign --scenario is required (see 'uamkit tune --help')",
        ),
        (
            ["reproduce", "--workers", "0"],
            "argument --workers: expected an integer >= 1, got 0 (see 'uamkit reproduce --help')",
        ),
        (
            ["sweep", "hover", "--samples", "x"],
            "argument --samples: expected an integer >= 1, got 'x' (see 'uamkit sweep --help')",
        ),
        (
            ["sweep", "hover", "--workers", "1.5"],
            "argument --workers: expected an integer >= 1, got '1.5' (see 'uamkit sweep --help')",
        ),
    ],
)
def test_usage_errors_are_one_exact_line(
    capsys: pytest.CaptureFixture[str], argv: list[str], message: str
) -> None:
    code, out, err = run_cli(capsys, *argv)
    assert (code, out, err) == (2, "", f"uamkit: error: {message}\n")


def test_at_least() -> None:
    parse = common._at_least(3)
    assert parse("3") == 3 and parse(" 7 ") == 7
    with pytest.raises(Exception, match=r"^expected an integer >= 3, got 2$"):
        parse("2")
    with pytest.raises(Exception, match=r"^expected an integer >= 3, got 'x'$"):
        parse("x")
    assert parse.__name__ == "integer >= 3"


USAGES = {
    ("run",): "usage: uamkit run [-h] [--controller NAME] [--set KEY=VALUE] [--out DIR] "
    "[--progress | --no-progress] SCENARIO",
    ("reproduce",): "usage: uamkit reproduce [-h] [--out DIR] [--workers N] [--tuned] "
    "[--tuned-trials N] [--tuned-samples K] [--progress | --no-progress]",
    ("scenarios",): "usage: uamkit scenarios [-h]",
    ("schema",): "usage: uamkit schema [-h] [--markdown]",
    ("fmu", "build"): "usage: uamkit fmu build [-h] [--fmi {2,3}] "
    "[--model {plant,controller,trivial,reference}] [--out DIR]",
    ("fmu", "system"): "usage: uamkit fmu system [-h] [--controller {proposed,baseline,se3,pid}] "
    "[--fmi {2,3}] [--out DIR] [--enumerations {integer,enumeration}] [--run] SCENARIO",
    ("sweep",): "usage: uamkit sweep [-h] [--vary KEY=LOW:HIGH] [--samples N] [--seed S] "
    "[--controller NAME] [--set KEY=VALUE] [--workers N] [--out DIR] "
    "[--progress | --no-progress] SCENARIO",
    ("study", "run"): "usage: uamkit study run [-h] --out DIR [--backend {local,dask}] "
    "[--scheduler ADDR] [--connect-timeout S] [--workers N] [--threads N] "
    "[--chunk-size N] [--samples N] [--resume] [--progress | --no-progress] CAMPAIGN",
    ("study", "report"): "usage: uamkit study report [-h] [--animate-worst] DIR",
    ("study", "list"): "usage: uamkit study list [-h]",
    ("tune",): "usage: uamkit tune [-h] (--campaign FILE|NAME | --scenario SCENARIO) "
    "--trials N [--samples K] [--validate K2] --out DIR [--resume] "
    "[--sampler {tpe,cmaes}] [--seed S] [--gains A,B] [--range NAME=LOW:HIGH[:SCALE]] "
    "[--parallel N] [--backend {local,dask}] [--scheduler ADDR] [--workers N] "
    "[--progress | --no-progress] CONTROLLER",
    ("animate",): "usage: uamkit animate [-h] [--controller NAME] [--set KEY=VALUE] "
    "[--out FILE] [--fps N] [--speed X] [--size WxH] [--camera {follow,fixed}] "
    "[--span M] [--rerun FILE.rrd|viewer|URL] [--progress | --no-progress] "
    "RUN_DIR|SCENARIO",
    (): "usage: uamkit [-h] [--version] COMMAND ...",
}


@pytest.mark.parametrize("command", list(USAGES))
def test_usage_synopsis(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, command: tuple[str, ...]
) -> None:
    """Each command's synopsis: its options, their metavars and choices."""
    monkeypatch.setenv("COLUMNS", "1000")
    code, out, err = run_cli(capsys, *command, "--help")
    assert (code, err) == (0, "")
    assert out.splitlines()[0] == USAGES[command]


def test_version_line(capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    assert common._version() == uamkit.__version__
    monkeypatch.delattr(uamkit, "__version__")
    assert common._version() == "unknown"
    assert run_cli(capsys, "--version") == (0, "uamkit unknown\n", "")


# --- main: statuses, signals ----------------------------------------------------------------


def _handler_raising(exc: BaseException) -> Any:
    def handler(args: Any) -> int:
        raise exc

    return handler


@pytest.mark.parametrize(
    ("exc", "status", "err"),
    [
        (KeyboardInterrupt(), 130, "uamkit: interrupted\n"),
        (common.Terminated(), 143, "uamkit: terminated\n"),
        (CliError("two\n lines"), 2, "uamkit: error: two lines\n"),
        (CliError("bad", 1), 1, "uamkit: error: bad\n"),
    ],
)
def test_main_maps_exceptions_to_statuses(
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    exc: BaseException,
    status: int,
    err: str,
) -> None:
    monkeypatch.setattr(cli_scenarios, "_cmd_scenarios", _handler_raising(exc))
    assert run_cli(capsys, "scenarios") == (status, "", err)


def test_constants() -> None:
    assert (common.EXIT_OK, common.EXIT_FAILURE, common.EXIT_USAGE) == (0, 1, 2)
    assert (common.EXIT_INTERRUPTED, common.EXIT_TERMINATED) == (128 + 2, 128 + 15)
    assert CliError("x").status == 2
    assert issubclass(common.Terminated, KeyboardInterrupt)


def test_sigterm_raises_terminated_while_a_command_runs(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    before = signal.getsignal(signal.SIGTERM)
    seen: list[Any] = []

    def handler(args: Any) -> int:
        installed = signal.getsignal(signal.SIGTERM)
        seen.append(installed)
        assert callable(installed)
        installed(signal.SIGTERM, None)
        return 0

    monkeypatch.setattr(cli_scenarios, "_cmd_scenarios", handler)
    assert run_cli(capsys, "scenarios") == (143, "", "uamkit: terminated\n")
    assert seen == [common._raise_terminated]
    assert signal.getsignal(signal.SIGTERM) == before  # restored


def test_sigterm_handler_off_the_main_thread(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(cli_scenarios, "_cmd_scenarios", lambda args: 7)
    codes: list[int] = []
    worker = threading.Thread(target=lambda: codes.append(main(["scenarios"])))
    worker.start()
    worker.join()
    assert codes == [7]


def test_non_integer_parser_exit_is_usage(monkeypatch: pytest.MonkeyPatch) -> None:
    def parse_args(self: Any, argv: Any = None) -> Any:
        raise SystemExit("a message")

    monkeypatch.setattr(common._Parser, "parse_args", parse_args)
    assert main(["scenarios"]) == 2


def test_main_reads_sys_argv(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(sys, "argv", ["uamkit", "--version"])
    assert main() == 0
    assert capsys.readouterr().out == f"uamkit {uamkit.__version__}\n"


def test_jsonable_is_the_reproduce_one() -> None:
    import numpy as np

    assert common.jsonable({"a": np.array([1.0, 2.0]), "b": (1, None)}) == {
        "a": [1.0, 2.0],
        "b": [1, None],
    }


def test_one_line() -> None:
    assert common._one_line("a\n  b\tc ") == "a b c"
    assert common._one_line(ValueError("x\ny")) == "x y"


def test_the_parser_itself_exits_2_with_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        cli.build_parser().parse_args(["frobnicate"])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("uamkit: error: argument COMMAND: invalid choice: 'frobnicate'")
    assert err.endswith(" (see 'uamkit --help')\n") and err.count("\n") == 1
