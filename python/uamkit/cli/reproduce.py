"""``uamkit reproduce [--out DIR] [--tuned]``: the paper's experiments into a result
folder (figures, ``results.json``, ``report.md``), one line per checked claim."""

from __future__ import annotations

import argparse
import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import uamkit
from uamkit.cli import options
from uamkit.cli.common import (
    EXIT_FAILURE,
    EXIT_OK,
    CliError,
    Texts,
    _check_counts,
    _one_line,
    _progress_enabled,
    _writing,
    prepare_result_dir,
)

TEXTS = Texts(
    help="run the paper's experiments and write the report",
    description="Run the paper's experiments (Tables 2-4, Figs. 2-5: three scenarios x "
    "proposed and baseline) and write figures, results.json and report.md. The baseline "
    "is our reconstruction (SPEC §5b).",
    args={
        "--out": "output folder (default: out/)",
        "--workers": "parallel simulations (default: all cores)",
        "--tuned": "also tune both controllers with the same budget and re-run the experiments",
        "--tuned-trials": "default: 50",
        "--tuned-samples": "default: 16",
    },
)


#: The arguments of ``uamkit reproduce``, in the order ``--help`` lists them.
ARGUMENTS = (
    options.arg("--out", metavar="DIR", type=Path, default=Path("out")),
    options.WORKERS,
    options.arg("--tuned", action="store_true"),
    options.arg("--tuned-trials", metavar="N", type=int, default=50),
    options.arg("--tuned-samples", metavar="K", type=int, default=16),
    options.PROGRESS,
)


def add_parser(sub: Any) -> None:
    options.add_command(sub, "reproduce", TEXTS, ARGUMENTS, _cmd_reproduce)


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from uamkit.reproduce import reproduce

    _check_counts(args, ("tuned_trials", "tuned_samples"))
    tuned = None
    if args.tuned:
        n, k = args.tuned_trials, args.tuned_samples
        tuned = {"trials": n, "samples": k, "validate": k}
    out = prepare_result_dir(args.out, "reproduce")
    try:
        with _writing(out):
            folder = reproduce(
                out, progress=_progress_enabled(args.progress), workers=args.workers, tuned=tuned
            )
    except (uamkit.DivergenceError, uamkit.ControllerError) as exc:
        raise CliError(f"simulation failed: {_one_line(exc)}", EXIT_FAILURE) from exc
    report = Path(folder) / "report.md"
    doc = json.loads((Path(folder) / "results.json").read_text(encoding="utf-8"))
    print(_claims_text(doc))
    if args.tuned:
        _reproduce_tuned(args, Path(folder))
    print(f"wrote figures, results.json and {report}")
    return EXIT_OK


def _reproduce_tuned(args: argparse.Namespace, folder: Path) -> None:
    """Prints the tuned section's numbers (``uamkit reproduce --tuned``, docs/tuning.md)."""
    doc = json.loads((folder / "tuned.json").read_text(encoding="utf-8"))
    for c, v in doc["controllers"].items():
        print(
            f"tuned {c}: objective {v['tuning']['best']:.4g} (paper gains "
            f"{v['tuning']['defaults']:.4g}); validation {v['validation']['best']:.4g} "
            f"(paper gains {v['validation']['defaults']:.4g})"
        )


def _secs(value: float | None) -> str:
    return "never" if value is None else f"{value:.4g} s"


def _verdict(holds: bool | None) -> str:
    return {True: "holds", False: "does NOT hold", None: "undecided"}[holds]


def _claims_text(doc: Mapping[str, Any]) -> str:
    """One line per checked claim of a ``results.json`` document."""
    lines = []
    for t in doc["tables"]:
        fails = t["claim_ours"]["failing_axes"]
        extra = f" (fails on {', '.join(fails)})" if fails else ""
        lines.append(
            f"Table {t['table']} ({t['scenario']}): {t['claim']}: "
            f"{_verdict(t['claim_ours']['holds'])}{extra}"
        )
    for t in doc.get("robustness", {}).get("tables", []):
        failing = [r["label"] for r in t["variants"] if not r["holds"]]
        extra = f" (fails: {'; '.join(failing)})" if failing else ""
        lines.append(
            f"Table {t['table']} under variations: holds in {t['holds_in']} of {t['of']}{extra}"
        )
    for scen, c in doc["estimate_claims"].items():
        lines.append(
            f"Fig. 5 ({scen}): proposed estimate settles first: "
            f"{_verdict(c['holds'])} (settling: proposed {_secs(c['proposed'])}, "
            f"baseline {_secs(c['baseline'])})"
        )
    claim = (doc.get("fair") or {}).get("claim")
    if claim is not None:
        d, (lo, hi) = claim["difference"], claim["ci"]
        numbers = "" if d is None else f" (proposed − baseline {d:+.4g} [{lo:+.4g}, {hi:+.4g}])"
        lines.append(
            f"Fairly tuned, with sensing ({doc['fair']['campaign']}, {claim['samples']} "
            f"samples): proposed better than baseline in {claim['metric']}: "
            f"{claim['verdict']}{numbers}"
        )
    lines.append('The baseline "[23]" is our reconstruction (SPEC §5b).')
    return "\n".join(lines)
