"""Reproduction of the paper's §IV: Tables 2–4 and Figs. 2–5, with a Markdown report.

:func:`reproduce` runs the three paper scenarios (SPEC §4, §6) with the proposed
controller and the baseline "[23]", writes the figures, ``results.json`` (every number)
and ``report.md`` (our RMSEs beside the paper's). Every number of ours in the report is
computed by the run; only the paper's numbers (quoted from its tables) are constants.

The baseline "[23]" is our reconstruction (SPEC §5b): the paper gives no equations for
it.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import numpy as np

import uamkit
from uamkit import claims, plots
from uamkit.output import staged_folder, write_atomic
from uamkit.progress import progress_bar
from uamkit.runs.overrides import with_overrides

__all__ = [
    "ANIMATION",
    "ANIMATION_OPTIONS",
    "ARM_CASES",
    "ARM_FIGURE",
    "CLAIM",
    "CONTROLLERS",
    "EXPERIMENTS",
    "SENSING",
    "ArmCase",
    "Experiment",
    "Row",
    "arm_rows",
    "arm_section",
    "claim_check",
    "estimate_rows",
    "render_report",
    "reproduce",
    "results_document",
    "render_tuned_section",
    "run_arm",
    "run_experiments",
    "run_sensing",
    "sensing_rows",
    "sensing_section",
    "table_rows",
    "tuned_section",
]

#: The two controllers compared, in table order.
CONTROLLERS: tuple[str, str] = ("proposed", "baseline")

#: The paper's claim checked on every table.
CLAIM = "proposed < baseline on every axis"

#: Said wherever the baseline appears (SPEC §5b).
BASELINE_STATEMENT = (
    'The baseline "[23]" is **our reconstruction** (SPEC §5b): the paper gives no '
    "equations for the controller of [23]; it says only that [23] has no attitude "
    "decoupling (its attitude reference Φ_0 ignores the disturbance Δ_1), no command "
    "filter, and an adaptive law instead of the disturbance observer, with the same "
    "gains and update rates. Our baseline is the adaptive sliding-mode cascade with "
    "exactly those three differences; its numbers are a finding about that "
    "reconstruction, not about the code of [23]."
)

ResultMap = dict[tuple[str, str], uamkit.Result]


@dataclass(frozen=True)
class Experiment:
    """One of the paper's RMSE tables and the scenario that reproduces it."""

    table: int
    figure: int
    scenario: str
    metric: str  # "position" (m, W) or "attitude" (rad, ZYX Euler)
    axes: tuple[str, str, str]
    unit: str
    title: str
    paper: Mapping[str, tuple[float, float, float]]


#: The paper's Tables 2–4 (its numbers; the scenario details are ours, SPEC §4/§6).
EXPERIMENTS: tuple[Experiment, ...] = (
    Experiment(
        2,
        2,
        "paper-position",
        "position",
        ("x", "y", "z"),
        "m",
        "Position control (RMSE), ideal attitude",
        {"proposed": (0.0485, 0.5385, 0.1676), "baseline": (0.1176, 0.5712, 0.1676)},
    ),
    Experiment(
        3,
        3,
        "paper-attitude-s1",
        "attitude",
        ("φ", "θ", "ψ"),
        "rad",
        "Attitude control (RMSE), first scenario: constant disturbance",
        {"proposed": (0.0422, 0.0222, 6.1043e-4), "baseline": (0.0483, 0.0286, 0.0018)},
    ),
    Experiment(
        4,
        4,
        "paper-attitude-s2",
        "attitude",
        ("φ", "θ", "ψ"),
        "rad",
        "Attitude control (RMSE), second scenario: time-varying disturbance and a step at 30 s",
        {"proposed": (0.0311, 0.0224, 0.0012), "baseline": (0.0513, 0.0470, 0.0028)},
    ),
)

#: The runs of the section "With sensing" (SPEC §10): each sensed scenario and the
#: ideal-sensing scenario it is a copy of.
SENSING: tuple[tuple[str, str], ...] = (
    ("paper-attitude-s1-mocap", "paper-attitude-s1"),
    ("paper-attitude-s2-mocap", "paper-attitude-s2"),
    ("paper-attitude-s1-gnss", "paper-attitude-s1"),
)

#: What the paper says about the f_da,1 estimates of Fig. 5 (§IV-B, text).
PAPER_ESTIMATE: Mapping[str, Mapping[str, str]] = {
    "paper-attitude-s1": {"proposed": "≈ 10 s", "baseline": "≈ 20 s"},
    "paper-attitude-s2": {
        "proposed": '"recovers more efficiently" (no number)',
        "baseline": "slower (no number)",
    },
}

#: Output files.
FIGURES: Mapping[str, str] = {
    "fig2": "fig2_position.png",
    "fig3": "fig3_attitude_s1.png",
    "fig4": "fig4_attitude_s2.png",
    "fig5": "fig5_estimates.png",
    "path3d": "path3d.png",
}

#: The short animation of scenario s1 (proposed controller) written beside the figures.
ANIMATION = "flight_s1.gif"
#: Its rendering: the 50 s run at 5x speed, 5 frames per second (51 frames, 10 s).
ANIMATION_OPTIONS: Mapping[str, Any] = {
    "fps": 5,
    "speed": 5.0,
    "size": (480, 270),
    "camera": "fixed",
}

