"""``uamkit scenarios``: the shipped scenarios, one a line with its description."""

from __future__ import annotations

import argparse
from typing import Any

import uamkit
from uamkit.cli import options
from uamkit.cli.common import EXIT_OK, Texts
from uamkit.cli.scenario_args import _known_scenarios

TEXTS = Texts(
    help="list the shipped scenarios",
    description="List the shipped scenarios with their descriptions.",
)


def add_parser(sub: Any) -> None:
    options.add_command(sub, "scenarios", TEXTS, (), _cmd_scenarios)


def _describe(name: str) -> str:
    try:
        return str(getattr(uamkit.load_scenario(name), "description", "") or "")
    except uamkit.UamkitError:
        return ""


def _cmd_scenarios(args: argparse.Namespace) -> int:
    names = _known_scenarios()
    width = max((len(n) for n in names), default=0)
    for name in names:
        desc = _describe(name)
        print(f"{name:<{width}}  {desc}".rstrip())
    return EXIT_OK
