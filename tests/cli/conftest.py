"""Fixtures shared by the tests in this folder and below."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

import uamkit
from tests.cli.helpers import _cli


@pytest.fixture
def no_simulation(monkeypatch: pytest.MonkeyPatch) -> None:
    """Makes any simulation fail the test (for errors that must come before running)."""

    def boom(*args: Any, **kwargs: Any) -> Any:
        raise AssertionError("a simulation ran before the input was checked")

    monkeypatch.setattr(uamkit, "simulate", boom)
    monkeypatch.setattr(uamkit, "run_batch", boom)


@pytest.fixture(scope="module")
def old_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A complete result folder of a short hover run (the 'previous result')."""
    root = tmp_path_factory.mktemp("old")
    out = root / "res"
    proc = _cli("run", "hover", "--set", "duration=0.5", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    return out
