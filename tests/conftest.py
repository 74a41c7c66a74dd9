"""Shared fixtures: the repository root and a cargo helper."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def repo_root() -> Path:
    return ROOT


@pytest.fixture(scope="session")
def cargo() -> str:
    exe = shutil.which("cargo")
    if exe is None:
        pytest.fail("cargo is required for the cross-checks against the native Rust example")
    return exe
