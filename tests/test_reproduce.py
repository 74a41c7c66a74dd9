"""``uamkit.reproduce``: figures, results.json and a report computed from the runs."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import uamkit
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
        assert list(rows) == [v.key for v in claims.VARIANTS]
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
