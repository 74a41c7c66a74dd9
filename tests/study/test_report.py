"""The campaign report from hand-made rows (no simulation): every number of report.json
recomputed independently (scipy, explicit formulas), the order of the worst samples,
the Markdown lines that state results, the figures' labels, the staged report folder
(found by mutation testing)."""

from __future__ import annotations

import json
import math
import shlex
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from numpy.typing import NDArray
from scipy import stats as sps

from tests.helpers import NAN
from uamkit.runs.metrics import all_columns
from uamkit.study import report as rep
from uamkit.study.spec import Campaign, parse
from uamkit.study.stats import bootstrap_mean, bootstrap_mean_difference
from uamkit.study.storage import CampaignFolder, read_rows


def campaign(**changes: Any) -> Campaign:
    doc: dict[str, Any] = {
        "name": "rep",
        "description": "A hand-made campaign.",
        "scenario": "hover",
        "controllers": ["proposed", "pid"],
        "samples": 6,
        "seed": 7,
        "chunk_size": 3,
        "set": {"duration": 0.5},
        "vary": {
            "payload.mass": {"distribution": "uniform", "low": 0.0, "high": 1.0},
            "plant.thrust_line": {"distribution": "choice", "values": ["a", "b"]},
        },
        "success": [{"metric": "thrust_rms", "max": 1.0}],
        "report": {
            "metrics": ["thrust_rms", "position_max", "position_settling"],
            "bootstrap": 200,
            "worst": 4,
        },
    }
    doc.update(changes)
    return parse(doc)


MASS = [0.1, 0.5, 0.2, 0.9, 0.4, 0.7]
LINE = ["a", "b", "a", "b", "a", "b"]
# per controller: sample -> (thrust_rms, position_max x, y, z, position_settling, error)
ROWS: dict[str, dict[int, tuple[float, float, float, float, float, str | None]]] = {
    "proposed": {
        0: (0.5, 0.1, 0.05, 0.2, 2.0, None),
        1: (0.8, 0.2, 0.05, 0.1, NAN, None),
        2: (0.6, 0.3, 0.05, 0.35, NAN, None),
        3: (1.2, 0.4, 0.05, 0.3, NAN, None),
        4: (0.7, 0.5, 0.05, 0.45, NAN, None),
        5: (0.9, 0.6, 0.05, 0.7, NAN, None),
    },
    "pid": {  # no row for sample 5 (its chunk is the pairs' test)
        0: (0.9, 0.3, 0.1, 0.1, NAN, None),
        1: (1.1, 0.2, 0.1, 0.5, NAN, None),
        2: (1.0, 0.1, 0.1, 0.2, NAN, None),  # at the bound: a success
        3: (1.5, 0.6, 0.1, 0.3, NAN, None),
        4: (NAN, NAN, NAN, NAN, NAN, "diverged at t = 0.3 s"),
    },
}


def row_lists(samples: range = range(6)) -> dict[str, list[Any]]:
    cols: dict[str, list[Any]] = {
        k: []
        for k in ["sample", "controller", "payload.mass", "plant.thrust_line"]
        + ["error_type", "error"]
        + all_columns()
    }
    for s in samples:
        for label in ("proposed", "pid"):
            if s not in ROWS[label]:
                continue
            thrust, px, py, pz, settle, err = ROWS[label][s]
            values = {c: 0.01 * (s + 1) for c in all_columns()}
            values.update(
                {
                    "thrust_rms": thrust,
                    "position_max_x": px,
                    "position_max_y": py,
                    "position_max_z": pz,
                    "position_settling": settle,
                }
            )
            if err is not None:
                values = {c: NAN for c in all_columns()}
            cols["sample"].append(s)
            cols["controller"].append(label)
            cols["payload.mass"].append(MASS[s])
            cols["plant.thrust_line"].append(LINE[s])
            cols["error_type"].append(None if err is None else "DivergenceError")
            cols["error"].append(err)
            for c in all_columns():
                cols[c].append(values[c])
    return cols


