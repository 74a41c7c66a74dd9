"""A fair comparison: every controller of a campaign tuned with the same budget and the
same objective, validated on fresh samples, then compared on the paired campaign with
the tuned gains (``uamkit study compare-tuned``, ``docs/study.md``).

The folder ``OUT`` of a comparison::

    OUT/manifest.json    kind "compare-tuned": what was asked (the campaign's identity,
                         the objective, the budget, the seeds) and what is finished (each
                         controller's tuned gains and scores, the campaign's status);
                         rewritten atomically after every finished part
    OUT/tune-LABEL/      each controller's tuning folder (``uamkit tune``: its verified
                         journal, resumed trial by trial)
    OUT/campaign/        the paired campaign with the tuned gains (``uamkit study run``:
                         resumed chunk by chunk) and its report (``campaign/report/``)
    OUT/gains/LABEL.toml the tuned gains, with the command that produced them
    OUT/report.md        the comparison: the tuning table, the ranking by the campaign's
    OUT/report.json      primary metric with paired bootstrap intervals, the paper's claim

The parts run in that order; an interrupted comparison continues with ``resume``: a
controller whose tuning finished is never tuned again (its gains are read from the
manifest), a finished campaign chunk is never run again. The whole call holds the
folder's writer lock (:func:`uamkit.output.writer_lock`).

The objective is the campaign's ``[tune]`` table (``docs/tuning.md``), else
:data:`DEFAULT_OBJECTIVE`: the mean over the samples of the largest axis of the position
RMSE over the campaign's metric window (``[metrics] from`` in its ``set``), m, plus
``1e-5`` per N·m/s of torque chatter (``torque_variation``, SPEC §6b).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import shlex
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from uamkit import limits
from uamkit._toml import tomllib
from uamkit.output import (
    MANIFEST,
    OutputFolderError,
    open_resumable,
    write_atomic,
)
from uamkit.runs.backends import check_backend
from uamkit.runs.metrics import metric_unit, metric_values
from uamkit.study.parts import Parts
from uamkit.study.ranking import rank
from uamkit.study.spec import Campaign, CampaignError, ControllerSpec, load
from uamkit.study.stats import bootstrap_mean

__all__ = [
    "DEFAULT_OBJECTIVE",
    "KIND",
    "CompareResult",
    "claim",
    "claim_sentence",
    "compare_tuned",
    "render_report",
]

#: The kind of a comparison folder (its ``manifest.json``).
KIND = "compare-tuned"
#: The objective when the campaign has no ``[tune]`` table: windowed position error plus
#: a chatter penalty (m + 1e-5 · N·m/s; 1000 N·m/s of chatter weighs as 1 cm).
DEFAULT_OBJECTIVE: Mapping[str, Any] = {
    "metric": "position_rmse",
    "statistic": "mean",
    "chatter": 1e-5,
}
#: The claim of the paper checked by the report: the proposed controller tracks better.
CLAIM_BETTER, CLAIM_THAN = "proposed", "baseline"
_OURS = {MANIFEST, "campaign", "gains", "report.md", "report.json"}


@dataclass(frozen=True)
class CompareResult:
    """What :func:`compare_tuned` did: the folder, the controllers tuned now
    (``tuned_now``) and before (``tuned_before``, reused), the campaign's summary and
    the report's path and document."""

    folder: Path
    tuned_now: tuple[str, ...]
    tuned_before: tuple[str, ...]
    chunks_run: int
    chunks_skipped: int
    report: Path
    doc: dict[str, Any]


def _bad(field: str, value: Any, expected: str) -> CampaignError:
    shown = json.dumps(value) if isinstance(value, str | dict) else str(value)
    return CampaignError(
        f"invalid value for `{field}`: {shown} (expected {expected})",
        field=field,
        value=shown,
        expected=expected,
    )


def _check_controllers(spec: Campaign) -> None:
    """Every controller is tuned from its defaults, each type once."""
    seen: set[str] = set()
    for i, c in enumerate(spec.controllers):
        if c.gains:
            raise _bad(
                f"controllers[{i}].gains",
                dict(c.gains),
                "no gains: compare-tuned tunes every controller from its defaults",
            )
        if c.type in seen:
            raise _bad(
                f"controllers[{i}].type",
                c.type,
                "a type no other controller has: compare-tuned tunes each type once",
            )
        seen.add(c.type)


def _objective(source: Any) -> Any:
    """The comparison's objective (:class:`uamkit.tune.Objective`): the campaign's
    ``[tune]`` table, else :data:`DEFAULT_OBJECTIVE`."""
    from uamkit.tune import _campaign_tune_table, parse_objective

    table = _campaign_tune_table(source)
    return parse_objective(table if table is not None else DEFAULT_OBJECTIVE)


