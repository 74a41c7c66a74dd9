"""How robust are the paper's claims? The three experiments re-run under variations.

The reproduction (:mod:`uamkit.reproduce`) runs the paper's experiments with SPEC's
choices. Some of those choices are the paper's modelling approximations, others fill
gaps the paper leaves open; a claim that flips under one of them is a claim about that
choice, not about the controllers. :data:`VARIANTS` re-runs every experiment with both
controllers under:

- the **exact plant**: thrust at the body origin O (SPEC §3b), the rigid-rotor physics
  that the paper's model (thrust through the moving CoG, SPEC §3a) approximates — with
  the 1 kg payload the CoG offset makes a ~1.9 N·m moment the paper's model leaves out;
- the dirty-derivative time constant ``τ_d`` × 0.5 and × 2 (SPEC §5a fixes 0.05 s; the
  paper gives none);
- the inner step halved (attitude loop and RK4 plant at 2 kHz instead of 1 kHz);
- the other dirty-derivative form: advance the filter, then output (SPEC §5a: output,
  then advance; the paper does not say);
- the initial position error × 0.8 and × 1.2 (start at ``X_d(0) + s·(X(0) − X_d(0))``:
  the paper's start is at rest at the origin, 0.5 m below ``X_d(0)``);
- the **actuated arm** (SPEC §11): Table 3's claim on ``paper-attitude-s1-actuated``,
  the paper's s1 with the joints driven by the default torque-limited servos under the
  joint-PD controller (Eq. 48 its reference) instead of following Eq. 48 exactly. Its
  plant has thrust at O, so its prescribed twin is the exact-plant variant. A variant
  that names other scenarios (``scenarios``) applies only to the experiments it names.

For each table the claim "proposed < baseline on every axis" is checked in every variant,
with the margin ``1 − proposed/baseline`` of every axis (how much better the proposed
controller is; negative: worse). The baseline "[23]" is our reconstruction (SPEC §5b).

>>> [v.key for v in VARIANTS][:3]
['spec', 'exact-plant', 'actuated-arm']
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

import uamkit
from uamkit import limits
from uamkit.runs.batch import chunk_size, summaries
from uamkit.runs.overrides import with_overrides

__all__ = [
    "VARIANTS",
    "Variant",
    "robustness_document",
    "robustness_section",
    "run_variants",
    "variant_scenario",
]


@dataclass(frozen=True)
class Variant:
    """One variation of the experiments: scenario overrides, a scale of the initial
    position error (``initial_error``, dimensionless; 1 = the scenario's own start), or
    another scenario in place of an experiment's (``scenarios``: experiment scenario →
    the one run instead). With ``scenarios`` the variant applies only to the
    experiments it names; without, to every experiment."""

    key: str
    label: str
    why: str
    overrides: Mapping[str, Any] = field(default_factory=dict)
    initial_error: float = 1.0
    scenarios: Mapping[str, str] = field(default_factory=dict)

    def applies(self, scenario: str) -> bool:
        """Whether the experiment on ``scenario`` is re-run under this variant."""
        return not self.scenarios or scenario in self.scenarios


#: The variations, the first being SPEC's scenario itself (the reproduction's numbers).
VARIANTS: tuple[Variant, ...] = (
    Variant("spec", "SPEC (as reproduced)", "the scenario as SPEC §4/§6 defines it"),
    Variant(
        "exact-plant",
        "exact plant (thrust at O)",
        "SPEC §3b instead of the paper's model §3a",
        {"plant.thrust_line": "at-body-origin"},
    ),
    Variant(
        "actuated-arm",
        "actuated arm (default servos)",
        "s1 only: `paper-attitude-s1-actuated`, the joints driven by the default servos "
        "(joint-PD, τ_max 4.1 N·m; SPEC §11), thrust at O",
        scenarios={"paper-attitude-s1": "paper-attitude-s1-actuated"},
    ),
    Variant("tau-d-half", "τ_d × 0.5", "τ_d = 0.025 s", {"controller.tau_d": 0.025}),
    Variant("tau-d-double", "τ_d × 2", "τ_d = 0.1 s", {"controller.tau_d": 0.1}),
    Variant(
        "inner-step-half",
        "inner step halved",
        "attitude loop and plant at 2 kHz",
        {"rates.inner_dt": 0.0005},
    ),
    Variant(
        "advance-first",
        "dirty derivative: advance, then output",
        "the other order of the filter step",
        {"controller.derivative_form": "advance-first"},
    ),
    Variant(
        "initial-error-low",
        "initial error × 0.8",
        "start 20 % closer to X_d(0)",
        initial_error=0.8,
    ),
    Variant(
        "initial-error-high",
        "initial error × 1.2",
        "start 20 % farther from X_d(0)",
        initial_error=1.2,
    ),
)

Key = tuple[str, str, str]  # (variant, scenario, controller)
Outcome = dict[str, Any]  # {"rmse": [x, y, z]} or {"error": message}


def variant_scenario(variant: Variant, scenario: str, controller: str) -> uamkit.Scenario:
    """The scenario ``scenario`` run by ``controller`` under ``variant`` (the variant's
    replacement of ``scenario`` if it names one)."""
    name = variant.scenarios.get(scenario, scenario) if isinstance(scenario, str) else scenario
    sc = uamkit.load_scenario(name)
    overrides: dict[str, Any] = dict(variant.overrides)
    if variant.initial_error != 1.0:
        x0 = np.asarray(sc.to_dict()["initial"]["position"], dtype=float)
        xd0 = np.asarray(uamkit.reference(sc, 0.0).pos, dtype=float)
        start = xd0 + variant.initial_error * (x0 - xd0)
        overrides["initial.position"] = [float(v) for v in start]
    return with_overrides(sc, overrides, controller)


def run_variants(
    experiments: Sequence[tuple[str, str]],
    controllers: Sequence[str],
    *,
    workers: int | None = None,
    tick: Callable[[int], object] | None = None,
    skip: Mapping[tuple[str, str], uamkit.Result] | None = None,
) -> dict[Key, Outcome]:
    """RMSEs of every (variant, experiment, controller); ``experiments`` are
    ``(scenario, metric)`` pairs (``metric``: ``"position"`` or ``"attitude"``).

    ``skip`` holds runs already made (keyed ``(scenario, controller)``) that stand for
    the ``"spec"`` variant. A variant runs only the experiments it applies to
    (:meth:`Variant.applies`). Returns ``{(variant, scenario, controller): outcome}`` with
    ``outcome = {"rmse": [x, y, z]}``, or ``{"error": message}`` for a run that fails
    (a divergence is a finding of the check, not a failure of it).
    """
    if workers is not None:
        limits.check("workers", workers, limits.WORKERS)
    skip = skip or {}
    todo: list[tuple[Key, uamkit.Scenario]] = []
    out: dict[Key, Outcome] = {}
    metric_of = dict(experiments)
    for v in VARIANTS:
        for scenario, metric in experiments:
            if not v.applies(scenario):
                continue
            for c in controllers:
                key = (v.key, scenario, c)
                if v.key == "spec" and (scenario, c) in skip:
                    rmse = skip[(scenario, c)].rmse()[metric]
                    out[key] = {"rmse": [float(x) for x in rmse]}
                else:
                    todo.append((key, variant_scenario(v, scenario, c)))
    rows = summaries([sc for _, sc in todo], workers, chunk=chunk_size(workers), tick=tick)
    for (key, _), row in zip(todo, rows, strict=True):
        if row.summary is None:
            out[key] = {"error": row.error}
        else:
            rmse = row.summary[f"{metric_of[key[1]]}_rmse"]
            out[key] = {"rmse": [float(x) for x in rmse]}
    return out


def _verdict(p: Outcome, b: Outcome, axes: Sequence[str]) -> dict[str, Any]:
    """Claim and margins of one variant from the proposed (``p``) and baseline (``b``) runs.

    A diverged proposed run fails the claim on every axis; a diverged baseline run with
    a proposed run that did not diverge lets it hold (margins unknown: ``None``).
    """
    if "error" in p or "error" in b:
        holds = "error" not in p
        return {
            "margin": [None] * len(axes),
            "holds": holds,
            "failing_axes": [] if holds else list(axes),
        }
    pv, bv = p["rmse"], b["rmse"]
    return {
        "margin": [float(1.0 - pv[i] / bv[i]) for i in range(len(axes))],
        "holds": all(pv[i] < bv[i] for i in range(len(axes))),
        "failing_axes": [a for i, a in enumerate(axes) if not pv[i] < bv[i]],
    }


def robustness_document(
    outcomes: Mapping[Key, Outcome],
    experiments: Sequence[tuple[int, str, Sequence[str]]],
) -> dict[str, Any]:
    """The claim per table and variant; ``experiments``: ``(table, scenario, axes)``.

    ``margin`` per axis is ``1 − proposed/baseline`` (dimensionless): positive when the
    proposed controller's RMSE is lower; ``None`` when a run diverged.
    """
    tables = []
    for table, scenario, axes in experiments:
        rows = []
        for v in (v for v in VARIANTS if v.applies(scenario)):
            p = outcomes[(v.key, scenario, "proposed")]
            b = outcomes[(v.key, scenario, "baseline")]
            rows.append(
                {
                    "variant": v.key,
                    "label": v.label,
                    "proposed": p,
                    "baseline": b,
                    **_verdict(p, b, axes),
                }
            )
        known = [
            [r["margin"][i] for r in rows if r["margin"][i] is not None] for i in range(len(axes))
        ]
        tables.append(
            {
                "table": table,
                "scenario": scenario,
                "axes": list(axes),
                "variants": rows,
                "holds_in": sum(bool(r["holds"]) for r in rows),
                "of": len(rows),
                "min_margin": [min(k) if k else None for k in known],
            }
        )
    return {
        "claim": "proposed < baseline on every axis",
        "variants": [
            {
                "key": v.key,
                "label": v.label,
                "why": v.why,
                "overrides": dict(v.overrides),
                "initial_error": v.initial_error,
                "scenarios": dict(v.scenarios),
            }
            for v in VARIANTS
        ],
        "tables": tables,
    }


def _pct(x: float | None) -> str:
    return "—" if x is None else f"{100.0 * x:+.1f} %"


def _diverged(row: Mapping[str, Any]) -> str:
    who = [c for c in ("proposed", "baseline") if "error" in row[c]]
    return "; ".join(f"{c} diverged: {row[c]['error']}" for c in who)


def robustness_section(doc: Mapping[str, Any]) -> list[str]:
    """The report's section on the claims' robustness (Markdown lines)."""
    lines = [
        "## How robust are the claims?",
        "",
        "Each experiment re-run with both controllers under choices the paper makes by "
        "approximation or leaves open (module `uamkit.claims`). The cells give the margin "
        "`1 − proposed/baseline` of the RMSE per axis: positive = the proposed controller "
        "is better. ✗ marks a variant in which the claim "
        f'"{doc["claim"]}" fails. Baseline = our reconstruction of [23] (SPEC §5b).',
        "",
        "| variant | what changes |",
        "|---|---|",
    ]
    lines += [f"| {v['label']} | {v['why']} |" for v in doc["variants"]]
    for t in doc["tables"]:
        axes = t["axes"]
        lines += [
            "",
            f"### Table {t['table']} (`{t['scenario']}`): the claim holds in "
            f"{t['holds_in']} of {t['of']} variants",
            "",
            "| variant | " + " | ".join(f"margin {a}" for a in axes) + " | claim |",
            "|---|" + "---:|" * len(axes) + ":---:|",
        ]
        notes = []
        for r in t["variants"]:
            cells = " | ".join(_pct(m) for m in r["margin"])
            verdict = "✓" if r["holds"] else "✗ (" + ", ".join(r["failing_axes"]) + ")"
            if _diverged(r):
                notes.append(f"- {r['label']}: {_diverged(r)}")
                verdict += " ⚠"
            lines.append(f"| {r['label']} | {cells} | {verdict} |")
        if notes:
            lines += ["", "⚠ runs that diverged (no RMSE):", *notes]
        worst = ", ".join(f"{a}: {_pct(m)}" for a, m in zip(axes, t["min_margin"], strict=True))
        lines += ["", f"Smallest margin over all variants — {worst}."]
    return lines + [""]
