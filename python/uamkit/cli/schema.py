"""``uamkit schema [--markdown]``: the scenario's JSON Schema, or its field reference."""

from __future__ import annotations

import argparse
import sys
from typing import Any

import uamkit
from uamkit.cli import options
from uamkit.cli.common import EXIT_OK, Texts
from uamkit.schema_docs import render as render_scenario_docs

TEXTS = Texts(
    help="print the JSON Schema of a scenario",
    description="Print the JSON Schema (draft 2020-12) of a scenario, generated from the "
    "Rust configuration types; with --markdown, the field reference docs/scenarios.md "
    "rendered from it.",
    args={"--markdown": "print the field reference (Markdown) instead of the schema"},
)


def add_parser(sub: Any) -> None:
    markdown = options.arg("--markdown", action="store_true")
    options.add_command(sub, "schema", TEXTS, (markdown,), _cmd_schema)


def _cmd_schema(args: argparse.Namespace) -> int:
    if args.markdown:
        sys.stdout.write(render_scenario_docs())
    else:
        print(uamkit._core.scenario_schema())
    return EXIT_OK
