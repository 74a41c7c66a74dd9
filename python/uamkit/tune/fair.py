"""The section "Fairly tuned, with sensing" of ``uamkit reproduce``: the shipped
``sensed-fair`` campaign, short, flown with the gains shipped with the package, and the
short sensor ablation.

The gains are ``uamkit/study/tuned/sensed-fair/CONTROLLER/best.toml``, made by
``uamkit study compare-tuned`` (every controller with the same budget and objective;
the first comment lines of each file give the exact command, seeds and budget, so
anyone can make them again). The campaign here runs :data:`FAIR_SAMPLES` of its samples
(its seed, its window), in memory; the ablation :data:`ABLATION_SAMPLES` per
configuration of ``sensor-ablation``, for its reference controller (the proposed one).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from uamkit.runs.metrics import metric_values
from uamkit.study import ablation
from uamkit.study.execution import campaign_rows
from uamkit.study.ranking import rank
from uamkit.study.spec import load
from uamkit.tune import compare

__all__ = [
    "ABLATION_CAMPAIGN",
    "ABLATION_SAMPLES",
    "FAIR_CAMPAIGN",
    "FAIR_SAMPLES",
    "GAINS",
    "fair_document",
    "fair_section",
    "provenance",
]

#: The campaign of the section and the samples of it run by ``uamkit reproduce``.
FAIR_CAMPAIGN = "sensed-fair"
FAIR_SAMPLES = 12
#: The ablation campaign and its samples per configuration in ``uamkit reproduce`` (the
#: campaign's reference controller only: the question is its chatter).
ABLATION_CAMPAIGN = "sensor-ablation"
ABLATION_SAMPLES = 4
#: The shipped tuned gains, beside the campaigns they were tuned on:
#: ``GAINS / CAMPAIGN / CONTROLLER / "best.toml"``.
GAINS = Path(__file__).parents[1] / "study" / "tuned"


def provenance(path: Path) -> list[str]:
    """The leading comment lines of a shipped ``best.toml`` (without ``# ``): the command
    that made it, its budget and its tuning result."""
    out = []
    for line in path.read_text(encoding="utf-8").splitlines():
        if not line.startswith("#"):
            break
        out.append(line.lstrip("# ").rstrip())
    return out


def fair_document(workers: int | None = None) -> dict[str, Any]:
    """Runs the short fair campaign with the shipped gains and the short ablation; the
    section's numbers (JSON-able)."""
    spec = load(FAIR_CAMPAIGN)
    files = {c.label: GAINS / FAIR_CAMPAIGN / c.type / "best.toml" for c in spec.controllers}
    gains = {label: {"gains": compare.shipped_gains(f)} for label, f in files.items()}
    tuned = compare.tuned_campaign(spec, gains, FAIR_SAMPLES)
    cols = campaign_rows(tuned, workers)
    ranking = rank(tuned, cols)
    chatter = metric_values(cols, "torque_variation")
    per = {}
    for label in tuned.labels:
        v = chatter[np.asarray(cols["controller"]) == label]
        v = v[np.isfinite(v)]
        per[label] = float(np.mean(v)) if v.size else None
    base, configs = ablation.configurations(ABLATION_CAMPAIGN)
    only = tuple(c for c in base.controllers if c.label == base.reference)
    base = dataclasses.replace(base, controllers=only)
    configs = [
        (n, dataclasses.replace(c, samples=ABLATION_SAMPLES, controllers=only)) for n, c in configs
    ]
    rows = {n: campaign_rows(c, workers) for n, c in configs}
    return {
        "campaign": spec.name,
        "scenario": spec.scenario,
        "samples": FAIR_SAMPLES,
        "seed": spec.seed,
        "window": dict(spec.settings).get("metrics.from"),
        "gains": {label: provenance(f) for label, f in files.items()},
        "ranking": ranking,
        "torque_variation": per,
        "claim": compare.claim(cols, tuned.primary, resamples=tuned.bootstrap, seed=tuned.seed),
        "ablation": ablation.analyse(base, configs, rows),
    }


def _f(x: float | None) -> str:
    return "—" if x is None else f"{x:.4g}"


def fair_section(doc: Mapping[str, Any]) -> list[str]:
    """The report's section "Fairly tuned, with sensing" (``doc`` from
    :func:`fair_document`)."""
    r = doc["ranking"]
    made = (
        doc["gains"]["proposed"]
        if "proposed" in doc["gains"]
        else next(iter(doc["gains"].values()))
    )
    lines = [
        "## Fairly tuned, with sensing",
        "",
        f"The four controllers on `{doc['scenario']}` (the paper's first attitude scenario "
        "with the `mocap-lab` sensors), each with gains tuned with the **same** budget and "
        "objective (the windowed position RMSE plus a chatter penalty) by "
        f"`uamkit study compare-tuned {doc['campaign']}`; the gains are shipped with the "
        f"package (`uamkit/study/tuned/{doc['campaign']}/*/best.toml`), made by:",
        "",
        *[f"    {line}" for line in made[:2]],
        "",
        f"Here {doc['samples']} samples of the campaign `{doc['campaign']}` (seed "
        f"{doc['seed']}: payload, roll/pitch torque and sensor seed varied), metrics over "
        f"t ≥ {doc['window']} s, against the true state. Baseline = our reconstruction "
        "of [23] (SPEC §5b).",
        "",
        f"| rank | controller | mean `{r['metric']}` ({r['unit']}) | difference to the first "
        "[95 % CI] | mean `torque_variation` (N·m/s) |",
        "|---|---|---|---|---|",
    ]
    for row in r["rows"]:
        d = row["difference"]
        diff = "—" if d is None else f"{_f(d['mean'])} [{_f(d['ci'][0])}, {_f(d['ci'][1])}]"
        lines.append(
            f"| {row['rank']} | {row['controller']} | {_f(row['mean'])} | {diff} | "
            f"{_f(doc['torque_variation'][row['controller']])} |"
        )
    lines += ["", f"**{compare.claim_sentence(doc['claim'])}**", ""]
    a = doc["ablation"]
    lines += [
        "### Which sensor component drives the chatter",
        "",
        "With the controllers' default (the paper's) gains, the chatter of the proposed "
        "controller appears under sensing only. The campaign "
        f"`{a['campaign']}` ({a['samples']} samples per configuration here; "
        f"`uamkit study ablation {a['campaign']}` runs all of them): mean `{a['metric']}` "
        f"({a['unit']}) with its 95 % bootstrap interval.",
        "",
        "| configuration | " + " | ".join(a["controllers"]) + " |",
        "|---|" + "---|" * len(a["controllers"]),
    ]
    for name, per in a["table"].items():
        cells = [
            f"{_f(per[c]['mean'])} [{_f(per[c]['ci'][0])}, {_f(per[c]['ci'][1])}]"
            for c in a["controllers"]
        ]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    lines += [
        "",
        ablation.drivers_sentence(a["drivers"], a["metric"], a["unit"], a["reference"]),
        "",
    ]
    return lines