def arrays(cols: dict[str, list[Any]]) -> dict[str, NDArray[Any]]:
    out: dict[str, NDArray[Any]] = {}
    for k, v in cols.items():
        if k in ("controller", "plant.thrust_line", "error_type", "error"):
            out[k] = np.array(v, dtype=object)
        else:
            out[k] = np.array(v)
    return out


def percentile(values: list[float], q: float) -> float:
    """Linear interpolation between closest ranks (numpy's default), by hand."""
    v = sorted(values)
    pos = q / 100.0 * (len(v) - 1)
    lo = math.floor(pos)
    return v[lo] + (pos - lo) * (v[min(lo + 1, len(v) - 1)] - v[lo])


# Function-scoped fixtures: mutmut maps a function to the tests that call it, and a
# module-scoped fixture's calls would count for its first test only.
@pytest.fixture
def res() -> dict[str, Any]:
    return rep.analyse(campaign(), arrays(row_lists()))


def test_success_mask_needs_a_finished_run_and_every_criterion() -> None:
    c = campaign(
        success=[
            {"metric": "thrust_rms", "max": 1.0},
            {"metric": "position_max", "max": 0.55},
        ]
    )
    ok = rep.success_mask(c, arrays(row_lists()))
    # rows: p0 d0 p1 d1 p2 d2 p3 d3 p4 d4 p5
    assert ok.tolist() == [
        True,
        True,
        True,
        False,
        True,
        True,
        False,
        False,
        True,
        False,
        False,  # position_max 0.7 > 0.55
    ]
    assert ok.dtype == bool
    # no criterion: every finished run succeeds; a NaN metric fails its criterion
    none = rep.success_mask(campaign(success=[]), arrays(row_lists()))
    assert none.tolist() == [True] * 9 + [False, True]
    settle = campaign(success=[{"metric": "position_settling", "max": 5.0}])
    assert rep.success_mask(settle, arrays(row_lists())).tolist() == [True] + [False] * 10


def test_report_header(res: dict[str, Any]) -> None:
    assert list(res) == [
        "campaign",
        "reference",
        "primary_metric",
        "criteria",
        "interval",
        "bootstrap",
        "controllers",
        "paired",
        "worst",
        "sensitivity",
        "ranking",
    ]
    assert res["campaign"] == "rep" and res["reference"] == "proposed"
    assert res["primary_metric"] == "thrust_rms"
    assert res["criteria"] == [{"metric": "thrust_rms", "max": 1.0}]
    assert res["interval"] == "Wilson score, 95 %"
    assert res["bootstrap"] == {"resamples": 200, "seed": 7, "level": 0.95}
    # without criteria the primary metric is the first report metric
    c = campaign(success=[], report={"metrics": ["position_max", "thrust_rms"]})
    assert rep.analyse(c, arrays(row_lists()))["primary_metric"] == "position_max"


def test_success_rates_and_distributions(res: dict[str, Any]) -> None:
    assert list(res["controllers"]) == ["proposed", "pid"]
    for label, k, n, failed in (("proposed", 5, 6, 0), ("pid", 2, 5, 1)):
        c = res["controllers"][label]
        ci = sps.binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
        assert (c["runs"], c["failed"], c["successes"]) == (n, failed, k)
        assert c["success_rate"] == k / n
        assert c["success_ci"] == [pytest.approx(ci.low), pytest.approx(ci.high)]
        assert list(c["metrics"]) == ["thrust_rms", "position_max", "position_settling"]
        assert list(c["metrics"]["thrust_rms"]) == ["finite", "median", "p95", "max"]
        for metric in ("thrust_rms", "position_max"):
            if metric == "thrust_rms":
                v = [r[0] for r in ROWS[label].values()]
            else:
                v = [max(r[1:4]) for r in ROWS[label].values()]
            v = [x for x in v if math.isfinite(x)]
            d = c["metrics"][metric]
            assert d["finite"] == len(v)
            assert d["median"] == pytest.approx(percentile(v, 50), abs=1e-15)
            assert d["p95"] == pytest.approx(percentile(v, 95), abs=1e-15)
            assert d["max"] == max(v)
    assert res["controllers"]["proposed"]["metrics"]["position_settling"] == {
        "finite": 1,
        "median": 2.0,
        "p95": 2.0,
        "max": 2.0,
    }
    assert res["controllers"]["pid"]["metrics"]["position_settling"] == {
        "finite": 0,
        "median": None,
        "p95": None,
        "max": None,
    }
    # spot values, by hand
    t = res["controllers"]["proposed"]["metrics"]["thrust_rms"]
    assert (t["median"], t["p95"], t["max"]) == (pytest.approx(0.75), pytest.approx(1.125), 1.2)


