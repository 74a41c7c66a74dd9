"""``uamkit sweep SCENARIO --vary KEY=LOW:HIGH [--vary ...] [--samples N] [--out DIR]``:
a seeded Monte Carlo sweep over scenario fields, its statistics table, and with ``--out``
a sweep folder (``sweep.csv``, ``sweep.json``, ``scenario.toml``)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import uamkit
from uamkit.cli import options
from uamkit.cli.common import (
    EXIT_OK,
    CliError,
    Texts,
    _count,
    _one_line,
    _progress_enabled,
    _writing,
    jsonable,
    prepare_result_dir,
)
from uamkit.cli.scenario_args import scenario_arguments, scenario_from_args
from uamkit.output import staged_folder, write_atomic

TEXTS = Texts(
    help="Monte Carlo sweep over scenario fields, run in parallel",
    description="Sample scenario fields (uniform ranges or value lists, seeded), run every "
    "sample in parallel in Rust and print mean / 95th percentile / max of each metric. "
    "Diverged samples are counted, not fatal.",
    args={
        "scenario": "a shipped scenario name or a .toml path",
        "--vary": "a field to sample: a uniform range LOW:HIGH or a list A,B,C (repeatable), "
        "e.g. --vary payload.mass=0:1.5",
        "--samples": "samples (default 100)",
        "--seed": "random seed (default 0)",
        "--controller": "controller type; default: the scenario's",
        "--set": "fixed override applied before sampling (repeatable)",
        "--workers": "threads (default: all cores)",
        "--out": "write sweep.csv, sweep.json and scenario.toml",
    },
)


#: The arguments of ``uamkit sweep``, in the order ``--help`` lists them.
ARGUMENTS = (
    *scenario_arguments(),
    options.arg("--vary", metavar="KEY=LOW:HIGH", action="append", default=[]),
    options.arg("--samples", metavar="N", type=_count("SAMPLES"), default=100),
    options.SEED,
    options.WORKERS,
    options.arg("--out", metavar="DIR", type=Path),
    options.PROGRESS,
)


def add_parser(sub: Any) -> None:
    options.add_command(sub, "sweep", TEXTS, ARGUMENTS, _cmd_sweep)


def _cmd_sweep(args: argparse.Namespace) -> int:
    from uamkit.sweep import parse_vary, sweep

    scenario = scenario_from_args(args)
    if not args.vary:
        raise CliError("sweep needs at least one --vary KEY=LOW:HIGH (or KEY=A,B,C)")
    try:
        vary = dict(parse_vary(item) for item in args.vary)
    except ValueError as exc:
        raise CliError(str(exc)) from exc
    out = prepare_result_dir(args.out, "sweep") if args.out is not None else None
    try:
        result = sweep(
            scenario,
            vary,
            args.samples,
            seed=args.seed,
            workers=args.workers,
            progress=_progress_enabled(args.progress),
        )
    except uamkit.ScenarioError as exc:
        raise CliError(f"--vary: {_one_line(exc)}") from exc
    stats = result.stats()
    print(
        f"sweep of {scenario.name}, controller {result.controller}: {len(result)} samples "
        f"(seed {args.seed}), {result.failed} failed; varied: {', '.join(vary)}"
    )
    print(f"{'metric':<26}{'mean':>14}{'p95':>14}{'max':>14}")
    for name, st in stats.items():
        print(f"{name:<26}{st['mean']:>14.6g}{st['p95']:>14.6g}{st['max']:>14.6g}")
    if out is not None:
        doc = {
            "scenario": scenario.name,
            "controller": result.controller,
            "samples": len(result),
            "seed": args.seed,
            "vary": {k: list(v) for k, v in vary.items()},
            "failed": result.failed,
            "stats": stats,
            "settings": list(args.set),
        }
        info = {"scenario": scenario.name, "samples": len(result), "failed": result.failed}
        with _writing(out), staged_folder(out, kind="sweep", info=info) as stage:
            result.to_csv(stage / "sweep.csv")
            write_atomic(stage / "sweep.json", json.dumps(jsonable(doc), indent=2) + "\n")
            write_atomic(stage / "scenario.toml", scenario.to_toml())
        print(f"wrote sweep.csv, sweep.json, scenario.toml into {out}")
    return EXIT_OK
