"""The scenario field reference renderer on small hand-written schemas: every type
phrase, default, range phrase, meaning, nested and recursive table, the tagged variants,
written out here by hand from the rules in ``uamkit.schema_docs`` (found by mutation
testing: ``docs/scenarios.md`` only exercises the constructs the real schema uses, e.g.
no numeric bounds)."""

from __future__ import annotations

import json
from typing import Any

import pytest

import uamkit
from tests.helpers import DOC
from uamkit import _core
from uamkit.schema_docs import REGENERATE, _clean, _Renderer, _value, render

DEFS: dict[str, Any] = {
    "Mode": {
        "description": "Speed.",
        "oneOf": [
            {"type": "string", "const": "fast-one", "description": "Quick."},
            {"type": "string", "const": "slow", "description": "Careful."},
        ],
    },
    "Row": {
        "type": "object",
        "description": "A row.",
        "properties": {"x": {"type": "number", "exclusiveMaximum": 2}},
        "required": ["x"],
    },
    "Node": {
        "type": "object",
        "description": "A node.",
        "properties": {
            "k": {"type": "number", "default": 1.0, "description": "Gain."},
            "child": {
                "anyOf": [{"$ref": "#/$defs/Node"}, {"type": "null"}],
                "description": "Its child.",
            },
        },
    },
    "Shape": {
        "description": "A shape.",
        "oneOf": [
            {
                "type": "object",
                "description": "A dot.",
                "properties": {"type": {"type": "string", "const": "dot"}},
                "required": ["type"],
            },
            {
                "type": "object",
                "properties": {
                    "type": {"type": "string", "enum": ["box"]},
                    "size": {"type": "number"},
                    "inner": {"$ref": "#/$defs/Row"},
                },
                "required": ["type", "size"],
            },
            {
                "allOf": [{"$ref": "#/$defs/Circle"}],
                "properties": {"type": {"type": "string", "const": "circle"}},
                "required": ["type"],
            },
        ],
    },
    "Circle": {
        "type": "object",
        "description": "A circle.",
        "properties": {"r": {"type": "number", "default": 2.0}, "inner": {"$ref": "#/$defs/Row"}},
        "required": ["r"],
    },
    "Big": {
        "type": "object",
        "properties": {k: {"type": "number"} for k in ("alpha", "beta", "gamma")},
    },
}

SCHEMA: dict[str, Any] = {
    "title": "Small",
    "description": "Top [`Thing`].",
    "type": "object",
    "required": ["name"],
    "properties": {
        "name": {"type": "string", "description": "Short | name."},
        "mass": {"type": "number", "default": 1.5, "minimum": 0, "description": "Mass, kg."},
        "on": {"type": "boolean", "default": False, "description": "Switch."},
        "count": {
            "type": ["integer", "null"],
            "maximum": 9,
            "exclusiveMinimum": 0,
            "description": "Count.",
        },
        "mode": {"$ref": "#/$defs/Mode", "default": "fast-one"},
        "pos": {
            "type": "array",
            "items": {"type": "number"},
            "minItems": 3,
            "maxItems": 3,
            "default": [0.0, 1.0, 2.0],
            "description": "Position.",
        },
        "rows": {
            "type": "array",
            "items": {"$ref": "#/$defs/Row"},
            "minItems": 1,
            "description": "Rows.",
        },
        "a": {"$ref": "#/$defs/Node", "default": {"k": 1.0}, "description": "First node."},
        "b": {"anyOf": [{"$ref": "#/$defs/Node"}, {"type": "null"}], "description": "Second node."},
        "shape": {"$ref": "#/$defs/Shape", "default": {"type": "dot"}},
        "big": {
            "$ref": "#/$defs/Big",
            "default": {"alpha": 1.0, "beta": 2.0, "gamma": 3.0, "delta": 4.0, "epsilon": 5.0},
        },
    },
    "$defs": DEFS,
}

