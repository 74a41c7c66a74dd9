"""``uamkit fmu build [--fmi 2|3] [--model ...] [--out DIR]`` (one FMI Co-Simulation FMU)
and ``uamkit fmu system SCENARIO [--controller NAME] [--fmi 2|3] [--out DIR] [--run]``
(a scenario as an SSP system of FMUs, optionally co-simulated against the native run)."""

from __future__ import annotations

import argparse
import importlib
from pathlib import Path
from typing import Any

import uamkit
from uamkit.cli import options
from uamkit.cli.common import EXIT_FAILURE, EXIT_OK, CliError, Texts, _one_line, prepare_out_dir

TEXTS = Texts(help="FMU tools", description="FMU tools (SPEC §7).")

BUILD_TEXTS = Texts(
    help="build an FMI Co-Simulation FMU",
    description="Build the plant, the controllers, the reference trajectories or the "
    "trivial first-order model (the benchmark's per-step reference) as an FMI 2.0 or 3.0 "
    "Co-Simulation FMU.",
    args={
        "--fmi": "FMI version (default: 2)",
        "--model": "which model (default: plant)",
        "--out": "output folder (default: the current folder)",
    },
)

SYSTEM_TEXTS = Texts(
    help="write a scenario as an SSP system of FMUs",
    description="Write SCENARIO as an SSP 1.0 system, OUT/SCENARIO.ssp: the reference, "
    "controller and plant FMUs wired together, the scenario's parameters as one SSV "
    "parameter set per component, its stop time and step sizes. With --run, co-simulate "
    "it (uamkit.ssp.simulate_system: fmpy FMUs, Gauss-Seidel master) and print its RMSE "
    "next to the native run's.",
    args={
        "scenario": "built-in scenario name or TOML path",
        "--controller": "controller (default: the scenario's)",
        "--fmi": "FMI version (default: 2)",
        "--out": "output folder (default: the current folder)",
        "--enumerations": "write enumeration parameters as ssv:Integer item values, item "
        "name in a comment (default), or as ssv:Enumeration item names",
        "--run": "co-simulate the system and compare with native",
    },
)


#: ``--fmi 2|3`` and ``--out DIR`` (default: the current folder) of both subcommands.
FMI = options.arg("--fmi", type=int, choices=(2, 3), default=2)
OUT = options.arg("--out", metavar="DIR", type=Path, default=Path("."))

#: The arguments of ``uamkit fmu build``, in the order ``--help`` lists them.
BUILD_ARGUMENTS = (
    FMI,
    options.arg(
        "--model", choices=("plant", "controller", "trivial", "reference"), default="plant"
    ),
    OUT,
)

#: The arguments of ``uamkit fmu system``, in the order ``--help`` lists them.
SYSTEM_ARGUMENTS = (
    options.arg("scenario", metavar="SCENARIO"),
    options.arg("--controller", choices=("proposed", "baseline", "se3", "pid"), default=None),
    FMI,
    OUT,
    options.arg("--enumerations", choices=("integer", "enumeration"), default="integer"),
    options.arg("--run", action="store_true"),
)


def add_parser(sub: Any) -> None:
    fsub = options.add_group(sub, "fmu", TEXTS, "fmu_command")
    options.add_command(fsub, "build", BUILD_TEXTS, BUILD_ARGUMENTS, _cmd_fmu_build)
    options.add_command(fsub, "system", SYSTEM_TEXTS, SYSTEM_ARGUMENTS, _cmd_fmu_system)


def _optional_module(name: str, what: str) -> Any:
    """The module ``name``, imported only when a command asks for it (exit 1 if missing)."""
    try:
        return importlib.import_module(name)
    except ImportError as exc:
        raise CliError(f"{what} support is not available: {_one_line(exc)}", EXIT_FAILURE) from exc


def _cmd_fmu_build(args: argparse.Namespace) -> int:
    fmu = _optional_module("uamkit.fmu", "FMU")
    out = prepare_out_dir(args.out)
    try:
        built = fmu.build_fmu(args.fmi, args.model, out)
    except (uamkit.UamkitError, OSError, RuntimeError, ValueError) as exc:
        raise CliError(f"FMU build failed: {_one_line(exc)}", EXIT_FAILURE) from exc
    print(f"wrote {built}" if built is not None else f"wrote the FMU into {out}")
    return EXIT_OK


def _relative(x: float, y: float) -> float:
    """``|x − y| / |y|`` (0 when equal; relative to ``|x|`` when ``y`` is 0: no 0/0)."""
    if x == y:
        return 0.0
    return float(abs(x - y) / (abs(y) or abs(x)))


def _cmd_fmu_system(args: argparse.Namespace) -> int:
    ssp = _optional_module("uamkit.ssp", "SSP")
    out = prepare_out_dir(args.out)
    try:
        path = ssp.write_system(
            args.scenario,
            out,
            controller=args.controller,
            fmi_version=args.fmi,
            enumerations=args.enumerations,
        )
    except uamkit.ScenarioError as exc:  # an unknown or malformed scenario: bad input
        raise CliError(_one_line(exc)) from exc
    except (uamkit.UamkitError, OSError, RuntimeError, ValueError) as exc:
        raise CliError(f"SSP system failed: {_one_line(exc)}", EXIT_FAILURE) from exc
    print(f"wrote {path}")
    if args.run:
        try:
            cosim = ssp.simulate_system(path).rmse()
        except Exception as exc:  # fmpy reports FMU errors as plain Exception
            raise CliError(f"co-simulation failed: {_one_line(exc)}", EXIT_FAILURE) from exc
        native = uamkit.simulate(args.scenario, args.controller).rmse()
        worst = 0.0
        for key, unit in (("position", "m"), ("attitude", "rad")):
            a, b = cosim[key], native[key]
            worst = max(worst, max(_relative(x, y) for x, y in zip(a, b, strict=True)))
            print(f"{key} RMSE, co-simulation: {' '.join(f'{x:.6e}' for x in a)} {unit}")
            print(f"{key} RMSE, native:        {' '.join(f'{y:.6e}' for y in b)} {unit}")
        print(f"largest relative difference: {worst:.3e}")
    return EXIT_OK