def _command(source: Any, config: Mapping[str, Any]) -> str:
    """The CLI command that makes this comparison (shown in the report and the gains)."""
    name = source if isinstance(source, str) else "CAMPAIGN.toml"
    argv = ["uamkit", "study", "compare-tuned", str(name), "--trials", str(config["trials"])]
    argv += ["--samples", str(config["samples"]), "--validate", str(config["validate"])]
    argv += ["--seed", str(config["seed"])]
    if config["campaign_samples"] is not None:
        argv += ["--campaign-samples", str(config["campaign_samples"])]
    return shlex.join(argv) + " --out DIR"


def _open(out: Path, config: Mapping[str, Any], resume: bool) -> dict[str, Any]:
    """The manifest of ``out`` for ``config``: a new one for an absent or empty folder,
    the stored one on resume (refused when ``config`` differs); see the module doc."""
    doc = open_resumable(
        out, KIND, "a comparison", lambda n: n in _OURS or n.startswith("tune-"), resume
    )
    if doc is not None:
        stored = doc.get("config")
        if not isinstance(stored, dict) or not isinstance(doc.get("tuned"), dict):
            raise OutputFolderError(
                f"cannot resume the comparison in '{out}': its {MANIFEST} is not a "
                "comparison's (expected the one uamkit study compare-tuned wrote)",
                path=str(out),
            )
        for key, value in config.items():
            if stored.get(key) != value:
                raise OutputFolderError(
                    f"cannot resume the comparison in '{out}': its `{key}` differs (stored "
                    f"{json.dumps(stored.get(key))}, now {json.dumps(value)}); choose a new "
                    "folder",
                    path=str(out),
                )
        return dict(doc)
    out.mkdir(parents=True, exist_ok=True)
    doc = {
        "uamkit_manifest": 1,
        "kind": KIND,
        "status": "tuning",
        "config": dict(config),
        "tuned": {},
        "files": [],
    }
    _save(out, doc)
    return doc