HEAD = "| Field | Type | Default | Range | Meaning |\n|---|---|---|---|---|\n"
BODY = [
    "### The scenario (top level)\n\nTop `Thing`.",
    HEAD + "| `name` | string | required | — | Short \\| name. |\n"
    "| `mass` | number | `1.5` | ≥ 0 | Mass, kg. |\n"
    "| `on` | boolean | `false` | — | Switch. |\n"
    "| `count` | integer (optional: absent = none) | none | > 0, ≤ 9 | Count. |\n"
    '| `mode` | string: `"fast-one"` \\| `"slow"` | `"fast-one"` | — | '
    'Speed. `"fast-one"`: Quick; `"slow"`: Careful. |\n'
    "| `pos` | array of number | `[0.0, 1.0, 2.0]` | exactly 3 entries | Position. |\n"
    "| `rows` | array of table (`rows[i]`) | none | at least 1 entries | Rows. |\n"
    "| `a` | table (`a`) | `{k = 1.0}` | — | First node. |\n"
    "| `b` | table (`b`) (optional: absent = none) | none | — | Second node. |\n"
    '| `shape` | table (`shape`) | `{type = "dot"}` | — | A shape. |\n'
    "| `big` | table (`big`) | its fields' defaults | — |  |",
    "### `rows[i]`\n\nA row.",
    HEAD + "| `rows[i].x` | number | required | < 2 |  |",
    "### `a`\n\nFirst node. A node.",
    HEAD + "| `a.k` | number | `1.0` | — | Gain. |\n"
    "| `a.child` | table (`a.child`) (optional: absent = none) | none | — | Its child. |",
    "### `a.child`\n\nAs `a` (Its child).",
    "### `b`\n\nSecond node. A node.",
    HEAD + "| `b.k` | number | `1.0` | — | Gain. |\n"
    "| `b.child` | table (`b.child`) (optional: absent = none) | none | — | Its child. |",
    "### `b.child`\n\nAs `b` (Its child).",
    "### `shape`\n\nA shape.\n\n"
    'One of these types, chosen by `shape.type` (`"dot"`, `"box"`, `"circle"`):',
    '#### `shape` with `type = "dot"`\n\nA dot.',
    "No further fields.",
    '#### `shape` with `type = "box"`',
    HEAD + "| `shape.size` | number | required | — |  |\n"
    "| `shape.inner` | table (`shape.inner`) | none | — | A row. |",
    '#### `shape` with `type = "circle"`\n\nA circle.',
    HEAD + "| `shape.r` | number | `2.0` | — |  |\n"
    "| `shape.inner` | table (`shape.inner`) | none | — | A row. |",
    "### `shape.inner`\n\nA row.",
    HEAD + "| `shape.inner.x` | number | required | < 2 |  |",
    "### `big`",
    HEAD + "| `big.alpha` | number | none | — |  |\n"
    "| `big.beta` | number | none | — |  |\n"
    "| `big.gamma` | number | none | — |  |",
]


def _header() -> str:
    text = DOC.read_text(encoding="utf-8")
    return text[: text.index("### The scenario (top level)")]


def test_a_small_schema_renders_every_construct() -> None:
    got = render(SCHEMA)
    assert got == _header() + "\n\n".join(BODY) + "\n"


def test_the_header_and_the_default_schema() -> None:
    assert REGENERATE == "uamkit schema --markdown > docs/scenarios.md"
    header = _header()
    assert header.startswith("# Scenario field reference\n\n<!-- Generated from the scenario")
    assert f"`{REGENERATE}`" in header
    assert render() == render(json.loads(_core.scenario_schema()))
    assert render() == render(uamkit.scenario_schema())
    assert render().startswith(header)
    # A bare table: its title and an empty table.
    assert (
        render({"type": "object"})
        == header + "### The scenario (top level)\n\n" + HEAD.rstrip("\n") + "\n"
    )


def test_sibling_fields_of_one_type_are_both_written_out() -> None:
    schema = {
        "type": "object",
        "properties": {
            "p": {"$ref": "#/$defs/Row", "description": "Row."},
            "q": {"$ref": "#/$defs/Row"},
            "loop": {"$ref": "#/$defs/Loop"},
        },
        "$defs": {
            "Row": DEFS["Row"],
            "Loop": {
                "type": "object",
                "properties": {"again": {"$ref": "#/$defs/Loop"}},
            },
        },
    }
    body = render(schema).split("### The scenario (top level)", 1)[1]
    assert "### `p`\n\nRow. A row.\n\n" + HEAD + "| `p.x` | number | required | < 2 |  |" in body
    assert "### `q`\n\nA row.\n\n" + HEAD + "| `q.x` | number | required | < 2 |  |" in body
    # A recursion without a description: "As `loop`." alone.
    assert body.endswith(
        "### `loop`\n\n" + HEAD + "| `loop.again` | table (`loop.again`) | none | — |  |\n\n"
        "### `loop.again`\n\nAs `loop`.\n"
    )


