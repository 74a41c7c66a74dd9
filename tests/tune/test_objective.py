"""A tuning objective names the study metrics of SPEC §6b (chatter, saturation) by the one
naming rule, and a windowed campaign (`[metrics] from` in `set`) scores the window."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from uamkit import tune
from uamkit.runs.metrics import all_columns
from uamkit.tune.errors import TuneError
from uamkit.tune.objective import parse_objective

NAN = math.nan


@pytest.mark.parametrize(
    "metric",
    [
        "torque_variation",
        "torque_variation_z",
        "torque_diff_rms",
        "torque_diff_rms_x",
        "saturation_fraction",
        "saturation_longest",
    ],
)
def test_the_objective_names_the_chatter_and_saturation_metrics(metric: str) -> None:
    assert parse_objective({"metric": metric}).metric == metric


def test_an_unknown_metric_is_refused() -> None:
    with pytest.raises(TuneError) as info:
        parse_objective({"metric": "torque_chatter"})
    assert str(info.value).startswith(
        "invalid value for `tune.metric`: 'torque_chatter' (expected a metric: position_rmse, "
    )


def test_a_chatter_objective_scores_the_largest_axis() -> None:
    cols: dict[str, Any] = {c: np.full(3, 0.01) for c in all_columns()}
    cols["torque_variation_x"] = np.array([1.0, 2.0, NAN])
    cols["torque_variation_y"] = np.array([3.0, 0.5, NAN])
    cols["torque_variation_z"] = np.array([0.2, 0.1, NAN])
    cols["error_type"] = np.array([None, None, "DivergenceError"], dtype=object)
    obj = parse_objective({"metric": "torque_variation", "divergence": 50.0})
    scores, failed = obj.scores(cols)
    assert scores.tolist() == [3.0, 2.0, 50.0] and failed == 1
    score = obj.evaluate(cols)
    assert score.value == pytest.approx(55.0 / 3.0) and score.metric_mean == 2.5


def _campaign(window: bool) -> dict[str, Any]:
    settings: dict[str, Any] = {"duration": 1.0}
    if window:
        settings["metrics"] = {"from": 0.5}
    return {
        "name": "chatter-tune",
        "scenario": "paper-attitude-s1",
        "controllers": ["pid"],
        "samples": 2,
        "seed": 4,
        "set": settings,
        "vary": {"payload.mass": {"distribution": "uniform", "low": 0.0, "high": 1.0}},
        "tune": {"metric": "torque_variation", "statistic": "mean"},
    }


def test_tuning_on_chatter_over_a_window_runs(tmp_path: Path) -> None:
    runs = {}
    for window in (False, True):
        runs[window] = tune.tune(
            "pid",
            campaign=_campaign(window),
            out=tmp_path / f"t{int(window)}",
            trials=2,
            samples=2,
            validate=2,
            seed=1,
            workers=1,
        )
    for r in runs.values():
        assert r.trials == 2 and r.defaults.failed == 0
        assert math.isfinite(r.defaults.value) and r.defaults.value > 0.0
        assert r.best.value <= r.defaults.value
    # the same samples and gains: the window leaves out the start-up's torque changes
    assert runs[True].defaults.value < 0.5 * runs[False].defaults.value