def _save(out: Path, doc: Mapping[str, Any]) -> None:
    write_atomic(out / MANIFEST, json.dumps(doc, indent=2, allow_nan=False) + "\n")


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def compare_tuned(
    campaign: Campaign | Mapping[str, Any] | str | os.PathLike[str],
    out: str | os.PathLike[str],
    *,
    trials: int,
    samples: int = 8,
    validate: int | None = None,
    seed: int = 0,
    sampler: str = "tpe",
    campaign_samples: int | None = None,
    resume: bool = False,
    backend: str = "local",
    scheduler: str | None = None,
    client: Any = None,
    workers: int | None = None,
    timeout: float = 10.0,
    progress: bool = False,
    notice: Callable[[str], None] | None = None,
) -> CompareResult:
    """Tunes every controller of ``campaign`` (a shipped name, a TOML path or a dict) with
    the same budget — ``trials`` trials of ``sampler`` (seed ``seed``) on the same
    ``samples`` samples (seed ``seed``), validated on ``validate`` (default ``samples``)
    fresh ones (seed ``seed + 1``) — and the same objective (see the module doc), then
    runs the campaign (``campaign_samples`` samples, default the campaign's; its own seed)
    with the tuned gains into ``out`` and writes the report (``out/report.md``).

    ``resume`` continues an interrupted comparison (a finished part is never redone);
    ``backend`` ``"local"`` (``workers`` threads) or ``"dask"`` (``client``,
    ``scheduler``, else a ``LocalCluster`` of ``workers`` processes; one cluster for
    every part). Raises :class:`CampaignError` (bad input, before anything is created),
    :class:`uamkit.output.OutputFolderError` and the errors of the parts
    (:class:`uamkit.tune.TuneError`, :class:`uamkit.study.StudyRunError`).
    """
    from uamkit import study, tune

    spec = load(campaign)
    bad = limits.outside(
        {
            "trials": trials,
            "samples": samples,
            "validate": validate,
            "campaign_samples": campaign_samples,
            "workers": workers,
        }
    )
    if bad is not None:
        raise _bad(*bad)
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise _bad("seed", seed, "an integer >= 0")
    if sampler not in tune.SAMPLERS:
        raise _bad("sampler", sampler, "one of tpe, cmaes")
    _check_controllers(spec)
    check_backend(backend, scheduler, client)
    objective = _objective(campaign)
    k_val = validate if validate is not None else samples
    # The same for every controller (recorded in the manifest's `config`).
    budget: dict[str, Any] = {"trials": trials, "samples": samples, "validate": k_val, "seed": seed}
    config: dict[str, Any] = {
        "campaign": spec.identity(),
        "campaign_name": spec.name,
        "objective": objective.to_doc(),
        **budget,
        "sampler": sampler,
        "campaign_samples": campaign_samples,
    }
    command = _command(campaign, config)
    base = dataclasses.replace(spec, controllers=())
    root = Path(out)
    with Parts(backend, scheduler, client, workers, timeout, progress, notice).into(root) as parts:
        doc = _open(Path(os.path.abspath(root)), config, resume)
        now: list[str] = []
        before = [c.label for c in spec.controllers if c.label in doc["tuned"]]
        for c in spec.controllers:
            if c.label in doc["tuned"]:
                continue  # finished before: never tuned again
            r = tune.tune(
                c.type,
                out=root / f"tune-{c.label}",
                campaign=base,
                objective=objective,
                **budget,
                sampler=sampler,
                resume=True,  # the folder is ours (checked above): continue its journal
                backend=parts.backend,
                client=parts.client,
                workers=parts.part_workers,
                progress=parts.progress,
            )
            toml = (r.report / "best.toml").read_text(encoding="utf-8")
            gains_file = root / "gains" / f"{c.label}.toml"
            gains_file.parent.mkdir(exist_ok=True)
            header = (
                f"# made by: {command}\n# budget: {trials} {sampler} trials on {samples} "
                f"samples (seed {seed}), validated on {k_val} fresh samples (seed "
                f"{seed + 1}); objective {json.dumps(objective.to_doc(), sort_keys=True)}\n"
            )
            write_atomic(gains_file, header + toml)
            doc["tuned"][c.label] = {
                "type": c.type,
                "gains": {k: v for k, v in r.best_gains.items()},
                "tuning": {"defaults": _finite(r.defaults.value), "best": _finite(r.best.value)},
                "validation": {
                    "defaults": _finite(r.validation_defaults.value),
                    "best": _finite(r.validation_best.value),
                },
            }
            doc["files"] = sorted({*doc["files"], f"gains/{c.label}.toml"})
            _save(root, doc)  # this controller's tuning is finished: never redone
            now.append(c.label)
        doc["status"] = "campaign"
        _save(root, doc)
        tuned = tuned_campaign(spec, doc["tuned"], campaign_samples)
        summary = parts.campaign(tuned, root / "campaign")
        if summary.chunks_run or not (root / "campaign" / "report" / MANIFEST).is_file():
            study.write_report(root / "campaign")  # else: written before, from these rows
        _, cols = study.read_rows(root / "campaign")
        report_doc = analyse(tuned, cols, objective, doc, command)
        write_atomic(root / "report.json", json.dumps(report_doc, indent=2, allow_nan=False) + "\n")
        write_atomic(root / "report.md", render_report(report_doc))
        doc["status"] = "complete"
        doc["files"] = sorted({*doc["files"], "report.md", "report.json"})
        _save(root, doc)
    return CompareResult(
        folder=root,
        tuned_now=tuple(now),
        tuned_before=tuple(before),
        chunks_run=summary.chunks_run,
        chunks_skipped=summary.chunks_skipped,
        report=root / "report.md",
        doc=report_doc,
    )


def tuned_campaign(
    spec: Campaign, tuned: Mapping[str, Mapping[str, Any]], samples: int | None = None
) -> Campaign:
    """``spec`` with every controller's tuned gains (``tuned[label]["gains"]``:
    ``controller.*`` keys) and ``samples`` samples (default: the campaign's)."""
    controllers = tuple(
        ControllerSpec(c.label, c.type, tuple((k, v) for k, v in tuned[c.label]["gains"].items()))
        for c in spec.controllers
    )
    changes: dict[str, Any] = {"controllers": controllers}
    if samples is not None:
        changes["samples"] = samples
    return dataclasses.replace(spec, **changes)