def test_an_empty_controller_has_no_rate() -> None:
    c = campaign(controllers=["proposed", "pid", "se3"])
    res = rep.analyse(c, arrays(row_lists()))
    assert res["controllers"]["se3"]["runs"] == 0
    assert res["controllers"]["se3"]["success_rate"] is None
    assert res["controllers"]["se3"]["success_ci"] == [None, None]
    assert res["paired"]["se3"]["thrust_rms"] == {"pairs": 0, "mean": None, "ci": [None, None]}


def test_paired_differences_over_common_finite_samples(res: dict[str, Any]) -> None:
    assert list(res["paired"]) == ["pid"]  # not the reference against itself
    entry = res["paired"]["pid"]
    assert list(entry) == ["thrust_rms", "position_max", "position_settling", "success"]
    expected = {
        # pid minus proposed over samples 0-4 (5 has no pid row; 4 is NaN for pid)
        "thrust_rms": [0.9 - 0.5, 1.1 - 0.8, 1.0 - 0.6, 1.5 - 1.2],
        "position_max": [0.3 - 0.2, 0.5 - 0.2, 0.2 - 0.35, 0.6 - 0.4],
        "success": [0.0, -1.0, 0.0, 0.0, -1.0],
    }
    for m, d in expected.items():
        mean, lo, hi = bootstrap_mean(np.array(d), resamples=200, seed=7)
        assert entry[m]["pairs"] == len(d)
        assert entry[m]["mean"] == pytest.approx(sum(d) / len(d), abs=1e-15)
        assert entry[m]["ci"] == [lo, hi]
        assert lo <= entry[m]["mean"] <= hi and lo < hi
    assert entry["success"]["mean"] == pytest.approx(-0.4)
    assert entry["position_settling"] == {"pairs": 0, "mean": None, "ci": [None, None]}


def test_worst_samples_failures_first_then_unsuccessful_then_largest(res: dict[str, Any]) -> None:
    worst = res["worst"]
    assert [(w["sample"], w["controller"]) for w in worst] == [
        (4, "pid"),  # diverged
        (3, "pid"),  # unsuccessful, 1.5
        (3, "proposed"),  # unsuccessful, 1.2
        (1, "pid"),  # unsuccessful, 1.1
    ]
    assert list(worst[0]) == [
        "sample",
        "controller",
        "params",
        "thrust_rms",
        "success",
        "error",
        "command",
    ]
    assert worst[0]["params"] == {"payload.mass": 0.4, "plant.thrust_line": "a"}
    assert worst[0]["thrust_rms"] is None and worst[0]["success"] is False
    assert worst[0]["error"] == "diverged at t = 0.3 s"
    assert worst[0]["command"] == (
        "uamkit run hover --controller pid --set duration=0.5 --set payload.mass=0.4 "
        "--set 'plant.thrust_line=\"a\"'"
    )
    assert shlex.split(worst[1]["command"])[-2:] == ["--set", 'plant.thrust_line="b"']
    assert worst[1]["thrust_rms"] == 1.5 and worst[1]["error"] is None
    assert type(worst[1]["params"]["payload.mass"]) is float
    # then the successes by the primary metric, largest first (ties in row order)
    c = campaign(report={"metrics": ["thrust_rms"], "worst": 11})
    every = rep.analyse(c, arrays(row_lists()))["worst"]
    assert [(w["sample"], w["controller"], w["success"]) for w in every] == [
        (4, "pid", False),
        (3, "pid", False),
        (3, "proposed", False),
        (1, "pid", False),
        (2, "pid", True),
        (0, "pid", True),
        (5, "proposed", True),
        (1, "proposed", True),
        (4, "proposed", True),
        (2, "proposed", True),
        (0, "proposed", True),
    ]
    assert rep.analyse(campaign(report={"worst": 0}), arrays(row_lists()))["worst"] == []


