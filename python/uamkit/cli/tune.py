"""``uamkit tune CONTROLLER --campaign FILE|NAME|--scenario SCENARIO --trials N --out DIR``:
a controller's gains tuned with optuna on fixed campaign samples, validated on fresh
ones (docs/tuning.md)."""

from __future__ import annotations

import argparse
import importlib
from typing import Any

import uamkit
from uamkit.cli import options
from uamkit.cli.common import (
    EXIT_FAILURE,
    EXIT_OK,
    CliError,
    Texts,
    _check_counts,
    _check_scheduler,
    _one_line,
    _progress_enabled,
    _study_error,
)

TEXTS = Texts(
    help="tune a controller's gains (optuna)",
    description="Tune a controller's gains with optuna on a fixed set of campaign samples "
    "(docs/tuning.md): trial 0 runs the defaults; the best gains are validated on fresh "
    "samples.",
    args={
        "controller": "proposed, baseline, se3, pid, or module:Class (a Python class with "
        "`tunable`)",
        "--campaign": "a campaign file or shipped name",
        "--scenario": "one scenario (a single sample)",
        "--trials": "finished trials",
        "--samples": "tuning samples (16)",
        "--validate": "fresh validation samples (K)",
        "--out": "output folder",
        "--resume": "continue the study in DIR",
        "--sampler": "default: tpe",
        "--seed": "sampling and sampler seed",
        "--gains": "gains to tune (default: all)",
        "--range": "a gain's search range (scale log or linear); repeatable",
        "--parallel": "trials per batch",
        "--scheduler": "Dask scheduler address",
        "--workers": "rayon threads",
    },
)


#: Where the tuning samples come from (exactly one of them).
SOURCE = (
    options.arg("--campaign", metavar="FILE|NAME"),
    options.arg("--scenario", metavar="SCENARIO"),
)

#: The options of ``uamkit tune`` after CONTROLLER and :data:`SOURCE`, in ``--help`` order.
ARGUMENTS = (
    options.TRIALS,
    options.arg("--samples", metavar="K", type=int, default=None),
    options.VALIDATE,
    options.OUT_FOLDER,
    options.RESUME,
    options.SAMPLER,
    options.SEED,
    options.arg("--gains", metavar="A,B", default=None),
    options.arg("--range", metavar="NAME=LOW:HIGH[:SCALE]", action="append", default=[]),
    options.arg("--parallel", metavar="N", type=int, default=1),
    options.BACKEND.but(help=None),
    options.SCHEDULER,
    options.arg("--workers", metavar="N", type=int, default=None),
    options.PROGRESS,
)


def add_parser(sub: Any) -> None:
    controller = options.arg("controller", metavar="CONTROLLER")
    p = options.add_command(sub, "tune", TEXTS, (controller,), _cmd_tune)
    options.add_arguments(p.add_mutually_exclusive_group(required=True), TEXTS, SOURCE)
    options.add_arguments(p, TEXTS, ARGUMENTS)


def _tune_controller(text: str) -> str | type:
    """A native controller's name, or ``module:Class`` (a Python class with ``tunable``)."""
    if ":" not in text:
        return text
    module, _, name = text.partition(":")
    try:
        cls = getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError) as exc:
        raise CliError(f"cannot load controller class '{text}': {_one_line(exc)}") from exc
    if not isinstance(cls, type):
        raise CliError(f"'{text}' is not a class")
    return cls


def _cmd_tune(args: argparse.Namespace) -> int:
    from uamkit import tune
    from uamkit.output import OutputFolderError

    _check_scheduler(args)
    _check_counts(args, ("trials", "samples", "validate", "parallel", "workers"))
    try:
        ranges = tune.parse_ranges(args.range)
        gains = None if args.gains is None else [g for g in args.gains.split(",") if g]
        result = tune.tune(
            _tune_controller(args.controller),
            **options.forwarded(args, "out", "campaign", "scenario"),
            **options.forwarded(args, "trials", "samples", "validate", "seed", "sampler"),
            gains=gains,
            ranges=ranges,
            **options.forwarded(args, "parallel", "resume", "backend", "scheduler", "workers"),
            progress=_progress_enabled(args.progress),
        )
    except (tune.TuneError, OutputFolderError, uamkit.ScenarioError) as exc:
        raise CliError(_one_line(exc)) from exc
    except OSError as exc:  # a full disk, a file-size limit: the journal keeps its trials
        where = f" '{exc.filename}'" if exc.filename else ""
        raise CliError(
            f"writing the tuning study{where} failed: {exc.strerror or _one_line(exc)}; the "
            f"finished trials are kept in '{args.out}' (continue with --resume)",
            EXIT_FAILURE,
        ) from exc
    except Exception as exc:
        from uamkit.study import StudyRunError

        if isinstance(exc, StudyRunError):
            raise _study_error(exc) from exc
        raise
    print(
        f"tune {args.controller}: {result.trials} trials ({result.ran} now); objective on the "
        f"tuning samples: best {result.best.value:.6g}, defaults {result.defaults.value:.6g}; "
        f"on the validation samples: best {result.validation_best.value:.6g}, defaults "
        f"{result.validation_defaults.value:.6g}; report in {result.report}"
    )
    return EXIT_OK
