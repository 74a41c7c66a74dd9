"""Campaigns as data: exact spec errors, sampling properties, the report's statistics
checked against independent computations (scipy)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy import stats as sps

from uamkit import study
from uamkit.cli import main
from uamkit.runs import sampling
from uamkit.runs.sampling import Distribution
from uamkit.study.spec import CampaignError, parse
from uamkit.study.stats import bootstrap_mean, bootstrap_mean_difference, spearman, wilson


def campaign(**changes: Any) -> dict[str, Any]:
    doc: dict[str, Any] = {
        "name": "t",
        "scenario": "hover",
        "controllers": ["proposed", "se3"],
        "samples": 4,
        "set": {"duration": 0.5},
        "vary": {"payload.mass": {"distribution": "uniform", "low": 0.0, "high": 0.5}},
    }
    doc.update(changes)
    return doc


def _vary(**spec: Any) -> dict[str, Any]:
    return {"vary": {"payload.mass": spec}}


BAD: list[tuple[dict[str, Any], str]] = [
    (
        {"nme": "x"},
        "unknown field `nme` (known: name, description, scenario, set, controllers, samples, "
        "seed, method, chunk_size, vary, success, report, tune)",
    ),
    ({"samples": "ten"}, 'invalid value for `samples`: "ten" (expected an integer >= 1)'),
    ({"samples": 0}, "invalid value for `samples`: 0 (expected an integer >= 1)"),
    ({"seed": -1}, "invalid value for `seed`: -1 (expected an integer >= 0)"),
    ({"samples": True}, "invalid value for `samples`: true (expected an integer >= 1)"),
    (
        {"method": "halton"},
        'invalid value for `method`: "halton" (expected one of random, lhs, sobol)',
    ),
    (
        _vary(distribution="uniform", low=1.0, high=0.5),
        "invalid value for `vary.payload.mass.low`: 1.0 (expected <= high = 0.5)",
    ),
    (
        _vary(distribution="normal", mean=1.0, std=-0.1),
        "invalid value for `vary.payload.mass.std`: -0.1 (expected a standard deviation >= 0)",
    ),
    (
        _vary(distribution="log-uniform", low=0.0, high=1.0),
        "invalid value for `vary.payload.mass.low`: 0.0 (expected > 0 for a log-uniform "
        "distribution)",
    ),
    (
        _vary(distribution="uniform", low="a", high=1.0),
        'invalid value for `vary.payload.mass.low`: "a" (expected a finite number)',
    ),
    (
        _vary(distribution="beta", low=0.0, high=1.0),
        'invalid value for `vary.payload.mass.distribution`: "beta" (expected one of uniform, '
        "normal, log-uniform, choice)",
    ),
    (
        _vary(distribution="uniform", low=0.0, hi=1.0),
        "unknown field `vary.payload.mass.hi` (known: distribution, low, high)",
    ),
    (
        _vary(distribution="uniform", low=0.0),
        "missing field `vary.payload.mass.high` (a uniform distribution needs low, high)",
    ),
    (
        _vary(distribution="choice", values=[1, "a"]),
        "invalid value for `vary.payload.mass.values`: [1, 'a'] (expected numbers, booleans "
        "or strings, all of one kind)",
    ),
    ({"vary": {}}, "invalid value for `vary`: a table (expected at least one varied field)"),
    (
        {"controllers": ["proposed", "lqr"]},
        'invalid value for `controllers[1].type`: "lqr" (expected one of proposed, baseline, '
        "se3, pid)",
    ),
    (
        {"controllers": ["se3", {"type": "se3"}]},
        'invalid value for `controllers[1].label`: "se3" (expected a label no other '
        "controller has)",
    ),
    (
        {"success": [{"metric": "position_max", "max": "small"}]},
        'invalid value for `success[0].max`: "small" (expected a finite number)',
    ),
    (
        {"set": {"payload": {"mass": 1.0}}},
        "field `payload.mass` is both in `vary` and in `set`; a field is varied or fixed",
    ),
    (
        {"scenario": "nowhere"},
        'invalid value for `scenario`: "nowhere" (expected a shipped scenario (',
    ),
]


@pytest.mark.parametrize("changes, message", BAD)
def test_spec_errors_name_field_value_and_range(changes: dict[str, Any], message: str) -> None:
    with pytest.raises(CampaignError) as err:
        parse(campaign(**changes))
    assert str(err.value).startswith(message), str(err.value)
    assert err.value.field is not None


def test_unknown_metric_lists_the_known_ones() -> None:
    with pytest.raises(CampaignError, match=r"`success\[0\]\.metric`: \"speed\" \(expected one of"):
        parse(campaign(success=[{"metric": "speed", "max": 1.0}]))


def test_an_invalid_sampled_value_is_reported_before_anything_runs(tmp_path: Path) -> None:
    doc = campaign(vary={"payload.mass": {"distribution": "uniform", "low": -1.0, "high": -0.5}})
    with pytest.raises(
        CampaignError, match=r"^sample 0, controller proposed: .*payload\.mass"
    ) as e:
        study.run(doc, tmp_path / "out")
    assert e.value.field == "payload.mass" and e.value.expected == "a finite mass >= 0 kg"
    assert not (tmp_path / "out").exists()


def test_a_campaign_round_trips_through_its_manifest_form() -> None:
    c = parse(
        campaign(
            controllers=["proposed", {"type": "se3", "label": "se3-stiff", "gains": {"k_x": 9.0}}],
            success=[{"metric": "position_max", "max": 0.5}],
        )
    )
    again = parse(c.to_doc())
    assert again == c and again.identity() == c.identity()
    assert parse(campaign(seed=1)).identity() != c.identity()


def test_shipped_campaigns_load_by_name() -> None:
    assert {"paper-s1-payload", "gusty-wind"} <= set(study.builtin_campaigns())
    c = study.load("paper-s1-payload")
    assert c.labels == ["proposed", "baseline", "se3", "pid"] and c.samples == 200
    assert c.keys == ["payload.mass", "disturbance.torque.value[0]", "disturbance.torque.value[1]"]
    assert [(d.low, d.high) for d in c.vary] == [(0.0, 1.5), (0.0, 0.4), (0.0, 0.4)]
    assert study.load("gusty-wind").method == "sobol"


# --- sampling ---------------------------------------------------------------------


def test_latin_hypercube_has_one_sample_per_stratum_in_every_dimension() -> None:
    n = 37
    u = sampling.unit_samples(n, 4, seed=3, method="lhs")
    for j in range(4):
        assert sorted(np.floor(u[:, j] * n).astype(int).tolist()) == list(range(n))


def test_sobol_points_are_balanced_for_a_power_of_two() -> None:
    u = sampling.unit_samples(16, 2, seed=5, method="sobol")
    for j in range(2):  # 16 strata per axis: one point each
        assert sorted(np.floor(u[:, j] * 16).astype(int).tolist()) == list(range(16))
    cells = {(int(a * 4), int(b * 4)) for a, b in u}  # a (0, 4, 2)-net: one per 4 x 4 cell
    assert len(cells) == 16


@pytest.mark.parametrize("method", ["random", "lhs", "sobol"])
def test_samples_are_reproducible_by_seed(method: str) -> None:
    a = sampling.unit_samples(8, 3, seed=11, method=method)
    assert np.array_equal(a, sampling.unit_samples(8, 3, seed=11, method=method))
    assert not np.array_equal(a, sampling.unit_samples(8, 3, seed=12, method=method))
    assert a.min() >= 0.0 and a.max() < 1.0


def test_distribution_moments_are_within_their_confidence_intervals() -> None:
    n = 4000
    dists = [
        Distribution("a", "uniform", low=2.0, high=5.0),
        Distribution("b", "normal", mean=1.0, std=0.2),
        Distribution("c", "log-uniform", low=0.01, high=10.0),
        Distribution("d", "choice", values=("x", "y", "z", "w")),
    ]
    rows = sampling.draw(dists, n, seed=1, method="random")
    z = 4.0  # a 4-sigma band: fails by chance with probability ~6e-5 per check
    a = rows["a"]
    assert a.min() >= 2.0 and a.max() <= 5.0
    assert abs(a.mean() - 3.5) < z * (3.0 / math.sqrt(12)) / math.sqrt(n)
    b = rows["b"]
    assert abs(b.mean() - 1.0) < z * 0.2 / math.sqrt(n)
    assert abs(b.var(ddof=1) - 0.04) < z * 0.04 * math.sqrt(2.0 / (n - 1))
    logc = np.log(rows["c"])  # uniform on [log 0.01, log 10]
    width = math.log(10.0) - math.log(0.01)
    assert abs(logc.mean() - (math.log(0.01) + width / 2)) < z * (
        width / math.sqrt(12)
    ) / math.sqrt(n)
    counts = {v: int((rows["d"] == v).sum()) for v in "xyzw"}
    for k in counts.values():
        assert abs(k - n / 4) < z * math.sqrt(n * 0.25 * 0.75)
    # Stratified: LHS moments of a uniform are far tighter than Monte Carlo's.
    lhs = sampling.draw(dists[:1], 400, seed=1, method="lhs")["a"]
    assert abs(lhs.mean() - 3.5) < 3.0 / 400


def test_choice_keeps_the_type_of_its_values() -> None:
    d = [
        Distribution("i", "choice", values=(1, 2, 3)),
        Distribution("b", "choice", values=(True, False)),
        Distribution("f", "choice", values=(0.1, 1)),
    ]
    rows = sampling.draw(d, 10, seed=0, method="lhs")
    assert rows["i"].dtype == np.int64 and set(rows["i"]) <= {1, 2, 3}
    assert rows["b"].dtype == bool and rows["f"].dtype == np.float64


# --- statistics against scipy -------------------------------------------------------


@pytest.mark.parametrize("k, n", [(0, 10), (3, 10), (10, 10), (57, 200), (1, 1)])
def test_wilson_interval_matches_scipy(k: int, n: int) -> None:
    p, lo, hi = wilson(k, n)
    ci = sps.binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    assert p == k / n
    assert lo == pytest.approx(ci.low, abs=1e-12) and hi == pytest.approx(ci.high, abs=1e-12)


def test_bootstrap_intervals_agree_with_scipy() -> None:
    rng = np.random.default_rng(0)
    x = rng.exponential(2.0, 300)
    mean, lo, hi = bootstrap_mean(x, resamples=4000, seed=1)
    ref = sps.bootstrap((x,), np.mean, n_resamples=4000, method="percentile", rng=2)
    width = hi - lo
    assert mean == pytest.approx(x.mean())
    assert abs(lo - ref.confidence_interval.low) < 0.1 * width
    assert abs(hi - ref.confidence_interval.high) < 0.1 * width
    # and it is the normal-theory interval, nearly, for a mean of 300 draws
    se = x.std(ddof=1) / math.sqrt(x.size)
    assert abs(width - 2 * 1.96 * se) < 0.15 * width
    assert bootstrap_mean(x, resamples=500, seed=3) == bootstrap_mean(x, resamples=500, seed=3)
    a, b = x[:100] + 1.0, x[100:]
    d, dlo, dhi = bootstrap_mean_difference(a, b, resamples=4000, seed=4)
    ref2 = sps.bootstrap(
        (a, b),
        lambda u, v: np.mean(u) - np.mean(v),
        n_resamples=4000,
        method="percentile",
        rng=5,
    )
    assert d == pytest.approx(a.mean() - b.mean())
    assert abs(dlo - ref2.confidence_interval.low) < 0.1 * (dhi - dlo)
    assert abs(dhi - ref2.confidence_interval.high) < 0.1 * (dhi - dlo)


def test_spearman_matches_scipy_with_ties() -> None:
    rng = np.random.default_rng(4)
    x = rng.integers(0, 5, 50).astype(float)
    y = x + rng.normal(0, 2, 50)
    assert spearman(x, y) == pytest.approx(sps.spearmanr(x, y).statistic, abs=1e-12)
    fail = (y > 3).astype(float)
    assert spearman(x, fail) == pytest.approx(sps.spearmanr(x, fail).statistic, abs=1e-12)
    assert math.isnan(spearman(np.ones(5), y[:5]))


# --- the report's numbers, recomputed from the Parquet files ------------------------


def run_cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_report_numbers_match_an_independent_computation(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import pandas as pd

    doc = campaign(
        scenario="paper-attitude-s1",
        samples=12,
        chunk_size=5,
        controllers=["proposed", "pid"],
        set={"duration": 2.0},
        vary={
            "payload.mass": {"distribution": "uniform", "low": 0.0, "high": 1.5},
            "disturbance.torque.value[0]": {"distribution": "uniform", "low": 0.0, "high": 0.4},
        },
        success=[{"metric": "attitude_rmse_phi", "max": 0.003}],
        report={"metrics": ["attitude_rmse_phi", "position_rmse"], "bootstrap": 500},
    )
    out = tmp_path / "c"
    study.run(doc, out)
    code, stdout, err = run_cli(capsys, "study", "report", str(out))
    assert code == 0, err
    res = __import__("json").loads((out / "report" / "report.json").read_text())
    files = sorted((out / "data").glob("chunk-*.parquet"))
    df = pd.concat([pd.read_parquet(p) for p in files], ignore_index=True)
    assert len(df) == 24 and not df.duplicated(["sample", "controller"]).any()
    roll = df["attitude_rmse_phi"]
    df["ok"] = df["error_type"].isna() & (roll <= 0.003)
    for label, g in df.groupby("controller"):
        c = res["controllers"][label]
        k = int(g["ok"].sum())
        ci = sps.binomtest(k, len(g)).proportion_ci(method="wilson")
        assert (c["runs"], c["successes"]) == (len(g), k)
        assert c["success_ci"][0] == pytest.approx(ci.low) and c["success_ci"][1] == pytest.approx(
            ci.high
        )
        assert f"{label}: success {k}/{len(g)}" in stdout
    wide = df.pivot(index="sample", columns="controller", values="attitude_rmse_phi")
    d = (wide["pid"] - wide["proposed"]).to_numpy()
    paired = res["paired"]["pid"]["attitude_rmse_phi"]
    assert paired["pairs"] == 12 and paired["mean"] == pytest.approx(d.mean(), rel=1e-12)
    assert paired["ci"][0] <= d.mean() <= paired["ci"][1]
    sens = {(s["field"], s["controller"]): s for s in res["sensitivity"]}
    # the primary metric: the first criterion's is an own-reference attitude metric,
    # which ranks nothing, so the first report metric that is not one (its largest axis)
    assert res["primary_metric"] == "position_rmse"
    primary = df[["position_rmse_x", "position_rmse_y", "position_rmse_z"]].max(axis=1)
    g = df[df["controller"] == "pid"]
    for key in doc["vary"]:
        rho = sps.spearmanr(g[key], primary[g.index]).statistic
        assert sens[(key, "pid")]["rho_metric"] == pytest.approx(rho, abs=1e-12)
        fail = ~g["ok"]
        if 0 < fail.sum() < len(g):
            rho_f = sps.spearmanr(g[key], fail.astype(float)).statistic
            assert sens[(key, "pid")]["rho_failure"] == pytest.approx(rho_f, abs=1e-12)
            diff = g[key][fail].mean() - g[key][~fail].mean()
            assert sens[(key, "pid")]["mean_difference"]["mean"] == pytest.approx(diff)
    assert 0 < res["controllers"]["pid"]["successes"] < 12  # both branches above ran
    # the roll torque drives the failures (the roll-error criterion)
    assert sens[("disturbance.torque.value[0]", "pid")]["rho_failure"] > 0.8
    # over 2 s the payload mass (the start-up's sag) orders the position error
    assert abs(sens[("payload.mass", "pid")]["rho_metric"]) > 0.9
    assert sum(res["controllers"][c]["successes"] for c in ("pid", "proposed")) < 24
    assert (out / "report" / "metrics-box.png").stat().st_size > 0
    assert (out / "report" / "metrics-ecdf.png").stat().st_size > 0
    md = (out / "report" / "report.md").read_text()
    assert (
        "Wilson" in md and "bootstrap" in md and "uamkit run paper-attitude-s1 --controller" in md
    )


@pytest.mark.parametrize(
    "name",
    ["uamkit.study", "uamkit.study.spec", "uamkit.runs.sampling", "uamkit.runs.metrics"]
    + ["uamkit.study.stats", "uamkit.study.ranking"],
)
def test_docstring_examples(name: str) -> None:
    import doctest
    import importlib

    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.attempted >= 1 and result.failed == 0
