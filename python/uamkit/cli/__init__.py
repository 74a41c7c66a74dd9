"""The ``uamkit`` command line: run scenarios, reproduce the paper, build FMUs.

``uamkit run SCENARIO [--controller NAME] [--set KEY=VALUE ...] [--out DIR]``,
``uamkit reproduce [--out DIR] [--tuned]``, ``uamkit scenarios``, ``uamkit schema [--markdown]``,
``uamkit fmu build [--fmi 2|3] [--model plant|controller|trivial|reference] [--out DIR]``,
``uamkit fmu system SCENARIO [--controller NAME] [--fmi 2|3] [--out DIR] [--run]``,
``uamkit sweep SCENARIO --vary KEY=LOW:HIGH [--vary ...] [--samples N] [--out DIR]``,
``uamkit animate RUN_DIR|SCENARIO [--out FILE.gif|FILE.mp4] [--fps N] [--speed X] [--rerun DEST]``,
``uamkit study run CAMPAIGN --out DIR [--backend local|dask] [--scheduler ADDR] [--resume]``,
``uamkit study report DIR [--animate-worst]``, ``uamkit study list``,
``uamkit tune CONTROLLER --campaign FILE|NAME|--scenario SCENARIO --trials N --out DIR``.

Errors are one line on stderr, ``uamkit: error: <message>``; the exit status is 0 on
success, 2 for bad usage or input (unknown scenario, bad ``--set``, ``--workers 0``, an
unusable output folder), 1 when the simulation fails (divergence, controller failure,
an FMU build) or writing fails (full disk, permission), 130 after Ctrl-C (SIGINT,
``uamkit: interrupted``) and 143 after SIGTERM (``uamkit: terminated``). Results are
written through :mod:`uamkit.output`: an interrupted or failed command leaves the
previous result folder as it was and no partial files. Progress bars go to stderr, and
only when stderr is a terminal, unless ``--progress`` or ``--no-progress`` says otherwise.

One module per subcommand (:mod:`uamkit.cli.run`, ``reproduce``, ``scenarios``,
``schema``, ``fmu``, ``sweep``, ``study``, ``tune``, ``animate``), each with its
``add_parser(subparsers)``, its ``_cmd_*`` handler, its arguments as data
(``ARGUMENTS``, :class:`uamkit.cli.options.Arg`) and its parser texts as data
(``TEXTS``, :class:`uamkit.cli.common.Texts`); what they share is in
:mod:`uamkit.cli.common` (errors, exit statuses, SIGTERM, output folders, progress and
count checks), :mod:`uamkit.cli.options` (the arguments several commands declare alike)
and :mod:`uamkit.cli.scenario_args` (SCENARIO, ``--controller``, ``--set``). This
module assembles the parser and runs a command.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

from uamkit.cli import animate, fmu, reproduce, run, scenarios, schema, study, sweep, tune
from uamkit.cli.common import (
    EXIT_INTERRUPTED,
    EXIT_TERMINATED,
    EXIT_USAGE,
    CliError,
    Terminated,
    _one_line,
    _Parser,
    _sigterm_as_interrupt,
    _version,
    prepare_out_dir,
)
from uamkit.cli.run import format_summary

__all__ = ["CliError", "Terminated", "build_parser", "format_summary", "main", "prepare_out_dir"]

#: The description of ``uamkit --help``.
DESCRIPTION = (
    "Simulation and control of an unmanned aerial manipulator (quadrotor + 3-joint arm + payload)."
)

#: The subcommands, in the order ``uamkit --help`` lists them.
SUBCOMMANDS = (run, reproduce, scenarios, schema, fmu, sweep, study, tune, animate)


def build_parser() -> argparse.ArgumentParser:
    """The ``uamkit`` argument parser with all subcommands."""
    parser = _Parser(prog="uamkit", description=DESCRIPTION)
    parser.add_argument("--version", action="version", version=f"uamkit {_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for command in SUBCOMMANDS:
        command.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Runs the CLI with ``argv`` (default ``sys.argv[1:]``); returns the exit status:
    0, 1 (the run or the writing failed), 2 (bad input), 130 (Ctrl-C), 143 (SIGTERM)."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version and usage errors
        return exc.code if isinstance(exc.code, int) else EXIT_USAGE
    handler: Callable[[argparse.Namespace], int] = args.handler
    try:
        with _sigterm_as_interrupt():
            return handler(args)
    except CliError as exc:
        print(f"uamkit: error: {_one_line(exc)}", file=sys.stderr)
        return exc.status
    except Terminated:
        print("uamkit: terminated", file=sys.stderr)
        return EXIT_TERMINATED
    except KeyboardInterrupt:
        print("uamkit: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
