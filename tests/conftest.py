"""Shared fixtures: the repository root and a cargo helper."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

from uamkit.fmu import fmu_library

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


@pytest.fixture(scope="module")
def library_fmu() -> Path:
    return fmu_library()


@pytest.fixture(scope="module")
def library_ssp() -> Path:
    return fmu_library()


settings.register_profile(
    "ci", max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.register_profile(
    "thorough", max_examples=1500, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.load_profile(os.environ.get("UAMKIT_HYPOTHESIS_PROFILE", "ci"))