#: The scenario definitions, as fixed by SPEC §2, §4 and §6.
SCENARIO_TEXT = """\
Common to all three (SPEC §2, §6): duration T = 50 s; position loop at 100 Hz (Δt = 0.01 s),
attitude loop and RK4 plant at 1 kHz (Δt = 0.001 s); samples logged at 100 Hz
(t = 0, 0.01, …, 50 s: 5001 rows); start at rest at X = 0, level, Ω = 0; ψ_d = 0.
Reference X_d(t) = (2 sin 0.2t, 2(1 − cos 0.2t), 1.5 − cos 0.1t) m (world frame, ENU).
Arm joints per the paper's Eq. 48 (θ1 = 0.01πt, θ2 = 0.01π(25 − t), θ3 = 0.01π(1.2t − 60));
body 1.68 kg + arm 0.22 kg = 1.9 kg, payload 1 kg grasped at t = 0; thrust through the
CoG (the paper's model, SPEC §3a). F_ext = (0.5, 0.3, −0.2) N (world) in every scenario.

- `paper-position` (Table 2, Fig. 2): ideal attitude (the attitude is set to the
  controller's reference after every step, Ω = 0; paper §IV-B); τ_ext = 0.
- `paper-attitude-s1` (Table 3, Figs. 3, 5a): full attitude dynamics;
  τ_ext = (0.25, 0.25, 0.10) N·m constant (body frame).
- `paper-attitude-s2` (Table 4, Figs. 4, 5b): full attitude dynamics;
  τ_ext(t) = (0.08 + 0.08 sin 0.5t, 0.08 cos 0.5t, 0.03 sin 0.3t) N·m plus a step of
  (0.15, 0.10, 0.05) N·m at t = 30 s (body frame).

The paper gives no reference trajectory, disturbance profiles or link masses; these are
SPEC's choices (SPEC §9.9), not the paper's.
"""


@dataclass(frozen=True)
class Row:
    """One data row of a table: our RMSE beside the paper's for one axis and controller."""

    axis: str
    controller: str
    ours: float
    paper: float

    @property
    def ratio(self) -> float:
        """ours / paper (dimensionless)."""
        return self.ours / self.paper if self.paper else math.inf


# --- running ----------------------------------------------------------------------


def _chunks(items: Sequence[Any], size: int) -> Iterable[Sequence[Any]]:
    for i in range(0, len(items), size):
        yield items[i : i + size]


def run_experiments(
    workers: int | None = None, tick: Callable[[int], object] | None = None
) -> ResultMap:
    """Runs every (scenario, controller) pair of :data:`EXPERIMENTS` with ``run_batch``.

    The pairs go to Rust in chunks of ``workers`` (default: all cores), so that each
    chunk runs in parallel and ``tick(n)`` can report progress after each chunk.
    """
    pairs = [(e.scenario, c) for e in EXPERIMENTS for c in CONTROLLERS]
    size = max(1, workers or os.cpu_count() or 1)
    results: ResultMap = {}
    for chunk in _chunks(pairs, size):
        batch = uamkit.run_batch([(uamkit.load_scenario(s), c) for s, c in chunk], workers=workers)
        for pair, result in zip(chunk, batch, strict=True):
            results[pair] = result
        if tick is not None:
            tick(len(chunk))
    return results


# --- numbers ----------------------------------------------------------------------


def table_rows(exp: Experiment, results: ResultMap) -> list[Row]:
    """The six rows of ``exp``'s table (axis-major, then controller), RMSE from ``rmse()``."""
    ours = {
        c: np.asarray(results[(exp.scenario, c)].rmse()[exp.metric], dtype=float)
        for c in CONTROLLERS
    }
    return [
        Row(axis, c, float(ours[c][i]), float(exp.paper[c][i]))
        for i, axis in enumerate(exp.axes)
        for c in CONTROLLERS
    ]


def claim_check(values: Mapping[str, Sequence[float]], axes: Sequence[str]) -> dict[str, Any]:
    """Whether ``values["proposed"][i] < values["baseline"][i]`` on every axis ``i``.

    Returns ``{"holds": bool, "failing_axes": [...], "comparisons": [...]}``.
    """
    comps = []
    for i, axis in enumerate(axes):
        p, b = float(values["proposed"][i]), float(values["baseline"][i])
        comps.append({"axis": axis, "proposed": p, "baseline": b, "holds": p < b})
    failing = [c["axis"] for c in comps if not c["holds"]]
    return {"holds": not failing, "failing_axes": failing, "comparisons": comps}


def _verdict(check: Mapping[str, Any]) -> str:
    """:func:`claim_check`'s answer in words: ``holds`` or ``does not hold (fails on φ,
    ψ)``."""
    if check["holds"]:
        return "holds"
    return f"does not hold (fails on {', '.join(check['failing_axes'])})"


def _by_controller(rows: Sequence[Row], field: str) -> dict[str, list[float]]:
    out: dict[str, list[float]] = {c: [] for c in CONTROLLERS}
    for r in rows:
        out[r.controller].append(float(getattr(r, field)))
    return out


def _step_time(t: np.ndarray, tau1: np.ndarray, tol: float) -> float | None:
    """Time (s) of the largest jump of ``tau1`` between two rows if it exceeds ``tol``."""
    if len(tau1) < 2:
        return None
    jumps = np.abs(np.diff(tau1))
    k = int(np.argmax(jumps))
    return float(t[k + 1]) if jumps[k] > tol else None


def _tail_mean(t: np.ndarray, err: np.ndarray, window: float = 10.0) -> float:
    """Mean of ``err`` over the last ``window`` seconds of the log (same unit as ``err``)."""
    return float(np.mean(err[t >= t[-1] - window]))


