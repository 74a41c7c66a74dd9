"""The report of a campaign folder: ``DIR/report/`` with ``report.md``, ``report.json``
and figures, written as one staged folder (:func:`uamkit.output.staged_folder`: the old
report stays until the new one is complete).

What it holds, per controller (label):

- the **success rate** with its 95 % **Wilson** score interval; a run succeeds when it
  finished (no divergence, no controller failure) and meets every success criterion
  (``metric <= max``; a metric that is NaN, e.g. never settled, fails);
- the **ranking** of the controllers by the campaign's primary metric
  (``report.primary``, :mod:`uamkit.study.ranking`): the mean over the samples on which
  every controller finished, lowest first, each controller's paired difference to the
  first with a seeded 95 % bootstrap interval, and the own-reference attitude metrics
  beside it, with a footnote saying why they do not rank;
- the **distribution** of each report metric over the samples that finished: median,
  95th percentile, maximum; box plots over violins (``metrics-box.png``) and the ECDFs
  (``metrics-ecdf.png``);
- **paired differences** against the reference controller: per sample, controller minus
  reference, over the samples where both finished; the mean with a seeded 95 %
  percentile bootstrap interval; and the same for success (1/0 per sample);
- the **worst samples**: failures first, then the largest value of the primary metric,
  with their parameters
  and the ``uamkit run`` command that re-runs each exactly;
- a **sensitivity table**, per varied field and controller: Spearman's rank correlation
  of the field with failure (1 failed, 0 succeeded) and with the primary metric, and the
  difference of the field's mean on failing and on succeeding samples with a seeded 95 %
  bootstrap interval (an interval that excludes 0 says the field drives failure); for a
  field of strings, the failure rate per value.

``animate_worst`` re-simulates the worst sample (the one re-run command's scenario) and
renders its flight as ``worst.gif`` (small and short: 480×270 px, about 60 frames).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

import uamkit
from uamkit import style
from uamkit.output import staged_folder
from uamkit.runs.metrics import metric_unit, metric_values
from uamkit.study.execution import rerun_command, sample_scenario, shell_command
from uamkit.study.ranking import own_reference, rank
from uamkit.study.spec import Campaign, parse
from uamkit.study.stats import bootstrap_mean, bootstrap_mean_difference, spearman, wilson
from uamkit.study.storage import REPORT, read_rows

__all__ = ["analyse", "success_mask", "write_report"]

FloatArray = NDArray[np.float64]


def success_mask(campaign: Campaign, cols: Mapping[str, NDArray[Any]]) -> NDArray[np.bool_]:
    """Per row: finished without an error and meets every success criterion."""
    ok = np.array([e is None for e in cols["error_type"]], dtype=bool)
    for crit in campaign.success:
        v = metric_values(cols, crit.metric)
        with np.errstate(invalid="ignore"):
            ok &= np.isfinite(v) & (v <= crit.max)
    return ok


def _by_sample(
    cols: Mapping[str, NDArray[Any]], label: str, values: NDArray[Any]
) -> dict[int, Any]:
    mask = cols["controller"] == label
    return dict(zip(cols["sample"][mask].tolist(), values[mask].tolist(), strict=True))


def _f(x: float) -> float | None:
    return None if not math.isfinite(x) else float(x)


def analyse(campaign: Campaign, cols: Mapping[str, NDArray[Any]]) -> dict[str, Any]:
    """Every number of the report, as a JSON-able dict (``report.json``)."""
    labels = campaign.labels
    success = success_mask(campaign, cols)
    failed = np.array([e is not None for e in cols["error_type"]], dtype=bool)
    primary = campaign.primary
    out: dict[str, Any] = {
        "campaign": campaign.name,
        "reference": campaign.reference,
        "primary_metric": primary,
        "criteria": [{"metric": c.metric, "max": c.max} for c in campaign.success],
        "interval": "Wilson score, 95 %",
        "bootstrap": {"resamples": campaign.bootstrap, "seed": campaign.seed, "level": 0.95},
        "controllers": {},
        "paired": {},
        "worst": [],
        "sensitivity": [],
        "ranking": rank(campaign, cols),
    }
    for label in labels:
        mask = cols["controller"] == label
        n = int(mask.sum())
        k = int(success[mask].sum())
        p, lo, hi = wilson(k, n)
        dist: dict[str, Any] = {}
        for m in campaign.metrics:
            v = metric_values(cols, m)[mask]
            v = v[np.isfinite(v)]
            dist[m] = {
                "finite": int(v.size),
                "median": _f(float(np.median(v))) if v.size else None,
                "p95": _f(float(np.percentile(v, 95))) if v.size else None,
                "max": _f(float(v.max())) if v.size else None,
            }
        out["controllers"][label] = {
            "runs": n,
            "failed": int(failed[mask].sum()),
            "successes": k,
            "success_rate": _f(p),
            "success_ci": [_f(lo), _f(hi)],
            "metrics": dist,
        }
    ref = campaign.reference
    for label in labels:
        if label == ref:
            continue
        entry: dict[str, Any] = {}
        for m in [*campaign.metrics, "success"]:
            values = success.astype(np.float64) if m == "success" else metric_values(cols, m)
            a, b = _by_sample(cols, label, values), _by_sample(cols, ref, values)
            common = sorted(set(a) & set(b))
            d = np.array([a[s] - b[s] for s in common], dtype=np.float64)
            d = d[np.isfinite(d)]
            mean, lo, hi = bootstrap_mean(d, resamples=campaign.bootstrap, seed=campaign.seed)
            entry[m] = {"pairs": int(d.size), "mean": _f(mean), "ci": [_f(lo), _f(hi)]}
        out["paired"][label] = entry
    out["worst"] = _worst(campaign, cols, success, failed, primary)
    out["sensitivity"] = _sensitivity(campaign, cols, success, primary)
    return out


def _worst(
    campaign: Campaign,
    cols: Mapping[str, NDArray[Any]],
    success: NDArray[np.bool_],
    failed: NDArray[np.bool_],
    primary: str,
) -> list[dict[str, Any]]:
    value = metric_values(cols, primary)
    ranked = np.where(np.isfinite(value), value, np.inf)
    # failures first, then unsuccessful, then by the primary metric, descending
    order = np.lexsort((-ranked, success, ~failed))
    by_label = {c.label: c for c in campaign.controllers}
    rows = []
    for i in order[: campaign.worst]:
        params = [
            cols[k][i].item() if hasattr(cols[k][i], "item") else cols[k][i] for k in campaign.keys
        ]
        ctrl = by_label[str(cols["controller"][i])]
        rows.append(
            {
                "sample": int(cols["sample"][i]),
                "controller": ctrl.label,
                "params": dict(zip(campaign.keys, params, strict=True)),
                primary: _f(float(value[i])),
                "success": bool(success[i]),
                "error": cols["error"][i],
                "command": shell_command(rerun_command(campaign, ctrl, params)),
            }
        )
    return rows


def _sensitivity(
    campaign: Campaign,
    cols: Mapping[str, NDArray[Any]],
    success: NDArray[np.bool_],
    primary: str,
) -> list[dict[str, Any]]:
    rows = []
    value = metric_values(cols, primary)
    for key in campaign.keys:
        col = cols[key]
        for label in campaign.labels:
            mask = cols["controller"] == label
            fail = ~success[mask]
            entry: dict[str, Any] = {
                "field": key,
                "controller": label,
                "failures": int(fail.sum()),
                "runs": int(mask.sum()),
            }
            if col.dtype == object:
                vals = col[mask]
                entry["failure_rate_by_value"] = {
                    str(v): [int((fail & (vals == v)).sum()), int((vals == v).sum())]
                    for v in sorted(set(vals.tolist()))
                }
            else:
                x = col[mask].astype(np.float64)
                y = value[mask]
                fin = np.isfinite(y)
                entry["rho_failure"] = _f(spearman(x, fail.astype(np.float64)))
                entry["rho_metric"] = _f(spearman(x[fin], y[fin]))
                diff, lo, hi = bootstrap_mean_difference(
                    x[fail], x[~fail], resamples=campaign.bootstrap, seed=campaign.seed
                )
                entry["mean_difference"] = {"mean": _f(diff), "ci": [_f(lo), _f(hi)]}
            rows.append(entry)
    return rows


# --- figures and Markdown ---------------------------------------------------------------


def _figures(campaign: Campaign, cols: Mapping[str, NDArray[Any]], out: Path) -> list[str]:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from uamkit.plots import save

    n = len(campaign.metrics)
    labels = campaign.labels
    size = (style.CAMPAIGN_PANEL_WIDTH * n, style.CAMPAIGN_HEIGHT)  # in
    box = Figure(figsize=size, **style.FIGURE_LAYOUT)
    FigureCanvasAgg(box)
    ecdf = Figure(figsize=size, **style.FIGURE_LAYOUT)
    FigureCanvasAgg(ecdf)
    for j, m in enumerate(campaign.metrics):
        unit = metric_unit(m)
        values = metric_values(cols, m)
        data = []
        for label in labels:
            v = values[cols["controller"] == label]
            data.append(np.sort(v[np.isfinite(v)]))
        ax = box.add_subplot(1, n, j + 1)
        filled = [(k + 1, d) for k, d in enumerate(data) if d.size > 1 and d[0] != d[-1]]
        if filled:  # the distribution's shape behind the box
            ax.violinplot([d for _, d in filled], [p for p, _ in filled], **style.CAMPAIGN_VIOLIN)
        ax.boxplot([d if d.size else [np.nan] for d in data])
        ax.set_xticks(range(1, len(labels) + 1), labels)
        ax.set_title(m)
        ax.set_ylabel(f"{m} ({unit})" if unit else m)
        ax.tick_params(**style.CAMPAIGN_XTICKS)
        ax2 = ecdf.add_subplot(1, n, j + 1)
        for label, d in zip(labels, data, strict=True):
            if d.size:
                ax2.step(d, np.arange(1, d.size + 1) / d.size, where="post", label=label)
        ax2.set_xlabel(f"{m} ({unit})" if unit else m)
        ax2.set_ylabel("fraction of samples ≤ x")
        for crit in campaign.success:
            if crit.metric == m:
                ax2.axvline(crit.max, label="success bound", **style.CAMPAIGN_BOUND)
        if ax2.get_legend_handles_labels()[0]:
            ax2.legend(**style.CAMPAIGN_LEGEND)
    save(box, out / "metrics-box.png")
    save(ecdf, out / "metrics-ecdf.png")
    return ["metrics-box.png", "metrics-ecdf.png"]


def _g(x: Any) -> str:
    return "—" if x is None else f"{x:.4g}"


def _markdown(
    campaign: Campaign, doc: Mapping[str, Any], res: Mapping[str, Any], figures: Sequence[str]
) -> str:
    lines = [f"# Campaign `{campaign.name}`", ""]
    if campaign.description:
        lines += [campaign.description, ""]
    done, total = len(doc["chunks"]), doc["n_chunks"]
    status = doc["status"]
    lines.append(
        f"Base scenario `{Path(campaign.scenario).name}`; {campaign.samples} samples "
        f"({campaign.method}, seed {campaign.seed}) × {len(campaign.controllers)} controllers, "
        f"every controller on the same samples. Status: **{status}** ({done} of {total} chunks)."
    )
    if status != "complete":
        lines.append("")
        lines.append(
            "**The campaign is incomplete: these numbers cover the finished chunks only.**"
        )
    lines += ["", "Varied fields: " + ", ".join(f"`{d.key}` ({_dist(d)})" for d in campaign.vary)]
    crit = " and ".join(
        f"`{c.metric}` ≤ {c.max:g} {metric_unit(c.metric)}" for c in campaign.success
    )
    lines += [
        "",
        "Success: the run finished (no divergence, no controller failure)"
        + (f" and {crit}." if crit else "."),
        "",
        "## Success rate",
        "",
        "95 % Wilson score intervals.",
        "",
        "| controller | runs | failed (error) | successes | rate | 95 % CI |",
        "|---|---:|---:|---:|---:|---|",
    ]
    for label, c in res["controllers"].items():
        lo, hi = c["success_ci"]
        lines.append(
            f"| {label} | {c['runs']} | {c['failed']} | {c['successes']} | "
            f"{_g(c['success_rate'])} | [{_g(lo)}, {_g(hi)}] |"
        )
    lines += _ranking_markdown(res["ranking"])
    lines += ["", "## Metric distributions", "", "Over the runs that finished.", ""]
    lines += [
        "| controller | metric | finite | median | p95 | max |",
        "|---|---|---:|---:|---:|---:|",
    ]
    for label, c in res["controllers"].items():
        for m, d in c["metrics"].items():
            unit = metric_unit(m)
            lines.append(
                f"| {label} | {m} ({unit}) | {d['finite']} | {_g(d['median'])} | "
                f"{_g(d['p95'])} | {_g(d['max'])} |"
            )
    lines += [""] + [f"![{f}]({f})" for f in figures]
    lines += [
        "",
        f"## Paired differences against `{campaign.reference}`",
        "",
        f"Per sample, controller minus `{campaign.reference}`; mean and 95 % percentile "
        f"bootstrap interval ({campaign.bootstrap} resamples, seed {campaign.seed}). For "
        "`success` a positive difference means more successes than the reference.",
        "",
        "| controller | metric | pairs | mean difference | 95 % CI |",
        "|---|---|---:|---:|---|",
    ]
    for label, entry in res["paired"].items():
        for m, d in entry.items():
            mark = "¹" if own_reference(m) else ""
            lines.append(
                f"| {label} | {m}{mark} | {d['pairs']} | {_g(d['mean'])} | "
                f"[{_g(d['ci'][0])}, {_g(d['ci'][1])}] |"
            )
    if any(own_reference(m) for m in campaign.metrics) and res["paired"]:
        lines += ["", f"¹ {res['ranking']['note']}."]
    primary = res["primary_metric"]
    lines += [
        "",
        "## Worst samples",
        "",
        f"Failures first, then by `{primary}` (largest first). Each command re-runs the row "
        "exactly.",
        "",
    ]
    for w in res["worst"]:
        params = ", ".join(
            f"`{k}` = {v:.6g}" if isinstance(v, float) else f"`{k}` = {v}"
            for k, v in w["params"].items()
        )
        what = w["error"] or f"`{primary}` = {_g(w[primary])} {metric_unit(primary)}"
        lines += [
            f"- sample {w['sample']}, `{w['controller']}` "
            f"({'success' if w['success'] else 'failure'}): {what}; {params}",
            "",
            "  ```bash",
            f"  {w['command']}",
            "  ```",
        ]
    lines += [
        "",
        "## Sensitivity: which varied fields drive failure",
        "",
        "Spearman's rank correlation of the field with failure (ρ_fail) and with "
        f"`{primary}` (ρ_metric); the difference of the field's mean on failing minus "
        "succeeding samples with a 95 % bootstrap interval (an interval excluding 0 marks a "
        "driver).",
        "",
        "| field | controller | failures / runs | ρ_fail | ρ_metric "
        "| mean(fail) − mean(ok) | 95 % CI |",
        "|---|---|---:|---:|---:|---:|---|",
    ]
    for s in res["sensitivity"]:
        head = f"| `{s['field']}` | {s['controller']} | {s['failures']} / {s['runs']} |"
        if "failure_rate_by_value" in s:
            rates = "; ".join(f"{v}: {k}/{n}" for v, (k, n) in s["failure_rate_by_value"].items())
            lines.append(f"{head} failure rate by value: {rates} | | | |")
        else:
            md = s["mean_difference"]
            lines.append(
                f"{head} {_g(s['rho_failure'])} | {_g(s['rho_metric'])} | {_g(md['mean'])} | "
                f"[{_g(md['ci'][0])}, {_g(md['ci'][1])}] |"
            )
    return "\n".join(lines) + "\n"


def _ranking_markdown(ranking: Mapping[str, Any]) -> list[str]:
    """The section "Ranking" (``ranking`` from :func:`uamkit.study.ranking.rank`)."""
    m, unit = ranking["metric"], ranking["unit"]
    shown = f"`{m}` ({unit})" if unit else f"`{m}`"
    lines = [
        "",
        f"## Ranking by `{m}`",
        "",
        f"The primary metric {shown}, lower is better: its mean over the "
        f"{ranking['samples']} samples on which every controller finished (the same samples "
        "for all), and each controller's paired difference to the first with a 95 % "
        "bootstrap interval. Failures count in the success rate above.",
        "",
    ]
    head = "| rank | controller | mean | median | difference to first | 95 % CI |"
    rule = "|---:|---|---:|---:|---:|---|"
    for b in ranking["beside"]:
        head += f" {b} ({metric_unit(b)})¹ |"
        rule += "---:|"
    lines += [head, rule]
    for r in ranking["rows"]:
        d = r["difference"]
        diff = "—" if d is None else f"{_g(d['mean'])} | [{_g(d['ci'][0])}, {_g(d['ci'][1])}]"
        if d is None:
            diff += " | —"
        cells = "".join(f" {_g(r['beside'][b])} |" for b in ranking["beside"])
        lines.append(
            f"| {r['rank']} | {r['controller']} | {_g(r['mean'])} | {_g(r['median'])} | "
            f"{diff} |{cells}"
        )
    lines += ["", f"¹ {ranking['note']}."]
    return lines


def _dist(d: Any) -> str:
    if d.kind == "choice":
        return "one of " + ", ".join(str(v) for v in d.values)
    if d.kind == "normal":
        return f"normal, mean {d.mean:g}, std {d.std:g}"
    return f"{d.kind} on [{d.low:g}, {d.high:g}]"


def _animate(campaign: Campaign, res: Mapping[str, Any], out: Path) -> str | None:
    from uamkit import animate

    if not res["worst"]:
        return None
    w = res["worst"][0]
    ctrl = {c.label: c for c in campaign.controllers}[w["controller"]]
    sc = sample_scenario(
        uamkit.load_scenario(campaign.scenario),
        ctrl,
        campaign.settings,
        campaign.keys,
        list(w["params"].values()),
    )
    try:
        result = uamkit.simulate(sc)
    except uamkit.DivergenceError as exc:
        if exc.result is None or len(exc.result) < 2:
            return None
        result = exc.result
    span = float(result.t[-1] - result.t[0])
    opts = animate.Options(fps=6, speed=max(1.0, span / 10.0), size=(480, 270))
    animate.render(result, out / "worst.gif", opts)
    return "worst.gif"


def write_report(folder: str | os.PathLike[str], *, animate_worst: bool = False) -> Path:
    """Writes ``folder/report/`` (``report.md``, ``report.json``, figures; ``worst.gif``
    with ``animate_worst``) from the finished chunks of a campaign folder; returns the
    path of ``report.md``."""
    doc, cols = read_rows(folder)
    campaign = parse(doc["campaign"])
    res = analyse(campaign, cols)
    res["status"] = doc["status"]
    res["chunks"] = [len(doc["chunks"]), doc["n_chunks"]]
    target = Path(folder) / REPORT
    with staged_folder(
        target, kind="study-report", info={"campaign": campaign.name, "identity": doc["identity"]}
    ) as tmp:
        figures = _figures(campaign, cols, tmp)
        if animate_worst:
            gif = _animate(campaign, res, tmp)
            if gif is not None:
                figures.append(gif)
        (tmp / "report.json").write_text(json.dumps(res, indent=2) + "\n", encoding="utf-8")
        (tmp / "report.md").write_text(_markdown(campaign, doc, res, figures), encoding="utf-8")
    return target / "report.md"