def claim(
    cols: Mapping[str, Any], metric: str, *, resamples: int = 2000, seed: int = 0
) -> dict[str, Any] | None:
    """The paired difference ``proposed − baseline`` of ``metric`` (lower is better) over
    the samples both finished, with its 95 % BCa bootstrap interval, and the verdict
    (:func:`verdict`); ``None`` when the rows lack either controller."""
    labels = set(np.asarray(cols["controller"]).tolist())
    if CLAIM_BETTER not in labels or CLAIM_THAN not in labels:
        return None
    values = metric_values(cols, metric)
    per: dict[str, dict[int, float]] = {}
    for label in (CLAIM_BETTER, CLAIM_THAN):
        mask = np.asarray(cols["controller"]) == label
        per[label] = dict(
            zip(np.asarray(cols["sample"])[mask].tolist(), values[mask].tolist(), strict=True)
        )
    common = sorted(
        s for s in per[CLAIM_BETTER] if s in per[CLAIM_THAN]
        and math.isfinite(per[CLAIM_BETTER][s]) and math.isfinite(per[CLAIM_THAN][s])
    )  # fmt: skip
    a = np.array([per[CLAIM_BETTER][s] for s in common], dtype=np.float64)
    b = np.array([per[CLAIM_THAN][s] for s in common], dtype=np.float64)
    mean, lo, hi = bootstrap_mean(a - b, resamples=resamples, seed=seed)
    base = float(np.mean(b)) if b.size else math.nan
    return {
        "metric": metric,
        "samples": len(common),
        "difference": _finite(mean),
        "ci": [_finite(lo), _finite(hi)],
        "baseline_mean": _finite(base),
        "verdict": verdict(mean, lo, hi),
    }


def verdict(mean: float, lo: float, hi: float) -> str:
    """``"holds"`` when the whole interval of ``proposed − baseline`` is below 0,
    ``"reversed"`` when it is above 0, ``"undecided"`` otherwise (or without samples)."""
    if not all(math.isfinite(v) for v in (mean, lo, hi)):
        return "undecided"
    if hi < 0.0:
        return "holds"
    if lo > 0.0:
        return "reversed"
    return "undecided"


def claim_sentence(c: Mapping[str, Any] | None) -> str:
    """The report's sentence on the paper's claim, from :func:`claim`'s numbers."""
    if c is None:
        return (
            "The paper's claim (proposed better than baseline) is not checked: the campaign "
            "does not compare both."
        )
    unit = metric_unit(c["metric"])
    d, (lo, hi) = c["difference"], c["ci"]
    if d is None or lo is None or hi is None:
        return (
            f"The paper's claim (proposed better than baseline) cannot be checked: no sample "
            f"where both finished ({c['metric']})."
        )
    base = c["baseline_mean"]
    pct = f" ({100.0 * abs(d) / base:.1f} % of the baseline's mean)" if base else ""
    interval = (
        f"{d:+.4g} {unit} [{lo:+.4g}, {hi:+.4g}] (paired, 95 % BCa bootstrap, "
        f"{c['samples']} samples)"
    )
    if c["verdict"] == "holds":
        return (
            f"The paper's claim survives fair tuning under realistic sensing: the proposed "
            f"controller's `{c['metric']}` is lower than the baseline's by {abs(d):.4g} {unit}"
            f"{pct}; proposed − baseline = {interval}."
        )
    if c["verdict"] == "reversed":
        return (
            f"The paper's claim does not survive fair tuning under realistic sensing: the "
            f"baseline's `{c['metric']}` is lower than the proposed controller's by "
            f"{abs(d):.4g} {unit}{pct}; proposed − baseline = {interval}."
        )
    return (
        f"The paper's claim is not decided under fair tuning and realistic sensing: the "
        f"interval of proposed − baseline `{c['metric']}` contains 0: {interval}."
    )


def analyse(
    campaign: Campaign,
    cols: Mapping[str, Any],
    objective: Any,
    doc: Mapping[str, Any],
    command: str,
) -> dict[str, Any]:
    """The comparison's report document (JSON-able): budget, tuning table, ranking by the
    primary metric (:func:`uamkit.study.ranking.rank`), each controller's mean objective
    score and chatter on the campaign, the claim."""
    ranking = rank(campaign, cols)
    scores, _ = objective.scores(cols)
    chatter = metric_values(cols, "torque_variation")
    per: dict[str, dict[str, float | None]] = {}
    for label in campaign.labels:
        mask = np.asarray(cols["controller"]) == label
        s, ch = scores[mask], chatter[mask]
        ch = ch[np.isfinite(ch)]
        per[label] = {
            "objective": _finite(float(np.mean(s))) if s.size else None,
            "torque_variation": _finite(float(np.mean(ch))) if ch.size else None,
            "failed": int(sum(e is not None for e in np.asarray(cols["error_type"])[mask])),
        }
    config = doc["config"]
    return {
        "campaign": campaign.name,
        "description": campaign.description,
        "scenario": campaign.scenario,
        "command": command,
        "settings": dict(campaign.settings),
        "budget": {k: config[k] for k in ("trials", "samples", "validate", "seed", "sampler")},
        "objective": objective.to_doc(),
        "campaign_samples": campaign.samples,
        "campaign_seed": campaign.seed,
        "tuned": doc["tuned"],
        "ranking": ranking,
        "per_controller": per,
        "claim": claim(cols, campaign.primary, resamples=campaign.bootstrap, seed=campaign.seed),
    }