def estimate_rows(results: ResultMap) -> list[dict[str, Any]]:
    """Fig. 5 numbers per attitude scenario and controller, all from the runs.

    ``settling`` is the run's ``estimate_settling`` (s): the time after which
    ``|f_hat[:, 0] - tau_ext[:, 0]|`` stays within ``tolerance`` =
    ``max(0.1 mean|tau_ext[:, 0]|, 0.01)`` N·m. Where ``tau_ext,1`` has a step larger
    than the tolerance (found in the log), ``recovery`` = settling − step time (s).
    """
    rows = []
    for exp in EXPERIMENTS:
        if exp.metric != "attitude":
            continue
        for c in CONTROLLERS:
            r = results[(exp.scenario, c)]
            tau1 = np.asarray(r.tau_ext[:, 0], dtype=float)
            tol = max(0.1 * float(np.mean(np.abs(tau1))), 0.01)
            settling = r.summary().get("estimate_settling")
            settling = None if settling is None else float(settling)
            step = _step_time(np.asarray(r.t, dtype=float), tau1, tol)
            recovery = (
                settling - step
                if settling is not None and step is not None and settling >= step
                else None
            )
            rows.append(
                {
                    "scenario": exp.scenario,
                    "figure": "5a" if exp.table == 3 else "5b",
                    "controller": c,
                    "settling": settling,
                    "tolerance": tol,
                    "step_time": step,
                    "recovery": recovery,
                    "estimate_rmse_1": float(np.asarray(r.summary()["estimate_rmse"])[0]),
                    "bias_last_10s": _tail_mean(
                        np.asarray(r.t, dtype=float), np.asarray(r.f_hat[:, 0], dtype=float) - tau1
                    ),
                    "compensation_bias_last_10s": _compensation_bias(r, tau1),
                    "paper": PAPER_ESTIMATE.get(exp.scenario, {}).get(c, "—"),
                }
            )
    return rows


def _compensation_bias(r: uamkit.Result, tau1: np.ndarray) -> float | None:
    """Proposed only: mean over the last 10 s of ``f̂_1 − m Δ̂_1 − τ_ext,1`` (N·m).

    The proposed torque contains ``+ m Δ̂ − f̂`` (SPEC §5a): the moment it compensates
    is ``f̂ − m Δ̂``, shared between the DOB and the adaptive term.
    """
    if r.controller != "proposed":
        return None
    total = np.asarray(r.f_hat[:, 0], dtype=float) - np.asarray(r.mass, dtype=float) * np.asarray(
        r.delta_hat[:, 0], dtype=float
    )
    return _tail_mean(np.asarray(r.t, dtype=float), total - tau1)


def _estimate_claims(rows: Sequence[Mapping[str, Any]]) -> dict[str, dict[str, Any]]:
    """Per scenario: does the proposed estimate settle before the baseline's?

    ``holds`` is ``True``/``False``, or ``None`` when neither estimate settles during the
    run (the claim can then be neither confirmed nor refuted by settling times).
    """
    out: dict[str, dict[str, Any]] = {}
    for scen in dict.fromkeys(r["scenario"] for r in rows):
        s = {r["controller"]: r["settling"] for r in rows if r["scenario"] == scen}
        p, b = s.get("proposed"), s.get("baseline")
        holds: bool | None
        if p is None and b is None:
            holds = None
        else:
            holds = p is not None and (b is None or p < b)
        out[scen] = {"holds": holds, "proposed": p, "baseline": b}
    return out


def jsonable(value: Any) -> Any:
    """Numpy values as plain JSON (non-finite floats become null)."""
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, str | bool) or value is None:
        return value
    if hasattr(value, "tolist"):
        return jsonable(value.tolist())
    if isinstance(value, list | tuple):
        return [jsonable(v) for v in value]
    if isinstance(value, int):
        return value
    number = float(value)
    return number if math.isfinite(number) else None


def robustness(
    results: ResultMap, workers: int | None = None, tick: Callable[[int], object] | None = None
) -> dict[str, Any]:
    """The paper's table claims re-checked under :data:`uamkit.claims.VARIANTS`
    (``results`` are the SPEC runs, reused for the first variant)."""
    rmse = claims.run_variants(
        [(e.scenario, e.metric) for e in EXPERIMENTS],
        CONTROLLERS,
        workers=workers,
        tick=tick,
        skip=results,
    )
    return claims.robustness_document(rmse, [(e.table, e.scenario, e.axes) for e in EXPERIMENTS])


def results_document(
    results: ResultMap, robustness: Mapping[str, Any] | None = None
) -> dict[str, Any]:
    """Every number of the reproduction as one JSON-ready document (with the claims'
    robustness check of :func:`robustness` when given)."""
    tables = []
    for exp in EXPERIMENTS:
        rows = table_rows(exp, results)
        tables.append(
            {
                "table": exp.table,
                "figure": exp.figure,
                "scenario": exp.scenario,
                "metric": exp.metric,
                "unit": exp.unit,
                "title": exp.title,
                "rows": [
                    {
                        "axis": r.axis,
                        "controller": r.controller,
                        "ours": r.ours,
                        "paper": r.paper,
                        "ratio": r.ratio,
                    }
                    for r in rows
                ],
                "claim": CLAIM,
                "claim_ours": claim_check(_by_controller(rows, "ours"), exp.axes),
                "claim_paper": claim_check(_by_controller(rows, "paper"), exp.axes),
            }
        )
    est = estimate_rows(results)
    runs = [
        {
            "scenario": s,
            "controller": c,
            "rows": len(r.t),
            "duration": r.scenario.duration,
            "rmse": r.rmse(),
            "summary": r.summary(),
        }
        for (s, c), r in results.items()
    ]
    return cast(
        dict[str, Any],
        jsonable(
            {
                "uamkit_version": str(getattr(uamkit, "__version__", "unknown")),
                "baseline_note": "The baseline [23] is our reconstruction (SPEC §5b); the paper "
                "gives no equations for it.",
                "tables": tables,
                "estimates": est,
                "estimate_claims": _estimate_claims(est),
                "runs": runs,
                "figures": dict(FIGURES),
                **({"robustness": robustness} if robustness is not None else {}),
            }
        ),
    )


# --- report -----------------------------------------------------------------------


def fmt(value: float | None) -> str:
    """A number as printed in the report: 4 significant digits (``—`` for none)."""
    if value is None:
        return "—"
    return f"{value:.4g}"


def _fmt_time(value: float | None) -> str:
    """A time in s for prose (``never`` if it never settled)."""
    return "never" if value is None else f"{fmt(value)} s"


def _fmt_paper(value: float) -> str:
    return f"{value:.5g}"


