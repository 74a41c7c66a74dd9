"""``uamkit.reproduce``: figures, results.json and a report computed from the runs.

``uamkit.reproduce`` piece by piece: the report, tables, results.json and claims built
from given runs, without the figures, the animation and the robustness re-runs of a whole
reproduction (found by mutation testing, TESTING.md).

The paper runs themselves are cheap (six 50 s runs in about a second); what makes
``reproduce()`` slow is drawing. The tests here run the six SPEC runs once and feed them
(or synthetic runs where a branch needs numbers the SPEC runs do not have) to the
functions that build the outputs, and check every number against a computation of its own.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace
from typing import Any, cast

import numpy as np
import pytest

import uamkit
from uamkit import claims
from uamkit import reproduce as R
from uamkit.plots import quat_to_rot
from uamkit.reproduce import (
    ANIMATION,
    ANIMATION_OPTIONS,
    CONTROLLERS,
    EXPERIMENTS,
    FIGURES,
    reproduce,
)

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def out_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One reproduction per test session (6 × 50 s simulations plus the figures)."""
    return reproduce(tmp_path_factory.mktemp("reproduce") / "out")


@pytest.fixture(scope="module")
def report(out_dir: Path) -> str:
    return (out_dir / "report.md").read_text(encoding="utf-8")


@pytest.fixture(scope="module")
def doc(out_dir: Path) -> dict[str, Any]:
    def no_nan(name: str) -> None:
        raise AssertionError(f"results.json holds {name}, which is not JSON")

    text = (out_dir / "results.json").read_text(encoding="utf-8")
    return dict(json.loads(text, parse_constant=no_nan))


@pytest.fixture(scope="module")
def direct() -> dict[tuple[str, str], uamkit.Result]:
    """The same runs through ``simulate`` one by one (not ``run_batch``)."""
    return {
        (e.scenario, c): uamkit.simulate(e.scenario, c) for e in EXPERIMENTS for c in CONTROLLERS
    }


def table_section(report: str, number: int) -> str:
    match = re.search(rf"^## Table {number} .*?(?=^## |\Z)", report, re.M | re.S)
    assert match, f"no section for Table {number}"
    return match.group(0)


def table_rows(section: str) -> list[list[str]]:
    """The data rows (cells stripped) of the first Markdown table in ``section``."""
    lines = [ln for ln in section.splitlines() if ln.startswith("|")]
    assert len(lines) >= 2 and set(lines[1].replace("|", "")) <= {"-", " "}
    return [[c.strip() for c in ln.strip("|").split("|")] for ln in lines[2:]]


def test_every_figure_is_a_real_png(out_dir: Path) -> None:
    assert set(FIGURES.values()) == {
        "fig2_position.png",
        "fig3_attitude_s1.png",
        "fig4_attitude_s2.png",
        "fig5_estimates.png",
        "path3d.png",
    }
    for name in FIGURES.values():
        data = (out_dir / name).read_bytes()
        assert data[:8] == PNG_MAGIC, name
        assert len(data) > 10_000, name


def test_s1_animation_is_a_gif_linked_from_the_report(out_dir: Path, report: str) -> None:
    from PIL import Image

    from uamkit.animate import n_frames

    with Image.open(out_dir / ANIMATION) as im:
        assert im.format == "GIF"
        assert im.size == tuple(ANIMATION_OPTIONS["size"])
        assert im.n_frames == n_frames(50.0, 5, 5.0) == 51
    assert f"![flight, scenario 1]({ANIMATION})" in report


def test_three_tables_of_six_rows(report: str) -> None:
    for exp in EXPERIMENTS:
        rows = table_rows(table_section(report, exp.table))
        assert len(rows) == 6, exp.table
        assert [(r[0], r[1]) for r in rows] == [(a, c) for a in exp.axes for c in CONTROLLERS]


def test_report_numbers_equal_simulate(
    report: str, doc: dict[str, Any], direct: dict[tuple[str, str], uamkit.Result]
) -> None:
    """The report is computed: every 'ours' equals a fresh ``simulate`` of the same run."""
    for exp, table in zip(EXPERIMENTS, doc["tables"], strict=True):
        assert table["table"] == exp.table and table["scenario"] == exp.scenario
        md_rows = table_rows(table_section(report, exp.table))
        for md, js in zip(md_rows, table["rows"], strict=True):
            axis = exp.axes.index(js["axis"])
            ours = float(direct[(exp.scenario, js["controller"])].rmse()[exp.metric][axis])
            paper = exp.paper[js["controller"]][axis]
            assert js["ours"] == ours  # results.json: exact
            assert js["paper"] == paper
            assert float(md[2]) == pytest.approx(ours, rel=1e-3)  # report: 4 digits
            assert float(md[3]) == pytest.approx(paper, rel=1e-6)
            assert float(md[4]) == pytest.approx(ours / paper, rel=1e-2)


def test_claims_are_computed(
    report: str, doc: dict[str, Any], direct: dict[tuple[str, str], uamkit.Result]
) -> None:
    for exp, table in zip(EXPERIMENTS, doc["tables"], strict=True):
        prop = direct[(exp.scenario, "proposed")].rmse()[exp.metric]
        base = direct[(exp.scenario, "baseline")].rmse()[exp.metric]
        holds = bool(np.all(prop < base))
        assert table["claim_ours"]["holds"] is holds
        paper_holds = all(
            p < b for p, b in zip(exp.paper["proposed"], exp.paper["baseline"], strict=True)
        )
        assert table["claim_paper"]["holds"] is paper_holds
        claim = [
            ln for ln in table_section(report, exp.table).splitlines() if ln.startswith("**Claim")
        ]
        assert len(claim) == 1
        assert (": holds in our run" in claim[0]) is holds
    # The paper's own Table 2 has z equal for both controllers: not strictly smaller.
    assert doc["tables"][0]["claim_paper"]["failing_axes"] == ["z"]


def test_estimate_settling_equals_simulate(
    report: str, doc: dict[str, Any], direct: dict[tuple[str, str], uamkit.Result]
) -> None:
    rows = doc["estimates"]
    assert {(r["scenario"], r["controller"]) for r in rows} == {
        (e.scenario, c) for e in EXPERIMENTS if e.metric == "attitude" for c in CONTROLLERS
    }
    section = report[report.index("## Fig. 5") :]
    section = section[: section.index("\n## ")]
    md_rows = table_rows(section)
    assert len(md_rows) == len(rows)
    for js, md in zip(rows, md_rows, strict=True):
        expected = direct[(js["scenario"], js["controller"])].summary()["estimate_settling"]
        assert js["settling"] == expected
        assert md[3] == ("—" if expected is None else f"{expected:.4g}")
        tau1 = direct[(js["scenario"], js["controller"])].tau_ext[:, 0]
        assert js["tolerance"] == pytest.approx(max(0.1 * float(np.mean(np.abs(tau1))), 0.01))
    assert "~10 s" in section.replace("≈ ", "~") and "~20 s" in section.replace("≈ ", "~")


def test_report_says_the_baseline_is_a_reconstruction(report: str) -> None:
    assert "our reconstruction" in report[: report.index("## Table 2")]
    for exp in EXPERIMENTS:
        assert "our reconstruction" in table_section(report, exp.table)
    assert "our reconstruction" in report[report.index("## Fig. 5") :]
    assert "SPEC §5b" in report


def test_report_lists_the_scenarios(
    report: str, direct: dict[tuple[str, str], uamkit.Result]
) -> None:
    section = report[report.index("## Scenario definitions") :]
    for exp in EXPERIMENTS:
        sc = direct[(exp.scenario, "proposed")].scenario
        assert f"<code>{exp.scenario}</code>" in section
        assert f'name = "{exp.scenario}"' in section
        assert f"({len(direct[(exp.scenario, 'proposed')].t)} rows)" in section
        assert sc.description in section
    assert "X_d(t) = (2 sin 0.2t, 2(1 − cos 0.2t), 1.5 − cos 0.1t)" in section


def test_results_json_holds_every_run(
    doc: dict[str, Any], direct: dict[tuple[str, str], uamkit.Result]
) -> None:
    runs = {(r["scenario"], r["controller"]): r for r in doc["runs"]}
    assert set(runs) == set(direct)
    for key, r in runs.items():
        expected = direct[key].summary()
        for name, value in expected.items():
            if value is None:
                assert r["summary"][name] is None
            else:
                assert np.allclose(r["summary"][name], value, rtol=0, atol=0), name


def test_quat_to_rot_is_zyx() -> None:
    """The 3-D figure's attitude: R(q) = Rz(ψ) Ry(θ) Rx(φ) for q = quat_from_euler(φ, θ, ψ)."""
    phi, theta, psi = 0.3, -0.2, 1.1
    c, s = math.cos, math.sin
    rx = np.array([[1, 0, 0], [0, c(phi), -s(phi)], [0, s(phi), c(phi)]])
    ry = np.array([[c(theta), 0, s(theta)], [0, 1, 0], [-s(theta), 0, c(theta)]])
    rz = np.array([[c(psi), -s(psi), 0], [s(psi), c(psi), 0], [0, 0, 1]])
    q = np.asarray(uamkit.quat_from_euler([phi, theta, psi]))
    assert np.allclose(quat_to_rot(q), rz @ ry @ rx, atol=1e-12)
    assert quat_to_rot(np.stack([q, q])).shape == (2, 3, 3)


