"""The scenario → SSP parameter mapping field by field, and its exact refusals (found by
mutation testing: the co-simulation tests only see the paper scenarios)."""

from __future__ import annotations

import copy
import re
from typing import Any

import pytest

import uamkit
from uamkit import ssp

HOVER: dict[str, Any] = uamkit.load_scenario("hover").to_dict()


def _hover() -> dict[str, Any]:
    return copy.deepcopy(HOVER)


def _refused(field: str, value: object, why: str) -> str:
    return re.escape(f"cannot write an SSP system: `{field}` = {value!r}: {why}")


def test_lag_free_rotors_map_to_their_parameters() -> None:
    d = _hover()
    d["plant"]["actuators"] = {
        "type": "rotors",
        "arm_length": 0.2,
        "yaw_coefficient": 0.01,
        "thrust_min": 0.5,
        "thrust_max": 9.0,
    }
    p = ssp._plant(d)
    assert p["actuators"] == "rotors"
    assert (p["rotor_arm_length"], p["rotor_yaw_coefficient"]) == (0.2, 0.01)
    assert (p["rotor_thrust_min"], p["rotor_thrust_max"]) == (0.5, 9.0)


def test_wind_without_a_mean_is_still_air_with_the_default_drag() -> None:
    d = _hover()
    d["disturbance"] = {"wind": {}}
    p = ssp._plant(d)
    assert p["wind"] is True
    assert [p[f"wind_mean[{i}]"] for i in (1, 2, 3)] == [0.0, 0.0, 0.0]
    assert p["drag_coefficient"] == 0.3
    d["disturbance"] = {"wind": {"mean": [1.0, -2.0, 0.5], "drag_coefficient": 0.7}}
    p = ssp._plant(d)
    assert [p[f"wind_mean[{i}]"] for i in (1, 2, 3)] == [1.0, -2.0, 0.5]
    assert p["drag_coefficient"] == 0.7


def test_an_arm_without_its_fixed_tool_row_is_refused_by_field() -> None:
    d = _hover()
    d["arm"]["dh"][3]["joint"] = True  # four rows, but four joints
    why = "the plant FMU has 3 joints and a fixed tool row"
    with pytest.raises(ValueError, match=_refused("arm.dh", d["arm"]["dh"], why)):
        ssp._plant(d)


def test_unsupported_profile_and_trajectory_kinds_are_refused_by_field() -> None:
    why = "the plant FMU has constant, sinusoid and step parts only"
    with pytest.raises(ValueError, match=_refused("disturbance.force.type", "ramp", why)):
        ssp._profile("force", {"type": "ramp"}, "disturbance.force")
    d = _hover()
    d["trajectory"] = {"type": "spiral"}
    why = "the reference FMU has paper, hover, circle, helix, figure-eight, waypoints"
    with pytest.raises(ValueError, match=_refused("trajectory.type", "spiral", why)):
        ssp._reference(d)