def test_a_variant_table_without_a_type_description() -> None:
    schema = {
        "type": "object",
        "properties": {"v": {"$ref": "#/$defs/V", "description": "The v."}},
        "$defs": {
            "V": {
                "oneOf": [
                    {"type": "object", "properties": {"type": {"const": "one"}}},
                    {"type": "object", "properties": {"type": {"enum": ["two", "three"]}}},
                ]
            }
        },
    }
    body = render(schema).split("| `v` |", 1)[1]
    assert body.startswith(" table (`v`) | none | — | The v. |\n\n### `v`\n\nThe v.\n\n")
    assert 'One of these types, chosen by `v.type` (`"one"`):' in body
    assert '#### `v` with `type = "one"`\n\nNo further fields.' in body
    bare = {"type": "object", "properties": {"w": {"$ref": "#/$defs/V"}}, "$defs": schema["$defs"]}
    assert '### `w`\n\nOne of these types, chosen by `w.type` (`"one"`):' in render(bare)


def test_clean_makes_one_table_cell() -> None:
    assert _clean("See [`Foo`] and [`Bar`](https://x) here.") == (
        "See `Foo` and [`Bar`](https://x) here."
    )
    assert _clean("index \\[3\\] and \\[i\\]") == "index [3] and \\[i\\]"
    assert _clean("  two\n  lines\tand  spaces ") == "two lines and spaces"
    assert _clean("a | b") == "a \\| b"
    assert _clean("") == ""


def test_value_writes_defaults_as_toml_like_text() -> None:
    assert _value(True) == "true" and _value(False) == "false"
    assert _value('say "hi"') == '"say \\"hi\\""'
    assert _value(1.5) == "1.5" and _value(1e-7) == "1e-07" and _value(2.0) == "2.0"
    assert _value(3) == "3" and _value(None) == "None"
    assert _value([1, 2.0, "x", [True]]) == '[1, 2.0, "x", [true]]'
    assert _value({"a": 1, "b": {"c": False}}) == "{a = 1, b = {c = false}}"
    assert _value([]) == "[]" and _value({}) == "{}"


def _r(defs: dict[str, Any] | None = None) -> _Renderer:
    return _Renderer({"$defs": defs or {}})


def test_resolve_merges_references_and_all_of() -> None:
    r = _r(
        {
            "A": {"type": "object", "description": "a", "properties": {"x": {}}, "required": ["x"]},
            "B": {"$ref": "#/$defs/A"},
        }
    )
    plain = {"type": "number"}
    assert r.resolve(plain) == (plain, None)
    node, name = r.resolve({"$ref": "#/$defs/A", "description": "own"})
    assert name == "A"
    assert node == {
        "type": "object",
        "description": "own",
        "properties": {"x": {}},
        "required": ["x"],
    }
    node, name = r.resolve({"$ref": "#/$defs/B"})
    assert name == "B" and node["description"] == "a" and "$ref" not in node
    node, name = r.resolve(
        {
            "allOf": [{"$ref": "#/$defs/A"}],
            "properties": {"y": {}},
            "required": ["y", "x"],
        }
    )
    assert name is None
    assert node == {
        "type": "object",
        "description": "a",
        "properties": {"x": {}, "y": {}},
        "required": ["x", "y"],
    }
    node, _ = r.resolve({"allOf": [{"type": "number", "minimum": 1}], "maximum": 3})
    assert node == {"type": "number", "minimum": 1, "maximum": 3}


def test_nullable_strips_the_null_branch() -> None:
    for key in ("anyOf", "oneOf"):
        node = {key: [{"$ref": "#/x"}, {"type": "null"}], "description": "d"}
        assert _Renderer.nullable(node) == ({"description": "d", "$ref": "#/x"}, True)
        two = {key: [{"type": "number"}, {"type": "string"}, {"type": "null"}]}
        assert _Renderer.nullable(two) == (two, False)
        none = {key: [{"type": "number"}, {"type": "string"}]}
        assert _Renderer.nullable(none) == (none, False)
    assert _Renderer.nullable({"type": ["number", "null"], "minimum": 0}) == (
        {"type": "number", "minimum": 0},
        True,
    )
    assert _Renderer.nullable({"type": ["null", "string", "integer"]}) == (
        {"type": ["string", "integer"]},
        True,
    )
    assert _Renderer.nullable({"type": ["string", "integer"]}) == (
        {"type": ["string", "integer"]},
        False,
    )
    assert _Renderer.nullable({"type": "number"}) == ({"type": "number"}, False)
    assert _Renderer.nullable({"anyOf": "x"}) == ({"anyOf": "x"}, False)


