"""Scenarios as data (issue 9, item 4): dict scenarios.

``Scenario.from_dict`` writes the dict out as TOML and reads it by ``Scenario.from_toml``,
so a dict scenario is validated exactly like a file; ``Scenario.to_dict`` is the TOML
tree of the scenario with every field written out.
"""

from __future__ import annotations

import json
import re
from typing import Any

import numpy as np
import pytest
import tomllib

import uamkit
from tests.helpers import DOC
from uamkit import Scenario, cli
from uamkit.schema_docs import REGENERATE, render


@pytest.mark.parametrize("name", uamkit.scenarios())
def test_every_shipped_scenario_round_trips_through_a_dict(name: str) -> None:
    sc = Scenario.builtin(name)
    d = sc.to_dict()
    # Two independent paths to the same tree: the binding's conversion and tomllib.
    assert d == tomllib.loads(sc.to_toml())
    back = Scenario.from_dict(d)
    assert back == sc
    assert back.to_toml() == sc.to_toml()
    # Every field is written out, defaults included.
    assert set(d) >= {"name", "duration", "rates", "plant", "arm", "payload", "controller"}


def test_a_dict_is_the_same_scenario_as_the_same_toml_text() -> None:
    d: dict[str, Any] = {
        "name": "dict-hover",
        "duration": 2.0,
        "plant": {"body_mass": 1.2, "ideal_attitude": False},
        "trajectory": {"type": "hover", "position": [0.0, 0.0, 1.0]},
        "controller": {"type": "se3", "k_x": 5},
    }
    text = """
name = "dict-hover"
duration = 2.0
[plant]
body_mass = 1.2
ideal_attitude = false
[trajectory]
type = "hover"
position = [0.0, 0.0, 1.0]
[controller]
type = "se3"
k_x = 5.0
"""
    sc = Scenario.from_dict(d)
    assert sc == Scenario.from_toml(text)
    assert sc.controller == "se3"
    assert sc.to_dict()["controller"]["k_x"] == 5.0
    # Fields left out take their defaults, as in a file.
    assert sc.to_dict()["rates"] == Scenario.builtin("hover").to_dict()["rates"]


def test_numpy_values_and_tuples_are_plain_values() -> None:
    base = Scenario.builtin("hover").to_dict()
    lists = dict(base, plant=dict(base["plant"], body_inertia=[0.02, 0.03, 0.04]))
    arrays = dict(
        base,
        plant=dict(base["plant"], body_inertia=np.array([0.02, 0.03, 0.04])),
        duration=np.float64(base["duration"]),
    )
    tuples = dict(base, plant=dict(base["plant"], body_inertia=(0.02, 0.03, 0.04)))
    sc = Scenario.from_dict(lists)
    assert Scenario.from_dict(arrays) == sc
    assert Scenario.from_dict(tuples) == sc
    assert sc.to_dict()["plant"]["body_inertia"] == [0.02, 0.03, 0.04]
    seeded = dict(base, arm=dict(base["arm"], link_masses=np.array([0.1, 0.1, 0.05])))
    assert Scenario.from_dict(seeded).to_dict()["arm"]["link_masses"] == [0.1, 0.1, 0.05]


def test_simulate_and_run_batch_take_a_dict() -> None:
    d = Scenario.builtin("hover").to_dict()
    d["duration"] = 1.0
    by_dict = uamkit.simulate(d)
    by_name = uamkit.simulate("hover", duration=1.0)
    assert by_dict.scenario == by_name.scenario
    np.testing.assert_array_equal(by_dict.x, by_name.x)
    # Overrides and a controller apply to a dict scenario as to any other.
    se3 = uamkit.simulate(d, "se3", controller__k_x=5.0)
    default_se3 = tomllib.loads(uamkit.Se3().config_toml())["controller"]
    assert se3.scenario.to_dict()["controller"] == dict(default_se3, k_x=5.0)
    (batched,) = uamkit.run_batch([d])
    np.testing.assert_array_equal(batched.x, by_dict.x)
    assert uamkit.load_scenario(d) == by_dict.scenario


def test_a_bad_value_is_the_error_of_the_same_file() -> None:
    d = Scenario.builtin("hover").to_dict()
    d["plant"]["body_mass"] = -1.0
    with pytest.raises(uamkit.ScenarioError) as from_dict:
        Scenario.from_dict(d)
    assert from_dict.value.field == "plant.body_mass"
    assert from_dict.value.value == "-1"
    text = Scenario.builtin("hover").to_toml().replace("body_mass = ", "body_mass = -1.0 #")
    with pytest.raises(uamkit.ScenarioError) as from_toml:
        Scenario.from_toml(text)
    assert str(from_dict.value) == str(from_toml.value)
    assert str(from_dict.value).startswith("invalid value for `plant.body_mass`: -1 (expected")


