"""``uamkit study ablation CAMPAIGN --out DIR [--samples N] [--resume]``: a campaign run
once per configuration of its ``[ablation]`` table, and which sensor component drives
the chatter (docs/study.md)."""

from __future__ import annotations

import argparse

from uamkit.cli import options
from uamkit.cli.common import (
    EXIT_OK,
    Texts,
    check_run_args,
    execution_kwargs,
    resumable_errors,
)

TEXTS = Texts(
    help="run a campaign once per sensor configuration and find what drives the chatter",
    description="A sensor ablation (docs/study.md): CAMPAIGN run once per configuration "
    "of its [ablation] table (no sensor component, each alone, all together, all but "
    "one; the shipped sensor-ablation has noise, latency, rate and estimator) on the same "
    "samples, into DIR/NAME/, and a report (DIR/report.md) of the campaign's primary "
    "metric per configuration with bootstrap intervals and the component that drives it. "
    "--resume continues an interrupted ablation without redoing a finished chunk.",
    args={
        "campaign": "a shipped campaign name (sensor-ablation) or a .toml path with an "
        "[ablation] table",
        "--out": "ablation folder",
        "--samples": "samples per configuration (default: the campaign's)",
        "--resume": "continue the ablation in DIR",
        **options.PARTS_TEXTS,
    },
)


#: The arguments of ``uamkit study ablation``, in the order ``--help`` lists them.
ARGUMENTS = (
    options.CAMPAIGN,
    options.OUT_FOLDER,
    options.SAMPLES,
    *options.PARTS_ARGS,
)


def handle(args: argparse.Namespace) -> int:
    """Runs the command (:mod:`uamkit.cli.study` adds it with its texts and arguments)."""
    from uamkit.study import ablation

    check_run_args(args, ("samples", "workers"))
    with resumable_errors("the ablation", "chunks", args.out, name_file=False):
        result = ablation.run_ablation(
            args.campaign,
            args.out,
            samples=args.samples,
            resume=args.resume,
            **execution_kwargs(args),
        )
    d = result.doc["drivers"]
    print(
        f"ablation {args.campaign}: {len(result.doc['table'])} configurations, "
        f"{result.chunks_run} chunks run, {result.chunks_skipped} finished before; "
        f"{result.doc['metric']} of {result.doc['reference']}: largest alone "
        f"{d['drives_alone'] or '—'}, lowest when left out {d['drives_without'] or '—'}; "
        f"report in {result.report}"
    )
    return EXIT_OK