def test_variants_and_tags() -> None:
    a, b = {"type": "string"}, {"type": "number"}
    assert _Renderer.variants({"oneOf": [a]}) == [a]
    assert _Renderer.variants({"anyOf": [b]}) == [b]
    assert _Renderer.variants({"oneOf": [a], "anyOf": [b]}) == [a]
    assert _Renderer.variants({"oneOf": "x"}) is None
    assert _Renderer.variants({"type": "object"}) is None
    assert _Renderer.tag({"properties": {"type": {"const": "a"}}}) == "a"
    assert _Renderer.tag({"properties": {"type": {"enum": ["b"]}}}) == "b"
    assert _Renderer.tag({"properties": {"type": {"enum": ["a", "b"]}}}) is None
    assert _Renderer.tag({"properties": {"type": {"enum": "b"}}}) is None
    assert _Renderer.tag({"properties": {"type": {"const": 3}}}) is None
    assert _Renderer.tag({"properties": {"kind": {"const": "a"}}}) is None
    assert _Renderer.tag({}) is None


def test_string_choices() -> None:
    r = _r()
    assert r.string_choices({"type": "string", "enum": ["a", 2]}) == [("a", ""), ("2", "")]
    assert r.string_choices({"enum": ["a"]}) is None
    assert r.string_choices({"type": "string"}) is None
    node = {
        "oneOf": [
            {"type": "string", "const": "a", "description": "The [`A`]."},
            {"type": "string", "enum": ["b", "c"], "description": "B or C."},
            {"type": "string", "const": "d"},
        ]
    }
    assert r.string_choices(node) == [
        ("a", "The `A`."),
        ("b", "B or C."),
        ("c", "B or C."),
        ("d", ""),
    ]
    assert (
        r.string_choices({"oneOf": [{"type": "string", "const": "a"}, {"type": "number"}]}) is None
    )
    assert (
        r.string_choices({"anyOf": [{"type": "string", "const": "a"}, {"type": "string"}]}) is None
    )


def test_range_phrases() -> None:
    r = _r({"Pos": {"type": "integer", "minimum": 1}})
    cases: list[tuple[dict[str, Any], str]] = [
        ({}, ""),
        ({"minimum": 0}, "≥ 0"),
        ({"exclusiveMinimum": 0.5}, "> 0.5"),
        ({"maximum": 5}, "≤ 5"),
        ({"exclusiveMaximum": 1.5}, "< 1.5"),
        (
            {"maximum": 5, "exclusiveMaximum": 6, "minimum": 1, "exclusiveMinimum": 0},
            "≥ 1, > 0, ≤ 5, < 6",
        ),
        ({"minItems": 3, "maxItems": 3}, "exactly 3 entries"),
        ({"minItems": 0, "maxItems": 0}, "exactly 0 entries"),
        ({"minItems": 2}, "at least 2 entries"),
        ({"maxItems": 4}, "at most 4 entries"),
        ({"minItems": 0}, "at least 0 entries"),
        ({"minItems": 1, "maxItems": 4}, "at least 1 entries, at most 4 entries"),
        (
            {"minItems": 2, "maxItems": 2, "items": {"minItems": 3, "maxItems": 3}},
            "exactly 2 entries, each exactly 3 entries",
        ),
        ({"items": {"$ref": "#/$defs/Pos"}}, "each ≥ 1"),
        ({"items": {"type": "number"}}, ""),
        ({"items": [{"minimum": 1}]}, ""),
        ({"items": {"items": {"maximum": 2}}}, "each each ≤ 2"),
    ]
    for node, want in cases:
        assert r.range_text(node) == want, node


