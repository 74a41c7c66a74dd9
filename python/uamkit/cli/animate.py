"""``uamkit animate RUN_DIR|SCENARIO [--out FILE.gif|FILE.mp4] [--fps N] [--speed X]
[--rerun DEST]``: one run (a run folder's log, or a scenario run now) as a 3-D animation
and/or logged to rerun."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import uamkit
from uamkit.cli import options
from uamkit.cli.common import (
    EXIT_FAILURE,
    EXIT_OK,
    CliError,
    Texts,
    _one_line,
    _progress_enabled,
    prepare_out_dir,
)
from uamkit.cli.scenario_args import (
    _known_scenarios,
    _looks_like_path,
    _simulate,
    scenario_arguments,
    scenario_from_args,
)

TEXTS = Texts(
    help="render a run as a 3-D animation (gif/mp4) or log it to rerun",
    description="Render the body, rotors, arm, payload, reference path, flown trail, "
    "disturbance arrows and error panels of one run as a GIF or MP4, drawn from the logged "
    "data only (a run folder from 'uamkit run --out DIR', or a scenario run now); and/or "
    "log it to a rerun .rrd file or a running rerun viewer.",
    args={
        "target": "a run folder (log.csv + scenario.toml) or a scenario name / .toml path",
        "--controller": "controller type (SCENARIO only)",
        "--set": "override a scenario field (SCENARIO only, repeatable)",
        "--out": "output animation, .gif or .mp4",
        "--fps": "frames per second (default 10)",
        "--speed": "simulated seconds per video second (default 1 = real time)",
        "--size": "frame size in pixels (default 800x450)",
        "--camera": "show the whole flight (default) or follow the body (a cube of "
        "half-width --span around it, in body-centred coordinates)",
        "--span": "half-width of the followed view, m (default 0.75)",
        "--rerun": "also log the run with rerun-sdk: to a .rrd file, to a running viewer "
        "('viewer' = the default local address) or to a rerun+http:// URL",
    },
)


#: The arguments of ``uamkit animate``, in the order ``--help`` lists them.
ARGUMENTS = (
    *scenario_arguments(target="target", metavar="RUN_DIR|SCENARIO"),
    options.arg("--out", metavar="FILE", type=Path),
    options.arg("--fps", metavar="N", type=int, default=10),
    options.arg("--speed", metavar="X", type=float, default=1.0),
    options.arg("--size", metavar="WxH", default="800x450"),
    options.arg("--camera", choices=("follow", "fixed"), default="fixed"),
    options.arg("--span", metavar="M", type=float, default=0.75),
    options.arg("--rerun", metavar="FILE.rrd|viewer|URL"),
    options.PROGRESS,
)


def add_parser(sub: Any) -> None:
    options.add_command(sub, "animate", TEXTS, ARGUMENTS, _cmd_animate)


def _parse_size(text: str) -> tuple[int, int]:
    """``WIDTHxHEIGHT`` → ``(width, height)`` in pixels (exit 2 if malformed)."""
    from uamkit.animate import SIZE_RANGE

    w, sep, h = text.lower().partition("x")
    if not (sep and w.strip().isdigit() and h.strip().isdigit()):
        lo, hi = SIZE_RANGE
        raise CliError(
            f"--size must be WIDTHxHEIGHT with each in [{lo}, {hi}] pixels, got '{text}'"
        )
    return int(w), int(h)


def _animate_target(args: argparse.Namespace) -> uamkit.Result:
    """The run to animate: a run folder's log (nothing simulated) or a scenario, run now."""
    from uamkit.animate import AnimationError, load_run

    target = args.target
    if Path(target).is_dir():
        if args.controller or args.set:
            raise CliError(
                f"--controller and --set apply to a SCENARIO, not to the run folder '{target}'"
            )
        try:
            return load_run(target)
        except AnimationError as exc:
            raise CliError(_one_line(exc)) from exc
    if not target.endswith(".toml") and target not in _known_scenarios():
        if _looks_like_path(target):
            raise CliError(f"run folder '{target}' not found")
    args.scenario = target
    return _simulate(scenario_from_args(args))


def _cmd_animate(args: argparse.Namespace) -> int:
    from uamkit.animate import AnimationError, Options, check_output, render

    opts = Options(
        fps=args.fps,
        speed=args.speed,
        size=_parse_size(args.size),
        camera=args.camera,
        span=args.span,
    )
    try:
        opts.check(prefix="--")
        if args.out is None and args.rerun is None:
            raise CliError("animate needs --out FILE.gif|FILE.mp4 and/or --rerun FILE.rrd|viewer")
        if args.out is not None:
            check_output(
                args.out,
                opts.size,
                fps=opts.fps,
                field="--out",
                size_field="--size",
                fps_field="--fps",
            )
            prepare_out_dir(args.out.parent if str(args.out.parent) else Path("."))
        if args.rerun is not None:
            from uamkit.viewer import check_destination

            check_destination(args.rerun, field="--rerun")
    except AnimationError as exc:
        raise CliError(_one_line(exc)) from exc
    result = _animate_target(args)
    progress = _progress_enabled(args.progress)
    if args.out is not None:
        try:
            path = render(result, args.out, opts, progress=progress)
        except AnimationError as exc:
            raise CliError(_one_line(exc)) from exc
        except (OSError, RuntimeError) as exc:
            raise CliError(f"rendering {args.out} failed: {_one_line(exc)}", EXIT_FAILURE) from exc
        print(f"wrote {path} ({args.size}, {args.fps} fps, speed x{args.speed:g})")
    if args.rerun is not None:
        from uamkit.viewer import log_run

        try:
            where = log_run(result, args.rerun)
        except (OSError, RuntimeError, ConnectionError) as exc:
            raise CliError(f"--rerun {args.rerun}: {_one_line(exc)}", EXIT_FAILURE) from exc
        print(f"logged the run to {where}")
    return EXIT_OK
