"""The arguments of the ``uamkit`` subcommands as data: :class:`Arg` (one
``add_argument`` call, its help left to the command's :class:`~uamkit.cli.common.Texts`),
:func:`add_command` (a subcommand from its texts, its arguments and its handler),
:func:`add_group` (a command of subcommands: ``fmu``, ``study``) and the
arguments several commands declare alike (``CAMPAIGN``, ``--out DIR``, ``--resume``,
``--trials``, the execution options of a campaign, ``--progress``, ...), so that each is
declared once; and :func:`forwarded`, parsed options passed on by name."""

from __future__ import annotations

import argparse
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from uamkit.cli.common import PROGRESS_HELP, Texts, _count


@dataclass(frozen=True)
class Arg:
    """One argument of a parser as data: its ``name`` as given to ``add_argument``
    (``"--out"``, ``"campaign"``) and the keyword arguments of that call (``metavar``,
    ``type``, ``default``, …). Its help is the command's :class:`Texts` entry for
    ``name``, unless ``options`` has its own ``help`` (``--progress``: one text for
    every command; ``None``: no help shown)."""

    name: str
    options: Mapping[str, Any] = field(default_factory=dict)

    def but(self, **options: Any) -> Arg:
        """The same argument with ``options`` changed (``BACKEND.but(help=None)``)."""
        return Arg(self.name, {**self.options, **options})


def arg(name: str, **options: Any) -> Arg:
    """``Arg(name, options)``, spelt as the ``add_argument`` call it stands for."""
    return Arg(name, options)


def add_arguments(p: argparse._ActionsContainer, texts: Texts, arguments: Sequence[Arg]) -> None:
    """Adds ``arguments`` to ``p`` (a parser or a group of one) in their order, which is
    the order ``--help`` lists them in, each with its help from ``texts`` unless it has
    its own."""
    for a in arguments:
        own = "help" in a.options
        p.add_argument(a.name, **{"help": None if own else texts[a.name], **a.options})


def add_command(
    sub: Any,
    name: str,
    texts: Texts,
    arguments: Sequence[Arg],
    handler: Callable[[argparse.Namespace], int],
) -> argparse.ArgumentParser:
    """Adds the subcommand ``name`` to the subparsers ``sub``: listed with
    ``texts.help``, its ``--help`` paragraph ``texts.description``, its ``arguments``
    (:func:`add_arguments`), run by ``handler(args)``. Returns its parser."""
    p: argparse.ArgumentParser = sub.add_parser(
        name, help=texts.help, description=texts.description
    )
    add_arguments(p, texts, arguments)
    p.set_defaults(handler=handler)
    return p


def add_group(sub: Any, name: str, texts: Texts, dest: str) -> Any:
    """Adds the command group ``name`` (``uamkit fmu``, ``uamkit study``) to the
    subparsers ``sub``, listed and described as :func:`add_command` does; returns the
    subparsers of its subcommands, one of which is required (its name in ``args.<dest>``)."""
    p = sub.add_parser(name, help=texts.help, description=texts.description)
    return p.add_subparsers(dest=dest, metavar="COMMAND", required=True)


#: ``--progress/--no-progress`` (:func:`uamkit.cli.common._progress_enabled` reads it).
PROGRESS = arg(
    "--progress", action=argparse.BooleanOptionalAction, default=None, help=PROGRESS_HELP
)


# The arguments several commands declare alike; each command gives their help.

#: ``CAMPAIGN``: a shipped campaign name or a .toml path.
CAMPAIGN = arg("campaign", metavar="CAMPAIGN")
#: ``--out DIR``: the (resumable) folder a campaign-running command writes.
OUT_FOLDER = arg("--out", metavar="DIR", type=Path, required=True)
#: ``--resume``: continue the work already in that folder.
RESUME = arg("--resume", action="store_true")
#: ``--samples N``: how many samples of the campaign (default: the campaign's).
SAMPLES = arg("--samples", metavar="N", type=int, default=None)
#: ``--trials N``: finished tuning trials.
TRIALS = arg("--trials", metavar="N", type=int, required=True)
#: ``--validate K2``: fresh validation samples of a tuning.
VALIDATE = arg("--validate", metavar="K2", type=int, default=None)
#: ``--seed S``: the seed of the sampling (and of a tuning's sampler).
SEED = arg("--seed", metavar="S", type=int, default=0)
#: ``--sampler {tpe,cmaes}``: optuna's sampler of a tuning.
SAMPLER = arg("--sampler", choices=("tpe", "cmaes"), default="tpe")
#: ``--workers N`` of a command that runs in this process (checked when parsed).
WORKERS = arg("--workers", metavar="N", type=_count("WORKERS"), default=None)
#: ``--backend {local,dask}`` and ``--scheduler ADDR``: where a campaign's runs go.
BACKEND = arg("--backend", choices=("local", "dask"), default="local")
SCHEDULER = arg("--scheduler", metavar="ADDR", default=None)

#: The execution options of a command that runs a campaign (``study run``, ``study
#: compare-tuned``, ``study ablation``): ``--backend``, ``--scheduler``,
#: ``--connect-timeout S`` and ``--workers N`` (help: :data:`BACKEND_TEXTS` and the
#: command's own ``--workers``).
BACKEND_ARGS = (
    BACKEND,
    SCHEDULER,
    arg("--connect-timeout", metavar="S", type=float, default=10.0),
    arg("--workers", metavar="N", type=int),
)

#: Help of the execution options every campaign-running command shares (``study run``,
#: ``study compare-tuned``, ``study ablation``; ``--workers`` is each command's own, or
#: that of :data:`PARTS_TEXTS`).
BACKEND_TEXTS: dict[str, str] = {
    "--backend": "local: this process, rayon threads (default); dask: a dask.distributed cluster",
    "--scheduler": "Dask scheduler address (tcp://host:8786); default: start a LocalCluster",
    "--connect-timeout": "how long to wait for the Dask scheduler, s (default 10)",
}

#: The closing options of a command that runs several parts (campaigns, tunings) into
#: one resumable folder on one cluster (``study compare-tuned``, ``study ablation``):
#: ``--resume``, the execution options (help: :data:`PARTS_TEXTS`) and ``--progress``.
PARTS_ARGS = (RESUME, *BACKEND_ARGS, PROGRESS)

#: Help of the execution options of such a command: a part runs with ``--workers``
#: rayon threads here, or on the one ``LocalCluster`` of that many worker processes.
PARTS_TEXTS: dict[str, str] = {
    **BACKEND_TEXTS,
    "--workers": "local: rayon threads; dask LocalCluster: worker processes",
}


def forwarded(args: argparse.Namespace, *names: str) -> dict[str, Any]:
    """The parsed options ``names`` (by their ``dest``: ``"campaign_samples"``) as the
    keyword arguments of the same names of the function a command calls."""
    return {name: getattr(args, name) for name in names}