def test_sensitivity_against_scipy(res: dict[str, Any]) -> None:
    rows = res["sensitivity"]
    assert [(s["field"], s["controller"]) for s in rows] == [
        ("payload.mass", "proposed"),
        ("payload.mass", "pid"),
        ("plant.thrust_line", "proposed"),
        ("plant.thrust_line", "pid"),
    ]
    fails = {"proposed": [0, 0, 0, 1, 0, 0], "pid": [0, 1, 0, 1, 1]}
    for s in rows[:2]:
        label = s["controller"]
        fail = np.array(fails[label], dtype=bool)
        x = np.array(MASS[: fail.size])
        y = np.array([r[0] for r in ROWS[label].values()])
        assert list(s) == [
            "field",
            "controller",
            "failures",
            "runs",
            "rho_failure",
            "rho_metric",
            "mean_difference",
        ]
        assert (s["failures"], s["runs"]) == (int(fail.sum()), fail.size)
        assert s["rho_failure"] == pytest.approx(
            sps.spearmanr(x, fail.astype(float)).statistic, abs=1e-12
        )
        fin = np.isfinite(y)
        assert s["rho_metric"] == pytest.approx(sps.spearmanr(x[fin], y[fin]).statistic, abs=1e-12)
        diff, lo, hi = bootstrap_mean_difference(x[fail], x[~fail], resamples=200, seed=7)
        assert s["mean_difference"]["mean"] == pytest.approx(x[fail].mean() - x[~fail].mean())
        assert s["mean_difference"] == {"mean": diff, "ci": [lo, hi]}
    assert rows[1]["mean_difference"]["mean"] == pytest.approx(0.6 - 0.15)
    assert rows[2] == {
        "field": "plant.thrust_line",
        "controller": "proposed",
        "failures": 1,
        "runs": 6,
        "failure_rate_by_value": {"a": [0, 3], "b": [1, 3]},
    }
    assert rows[3] == {
        "field": "plant.thrust_line",
        "controller": "pid",
        "failures": 3,
        "runs": 5,
        "failure_rate_by_value": {"a": [1, 3], "b": [2, 2]},
    }


def test_sensitivity_without_failures_is_nan_free_json() -> None:
    c = campaign(success=[], controllers=["proposed"])
    cols = {k: v[::2] for k, v in arrays(row_lists()).items()}  # the proposed rows
    res = rep.analyse(c, cols)
    s = res["sensitivity"][0]
    assert (s["failures"], s["runs"]) == (0, 6)
    assert s["rho_failure"] is None  # failure is constant
    assert s["mean_difference"] == {"mean": None, "ci": [None, None]}
    json.dumps(res, allow_nan=False)


# --- the report folder -----------------------------------------------------------------


def make_folder(path: Path, c: Campaign, chunks: tuple[int, ...] = (0, 1)) -> None:
    folder = CampaignFolder(path)
    folder.open(c, resume=False)
    for k in chunks:
        folder.write_chunk(k, 3 * k, row_lists(range(3 * k, 3 * k + 3)))
    folder.finish()


