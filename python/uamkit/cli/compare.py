"""``uamkit study compare-tuned CAMPAIGN --trials N --out DIR [--resume]``: every
controller of a campaign tuned with the same budget and objective, validated on fresh
samples, then compared on the paired campaign with the tuned gains (docs/study.md)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from uamkit.cli.common import (
    BACKEND_TEXTS,
    EXIT_OK,
    CliError,
    Texts,
    _check_counts,
    _progress_option,
    add_backend_options,
    check_backend_args,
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
        **BACKEND_TEXTS,
        "--workers": "local: rayon threads; dask LocalCluster: worker processes",
    },
)


def add_parser(ssub: Any) -> None:
    """Adds ``compare-tuned`` to the subcommands of ``uamkit study``."""
    p = ssub.add_parser("compare-tuned", help=TEXTS.help, description=TEXTS.description)
    p.add_argument("campaign", metavar="CAMPAIGN", help=TEXTS["campaign"])
    p.add_argument("--trials", metavar="N", type=int, required=True, help=TEXTS["--trials"])
    p.add_argument("--samples", metavar="K", type=int, default=8, help=TEXTS["--samples"])
    p.add_argument("--validate", metavar="K2", type=int, default=None, help=TEXTS["--validate"])
    p.add_argument("--seed", metavar="S", type=int, default=0, help=TEXTS["--seed"])
    p.add_argument("--sampler", choices=("tpe", "cmaes"), default="tpe", help=TEXTS["--sampler"])
    p.add_argument(
        "--campaign-samples", metavar="N", type=int, default=None, help=TEXTS["--campaign-samples"]
    )
    p.add_argument("--out", metavar="DIR", type=Path, required=True, help=TEXTS["--out"])
    p.add_argument("--resume", action="store_true", help=TEXTS["--resume"])
    add_backend_options(p, TEXTS)
    _progress_option(p)
    p.set_defaults(handler=_cmd_compare_tuned)


def _cmd_compare_tuned(args: argparse.Namespace) -> int:
    from uamkit import tune
    from uamkit.tune.compare import compare_tuned

    check_backend_args(args)
    _check_counts(args, ("trials", "samples", "validate", "workers"))
    if args.campaign_samples is not None and args.campaign_samples < 1:
        raise CliError(f"--campaign-samples must be an integer >= 1, got {args.campaign_samples}")
    if args.seed < 0:
        raise CliError(f"--seed must be an integer >= 0, got {args.seed}")
    with resumable_errors("the comparison", "parts", args.out, (tune.TuneError,)):
        result = compare_tuned(
            args.campaign,
            args.out,
            trials=args.trials,
            samples=args.samples,
            validate=args.validate,
            seed=args.seed,
            sampler=args.sampler,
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
