"""The outputs of a tuning run, written as one staged folder ``DIR/report/``.

- ``best.toml``: the best gains as a ``[controller]`` table usable in a scenario (a
  Python class's as a ``[gains]`` table of keyword arguments);
- ``convergence.png``: every trial's objective and the best so far;
- ``importance.csv``: optuna's fANOVA importance of each parameter (a random forest
  fitted to the trials, the variance each parameter explains; seeded);
- ``trials.csv``: every finished trial;
- ``result.json`` and ``report.md``: the tuning objective of the defaults and of the
  best, and both **validated** on fresh samples (another seed), side by side, so
  over-fitting to the tuning samples is visible.
"""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import optuna

from uamkit import _core, style
from uamkit.output import staged_folder
from uamkit.runs.overrides import ARM_GAIN_PREFIX
from uamkit.tune.space import Param

__all__ = ["best_toml", "importances", "write_report"]


def _literal(value: Any) -> str:
    return _core.to_toml_literal(value)


def grouped(gains: Mapping[str, Any], space: Sequence[Param]) -> dict[str, Any]:
    """Per-axis parameters folded back into vectors (``lambda[0..2]`` → ``lambda``)."""
    out: dict[str, Any] = {}
    for p in space:
        if p.name == p.gain:
            out[p.gain] = gains[p.name]
        else:
            out.setdefault(p.gain, []).append(gains[p.name])
    return out


def best_toml(
    controller: str | type,
    gains: Mapping[str, Any],
    space: Sequence[Param],
    header: str,
    arm: str | None = None,
) -> str:
    """The TOML fragment of ``gains``: a ``[controller]`` table (``type`` and the tuned
    gains) for a native controller, a ``[gains]`` table for a Python class; the tuned
    arm gains (``arm.controller.*``) as an ``[arm.controller]`` table with the arm
    controller ``arm``'s type."""
    lines = [f"# {line}" for line in header.splitlines()]
    values = grouped(gains, space)
    flight = {k: v for k, v in values.items() if not k.startswith(ARM_GAIN_PREFIX)}
    if flight:
        if isinstance(controller, str):
            lines += ["[controller]", f"type = {_literal(controller)}"]
        else:
            lines += ["[gains]"]
        lines += [f"{name} = {_literal(value)}" for name, value in flight.items()]
    arm_values = {k: v for k, v in values.items() if k.startswith(ARM_GAIN_PREFIX)}
    if arm_values:
        if flight:
            lines.append("")
        lines += ["[arm.controller]", f"type = {_literal(arm)}"]
        for name, value in arm_values.items():
            lines.append(f"{name[len(ARM_GAIN_PREFIX) :]} = {_literal(value)}")
    return "\n".join(lines) + "\n"


def importances(study: optuna.Study, seed: int) -> dict[str, float] | str:
    """fANOVA importances (sum 1), or why they are not available."""
    from optuna.importance import FanovaImportanceEvaluator, get_param_importances

    complete = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    finite = [t for t in complete if t.value is not None and math.isfinite(t.value)]
    if len(finite) < 2:
        return "needs at least 2 finished trials"
    try:
        with warnings.catch_warnings():  # a parameter without variance: NaN, refused below
            warnings.simplefilter("ignore", RuntimeWarning)
            out = get_param_importances(study, evaluator=FanovaImportanceEvaluator(seed=seed))
    except (ImportError, RuntimeError, ValueError) as exc:  # scikit-learn missing, …
        return " ".join(str(exc).split())
    values = {k: float(v) for k, v in out.items()}
    if not all(math.isfinite(v) for v in values.values()):
        return "fANOVA found no variance to explain"
    return values


