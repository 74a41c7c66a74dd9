"""The robustness check of the paper's claims (``uamkit.claims``).

``uamkit.claims``: the variants' runs, verdicts, margins and the report section, exactly
(found by mutation testing, TESTING.md).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

import uamkit
from uamkit import _core, claims
from uamkit.runs import batch


def _variant(key: str) -> claims.Variant:
    return next(v for v in claims.VARIANTS if v.key == key)


def test_each_variant_changes_exactly_its_field() -> None:
    base = uamkit.load_scenario("paper-attitude-s1").with_controller("baseline").to_dict()
    want = {
        "exact-plant": (("plant", "thrust_line"), "at-body-origin"),
        "tau-d-half": (("controller", "tau_d"), 0.025),
        "tau-d-double": (("controller", "tau_d"), 0.1),
        "inner-step-half": (("rates", "inner_dt"), 0.0005),
        "advance-first": (("controller", "derivative_form"), "advance-first"),
        "initial-error-low": (("initial", "position"), [0.0, 0.0, 0.1]),
        "initial-error-high": (("initial", "position"), [0.0, 0.0, -0.1]),
    }
    assert {v.key for v in claims.VARIANTS} == set(want) | {"spec", "actuated-arm"}
    for key, ((table, name), value) in want.items():
        got = claims.variant_scenario(_variant(key), "paper-attitude-s1", "baseline").to_dict()
        assert got["controller"]["type"] == "baseline"
        assert got[table][name] == pytest.approx(value, abs=1e-15), key
        for t in ("plant", "controller", "rates", "initial"):
            for n, v in base[t].items():
                if (t, n) != (table, name):
                    assert got[t][n] == v, (key, t, n)


def test_the_default_derivative_form_is_specs_and_the_other_one_is_wired() -> None:
    sc = uamkit.load_scenario("paper-attitude-s1").with_override("duration", "5")
    spec = uamkit.simulate(sc, controller="proposed")
    same = uamkit.simulate(
        sc.with_override("controller.derivative_form", '"output-first"'), controller="proposed"
    )
    other = uamkit.simulate(
        sc.with_override("controller.derivative_form", '"advance-first"'), controller="proposed"
    )
    assert np.array_equal(spec.euler, same.euler)
    diff = float(np.max(np.abs(other.euler - spec.euler)))
    assert 1e-9 < diff < 0.05  # a different filter, not a different controller


def test_bad_derivative_form_is_one_clear_error() -> None:
    sc = uamkit.load_scenario("paper-attitude-s1")
    with pytest.raises(uamkit.ScenarioError, match="derivative_form"):
        sc.with_override("controller.derivative_form", '"sideways"')


def _synthetic() -> dict[str, Any]:
    rmse: dict[tuple[str, str, str], dict[str, Any]] = {}
    for v in claims.VARIANTS:
        bad = v.key == "exact-plant"
        rmse[(v.key, "s", "proposed")] = {"rmse": [0.5, 2.0 if bad else 0.9, 0.1]}
        rmse[(v.key, "s", "baseline")] = {"rmse": [1.0, 1.0, 0.4]}
    rmse[("tau-d-half", "s", "baseline")] = {"error": "diverged at t = 3 s"}
    rmse[("tau-d-double", "s", "proposed")] = {"error": "diverged at t = 4 s"}
    return claims.robustness_document(rmse, [(3, "s", ("φ", "θ", "ψ"))])


def test_cli_prints_in_how_many_variants_each_claim_holds() -> None:
    from uamkit.cli.reproduce import _claims_text

    text = _claims_text({"tables": [], "estimate_claims": {}, "robustness": _synthetic()})
    assert (
        "Table 3 under variations: holds in 6 of 8 (fails: exact plant (thrust at O); τ_d × 2)"
        in text
    )


def test_document_margins_and_verdicts_from_given_numbers() -> None:
    doc = _synthetic()
    (table,) = doc["tables"]
    # every variant but the actuated arm's, which applies to paper-attitude-s1 only
    assert (table["holds_in"], table["of"]) == (len(claims.VARIANTS) - 3, len(claims.VARIANTS) - 1)
    rows = {r["variant"]: r for r in table["variants"]}
    assert rows["spec"]["margin"] == pytest.approx([0.5, 0.1, 0.75])
    assert (rows["spec"]["holds"], rows["spec"]["failing_axes"]) == (True, [])
    assert rows["exact-plant"]["failing_axes"] == ["θ"]
    assert rows["exact-plant"]["margin"][1] == pytest.approx(-1.0)
    # only the baseline diverged: the claim holds, margins unknown
    assert (rows["tau-d-half"]["holds"], rows["tau-d-half"]["margin"]) == (True, [None] * 3)
    assert rows["tau-d-double"]["failing_axes"] == ["φ", "θ", "ψ"]
    assert table["min_margin"] == pytest.approx([0.5, -1.0, 0.75])
    text = "\n".join(claims.robustness_section(doc))
    assert "the claim holds in 6 of 8 variants" in text
    assert "- τ_d × 2: proposed diverged: diverged at t = 4 s" in text
    assert "| exact plant (thrust at O) | +50.0 % | -100.0 % | +75.0 % | ✗ (θ) |" in text


KEYS = [v.key for v in claims.VARIANTS]
#: The variants of an experiment other than paper-attitude-s1 (all but the actuated arm).
EVERY = [k for k in KEYS if k != "actuated-arm"]


def test_variants_are_specs_first_then_the_seven_variations() -> None:
    assert KEYS == [
        "spec",
        "exact-plant",
        "actuated-arm",
        "tau-d-half",
        "tau-d-double",
        "inner-step-half",
        "advance-first",
        "initial-error-low",
        "initial-error-high",
    ]
    assert claims.VARIANTS[0].overrides == {} and claims.VARIANTS[0].initial_error == 1.0
    assert [v.initial_error for v in claims.VARIANTS[-2:]] == [0.8, 1.2]


def test_variant_scenario_scales_the_initial_error_from_the_reference() -> None:
    # a start away from the reference in all three axes
    sc = uamkit.load_scenario("paper-attitude-s1").with_override("initial.position", "[1, -2, 3]")
    xd0 = np.asarray(uamkit.reference(sc, 0.0).pos, dtype=float)
    assert not np.allclose(xd0, 0.0)
    low = claims.Variant("k", "l", "w", initial_error=0.25)
    got = claims.variant_scenario(low, sc, "proposed").to_dict()  # type: ignore[arg-type]
    want = xd0 + 0.25 * (np.array([1.0, -2.0, 3.0]) - xd0)
    assert got["initial"]["position"] == pytest.approx(list(want), abs=1e-15)
    assert got["controller"]["type"] == "proposed"
    # the spec variant: the scenario itself, with the controller's own type
    same = claims.variant_scenario(claims.VARIANTS[0], "paper-attitude-s1", "baseline")
    base = uamkit.load_scenario("paper-attitude-s1").with_controller("baseline")
    assert same.to_dict() == base.to_dict()
    # overrides and the initial error together
    both = claims.Variant("k", "l", "w", {"controller.tau_d": 0.07}, initial_error=2.0)
    d = claims.variant_scenario(both, "paper-attitude-s1", "proposed").to_dict()
    assert d["controller"]["tau_d"] == 0.07
    s1 = uamkit.load_scenario("paper-attitude-s1")
    x0 = np.asarray(s1.to_dict()["initial"]["position"], dtype=float)
    xd = np.asarray(uamkit.reference(s1, 0.0).pos, dtype=float)
    assert d["initial"]["position"] == pytest.approx(list(xd + 2.0 * (x0 - xd)), abs=1e-15)
    assert both.overrides == {"controller.tau_d": 0.07}  # not changed by the call


def test_run_variants_runs_what_is_not_given_in_chunks(monkeypatch: pytest.MonkeyPatch) -> None:
    calls: list[tuple[list[Any], Any, Any, Any]] = []

    def fake_batch(
        scs: list[uamkit.Scenario], workers: int | None, errors: bool, summary: bool
    ) -> list[Any]:
        calls.append(([sc.name for sc in scs], workers, errors, summary))
        out: list[Any] = []
        for sc in scs:
            d = sc.to_dict()
            if d["controller"]["type"] == "baseline" and d["controller"]["tau_d"] == 0.1:
                out.append(
                    uamkit.DivergenceError(
                        "scenario #3: simulation diverged\n  at t = 2 s:   omega[0] = 1e3"
                    )
                )
            else:
                tau = float(d["controller"]["tau_d"])
                out.append(
                    {"summary": {"attitude_rmse": [tau, 1.0, 2.0], "position_rmse": [3, 4, 5]}}
                )
        return out

    class SpecRun:
        def rmse(self) -> dict[str, Any]:
            return {"attitude": np.array([7.0, 8.0, 9.0]), "position": np.zeros(3)}

    monkeypatch.setattr(_core, "run_batch", fake_batch)
    ticks: list[int] = []
    out = claims.run_variants(
        [("paper-attitude-s1", "attitude"), ("paper-position", "position")],
        ["proposed", "baseline"],
        workers=1,
        tick=ticks.append,
        skip={("paper-attitude-s1", "proposed"): SpecRun()},  # type: ignore[dict-item]
    )
    # 9 variants x s1 + 8 x paper-position (the actuated arm: s1 only), x 2 controllers,
    # one of them given
    assert len(out) == 34 and sum(len(c[0]) for c in calls) == 33
    assert [len(c[0]) for c in calls] == [4] * 8 + [1]  # 4 per worker
    assert ticks == [4] * 8 + [1]
    assert {c[1:] for c in calls} == {(1, True, True)}
    assert set(out) == {
        (v, s, c)
        for v in KEYS
        for s in ("paper-attitude-s1", "paper-position")
        for c in ("proposed", "baseline")
        if v != "actuated-arm" or s == "paper-attitude-s1"
    }
    assert out[("spec", "paper-attitude-s1", "proposed")] == {"rmse": [7.0, 8.0, 9.0]}
    assert out[("spec", "paper-attitude-s1", "baseline")] == {"rmse": [0.05, 1.0, 2.0]}
    assert out[("tau-d-half", "paper-attitude-s1", "proposed")] == {"rmse": [0.025, 1.0, 2.0]}
    assert out[("spec", "paper-position", "proposed")] == {"rmse": [3.0, 4.0, 5.0]}
    assert all(type(x) is float for x in out[("spec", "paper-position", "proposed")]["rmse"])
    assert out[("tau-d-double", "paper-attitude-s1", "baseline")] == {
        "error": "simulation diverged at t = 2 s: omega[0] = 1e3"
    }
    # the spec runs not given are run as any other, first
    assert calls[0][0][:3] == ["paper-attitude-s1", "paper-position", "paper-position"]

    # default: 4 per core; no core count: 4 at a time; no tick needed
    calls.clear()
    monkeypatch.setattr(batch.os, "cpu_count", lambda: 2)
    claims.run_variants([("paper-position", "position")], ["proposed", "baseline"])
    assert [len(c[0]) for c in calls] == [8, 8] and calls[0][1] is None
    calls.clear()
    monkeypatch.setattr(batch.os, "cpu_count", lambda: None)
    claims.run_variants([("paper-position", "position")], ["proposed"], workers=None)
    assert [len(c[0]) for c in calls] == [4, 4]


def test_run_variants_equal_the_variant_scenarios_run_one_by_one() -> None:
    out = claims.run_variants([("hover", "position")], ["proposed"], workers=1)
    assert list(out) == [(k, "hover", "proposed") for k in EVERY]
    for v in (v for v in claims.VARIANTS if v.key in EVERY):
        want = uamkit.simulate(claims.variant_scenario(v, "hover", "proposed")).rmse()["position"]
        assert out[(v.key, "hover", "proposed")] == {"rmse": [float(x) for x in want]}


def test_verdict_of_two_runs() -> None:
    axes = ("a", "b", "c")
    ok = {"rmse": [1.0, 2.0, 3.0]}
    assert claims._verdict(ok, {"rmse": [2.0, 2.0, 2.0]}, axes) == {
        "margin": [0.5, 0.0, -0.5],
        "holds": False,
        "failing_axes": ["b", "c"],
    }
    assert claims._verdict(ok, {"rmse": [4.0, 4.0, 4.0]}, axes) == {
        "margin": [0.75, 0.5, 0.25],
        "holds": True,
        "failing_axes": [],
    }
    err = {"error": "diverged"}
    assert claims._verdict(ok, err, axes) == {
        "margin": [None, None, None],
        "holds": True,
        "failing_axes": [],
    }
    assert claims._verdict(err, ok, axes) == {
        "margin": [None, None, None],
        "holds": False,
        "failing_axes": ["a", "b", "c"],
    }
    assert claims._verdict(err, err, ("x",)) == {
        "margin": [None],
        "holds": False,
        "failing_axes": ["x"],
    }


def _outcomes(table_margin: dict[str, Any] | None = None) -> dict[Any, Any]:
    out: dict[Any, Any] = {}
    for v in claims.VARIANTS:
        out[(v.key, "s", "proposed")] = {"rmse": [1.0, 1.0]}
        out[(v.key, "s", "baseline")] = {"rmse": [2.0, 4.0]}
    out[("exact-plant", "s", "proposed")] = {"rmse": [3.0, 1.0]}  # fails on a: -50 %
    out[("tau-d-half", "s", "baseline")] = {"error": "boom at 1 s"}
    out[("advance-first", "s", "proposed")] = {"error": "p diverged"}
    out[("advance-first", "s", "baseline")] = {"error": "b diverged"}
    return out


def test_robustness_document() -> None:
    doc = claims.robustness_document(_outcomes(), [(9, "s", ("a", "b"))])
    assert doc["claim"] == "proposed < baseline on every axis"
    assert doc["variants"][1] == {
        "key": "exact-plant",
        "label": "exact plant (thrust at O)",
        "why": "SPEC §3b instead of the paper's model §3a",
        "overrides": {"plant.thrust_line": "at-body-origin"},
        "initial_error": 1.0,
        "scenarios": {},
    }
    assert doc["variants"][2]["scenarios"] == {"paper-attitude-s1": "paper-attitude-s1-actuated"}
    assert [v["key"] for v in doc["variants"]] == KEYS
    assert doc["variants"][-1]["initial_error"] == 1.2 and doc["variants"][-1]["overrides"] == {}
    (t,) = doc["tables"]
    assert (t["table"], t["scenario"], t["axes"], t["of"]) == (9, "s", ["a", "b"], 8)
    assert t["holds_in"] == 6  # not exact-plant (a fails), not advance-first (p diverged)
    rows = {r["variant"]: r for r in t["variants"]}
    assert list(rows) == EVERY  # the actuated arm's variant is not for "s"
    assert rows["spec"] == {
        "variant": "spec",
        "label": "SPEC (as reproduced)",
        "proposed": {"rmse": [1.0, 1.0]},
        "baseline": {"rmse": [2.0, 4.0]},
        "margin": [0.5, 0.75],
        "holds": True,
        "failing_axes": [],
    }
    assert rows["exact-plant"]["margin"] == [-0.5, 0.75]
    assert rows["tau-d-half"]["holds"] is True and rows["tau-d-half"]["margin"] == [None, None]
    # the smallest known margin per axis (runs that diverged have none)
    assert t["min_margin"] == [-0.5, 0.75]
    every_error = {k: {"error": "x"} for k in _outcomes()}
    (t,) = claims.robustness_document(every_error, [(1, "s", ("a",))])["tables"]
    assert (t["min_margin"], t["holds_in"]) == ([None], 0)


def test_pct_and_diverged_notes() -> None:
    assert claims._pct(None) == "—"
    assert claims._pct(0.5) == "+50.0 %"
    assert claims._pct(-0.12345) == "-12.3 %"
    assert claims._pct(0.0) == "+0.0 %"
    row = {"proposed": {"error": "p at 1 s"}, "baseline": {"error": "b at 2 s"}}
    assert claims._diverged(row) == "proposed diverged: p at 1 s; baseline diverged: b at 2 s"
    assert claims._diverged({"proposed": {"rmse": []}, "baseline": {"error": "e"}}) == (
        "baseline diverged: e"
    )
    assert claims._diverged({"proposed": {"rmse": []}, "baseline": {"rmse": []}}) == ""


def test_robustness_section_text() -> None:
    doc = claims.robustness_document(_outcomes(), [(9, "s", ("a", "b"))])
    lines = claims.robustness_section(doc)
    assert lines[:4] == [
        "## How robust are the claims?",
        "",
        "Each experiment re-run with both controllers under choices the paper makes by "
        "approximation or leaves open (module `uamkit.claims`). The cells give the margin "
        "`1 − proposed/baseline` of the RMSE per axis: positive = the proposed controller "
        'is better. ✗ marks a variant in which the claim "proposed < baseline on every '
        'axis" fails. Baseline = our reconstruction of [23] (SPEC §5b).',
        "",
    ]
    assert lines[4:15] == [
        "| variant | what changes |",
        "|---|---|",
        "| SPEC (as reproduced) | the scenario as SPEC §4/§6 defines it |",
        "| exact plant (thrust at O) | SPEC §3b instead of the paper's model §3a |",
        "| actuated arm (default servos) | s1 only: `paper-attitude-s1-actuated`, the joints "
        "driven by the default servos (joint-PD, τ_max 4.1 N·m; SPEC §11), thrust at O |",
        "| τ_d × 0.5 | τ_d = 0.025 s |",
        "| τ_d × 2 | τ_d = 0.1 s |",
        "| inner step halved | attitude loop and plant at 2 kHz |",
        "| dirty derivative: advance, then output | the other order of the filter step |",
        "| initial error × 0.8 | start 20 % closer to X_d(0) |",
        "| initial error × 1.2 | start 20 % farther from X_d(0) |",
    ]
    assert lines[15:] == [
        "",
        "### Table 9 (`s`): the claim holds in 6 of 8 variants",
        "",
        "| variant | margin a | margin b | claim |",
        "|---|---:|---:|:---:|",
        "| SPEC (as reproduced) | +50.0 % | +75.0 % | ✓ |",
        "| exact plant (thrust at O) | -50.0 % | +75.0 % | ✗ (a) |",
        "| τ_d × 0.5 | — | — | ✓ ⚠ |",
        "| τ_d × 2 | +50.0 % | +75.0 % | ✓ |",
        "| inner step halved | +50.0 % | +75.0 % | ✓ |",
        "| dirty derivative: advance, then output | — | — | ✗ (a, b) ⚠ |",
        "| initial error × 0.8 | +50.0 % | +75.0 % | ✓ |",
        "| initial error × 1.2 | +50.0 % | +75.0 % | ✓ |",
        "",
        "⚠ runs that diverged (no RMSE):",
        "- τ_d × 0.5: baseline diverged: boom at 1 s",
        "- dirty derivative: advance, then output: proposed diverged: p diverged; "
        "baseline diverged: b diverged",
        "",
        "Smallest margin over all variants — a: -50.0 %, b: +75.0 %.",
        "",
    ]
    # no divergence: no notes; two tables: two sections
    clean = {k: v for k, v in _outcomes().items()}
    for k in clean:
        clean[k] = {"rmse": [1.0, 1.0] if k[2] == "proposed" else [2.0, 2.0]}
    doc = claims.robustness_document(clean, [(2, "s", ("a", "b")), (3, "s", ("a", "b"))])
    lines = claims.robustness_section(doc)
    assert "⚠ runs that diverged (no RMSE):" not in lines
    assert [ln for ln in lines if ln.startswith("### ")] == [
        "### Table 2 (`s`): the claim holds in 8 of 8 variants",
        "### Table 3 (`s`): the claim holds in 8 of 8 variants",
    ]
    assert lines[-3:] == ["", "Smallest margin over all variants — a: +50.0 %, b: +50.0 %.", ""]


def test_the_actuated_arm_variant_runs_the_actuated_s1_and_only_for_s1(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    v = _variant("actuated-arm")
    assert (v.label, v.overrides, v.initial_error) == ("actuated arm (default servos)", {}, 1.0)
    assert v.applies("paper-attitude-s1")
    assert not v.applies("paper-attitude-s2") and not v.applies("paper-position")
    assert all(w.applies("paper-position") for w in claims.VARIANTS if w is not v)
    sc = claims.variant_scenario(v, "paper-attitude-s1", "baseline")
    want = uamkit.load_scenario("paper-attitude-s1-actuated").with_controller("baseline")
    assert sc.to_dict() == want.to_dict()
    assert sc.to_dict()["arm"]["actuation"] == "torque"
    # its numbers are the actuated run's, not its prescribed twin's (the exact plant)
    monkeypatch.setattr(claims, "VARIANTS", (_variant("exact-plant"), v))
    out = claims.run_variants(
        [("paper-attitude-s1", "attitude"), ("paper-position", "position")],
        ["proposed"],
        workers=1,
    )
    assert set(out) == {
        ("exact-plant", "paper-attitude-s1", "proposed"),
        ("exact-plant", "paper-position", "proposed"),
        ("actuated-arm", "paper-attitude-s1", "proposed"),
    }
    actuated = uamkit.simulate("paper-attitude-s1-actuated", "proposed").rmse()["attitude"]
    got = out[("actuated-arm", "paper-attitude-s1", "proposed")]["rmse"]
    assert got == [float(x) for x in actuated]
    twin = out[("exact-plant", "paper-attitude-s1", "proposed")]["rmse"]
    assert not np.allclose(got, twin, rtol=1e-6, atol=0.0)
    # and in the document it is a row of the s1 table only
    doc = claims.robustness_document(
        {**out, ("exact-plant", "paper-position", "baseline"): {"rmse": [1.0] * 3}}
        | {(k, s, "baseline"): {"rmse": [1.0] * 3} for k, s, _ in out},
        [(3, "paper-attitude-s1", ("φ", "θ", "ψ")), (2, "paper-position", ("x", "y", "z"))],
    )
    s1, pos = doc["tables"]
    assert [r["variant"] for r in s1["variants"]] == ["exact-plant", "actuated-arm"]
    assert [r["variant"] for r in pos["variants"]] == ["exact-plant"]
    assert (s1["of"], pos["of"]) == (2, 1)
    assert s1["variants"][1]["proposed"] == {"rmse": got}
