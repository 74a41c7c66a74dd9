"""``uamkit study compare-tuned CAMPAIGN --trials N --out DIR [--resume]``: every
controller of a campaign tuned with the same budget and objective, validated on fresh
samples, then compared on the paired campaign with the tuned gains (docs/study.md)."""

from __future__ import annotations

import argparse

from uamkit.cli import options
from uamkit.cli.common import (
    EXIT_OK,
    CliError,
    Texts,
    check_run_args,
    execution_kwargs,
    resumable_errors,
)

TEXTS = Texts(
    help="tune every controller with the same budget, then compare them on the campaign",
    description="A fair comparison (docs/study.md): every controller of CAMPAIGN tuned "
    "with the same budget (N trials on the same K samples) and the same objective (the "
    "campaign's [tune] table, else the windowed position RMSE plus a chatter penalty), "
    "validated on fresh samples, then the paired campaign run with the tuned gains and a "
    "report (DIR/report.md) that ranks the controllers with paired bootstrap intervals "
    "and checks the paper's claim. --resume continues an interrupted comparison without "
    "redoing a finished part.",
    args={
        "campaign": "a shipped campaign name (sensed-fair, ...) or a .toml path",
        "--trials": "finished trials per controller",
        "--samples": "tuning samples K (default 8)",
        "--validate": "fresh validation samples (default K)",
        "--seed": "tuning samples and sampler seed (validation: seed + 1)",
        "--sampler": "default: tpe",
        "--campaign-samples": "samples of the paired campaign (default: the campaign's)",
        "--out": "comparison folder",
        "--resume": "continue the comparison in DIR",
        **options.PARTS_TEXTS,
    },
)


#: The arguments of ``uamkit study compare-tuned``, in the order ``--help`` lists them.
ARGUMENTS = (
    options.CAMPAIGN,
    options.TRIALS,
    options.arg("--samples", metavar="K", type=int, default=8),
    options.VALIDATE,
    options.SEED,
    options.SAMPLER,
    options.arg("--campaign-samples", metavar="N", type=int, default=None),
    options.OUT_FOLDER,
    *options.PARTS_ARGS,
)


def handle(args: argparse.Namespace) -> int:
    """Runs the command (:mod:`uamkit.cli.study` adds it with its texts and arguments)."""
    from uamkit import tune
    from uamkit.tune.compare import compare_tuned

    check_run_args(args, ("trials", "samples", "validate", "workers"))
    if args.campaign_samples is not None and args.campaign_samples < 1:
        raise CliError(f"--campaign-samples must be an integer >= 1, got {args.campaign_samples}")
    if args.seed < 0:
        raise CliError(f"--seed must be an integer >= 0, got {args.seed}")
    with resumable_errors("the comparison", "parts", args.out, (tune.TuneError,)):
        tuning = options.forwarded(args, "trials", "samples", "validate", "seed", "sampler")
        result = compare_tuned(
            args.campaign,
            args.out,
            **tuning,
            campaign_samples=args.campaign_samples,
            resume=args.resume,
            **execution_kwargs(args),
        )
    ranking = result.doc["ranking"]
    order = ", ".join(
        f"{r['controller']} {r['mean']:.4g}" if r["mean"] is not None else r["controller"]
        for r in ranking["rows"]
    )
    before = f" ({len(result.tuned_before)} tuned before)" if result.tuned_before else ""
    print(
        f"compare-tuned {args.campaign}: {len(result.tuned_now)} controllers tuned now"
        f"{before}; campaign {result.chunks_run} chunks run, {result.chunks_skipped} finished "
        f"before; mean {ranking['metric']}: {order}; verdict on the paper's claim: "
        f"{(result.doc['claim'] or {}).get('verdict', 'not checked')}; report in {result.report}"
    )
    return EXIT_OK
