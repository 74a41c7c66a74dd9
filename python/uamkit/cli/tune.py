"""``uamkit tune CONTROLLER --campaign FILE|NAME|--scenario SCENARIO --trials N --out DIR``:
a controller's gains tuned with optuna on fixed campaign samples, validated on fresh
ones (docs/tuning.md)."""

from __future__ import annotations

import argparse
import importlib
from pathlib import Path
from typing import Any

import uamkit
from uamkit.cli.common import (
    EXIT_FAILURE,
    EXIT_OK,
    CliError,
    Texts,
    _check_counts,
    _check_scheduler,
    _one_line,
    _progress_enabled,
    _progress_option,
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


def add_parser(sub: Any) -> None:
    p = sub.add_parser("tune", help=TEXTS.help, description=TEXTS.description)
    p.add_argument("controller", metavar="CONTROLLER", help=TEXTS["controller"])
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--campaign", metavar="FILE|NAME", help=TEXTS["--campaign"])
    src.add_argument("--scenario", metavar="SCENARIO", help=TEXTS["--scenario"])
    p.add_argument("--trials", metavar="N", type=int, required=True, help=TEXTS["--trials"])
    p.add_argument("--samples", metavar="K", type=int, default=None, help=TEXTS["--samples"])
    p.add_argument("--validate", metavar="K2", type=int, default=None, help=TEXTS["--validate"])
    p.add_argument("--out", metavar="DIR", type=Path, required=True, help=TEXTS["--out"])
    p.add_argument("--resume", action="store_true", help=TEXTS["--resume"])
    p.add_argument("--sampler", choices=("tpe", "cmaes"), default="tpe", help=TEXTS["--sampler"])
    p.add_argument("--seed", metavar="S", type=int, default=0, help=TEXTS["--seed"])
    p.add_argument("--gains", metavar="A,B", default=None, help=TEXTS["--gains"])
    p.add_argument(
        "--range",
        metavar="NAME=LOW:HIGH[:SCALE]",
        action="append",
        default=[],
        help=TEXTS["--range"],
    )
    p.add_argument("--parallel", metavar="N", type=int, default=1, help=TEXTS["--parallel"])
    p.add_argument("--backend", choices=("local", "dask"), default="local")
    p.add_argument("--scheduler", metavar="ADDR", default=None, help=TEXTS["--scheduler"])
    p.add_argument("--workers", metavar="N", type=int, default=None, help=TEXTS["--workers"])
    _progress_option(p)
    p.set_defaults(handler=_cmd_tune)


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
            out=args.out,
            campaign=args.campaign,
            scenario=args.scenario,
            trials=args.trials,
            samples=args.samples,
            validate=args.validate,
            seed=args.seed,
            sampler=args.sampler,
            gains=gains,
            ranges=ranges,
            parallel=args.parallel,
            resume=args.resume,
            backend=args.backend,
            scheduler=args.scheduler,
            workers=args.workers,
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
