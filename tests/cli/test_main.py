"""The ``uamkit`` command line (``uamkit.cli.main``), in-process plus one console-script run.

The CLI's helpers, ``run``, the parser and ``main``'s exit handling, in-process
(mutation testing, TESTING.md): exact messages, exit statuses, result lines and files.

Every CLI subcommand in-process (mutation testing, TESTING.md): that each option
reaches the function doing the work (the fakes record what they are called with), the
exact result lines, the files written and every refusal with its exit status.

Reliability (issue 11) of the ``uamkit`` command in a child process: SIGINT and SIGTERM
during ``run``, ``sweep`` and ``reproduce`` (exit status, time to exit, the output
folder), a full disk for every command that writes, exit statuses and one-line errors.

The full disk is a file-size limit in the child (``RLIMIT_FSIZE`` with ``SIGXFSZ``
ignored): writes past it fail with ``EFBIG`` as writes on a full disk fail with
``ENOSPC``, through the same code paths.

Reliability (issue 11), in-process: no aborts, no silent drops, exact messages.

The property-based tests run in this interpreter on purpose: an abort or a segfault in
the extension kills the pytest process (pytest's faulthandler prints the stack), so the
whole test run fails. Budget: the ``ci`` profile (default, a few seconds);
``UAMKIT_HYPOTHESIS_PROFILE=thorough`` runs 50x more examples by hand.
"""

from __future__ import annotations

import errno
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
from pathlib import Path
from typing import Any

import pytest

import uamkit
from tests.cli.helpers import (
    Recorder,
    _cli,
    _copy,
    _interrupt,
    _one_error_line,
    _small_files,
    assert_one_line_error,
    run_cli,
    study_summary,
)
from tests.helpers import _names, run_cli_cli_commands, run_cli_cli_core
from uamkit import cli
from uamkit.cli import common, main, scenario_args
from uamkit.cli import scenarios as cli_scenarios
from uamkit.cli.common import CliError
from uamkit.cli.scenario_args import split_setting
from uamkit.output import OutputFolderError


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


# --- the installed console script --------------------------------------------------
@pytest.mark.subprocess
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
    code, out, err = run_cli_cli_core(capsys, *argv)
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
    ("sweep",): "usage: uamkit sweep [-h] [--controller NAME] [--set KEY=VALUE] "
    "[--vary KEY=LOW:HIGH] [--samples N] [--seed S] [--workers N] [--out DIR] "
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
    code, out, err = run_cli_cli_core(capsys, *command, "--help")
    assert (code, err) == (0, "")
    assert out.splitlines()[0] == USAGES[command]


