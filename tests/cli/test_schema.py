"""Every CLI subcommand in-process (mutation testing, TESTING.md): that each option
reaches the function doing the work (the fakes record what they are called with), the
exact result lines, the files written and every refusal with its exit status."""

from __future__ import annotations

import json

import pytest

import uamkit
from tests.helpers import run_cli_cli_commands
from uamkit.schema_docs import render as render_scenario_docs


def test_schema_json_and_markdown(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run_cli_cli_commands(capsys, "schema")
    assert (code, err) == (0, "")
    assert out == uamkit._core.scenario_schema() + "\n"
    assert json.loads(out)["type"] == "object"
    code, out, err = run_cli_cli_commands(capsys, "schema", "--markdown")
    assert (code, err) == (0, "")
    assert out == render_scenario_docs()