def _claim_line(table: Mapping[str, Any]) -> str:
    ours, paper = table["claim_ours"], table["claim_paper"]
    verdict = _verdict(ours)
    comps = "; ".join(
        f"{c['axis']}: {fmt(c['proposed'])} {'<' if c['holds'] else '≥'} {fmt(c['baseline'])}"
        for c in ours["comparisons"]
    )
    in_paper = (
        "holds"
        if paper["holds"]
        else f"does not hold strictly (fails on {', '.join(paper['failing_axes'])})"
    )
    return (
        f'**Claim "{CLAIM}" (Table {table["table"]}): {verdict} in our run** ({comps}). '
        f"In the paper's own numbers it {in_paper}."
    )


def _table_section(table: Mapping[str, Any]) -> list[str]:
    unit = table["unit"]
    lines = [
        f"## Table {table['table']} — {table['title']}",
        "",
        f"Scenario `{table['scenario']}`; RMSE over all rows of "
        + (
            "`x − x_d` (world frame, m)."
            if table["metric"] == "position"
            else "`Φ − Φ_ref` (ZYX Euler angles, rad), each controller against its own "
            "reference (Φ_r proposed, Φ_0 baseline)."
        ),
        "Baseline = our reconstruction of [23] (SPEC §5b).",
        "",
        f"| axis | controller | ours ({unit}) | paper ({unit}) | ours / paper |",
        "|---|---|---|---|---|",
    ]
    for r in table["rows"]:
        lines.append(
            f"| {r['axis']} | {r['controller']} | {fmt(r['ours'])} | "
            f"{_fmt_paper(r['paper'])} | {r['ratio']:.3g} |"
        )
    fig = FIGURES[f"fig{table['figure']}"]
    lines += ["", _claim_line(table), "", f"![Fig. {table['figure']}]({fig})", ""]
    return lines