def test_version_line(capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    assert common._version() == uamkit.__version__
    monkeypatch.delattr(uamkit, "__version__")
    assert common._version() == "unknown"
    assert run_cli_cli_core(capsys, "--version") == (0, "uamkit unknown\n", "")


def test_constants() -> None:
    assert (common.EXIT_OK, common.EXIT_FAILURE, common.EXIT_USAGE) == (0, 1, 2)
    assert (common.EXIT_INTERRUPTED, common.EXIT_TERMINATED) == (128 + 2, 128 + 15)
    assert CliError("x").status == 2
    assert issubclass(common.Terminated, KeyboardInterrupt)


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


def test_progress_defaults_to_whether_stderr_is_a_terminal(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    from uamkit import study

    rec = Recorder(study_summary())
    monkeypatch.setattr(study, "run", rec)
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)
    assert run_cli_cli_commands(capsys, "study", "run", "g", "--out", "o")[0] == 0
    assert run_cli_cli_commands(capsys, "study", "run", "g", "--out", "o", "--no-progress")[0] == 0
    assert [kwargs["progress"] for _, kwargs in rec.calls] == [True, False]


def test_parsed_command_names() -> None:
    parser = cli.build_parser()
    ns = parser.parse_args(["study", "list"])
    assert (ns.command, ns.study_command) == ("study", "list")
    ns = parser.parse_args(["fmu", "system", "hover"])
    assert (ns.command, ns.fmu_command, ns.scenario) == ("fmu", "system", "hover")
    ns = parser.parse_args(["run", "hover"])
    assert (ns.command, ns.scenario, ns.set, ns.controller, ns.out) == (
        "run",
        "hover",
        [],
        None,
        None,
    )


# Long native runs with a small log: 20000 s of hover at 1 kHz, one row per second.
LONG_RUN = ["--set", "duration=20000.0", "--set", "rates.log_dt=1.0"]


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


@pytest.mark.subprocess
@pytest.mark.parametrize(
    ("sig", "status", "line"),
    [(signal.SIGINT, 130, "uamkit: interrupted"), (signal.SIGTERM, 143, "uamkit: terminated")],
)
@pytest.mark.parametrize(
    "command",
    [
        ["run", "hover", *LONG_RUN],
        ["sweep", "hover", "--vary", "payload.mass=0:0.5", "--samples", "4", *LONG_RUN],
    ],
    ids=["run", "sweep"],
)
def test_a_signal_stops_a_native_run_at_once_and_keeps_the_old_result(
    tmp_path: Path, old_run: Path, command: list[str], sig: int, status: int, line: str
) -> None:
    out = _copy(old_run, tmp_path / "res", kind=command[0])
    before = _snapshot(out)
    code, err, took = _interrupt([*command, "--out", str(out)], sig, after=1.0)
    assert (code, err.strip()) == (status, line)
    assert took < 3.0, f"took {took:.2f} s to exit"
    assert _snapshot(out) == before  # the previous result, byte for byte
    assert _names(tmp_path) == ["res"]  # no staging folder, no temporary file


@pytest.mark.subprocess
@pytest.mark.parametrize(
    "command",
    [
        ["run", "hover", "--set", "duration=1.0"],
        [
            "sweep",
            "hover",
            "--vary",
            "payload.mass=0:0.5",
            "--samples",
            "40",
            "--set",
            "duration=0.1",
        ],
        ["reproduce"],
    ],
    ids=["run", "sweep", "reproduce"],
)
def test_a_full_disk_is_one_line_exit_1_and_keeps_the_old_result(
    tmp_path: Path, old_run: Path, command: list[str]
) -> None:
    out = _copy(old_run, tmp_path / "res", kind=command[0])  # a result of the same kind
    before = _snapshot(out)
    proc = _cli(*command, "--out", str(out), preexec=_small_files())
    assert proc.returncode == 1, proc.stderr
    assert _one_error_line(proc.stderr) == (
        f"uamkit: error: writing '{out}' failed: File too large; nothing was written and "
        "any previous result there is intact"
    )
    assert _snapshot(out) == before
    assert _names(tmp_path) == ["res"]


# --- exit statuses and messages ----------------------------------------------------------
@pytest.mark.subprocess
@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["reproduce", "--workers", "0"], "argument --workers: expected an integer >= 1, got 0"),
        (["sweep", "hover", "--vary", "payload.mass=0:1", "--workers", "-1"], "got -1"),
        (["sweep", "hover", "--vary", "payload.mass=0:1", "--samples", "0"], "--samples"),
        (["run", "hover", "--controller", ""], "--controller: the name is empty (known: "),
        (["run", "hover", "--set", "duration=2\nrates.log_dt=1"], "holds a line break"),
        (["run", "hover", "--set", "duration=1000000"], "UAMKIT_MAX_LOG_BYTES"),
        (["run", "hover", "--set", "initial.position=[0, 0, 1e5]"], "divergence bound"),
        (["run", "hover", "--set", "controller.beta=1e300"], "controller.beta"),
    ],
)
def test_bad_input_is_exit_2_with_one_line(argv: list[str], needle: str) -> None:
    proc = _cli(*argv)
    assert proc.returncode == 2, proc.stderr
    assert needle in _one_error_line(proc.stderr)


def test_a_set_value_with_a_line_break_is_an_error() -> None:
    with pytest.raises(CliError) as info:
        split_setting("plant.body_mass=2.0\nduration=5")
    assert str(info.value) == (
        "--set plant.body_mass=2.0...: the setting holds a line break; give one KEY=VALUE per --set"
    )