def test_unknown_keys_wrong_types_and_lengths_name_the_field() -> None:
    d = Scenario.builtin("hover").to_dict()
    # Named by their dotted field, never by a line of a TOML text the user never saw.
    with pytest.raises(uamkit.ScenarioError) as unknown:
        Scenario.from_dict(dict(d, plant=dict(d["plant"], bodymass=1.0)))
    assert str(unknown.value) == (
        "unknown scenario key `plant.bodymass` (known: body_mass, body_inertia, gravity, "
        "thrust_line, ideal_attitude, actuators)"
    )
    with pytest.raises(uamkit.ScenarioError) as wrong:
        Scenario.from_dict(dict(d, duration="long"))
    assert str(wrong.value) == (
        'invalid value for `duration`: "long" (expected a value of the field\'s type '
        '(invalid type: string "long", expected f64))'
    )
    assert wrong.value.field == "duration"
    with pytest.raises(uamkit.ScenarioError) as deep:
        Scenario.from_dict(dict(d, plant=dict(d["plant"], thrust_line=3)))
    assert deep.value.field == "plant.thrust_line"
    assert "line" not in str(deep.value).replace("thrust_line", "")
    with pytest.raises(uamkit.ScenarioError) as too_long:
        Scenario.from_dict(dict(d, initial=dict(d["initial"], position=[0.0, 0.0, 1.0, 2.0])))
    assert too_long.value.field == "initial.position"
    assert "exactly 3 entries (got 4)" in str(too_long.value)


def test_a_key_beside_a_kind_without_fields_is_refused() -> None:
    # Serde ignores such keys (the kind has no fields); the core's kept-versus-given check
    # names them, for a dict as for a file.
    d = Scenario.builtin("hover").to_dict()
    for table in ({"type": "paper", "radius": 2.0}, {"type": "hover", "radius": 2.0}):
        with pytest.raises(uamkit.ScenarioError) as e:
            Scenario.from_dict(dict(d, trajectory=table))
        assert str(e.value).startswith("unknown scenario key `trajectory.radius` (known: ")
    with pytest.raises(uamkit.ScenarioError) as e:
        Scenario.from_dict(dict(d, plant=dict(d["plant"], actuators={"type": "ideal", "tau": 0.1})))
    assert str(e.value) == "unknown scenario key `plant.actuators.tau` (known: type)"
    text = "name = 'x'\nduration = 1.0\n[arm.joints]\ntype = 'paper'\nrate = 1.0\n"
    with pytest.raises(uamkit.ScenarioError) as e:
        Scenario.from_toml(text)
    assert str(e.value) == "unknown scenario key `arm.joints.rate` (known: type)"
    Scenario.from_toml(text.replace("rate = 1.0\n", ""))


def test_values_toml_cannot_hold_name_their_path() -> None:
    d = Scenario.builtin("waypoints-grasp").to_dict()
    d["payload"]["mass"] = None
    with pytest.raises(uamkit.ScenarioError) as none:
        Scenario.from_dict(d)
    assert none.value.field == "payload.mass"
    assert none.value.value == "None"
    assert "TOML has no None" in str(none.value)
    d = Scenario.builtin("waypoints-grasp").to_dict()
    d["arm"]["dh"][1]["a"] = object()
    with pytest.raises(uamkit.ScenarioError) as obj:
        Scenario.from_dict(d)
    assert obj.value.field == "arm.dh[1].a"
    with pytest.raises(uamkit.ScenarioError) as key:
        Scenario.from_dict({"name": "k", "duration": 1.0, "plant": {1: 2.0}})
    assert key.value.field == "plant"
    assert key.value.expected == "string keys"
    loop: dict[str, Any] = {"name": "loop", "duration": 1.0}
    loop["plant"] = loop
    with pytest.raises(uamkit.ScenarioError, match=r"nested too deeply.*at most 64 levels"):
        Scenario.from_dict(loop)
    with pytest.raises(uamkit.ScenarioError, match=r"missing field `duration`"):
        Scenario.from_dict({"name": "no-duration"})


# ---------------------------------------------------------------- the JSON Schema


def _resolve(schema: dict[str, Any], node: dict[str, Any]) -> dict[str, Any]:
    ref = node.get("$ref")
    if ref is None:
        return node
    return dict(
        schema["$defs"][ref.rsplit("/", 1)[-1]], **{k: v for k, v in node.items() if k != "$ref"}
    )


