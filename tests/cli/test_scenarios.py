"""The ``uamkit`` command line (``uamkit.cli.main``), in-process plus one console-script run.

The CLI's helpers, ``run``, the parser and ``main``'s exit handling, in-process
(mutation testing, TESTING.md): exact messages, exit statuses, result lines and files.

Every CLI subcommand in-process (mutation testing, TESTING.md): that each option
reaches the function doing the work (the fakes record what they are called with), the
exact result lines, the files written and every refusal with its exit status.
"""

from __future__ import annotations

import signal
from typing import Any

import pytest

import uamkit
from tests.cli.helpers import run_cli
from tests.helpers import run_cli_cli_commands, run_cli_cli_core
from uamkit.cli import common
from uamkit.cli import scenarios as cli_scenarios
from uamkit.cli.common import CliError

PAPER_SCENARIOS = ("paper-position", "paper-attitude-s1", "paper-attitude-s2")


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
    assert run_cli_cli_core(capsys, "scenarios") == (status, "", err)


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
    assert run_cli_cli_core(capsys, "scenarios") == (143, "", "uamkit: terminated\n")
    assert seen == [common._raise_terminated]
    assert signal.getsignal(signal.SIGTERM) == before  # restored


# --- scenarios, schema ------------------------------------------------------------------
def test_scenarios_exact_lines(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    code, out, err = run_cli_cli_commands(capsys, "scenarios")
    names = uamkit.scenarios()
    width = max(len(n) for n in names)
    expected = [f"{n:<{width}}  {uamkit.load_scenario(n).description}".rstrip() for n in names]
    assert (code, err) == (0, "")
    assert out.splitlines() == expected
    # a name that cannot be loaded has no description; the width follows the longest name
    monkeypatch.setattr(uamkit, "scenarios", lambda: ["hover", "not-a-real-scenario-name"])
    code, out, _ = run_cli_cli_commands(capsys, "scenarios")
    desc = uamkit.load_scenario("hover").description
    assert out == f"{'hover':<24}  {desc}\nnot-a-real-scenario-name\n"
    monkeypatch.setattr(uamkit, "scenarios", lambda: [])
    assert run_cli_cli_commands(capsys, "scenarios") == (0, "", "")
