"""The argument declarations as data (:mod:`uamkit.cli.common`: :class:`Arg`,
:func:`add_arguments`, :func:`add_command`) and :func:`forwarded`."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import pytest

from uamkit.cli.common import (
    BACKEND,
    OUT_FOLDER,
    PROGRESS,
    PROGRESS_HELP,
    Arg,
    Texts,
    add_arguments,
    add_command,
    arg,
    forwarded,
)

TEXTS = Texts(
    help="one line",
    description="the paragraph",
    args={"campaign": "the campaign", "--out": "the folder", "--backend": "where"},
)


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
    p = argparse.ArgumentParser(prog="x")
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
