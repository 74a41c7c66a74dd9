"""uamkit.envs.compare: a campaign's native rows are the campaign's own, a Python
controller's rows are its runs on the same sampled scenarios, failures are rows, the
report covers every label, and bad labels are one clear error."""

from __future__ import annotations

import doctest
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import uamkit
from uamkit import study
from uamkit.envs import PolicyController, compare
from uamkit.runs.metrics import all_columns, summary_row
from uamkit.runs.overrides import sample_items
from uamkit.runs.sampling import draw

CAMPAIGN: dict[str, Any] = {
    "name": "policy-demo",
    "scenario": "hover",
    "controllers": ["se3", "pid"],
    "samples": 3,
    "chunk_size": 2,
    "seed": 5,
    "set": {"duration": 0.6, "initial.position": [0.0, 0.0, 1.0]},
    "vary": {
        "payload.mass": {"distribution": "uniform", "low": 0.0, "high": 0.4},
        "initial.position[0]": {"distribution": "uniform", "low": -0.2, "high": 0.2},
    },
    "success": [{"metric": "position_rmse", "max": 0.1}],
}


def level(obs: np.ndarray) -> np.ndarray:
    """A hand-written policy: thrust on the height error, torques levelling the body."""
    return np.array([-0.3 * obs[2] - 0.2 * obs[5], -0.3 * obs[7], -0.3 * obs[8], 0.0])


def policy(sc: uamkit.Scenario) -> PolicyController:
    return PolicyController(level, "hover", scenario=sc)


def test_native_rows_are_the_campaigns_own_and_policy_rows_its_runs(tmp_path: Path) -> None:
    spec, cols = compare.paired_rows(CAMPAIGN, {"level": policy})
    assert spec.labels == ["se3", "pid", "level"]
    assert [c.type for c in spec.controllers] == ["se3", "pid", compare.PYTHON_TYPE]
    assert cols["sample"].tolist() == [0, 0, 0, 1, 1, 1, 2, 2, 2]
    assert cols["controller"].tolist() == ["se3", "pid", "level"] * 3
    study.run(CAMPAIGN, tmp_path / "c")
    _, want = study.read_rows(tmp_path / "c")
    native = cols["controller"] != "level"
    for name in ["sample", "payload.mass", "initial.position[0]", *all_columns()]:
        np.testing.assert_array_equal(cols[name][native], want[name], err_msg=name)
    # Sample 2 of the policy: its own run on that sample's scenario, built by hand.
    keys = ["payload.mass", "initial.position[0]"]
    params = draw(spec.vary, 3, seed=5, method=spec.method)
    values = [params[k][2] for k in keys]
    sc = uamkit.load_scenario("hover").with_overrides(
        None, [*spec.settings, *sample_items(keys, values)]
    )
    assert math.isclose(sc.to_dict()["payload"]["mass"], float(values[0]))
    ctrl = PolicyController(level, "hover", scenario=sc)
    assert ctrl.fleet.hover_thrust(0) > PolicyController(level, "hover").fleet.hover_thrust(0)
    row = summary_row(uamkit.simulate(sc, ctrl).summary())
    got = {name: cols[name][8] for name in all_columns()}
    assert got == pytest.approx(row, nan_ok=True, rel=0, abs=0)
    assert cols["error_type"][8] is None and cols["error"][8] is None


def test_a_failing_python_controller_is_a_failed_row_and_the_report_covers_it() -> None:
    def wild(sc: uamkit.Scenario) -> PolicyController:
        return PolicyController(lambda o: [0.0, math.inf, 0.0, 0.0], "hover", scenario=sc)

    report = compare.paired_report(CAMPAIGN, {"level": policy, "wild": wild}, samples=2)
    assert list(report["controllers"]) == ["se3", "pid", "level", "wild"]
    assert set(report["paired"]) == {"pid", "level", "wild"}
    w = report["controllers"]["wild"]
    assert w["runs"] == 2 and w["failed"] == 2 and w["success_rate"] == 0.0
    worst = [r for r in report["worst"] if r["controller"] == "wild"]
    assert worst and all(r["command"] is None for r in worst)
    assert all(
        r["error"]
        == "controller error at t = 0.0000 s: ScenarioError: invalid value for `action[1]`: "
        "inf (expected a finite number (clipped to [-1, 1]))"
        for r in worst
    ), worst
    native = [r for r in report["worst"] if r["controller"] == "pid"]
    assert all(r["command"].startswith("uamkit run hover --controller pid") for r in native)


def test_an_interrupt_inside_a_python_controller_is_not_a_failed_row() -> None:
    def stop(sc: uamkit.Scenario) -> Any:
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        compare.paired_rows(CAMPAIGN, {"stop": stop}, samples=1)


@pytest.mark.parametrize("label", ["se3", ""])
def test_a_label_the_campaign_has_or_an_empty_one_is_refused(label: str) -> None:
    with pytest.raises(study.CampaignError) as info:
        compare.paired_rows(CAMPAIGN, {label: policy})
    assert str(info.value) == (
        f"invalid value for `controllers`: {label!r} (expected a new, non-empty label; the "
        "campaign has se3, pid)"
    )
    assert info.value.field == "controllers"


def test_the_module_docstring_example_runs() -> None:
    result = doctest.testmod(compare, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.attempted >= 3 and result.failed == 0
