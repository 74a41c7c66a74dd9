"""Definitions shared by the tests in this folder and below."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from hypothesis import strategies as st

from uamkit.cli import main

ARM_LENGTH = 0.3


ROOT = Path(__file__).resolve().parents[1]


DOC = Path(__file__).resolve().parents[1] / "docs" / "scenarios.md"


NAN = math.nan


def run_cli_cli_core(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def run_cli_cli_commands(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def _names(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


_floats = st.floats(allow_nan=True, allow_infinity=True) | st.sampled_from(
    [0.0, -1.0, 1e-300, 1e300, 0.01, 0.5, 2.0]
)


def run_cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err