def test_report_folder_json_and_markdown(tmp_path: Path) -> None:
    path = tmp_path / "c"
    make_folder(path, campaign())
    written = rep.write_report(path)
    assert written == path / "report" / "report.md"
    md = written.read_text(encoding="utf-8")
    res = json.loads((path / "report" / "report.json").read_text())
    _, cols = read_rows(path)
    expected = json.loads(json.dumps(rep.analyse(campaign(), cols)))
    assert res == {**expected, "status": "complete", "chunks": [2, 2]}
    manifest = json.loads((path / "report" / "manifest.json").read_text())
    assert manifest["kind"] == "study-report" and manifest["campaign"] == "rep"
    assert manifest["identity"] == campaign().identity()
    assert manifest["files"] == ["metrics-box.png", "metrics-ecdf.png", "report.json", "report.md"]
    lines = md.split("\n")
    assert md.endswith("\n") and not md.endswith("\n\n")
    assert lines[:5] == [
        "# Campaign `rep`",
        "",
        "A hand-made campaign.",
        "",
        "Base scenario `hover`; 6 samples (lhs, seed 7) × 2 controllers, every controller on "
        "the same samples. Status: **complete** (2 of 2 chunks).",
    ]
    assert "incomplete" not in md
    for line in [
        "Varied fields: `payload.mass` (uniform on [0, 1]), `plant.thrust_line` (one of a, b)",
        "Success: the run finished (no divergence, no controller failure) and `thrust_rms` ≤ 1 N.",
        "## Success rate",
        "95 % Wilson score intervals.",
        "| controller | runs | failed (error) | successes | rate | 95 % CI |",
        "|---|---:|---:|---:|---:|---|",
        "## Metric distributions",
        "Over the runs that finished.",
        "| controller | metric | finite | median | p95 | max |",
        "|---|---|---:|---:|---:|---:|",
        "| proposed | thrust_rms (N) | 6 | 0.75 | 1.125 | 1.2 |",
        "| proposed | position_max (m) | 6 | 0.375 | 0.65 | 0.7 |",
        "| proposed | position_settling (s) | 1 | 2 | 2 | 2 |",
        "| pid | position_settling (s) | 0 | — | — | — |",
        "![metrics-box.png](metrics-box.png)",
        "![metrics-ecdf.png](metrics-ecdf.png)",
        "## Paired differences against `proposed`",
        "Per sample, controller minus `proposed`; mean and 95 % percentile bootstrap interval "
        "(200 resamples, seed 7). For `success` a positive difference means more successes "
        "than the reference.",
        "| controller | metric | pairs | mean difference | 95 % CI |",
        "|---|---|---:|---:|---|",
        "| pid | position_settling | 0 | — | [—, —] |",
        "## Worst samples",
        "Failures first, then by `thrust_rms` (largest first). Each command re-runs the row "
        "exactly.",
        "- sample 4, `pid` (failure): diverged at t = 0.3 s; `payload.mass` = 0.4, "
        "`plant.thrust_line` = a",
        "- sample 3, `pid` (failure): `thrust_rms` = 1.5 N; `payload.mass` = 0.9, "
        "`plant.thrust_line` = b",
        "  ```bash",
        "  uamkit run hover --controller pid --set duration=0.5 --set payload.mass=0.4 "
        "--set 'plant.thrust_line=\"a\"'",
        "  ```",
        "## Sensitivity: which varied fields drive failure",
        "Spearman's rank correlation of the field with failure (ρ_fail) and with `thrust_rms` "
        "(ρ_metric); the difference of the field's mean on failing minus succeeding samples "
        "with a 95 % bootstrap interval (an interval excluding 0 marks a driver).",
        "| field | controller | failures / runs | ρ_fail | ρ_metric | mean(fail) − mean(ok) "
        "| 95 % CI |",
        "|---|---|---:|---:|---:|---:|---|",
        "| `plant.thrust_line` | proposed | 1 / 6 | failure rate by value: a: 0/3; b: 1/3 | | | |",
        "| `plant.thrust_line` | pid | 3 / 5 | failure rate by value: a: 1/3; b: 2/2 | | | |",
    ]:
        assert line in lines, line

    def g(x: float) -> str:
        return f"{x:.4g}"

    for label in ("proposed", "pid"):
        c = res["controllers"][label]
        lo, hi = c["success_ci"]
        assert (
            f"| {label} | {c['runs']} | {c['failed']} | {c['successes']} | "
            f"{g(c['success_rate'])} | [{g(lo)}, {g(hi)}] |"
        ) in lines
    assert "| pid | 5 | 1 | 2 | 0.4 | [" in md
    for m, d in res["paired"]["pid"].items():
        if d["mean"] is not None:
            assert (
                f"| pid | {m} | {d['pairs']} | {g(d['mean'])} | "
                f"[{g(d['ci'][0])}, {g(d['ci'][1])}] |"
            ) in lines
    s = res["sensitivity"][1]
    md_ = s["mean_difference"]
    assert (
        f"| `payload.mass` | pid | 3 / 5 | {g(s['rho_failure'])} | {g(s['rho_metric'])} | "
        f"{g(md_['mean'])} | [{g(md_['ci'][0])}, {g(md_['ci'][1])}] |"
    ) in lines
    # the blocks are apart: a blank line around every heading, before the figures and
    # between the intro lines
    for i, line in enumerate(lines):
        if line.startswith("## "):
            assert lines[i - 1] == "" and lines[i + 1] == "", line
    assert (
        "|\n\n![metrics-box.png](metrics-box.png)\n![metrics-ecdf.png](metrics-ecdf.png)\n\n"
        "## Paired differences"
    ) in md
    assert md.count("  ```\n- sample") == 3 and "  ```\n\n## Sensitivity" in md
    intro = lines.index("## Success rate")
    assert lines[5:intro] == [
        "",
        "Varied fields: `payload.mass` (uniform on [0, 1]), `plant.thrust_line` (one of a, b)",
        "",
        "Success: the run finished (no divergence, no controller failure) and `thrust_rms` ≤ 1 N.",
        "",
    ]
    assert lines[intro : intro + 6] == [
        "## Success rate",
        "",
        "95 % Wilson score intervals.",
        "",
        "| controller | runs | failed (error) | successes | rate | 95 % CI |",
        "|---|---:|---:|---:|---:|---|",
    ]
    dist = lines.index("## Metric distributions")
    assert lines[dist : dist + 6] == [
        "## Metric distributions",
        "",
        "Over the runs that finished.",
        "",
        "| controller | metric | finite | median | p95 | max |",
        "|---|---|---:|---:|---:|---:|",
    ]
    paired = lines.index("## Paired differences against `proposed`")
    assert lines[paired + 3 : paired + 6] == [
        "",
        "| controller | metric | pairs | mean difference | 95 % CI |",
        "|---|---|---:|---:|---|",
    ]
    worst = lines.index("## Worst samples")
    assert lines[worst + 3] == "" and lines[worst + 4].startswith("- sample 4, ")
    assert lines[worst + 5 : worst + 9] == ["", "  ```bash", lines[worst + 7], "  ```"]
    sens = lines.index("## Sensitivity: which varied fields drive failure")
    assert lines[sens + 3] == "" and lines[sens + 5].startswith("|---|")
    assert lines[-1] == "" and lines[-2].startswith("| `plant.thrust_line` | pid |")
    # every worst sample has its command block, in order
    assert md.count("  ```bash\n") == 4
    assert lines[lines.index("## Worst samples") + 4].startswith("- sample 4, `pid` (failure)")
    assert "- sample 1, `pid` (failure): `thrust_rms` = 1.1 N;" in md