def test_robustness_check_is_in_the_report_and_agrees_with_direct_runs(
    doc: dict[str, Any], report: str, direct: dict[tuple[str, str], uamkit.Result]
) -> None:
    from uamkit import claims

    rob = doc["robustness"]
    assert [t["table"] for t in rob["tables"]] == [e.table for e in EXPERIMENTS]
    for exp, table in zip(EXPERIMENTS, rob["tables"], strict=True):
        rows = {r["variant"]: r for r in table["variants"]}
        assert list(rows) == [v.key for v in claims.VARIANTS if v.applies(exp.scenario)]
        assert ("actuated-arm" in rows) is (exp.scenario == "paper-attitude-s1")
        # the SPEC variant is the reproduction itself
        for c in CONTROLLERS:
            want = direct[(exp.scenario, c)].rmse()[exp.metric]
            assert rows["spec"][c]["rmse"] == list(want)
        # one variant, re-run here through simulate, gives the same numbers
        for c in CONTROLLERS:
            sc = claims.variant_scenario(claims.VARIANTS[-1], exp.scenario, c)
            want = uamkit.simulate(sc).rmse()[exp.metric]
            assert rows[claims.VARIANTS[-1].key][c]["rmse"] == list(want)
        assert table["holds_in"] == sum(r["holds"] for r in rows.values())
        assert f"### Table {exp.table} (`{exp.scenario}`): the claim holds in " in report
    assert "## How robust are the claims?" in report


ResultMap = dict[tuple[str, str], uamkit.Result]
S1, S2, POS = "paper-attitude-s1", "paper-attitude-s2", "paper-position"


@pytest.fixture(scope="module")
def results() -> ResultMap:
    return R.run_experiments()


@pytest.fixture(scope="module")
def sensed() -> R.SensedMap:
    return R.run_sensing()


@pytest.fixture(scope="module")
def arm() -> R.ArmMap:
    return R.run_arm()


@pytest.fixture(scope="module")
def doc_reproduce(results: ResultMap) -> dict[str, Any]:
    return R.results_document(results)


# --- synthetic runs -----------------------------------------------------------------


@dataclass
class FakeRun:
    """What ``estimate_rows`` reads of a :class:`uamkit.Result`."""

    controller: str
    t: np.ndarray
    tau_ext: np.ndarray
    f_hat: np.ndarray
    delta_hat: np.ndarray
    mass: np.ndarray
    metrics: dict[str, Any] = field(default_factory=dict)

    def summary(self) -> dict[str, Any]:
        return dict(self.metrics)


def fake_run(
    controller: str,
    tau1: np.ndarray,
    f1: np.ndarray,
    settling: float | None,
    *,
    d1: float = 0.0,
    mass: float = 2.0,
) -> FakeRun:
    n = len(tau1)
    t = np.arange(n, dtype=float)  # 1 s per row
    zeros = np.zeros((n, 3))
    tau = zeros.copy()
    tau[:, 0] = tau1
    f = zeros.copy()
    f[:, 0] = f1
    delta = zeros.copy()
    delta[:, 0] = d1
    return FakeRun(
        controller,
        t,
        tau,
        f,
        delta,
        np.full(n, mass),
        {"estimate_settling": settling, "estimate_rmse": [0.5, 0.25, 0.125]},
    )


# --- running ------------------------------------------------------------------------