def _f(x: float | None) -> str:
    return "—" if x is None else f"{x:.4g}"


def _objective_words(doc: Mapping[str, Any]) -> str:
    from uamkit.tune import parse_objective

    obj = parse_objective(doc)
    return f"{obj.describe()} (a failed run scores {obj.divergence:g})"


def render_report(doc: Mapping[str, Any]) -> str:
    """The Markdown of a comparison (``doc`` from :func:`analyse`)."""
    b = doc["budget"]
    window = doc["settings"].get("metrics.from")
    lines = [
        f"# Fairly tuned comparison: {doc['campaign']}",
        "",
        doc["description"] or f"Campaign `{doc['campaign']}` on `{doc['scenario']}`.",
        "",
        f"Every controller tuned with the same budget: {b['trials']} {b['sampler']} trials "
        f"(seed {b['seed']}, trial 0 = its default gains) on the same {b['samples']} samples "
        f"(seed {b['seed']}), objective: {_objective_words(doc['objective'])}; validated on "
        f"{b['validate']} fresh samples (seed {b['seed'] + 1}); then the paired campaign of "
        f"{doc['campaign_samples']} samples (seed {doc['campaign_seed']}) with the tuned "
        f"gains. Metric window: "
        + (f"t ≥ {window} s." if window is not None else "the whole run.")
        + " The baseline [23] is our reconstruction (SPEC §5b).",
        "",
        f"Made by: `{doc['command']}`",
        "",
        "## Tuning",
        "",
        "| controller | tuning: defaults | tuning: tuned | validation: defaults | "
        "validation: tuned |",
        "|---|---|---|---|---|",
    ]
    for label, t in doc["tuned"].items():
        lines.append(
            f"| {label} | {_f(t['tuning']['defaults'])} | {_f(t['tuning']['best'])} | "
            f"{_f(t['validation']['defaults'])} | {_f(t['validation']['best'])} |"
        )
    r = doc["ranking"]
    lines += [
        "",
        f"## Ranking by `{r['metric']}` ({r['unit']}), tuned gains",
        "",
        f"Over the {r['samples']} samples every controller finished; lower is better. The "
        "difference is to the first, paired per sample, with its 95 % BCa bootstrap interval.",
        "",
        f"| rank | controller | mean | median | difference to the first [95 % CI] | "
        f"objective | torque_variation (N·m/s) | failed | {r['beside'][0]} (rad)¹ |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for row in r["rows"]:
        d = row["difference"]
        diff = "—" if d is None else f"{_f(d['mean'])} [{_f(d['ci'][0])}, {_f(d['ci'][1])}]"
        p = doc["per_controller"][row["controller"]]
        lines.append(
            f"| {row['rank']} | {row['controller']} | {_f(row['mean'])} | {_f(row['median'])} "
            f"| {diff} | {_f(p['objective'])} | {_f(p['torque_variation'])} | {p['failed']} | "
            f"{_f(row['beside'][r['beside'][0]])} |"
        )
    first = r["rows"][0] if r["rows"] else None
    lines += ["", f"¹ {r['note']}.", ""]
    if first is not None and len(r["rows"]) > 1 and r["samples"]:
        second = r["rows"][1]
        d = second["difference"]
        lines += [
            f"**Winner: {first['controller']}** (mean `{r['metric']}` {_f(first['mean'])} "
            f"{r['unit']}); the next, {second['controller']}, is higher by {_f(d['mean'])} "
            f"{r['unit']} [{_f(d['ci'][0])}, {_f(d['ci'][1])}].",
            "",
        ]
    lines += ["## The paper's claim", "", claim_sentence(doc["claim"]), ""]
    lines += [
        "The campaign's own report (success rates, distributions, worst samples): "
        "[campaign/report/report.md](campaign/report/report.md); the tuned gains: `gains/`.",
        "",
    ]
    return "\n".join(lines)


def shipped_gains(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The gains of a ``best.toml`` (its ``[controller]`` table without ``type``), as
    campaign controller gains (``lambda = [..]``)."""
    table = tomllib.loads(Path(path).read_text(encoding="utf-8"))["controller"]
    return {k: v for k, v in table.items() if k != "type"}


def gains_of(labels: Sequence[str], folder: str | os.PathLike[str]) -> dict[str, dict[str, Any]]:
    """Every label's shipped gains in ``folder/LABEL/best.toml``."""
    return {label: shipped_gains(Path(folder) / label / "best.toml") for label in labels}