def test_an_incomplete_campaign_says_so(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(rep, "_figures", lambda campaign, cols, out: [])  # not their test
    c = campaign(description="", success=[], report={"metrics": ["thrust_rms"], "worst": 1})
    make_folder(tmp_path / "c", c, chunks=(1,))
    md = rep.write_report(tmp_path / "c").read_text(encoding="utf-8")
    lines = md.split("\n")
    assert lines[:3] == [
        "# Campaign `rep`",
        "",
        "Base scenario `hover`; 6 samples (lhs, seed 7) × 2 controllers, every controller on "
        "the same samples. Status: **incomplete** (1 of 2 chunks).",
    ]
    assert lines[3:6] == [
        "",
        "**The campaign is incomplete: these numbers cover the finished chunks only.**",
        "",
    ]
    assert "Success: the run finished (no divergence, no controller failure)." in lines
    # without criteria the worst are ranked by the first report metric; a success line
    assert "- sample 4, `pid` (failure): diverged at t = 0.3 s; `payload.mass` = 0.4, " in md
    res = json.loads((tmp_path / "c" / "report" / "report.json").read_text())
    assert res["status"] == "incomplete" and res["chunks"] == [1, 2]
    assert res["controllers"]["proposed"]["runs"] == 3


def test_distribution_texts() -> None:
    c = campaign(
        vary={
            "a": {"distribution": "normal", "mean": 1.5, "std": 0.25},
            "b": {"distribution": "log-uniform", "low": 0.01, "high": 10.0},
            "c": {"distribution": "choice", "values": [1, 2.5]},
        }
    )
    assert [rep._dist(d) for d in c.vary] == [
        "normal, mean 1.5, std 0.25",
        "log-uniform on [0.01, 10]",
        "one of 1, 2.5",
    ]
    assert rep._g(None) == "—" and rep._g(0.123456) == "0.1235" and rep._g(12345.0) == "1.234e+04"


def test_the_figures_show_every_metric_and_controller(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import uamkit.plots

    saved: dict[str, Any] = {}
    monkeypatch.setattr(uamkit.plots, "save", lambda fig, path: saved.__setitem__(path.name, fig))
    cols = arrays(row_lists())
    # position_settling: proposed 1, 2, 2 (a violin); pid 2, 2 (one value: no violin)
    cols["position_settling"] = np.array([1, 2, 2, 2, 2, NAN, NAN, NAN, NAN, NAN, NAN])
    names = rep._figures(campaign(), cols, tmp_path)
    assert names == ["metrics-box.png", "metrics-ecdf.png"] == list(saved)
    box, ecdf = saved["metrics-box.png"].axes, saved["metrics-ecdf.png"].axes
    assert len(box) == len(ecdf) == 3
    assert [a.get_title() for a in box] == ["thrust_rms", "position_max", "position_settling"]
    assert [a.get_ylabel() for a in box] == [
        "thrust_rms (N)",
        "position_max (m)",
        "position_settling (s)",
    ]
    for a in box:
        assert [t.get_text() for t in a.get_xticklabels()] == ["proposed", "pid"]
        assert list(a.get_xticks()) == [1, 2]
    # violins only behind a spread-out distribution (not one value, not none)
    assert len(box[0].collections) == 2 and len(box[2].collections) == 1
    assert box[2].collections[0].get_paths()[0].get_extents().x0 > 0.5  # behind proposed
    assert box[2].collections[0].get_paths()[0].get_extents().x1 < 1.5
    assert [a.get_xlabel() for a in ecdf] == [
        "thrust_rms (N)",
        "position_max (m)",
        "position_settling (s)",
    ]
    assert {a.get_ylabel() for a in ecdf} == {"fraction of samples ≤ x"}
    # the ECDF steps: sorted finite values against k/n
    lines = {ln.get_label(): ln for ln in ecdf[0].get_lines()}
    assert list(lines) == ["proposed", "pid", "success bound"]
    x, y = lines["pid"].get_data()
    assert list(x) == [0.9, 1.0, 1.1, 1.5] and list(y) == [0.25, 0.5, 0.75, 1.0]
    assert lines["pid"].get_drawstyle() == "steps-post"
    assert list(lines["success bound"].get_xdata()) == [1.0, 1.0]
    legend = ecdf[0].get_legend()
    assert [t.get_text() for t in legend.get_texts()] == ["proposed", "pid", "success bound"]
    # no bound on position_settling
    assert [ln.get_label() for ln in ecdf[2].get_lines()] == ["proposed", "pid"]
    x, y = ecdf[2].get_lines()[0].get_data()
    assert list(x) == [1, 2, 2] and list(y) == pytest.approx([1 / 3, 2 / 3, 1.0])
    assert ecdf[1].get_legend() is not None and len(ecdf[1].get_lines()) == 2


def test_animate_worst_renders_the_worst_sample(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import uamkit.animate

    calls: list[tuple[Any, Path, Any]] = []
    monkeypatch.setattr(
        uamkit.animate, "render", lambda result, path, opts: calls.append((result, path, opts))
    )
    c = campaign(set={"duration": 12.0})
    worst = {
        "controller": "pid",
        "params": {"payload.mass": 0.4, "plant.thrust_line": "through-cog"},
    }
    assert rep._animate(c, {"worst": [worst]}, tmp_path) == "worst.gif"
    ((result, path, opts),) = calls
    assert path == tmp_path / "worst.gif"
    assert (opts.fps, opts.size) == (6, (480, 270))
    assert opts.speed == pytest.approx(1.2)  # a 12 s flight in about 10 s
    sc = result.scenario.to_dict()
    assert sc["controller"]["type"] == "pid" and sc["payload"]["mass"] == 0.4
    assert sc["duration"] == 12.0
    assert rep._animate(c, {"worst": []}, tmp_path) is None
    # short flights play at real speed
    calls.clear()
    assert rep._animate(campaign(), {"worst": [worst]}, tmp_path) == "worst.gif"
    assert calls[0][2].speed == 1.0
    # a diverged worst sample shows its flight up to the divergence (two log rows at
    # least: epsilon 1e-4 diverges after 2 rows, 1e-5 after 1)
    calls.clear()
    c = campaign(
        controllers=["proposed"],
        set={"duration": 2.0},
        vary={"controller.epsilon": {"distribution": "choice", "values": [1e-4, 1e-5]}},
    )
    w = {"controller": "proposed", "params": {"controller.epsilon": 1e-4}}
    assert rep._animate(c, {"worst": [w]}, tmp_path) == "worst.gif"
    assert len(calls[0][0]) == 2 and calls[0][0].t[-1] < 0.1
    assert calls[0][2].speed == 1.0
    w = {"controller": "proposed", "params": {"controller.epsilon": 1e-5}}
    assert rep._animate(c, {"worst": [w]}, tmp_path) is None
    assert len(calls) == 1


def test_report_json_text_and_the_animation(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(rep, "_figures", lambda campaign, cols, out: ["metrics-box.png"])
    c = campaign(report={"metrics": ["thrust_rms"], "worst": 1, "bootstrap": 100})
    make_folder(tmp_path / "c", c)
    seen: list[tuple[str, Path]] = []

    def animate(campaign: Campaign, res: dict[str, Any], out: Path) -> str | None:
        seen.append((res["worst"][0]["controller"], out))
        (out / "worst.gif").write_bytes(b"GIF89a")
        return "worst.gif"

    monkeypatch.setattr(rep, "_animate", animate)
    rep.write_report(tmp_path / "c")
    assert seen == []  # only when asked
    md = rep.write_report(tmp_path / "c", animate_worst=True).read_text(encoding="utf-8")
    assert len(seen) == 1 and seen[0][0] == "pid" and seen[0][1] != tmp_path / "c" / "report"
    assert "![metrics-box.png](metrics-box.png)\n![worst.gif](worst.gif)\n" in md
    assert (tmp_path / "c" / "report" / "worst.gif").read_bytes() == b"GIF89a"
    text = (tmp_path / "c" / "report" / "report.json").read_text(encoding="utf-8")
    assert text == json.dumps(json.loads(text), indent=2) + "\n"
    monkeypatch.setattr(rep, "_animate", lambda campaign, res, out: None)
    md = rep.write_report(tmp_path / "c", animate_worst=True).read_text(encoding="utf-8")
    assert "worst.gif" not in md and not (tmp_path / "c" / "report" / "worst.gif").exists()


def test_worst_sample_lines_of_successes_and_parameters() -> None:
    c = campaign(
        report={"metrics": ["thrust_rms"], "worst": 11},
        success=[{"metric": "thrust_rms", "max": 1.0}, {"metric": "position_max", "max": 2.5}],
    )
    res = rep.analyse(c, arrays(row_lists()))
    res["worst"][4]["params"] = {"payload.mass": 0.123456789, "plant.thrust_line": 3}
    doc = {"chunks": {"0": {}}, "n_chunks": 2, "status": "complete"}
    md = rep._markdown(c, doc, res, [])
    assert (
        "- sample 2, `pid` (success): `thrust_rms` = 1 N; `payload.mass` = 0.123457, "
        "`plant.thrust_line` = 3\n"
    ) in md
    assert "- sample 0, `proposed` (success): `thrust_rms` = 0.5 N; `payload.mass` = 0.1, " in md
    assert "Status: **complete** (1 of 2 chunks)." in md
    assert (
        "Success: the run finished (no divergence, no controller failure) and `thrust_rms` "
        "≤ 1 N and `position_max` ≤ 2.5 m.\n"
    ) in md
    assert "incomplete" not in md
