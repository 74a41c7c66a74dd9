"""A sensor ablation: one campaign run once per sensor configuration, and which sensor
component drives a controller's torque chatter (``uamkit study ablation``,
``docs/study.md``).

The campaign file's ``[ablation]`` table names the configurations, each a table of
``set`` overrides added to the campaign's own (``[ablation.noise] "sensors.profile" =
"ideal"``, …); the campaign itself (``uamkit study run``) is not changed by it. By name:

- ``none`` and ``all``: the two ends (no sensor component, every one);
- ``without-X``: every component but ``X``;
- any other name: that component alone.

Every configuration runs the same samples (the campaign's seed and varied fields), so
the configurations are paired, too. The folder ``OUT``::

    OUT/manifest.json  kind "study-ablation": the campaign's and every configuration's
                       identity, the status
    OUT/NAME/          each configuration's campaign folder (``uamkit study run``:
                       resumed chunk by chunk, a finished chunk never run again)
    OUT/report.md      per configuration, the campaign's primary metric of every
    OUT/report.json    controller with its 95 % BCa bootstrap interval, and the component
                       that drives it (:func:`drivers`)
"""

from __future__ import annotations

import json
import math
import os
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from uamkit._toml import tomllib
from uamkit.output import (
    MANIFEST,
    OutputFolderError,
    open_resumable,
    write_atomic,
    write_manifest,
)
from uamkit.runs.backends import check_backend
from uamkit.runs.metrics import metric_unit, metric_values
from uamkit.study.parts import Parts
from uamkit.study.spec import Campaign, CampaignError, campaign_file, load, parse
from uamkit.study.stats import bootstrap_mean

__all__ = [
    "KIND",
    "AblationResult",
    "configurations",
    "drivers",
    "drivers_sentence",
    "render_report",
    "run_ablation",
]

#: The kind of an ablation folder (its ``manifest.json``).
KIND = "study-ablation"
_NAME = re.compile(r"^[a-z0-9][a-z0-9-]*$")
_ENDS = ("none", "all")


@dataclass(frozen=True)
class AblationResult:
    """What :func:`run_ablation` did: the folder, the chunks run now and finished
    before (over every configuration), the report and its document."""

    folder: Path
    chunks_run: int
    chunks_skipped: int
    report: Path
    doc: dict[str, Any]


