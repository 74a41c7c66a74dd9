"""``uamkit study run CAMPAIGN --out DIR [--backend local|dask] [--resume]``,
``uamkit study report DIR [--animate-worst]``, ``uamkit study list``, ``uamkit study
compare-tuned`` (:mod:`uamkit.cli.compare`) and ``uamkit study ablation``
(:mod:`uamkit.cli.ablation`): campaigns
(docs/study.md) run into a resumable folder, their report, the shipped campaigns."""

from __future__ import annotations

import argparse
import errno
import json
from pathlib import Path
from typing import Any

import uamkit
from uamkit.cli import ablation, compare, options
from uamkit.cli.common import (
    EXIT_FAILURE,
    EXIT_OK,
    EXIT_USAGE,
    CliError,
    Texts,
    _study_error,
    check_run_args,
    execution_kwargs,
)
from uamkit.output import OutputFolderError

TEXTS = Texts(
    help="campaigns: controllers compared on the same sampled scenarios",
    description="Campaigns (docs/study.md): several controllers on the same sampled "
    "scenarios, run in chunks into a resumable Parquet dataset, locally or on Dask, and a "
    "report with confidence intervals.",
)

RUN_TEXTS = Texts(
    help="run a campaign into a folder",
    description="Run a campaign (a shipped name, see 'uamkit study list', or a TOML file) "
    "into DIR: every finished chunk is appended to DIR/data/ and recorded in "
    "DIR/manifest.json; --resume continues a killed campaign without redoing or "
    "duplicating a finished chunk. Runs that diverge are rows with their error.",
    args={
        "campaign": "a shipped campaign name or a .toml path",
        "--out": "campaign folder",
        **options.BACKEND_TEXTS,
        "--workers": "local: threads per chunk (default all cores); dask LocalCluster: "
        "worker processes (default 2)",
        "--threads": "dask: rayon threads per chunk on a worker (default 1: one chunk per "
        "worker thread)",
        "--chunk-size": "samples per chunk (default: the campaign's)",
        "--samples": "number of samples (default: the campaign's)",
        "--resume": "continue the campaign already in DIR",
    },
)

REPORT_TEXTS = Texts(
    help="write the report of a campaign folder",
    description="Write DIR/report/ (report.md, report.json, box and ECDF figures) from the "
    "finished chunks of a campaign folder: success rates with Wilson intervals, paired "
    "differences with bootstrap intervals, the worst samples with the command that re-runs "
    "each, a sensitivity table.",
    args={
        "folder": "a campaign folder ('uamkit study run --out')",
        "--animate-worst": "also re-simulate the worst sample and render it as report/worst.gif",
    },
)

LIST_TEXTS = Texts(
    help="list the shipped campaigns",
    description="List the shipped campaigns with their descriptions.",
)


#: The arguments of ``uamkit study run``, in the order ``--help`` lists them.
RUN_ARGUMENTS = (
    options.CAMPAIGN,
    options.OUT_FOLDER,
    *options.BACKEND_ARGS,
    options.arg("--threads", metavar="N", type=int),
    options.arg("--chunk-size", metavar="N", type=int),
    options.SAMPLES,
    options.RESUME,
    options.PROGRESS,
)

#: The arguments of ``uamkit study report``.
REPORT_ARGUMENTS = (
    options.arg("folder", metavar="DIR"),
    options.arg("--animate-worst", action="store_true"),
)


def add_parser(sub: Any) -> None:
    ssub = options.add_group(sub, "study", TEXTS, "study_command")
    options.add_command(ssub, "run", RUN_TEXTS, RUN_ARGUMENTS, _cmd_study_run)
    options.add_command(ssub, "report", REPORT_TEXTS, REPORT_ARGUMENTS, _cmd_study_report)
    options.add_command(ssub, "list", LIST_TEXTS, (), _cmd_study_list)
    options.add_command(ssub, "compare-tuned", compare.TEXTS, compare.ARGUMENTS, compare.handle)
    options.add_command(ssub, "ablation", ablation.TEXTS, ablation.ARGUMENTS, ablation.handle)


def _cmd_study_run(args: argparse.Namespace) -> int:
    from uamkit import study

    check_run_args(args, ("workers", "threads", "chunk_size", "samples"))
    try:
        summary = study.run(
            args.campaign,
            args.out,
            **options.forwarded(args, "threads", "chunk_size", "samples", "resume"),
            **execution_kwargs(args),
        )
    except (study.CampaignError, study.StudyRunError, OutputFolderError, OSError) as exc:
        raise _study_error(exc) from exc
    except uamkit.ScenarioError as exc:
        raise _study_error(exc) from exc
    skipped = f", {summary.chunks_skipped} finished before" if summary.chunks_skipped else ""
    print(
        f"campaign {args.campaign}: {summary.chunks_run} chunks run{skipped}; {summary.rows} "
        f"rows, {summary.failed} runs failed in this call; status {summary.status}; "
        f"dataset in {args.out}"
    )
    return EXIT_OK


def _cmd_study_report(args: argparse.Namespace) -> int:
    from uamkit import study

    if not Path(args.folder).is_dir():
        raise CliError(f"campaign folder '{args.folder}' not found")
    try:
        path = study.write_report(args.folder, animate_worst=args.animate_worst)
    except (study.CampaignError, OutputFolderError) as exc:
        raise _study_error(exc) from exc
    except OSError as exc:  # the campaign is only read: its chunks are never at stake
        raise CliError(
            f"writing the report into '{args.folder}' failed: {exc.strerror or exc}; the "
            "campaign and any previous report are intact",
            EXIT_USAGE if exc.errno in (errno.EACCES, errno.EPERM, errno.EROFS) else EXIT_FAILURE,
        ) from exc
    doc = json.loads(path.with_name("report.json").read_text(encoding="utf-8"))
    for label, c in doc["controllers"].items():
        lo, hi = c["success_ci"]
        rate = "—" if c["success_rate"] is None else f"{c['success_rate']:.3f}"
        ci = "—" if lo is None else f"[{lo:.3f}, {hi:.3f}]"
        print(f"{label}: success {c['successes']}/{c['runs']} = {rate}, 95 % CI {ci}")
    print(f"wrote {path} and its figures")
    return EXIT_OK


def _cmd_study_list(args: argparse.Namespace) -> int:
    from uamkit import study

    for name in study.builtin_campaigns():
        print(f"{name}  {study.load(name).description}".rstrip())
    return EXIT_OK
