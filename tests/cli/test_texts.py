"""The parsers' texts are data (``TEXTS`` tables of each ``uamkit.cli`` module): every
entry is what its parser shows, and every help the parsers show comes from a table."""

from __future__ import annotations

import argparse
from typing import Any

import pytest

from uamkit.cli import (
    ablation,
    build_parser,
    compare,
    fmu,
    reproduce,
    run,
    scenarios,
    schema,
    study,
    sweep,
    tune,
)
from uamkit.cli import animate as cli_animate
from uamkit.cli.common import PROGRESS_HELP, Texts

#: Each table and the command path of the parser it describes.
TABLES: list[tuple[tuple[str, ...], Texts]] = [
    (("run",), run.TEXTS),
    (("reproduce",), reproduce.TEXTS),
    (("scenarios",), scenarios.TEXTS),
    (("schema",), schema.TEXTS),
    (("fmu",), fmu.TEXTS),
    (("fmu", "build"), fmu.BUILD_TEXTS),
    (("fmu", "system"), fmu.SYSTEM_TEXTS),
    (("sweep",), sweep.TEXTS),
    (("study",), study.TEXTS),
    (("study", "run"), study.RUN_TEXTS),
    (("study", "report"), study.REPORT_TEXTS),
    (("study", "list"), study.LIST_TEXTS),
    (("study", "compare-tuned"), compare.TEXTS),
    (("study", "ablation"), ablation.TEXTS),
    (("tune",), tune.TEXTS),
    (("animate",), cli_animate.TEXTS),
]


def _subparsers(parser: argparse.ArgumentParser) -> argparse._SubParsersAction[Any]:
    (action,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return action


def _walk(path: tuple[str, ...]) -> tuple[argparse.ArgumentParser, str | None]:
    """The parser at ``path`` and the help its parent lists it with."""
    parser = build_parser()
    listed: str | None = None
    for name in path:
        action = _subparsers(parser)
        listed = {c.dest: c.help for c in action._choices_actions}[name]
        parser = action.choices[name]
    return parser, listed


def _name(action: argparse.Action) -> str:
    """An option by its first spelling (`--out`, `--progress`), a positional by its dest."""
    return action.option_strings[0] if action.option_strings else action.dest


@pytest.mark.parametrize(("path", "texts"), TABLES, ids=[" ".join(p) for p, _ in TABLES])
def test_each_table_is_what_its_parser_shows(path: tuple[str, ...], texts: Texts) -> None:
    parser, listed = _walk(path)
    assert (listed, parser.description) == (texts.help, texts.description)
    skip = (argparse._HelpAction, argparse._SubParsersAction)
    shown = {_name(a): a.help for a in parser._actions if a.help and not isinstance(a, skip)}
    progress = shown.pop("--progress", None)
    assert progress in (None, PROGRESS_HELP)
    assert shown == dict(texts.args)


def test_every_subcommand_has_a_table() -> None:
    tabled = sorted(p[0] for p, _ in TABLES if len(p) == 1)
    assert sorted(_subparsers(build_parser()).choices) == tabled


def test_a_name_without_text_is_a_key_error() -> None:
    assert run.TEXTS["--out"] == "write log.csv, summary.json, scenario.toml and figures into DIR"
    with pytest.raises(KeyError):
        run.TEXTS["--nope"]
