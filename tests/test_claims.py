"""The robustness check of the paper's claims (``uamkit.claims``)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

import uamkit
from uamkit import claims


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
    assert {v.key for v in claims.VARIANTS} == set(want) | {"spec"}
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
    assert (table["holds_in"], table["of"]) == (len(claims.VARIANTS) - 2, len(claims.VARIANTS))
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