def _estimate_section(doc: Mapping[str, Any]) -> list[str]:
    lines = [
        "## Fig. 5 — estimate of f_da,1 and its convergence",
        "",
        "`settling`: the time after which |f̂_1 − τ_ext,1| stays within the tolerance "
        "max(0.1 · mean|τ_ext,1|, 0.01) N·m (our `estimate_settling`; — = never settled). "
        "`recovery`: settling minus the time of the step of τ_ext,1 found in the log. "
        "f̂ is the DOB output for the proposed controller and the adaptive lumped-moment "
        "estimate for the baseline (our reconstruction of [23], SPEC §5b).",
        "",
        "| figure | scenario | controller | settling (s) | tolerance (N·m) | step at (s) | "
        "recovery (s) | RMSE of f̂_1 − τ_ext,1 (N·m) | mean of f̂_1 − τ_ext,1 over the last "
        "10 s (N·m) | paper |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in doc["estimates"]:
        lines.append(
            f"| {r['figure']} | {r['scenario']} | {r['controller']} | {fmt(r['settling'])} | "
            f"{fmt(r['tolerance'])} | {fmt(r['step_time'])} | {fmt(r['recovery'])} | "
            f"{fmt(r['estimate_rmse_1'])} | {fmt(r['bias_last_10s'])} | {r['paper']} |"
        )
    lines.append("")
    for r in doc["estimates"]:
        if r.get("compensation_bias_last_10s") is not None:
            lines.append(
                f"The proposed controller's *total* moment compensation f̂_1 − m Δ̂_1 (its "
                f"torque holds + m Δ̂ − f̂) misses τ_ext,1 by "
                f"{fmt(r['compensation_bias_last_10s'])} N·m on average over the last 10 s "
                f"of {r['scenario']} (f̂_1 alone: {fmt(r['bias_last_10s'])} N·m); the rest "
                "of the moment the loop rejects is the arm's internal moment and feedback."
            )
            lines.append("")
    for scen, c in doc["estimate_claims"].items():
        verdict = {
            True: "holds in our run",
            False: "does not hold in our run",
            None: "undecided in our run: neither estimate settles",
        }[c["holds"]]
        lines.append(
            f'**Claim "the proposed estimate settles before the baseline\'s" '
            f"({scen}): {verdict}** (proposed settles: "
            f"{_fmt_time(c['proposed'])}, baseline: {_fmt_time(c['baseline'])})."
        )
        lines.append("")
    lines += [f"![Fig. 5]({FIGURES['fig5']})", ""]
    return lines


def _scenario_section(results: ResultMap, more: Iterable[uamkit.Result] = ()) -> list[str]:
    """Each scenario the report ran, once by name, in run order: the experiments'
    (``results``), then those of the other sections (``more``, e.g. the actuated arm's;
    a run of a name already listed is the same scenario with the overrides its section
    states)."""
    lines = ["## Scenario definitions used", "", SCENARIO_TEXT, ""]
    seen: set[str] = set()
    for r in [*results.values(), *more]:
        name = r.scenario.name
        if name in seen:
            continue
        seen.add(name)
        desc = r.scenario.description
        lines += [
            f"<details><summary><code>{name}</code>: {desc} ({len(r.t)} rows)</summary>",
            "",
            "```toml",
            r.scenario.to_toml().rstrip(),
            "```",
            "",
            "</details>",
            "",
        ]
    return lines


def render_report(
    doc: Mapping[str, Any], results: ResultMap, more: Iterable[uamkit.Result] = ()
) -> str:
    """The Markdown report of a reproduction (``doc`` from :func:`results_document`);
    ``more``: the runs of the other sections, whose scenarios the report lists too."""
    lines = [
        "# Reproduction of the paper's §IV (Tables 2–4, Figs. 2–5)",
        "",
        f"Generated by `uamkit reproduce` (uamkit {doc['uamkit_version']}). Every number "
        "labelled *ours* is computed by this run (also in `results.json`); the paper's "
        "numbers are quoted from its Tables 2–4 and text. The paper's scenario details are "
        "unknown; ours are fixed by SPEC §4/§6 (below), so the claims, not the exact "
        "numbers, are what can be compared.",
        "",
        f"> {BASELINE_STATEMENT}",
        "",
    ]
    for table in doc["tables"]:
        lines += _table_section(table)
    if doc.get("sensing"):
        lines += sensing_section(doc["sensing"])
    if doc.get("fair"):
        from uamkit.tune.fair import fair_section

        lines += fair_section(doc["fair"])
    lines += _estimate_section(doc)
    if "robustness" in doc:
        lines += claims.robustness_section(doc["robustness"])
    if doc.get("arm"):
        lines += arm_section(doc["arm"])
    lines += [
        "## 3-D path",
        "",
        "Reference and flown paths of both controllers in the first attitude scenario, "
        "with the body and the arm (frame origins o0–o4 from `uamkit.arm_points`) drawn "
        "at a few instants. Baseline = our reconstruction of [23] (SPEC §5b).",
        "",
        f"![3-D path]({FIGURES['path3d']})",
        "",
        "## Animation",
        "",
        f"[`{ANIMATION}`]({ANIMATION}): the first attitude scenario flown by the proposed "
        f"controller, {ANIMATION_OPTIONS['speed']:g}x real time at "
        f"{ANIMATION_OPTIONS['fps']} frames/s, drawn from the logged run: body and "
        "rotors, arm and payload (from `uamkit.arm_points`), reference and flown path, "
        "disturbance arrows, position and attitude errors.",
        "",
        f"![flight, scenario 1]({ANIMATION})",
        "",
    ]
    lines += _scenario_section(results, more)
    return "\n".join(lines).rstrip() + "\n"


# --- with sensing (SPEC §10) -------------------------------------------------------


SensedMap = dict[tuple[str, str], uamkit.Result | uamkit.DivergenceError]


def run_sensing() -> SensedMap:
    """Runs every (sensed scenario, controller) pair of :data:`SENSING`; a run that
    diverges is kept as its :class:`uamkit.DivergenceError` (reported, not hidden)."""
    out: SensedMap = {}
    for scen, _ in SENSING:
        for c in CONTROLLERS:
            try:
                out[(scen, c)] = uamkit.simulate(scen, c)
            except uamkit.DivergenceError as e:
                out[(scen, c)] = e
    return out


def sensing_rows(sensed: SensedMap, ideal: ResultMap) -> list[dict[str, Any]]:
    """One row per sensed run: its attitude and position RMSE (against the true state)
    beside the same controller's on the ideal-sensing twin scenario; a diverged run has
    no RMSE and the time of its divergence."""
    rows = []
    for scen, twin in SENSING:
        profile = str(uamkit.load_scenario(scen).to_dict()["sensors"]["profile"])
        for c in CONTROLLERS:
            r, base = sensed[(scen, c)], ideal[(twin, c)]
            if isinstance(r, uamkit.Result):
                att, pos, t_div, msg = r.rmse()["attitude"], r.rmse()["position"], None, None
            else:
                att, pos, t_div, msg = None, None, r.time, str(r)
            rows.append(
                {
                    "scenario": scen,
                    "ideal_scenario": twin,
                    "profile": profile,
                    "controller": c,
                    "diverged_at": t_div,
                    "diverged": msg,
                    "attitude_rmse": att,
                    "position_rmse": pos,
                    "attitude_rmse_ideal": base.rmse()["attitude"],
                    "position_rmse_ideal": base.rmse()["position"],
                }
            )
    return cast(list[dict[str, Any]], jsonable(rows))


def sensing_section(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """The report's section "With sensing": the RMSE table and the claim per scenario."""

    def triple(v: Sequence[float] | None, row: Mapping[str, Any]) -> str:
        if v is None:
            return f"diverged at t = {fmt(row['diverged_at'])} s"
        return " / ".join(fmt(x) for x in v)

    lines = [
        "## With sensing (SPEC §10)",
        "",
        "The controllers see measurements instead of the true state: a MEMS IMU "
        "(ICM-42688-P class) at 1 kHz, a Mahony attitude estimate, and motion capture "
        "(`mocap-lab`: 1 mm, 100 Hz, 5 ms) or GNSS (`gnss-imu`: 0.3 m, 10 Hz, 100 ms) for "
        "position and velocity (profiles and sources in docs/model.md, Sensing). The RMSE "
        "is against the true state, as in Tables 2–4; *ideal* is the same controller on "
        "the scenario without `[sensors]`. Baseline = our reconstruction of [23] "
        "(SPEC §5b).",
        "",
        "| scenario | profile | controller | attitude φ / θ / ψ (rad) | ideal sensing (rad) "
        "| position x / y / z (m) | ideal sensing (m) |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['scenario']} | {r['profile']} | {r['controller']} | "
            f"{triple(r['attitude_rmse'], r)} | {triple(r['attitude_rmse_ideal'], r)} | "
            f"{triple(r['position_rmse'], r)} | {triple(r['position_rmse_ideal'], r)} |"
        )
    lines.append("")
    for scen, _ in SENSING:
        mine = [r for r in rows if r["scenario"] == scen]
        diverged = [r["controller"] for r in mine if r["attitude_rmse"] is None]
        if diverged:
            verdict = f"undecided: {' and '.join(diverged)} diverged"
        else:
            values = {r["controller"]: r["attitude_rmse"] for r in mine}
            verdict = _verdict(claim_check(values, ("φ", "θ", "ψ")))
        lines.append(f'**Claim "{CLAIM}" on the attitude with sensing ({scen}): {verdict}.**')
        lines.append("")
    return lines


# --- prescribed vs actuated arm (SPEC §11) ------------------------------------------


@dataclass(frozen=True)
class ArmCase:
    """A torque-actuated scenario and its prescribed twin: the same flight with the
    joints following their reference exactly (``twin`` with ``twin_overrides``)."""

    key: str
    actuated: str
    twin: str
    twin_overrides: Mapping[str, Any]


#: The runs of the section "Prescribed vs actuated arm". The actuated plant has thrust
#: at O (through-cog is refused with a torque-actuated arm), so s1's twin is
#: ``paper-attitude-s1`` with thrust at O (the claims' exact-plant variant), not
#: Table 3's run.
ARM_CASES: tuple[ArmCase, ...] = (
    ArmCase(
        "s1",
        "paper-attitude-s1-actuated",
        "paper-attitude-s1",
        {"plant.thrust_line": "at-body-origin"},
    ),
    ArmCase("hover-reach", "hover-reach", "hover-reach", {"arm.actuation": "prescribed"}),
)

#: The section's figure: joint torques of ``hover-reach`` (proposed controller).
ARM_FIGURE = "arm_hover_reach.png"

#: The two arms compared, in table order.
ARMS: tuple[str, str] = ("prescribed", "actuated")

ArmMap = dict[tuple[str, str, str], uamkit.Result]  # (case, arm, controller)


def _arm_scenario(case: ArmCase, arm: str, controller: str) -> uamkit.Scenario:
    if arm == "actuated":
        return uamkit.load_scenario(case.actuated).with_controller(controller)
    return with_overrides(uamkit.load_scenario(case.twin), case.twin_overrides, controller)


def run_arm(workers: int | None = None) -> ArmMap:
    """Runs every (case, arm, controller) of :data:`ARM_CASES` in one ``run_batch``."""
    keys = [(case.key, arm, c) for case in ARM_CASES for arm in ARMS for c in CONTROLLERS]
    cases = {case.key: case for case in ARM_CASES}
    scs = [_arm_scenario(cases[k], arm, c) for k, arm, c in keys]
    return dict(zip(keys, uamkit.run_batch(scs, workers=workers), strict=True))


def arm_rows(arm: ArmMap) -> list[dict[str, Any]]:
    """One row per run of :func:`run_arm`, every number from its summary: attitude and
    position RMSE (rad, m), the largest position error per axis (m), joint RMSE (rad),
    peak applied joint torque (N·m), the fractions of inner steps with a joint drive and
    with a rotor saturated (``None`` for the joint metrics of a prescribed arm)."""
    rows = []
    for (key, which, c), r in arm.items():
        sm = r.summary()
        rows.append(
            {
                "case": key,
                "scenario": r.scenario.name,
                "arm": which,
                "controller": c,
                "attitude_rmse": sm["attitude_rmse"],
                "position_rmse": sm["position_rmse"],
                "position_max": sm["position_max"],
                "joint_rmse": sm["joint_rmse"],
                "joint_torque_peak": sm["joint_torque_peak"],
                "joint_saturation_fraction": sm["joint_saturation_fraction"],
                "saturation_fraction": sm["saturation_fraction"],
            }
        )
    return cast(list[dict[str, Any]], jsonable(rows))


def _triple(v: Sequence[float]) -> str:
    return " / ".join(fmt(x) for x in v)


def _fraction(v: float | None) -> str:
    return "—" if v is None else f"{100.0 * v:.2f} %"


def arm_section(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """The report's section "Prescribed vs actuated arm" (Markdown lines)."""
    lines = [
        "## Prescribed vs actuated arm (SPEC §11)",
        "",
        "*Prescribed*: the joints follow their reference exactly, as if the servos were "
        "infinitely strong (the paper's idealisation, SPEC §2). *Actuated*: the joints are "
        "driven by the default servos (torque limit τ_max, armature and friction per "
        "docs/model.md) under the joint-PD arm controller with gravity compensation, "
        "the same joint motion as its reference. Both with thrust at O, the actuated "
        "plant's thrust line, so the s1 twin is `paper-attitude-s1` with "
        '`plant.thrust_line = "at-body-origin"`, not Table 3\'s run. — = not defined '
        "for a prescribed arm. Baseline = our reconstruction of [23] (SPEC §5b): how it "
        "copes with the servos is a finding about that reconstruction, not about [23].",
        "",
        "### `paper-attitude-s1-actuated` beside its prescribed twin",
        "",
        "| controller | arm | attitude RMSE φ / θ / ψ (rad) | position RMSE x / y / z (m) "
        "| joint RMSE (rad) | peak joint torque (N·m) | joint saturation |",
        "|---|---|---|---|---:|---:|---:|",
    ]
    s1 = [r for r in rows if r["case"] == "s1"]
    for r in s1:
        lines.append(
            f"| {r['controller']} | {r['arm']} | {_triple(r['attitude_rmse'])} | "
            f"{_triple(r['position_rmse'])} | {fmt(r['joint_rmse'])} | "
            f"{fmt(r['joint_torque_peak'])} | {_fraction(r['joint_saturation_fraction'])} |"
        )
    lines.append("")
    for which in ARMS:
        values = {r["controller"]: r["attitude_rmse"] for r in s1 if r["arm"] == which}
        verdict = _verdict(claim_check(values, ("φ", "θ", "ψ")))
        lines += [f'**Claim "{CLAIM}" on the attitude, {which} arm: {verdict}.**', ""]
    lines += [
        "### `hover-reach`: the arm reaches out with the 1 kg payload and back in 0.15 s",
        "",
        "| controller | arm | largest position error x / y / z (m) | joint RMSE (rad) "
        "| peak joint torque (N·m) | joint saturation | rotor saturation |",
        "|---|---|---|---:|---:|---:|---:|",
    ]
    for r in (r for r in rows if r["case"] == "hover-reach"):
        lines.append(
            f"| {r['controller']} | {r['arm']} | {_triple(r['position_max'])} | "
            f"{fmt(r['joint_rmse'])} | {fmt(r['joint_torque_peak'])} | "
            f"{_fraction(r['joint_saturation_fraction'])} | "
            f"{_fraction(r['saturation_fraction'])} |"
        )
    lines += [
        "",
        "Saturation: the fraction of the inner steps with a joint drive (|τ_cmd| > τ_max) "
        "or a rotor at its thrust limit. The figure shows the proposed controller's "
        "actuated run: the arm controller's command against the applied torque and the "
        "±τ_max band.",
        "",
        f"![joint torques, hover-reach]({ARM_FIGURE})",
        "",
    ]
    return lines


def _joint_torque_max(sc: uamkit.Scenario) -> list[float]:
    """τ_max (N·m) per joint of ``sc``: its ``arm.drive.torque_max`` or the schema's
    default (one number for every joint, or one per joint)."""
    d = sc.to_dict()["arm"]
    n = sum(bool(row["joint"]) for row in d["dh"])
    value = d.get("drive", {}).get("torque_max")
    if value is None:
        schema = uamkit.scenario_schema()
        value = schema["$defs"]["DriveConfig"]["properties"]["torque_max"]["default"]
    return [float(v) for v in value] if isinstance(value, list) else [float(value)] * n


def _arm_figure(arm: ArmMap) -> Any:
    r = arm[("hover-reach", "actuated", "proposed")]
    return plots.joint_torque_figure(
        r,
        _joint_torque_max(r.scenario),
        title="Joint torques of hover-reach (proposed controller): command, applied, ±τ_max",
    )


# --- figures and the whole run -----------------------------------------------------


def _figures(results: ResultMap) -> dict[str, Callable[[], Any]]:
    """Figure builders, keyed by :data:`FIGURES` keys (built lazily, one at a time)."""

    def pair(scen: str) -> list[uamkit.Result]:
        return [results[(scen, c)] for c in CONTROLLERS]

    return {
        "fig2": lambda: plots.position_figure(
            pair("paper-position"), title="Fig. 2 — position tracking (ideal attitude)"
        ),
        "fig3": lambda: plots.attitude_figure(
            pair("paper-attitude-s1"), title="Fig. 3 — attitude tracking, first scenario"
        ),
        "fig4": lambda: plots.attitude_figure(
            pair("paper-attitude-s2"), title="Fig. 4 — attitude tracking, second scenario"
        ),
        "fig5": lambda: plots.estimate_figure(
            {
                "(a) first scenario (constant τ_ext)": pair("paper-attitude-s1"),
                "(b) second scenario (time-varying τ_ext, step at 30 s)": pair("paper-attitude-s2"),
            },
            title="Fig. 5 — estimate of f_da,1 by two controllers in two scenarios",
        ),
        "path3d": lambda: plots.path3d_figure(
            pair("paper-attitude-s1"), title="3-D path and arm — first attitude scenario"
        ),
    }


def reproduce(
    out_dir: str | Path,
    progress: bool = False,
    workers: int | None = None,
    tuned: Mapping[str, int] | None = None,
) -> Path:
    """Runs all paper experiments and writes figures, the s1 animation
    (:data:`ANIMATION`), ``results.json`` and ``report.md``.

    ``out_dir`` is a result folder (:func:`uamkit.output.staged_folder`, kind
    ``"reproduce"``): everything is written into a staging sibling and swapped in with
    its manifest at the end, so an interrupted or failed reproduction leaves the previous
    result intact and no partial files. ``progress`` shows a tqdm bar on stderr.
    ``workers``: parallel simulations (default: all cores). ``tuned``: also the tuned
    section (:func:`tuned_section`, its ``trials``/``samples``/``validate``/``seed``
    keywords), in the same folder. Returns ``out_dir`` as a :class:`~pathlib.Path`.
    """
    final = Path(out_dir)
    with staged_folder(final, kind="reproduce") as out:
        _reproduce_into(out, progress, workers)
        if tuned is not None:
            tuned_section(out, workers=workers, **tuned)
    return final


def _reproduce_into(out: Path, progress: bool, workers: int | None) -> None:
    """The body of :func:`reproduce`, writing into the (staging) folder ``out``."""
    n_runs = len(CONTROLLERS) * sum(
        v.applies(e.scenario) for v in claims.VARIANTS for e in EXPERIMENTS
    )
    n_runs += len(SENSING) * len(CONTROLLERS)
    n_runs += len(ARM_CASES) * len(ARMS) * len(CONTROLLERS)
    with progress_bar(n_runs + len(FIGURES) + 5, "reproduce", "step", progress, leave=True) as bar:
        bar.set_postfix_str("simulating")
        results = run_experiments(workers=workers, tick=bar.update)
        bar.set_postfix_str("robustness of the claims")
        checked = robustness(results, workers=workers, tick=bar.update)
        bar.set_postfix_str("with sensing")
        sensed = run_sensing()
        bar.update(len(sensed))
        bar.set_postfix_str("prescribed vs actuated arm")
        arm = run_arm(workers)
        bar.update(len(arm))
        bar.set_postfix_str("fairly tuned, with sensing")
        from uamkit.tune.fair import fair_document

        fair = fair_document(workers)
        bar.update()
        for key, build in _figures(results).items():
            bar.set_postfix_str(FIGURES[key])
            plots.save(build(), out / FIGURES[key])
            bar.update()
        bar.set_postfix_str(ARM_FIGURE)
        plots.save(_arm_figure(arm), out / ARM_FIGURE)
        bar.update()
        from uamkit.animate import Options, render

        bar.set_postfix_str(ANIMATION)
        opts = Options(**ANIMATION_OPTIONS)
        render(results[("paper-attitude-s1", "proposed")], out / ANIMATION, opts)
        bar.update()
        doc = results_document(results, checked)
        doc["sensing"] = sensing_rows(sensed, results)
        doc["arm"] = arm_rows(arm)
        doc["fair"] = jsonable(fair)
        write_atomic(out / "results.json", json.dumps(doc, indent=2, allow_nan=False) + "\n")
        bar.update()
        write_atomic(out / "report.md", render_report(doc, results, arm.values()))
        bar.update()


# --- tuned comparison (uamkit reproduce --tuned) ----------------------------------

#: The tuning campaign of the tuned section: the first attitude scenario with the payload
#: and the roll/pitch disturbance torques varied (as the shipped `paper-s1-payload`).
TUNED_CAMPAIGN: dict[str, Any] = {
    "name": "paper-s1-tuning",
    "scenario": "paper-attitude-s1",
    "controllers": list(CONTROLLERS),
    "samples": 16,
    "seed": 2024,
    "vary": {
        "payload.mass": {"distribution": "uniform", "low": 0.0, "high": 1.5},
        "disturbance.torque.value[0]": {"distribution": "uniform", "low": 0.0, "high": 0.4},
        "disturbance.torque.value[1]": {"distribution": "uniform", "low": 0.0, "high": 0.4},
    },
}

#: The objective of both tunings: mean over the samples of the largest attitude RMSE axis.
TUNED_OBJECTIVE: dict[str, Any] = {"metric": "attitude_rmse", "statistic": "mean"}


def tuned_section(
    out_dir: str | Path,
    trials: int = 50,
    samples: int = 16,
    validate: int = 16,
    seed: int = 0,
    workers: int | None = None,
) -> dict[str, Any]:
    """Tunes the proposed controller and the baseline with the same budget (``trials`` on
    ``samples`` samples of :data:`TUNED_CAMPAIGN`, objective :data:`TUNED_OBJECTIVE`,
    TPE with ``seed``), re-runs the three paper experiments with the tuned gains, and
    appends a section to ``out_dir/report.md``; the tuning folders are
    ``out_dir/tuned-proposed`` and ``out_dir/tuned-baseline``, the numbers
    ``out_dir/tuned.json``. Returns that document."""
    from uamkit import tune

    out = Path(out_dir)
    # The same for both controllers (recorded in tuned.json).
    budget: dict[str, Any] = {
        "trials": trials,
        "samples": samples,
        "validate": validate,
        "seed": seed,
    }
    tuned: dict[str, tune.TuneResult] = {}
    for c in CONTROLLERS:
        tuned[c] = tune.tune(
            c,
            campaign=TUNED_CAMPAIGN,
            objective=TUNED_OBJECTIVE,
            out=out / f"tuned-{c}",
            **budget,
            workers=workers,
            resume=True,
        )
    items = [
        (e.scenario, c, {f"controller.{k}": v for k, v in tuned[c].best_gains.items()})
        for e in EXPERIMENTS
        for c in CONTROLLERS
    ]
    runs = uamkit.run_batch([(uamkit.load_scenario(s), c, o) for s, c, o in items], workers=workers)
    results: ResultMap = {(s, c): r for (s, c, _), r in zip(items, runs, strict=True)}
    tables = []
    for exp in EXPERIMENTS:
        rows = table_rows(exp, results)
        values = _by_controller(rows, "ours")
        tables.append(
            {"scenario": exp.scenario, "metric": exp.metric, "axes": list(exp.axes),
             "tuned": values, "claim": claim_check(values, exp.axes)}
        )  # fmt: skip
    doc: dict[str, Any] = {
        "budget": budget,
        "campaign": TUNED_CAMPAIGN["name"],
        "objective": TUNED_OBJECTIVE,
        "controllers": {
            c: {
                "tuning": {"defaults": r.defaults.value, "best": r.best.value},
                "validation": {
                    "defaults": r.validation_defaults.value,
                    "best": r.validation_best.value,
                },
                "best_toml": (r.report / "best.toml").read_text(encoding="utf-8"),
            }
            for c, r in tuned.items()
        },
        "tables": tables,
    }
    write_atomic(out / "tuned.json", json.dumps(jsonable(doc), indent=2) + "\n")
    report = out / "report.md"
    old = report.read_text(encoding="utf-8") if report.exists() else ""
    write_atomic(report, old.rstrip() + "\n\n" + render_tuned_section(doc))
    return doc


def render_tuned_section(doc: Mapping[str, Any]) -> str:
    """The Markdown of the tuned section (``doc`` from :func:`tuned_section`)."""
    b = doc["budget"]
    lines = [
        "## Tuned comparison (`uamkit reproduce --tuned`)",
        "",
        f"Both controllers tuned with the same budget: {b['trials']} TPE trials (seed "
        f"{b['seed']}, trial 0 = the paper's gains) on the same {b['samples']} samples of "
        f"`{doc['campaign']}` (scenario 1, payload 0–1.5 kg, roll/pitch torque 0–0.4 N·m), "
        f"objective: {doc['objective']['statistic']} of the largest attitude RMSE axis "
        f"(rad); validated on {b['validate']} fresh samples. Baseline = our "
        "reconstruction of [23] (SPEC §5b).",
        "",
        "| controller | tuning: paper gains | tuning: tuned | validation: paper gains | "
        "validation: tuned |",
        "|---|---|---|---|---|",
    ]
    for c, v in doc["controllers"].items():
        lines.append(
            f"| {c} | {fmt(v['tuning']['defaults'])} | {fmt(v['tuning']['best'])} | "
            f"{fmt(v['validation']['defaults'])} | {fmt(v['validation']['best'])} |"
        )
    lines += ["", "The paper's experiments re-run with the tuned gains (RMSE):", ""]
    for t in doc["tables"]:
        verdict = _verdict(t["claim"])
        lines += [f'`{t["scenario"]}` ({t["metric"]}): claim "{CLAIM}" {verdict}.', ""]
        lines += ["| axis | proposed (tuned) | baseline (tuned) |", "|---|---|---|"]
        for i, axis in enumerate(t["axes"]):
            lines.append(
                f"| {axis} | {fmt(t['tuned']['proposed'][i])} | {fmt(t['tuned']['baseline'][i])} |"
            )
        lines.append("")
    for c, v in doc["controllers"].items():
        lines += [f"Tuned gains of {c}:", "", "```toml", v["best_toml"].rstrip(), "```", ""]
    return "\n".join(lines)