def test_the_schema_is_the_rust_scenario_type() -> None:
    schema = uamkit.scenario_schema()
    assert schema["title"] == "Scenario"
    assert schema["type"] == "object"
    assert schema["additionalProperties"] is False  # deny_unknown_fields
    assert sorted(schema["required"]) == ["duration", "name"]
    # Every table is written out except `sensors`, whose absence means "no sensors", and
    # `metrics`, whose absence (the default window) means "the whole run".
    hover = set(Scenario.builtin("hover").to_dict())
    assert set(schema["properties"]) == hover | {"sensors", "metrics"}
    mocap = set(Scenario.builtin("paper-attitude-s1-mocap").to_dict())
    assert set(schema["properties"]) == mocap | {"metrics"}
    windowed = Scenario.builtin("hover").with_override("metrics.from", "1.0").to_dict()
    assert set(schema["properties"]) == set(windowed) | {"sensors"}
    # Doc comments are the descriptions, with their units.
    plant = _resolve(schema, schema["properties"]["plant"])
    assert plant["properties"]["body_mass"]["description"] == "Body mass `m_b`, kg."
    inertia = plant["properties"]["body_inertia"]
    assert (inertia["minItems"], inertia["maxItems"]) == (3, 3)
    dryden = schema["$defs"]["DrydenConfig"]["properties"]["seed"]
    assert dryden["type"] == "integer" and dryden["minimum"] == 0


def test_the_schema_defaults_are_the_defaults_of_a_loaded_scenario() -> None:
    # Two independent paths: the serde defaults as the schema states them, and the
    # fields a minimal dict scenario is given when loaded.
    schema = uamkit.scenario_schema()
    loaded = Scenario.from_dict({"name": "minimal", "duration": 1.0}).to_dict()
    defaults = {k: p["default"] for k, p in schema["properties"].items() if "default" in p}
    assert set(defaults) == set(loaded) - {"name", "duration"}
    for key, value in defaults.items():
        assert loaded[key] == value, key


@pytest.mark.parametrize("name", uamkit.scenarios())
def test_every_shipped_scenario_satisfies_the_schema(name: str) -> None:
    jsonschema = pytest.importorskip("jsonschema")
    jsonschema.Draft202012Validator(uamkit.scenario_schema()).validate(
        Scenario.builtin(name).to_dict()
    )


def test_the_schema_rejects_what_the_loader_rejects() -> None:
    jsonschema = pytest.importorskip("jsonschema")
    validator = jsonschema.Draft202012Validator(uamkit.scenario_schema())
    d = Scenario.builtin("hover").to_dict()
    bad = [
        dict(d, plant=dict(d["plant"], bodymass=1.0)),  # unknown field
        dict(d, duration="long"),  # wrong type
        dict(d, initial=dict(d["initial"], position=[0.0, 0.0])),  # wrong length
        dict(d, trajectory={"type": "spiral"}),  # unknown variant
        dict(d, controller=dict(d["controller"], type="magic")),
        {"name": "no-duration"},  # missing required field
    ]
    for item in bad:
        assert not validator.is_valid(item), item
        with pytest.raises(uamkit.ScenarioError):
            Scenario.from_dict(item)


def test_uamkit_schema_prints_the_schema(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["schema"]) == 0
    assert json.loads(capsys.readouterr().out) == uamkit.scenario_schema()
    assert cli.main(["schema", "--markdown"]) == 0
    assert capsys.readouterr().out == render()


def test_docs_scenarios_md_is_generated_from_the_schema() -> None:
    assert DOC.read_text(encoding="utf-8") == render(), (
        f"docs/scenarios.md is out of date: regenerate it with `{REGENERATE}`"
    )


def _leaves(value: Any, path: str) -> list[str]:
    """Dotted paths of every field of a scenario dict (array elements as `[i]`)."""
    if isinstance(value, dict):
        out = []
        for k, v in value.items():
            out += _leaves(v, f"{path}.{k}" if path else k)
        return out
    if isinstance(value, list) and value and isinstance(value[0], (dict, list)):
        return [p for v in value for p in _leaves(v, path + "[i]")]
    return [path]


def test_docs_scenarios_md_lists_every_field_of_every_shipped_scenario() -> None:
    text = DOC.read_text(encoding="utf-8")
    listed = set(re.findall(r"^\| `([^`]+)` \|", text, flags=re.M))
    for name in uamkit.scenarios():
        for path in _leaves(Scenario.builtin(name).to_dict(), ""):
            if path.endswith(".type") or path.endswith("[i]"):
                continue  # the type tag heads its section; matrix rows are their parent
            # A sum's terms are profiles again: listed once, at the sum's own path.
            path = path.replace(".terms[i]", "")
            assert path in listed, (name, path)
    for profile in ("disturbance.force", "disturbance.torque"):
        assert f"### `{profile}.terms[i]`\n\nAs `{profile}`." in text
    # Fields of types no shipped scenario uses are listed as well.
    for path in ["disturbance.wind.dryden.w20", "controller.rate_p", "trajectory.climb_rate"]:
        assert path in listed, path