def test_type_phrases() -> None:
    r = _r({"E": {"type": "string", "enum": ["x", "y"]}, "T": {"type": "object"}})
    cases: list[tuple[dict[str, Any], str]] = [
        ({"type": "number"}, "number"),
        ({"type": "integer"}, "integer"),
        ({"type": "boolean"}, "boolean"),
        ({"type": "string"}, "string"),
        ({"type": "array", "items": {"type": "integer"}}, "array of integer"),
        ({"type": "array"}, "array of null"),
        (
            {"type": "array", "items": {"type": "array", "items": {"type": "boolean"}}},
            "array of array of boolean",
        ),
        ({"type": "array", "items": {"$ref": "#/$defs/T"}}, "array of table (`p[i]`)"),
        ({"type": "object"}, "table (`p`)"),
        ({"oneOf": [{"type": "object"}, {"type": "number"}]}, "table (`p`)"),
        ({"$ref": "#/$defs/E"}, 'string: `"x"` \\| `"y"`'),
        (
            {"anyOf": [{"$ref": "#/$defs/E"}, {"type": "null"}]},
            'string: `"x"` \\| `"y"` (optional: absent = none)',
        ),
        ({"type": ["number", "null"]}, "number (optional: absent = none)"),
        (
            {"anyOf": [{"$ref": "#/$defs/T"}, {"type": "null"}]},
            "table (`p`) (optional: absent = none)",
        ),
        ({}, "null"),
        ({"type": ["string", "integer"]}, '["string", "integer"]'),
    ]
    for node, want in cases:
        assert r.type_text(node, "p") == want, node


def test_meanings() -> None:
    r = _r(
        {
            "E": {
                "description": "Mode.",
                "oneOf": [
                    {"type": "string", "const": "a", "description": "First one.."},
                    {"type": "string", "const": "b"},
                ],
            },
            "P": {"type": "string", "enum": ["x"], "description": "Plain."},
        }
    )
    assert r.meaning({"type": "number", "description": " Mass,\n kg. "}) == "Mass, kg."
    assert r.meaning({"type": "number"}) == ""
    assert r.meaning({"$ref": "#/$defs/E"}) == 'Mode. `"a"`: First one.'
    assert r.meaning({"$ref": "#/$defs/E", "description": "Own."}) == 'Own. `"a"`: First one.'
    assert r.meaning({"anyOf": [{"$ref": "#/$defs/E"}, {"type": "null"}]}) == (
        'Mode. `"a"`: First one.'
    )
    assert r.meaning({"$ref": "#/$defs/P"}) == "Plain."


@pytest.mark.parametrize("width", [59, 60, 61])
def test_a_long_default_table_is_summarised(width: int) -> None:
    # {k = "..."}: 8 characters around the string.
    default = {"k": "x" * (width - 8)}
    assert len(_value(default)) == width
    r = _Renderer({})
    r.table({"t": {"type": "object", "default": default}}, [], "", None)
    row = r.sections[-1].splitlines()[-1]
    want = "its fields' defaults" if width > 60 else f"`{_value(default)}`"
    assert row == f"| `t` | table (`t`) | {want} | — |  |"
    # Long lists and strings stay inline.
    r.table({"s": {"type": "string", "default": "y" * 70}}, [], "", None)
    assert f'`"{"y" * 70}"`' in r.sections[-1]


def test_table_rows_defaults_required_and_nested_tables() -> None:
    r = _r({"T": {"type": "object"}, "E": {"type": "string", "enum": ["a"]}})
    nested = r.table(
        {
            "type": {"type": "string"},
            "req": {"type": "number"},
            "opt": {"type": "number"},
            "dflt": {"type": "number", "default": 0},
            "t": {"$ref": "#/$defs/T"},
            "e": {"$ref": "#/$defs/E"},
            "grid": {"type": "array", "items": {"type": "array", "items": {"$ref": "#/$defs/T"}}},
            "nums": {"type": "array", "items": {"type": "number"}},
            "maybe": {"anyOf": [{"$ref": "#/$defs/T"}, {"type": "null"}]},
            "choice": {"oneOf": [{"type": "object"}, {"type": "object"}]},
        },
        ["req", "dflt"],
        "top",
        skip="type",
    )
    rows = r.sections[-1].splitlines()
    assert rows[:2] == HEAD.splitlines()
    assert rows[2:6] == [
        "| `top.req` | number | required | — |  |",
        "| `top.opt` | number | none | — |  |",
        "| `top.dflt` | number | `0` | — |  |",
        "| `top.t` | table (`top.t`) | none | — |  |",
    ]
    assert [n[0] for n in nested] == ["top.t", "top.grid[i][i]", "top.maybe", "top.choice"]
    assert nested[0][1] == {"$ref": "#/$defs/T"}
    assert nested[1][1] == {"$ref": "#/$defs/T"}
    r2 = _r()
    r2.table({"x": {"type": "number"}}, [], "", skip=None)
    assert r2.sections == [HEAD + "| `x` | number | none | — |  |"]
