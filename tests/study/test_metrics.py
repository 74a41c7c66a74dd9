"""The study metrics of SPEC §6b reach every table of runs through the one naming rule
(uamkit.runs.metrics): Result.summary(), campaign rows, sweeps, the tuning objective's
names and docs/results.md; the metric window `[metrics] from` changes the metrics and
only them."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import uamkit
from uamkit import study
from uamkit.runs import metrics
from uamkit.sweep import sweep
from uamkit.tune.errors import TuneError
from uamkit.tune.objective import parse_objective

NEW_VECTOR = ("torque_variation", "torque_diff_rms")
NEW_SCALAR = ("saturation_fraction", "saturation_longest")
NEW_COLUMNS = [
    *(f"{m}_{a}" for m in NEW_VECTOR for a in "xyz"),
    *NEW_SCALAR,
]


def test_the_summary_has_the_study_metrics_at_the_inner_rate() -> None:
    # Sensed: the commanded torque chatters; its record is the inner-rate input.
    r = uamkit.simulate("paper-attitude-s1-mocap", duration=0.5, record_inputs=True)
    s = r.summary()
    for name in NEW_VECTOR:
        assert len(s[name]) == 3 and all(v > 0.0 for v in s[name]), (name, s[name])
    assert s["saturation_fraction"] == 0.0 and s["saturation_longest"] == 0.0
    # The variation per second, by hand from the inner record (ideal actuators: the
    # applied torque is the commanded one), 500 steps of 1 ms.
    tau = np.asarray(r.inner_input)[:, 1:]
    d = np.diff(tau, axis=0)
    np.testing.assert_allclose(s["torque_variation"], np.abs(d).sum(axis=0) / 0.5, rtol=1e-9)
    np.testing.assert_allclose(s["torque_diff_rms"], np.sqrt((d**2).mean(axis=0)), rtol=1e-9)


def test_the_window_changes_the_metrics_and_not_the_log() -> None:
    whole = uamkit.simulate("paper-attitude-s1", duration=3.0)
    late = uamkit.simulate("paper-attitude-s1", duration=3.0, metrics__from=1.0)
    np.testing.assert_array_equal(whole.x, late.x)
    a, b = whole.summary(), late.summary()
    k0 = int(np.searchsorted(whole.t, 1.0))
    assert whole.t[k0] == 1.0
    e = whole.x[k0:] - whole.x_ref[k0:]
    np.testing.assert_allclose(b["position_rmse"], np.sqrt((e**2).mean(axis=0)), rtol=1e-12)
    assert b["position_rmse"][2] < a["position_rmse"][2]
    assert b["position_settling"] == a["position_settling"]
    # Without the table the scenario writes none: its TOML is as before the window.
    assert "[metrics]" not in whole.scenario.to_toml()
    assert "[metrics]" in late.scenario.to_toml()


def test_a_window_outside_the_run_is_refused_naming_the_field() -> None:
    with pytest.raises(uamkit.ScenarioError) as e:
        uamkit.simulate("hover", duration=2.0, metrics__from=2.0)
    msg = str(e.value)
    assert "metrics.from" in msg and "[0, 2) s" in msg, msg


def test_the_naming_rule_lists_the_new_metrics() -> None:
    cols = metrics.all_columns()
    for c in NEW_COLUMNS:
        assert c in cols
    assert metrics.metric_columns("torque_variation") == [
        "torque_variation_x",
        "torque_variation_y",
        "torque_variation_z",
    ]
    for name in (*NEW_VECTOR, *NEW_SCALAR):
        assert name in metrics.known_metrics()
        assert metrics.METRIC_DOCS[name]
    assert metrics.metric_unit("torque_variation_y") == "N·m/s"
    assert metrics.metric_unit("saturation_longest") == "s"
    # Every summary key is a metric of the rule, and every metric a summary key.
    s = uamkit.simulate("hover", duration=0.2).summary()
    assert set(s) == {*metrics.VECTOR_METRICS, *metrics.SCALAR_METRICS}
    row = metrics.summary_row(s)
    assert row["torque_variation_z"] == s["torque_variation"][2]
    assert row["saturation_fraction"] == s["saturation_fraction"]
    # A summary written before the metric existed: NaN, not an error.
    old = {k: v for k, v in s.items() if k not in (*NEW_VECTOR, *NEW_SCALAR)}
    assert all(math.isnan(metrics.summary_row(old)[c]) for c in NEW_COLUMNS)


JOINT_METRICS = ("joint_rmse", "joint_torque_peak", "joint_saturation_fraction")


def test_the_joint_metrics_are_the_actuated_arms_and_nan_without_one() -> None:
    # SPEC §11: a torque-actuated arm's summary carries them (from the core's summary).
    s = uamkit.simulate("hover-reach", duration=2.0).summary()
    assert set(JOINT_METRICS) <= set(s)
    assert 0.0 < s["joint_rmse"] < 0.1
    assert s["joint_torque_peak"] == 4.1  # the default servo's limit: it saturates
    assert 0.0 < s["joint_saturation_fraction"] < 1.0
    row = metrics.summary_row(s)
    assert row["joint_torque_peak"] == 4.1
    assert metrics.metric_unit("joint_rmse") == "rad"
    # A prescribed arm: None in the summary, NaN in a table.
    p = uamkit.simulate("hover", duration=0.2).summary()
    assert all(p[name] is None for name in JOINT_METRICS)
    assert all(math.isnan(metrics.summary_row(p)[name]) for name in JOINT_METRICS)


def test_campaign_rows_and_sweeps_carry_the_new_columns(tmp_path: Path) -> None:
    doc = {
        "name": "chatter-small",
        "scenario": "paper-attitude-s1-mocap",
        "controllers": ["proposed", "baseline"],
        "samples": 2,
        "chunk_size": 2,
        "seed": 1,
        "set": {"duration": 0.3, "metrics.from": 0.1},
        "vary": {"payload.mass": {"distribution": "uniform", "low": 0.0, "high": 1.0}},
        "success": [{"metric": "torque_variation", "max": 1e9}],
        "report": {"metrics": ["torque_diff_rms_x", "saturation_fraction"]},
    }
    study.run(doc, tmp_path / "c")
    _, cols = study.read_rows(tmp_path / "c")
    for c in NEW_COLUMNS:
        assert c in cols and len(cols[c]) == 4, c
    # Each row is the run's own summary, windowed: rerun the first one.
    first = uamkit.simulate(
        "paper-attitude-s1-mocap",
        controller=str(cols["controller"][0]),
        duration=0.3,
        metrics__from=0.1,
        payload__mass=float(cols["payload.mass"][0]),
    ).summary()
    assert cols["torque_variation_x"][0] == first["torque_variation"][0]
    s = sweep("hover", {"duration": [0.3, 0.5]}, samples=2)
    sc = s.columns()
    for c in NEW_COLUMNS:
        assert c in sc
    np.testing.assert_array_equal(sc["torque_diff_rms_y"], s.metric("torque_diff_rms", 1))


def test_the_tuning_objective_takes_the_new_names() -> None:
    for name in ("torque_variation", "torque_variation_x", "saturation_longest"):
        assert parse_objective({"metric": name}).metric == name
    cols = {
        "error_type": [None, None],
        **{c: np.array([1.0, 2.0]) for c in metrics.all_columns()},
        "torque_variation_y": np.array([5.0, 7.0]),
    }
    score = parse_objective({"metric": "torque_variation", "statistic": "max"}).evaluate(cols)
    assert score.value == 7.0
    with pytest.raises(TuneError) as e:
        parse_objective({"metric": "torque_chatter"})
    assert "torque_variation" in str(e.value)


def test_docs_results_metric_table_is_in_sync() -> None:
    doc = (Path(__file__).resolve().parents[2] / "docs" / "results.md").read_text("utf-8")
    begin, end = "<!-- metrics: begin -->\n", "<!-- metrics: end -->"
    assert begin in doc and end in doc
    table = doc.split(begin, 1)[1].split(end, 1)[0]
    assert table == metrics.metrics_markdown(), (
        "regenerate docs/results.md's metric table from uamkit.runs.metrics.metrics_markdown()"
    )


def test_a_sweep_of_summaries_without_the_new_metrics_gives_nan() -> None:
    s = sweep("hover", {"duration": [0.3, 0.5]}, samples=2)
    for summ in s.summaries:
        assert summ is not None
        for name in (*NEW_VECTOR, *NEW_SCALAR):
            del summ[name]
    assert np.isnan(s.metric("torque_variation", 0)).all()
    assert np.isnan(s.metric("saturation_fraction")).all()
    assert np.isfinite(s.metric("thrust_rms")).all()
