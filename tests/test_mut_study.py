"""Campaign pieces the campaign runs use only indirectly (found by mutation testing)."""

from __future__ import annotations

import uamkit
from uamkit.study.spec import parse


def test_base_scenario_applies_every_fixed_setting_and_keeps_the_controller() -> None:
    c = parse(
        {
            "name": "t",
            "scenario": "hover",
            "controllers": ["se3"],
            "samples": 2,
            "set": {"duration": 0.75, "payload": {"mass": 0.25}, "controller": {"tau_d": 0.07}},
            "vary": {"payload.t_grasp": {"distribution": "uniform", "low": 0.0, "high": 0.5}},
        }
    )
    plain = uamkit.load_scenario("hover").to_dict()
    got = c.base_scenario().to_dict()
    assert got["duration"] == 0.75
    assert got["payload"]["mass"] == 0.25
    assert got["controller"]["tau_d"] == 0.07
    # the controller type is the scenario's own (the campaign's controllers are applied
    # per sample), and nothing else moved
    assert got["controller"]["type"] == plain["controller"]["type"]
    for table in ("plant", "arm", "initial", "rates", "trajectory"):
        assert got[table] == plain[table], table
