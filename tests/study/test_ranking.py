"""The report ranks controllers by the declared primary metric (SPEC §6b), never by an
own-reference attitude metric (shown beside, with a footnote); success criteria, report
metrics and the primary metric name the chatter, saturation and windowed metrics, end to
end on a tiny campaign."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from numpy.typing import NDArray

import uamkit
from tests.helpers import NAN
from uamkit import study
from uamkit.cli import main
from uamkit.runs.metrics import all_columns, metric_columns
from uamkit.study import ranking
from uamkit.study.report import analyse
from uamkit.study.spec import CampaignError, parse
from uamkit.study.stats import bootstrap_mean
from uamkit.study.storage import read_rows

WHY = (
    "a metric that is not an own-reference attitude metric: attitude errors are measured "
    "against each controller's own reference Φ_r, which differs between controllers, so "
    "they do not rank controllers"
)
NOTE = (
    "¹ attitude errors are measured against each controller's own reference Φ_r and do "
    "not rank controllers."
)


def doc(**changes: Any) -> dict[str, Any]:
    out: dict[str, Any] = {
        "name": "rank",
        "scenario": "hover",
        "controllers": ["proposed", "baseline", "pid"],
        "samples": 4,
        "seed": 3,
        "vary": {"payload.mass": {"distribution": "uniform", "low": 0.0, "high": 1.0}},
    }
    out.update(changes)
    return out


# --- the primary metric in the campaign ------------------------------------------------


@pytest.mark.parametrize("name", ["attitude_rmse", "attitude_rmse_phi", "attitude_max_psi"])
def test_an_attitude_primary_metric_is_refused_saying_why(name: str) -> None:
    with pytest.raises(CampaignError) as info:
        parse(doc(report={"primary": name}))
    assert str(info.value) == f'invalid value for `report.primary`: "{name}" (expected {WHY})'
    assert info.value.field == "report.primary"


def test_an_unknown_primary_metric_is_refused() -> None:
    with pytest.raises(CampaignError) as info:
        parse(doc(report={"primary": "torque_chatter"}))
    assert str(info.value).startswith(
        'invalid value for `report.primary`: "torque_chatter" (expected one of position_rmse, '
    )
    with pytest.raises(CampaignError, match=r"`report.primary`: 3 \(expected one of"):
        parse(doc(report={"primary": 3}))


def test_the_primary_metric_is_declared_or_the_first_that_can_rank() -> None:
    declared = parse(doc(report={"primary": "torque_variation_y", "metrics": ["thrust_rms"]}))
    assert declared.primary == "torque_variation_y"
    assert declared.metrics == ("thrust_rms",)
    # without a declaration: the first criterion's, then report metric, that is not an
    # own-reference attitude metric
    crit = [
        {"metric": "attitude_rmse_phi", "max": 1.0},
        {"metric": "saturation_fraction", "max": 0.1},
    ]
    assert parse(doc(success=crit)).primary == "saturation_fraction"
    only_attitude = doc(success=crit[:1], report={"metrics": ["attitude_max", "torque_diff_rms"]})
    assert parse(only_attitude).primary == "torque_diff_rms"
    assert parse(doc(success=crit[:1])).primary == "position_rmse"  # the fallback
    assert parse(doc()).primary == "position_max"  # the default report metric
    # the manifest records it; a campaign re-read from it has the same primary metric
    again = parse(parse(doc(success=crit)).to_doc())
    assert again.primary == "saturation_fraction"
    assert parse(doc(success=crit)).to_doc()["report"]["primary"] == "saturation_fraction"


def test_the_own_reference_rule_covers_every_attitude_column_only() -> None:
    attitude = metric_columns("attitude_rmse") + metric_columns("attitude_max")
    assert all(ranking.own_reference(m) for m in [*attitude, "attitude_rmse", "attitude_max"])
    others = [c for c in all_columns() if c not in attitude]
    assert others and not any(ranking.own_reference(m) for m in others)


# --- the ranking from hand-made rows ---------------------------------------------------

# per controller, per sample: thrust_rms (the primary metric), attitude_rmse_phi
ROWS = {
    "proposed": [(0.9, 0.001), (0.7, 0.002), (0.8, 0.003), (0.6, 0.004)],
    "baseline": [(0.5, 0.010), (0.4, 0.020), (0.3, 0.030), (0.9, 0.040)],
    "pid": [(0.2, 0.100), (NAN, NAN), (0.1, 0.300), (0.4, 0.400)],  # sample 1 failed
}


def columns() -> dict[str, NDArray[Any]]:
    cols: dict[str, list[Any]] = {
        k: [] for k in ["sample", "controller", "payload.mass", "error_type", "error"]
    }
    cols.update({c: [] for c in all_columns()})
    for label, rows in ROWS.items():
        for s, (thrust, roll) in enumerate(rows):
            failed = math.isnan(thrust)
            values = {c: NAN if failed else 1e-4 for c in all_columns()}
            values.update({"thrust_rms": thrust, "attitude_rmse_phi": roll})
            cols["sample"].append(s)
            cols["controller"].append(label)
            cols["payload.mass"].append(0.25 * s)
            cols["error_type"].append("DivergenceError" if failed else None)
            cols["error"].append("diverged at t = 0.1 s" if failed else None)
            for c in all_columns():
                cols[c].append(values[c])
    out: dict[str, NDArray[Any]] = {}
    for k, v in cols.items():
        out[k] = (
            np.array(v, dtype=object)
            if k in ("controller", "error_type", "error")
            else (np.array(v))
        )
    return out


def test_the_ranking_orders_by_the_primary_metric_on_the_common_samples() -> None:
    c = parse(
        doc(
            report={
                "primary": "thrust_rms",
                "metrics": ["attitude_rmse_phi", "thrust_rms"],
                "bootstrap": 300,
            }
        )
    )
    res = analyse(c, columns())
    r = res["ranking"]
    assert r["metric"] == "thrust_rms" and r["unit"] == "N" and r["samples"] == 3
    assert r["beside"] == ["attitude_rmse", "attitude_rmse_phi"]
    assert r["note"] == NOTE[2:-1]
    # sample 1 (pid failed) is left out for everyone: means over samples 0, 2, 3
    common = [0, 2, 3]
    means = {k: float(np.mean([v[s][0] for s in common])) for k, v in ROWS.items()}
    assert [row["controller"] for row in r["rows"]] == ["pid", "baseline", "proposed"]
    assert [row["rank"] for row in r["rows"]] == [1, 2, 3]
    for row in r["rows"]:
        label = row["controller"]
        assert row["mean"] == pytest.approx(means[label], rel=1e-12)
        assert row["median"] == pytest.approx(np.median([ROWS[label][s][0] for s in common]))
        roll = float(np.mean([ROWS[label][s][1] for s in common]))
        assert row["beside"]["attitude_rmse_phi"] == pytest.approx(roll, rel=1e-12)
        # attitude_rmse is the largest axis: phi here (the other axes are 1e-4)
        assert row["beside"]["attitude_rmse"] == pytest.approx(roll, rel=1e-12)
    assert r["rows"][0]["difference"] is None
    for row in r["rows"][1:]:
        d = np.array([ROWS[row["controller"]][s][0] - ROWS["pid"][s][0] for s in common])
        mean, lo, hi = bootstrap_mean(d, resamples=300, seed=3)
        assert row["difference"]["mean"] == pytest.approx(mean, rel=1e-12) and mean > 0
        assert row["difference"]["ci"] == [pytest.approx(lo), pytest.approx(hi)]
    # ranked by the attitude metric the order would be the reverse: it is not used
    by_attitude = sorted(r["rows"], key=lambda row: row["beside"]["attitude_rmse_phi"])
    assert [row["controller"] for row in by_attitude] == ["proposed", "baseline", "pid"]


def test_without_common_samples_the_ranking_keeps_campaign_order() -> None:
    c = parse(doc(report={"primary": "thrust_rms"}))
    cols = columns()
    cols["thrust_rms"] = np.where(cols["controller"] == "pid", NAN, cols["thrust_rms"])
    r = analyse(c, cols)["ranking"]
    assert r["samples"] == 0
    assert [row["controller"] for row in r["rows"]] == ["proposed", "baseline", "pid"]
    assert all(row["mean"] is None and row["difference"] is None for row in r["rows"])


# --- end to end: the study metrics in a tiny campaign -----------------------------------


def test_a_campaign_on_the_chatter_metrics_with_a_window_runs_end_to_end(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import pandas as pd

    spec = {
        "name": "chatter",
        "scenario": "paper-attitude-s1",
        "controllers": ["proposed", "pid"],
        "samples": 3,
        "chunk_size": 3,
        "seed": 5,
        "set": {"duration": 1.0, "metrics": {"from": 0.5}},
        "vary": {"payload.mass": {"distribution": "uniform", "low": 0.0, "high": 1.0}},
        "success": [{"metric": "torque_variation_x", "max": 0.3}],
        "report": {
            "metrics": [
                "torque_variation",
                "torque_diff_rms",
                "saturation_fraction",
                "attitude_rmse",
            ],
            "primary": "torque_variation",
            "bootstrap": 200,
        },
    }
    out = tmp_path / "c"
    study.run(spec, out)
    assert main(["study", "report", str(out)]) == 0
    capsys.readouterr()
    _, cols = read_rows(out)
    df = pd.DataFrame({k: list(v) for k, v in cols.items()})
    # every row is the windowed summary of its sample's run
    for _, row in df.iterrows():
        kw = {"duration": 1.0, "payload__mass": row["payload.mass"]}
        windowed = uamkit.simulate("paper-attitude-s1", row["controller"], metrics__from=0.5, **kw)
        whole = uamkit.simulate("paper-attitude-s1", row["controller"], **kw).summary()
        s = windowed.summary()
        assert [row[c] for c in metric_columns("torque_variation")] == s["torque_variation"]
        assert [row[c] for c in metric_columns("torque_diff_rms")] == s["torque_diff_rms"]
        assert row["saturation_fraction"] == s["saturation_fraction"]
        assert s["torque_variation"][0] < whole["torque_variation"][0]  # the window acts
    res = json.loads((out / "report" / "report.json").read_text())
    # success: finished and torque_variation_x <= 0.3
    for label, g in df.groupby("controller"):
        k = int(((g["error_type"].isna()) & (g["torque_variation_x"] <= 0.3)).sum())
        assert res["controllers"][label]["successes"] == k
        for m in ("torque_variation", "saturation_fraction"):
            assert res["controllers"][label]["metrics"][m]["finite"] == 3
    assert 0 < sum(c["successes"] for c in res["controllers"].values()) < 6
    # the ranking: by the largest torque-variation axis, attitude beside
    chatter = df[metric_columns("torque_variation")].max(axis=1)
    means = {
        label: float(chatter[df["controller"] == label].mean()) for label in ("proposed", "pid")
    }
    r = res["ranking"]
    assert r["metric"] == "torque_variation" and r["samples"] == 3
    assert [row["controller"] for row in r["rows"]] == sorted(means, key=means.__getitem__)
    for row in r["rows"]:
        assert row["mean"] == pytest.approx(means[row["controller"]], rel=1e-12)
    md = (out / "report" / "report.md").read_text()
    assert "## Ranking by `torque_variation`" in md
    assert "The primary metric `torque_variation` (N·m/s), lower is better" in md
    assert "| difference to first | 95 % CI | attitude_rmse (rad)¹ |" in md
    assert md.count(NOTE) == 2  # under the ranking and under the paired differences
    assert "| pid | attitude_rmse¹ |" in md
    assert "Failures first, then by `torque_variation` (largest first)" in md


def test_the_cli_refuses_an_attitude_primary_metric_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "c.toml"
    path.write_text(
        'name = "c"\nscenario = "hover"\ncontrollers = ["proposed", "pid"]\nsamples = 2\n'
        '[vary."payload.mass"]\ndistribution = "uniform"\nlow = 0.0\nhigh = 1.0\n'
        '[report]\nprimary = "attitude_rmse_phi"\n',
        encoding="utf-8",
    )
    out = tmp_path / "o"
    assert main(["study", "run", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err == (
        f'uamkit: error: invalid value for `report.primary`: "attitude_rmse_phi" (expected {WHY})\n'
    )
    assert not out.exists()
