"""A tuning objective names the study metrics of SPEC §6b (chatter, saturation) by the one
naming rule, and a windowed campaign (`[metrics] from` in `set`) scores the window.

uamkit.tune: gain metadata, search space and objective errors, determinism, divergence
scored, the TOML fragment, a Python controller class, interruption and resume.

``uamkit.tune`` in detail: every input message (space, ranges, objective, tune's own
arguments, folders, sample sets), the objective recomputed by hand, the trial loop on an
in-memory study, the report files, and :func:`uamkit.tune.tune`'s plumbing with a
stand-in for the trial evaluation whose scores are known in closed form (so the best
trial, the header line, ``result.json``, ``trials.csv`` and the options reaching the
evaluation are checked against numbers computed here). ``test_tune`` runs real studies.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import uamkit
from tests.helpers import NAN
from tests.tune.helpers import CAMPAIGN_TUNE, _cols, tune_module
from uamkit import tune
from uamkit.runs.metrics import all_columns
from uamkit.tune.errors import TuneError
from uamkit.tune.objective import Objective, Score, parse_objective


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


def test_the_chatter_penalty_adds_the_largest_axis_of_torque_variation() -> None:
    cols: dict[str, Any] = {c: np.full(3, 0.0) for c in all_columns()}
    cols["position_rmse_z"] = np.array([0.02, 0.03, 0.01])
    cols["torque_variation_x"] = np.array([100.0, 20.0, 5.0])
    cols["torque_variation_y"] = np.array([300.0, 10.0, NAN])
    cols["error_type"] = np.array([None, None, None], dtype=object)
    obj = parse_objective({"chatter": 1e-4, "divergence": 9.0})
    scores, failed = obj.scores(cols)
    # 0.02 + 1e-4 * 300, 0.03 + 1e-4 * 20; a NaN penalty scores the divergence
    np.testing.assert_allclose(scores, [0.05, 0.032, 9.0], rtol=1e-12)
    assert failed == 0
    assert obj.to_doc()["chatter"] == 1e-4 and "chatter" not in Objective().to_doc()
    assert parse_objective(obj.to_doc()) == obj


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


def test_objective_scores_failures_penalties_and_statistics() -> None:
    cols: dict[str, Any] = {"error_type": [None, None, "DivergenceError", None]}
    rmse = np.array([[0.1, 0.2, 0.3], [0.4, 0.1, 0.0], [np.nan] * 3, [0.05, 0.5, 0.2]])
    torque = np.array([[1.0, 3.0, 0.0], [0.5, 0.5, 0.5], [np.nan] * 3, [2.0, 0.0, 0.0]])
    for i, ax in enumerate("xyz"):
        cols[f"position_rmse_{ax}"] = rmse[:, i]
    for i, ax in enumerate(("x", "y", "z")):
        cols[f"torque_rms_{ax}"] = torque[:, i]
    cols["thrust_rms"] = np.array([30.0, 29.0, np.nan, 31.0])
    obj = Objective(divergence=7.0, effort=0.1, saturation=2.0, torque_limit=1.5)
    scores, failed = obj.scores(cols)
    expected = [0.3 + 0.3 + 2.0 * 1.5, 0.4 + 0.05, 7.0, 0.5 + 0.2 + 2.0 * 0.5]
    assert failed == 1
    np.testing.assert_allclose(scores, expected, rtol=1e-12)
    p95 = Objective(statistic="p95")
    assert p95.statistic_of(np.asarray(expected)) == pytest.approx(np.percentile(expected, 95))


def test_objective_terms_one_at_a_time() -> None:
    cols = _cols([0.1, 0.2, 0.4], torque=[0.5, 2.0, 3.0], thrust=[10.0, 20.0, 30.0])
    rmse = np.array([0.1, 0.2, 0.4])
    torque = np.array([0.5, 2.0, 3.0])
    thrust = np.array([10.0, 20.0, 30.0])
    for obj, expected in (
        (Objective(), rmse),
        (Objective(effort=0.5), rmse + 0.5 * torque),
        (Objective(effort_thrust=0.01), rmse + 0.01 * thrust),
        (Objective(saturation=3.0), rmse + 3.0 * np.maximum(0, torque - 1.0)),
        (Objective(saturation=3.0, torque_limit=2.5), rmse + 3.0 * np.array([0, 0, 0.5])),
    ):
        scores, failed = obj.scores(cols)
        np.testing.assert_allclose(scores, expected, rtol=1e-12)
        assert failed == 0
    s = np.array([3.0, 1.0, 2.0, 10.0])
    assert Objective(statistic="mean").statistic_of(s) == 4.0
    assert Objective(statistic="median").statistic_of(s) == 2.5
    assert Objective(statistic="max").statistic_of(s) == 10.0
    assert Objective(statistic="p95").statistic_of(s) == pytest.approx(10.0 - 0.15 * 7.0)


def test_objective_failures_and_score() -> None:
    cols = _cols(
        [0.1, math.nan, 0.3, 0.2],
        error_type=[None, None, "ControllerError", None],
        torque=[0.0, 0.0, 0.0, math.nan],
    )
    obj = Objective(divergence=5.0, effort=1.0)
    scores, failed = obj.scores(cols)
    # NaN metric and an error count as failed; a NaN penalty only scores the divergence
    np.testing.assert_array_equal(scores, [0.1, 5.0, 5.0, 5.0])
    assert failed == 2
    s = obj.evaluate(cols)
    assert s == Score(value=float(np.mean([0.1, 5.0, 5.0, 5.0])), failed=2, samples=4,
                      metric_mean=float(np.mean([0.1, 0.3, 0.2])))  # fmt: skip
    none = Objective(divergence=2.0).evaluate(_cols([math.nan, math.nan]))
    assert none.value == 2.0 and none.failed == 2 and none.samples == 2
    assert math.isnan(none.metric_mean)
    scalar = Objective(metric="thrust_rms").evaluate(_cols([0.1, 0.2], thrust=[10.0, 14.0]))
    assert scalar == Score(12.0, 0, 2, 12.0)


def test_campaign_tune_table_and_strip(tmp_path: Path) -> None:
    path = tmp_path / "c.toml"
    path.write_text(
        'name = "file"\nscenario = "hover"\ncontrollers = ["se3"]\nsamples = 1\n'
        '[vary."payload.mass"]\ndistribution = "uniform"\nlow = 0.0\nhigh = 0.5\n'
        '[tune]\nstatistic = "max"\n',
        encoding="utf-8",
    )
    assert tune_module._campaign_tune_table(path) == {"statistic": "max"}
    assert tune_module._campaign_tune_table(str(path)) == {"statistic": "max"}
    assert tune_module._campaign_tune_table({**CAMPAIGN_TUNE, "tune": {"effort": 1}}) == {
        "effort": 1
    }
    assert tune_module._campaign_tune_table(CAMPAIGN_TUNE) is None
    assert tune_module._campaign_tune_table("paper-attitude") is None
    stripped = tune_module._strip_tune(path)
    assert stripped.name == "file" and stripped.vary[0].key == "payload.mass"
    assert tune_module._strip_tune({**CAMPAIGN_TUNE, "tune": {}}) == CAMPAIGN_TUNE
    assert tune_module._strip_tune(CAMPAIGN_TUNE) is CAMPAIGN_TUNE
    # a relative scenario path is the campaign file's neighbour, wherever the cwd is
    sub = tmp_path / "sub"
    sub.mkdir()
    (sub / "s.toml").write_text(uamkit.load_scenario("hover").to_toml(), encoding="utf-8")
    text = path.read_text(encoding="utf-8").replace('scenario = "hover"', 'scenario = "s.toml"')
    (sub / "c.toml").write_text(text, encoding="utf-8")
    assert tune_module._strip_tune(sub / "c.toml").scenario == str((sub / "s.toml").resolve())
    (tmp_path / "plain.toml").write_text('name = "p"\n', encoding="utf-8")
    assert tune_module._strip_tune(tmp_path / "plain.toml") == tmp_path / "plain.toml"
    obj = Objective(statistic="median")
    assert tune_module._objective_doc({"statistic": "max"}, obj) == obj
    assert tune_module._objective_doc({"statistic": "max"}, None) == Objective(statistic="max")


def test_the_objective_in_words_names_every_penalty() -> None:
    assert Objective().describe() == "mean of position_rmse"
    obj = Objective(statistic="p95", effort=0.5, chatter=1e-5, saturation=2.0, torque_limit=3.0)
    assert obj.describe() == (
        "p95 of position_rmse + 0.5 × torque_rms + 1e-05 × torque_variation "
        "+ 2 × max(0, torque_rms − 3)"
    )