def _convergence_png(path: Path, values: Sequence[float], default: float | None) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    v = np.asarray(values, dtype=np.float64)
    finite = np.where(np.isfinite(v), v, np.nan)
    best = np.fmin.accumulate(np.where(np.isfinite(v), v, np.inf))
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    ax.plot(
        np.arange(len(v)),
        finite,
        **style.TUNE_TRIAL,
        label="trial",
    )
    ax.step(np.arange(len(v)), best, where="post", label="best so far")
    if default is not None:
        ax.axhline(
            default,
            **style.TUNE_DEFAULTS,
            label="defaults (trial 0)",
        )
    ax.set_xlabel("trial")
    ax.set_ylabel("objective")
    shown = finite[np.isfinite(finite)]
    log = bool(shown.size) and bool(np.all(shown > 0))
    if log:
        ax.set_yscale("log")
    if shown.size and shown.min() == shown.max():  # one value: limits around it, no 0-height axis
        v0 = float(shown[0])
        ax.set_ylim(*((v0 / 2, v0 * 2) if log else (v0 - 1, v0 + 1)))
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _fmt(x: float | None) -> str:
    return "—" if x is None or not math.isfinite(x) else f"{x:.6g}"


def render_markdown(doc: Mapping[str, Any]) -> str:
    """``report.md`` from ``result.json``'s document."""
    t, v = doc["tuning"], doc["validation"]
    obj = doc["objective"]
    lines = [
        f"# Tuning {doc['controller']}",
        "",
        f"{doc['trials']} trials ({doc['sampler']}, seed {doc['seed']}) on {t['samples']} "
        f"samples of `{doc['campaign']}`; objective: {obj['statistic']} of "
        f"`{obj['metric']}` (failed run scores {obj['divergence']}; effort "
        f"{obj['effort']}·torque_rms + {obj['effort_thrust']}·thrust_rms; saturation "
        f"{obj['saturation']}·max(0, torque_rms − {obj['torque_limit']})).",
        "",
        f"| gains | tuning objective ({t['samples']} samples, seed {t['seed']}) | failed | "
        f"validation objective ({v['samples']} fresh samples, seed {v['seed']}) | failed |",
        "|---|---|---|---|---|",
    ]
    for key in ("defaults", "best"):
        lines.append(
            f"| {key} | {_fmt(t[key]['value'])} | {t[key]['failed']} | "
            f"{_fmt(v[key]['value'])} | {v[key]['failed']} |"
        )
    lines += ["", f"Best trial: #{doc['best_trial']}. Gains (`best.toml`):", "", "```toml"]
    lines += [doc["best_toml"].rstrip(), "```", "", "## Parameter importance (fANOVA)", ""]
    imp = doc["importance"]
    if isinstance(imp, str):
        lines.append(f"Not available: {imp}.")
    else:
        lines += ["| parameter | importance |", "|---|---|"]
        lines += [f"| `{k}` | {val:.3f} |" for k, val in imp.items()]
    lines += ["", "![convergence](convergence.png)", ""]
    return "\n".join(lines)


def write_report(
    folder: Path, doc: Mapping[str, Any], trial_rows: Sequence[Mapping[str, Any]]
) -> Path:
    """Writes ``folder/report`` (staged: the previous report stays until this one is
    complete) and returns it."""
    out = folder / "report"
    with staged_folder(out, kind="tune-report") as tmp:
        (tmp / "best.toml").write_text(doc["best_toml"], encoding="utf-8")
        (tmp / "result.json").write_text(
            json.dumps(doc, indent=2, allow_nan=False, default=str) + "\n", encoding="utf-8"
        )
        (tmp / "report.md").write_text(render_markdown(doc), encoding="utf-8")
        imp = doc["importance"]
        rows = ["parameter,importance"]
        if isinstance(imp, dict):
            rows += [f"{k},{val!r}" for k, val in imp.items()]
        (tmp / "importance.csv").write_text("\n".join(rows) + "\n", encoding="utf-8")
        keys = list(trial_rows[0]) if trial_rows else ["trial"]
        lines = [",".join(keys)]
        lines += [",".join(str(r[k]) for k in keys) for r in trial_rows]
        (tmp / "trials.csv").write_text("\n".join(lines) + "\n", encoding="utf-8")
        _convergence_png(
            tmp / "convergence.png",
            [float(r["value"]) for r in trial_rows],
            doc["tuning"]["defaults"]["value"],
        )
    return out
