"""The scenario field reference ``docs/scenarios.md``, rendered from the JSON Schema.

The schema (:func:`uamkit.scenario_schema`, ``uamkit schema``) is generated from the Rust
configuration types, so this reference is too: every field by its dotted path, with its
type, default, the range the schema states (lengths of fixed arrays, integer bounds) and
its meaning and unit (the Rust doc comment). Tables that are one of several types
(``trajectory``, ``controller``, the disturbance profiles, ...) list every type with its
own fields. ``uamkit schema --markdown > docs/scenarios.md`` regenerates the file; a test
fails when the committed file differs.
"""

from __future__ import annotations

import json
import re
from typing import Any

from uamkit import _core

Node = dict[str, Any]

REGENERATE = "uamkit schema --markdown > docs/scenarios.md"


def _clean(text: str) -> str:
    """A doc comment as one Markdown table cell: one line, intra-doc links unwrapped."""
    text = re.sub(r"\[(`[^`]+`)\](?!\()", r"\1", text)
    text = re.sub(r"\\\[(\d+)\\\]", r"[\1]", text)
    text = " ".join(text.split())
    return text.replace("|", "\\|")


def _value(v: Any) -> str:
    """A default value as TOML-like inline text."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {_value(x)}" for k, x in v.items()) + "}"
    return str(v)


class _Renderer:
    """Walks the schema from the root table; one Markdown section per table."""

    def __init__(self, schema: Node) -> None:
        self.schema = schema
        self.defs: dict[str, Node] = schema.get("$defs", {})
        self.sections: list[str] = []
        # $def name -> dotted path, of the tables being written out (the ancestors of the
        # current one): a recursive type (a sum of profiles) refers to its ancestor.
        self.rendered: dict[str, str] = {}

    def resolve(self, node: Node) -> tuple[Node, str | None]:
        """``node`` with a ``$ref`` replaced by its definition (and the definition name)."""
        name: str | None = None
        parts: list[Node] = []
        ref = node.get("$ref")
        if ref is not None:
            name = str(ref).rsplit("/", 1)[-1]
            parts.append(self.resolve(self.defs[name])[0])
        parts += [self.resolve(p)[0] for p in node.get("allOf", [])]
        if not parts:
            return node, None
        # The node's own keys win, except that tables' fields and required keys add up
        # (an internally tagged variant: its `type` plus the fields of its struct).
        merged: Node = {}
        props: Node = {}
        required: list[str] = []
        for part in [*parts, node]:
            props.update(part.get("properties", {}))
            required += [r for r in part.get("required", []) if r not in required]
            merged.update({k: v for k, v in part.items() if k not in ("$ref", "allOf")})
        if props:
            merged["properties"] = props
            merged["required"] = required
        return merged, name

    @staticmethod
    def nullable(node: Node) -> tuple[Node, bool]:
        """``node`` without the ``null`` branch of an ``Option`` (and whether it had one)."""
        for key in ("anyOf", "oneOf"):
            options = node.get(key)
            if isinstance(options, list) and any(o.get("type") == "null" for o in options):
                rest = [o for o in options if o.get("type") != "null"]
                if len(rest) == 1:
                    out = {k: v for k, v in node.items() if k != key}
                    out.update(rest[0])
                    return out, True
        t = node.get("type")
        if isinstance(t, list) and "null" in t:
            rest_t = [x for x in t if x != "null"]
            return dict(node, type=rest_t[0] if len(rest_t) == 1 else rest_t), True
        return node, False

    @staticmethod
    def variants(node: Node) -> list[Node] | None:
        options = node.get("oneOf") or node.get("anyOf")
        return options if isinstance(options, list) else None

    @staticmethod
    def tag(variant: Node) -> str | None:
        """The ``type = "..."`` value of an internally tagged variant."""
        prop = variant.get("properties", {}).get("type", {})
        const = prop.get("const")
        if const is None and isinstance(prop.get("enum"), list) and len(prop["enum"]) == 1:
            const = prop["enum"][0]
        return const if isinstance(const, str) else None

    def plain_union(self, node: Node, path: str) -> str | None:
        """The type in words of an untagged choice of plain values (``4.1`` or
        ``[4.1, 4.1]``: a number or an array of numbers), or ``None``."""
        options = self.variants(node)
        if options is None:
            return None
        words = []
        for o in options:
            r, _ = self.resolve(o)
            if r.get("type") in (None, "object", "null") or "properties" in r:
                return None
            words.append(self.type_text(r, path))
        return " or ".join(words)

    def string_choices(self, node: Node) -> list[tuple[str, str]] | None:
        """``(value, meaning)`` of a string enum, or ``None``."""
        if isinstance(node.get("enum"), list) and node.get("type") == "string":
            return [(str(v), "") for v in node["enum"]]
        options = self.variants(node)
        if options is None:
            return None
        out = []
        for o in options:
            if o.get("type") != "string":
                return None
            if "const" in o:
                out.append((str(o["const"]), _clean(o.get("description", ""))))
            elif isinstance(o.get("enum"), list):
                out.extend((str(v), _clean(o.get("description", ""))) for v in o["enum"])
            else:
                return None
        return out

    def range_text(self, node: Node) -> str:
        parts = []
        if "minimum" in node:
            parts.append(f"≥ {node['minimum']}")
        if "exclusiveMinimum" in node:
            parts.append(f"> {node['exclusiveMinimum']}")
        if "maximum" in node:
            parts.append(f"≤ {node['maximum']}")
        if "exclusiveMaximum" in node:
            parts.append(f"< {node['exclusiveMaximum']}")
        lo, hi = node.get("minItems"), node.get("maxItems")
        if lo is not None and lo == hi:
            parts.append(f"exactly {lo} entries")
        else:
            if lo is not None:
                parts.append(f"at least {lo} entries")
            if hi is not None:
                parts.append(f"at most {hi} entries")
        items = node.get("items")
        if isinstance(items, dict):
            inner = self.range_text(self.resolve(items)[0])
            if inner:
                parts.append(f"each {inner}")
        return ", ".join(parts)

    def type_text(self, node: Node, path: str) -> str:
        """The type of a field in words; tables point at their own section."""
        node, _ = self.resolve(node)
        node, optional = self.nullable(node)
        node, _ = self.resolve(node)
        choices = self.string_choices(node)
        union = self.plain_union(node, path)
        if choices is not None:
            text = "string: " + " \\| ".join(f'`"{v}"`' for v, _ in choices)
        elif union is not None:
            text = union
        elif self.variants(node) is not None or node.get("type") == "object":
            text = f"table (`{path}`)"
        else:
            t = node.get("type")
            if t == "array":
                items = node.get("items", {})
                text = "array of " + self.type_text(items, path + "[i]")
            elif t == "number":
                text = "number"
            elif t == "integer":
                text = "integer"
            elif t == "boolean":
                text = "boolean"
            elif t == "string":
                text = "string"
            else:
                text = json.dumps(t)
        return text + (" (optional: absent = none)" if optional else "")

    def meaning(self, node: Node) -> str:
        """The description of a field, with the meaning of each value of a string enum."""
        resolved, _ = self.resolve(node)
        resolved, _ = self.nullable(resolved)
        resolved, _ = self.resolve(resolved)
        text = _clean(node.get("description") or resolved.get("description") or "")
        choices = self.string_choices(resolved)
        if choices is not None and any(m for _, m in choices):
            text += " " + "; ".join(f'`"{v}"`: {m.rstrip(".")}' for v, m in choices if m) + "."
        return text.strip()

    def table(
        self, props: Node, required: list[str], path: str, skip: str | None
    ) -> list[tuple[str, Node]]:
        """The field rows of one table; returns its nested tables (path, node), each to
        become a section of its own."""
        rows = ["| Field | Type | Default | Range | Meaning |", "|---|---|---|---|---|"]
        nested: list[tuple[str, Node]] = []
        for key, prop in props.items():
            if key == skip:
                continue
            sub = f"{path}.{key}" if path else key
            if "default" in prop:
                default = _value(prop["default"])
                if len(default) > 60 and isinstance(prop["default"], dict):
                    default = "its fields' defaults"
                else:
                    default = f"`{default}`"
            elif key in required:
                default = "required"
            else:
                default = "none"
            resolved, _ = self.resolve(prop)
            resolved, _ = self.nullable(resolved)
            resolved, _ = self.resolve(resolved)
            rows.append(
                f"| `{sub}` | {self.type_text(prop, sub)} | {default} "
                f"| {self.range_text(resolved) or '—'} | {self.meaning(prop)} |"
            )
            # A table, or an array (of arrays) of tables: a section of its own.
            element: Node = prop
            inner = resolved
            inner_path = sub
            while inner.get("type") == "array" and isinstance(inner.get("items"), dict):
                element = inner["items"]
                inner, _ = self.resolve(element)
                inner_path += "[i]"
            if (
                self.string_choices(inner) is None
                and self.plain_union(inner, inner_path) is None
                and (inner.get("type") == "object" or self.variants(inner) is not None)
            ):
                nested.append((inner_path, element))
        self.sections.append("\n".join(rows))
        return nested

    def section(self, path: str, node: Node) -> None:
        """The section of the table at ``path`` (a struct, or one of several types)."""
        name = self.resolve(self.nullable(self.resolve(node)[0])[0])[1] or self.resolve(node)[1]
        if name is not None and name not in self.rendered:
            self.rendered[name] = path
            try:
                self._section(path, node)
            finally:
                del self.rendered[name]
        else:
            self._section(path, node)

    def _section(self, path: str, node: Node) -> None:
        resolved, name = self.resolve(node)
        resolved, _ = self.nullable(resolved)
        resolved, inner_name = self.resolve(resolved)
        name = inner_name or name
        title = f"### `{path}`" if path else "### The scenario (top level)"
        if name is not None and self.rendered.get(name, path) != path:
            what = _clean(str(node.get("description", ""))).rstrip(".")
            same = f"As `{self.rendered[name]}`" + (f" ({what})" if what else "") + "."
            self.sections.append(f"{title}\n\n{same}")
            return
        # The field's doc comment, then the type's (when they differ).
        own = _clean(str(node.get("description", "")))
        of_type = _clean(str(self.defs[name].get("description", ""))) if name else ""
        description = " ".join(dict.fromkeys(t for t in (own, of_type) if t))
        variants = self.variants(resolved)
        if variants is not None:
            tags = [self.tag(self.resolve(v)[0]) for v in variants]
            listing = ", ".join(f'`"{t}"`' for t in tags if t)
            choice = f"One of these types, chosen by `{path}.type` ({listing}):"
            self.sections.append("\n\n".join(p for p in (title, description, choice) if p))
            nested: list[tuple[str, Node]] = []
            for variant in variants:
                v, _ = self.resolve(variant)
                tag = self.tag(v)
                head = f'#### `{path}` with `type = "{tag}"`'
                text = _clean(v.get("description", ""))
                props = {k: p for k, p in v.get("properties", {}).items() if k != "type"}
                self.sections.append(f"{head}\n\n{text}" if text else head)
                if props:
                    found = self.table(props, list(v.get("required", [])), path, skip="type")
                    nested += [n for n in found if n[0] not in {p for p, _ in nested}]
                else:
                    self.sections.append("No further fields.")
            for sub, prop in nested:
                self.section(sub, prop)
            return
        props = resolved.get("properties", {})
        self.sections.append(f"{title}\n\n{description}" if description else title)
        for sub, prop in self.table(props, list(resolved.get("required", [])), path, skip=None):
            self.section(sub, prop)


def render(schema: Node | None = None) -> str:
    """``docs/scenarios.md``: the field reference rendered from ``schema`` (default: the
    scenario schema of the installed extension)."""
    if schema is None:
        schema = json.loads(_core.scenario_schema())
    r = _Renderer(schema)
    r.section("", schema)
    header = (
        "# Scenario field reference\n\n"
        f"<!-- Generated from the scenario JSON Schema; do not edit. Regenerate with\n"
        f"     `{REGENERATE}`. tests/test_scenarios_as_data.py fails when\n"
        "     this file differs from the generated text. -->\n\n"
        "Every field of a scenario, as a TOML file (`[plant]` is the table `plant`), a dict\n"
        "(`Scenario.from_dict`, `Scenario.to_dict`) or a dotted override key (`--set\n"
        "plant.body_mass=1.2`, `simulate(..., plant__body_mass=1.2)`). The JSON Schema it is\n"
        "rendered from is generated from the Rust configuration types (`uamkit schema`,\n"
        "`uamkit.scenario_schema()`); the meanings and units are their doc comments. Units are\n"
        "SI; frames: W (world, ENU, z up) and B (body, x forward, z up). *Range* is what the\n"
        "schema states; the accepted range of a value (checked when the scenario is loaded,\n"
        "the error naming the field, the value and the range) is in its meaning. `[i]` is an\n"
        "array index (`arm.dh[1].a` as an override key).\n"
    )
    return header + "\n" + "\n\n".join(s.strip() for s in r.sections) + "\n"