def _flat(table: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in table.items():
        if isinstance(v, Mapping):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def configurations(
    source: str | os.PathLike[str] | Mapping[str, Any],
) -> tuple[Campaign, list[tuple[str, Campaign]]]:
    """The campaign (a shipped name, a TOML path or a dict with an ``ablation`` table) and
    its configurations, in file order, each the campaign with its overrides added to
    ``set`` (named ``CAMPAIGN-NAME``). Raises :class:`CampaignError` naming the field."""
    if isinstance(source, Mapping):
        doc: Mapping[str, Any] = source
        base: Path | None = None
    else:
        path = campaign_file(source)
        spec = load(source)  # a bad or unknown campaign fails here, with its message
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
        base = path.parent
    spec = parse(doc, base=base)
    table = doc.get("ablation")
    if not isinstance(table, Mapping) or not table:
        raise CampaignError(
            f"campaign '{spec.name}' has no `ablation` table (expected a table of "
            "configurations, each a table of `set` overrides)",
            field="ablation",
            expected="a table of configurations",
        )
    settings = _flat(doc.get("set", {}))
    out: list[tuple[str, Campaign]] = []
    for name, overrides in table.items():
        where = f"ablation.{name}"
        if not _NAME.match(name):
            raise CampaignError(
                f"invalid configuration name `{where}` (expected lower-case letters, digits "
                "and '-')",
                field=where,
                value=name,
                expected="lower-case letters, digits and '-'",
            )
        if not isinstance(overrides, Mapping):
            raise CampaignError(
                f"invalid value for `{where}`: {overrides!r} (expected a table of `set` overrides)",
                field=where,
                expected="a table",
            )
        merged = {**settings, **_flat(overrides)}
        one = {k: v for k, v in doc.items() if k not in ("ablation", "tune")}
        one["set"] = merged
        one["name"] = f"{spec.name}-{name}"
        try:
            out.append((str(name), parse(one, base=base)))
        except CampaignError as exc:
            raise CampaignError(
                f"configuration `{where}`: {exc}", field=exc.field, expected=exc.expected
            ) from None
    return spec, out


def _open(out: Path, config: Mapping[str, Any], resume: bool) -> dict[str, Any]:
    """The manifest of ``out`` (see the module doc): new for an absent or empty folder,
    the stored one on resume (refused when ``config`` differs)."""
    ours = {MANIFEST, "report.md", "report.json", *config["configurations"]}
    doc = open_resumable(out, KIND, "a sensor ablation", lambda n: n in ours, resume)
    if doc is not None:
        if doc.get("config") != dict(config):
            raise OutputFolderError(
                f"cannot resume the ablation in '{out}': it holds another campaign or other "
                "configurations; choose a new folder",
                path=str(out),
            )
        return dict(doc)
    out.mkdir(parents=True, exist_ok=True)
    doc = {"uamkit_manifest": 1, "kind": KIND, "status": "incomplete", "config": dict(config)}
    write_manifest(out, doc)
    return doc


def run_ablation(
    campaign: str | os.PathLike[str] | Mapping[str, Any],
    out: str | os.PathLike[str],
    *,
    samples: int | None = None,
    resume: bool = False,
    backend: str = "local",
    scheduler: str | None = None,
    client: Any = None,
    workers: int | None = None,
    timeout: float = 10.0,
    progress: bool = False,
    notice: Callable[[str], None] | None = None,
) -> AblationResult:
    """Runs every configuration of ``campaign`` (:func:`configurations`; ``samples``
    overrides the campaign's) into ``out`` and writes the report (``out/report.md``).
    ``resume`` continues an interrupted ablation (a finished chunk is never run again);
    ``backend`` as in :func:`uamkit.study.run` (one Dask cluster for every
    configuration). Raises :class:`CampaignError`, :class:`OutputFolderError`,
    :class:`uamkit.study.StudyRunError`."""
    from uamkit import limits, study

    if samples is not None and limits.SAMPLES.expected(samples) is not None:
        raise CampaignError(
            f"invalid value for `samples`: {samples} (expected {limits.SAMPLES.expected(samples)})",
            field="samples",
        )
    check_backend(backend, scheduler, client)
    spec, configs = configurations(campaign)
    if samples is not None:
        import dataclasses

        configs = [(n, dataclasses.replace(c, samples=samples)) for n, c in configs]
    config = {
        "campaign": spec.name,
        "configurations": {n: c.identity() for n, c in configs},
    }
    root = Path(out)
    ran = skipped = 0
    with Parts(backend, scheduler, client, workers, timeout, progress, notice).into(root) as parts:
        doc = _open(Path(os.path.abspath(root)), config, resume)
        for name, c in configs:
            summary = parts.campaign(c, root / name)
            ran += summary.chunks_run
            skipped += summary.chunks_skipped
        rows = {name: study.read_rows(root / name)[1] for name, _ in configs}
        report_doc = analyse(spec, configs, rows)
        write_atomic(root / "report.json", json.dumps(report_doc, indent=2, allow_nan=False) + "\n")
        write_atomic(root / "report.md", render_report(report_doc))
        doc["status"] = "complete"
        doc["files"] = ["report.json", "report.md"]
        write_manifest(root, doc)
    return AblationResult(root, ran, skipped, root / "report.md", report_doc)


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def analyse(
    spec: Campaign,
    configs: Sequence[tuple[str, Campaign]],
    rows: Mapping[str, Mapping[str, Any]],
) -> dict[str, Any]:
    """The ablation's report document: per configuration and controller, the mean of
    the campaign's primary metric over the runs that finished, with its 95 % BCa
    bootstrap interval (``report.bootstrap`` resamples, the campaign's seed), and the
    position error beside it; then :func:`drivers` for the reference controller."""
    metric = spec.primary
    table: dict[str, dict[str, Any]] = {}
    for name, _ in configs:
        cols = rows[name]
        values = metric_values(cols, metric)
        position = metric_values(cols, "position_rmse")
        table[name] = {}
        for label in spec.labels:
            mask = np.asarray(cols["controller"]) == label
            v = values[mask]
            v = v[np.isfinite(v)]
            p = position[mask]
            p = p[np.isfinite(p)]
            mean, lo, hi = bootstrap_mean(v, resamples=spec.bootstrap, seed=spec.seed)
            table[name][label] = {
                "mean": _finite(mean),
                "ci": [_finite(lo), _finite(hi)],
                "runs": int(v.size),
                "failed": int(mask.sum() - v.size),
                "position_rmse": _finite(float(np.mean(p))) if p.size else None,
            }
    reference = spec.reference
    means = {name: table[name][reference]["mean"] for name, _ in configs}
    return {
        "campaign": spec.name,
        "description": spec.description,
        "scenario": spec.scenario,
        "metric": metric,
        "unit": metric_unit(metric),
        "samples": configs[0][1].samples if configs else 0,
        "controllers": spec.labels,
        "reference": reference,
        "configurations": {name: dict(c.settings) for name, c in configs},
        "table": table,
        "drivers": drivers(means),
    }


def drivers(means: Mapping[str, float | None]) -> dict[str, Any]:
    """Which component drives the metric (one controller's mean per configuration, see
    the module doc for the names): ``alone``, the component that alone gives the largest
    value; ``without``, the component whose leaving out of ``all`` gives the smallest
    value (``None`` where there are no such configurations or no finite values)."""
    alone = {
        n: v for n, v in means.items()
        if n not in _ENDS and not n.startswith("without-") and v is not None
    }  # fmt: skip
    without = {
        n[len("without-") :]: v
        for n, v in means.items()
        if n.startswith("without-") and v is not None
    }
    return {
        "none": means.get("none"),
        "all": means.get("all"),
        "alone": alone,
        "without": without,
        "drives_alone": max(alone, key=lambda n: alone[n]) if alone else None,
        "drives_without": min(without, key=lambda n: without[n]) if without else None,
    }


def _pct(v: float, ref: float | None) -> str:
    return f" ({100.0 * v / ref:.0f} % of all together)" if ref else ""


def drivers_sentence(d: Mapping[str, Any], metric: str, unit: str, controller: str) -> str:
    """The report's sentence on which component drives ``metric`` of ``controller``,
    from :func:`drivers`' numbers."""
    parts = [f"`{metric}` of {controller} ({unit}):"]
    if d["none"] is not None and d["all"] is not None:
        parts.append(f"no sensor component {d['none']:.4g}, all together {d['all']:.4g}.")
    a, w = d["drives_alone"], d["drives_without"]
    if a is not None:
        others = ", ".join(f"{n} {v:.4g}" for n, v in d["alone"].items() if n != a)
        v = d["alone"][a]
        parts.append(
            f"Alone, **{a}** gives the most: {v:.4g}{_pct(v, d['all'])}"
            + (f"; the others alone: {others}." if others else ".")
        )
    if w is not None:
        v = d["without"][w]
        rest = ", ".join(f"{n} {x:.4g}" for n, x in d["without"].items() if n != w)
        parts.append(
            f"Left out of all together, **{w}** lowers it most: to {v:.4g}{_pct(v, d['all'])}"
            + (f"; the others left out: {rest}." if rest else ".")
        )
    if a is not None and w is not None:
        if a == w:
            parts.append(f"So {a} drives it.")
        else:
            parts.append(
                f"Alone and left out name different components ({a}, {w}): it comes from "
                "their combination, not from one component."
            )
    elif a is None and w is None:
        parts.append("No configuration names a component.")
    return " ".join(parts)


def _f(x: float | None) -> str:
    return "—" if x is None else f"{x:.4g}"


def render_report(doc: Mapping[str, Any]) -> str:
    """The Markdown of an ablation (``doc`` from :func:`analyse`)."""
    labels = doc["controllers"]
    lines = [
        f"# Sensor ablation: {doc['campaign']}",
        "",
        doc["description"] or f"Campaign `{doc['campaign']}` on `{doc['scenario']}`.",
        "",
        f"Every configuration runs the same {doc['samples']} samples. Mean `{doc['metric']}` "
        f"({doc['unit']}, the largest axis) over the runs that finished, with its 95 % BCa "
        "bootstrap interval; the position RMSE (m) beside it.",
        "",
        "| configuration | "
        + " | ".join(f"{c}: {doc['metric']} [95 % CI] | {c}: position_rmse" for c in labels)
        + " |",
        "|---|" + "---|---|" * len(labels),
    ]
    for name, per in doc["table"].items():
        cells = []
        for c in labels:
            r = per[c]
            cells.append(f"{_f(r['mean'])} [{_f(r['ci'][0])}, {_f(r['ci'][1])}]")
            cells.append(_f(r["position_rmse"]))
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    lines += ["", "Configurations (the `set` overrides added to the campaign's):", ""]
    for name, settings in doc["configurations"].items():
        shown = ", ".join(f"`{k} = {v}`" for k, v in settings.items() if k.startswith("sensors"))
        lines.append(f"- `{name}`: {shown or '(the campaign as is)'}")
    lines += [
        "",
        "## Which component drives it",
        "",
        drivers_sentence(doc["drivers"], doc["metric"], doc["unit"], doc["reference"]),
        "",
    ]
    return "\n".join(lines)
