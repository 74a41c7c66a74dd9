"""Exact CLI text the other tests only sample (found by mutation testing, TESTING.md)."""

from __future__ import annotations

from typing import Any

import pytest

import uamkit
from uamkit.cli import main
from uamkit.cli.reproduce import _claims_text


def test_claims_text_is_one_exact_line_per_claim() -> None:
    doc: dict[str, Any] = {
        "tables": [
            {
                "table": 3,
                "scenario": "paper-attitude-s1",
                "claim": "proposed < baseline",
                "claim_ours": {"holds": True, "failing_axes": []},
            },
            {
                "table": 4,
                "scenario": "paper-attitude-s2",
                "claim": "proposed < baseline",
                "claim_ours": {"holds": False, "failing_axes": ["φ", "ψ"]},
            },
        ],
        "robustness": {
            "tables": [
                {
                    "table": 3,
                    "holds_in": 1,
                    "of": 3,
                    "variants": [
                        {"label": "spec", "holds": True},
                        {"label": "a", "holds": False},
                        {"label": "b", "holds": False},
                    ],
                },
                {"table": 4, "holds_in": 1, "of": 1, "variants": [{"label": "x", "holds": True}]},
            ]
        },
        "estimate_claims": {
            "paper-attitude-s1": {"holds": None, "proposed": None, "baseline": 2.5},
            "paper-attitude-s2": {"holds": True, "proposed": 1.23456, "baseline": 10.0},
        },
    }
    assert _claims_text(doc).split("\n") == [
        "Table 3 (paper-attitude-s1): proposed < baseline: holds",
        "Table 4 (paper-attitude-s2): proposed < baseline: does NOT hold (fails on φ, ψ)",
        "Table 3 under variations: holds in 1 of 3 (fails: a; b)",
        "Table 4 under variations: holds in 1 of 1",
        "Fig. 5 (paper-attitude-s1): proposed estimate settles first: undecided "
        "(settling: proposed never, baseline 2.5 s)",
        "Fig. 5 (paper-attitude-s2): proposed estimate settles first: holds "
        "(settling: proposed 1.235 s, baseline 10 s)",
        'The baseline "[23]" is our reconstruction (SPEC §5b).',
    ]


def test_sweep_prints_its_exact_summary_and_header(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["sweep", "hover", "--vary", "payload.mass=0:0.5", "--vary", "payload.t_grasp=0:1"]
    code = main([*argv, "--samples", "2", "--seed", "3", "--set", "duration=0.2"])
    out = capsys.readouterr().out.splitlines()
    assert code == 0
    ctrl = uamkit.load_scenario("hover").to_dict()["controller"]["type"]
    assert out[0] == (
        f"sweep of hover, controller {ctrl}: 2 samples (seed 3), 0 failed; "
        "varied: payload.mass, payload.t_grasp"
    )
    assert out[1] == f"{'metric':<26}{'mean':>14}{'p95':>14}{'max':>14}"
