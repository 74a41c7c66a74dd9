"""The arguments as data (:mod:`uamkit.cli.options`: :class:`Arg`, :func:`add_arguments`,
:func:`add_command`, the arguments several commands share) and :func:`forwarded`."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import pytest

from uamkit.cli.common import PROGRESS_HELP, Texts
from uamkit.cli.options import (
    BACKEND,
    BACKEND_ARGS,
    OUT_FOLDER,
    PARTS_ARGS,
    PARTS_TEXTS,
    PROGRESS,
    Arg,
    add_arguments,
    add_command,
    add_group,
    arg,
    forwarded,
)
from uamkit.cli.scenario_args import scenario_arguments

TEXTS = Texts(
    help="one line",
    description="the paragraph",
    args={"campaign": "the campaign", "--out": "the folder", "--backend": "where"},
)


def _wide(prog: str) -> argparse.HelpFormatter:
    """A formatter whose lines do not depend on the terminal's width (``COLUMNS``)."""
    return argparse.HelpFormatter(prog, width=200)


def _help_of(parser: argparse.ArgumentParser) -> dict[str, str | None]:
    return {a.dest: a.help for a in parser._actions if not isinstance(a, argparse._HelpAction)}


def test_arg_is_the_add_argument_call_it_stands_for() -> None:
    assert arg("--out", metavar="DIR", type=Path, required=True) == OUT_FOLDER
    assert OUT_FOLDER == Arg("--out", {"metavar": "DIR", "type": Path, "required": True})


def test_but_changes_only_the_given_options() -> None:
    quiet = BACKEND.but(help=None, default="dask")
    assert quiet == Arg(
        "--backend", {"choices": ("local", "dask"), "default": "dask", "help": None}
    )
    assert BACKEND.options == {"choices": ("local", "dask"), "default": "local"}


def test_add_arguments_takes_each_help_from_the_texts_unless_its_own() -> None:
    p = argparse.ArgumentParser()
    add_arguments(p, TEXTS, (arg("campaign", metavar="C"), OUT_FOLDER, BACKEND.but(help=None)))
    add_arguments(p, Texts(), (PROGRESS,))
    assert _help_of(p) == {
        "campaign": "the campaign",
        "out": "the folder",
        "backend": None,
        "progress": PROGRESS_HELP,
    }
    args = p.parse_args(["c1", "--out", "x", "--no-progress"])
    assert vars(args) == {"campaign": "c1", "out": Path("x"), "backend": "local", "progress": False}


def test_add_arguments_refuses_an_argument_without_text() -> None:
    with pytest.raises(KeyError, match="--seed"):
        add_arguments(argparse.ArgumentParser(), TEXTS, (arg("--seed", type=int),))


def test_add_arguments_into_a_group() -> None:
    p = argparse.ArgumentParser(prog="x", formatter_class=_wide)
    group = p.add_mutually_exclusive_group(required=True)
    add_arguments(group, TEXTS, (arg("--out"), BACKEND))
    assert p.format_usage() == "usage: x [-h] (--out OUT | --backend {local,dask})\n"


def test_add_command_lists_describes_and_dispatches() -> None:
    def handler(args: Any) -> int:
        return 7

    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers(dest="command")
    p = add_command(sub, "go", TEXTS, (OUT_FOLDER,), handler)
    (listed,) = sub._choices_actions
    assert (listed.dest, listed.help) == ("go", "one line")
    assert p.description == "the paragraph"
    args = parser.parse_args(["go", "--out", "d"])
    assert (args.command, args.out, args.handler(args)) == ("go", Path("d"), 7)


def test_forwarded_names_the_options_as_keyword_arguments() -> None:
    args = argparse.Namespace(trials=3, campaign_samples=None, seed=0, out=Path("o"))
    assert forwarded(args, "campaign_samples", "trials") == {"campaign_samples": None, "trials": 3}
    assert forwarded(args) == {}
    with pytest.raises(AttributeError, match="sampler"):
        forwarded(args, "sampler")


def test_the_execution_options_of_a_campaign() -> None:
    p = argparse.ArgumentParser(prog="x", formatter_class=_wide)
    texts = Texts(
        args={"--backend": "b", "--scheduler": "s", "--connect-timeout": "t", "--workers": "w"}
    )
    add_arguments(p, texts, BACKEND_ARGS)
    assert p.format_usage() == (
        "usage: x [-h] [--backend {local,dask}] [--scheduler ADDR] [--connect-timeout S] "
        "[--workers N]\n"
    )
    assert vars(p.parse_args([])) == {
        "backend": "local", "scheduler": None, "connect_timeout": 10.0, "workers": None
    }  # fmt: skip


def test_the_options_of_a_command_of_parts() -> None:
    p = argparse.ArgumentParser(prog="x", formatter_class=_wide)
    add_arguments(p, Texts(args={"--resume": "r", **PARTS_TEXTS}), PARTS_ARGS)
    assert p.format_usage() == (
        "usage: x [-h] [--resume] [--backend {local,dask}] [--scheduler ADDR] "
        "[--connect-timeout S] [--workers N] [--progress | --no-progress]\n"
    )
    assert PARTS_TEXTS["--workers"] == "local: rayon threads; dask LocalCluster: worker processes"
    assert {a.name for a in BACKEND_ARGS} == set(PARTS_TEXTS)


def test_scenario_arguments_name_a_scenario() -> None:
    p = argparse.ArgumentParser(prog="x", formatter_class=_wide)
    texts = Texts(args={"target": "t", "--controller": "c", "--set": "s"})
    add_arguments(p, texts, scenario_arguments(target="target", metavar="RUN"))
    assert p.format_usage() == "usage: x [-h] [--controller NAME] [--set KEY=VALUE] RUN\n"
    args = p.parse_args(["r", "--set", "a=1", "--set", "b=2"])
    assert vars(args) == {"target": "r", "controller": None, "set": ["a=1", "b=2"]}
    assert vars(p.parse_args(["r"]))["set"] == []


def test_add_group_needs_one_of_its_subcommands(capsys: pytest.CaptureFixture[str]) -> None:
    parser = argparse.ArgumentParser(prog="x", formatter_class=_wide)
    top = parser.add_subparsers(dest="command")
    group = add_group(top, "g", TEXTS, "g_command")
    add_command(group, "one", Texts(help="the first"), (), lambda args: 1)
    (listed,) = top._choices_actions
    assert (listed.dest, listed.help, top.choices["g"].description) == (
        "g",
        "one line",
        "the paragraph",
    )
    assert vars(parser.parse_args(["g", "one"]))["g_command"] == "one"
    with pytest.raises(SystemExit):
        parser.parse_args(["g"])
    assert "the following arguments are required: COMMAND" in capsys.readouterr().err
