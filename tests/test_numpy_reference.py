"""uamkit against an independent NumPy implementation of the SPEC (``benchmarks/numpy_uam.py``).

The NumPy code shares nothing with the Rust core but the specification: the arm's DH
recursion, the ThroughCog plant, RK4, the proposed controller and the multi-rate loop are
written again from SPEC §2, §3a, §5a and §6. Agreement to 1e-6 over a 1-second run of
paper-attitude-s1 is therefore a check of both.
"""

from __future__ import annotations

import importlib.util
import sys
from types import ModuleType

import numpy as np
import pytest

import uamkit
from tests.helpers import ROOT

TOL = 1e-6


def _load_numpy_uam() -> ModuleType:
    name = "numpy_uam"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, ROOT / "benchmarks" / "numpy_uam.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod  # dataclasses look the module up while the file executes
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def runs() -> tuple[object, uamkit.Result]:
    nu = _load_numpy_uam()
    return nu.simulate(1.0), uamkit.simulate("paper-attitude-s1", duration=1.0)


@pytest.mark.parametrize("column", ["x", "v", "euler", "euler_ref", "thrust"])
def test_numpy_reference_agrees_with_uamkit(
    runs: tuple[object, uamkit.Result], column: str
) -> None:
    ref, res = runs
    a = np.asarray(getattr(ref, column))
    b = np.asarray(getattr(res, column))
    assert a.shape == b.shape == ((101, 3) if column != "thrust" else (101,))
    diff = float(np.max(np.abs(a - b)))
    assert diff <= TOL, f"{column}: max |numpy - uamkit| = {diff:.3e} > {TOL:.0e}"


def test_numpy_reference_moves() -> None:
    """Guards against a vacuous pass: the 1 s run really leaves the start state."""
    nu = _load_numpy_uam()
    log = nu.simulate(0.5)
    assert np.max(np.abs(log.x[-1])) > 1e-3
    assert np.max(np.abs(log.euler[1:])) > 1e-4


def test_arm_block_matches_uamkit_cog() -> None:
    """The time-only mass properties (CoG offset, B axes) match the logged ``cog``."""
    nu = _load_numpy_uam()
    res = uamkit.simulate("paper-attitude-s1", duration=1.0)
    cog = np.array([nu.arm_block(float(t)).r for t in res.t])
    assert float(np.max(np.abs(cog - res.cog))) <= 1e-12
    assert np.allclose(res.mass, nu.TOTAL_MASS)
