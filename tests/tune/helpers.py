"""Definitions shared by the tests in this folder and below."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from uamkit import tune

optuna = pytest.importorskip("optuna")

CAMPAIGN: dict[str, Any] = {
    "name": "tiny",
    "scenario": "hover",
    "controllers": ["se3"],
    "samples": 1,
    "set": {"duration": 0.4},
    "vary": {"payload.mass": {"distribution": "uniform", "low": 0.0, "high": 0.8}},
}


def _tiny(out: Path, **kw: Any) -> tune.TuneResult:
    args: dict[str, Any] = {"trials": 5, "samples": 2, "validate": 3, "gains": ["k_x", "k_v"]}
    args.update(kw)
    return tune.tune("se3", campaign=CAMPAIGN, out=out, **args)


tune_module: Any = sys.modules["uamkit.tune"]

CAMPAIGN_TUNE: dict[str, Any] = {
    "name": "tiny",
    "scenario": "hover",
    "controllers": ["se3"],
    "samples": 1,
    "set": {"duration": 0.2},
    "vary": {"payload.mass": {"distribution": "uniform", "low": 0.0, "high": 0.8}},
}


# --- objective ------------------------------------------------------------------------
def _cols(rmse: Any, **extra: Any) -> dict[str, Any]:
    n = len(rmse)
    cols: dict[str, Any] = {"error_type": extra.pop("error_type", [None] * n)}
    cols["position_rmse_x"] = np.asarray(rmse, dtype=float)
    cols["position_rmse_y"] = np.zeros(n)
    cols["position_rmse_z"] = np.zeros(n)
    torque = np.asarray(extra.pop("torque", np.zeros(n)), dtype=float)
    for ax in "xyz":
        cols[f"torque_rms_{ax}"] = torque if ax == "y" else np.zeros(n)
    cols["thrust_rms"] = np.asarray(extra.pop("thrust", np.full(n, 20.0)), dtype=float)
    cols.update(extra)
    return cols


def _study(seed: int = 0) -> Any:
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    return optuna.create_study(sampler=optuna.samplers.TPESampler(seed=seed))