def test_run_experiments_runs_every_pair_in_chunks_of_workers(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    calls: list[tuple[list[tuple[str, str]], int | None]] = []

    def fake_batch(items: list[tuple[uamkit.Scenario, str]], workers: int | None) -> list[Any]:
        calls.append(([(sc.name, c) for sc, c in items], workers))
        return [f"{sc.name}/{c}" for sc, c in items]

    monkeypatch.setattr(uamkit, "run_batch", fake_batch)
    pairs = [(e.scenario, c) for e in R.EXPERIMENTS for c in R.CONTROLLERS]
    assert pairs[:2] == [(POS, "proposed"), (POS, "baseline")] and len(pairs) == 6

    ticks: list[int] = []
    got = R.run_experiments(workers=4, tick=ticks.append)
    assert [c for c, _ in calls] == [pairs[:4], pairs[4:]]
    assert [w for _, w in calls] == [4, 4]
    assert ticks == [4, 2]
    assert list(got) == pairs
    assert all(got[(s, c)] == f"{s}/{c}" for s, c in pairs)

    # default chunk: one per core; no core count: one pair at a time; no tick needed
    calls.clear()
    monkeypatch.setattr(R.os, "cpu_count", lambda: 5)
    R.run_experiments()
    assert [len(c) for c, _ in calls] == [5, 1] and [w for _, w in calls] == [None, None]
    calls.clear()
    monkeypatch.setattr(R.os, "cpu_count", lambda: None)
    ticks.clear()
    R.run_experiments(tick=ticks.append)
    assert [len(c) for c, _ in calls] == [1] * 6 and ticks == [1] * 6
    calls.clear()
    R.run_experiments(workers=0)  # 0 means "default" too, never a chunk of 0
    assert [len(c) for c, _ in calls] == [1] * 6


def test_run_experiments_are_the_spec_runs(results: ResultMap) -> None:
    assert list(results) == [(e.scenario, c) for e in R.EXPERIMENTS for c in R.CONTROLLERS]
    for (s, c), r in results.items():
        assert (r.scenario.name, r.controller, len(r.t)) == (s, c, 5001)
    again = uamkit.simulate(S2, "baseline")
    assert np.array_equal(results[(S2, "baseline")].euler, again.euler)


def test_run_sensing_keeps_a_divergence_as_its_error(monkeypatch: pytest.MonkeyPatch) -> None:
    calls: list[tuple[str, str]] = []
    err = uamkit.DivergenceError("diverged at t = 2 s", time=2.0)

    def fake_simulate(scen: str, c: str) -> Any:
        calls.append((scen, c))
        if (scen, c) == ("paper-attitude-s1-gnss", "baseline"):
            raise err
        return f"{scen}/{c}"

    monkeypatch.setattr(uamkit, "simulate", fake_simulate)
    out = R.run_sensing()
    want = [(s, c) for s, _ in R.SENSING for c in R.CONTROLLERS]
    assert calls == want and list(out) == want
    assert out[("paper-attitude-s1-gnss", "baseline")] is err
    assert out[("paper-attitude-s1-mocap", "proposed")] == "paper-attitude-s1-mocap/proposed"


# --- numbers ------------------------------------------------------------------------


def test_row_ratio() -> None:
    assert R.Row("x", "proposed", 0.3, 0.2).ratio == pytest.approx(1.5)
    assert R.Row("x", "proposed", 0.3, 0.0).ratio == math.inf


def test_table_rows_are_axis_major_with_the_runs_rmse(results: ResultMap) -> None:
    for exp in R.EXPERIMENTS:
        rows = R.table_rows(exp, results)
        want = [
            R.Row(
                a,
                c,
                float(results[(exp.scenario, c)].rmse()[exp.metric][i]),
                exp.paper[c][i],
            )
            for i, a in enumerate(exp.axes)
            for c in R.CONTROLLERS
        ]
        assert rows == want


def test_claim_check_is_strict_per_axis() -> None:
    got = R.claim_check({"proposed": [1.0, 2.0, 3.0], "baseline": [2.0, 2.0, 1.0]}, "abc")
    assert got == {
        "holds": False,
        "failing_axes": ["b", "c"],
        "comparisons": [
            {"axis": "a", "proposed": 1.0, "baseline": 2.0, "holds": True},
            {"axis": "b", "proposed": 2.0, "baseline": 2.0, "holds": False},
            {"axis": "c", "proposed": 3.0, "baseline": 1.0, "holds": False},
        ],
    }
    ok = R.claim_check({"proposed": [0.1, 0.2], "baseline": [0.3, 0.4]}, ("x", "y"))
    assert ok["holds"] is True and ok["failing_axes"] == []
    assert [c["holds"] for c in ok["comparisons"]] == [True, True]


def test_step_time_is_the_largest_jump_above_the_tolerance() -> None:
    t = np.array([0.0, 0.5, 1.0, 1.5, 2.0])
    tau = np.array([0.0, 0.25, 0.25, 0.75, 0.75])  # jumps 0.25 at 0.5 s, 0.5 at 1.5 s
    assert R._step_time(t, tau, 0.3) == 1.5
    assert R._step_time(t, tau, 0.49) == 1.5
    assert R._step_time(t, tau, 0.5) is None  # not larger than the tolerance
    assert R._step_time(t, -tau, 0.3) == 1.5  # a step down is a step
    assert R._step_time(t[:1], tau[:1], 0.0) is None
    assert R._step_time(t[:2], tau[:2], 0.05) == 0.5


def test_tail_mean_covers_the_last_window_seconds() -> None:
    t = np.arange(21, dtype=float)  # 0..20 s
    err = t.copy()
    assert R._tail_mean(t, err) == pytest.approx(15.0)  # mean of 10..20, both included
    assert R._tail_mean(t, err, window=4.0) == pytest.approx(18.0)  # 16..20
    assert R._tail_mean(t, err, window=0.0) == 20.0


def test_estimate_rows_from_the_spec_runs(results: ResultMap) -> None:
    rows = R.estimate_rows(results)
    assert [(r["scenario"], r["controller"]) for r in rows] == [
        (S1, "proposed"),
        (S1, "baseline"),
        (S2, "proposed"),
        (S2, "baseline"),
    ]
    for row in rows:
        r = results[(row["scenario"], row["controller"])]
        tau1 = r.tau_ext[:, 0]
        tol = max(0.1 * float(np.mean(np.abs(tau1))), 0.01)
        tail = r.t >= r.t[-1] - 10.0
        assert row["figure"] == ("5a" if row["scenario"] == S1 else "5b")
        assert row["tolerance"] == pytest.approx(tol, rel=1e-12)
        assert row["settling"] == r.summary()["estimate_settling"]
        assert row["estimate_rmse_1"] == float(r.summary()["estimate_rmse"][0])
        bias = float(np.mean((r.f_hat[:, 0] - tau1)[tail]))
        assert row["bias_last_10s"] == pytest.approx(bias, rel=1e-12)
        if row["controller"] == "proposed":
            total = r.f_hat[:, 0] - r.mass * r.delta_hat[:, 0] - tau1
            want = float(np.mean(total[tail]))
            assert row["compensation_bias_last_10s"] == pytest.approx(want, rel=1e-12)
            assert abs(want - bias) > 1e-3  # m Δ̂ matters: not the same number
        else:
            assert row["compensation_bias_last_10s"] is None
        assert row["paper"] == R.PAPER_ESTIMATE[row["scenario"]][row["controller"]]
    # scenario 1: a constant torque (no step); scenario 2: the step of 0.15 N·m at 30 s
    assert [r["step_time"] for r in rows] == [None, None, 30.0, 30.0]
    assert rows[0]["tolerance"] == pytest.approx(0.025)


def test_estimate_rows_settling_step_and_recovery_from_given_logs() -> None:
    # 0.1 N·m for 20 rows, 0.3 N·m after (a step at t = 20 s); mean |τ| = 0.2 → tol 0.02
    tau1 = np.r_[np.full(20, 0.1), np.full(20, 0.3)]
    runs: dict[tuple[str, str], Any] = {
        (S1, "proposed"): fake_run("proposed", tau1, tau1 + 0.5, 25.0, d1=0.25, mass=2.0),
        (S1, "baseline"): fake_run("baseline", tau1, tau1 - 0.2, 15.0),
        (S2, "proposed"): fake_run("proposed", np.full(40, 0.001), np.zeros(40), None),
        (S2, "baseline"): fake_run("baseline", np.full(40, 0.001), np.zeros(40), 20.0),
    }
    rows = R.estimate_rows(cast(ResultMap, runs))
    p1, b1, p2, b2 = rows
    assert (p1["tolerance"], p1["step_time"], p1["settling"]) == (
        pytest.approx(0.02),
        20.0,
        25.0,
    )
    assert p1["recovery"] == 5.0
    assert b1["step_time"] == 20.0 and b1["recovery"] is None  # settled before the step
    assert p1["bias_last_10s"] == pytest.approx(0.5)
    assert p1["compensation_bias_last_10s"] == pytest.approx(0.5 - 2.0 * 0.25)
    assert b1["bias_last_10s"] == pytest.approx(-0.2)
    assert p1["estimate_rmse_1"] == 0.5 and isinstance(p1["estimate_rmse_1"], float)
    # a tiny torque: the floor of the tolerance, no step, never settled
    assert p2["tolerance"] == 0.01 and p2["step_time"] is None
    assert (p2["settling"], p2["recovery"]) == (None, None)
    assert (b2["settling"], b2["recovery"]) == (20.0, None)
    assert isinstance(b2["settling"], float)
    # the step exactly at the settling time: recovery 0
    runs[(S1, "proposed")] = fake_run("proposed", tau1, tau1, 20.0)
    assert R.estimate_rows(cast(ResultMap, runs))[0]["recovery"] == 0.0


def test_estimate_claims_cover_every_case() -> None:
    def claim(p: float | None, b: float | None) -> Any:
        rows = [
            {"scenario": "s", "controller": "proposed", "settling": p},
            {"scenario": "s", "controller": "baseline", "settling": b},
        ]
        return R._estimate_claims(rows)["s"]

    assert claim(None, None) == {"holds": None, "proposed": None, "baseline": None}
    assert claim(5.0, None) == {"holds": True, "proposed": 5.0, "baseline": None}
    assert claim(None, 5.0)["holds"] is False
    assert claim(5.0, 6.0)["holds"] is True
    assert claim(6.0, 5.0)["holds"] is False
    assert claim(5.0, 5.0)["holds"] is False  # "before": strictly
    rows = [
        {"scenario": "b", "controller": "proposed", "settling": 1.0},
        {"scenario": "a", "controller": "proposed", "settling": None},
        {"scenario": "b", "controller": "baseline", "settling": 2.0},
    ]
    got = R._estimate_claims(rows)
    assert list(got) == ["b", "a"]
    assert got["b"] == {"holds": True, "proposed": 1.0, "baseline": 2.0}
    assert got["a"] == {"holds": None, "proposed": None, "baseline": None}


def test_jsonable_turns_numpy_into_plain_json() -> None:
    value = {
        1: np.array([1.5, np.nan]),
        "b": (np.float64(2.5), np.int64(3), True, None, "s"),
        "c": [math.inf, -math.inf, 7],
        "d": {"e": np.bool_(True), "f": np.float32(0.5)},
    }
    got = R.jsonable(value)
    assert got == {
        "1": [1.5, None],
        "b": [2.5, 3, True, None, "s"],
        "c": [None, None, 7],
        "d": {"e": True, "f": 0.5},
    }
    assert type(got["b"][1]) is int and type(got["b"][2]) is bool and type(got["c"][2]) is int
    assert type(got["b"][0]) is float and type(got["d"]["e"]) is bool
    assert R.jsonable(True) is True and R.jsonable(2) == 2 and R.jsonable(None) is None
    json.dumps(got, allow_nan=False)


def test_robustness_reuses_the_spec_runs_and_builds_the_document(
    monkeypatch: pytest.MonkeyPatch, results: ResultMap
) -> None:
    seen: dict[str, Any] = {}
    outcomes = {
        (v.key, e.scenario, c): {"rmse": [1.0, 2.0, 3.0] if c == "proposed" else [2.0, 3.0, 4.0]}
        for v in claims.VARIANTS
        for e in R.EXPERIMENTS
        for c in R.CONTROLLERS
    }

    def fake_run_variants(experiments: Any, controllers: Any, **kw: Any) -> Any:
        seen.update(experiments=experiments, controllers=controllers, **kw)
        return outcomes

    monkeypatch.setattr(claims, "run_variants", fake_run_variants)
    tick = [].append
    doc = R.robustness(results, workers=3, tick=tick)
    assert seen == {
        "experiments": [(POS, "position"), (S1, "attitude"), (S2, "attitude")],
        "controllers": R.CONTROLLERS,
        "workers": 3,
        "tick": tick,
        "skip": results,
    }
    assert doc == claims.robustness_document(
        outcomes,
        [(2, POS, ("x", "y", "z")), (3, S1, ("φ", "θ", "ψ")), (4, S2, ("φ", "θ", "ψ"))],
    )
    assert [t["table"] for t in doc["tables"]] == [2, 3, 4]


# --- results.json -------------------------------------------------------------------


def test_results_document_tables(results: ResultMap) -> None:
    doc = R.results_document(results)
    assert [t["table"] for t in doc["tables"]] == [2, 3, 4]
    for exp, t in zip(R.EXPERIMENTS, doc["tables"], strict=True):
        assert {k: t[k] for k in ("table", "figure", "scenario", "metric", "unit", "title")} == {
            "table": exp.table,
            "figure": exp.figure,
            "scenario": exp.scenario,
            "metric": exp.metric,
            "unit": exp.unit,
            "title": exp.title,
        }
        assert t["claim"] == "proposed < baseline on every axis"
        ours = {c: results[(exp.scenario, c)].rmse()[exp.metric] for c in R.CONTROLLERS}
        assert t["rows"] == [
            {
                "axis": a,
                "controller": c,
                "ours": float(ours[c][i]),
                "paper": exp.paper[c][i],
                "ratio": float(ours[c][i]) / exp.paper[c][i],
            }
            for i, a in enumerate(exp.axes)
            for c in R.CONTROLLERS
        ]
        assert t["claim_ours"] == R.claim_check(
            {c: [float(v) for v in ours[c]] for c in R.CONTROLLERS}, exp.axes
        )
        assert t["claim_paper"] == R.claim_check(exp.paper, exp.axes)
    # the paper's own Table 2: z equal for both controllers, so not strictly smaller
    assert doc["tables"][0]["claim_paper"]["failing_axes"] == ["z"]
    assert doc["tables"][1]["claim_paper"]["holds"] is True


def test_results_document_runs_estimates_and_keys(results: ResultMap) -> None:
    doc = R.results_document(results)  # not the fixture: mutmut maps calls to the test
    assert list(doc) == [
        "uamkit_version",
        "baseline_note",
        "tables",
        "estimates",
        "estimate_claims",
        "runs",
        "figures",
    ]
    assert doc["uamkit_version"] == uamkit.__version__
    assert doc["baseline_note"] == (
        "The baseline [23] is our reconstruction (SPEC §5b); the paper gives no equations for it."
    )
    assert doc["estimates"] == R.jsonable(R.estimate_rows(results))
    assert doc["estimate_claims"] == {
        S1: {"holds": None, "proposed": None, "baseline": None},
        S2: {"holds": None, "proposed": None, "baseline": None},
    }
    assert doc["figures"] == {
        "fig2": "fig2_position.png",
        "fig3": "fig3_attitude_s1.png",
        "fig4": "fig4_attitude_s2.png",
        "fig5": "fig5_estimates.png",
        "path3d": "path3d.png",
    }
    assert [(r["scenario"], r["controller"]) for r in doc["runs"]] == list(results)
    for run in doc["runs"]:
        r = results[(run["scenario"], run["controller"])]
        assert (run["rows"], run["duration"]) == (5001, 50.0)
        assert run["rmse"] == {k: [float(x) for x in v] for k, v in r.rmse().items()}
        assert run["summary"] == R.jsonable(r.summary())
    json.dumps(doc, allow_nan=False)


def test_results_document_with_robustness(results: ResultMap) -> None:
    rob = {"claim": "c", "tables": [{"x": np.float64(0.5)}]}
    got = R.results_document(results, rob)
    assert list(got)[-1] == "robustness"
    assert got["robustness"] == {"claim": "c", "tables": [{"x": 0.5}]}
    assert "robustness" not in R.results_document(results, None)


# --- report text --------------------------------------------------------------------


def test_number_formats() -> None:
    assert R.fmt(None) == "—"
    assert R.fmt(0.123456) == "0.1235"
    assert R.fmt(12345.6) == "1.235e+04"
    assert R.fmt(0.0) == "0"
    assert R._fmt_time(None) == "never"
    assert R._fmt_time(12.345678) == "12.35 s"
    assert R._fmt_paper(6.1043e-4) == "0.00061043"
    assert R._fmt_paper(0.123456789) == "0.12346"


def section(report: str, heading: str) -> list[str]:
    """The lines of the section that starts with ``heading`` (up to the next '## ')."""
    lines = report.splitlines()
    start = lines.index(heading)
    end = next((i for i in range(start + 1, len(lines)) if lines[i].startswith("## ")), len(lines))
    return lines[start:end]


def test_claim_line_states_the_verdicts_and_every_comparison() -> None:
    table = {
        "table": 7,
        "claim_ours": R.claim_check({"proposed": [1.0, 3.0], "baseline": [2.0, 3.0]}, "ab"),
        "claim_paper": R.claim_check({"proposed": [1.0, 4.0], "baseline": [2.0, 3.0]}, "ab"),
    }
    assert R._claim_line(table) == (
        '**Claim "proposed < baseline on every axis" (Table 7): does not hold (fails on b) '
        "in our run** (a: 1 < 2; b: 3 ≥ 3). In the paper's own numbers it does not hold "
        "strictly (fails on b)."
    )
    table["claim_ours"] = R.claim_check({"proposed": [1.0, 2.0], "baseline": [2.0, 3.0]}, "ab")
    table["claim_paper"] = table["claim_ours"]
    assert R._claim_line(table) == (
        '**Claim "proposed < baseline on every axis" (Table 7): holds in our run** '
        "(a: 1 < 2; b: 2 < 3). In the paper's own numbers it holds."
    )
    table["claim_ours"] = R.claim_check({"proposed": [3.0, 4.0], "baseline": [2.0, 3.0]}, "ab")
    assert "does not hold (fails on a, b) in our run** (a: 3 ≥ 2; b: 4 ≥ 3)" in R._claim_line(table)


def test_report_tables_state_our_numbers_and_the_papers(
    doc_reproduce: dict[str, Any], results: ResultMap
) -> None:
    report = R.render_report(doc_reproduce, results)
    texts = {
        "position": "Scenario `paper-position`; RMSE over all rows of `x − x_d` (world frame, m).",
        "attitude": "Scenario `{}`; RMSE over all rows of `Φ − Φ_ref` (ZYX Euler angles, rad), "
        "each controller against its own reference (Φ_r proposed, Φ_0 baseline).",
    }
    for exp, t in zip(R.EXPERIMENTS, doc_reproduce["tables"], strict=True):
        lines = section(report, f"## Table {exp.table} — {exp.title}")
        u = exp.unit
        ours = {c: results[(exp.scenario, c)].rmse()[exp.metric] for c in R.CONTROLLERS}
        rows = [
            f"| {a} | {c} | {float(ours[c][i]):.4g} | {exp.paper[c][i]:.5g} | "
            f"{float(ours[c][i]) / exp.paper[c][i]:.3g} |"
            for i, a in enumerate(exp.axes)
            for c in R.CONTROLLERS
        ]
        assert lines == [
            f"## Table {exp.table} — {exp.title}",
            "",
            texts[exp.metric].format(exp.scenario),
            "Baseline = our reconstruction of [23] (SPEC §5b).",
            "",
            f"| axis | controller | ours ({u}) | paper ({u}) | ours / paper |",
            "|---|---|---|---|---|",
            *rows,
            "",
            R._claim_line(t),
            "",
            f"![Fig. {exp.figure}]({R.FIGURES[f'fig{exp.figure}']})",
            "",
        ]
        # the verdict, recomputed: our runs hold the claim on every axis
        holds = all(ours["proposed"] < ours["baseline"])
        assert (f"(Table {exp.table}): holds in our run**" in lines[-4]) is holds
    table2 = section(report, f"## Table 2 — {R.EXPERIMENTS[0].title}")
    assert table2[-4].endswith("In the paper's own numbers it does not hold strictly (fails on z).")


def test_report_head_and_the_reconstruction_notice(
    doc_reproduce: dict[str, Any], results: ResultMap
) -> None:
    report = R.render_report(doc_reproduce, results)
    lines = report.splitlines()
    assert lines[:3] == ["# Reproduction of the paper's §IV (Tables 2–4, Figs. 2–5)", "", lines[2]]
    assert lines[2] == (
        f"Generated by `uamkit reproduce` (uamkit {uamkit.__version__}). Every number "
        "labelled *ours* is computed by this run (also in `results.json`); the paper's "
        "numbers are quoted from its Tables 2–4 and text. The paper's scenario details are "
        "unknown; ours are fixed by SPEC §4/§6 (below), so the claims, not the exact "
        "numbers, are what can be compared."
    )
    assert lines[3:7] == [
        "",
        f"> {R.BASELINE_STATEMENT}",
        "",
        f"## Table 2 — {R.EXPERIMENTS[0].title}",
    ]
    assert "SPEC §5b" in R.BASELINE_STATEMENT and "our reconstruction" in R.BASELINE_STATEMENT
    assert report.endswith("</details>\n") and not report.endswith("\n\n")
    # no sensing and no robustness in the document: neither section
    assert "## With sensing (SPEC §10)" not in lines
    assert "## How robust are the claims?" not in lines


def test_report_path_and_animation_sections(
    doc_reproduce: dict[str, Any], results: ResultMap
) -> None:
    report = R.render_report(doc_reproduce, results)
    assert section(report, "## 3-D path") == [
        "## 3-D path",
        "",
        "Reference and flown paths of both controllers in the first attitude scenario, "
        "with the body and the arm (frame origins o0–o4 from `uamkit.arm_points`) drawn "
        "at a few instants. Baseline = our reconstruction of [23] (SPEC §5b).",
        "",
        "![3-D path](path3d.png)",
        "",
    ]
    assert section(report, "## Animation") == [
        "## Animation",
        "",
        "[`flight_s1.gif`](flight_s1.gif): the first attitude scenario flown by the proposed "
        "controller, 5x real time at 5 frames/s, drawn from the logged run: body and "
        "rotors, arm and payload (from `uamkit.arm_points`), reference and flown path, "
        "disturbance arrows, position and attitude errors.",
        "",
        "![flight, scenario 1](flight_s1.gif)",
        "",
    ]
    # the order of the sections
    heads = [ln for ln in report.splitlines() if ln.startswith("## ")]
    assert heads == [f"## Table {e.table} — {e.title}" for e in R.EXPERIMENTS] + [
        "## Fig. 5 — estimate of f_da,1 and its convergence",
        "## 3-D path",
        "## Animation",
        "## Scenario definitions used",
    ]


def test_report_scenario_definitions(results: ResultMap) -> None:
    lines = R._scenario_section(results)
    assert lines[:4] == ["## Scenario definitions used", "", R.SCENARIO_TEXT, ""]
    rest = "\n".join(lines[4:])
    blocks = re.findall(
        r"<details><summary><code>(.*?)</code>: (.*?) \((\d+) rows\)</summary>", rest
    )
    assert [b[0] for b in blocks] == [POS, S1, S2]  # each scenario once, in run order
    for name, desc, rows in blocks:
        r = results[(name, "proposed")]
        assert (desc, int(rows)) == (r.scenario.description, len(r.t))
    first = results[(POS, "proposed")]
    assert lines[4:12] == [
        f"<details><summary><code>{POS}</code>: {first.scenario.description} (5001 rows)</summary>",
        "",
        "```toml",
        first.scenario.to_toml().rstrip(),
        "```",
        "",
        "</details>",
        "",
    ]
    assert len(lines) == 4 + 3 * 8


def test_report_scenario_definitions_list_the_other_sections_runs(
    results: ResultMap, arm: R.ArmMap
) -> None:
    lines = R._scenario_section(results, arm.values())
    names = re.findall(r"<summary><code>(.*?)</code>", "\n".join(lines))
    # the actuated cases after the experiments, each name once (the s1 twin is S1)
    assert names == [POS, S1, S2, "paper-attitude-s1-actuated", "hover-reach"]
    r = arm[("s1", "actuated", "proposed")]
    assert r.scenario.to_toml().rstrip() in "\n".join(lines)
    assert 'actuation = "torque"' in r.scenario.to_toml()


def test_report_estimate_section(doc_reproduce: dict[str, Any]) -> None:
    d = dict(doc_reproduce)
    d["estimates"] = [
        {
            "figure": "5a",
            "scenario": S1,
            "controller": "proposed",
            "settling": 12.3456,
            "tolerance": 0.025,
            "step_time": None,
            "recovery": None,
            "estimate_rmse_1": 0.123456,
            "bias_last_10s": -0.0144,
            "compensation_bias_last_10s": 0.00512345,
            "paper": "≈ 10 s",
        },
        {
            "figure": "5b",
            "scenario": S2,
            "controller": "baseline",
            "settling": 40.0,
            "tolerance": 0.014,
            "step_time": 30.0,
            "recovery": 10.0,
            "estimate_rmse_1": 0.2,
            "bias_last_10s": 0.3,
            "compensation_bias_last_10s": None,
            "paper": "slower (no number)",
        },
    ]
    d["estimate_claims"] = {
        S1: {"holds": True, "proposed": 12.3456, "baseline": None},
        S2: {"holds": False, "proposed": None, "baseline": 40.0},
        "s3": {"holds": None, "proposed": None, "baseline": None},
    }
    assert R._estimate_section(d) == [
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
        f"| 5a | {S1} | proposed | 12.35 | 0.025 | — | — | 0.1235 | -0.0144 | ≈ 10 s |",
        f"| 5b | {S2} | baseline | 40 | 0.014 | 30 | 10 | 0.2 | 0.3 | slower (no number) |",
        "",
        "The proposed controller's *total* moment compensation f̂_1 − m Δ̂_1 (its torque "
        "holds + m Δ̂ − f̂) misses τ_ext,1 by 0.005123 N·m on average over the last 10 s of "
        f"{S1} (f̂_1 alone: -0.0144 N·m); the rest of the moment the loop rejects is the "
        "arm's internal moment and feedback.",
        "",
        '**Claim "the proposed estimate settles before the baseline\'s" '
        f"({S1}): holds in our run** (proposed settles: 12.35 s, baseline: never).",
        "",
        '**Claim "the proposed estimate settles before the baseline\'s" '
        f"({S2}): does not hold in our run** (proposed settles: never, baseline: 40 s).",
        "",
        '**Claim "the proposed estimate settles before the baseline\'s" '
        "(s3): undecided in our run: neither estimate settles** (proposed settles: never, "
        "baseline: never).",
        "",
        "![Fig. 5](fig5_estimates.png)",
        "",
    ]


def test_report_estimate_section_of_the_spec_runs(
    doc_reproduce: dict[str, Any], results: ResultMap
) -> None:
    report = R.render_report(doc_reproduce, results)
    lines = section(report, "## Fig. 5 — estimate of f_da,1 and its convergence")
    rows = [ln for ln in lines if ln.startswith("| 5")]
    assert len(rows) == 4
    for ln, est in zip(rows, R.estimate_rows(results), strict=True):
        cells = [c.strip() for c in ln.strip("|").split("|")]
        assert cells[:3] == [est["figure"], est["scenario"], est["controller"]]
        assert float(cells[4]) == pytest.approx(est["tolerance"], rel=1e-3)
        assert float(cells[7]) == pytest.approx(est["estimate_rmse_1"], rel=1e-3)
        assert float(cells[8]) == pytest.approx(est["bias_last_10s"], rel=1e-3)
        assert cells[9] == est["paper"]
    comp = [ln for ln in lines if ln.startswith("The proposed controller's *total*")]
    assert [S1 in comp[0], S2 in comp[1], len(comp)] == [True, True, 2]
    verdicts = [ln for ln in lines if ln.startswith('**Claim "the proposed estimate')]
    assert [v.split("): ")[1].split("**")[0] for v in verdicts] == [
        "undecided in our run: neither estimate settles"
    ] * 2


def test_report_with_sensing_and_robustness_sections(
    doc_reproduce: dict[str, Any], results: ResultMap, sensed: R.SensedMap
) -> None:
    d = dict(doc_reproduce)
    d["sensing"] = R.sensing_rows(sensed, results)
    outcomes = {
        (v.key, e.scenario, c): {"rmse": [1.0, 1.0, 1.0] if c == "proposed" else [2.0, 2.0, 2.0]}
        for v in claims.VARIANTS
        for e in R.EXPERIMENTS
        for c in R.CONTROLLERS
    }
    d["robustness"] = claims.robustness_document(
        outcomes, [(e.table, e.scenario, e.axes) for e in R.EXPERIMENTS]
    )
    report = R.render_report(d, results)
    sens = R.sensing_section(d["sensing"])
    rob = claims.robustness_section(d["robustness"])
    est = R._estimate_section(d)
    text = "\n".join(sens + est + rob)
    assert text in report
    heads = [ln for ln in report.splitlines() if ln.startswith("## ")]
    assert heads[3:6] == [
        "## With sensing (SPEC §10)",
        "## Fig. 5 — estimate of f_da,1 and its convergence",
        "## How robust are the claims?",
    ]
    # an empty sensing list: no section
    d["sensing"] = []
    assert "## With sensing" not in R.render_report(d, results)


# --- with sensing -------------------------------------------------------------------


def test_sensing_rows_beside_the_ideal_twins(sensed: R.SensedMap, results: ResultMap) -> None:
    runs = dict(sensed)
    err = uamkit.DivergenceError("diverged at t = 3.5 s: omega[0] = 1e9", time=3.5)
    runs[("paper-attitude-s2-mocap", "baseline")] = err
    rows = R.sensing_rows(runs, results)
    assert [(r["scenario"], r["controller"]) for r in rows] == [
        (s, c) for s, _ in R.SENSING for c in R.CONTROLLERS
    ]
    profiles = {"paper-attitude-s1-mocap": "mocap-lab", "paper-attitude-s2-mocap": "mocap-lab"}
    for row in rows:
        twin = dict(R.SENSING)[row["scenario"]]
        assert row["ideal_scenario"] == twin
        assert row["profile"] == profiles.get(row["scenario"], "gnss-imu")
        ideal = results[(twin, row["controller"])].rmse()
        assert row["attitude_rmse_ideal"] == [float(x) for x in ideal["attitude"]]
        assert row["position_rmse_ideal"] == [float(x) for x in ideal["position"]]
        r = runs[(row["scenario"], row["controller"])]
        if isinstance(r, uamkit.Result):
            assert row["attitude_rmse"] == [float(x) for x in r.rmse()["attitude"]]
            assert row["position_rmse"] == [float(x) for x in r.rmse()["position"]]
            assert (row["diverged_at"], row["diverged"]) == (None, None)
        else:
            assert (row["attitude_rmse"], row["position_rmse"]) == (None, None)
            assert (row["diverged_at"], row["diverged"]) == (r.time, str(r))
    assert rows[3]["diverged_at"] == 3.5
    assert rows[3]["diverged"] == "diverged at t = 3.5 s: omega[0] = 1e9"
    # with GNSS both runs diverge (a finding of the reproduction, SPEC §10)
    assert [r["diverged_at"] is not None for r in rows] == [False] * 3 + [True] * 3
    assert set(rows[0]) == {
        "scenario",
        "ideal_scenario",
        "profile",
        "controller",
        "diverged_at",
        "diverged",
        "attitude_rmse",
        "position_rmse",
        "attitude_rmse_ideal",
        "position_rmse_ideal",
    }
    json.dumps(rows, allow_nan=False)


def _sensing_row(scen: str, c: str, att: list[float] | None, t_div: float | None = None) -> Any:
    return {
        "scenario": scen,
        "profile": "mocap-lab",
        "controller": c,
        "diverged_at": t_div,
        "attitude_rmse": att,
        "attitude_rmse_ideal": [0.01, 0.02, 0.03],
        "position_rmse": None if att is None else [0.1, 0.2, 0.3],
        "position_rmse_ideal": [0.11, 0.21, 0.31],
    }


def test_sensing_section_table_and_verdicts() -> None:
    a, b, g = (s for s, _ in R.SENSING)
    rows = [
        _sensing_row(a, "proposed", [0.1, 0.2, 0.3]),
        _sensing_row(a, "baseline", [0.2, 0.3, 0.4]),
        _sensing_row(b, "proposed", [0.1, 0.5, 0.3]),
        _sensing_row(b, "baseline", [0.2, 0.3, 0.3]),
        _sensing_row(g, "proposed", None, 12.25),
        _sensing_row(g, "baseline", [0.2, 0.3, 0.4]),
    ]
    lines = R.sensing_section(rows)
    assert lines[0] == "## With sensing (SPEC §10)"
    assert lines[2] == (
        "The controllers see measurements instead of the true state: a MEMS IMU "
        "(ICM-42688-P class) at 1 kHz, a Mahony attitude estimate, and motion capture "
        "(`mocap-lab`: 1 mm, 100 Hz, 5 ms) or GNSS (`gnss-imu`: 0.3 m, 10 Hz, 100 ms) for "
        "position and velocity (profiles and sources in docs/model.md, Sensing). The RMSE "
        "is against the true state, as in Tables 2–4; *ideal* is the same controller on "
        "the scenario without `[sensors]`. Baseline = our reconstruction of [23] "
        "(SPEC §5b)."
    )
    assert lines[4:6] == [
        "| scenario | profile | controller | attitude φ / θ / ψ (rad) | ideal sensing (rad) "
        "| position x / y / z (m) | ideal sensing (m) |",
        "|---|---|---|---|---|---|---|",
    ]
    assert lines[6] == (
        f"| {a} | mocap-lab | proposed | 0.1 / 0.2 / 0.3 | 0.01 / 0.02 / 0.03 | "
        "0.1 / 0.2 / 0.3 | 0.11 / 0.21 / 0.31 |"
    )
    assert lines[10] == (
        f"| {g} | mocap-lab | proposed | diverged at t = 12.25 s | 0.01 / 0.02 / 0.03 | "
        "diverged at t = 12.25 s | 0.11 / 0.21 / 0.31 |"
    )
    claim = 'Claim "proposed < baseline on every axis" on the attitude with sensing'
    assert lines[12:] == [
        "",
        f"**{claim} ({a}): holds.**",
        "",
        f"**{claim} ({b}): does not hold (fails on θ, ψ).**",
        "",
        f"**{claim} ({g}): undecided: proposed diverged.**",
        "",
    ]
    rows[5] = _sensing_row(g, "baseline", None, 3.0)
    assert f"**{claim} ({g}): undecided: proposed and baseline diverged.**" in R.sensing_section(
        rows
    )


# --- figures and the whole run ------------------------------------------------------


def test_figure_builders_draw_the_right_runs_with_their_titles(
    monkeypatch: pytest.MonkeyPatch, results: ResultMap
) -> None:
    calls: list[tuple[str, Any, dict[str, Any]]] = []

    def recorder(name: str) -> Callable[..., str]:
        def build(arg: Any, **kw: Any) -> str:
            calls.append((name, arg, kw))
            return name

        return build

    for name in ("position_figure", "attitude_figure", "estimate_figure", "path3d_figure"):
        monkeypatch.setattr(R.plots, name, recorder(name))
    builders = R._figures(results)
    assert list(builders) == list(R.FIGURES)
    assert calls == []  # lazily: nothing drawn before it is asked for
    made = {k: b() for k, b in builders.items()}
    assert made == {
        "fig2": "position_figure",
        "fig3": "attitude_figure",
        "fig4": "attitude_figure",
        "fig5": "estimate_figure",
        "path3d": "path3d_figure",
    }

    def pair(s: str) -> list[uamkit.Result]:
        return [results[(s, "proposed")], results[(s, "baseline")]]

    assert calls[0] == (
        "position_figure",
        pair(POS),
        {"title": "Fig. 2 — position tracking (ideal attitude)"},
    )
    assert calls[1] == (
        "attitude_figure",
        pair(S1),
        {"title": "Fig. 3 — attitude tracking, first scenario"},
    )
    assert calls[2] == (
        "attitude_figure",
        pair(S2),
        {"title": "Fig. 4 — attitude tracking, second scenario"},
    )
    assert calls[3] == (
        "estimate_figure",
        {
            "(a) first scenario (constant τ_ext)": pair(S1),
            "(b) second scenario (time-varying τ_ext, step at 30 s)": pair(S2),
        },
        {"title": "Fig. 5 — estimate of f_da,1 by two controllers in two scenarios"},
    )
    assert calls[4] == (
        "path3d_figure",
        pair(S1),
        {"title": "3-D path and arm — first attitude scenario"},
    )


def _fake_pipeline(
    monkeypatch: pytest.MonkeyPatch, results: ResultMap, sensed: R.SensedMap, arm: R.ArmMap
) -> dict[str, Any]:
    """``reproduce()`` with the given runs, a synthetic robustness check, no drawing."""
    seen: dict[str, Any] = {"saved": [], "tuned": []}
    outcomes = {
        (v.key, e.scenario, c): {"rmse": [1.0, 1.0, 1.0] if c == "proposed" else [2.0, 2.0, 2.0]}
        for v in claims.VARIANTS
        for e in R.EXPERIMENTS
        for c in R.CONTROLLERS
    }
    checked = claims.robustness_document(
        outcomes, [(e.table, e.scenario, e.axes) for e in R.EXPERIMENTS]
    )
    seen["checked"] = checked

    def fake_experiments(workers: int | None = None, tick: Any = None) -> ResultMap:
        seen["workers"] = workers
        tick(len(results))
        return results

    def fake_robustness(res: ResultMap, workers: int | None = None, tick: Any = None) -> Any:
        assert res is results
        seen["rob_workers"] = workers
        applicable = sum(v.applies(e.scenario) for v in claims.VARIANTS for e in R.EXPERIMENTS)
        tick(len(R.CONTROLLERS) * applicable - len(results))
        return checked

    def fake_arm(workers: int | None = None) -> R.ArmMap:
        seen["arm_workers"] = workers
        return arm

    def fake_save(fig: Any, path: Path) -> Path:
        seen["saved"].append((fig, path.name))
        path.write_bytes(b"png")
        return path

    def fake_render(result: uamkit.Result, path: Path, opts: Any) -> Path:
        seen["render"] = (result, path.name, opts)
        path.write_bytes(b"gif")
        return path

    def fake_tuned(out: Path, workers: int | None = None, **kw: Any) -> None:
        seen["tuned"].append((out, workers, kw))
        (out / "tuned.json").write_text("{}")

    monkeypatch.setattr(R, "run_experiments", fake_experiments)
    monkeypatch.setattr(R, "robustness", fake_robustness)
    monkeypatch.setattr(R, "run_sensing", lambda: sensed)
    monkeypatch.setattr(R, "run_arm", fake_arm)
    monkeypatch.setattr(R, "_arm_figure", lambda runs: "fig:arm" if runs is arm else "wrong")
    monkeypatch.setattr(R, "_figures", lambda res: {k: (lambda k=k: f"fig:{k}") for k in R.FIGURES})
    monkeypatch.setattr(R.plots, "save", fake_save)
    monkeypatch.setattr(R, "tuned_section", fake_tuned)
    import uamkit.tune.fair

    def fake_fair(workers: int | None = None) -> dict[str, Any]:
        seen["fair_workers"] = workers
        return {}  # no section: the real one is checked on the session's reproduction

    monkeypatch.setattr(uamkit.tune.fair, "fair_document", fake_fair)
    import uamkit.animate

    monkeypatch.setattr(uamkit.animate, "render", fake_render)
    return seen


def test_reproduce_writes_the_document_and_report_of_its_runs(
    monkeypatch: pytest.MonkeyPatch,
    tmp_path: Path,
    results: ResultMap,
    sensed: R.SensedMap,
    arm: R.ArmMap,
    capsys: pytest.CaptureFixture[str],
) -> None:
    seen = _fake_pipeline(monkeypatch, results, sensed, arm)
    out = R.reproduce(str(tmp_path / "out"), workers=2)
    assert out == tmp_path / "out" and isinstance(out, Path)
    assert (seen["workers"], seen["rob_workers"], seen["fair_workers"]) == (2, 2, 2)
    assert seen["arm_workers"] == 2
    assert seen["saved"] == [
        *((f"fig:{k}", name) for k, name in R.FIGURES.items()),
        ("fig:arm", R.ARM_FIGURE),
    ]
    run, gif, opts = seen["render"]
    assert run is results[(S1, "proposed")] and gif == "flight_s1.gif"
    assert (opts.fps, opts.speed, opts.size, opts.camera) == (5, 5.0, (480, 270), "fixed")
    assert seen["tuned"] == []
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["kind"] == "reproduce" and manifest["status"] == "complete"
    assert manifest["files"] == sorted(
        [*R.FIGURES.values(), R.ARM_FIGURE, "flight_s1.gif", "results.json", "report.md"]
    )
    text = (out / "results.json").read_text(encoding="utf-8")
    assert text.endswith("}\n") and text.startswith('{\n  "uamkit_version"')
    doc = json.loads(text)
    want = R.results_document(results, seen["checked"])
    want["sensing"] = R.sensing_rows(sensed, results)
    want["arm"] = R.arm_rows(arm)
    want["fair"] = {}
    assert doc == json.loads(json.dumps(want))
    report = (out / "report.md").read_text(encoding="utf-8")
    assert report == R.render_report(doc, results, arm.values())
    assert "<code>hover-reach</code>" in report
    assert capsys.readouterr().err == ""  # no progress bar unless asked


def test_reproduce_progress_counts_every_step_and_tuned_goes_into_the_folder(
    monkeypatch: pytest.MonkeyPatch,
    tmp_path: Path,
    results: ResultMap,
    sensed: R.SensedMap,
    arm: R.ArmMap,
    capsys: pytest.CaptureFixture[str],
) -> None:
    seen = _fake_pipeline(monkeypatch, results, sensed, arm)
    out = R.reproduce(tmp_path / "out", progress=True, tuned={"trials": 3, "seed": 1})
    err = capsys.readouterr().err
    # 6 SPEC runs, 44 variant runs (8 variants x 3 experiments + the actuated arm's on s1,
    # x 2 controllers, less the 6 SPEC runs), 6 sensed runs, 8 arm runs (2 cases x 2
    # arms x 2 controllers), the fair section, 5 figures, the arm figure, the gif, the
    # two files
    n = 6 + 44 + 6 + 8 + 1 + 5 + 1 + 1 + 2
    assert "reproduce: 100%" in err and f"{n}/{n}" in err
    # what it is doing, in order, on the bar (unit: steps)
    doing = ["simulating", "robustness of the claims", "with sensing",
             "prescribed vs actuated arm", "fairly tuned, with sensing",
             *R.FIGURES.values(), R.ARM_FIGURE]  # fmt: skip
    where = [err.index(d) for d in doing]
    assert where == sorted(where), err
    assert re.search(r"(step/s|s/step), flight_s1\.gif\]$", err.rstrip()), err[-200:]
    ((stage, workers, kw),) = seen["tuned"]
    assert stage.parent == tmp_path and stage != out and workers is None
    assert kw == {"trials": 3, "seed": 1}
    assert json.loads((out / "tuned.json").read_text()) == {}
    assert "tuned.json" in json.loads((out / "manifest.json").read_text())["files"]


# --- the tuned section --------------------------------------------------------------


def test_tuned_section_tunes_both_and_reruns_with_the_tuned_gains(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    from uamkit import tune

    calls: list[tuple[str, dict[str, Any]]] = []
    gains = {"proposed": {"tau_d": 0.06}, "baseline": {"tau_d": 0.04}}

    def fake_tune(controller: str, **kw: Any) -> Any:
        calls.append((controller, kw))
        report = Path(kw["out"])
        report.mkdir(parents=True)
        (report / "best.toml").write_text(f'[controller]\ntype = "{controller}"\n\n')
        v = {"proposed": 0.1, "baseline": 0.2}[controller]
        return SimpleNamespace(
            best_gains=gains[controller],
            defaults=SimpleNamespace(value=v),
            best=SimpleNamespace(value=v / 2),
            validation_defaults=SimpleNamespace(value=v + 0.01),
            validation_best=SimpleNamespace(value=v / 2 + 0.01),
            report=report,
        )

    batches: list[list[Any]] = []
    real_batch = uamkit.run_batch

    def spy_batch(items: list[Any], workers: int | None = None) -> list[uamkit.Result]:
        batches.append([(sc.name, c, o) for sc, c, o in items] + [workers])
        return real_batch(items, workers=workers)

    monkeypatch.setattr(tune, "tune", fake_tune)
    monkeypatch.setattr(uamkit, "run_batch", spy_batch)
    doc = R.tuned_section(tmp_path, trials=7, samples=3, validate=2, seed=5, workers=2)

    assert [c for c, _ in calls] == ["proposed", "baseline"]
    for c, kw in calls:
        assert kw == {
            "campaign": R.TUNED_CAMPAIGN,
            "objective": R.TUNED_OBJECTIVE,
            "out": tmp_path / f"tuned-{c}",
            "trials": 7,
            "samples": 3,
            "validate": 2,
            "seed": 5,
            "workers": 2,
            "resume": True,
        }
    assert batches == [
        [
            (e.scenario, c, {"controller.tau_d": gains[c]["tau_d"]})
            for e in R.EXPERIMENTS
            for c in R.CONTROLLERS
        ]
        + [2]
    ]
    assert doc["budget"] == {"trials": 7, "samples": 3, "validate": 2, "seed": 5}
    assert doc["campaign"] == "paper-s1-tuning" and doc["objective"] == R.TUNED_OBJECTIVE
    assert doc["controllers"]["proposed"] == {
        "tuning": {"defaults": 0.1, "best": 0.05},
        "validation": {"defaults": pytest.approx(0.11), "best": pytest.approx(0.06)},
        "best_toml": '[controller]\ntype = "proposed"\n\n',
    }
    assert doc["controllers"]["baseline"]["tuning"] == {"defaults": 0.2, "best": 0.1}
    for exp, t in zip(R.EXPERIMENTS, doc["tables"], strict=True):
        assert (t["scenario"], t["metric"], t["axes"]) == (exp.scenario, exp.metric, list(exp.axes))
        want = {
            c: [
                float(x)
                for x in uamkit.simulate(
                    exp.scenario, c, controller__tau_d=gains[c]["tau_d"]
                ).rmse()[exp.metric]
            ]
            for c in R.CONTROLLERS
        }
        assert t["tuned"] == want
        assert t["claim"] == R.claim_check(want, exp.axes)
    saved = json.loads((tmp_path / "tuned.json").read_text(encoding="utf-8"))
    assert saved == json.loads(json.dumps(R.jsonable(doc)))
    assert (tmp_path / "tuned.json").read_text().endswith("}\n")
    # no report before: the section alone; with one: appended after a blank line
    assert (tmp_path / "report.md").read_text() == "\n\n" + R.render_tuned_section(doc)


def test_tuned_section_appends_to_the_report(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    from uamkit import tune

    def fake_tune(controller: str, **kw: Any) -> Any:
        score = SimpleNamespace(value=0.1)
        report = Path(kw["out"])
        report.mkdir(parents=True)
        (report / "best.toml").write_text("x = 1\n")
        return SimpleNamespace(
            best_gains={},
            defaults=score,
            best=score,
            validation_defaults=score,
            validation_best=score,
            report=report,
        )

    monkeypatch.setattr(tune, "tune", fake_tune)
    (tmp_path / "report.md").write_text("# old report\n\n\n")
    doc = R.tuned_section(tmp_path, trials=1, samples=1, validate=1)
    assert doc["budget"] == {"trials": 1, "samples": 1, "validate": 1, "seed": 0}
    text = (tmp_path / "report.md").read_text()
    assert text == "# old report\n\n" + R.render_tuned_section(doc)


def test_tuned_defaults_of_the_budget(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    import inspect

    sig = inspect.signature(R.tuned_section)
    assert {k: p.default for k, p in sig.parameters.items() if k != "out_dir"} == {
        "trials": 50,
        "samples": 16,
        "validate": 16,
        "seed": 0,
        "workers": None,
    }


def test_render_tuned_section_text() -> None:
    doc = {
        "budget": {"trials": 50, "samples": 16, "validate": 8, "seed": 3},
        "campaign": "paper-s1-tuning",
        "objective": {"metric": "attitude_rmse", "statistic": "mean"},
        "controllers": {
            "proposed": {
                "tuning": {"defaults": 0.0123456, "best": 0.01},
                "validation": {"defaults": 0.02, "best": 0.015},
                "best_toml": "[controller]\nbeta = 2.0\n\n",
            },
            "baseline": {
                "tuning": {"defaults": 0.03, "best": 0.025},
                "validation": {"defaults": 0.04, "best": 0.035},
                "best_toml": "[controller]\nxi = 0.5\n",
            },
        },
        "tables": [
            {
                "scenario": S1,
                "metric": "attitude",
                "axes": ["φ", "θ", "ψ"],
                "tuned": {"proposed": [0.1, 0.2, 0.3], "baseline": [0.2, 0.1, 0.4]},
                "claim": R.claim_check(
                    {"proposed": [0.1, 0.2, 0.3], "baseline": [0.2, 0.1, 0.4]}, "φθψ"
                ),
            },
            {
                "scenario": POS,
                "metric": "position",
                "axes": ["x", "y", "z"],
                "tuned": {"proposed": [0.1, 0.1, 0.1], "baseline": [0.2, 0.2, 0.2]},
                "claim": {"holds": True, "failing_axes": []},
            },
        ],
    }
    lines = R.render_tuned_section(doc).split("\n")
    assert lines[:8] == [
        "## Tuned comparison (`uamkit reproduce --tuned`)",
        "",
        "Both controllers tuned with the same budget: 50 TPE trials (seed 3, trial 0 = the "
        "paper's gains) on the same 16 samples of `paper-s1-tuning` (scenario 1, payload "
        "0–1.5 kg, roll/pitch torque 0–0.4 N·m), objective: mean of the largest attitude "
        "RMSE axis (rad); validated on 8 fresh samples. Baseline = our reconstruction of "
        "[23] (SPEC §5b).",
        "",
        "| controller | tuning: paper gains | tuning: tuned | validation: paper gains | "
        "validation: tuned |",
        "|---|---|---|---|---|",
        "| proposed | 0.01235 | 0.01 | 0.02 | 0.015 |",
        "| baseline | 0.03 | 0.025 | 0.04 | 0.035 |",
    ]
    claim = 'claim "proposed < baseline on every axis"'
    assert lines[8:] == [
        "",
        "The paper's experiments re-run with the tuned gains (RMSE):",
        "",
        f"`{S1}` (attitude): {claim} does not hold (fails on θ).",
        "",
        "| axis | proposed (tuned) | baseline (tuned) |",
        "|---|---|---|",
        "| φ | 0.1 | 0.2 |",
        "| θ | 0.2 | 0.1 |",
        "| ψ | 0.3 | 0.4 |",
        "",
        f"`{POS}` (position): {claim} holds.",
        "",
        "| axis | proposed (tuned) | baseline (tuned) |",
        "|---|---|---|",
        "| x | 0.1 | 0.2 |",
        "| y | 0.1 | 0.2 |",
        "| z | 0.1 | 0.2 |",
        "",
        "Tuned gains of proposed:",
        "",
        "```toml",
        "[controller]",
        "beta = 2.0",
        "```",
        "",
        "Tuned gains of baseline:",
        "",
        "```toml",
        "[controller]",
        "xi = 0.5",
        "```",
        "",
    ]


def test_chunks() -> None:
    assert list(R._chunks([1, 2, 3, 4, 5], 2)) == [[1, 2], [3, 4], [5]]
    assert list(R._chunks([1, 2], 5)) == [[1, 2]]
    assert list(R._chunks([], 3)) == []


def test_by_controller() -> None:
    rows = [
        R.Row("x", "proposed", 1, 2),
        R.Row("x", "baseline", 3, 4),
        R.Row("y", "proposed", 5, 6),
    ]
    assert R._by_controller(rows, "ours") == {"proposed": [1.0, 5.0], "baseline": [3.0]}
    assert R._by_controller(rows, "paper") == {"proposed": [2.0, 6.0], "baseline": [4.0]}
    assert R._by_controller([], "ours") == {"proposed": [], "baseline": []}


# --- fairly tuned, with sensing ----------------------------------------------------


def test_the_fair_section_is_computed_from_its_runs(report: str, doc: dict[str, Any]) -> None:
    from uamkit.study.ablation import drivers_sentence
    from uamkit.tune import compare
    from uamkit.tune.fair import FAIR_SAMPLES, fair_section

    fair = doc["fair"]
    match = re.search(r"^## Fairly tuned, with sensing\n.*?(?=^## |\Z)", report, re.M | re.S)
    assert match, "no section 'Fairly tuned, with sensing'"
    section = match.group(0)
    assert section.rstrip() == "\n".join(fair_section(fair)).rstrip()
    assert "Baseline = our reconstruction of [23] (SPEC §5b)." in section
    assert fair["samples"] == FAIR_SAMPLES and fair["ranking"]["samples"] == FAIR_SAMPLES
    rows = table_rows(section.split("\n### ")[0])
    assert [r[1] for r in rows] == [r["controller"] for r in fair["ranking"]["rows"]]
    assert sorted(r[1] for r in rows) == ["baseline", "pid", "proposed", "se3"]
    means = [r["mean"] for r in fair["ranking"]["rows"]]
    assert means == sorted(means)
    for cells, r in zip(rows, fair["ranking"]["rows"], strict=True):
        assert cells[2] == f"{r['mean']:.4g}"
    # the claim's sentence follows the measured difference
    c = fair["claim"]
    lo, hi = c["ci"]
    assert lo <= c["difference"] <= hi
    assert c["verdict"] == ("holds" if hi < 0 else "reversed" if lo > 0 else "undecided")
    assert f"**{compare.claim_sentence(c)}**" in section
    # the shipped gains and the command that made them
    for label, lines in fair["gains"].items():
        assert lines[0].startswith("made by: uamkit study compare-tuned sensed-fair --trials "), (
            label
        )
    a = fair["ablation"]
    ablation_rows = table_rows(section.split("\n### ")[1])
    assert [r[0] for r in ablation_rows] == list(a["table"])
    assert list(a["table"])[:6] == ["none", "noise", "latency", "rate", "estimator", "all"]
    assert drivers_sentence(a["drivers"], a["metric"], a["unit"], a["reference"]) in section
    proposed = {n: per["proposed"]["mean"] for n, per in a["table"].items()}
    assert a["drivers"]["drives_alone"] == max(
        (n for n in proposed if n not in ("none", "all") and not n.startswith("without-")),
        key=lambda n: proposed[n],
    )


# --- prescribed vs actuated arm (SPEC §11) ------------------------------------------


def test_arm_runs_are_the_actuated_scenarios_and_their_prescribed_twins(arm: R.ArmMap) -> None:
    assert list(arm) == [
        (k, a, c) for k in ("s1", "hover-reach") for a in R.ARMS for c in R.CONTROLLERS
    ]
    for (_, which, c), r in arm.items():
        d = r.scenario.to_dict()
        assert d["controller"]["type"] == c
        assert d["arm"].get("actuation", "prescribed") == (
            "torque" if which == "actuated" else "prescribed"
        )
        assert d["plant"]["thrust_line"] == "at-body-origin"
    s1 = arm[("s1", "actuated", "proposed")]
    direct = uamkit.simulate("paper-attitude-s1-actuated", "proposed")
    assert np.array_equal(s1.euler, direct.euler) and np.array_equal(s1.tau_joint, direct.tau_joint)
    twin = uamkit.simulate(
        uamkit.load_scenario(S1).with_override("plant.thrust_line", '"at-body-origin"'), "proposed"
    )
    assert np.array_equal(arm[("s1", "prescribed", "proposed")].euler, twin.euler)
    assert not np.array_equal(s1.euler, twin.euler)  # the servos change the flight


def test_arm_rows_are_the_runs_summaries(arm: R.ArmMap) -> None:
    rows = R.arm_rows(arm)
    assert [(r["case"], r["arm"], r["controller"]) for r in rows] == list(arm)
    for r, run in zip(rows, arm.values(), strict=True):
        sm = run.summary()
        assert r["scenario"] == run.scenario.name
        for name in ("attitude_rmse", "position_rmse", "position_max", "saturation_fraction"):
            assert np.array_equal(np.asarray(r[name]), np.asarray(sm[name])), name
        for name in ("joint_rmse", "joint_torque_peak", "joint_saturation_fraction"):
            if r["arm"] == "prescribed":
                assert r[name] is None and sm[name] is None, name
            else:
                assert r[name] == sm[name] and r[name] is not None, name
    reach = {(r["arm"], r["controller"]): r for r in rows if r["case"] == "hover-reach"}
    # hover-reach is made to saturate the default servos; the s1 motion is not
    assert reach[("actuated", "proposed")]["joint_saturation_fraction"] > 0.0
    assert reach[("actuated", "proposed")]["joint_torque_peak"] == pytest.approx(4.1)
    json.dumps(rows, allow_nan=False)


def _arm_row(case: str, which: str, c: str, att: list[float]) -> dict[str, Any]:
    joint = None if which == "prescribed" else 0.5
    return {
        "case": case, "scenario": "sc", "arm": which, "controller": c,
        "attitude_rmse": att, "position_rmse": [0.1, 0.2, 0.3], "position_max": [1, 2, 3],
        "joint_rmse": joint, "joint_torque_peak": joint, "joint_saturation_fraction": joint,
        "saturation_fraction": 0.25,
    }  # fmt: skip


def test_arm_section_text_and_verdicts() -> None:
    rows = [
        _arm_row("s1", "prescribed", "proposed", [0.1, 0.1, 0.1]),
        _arm_row("s1", "prescribed", "baseline", [0.2, 0.2, 0.2]),
        _arm_row("s1", "actuated", "proposed", [0.1, 0.3, 0.1]),
        _arm_row("s1", "actuated", "baseline", [0.2, 0.2, 0.2]),
        _arm_row("hover-reach", "actuated", "proposed", [0.0, 0.0, 0.0]),
    ]
    lines = R.arm_section(rows)
    text = "\n".join(lines)
    assert lines[0] == "## Prescribed vs actuated arm (SPEC §11)"
    assert "our reconstruction of [23] (SPEC §5b)" in text
    assert '`plant.thrust_line = "at-body-origin"`' in text
    assert "| proposed | prescribed | 0.1 / 0.1 / 0.1 | 0.1 / 0.2 / 0.3 | — | — | — |" in lines
    assert "| proposed | actuated | 0.1 / 0.3 / 0.1 | 0.1 / 0.2 / 0.3 | 0.5 | 0.5 | 50.00 % |" in (
        lines
    )
    assert (
        '**Claim "proposed < baseline on every axis" on the attitude, prescribed arm: holds.**'
        in lines
    )
    assert (
        '**Claim "proposed < baseline on every axis" on the attitude, actuated arm: does not '
        "hold (fails on θ).**"
    ) in lines
    assert "| proposed | actuated | 1 / 2 / 3 | 0.5 | 0.5 | 50.00 % | 25.00 % |" in lines
    assert f"![joint torques, hover-reach]({R.ARM_FIGURE})" in lines
    assert R._fraction(None) == "—" and R._fraction(0.011666) == "1.17 %"


def test_joint_torque_max_from_the_scenario_or_the_schema_default() -> None:
    sc = uamkit.load_scenario("hover-reach")
    assert "drive" not in sc.to_dict()["arm"]
    assert R._joint_torque_max(sc) == [4.1, 4.1, 4.1]
    assert R._joint_torque_max(sc.with_override("arm.drive.torque_max", "2.5")) == [2.5] * 3
    per = sc.with_override("arm.drive.torque_max", "[1.0, 2.0, 3.0]")
    assert R._joint_torque_max(per) == [1.0, 2.0, 3.0]


def test_the_reproduction_has_the_arm_section_figure_and_variant(
    out_dir: Path, report: str, doc: dict[str, Any]
) -> None:
    data = (out_dir / R.ARM_FIGURE).read_bytes()
    assert data[:8] == PNG_MAGIC and len(data) > 10_000
    rows = doc["arm"]
    want = {
        ("s1", "actuated", c): uamkit.simulate("paper-attitude-s1-actuated", c).summary()
        for c in CONTROLLERS
    }
    for r in rows:
        if (r["case"], r["arm"], r["controller"]) in want:
            sm = want[(r["case"], r["arm"], r["controller"])]
            assert r["attitude_rmse"] == list(sm["attitude_rmse"])
            assert r["joint_torque_peak"] == sm["joint_torque_peak"]
    lines = section(report, "## Prescribed vs actuated arm (SPEC §11)")
    assert lines == R.arm_section(rows)
    # the claims' variant on the actuated s1: the actuated runs' numbers, in Table 3 only
    (t3,) = [t for t in doc["robustness"]["tables"] if t["table"] == 3]
    v = {r["variant"]: r for r in t3["variants"]}["actuated-arm"]
    for c in CONTROLLERS:
        assert v[c]["rmse"] == list(want[("s1", "actuated", c)]["attitude_rmse"])
    assert "| actuated arm (default servos) |" in report
