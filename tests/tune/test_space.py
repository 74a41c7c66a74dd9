"""Search ranges (uamkit.tune.space): a range must lie inside what the controller
accepts (its own gain rules), a gain gets one --range, and a range that excludes a
default keeps trial 0 at the defaults without optuna's warning.

``uamkit.tune`` in detail: every input message (space, ranges, objective, tune's own
arguments, folders, sample sets), the objective recomputed by hand, the trial loop on an
in-memory study, the report files, and :func:`uamkit.tune.tune`'s plumbing with a
stand-in for the trial evaluation whose scores are known in closed form (so the best
trial, the header line, ``result.json``, ``trials.csv`` and the options reaching the
evaluation are checked against numbers computed here). ``test_tune`` runs real studies.
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import pytest

from tests.helpers import run_cli
from uamkit import tune
from uamkit.tune import space as tspace


@pytest.mark.parametrize(
    ("controller", "ranges", "message"),
    [
        (
            "se3",
            {"k_x": (-10.0, -1.0, "linear")},
            "invalid range for gain `k_x`: -10.0:-1.0:linear (expected values the controller "
            "accepts: a finite number > 0)",
        ),
        (
            "se3",
            {"k_r": (0.0, 5.0, "linear")},
            "invalid range for gain `k_r`: 0.0:5.0:linear (expected values the controller "
            "accepts: a finite number > 0)",
        ),
        (
            "se3",
            {"k_x": (1.0, 1e9)},
            "invalid range for gain `k_x`: 1.0:1000000000.0:log (expected values the controller "
            "accepts: a gain of magnitude <= 1e6 (larger gains overflow the commands))",
        ),
        (
            "proposed",
            {"rho_a": (-1.0, 1.0)},
            "invalid range for gain `rho_a`: -1.0:1.0:linear (expected values the controller "
            "accepts: a finite number >= 0)",
        ),
    ],
)
def test_a_range_outside_the_gain_rules_is_refused(
    controller: str, ranges: dict[str, tuple[float, ...]], message: str
) -> None:
    with pytest.raises(tune.TuneError) as e:
        tune.search_space(controller, None, ranges)
    assert str(e.value) == message


def test_an_accepted_range_is_searched_as_given() -> None:
    space = tune.search_space("proposed", ["rho_a"], {"rho_a": (0.0, 0.5)})
    assert [(p.name, p.low, p.high, p.scale) for p in space] == [("rho_a", 0.0, 0.5, "linear")]


def test_cli_negative_range_is_refused_before_any_trial(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "t"
    argv = ["tune", "se3", "--scenario", "hover", "--trials", "3", "--out", str(out)]
    code, stdout, err = run_cli(capsys, *argv, "--range", "k_x=-10:-1:linear")
    assert (code, stdout) == (2, "")
    assert err == (
        "uamkit: error: invalid range for gain `k_x`: -10.0:-1.0:linear (expected values the "
        "controller accepts: a finite number > 0)\n"
    )
    assert not out.exists()


def test_a_repeated_range_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(tune.TuneError) as e:
        tune.parse_ranges(["k_x=1:2", "k_v=1:2", "k_x=3:4:log"])
    assert str(e.value) == (
        "--range given twice for gain `k_x`: 'k_x=1:2' and 'k_x=3:4:log' (expected one range "
        "per gain)"
    )
    assert tune.parse_ranges(["k_x=1:2", "k_v=3:4:log"]) == {
        "k_x": (1.0, 2.0),
        "k_v": (3.0, 4.0, "log"),
    }
    out = tmp_path / "t"
    argv = ["tune", "se3", "--scenario", "hover", "--trials", "2", "--out", str(out)]
    code, _, err = run_cli(capsys, *argv, "--range", "k_x=5:50", "--range", "k_x=6:60")
    assert code == 2
    assert err == (
        "uamkit: error: --range given twice for gain `k_x`: 'k_x=5:50' and 'k_x=6:60' "
        "(expected one range per gain)\n"
    )
    assert not out.exists()


def test_a_range_excluding_the_default_runs_the_defaults_without_warnings(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "t"
    argv = ["tune", "se3", "--scenario", "hover", "--trials", "3", "--gains", "k_x",
            "--range", "k_x=50:100", "--out", str(out)]  # fmt: skip
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        code, stdout, err = run_cli(capsys, *argv)
    assert code == 0, err
    assert err == ""
    doc = json.loads((out / "report" / "result.json").read_text())
    assert doc["default_gains"]["k_x"] < 50.0  # trial 0: the defaults, outside the range
    rows = (out / "report" / "trials.csv").read_text().splitlines()[1:]
    values = [float(r.split(",")[3]) for r in rows]
    assert values[0] == doc["default_gains"]["k_x"]
    assert all(50.0 <= v <= 100.0 for v in values[1:])


def test_ranges_markdown_rows() -> None:
    text = tspace.ranges_markdown()
    assert text.startswith(
        "**proposed**\n\n| gain | unit | kind | default range | scale | tuned by default |\n"
        "|---|---|---|---|---|---|\n"
    )
    assert "\n**se3**\n\n" in text and text.endswith("\n")
    lines = text.splitlines()
    assert "| `k_x` | N/m | float | 2 – 200 | log | yes |" in lines
    assert "| `derivative_form` | — | choice | `output-first` / `advance-first` | — | no |" in lines
    assert "| `rate_feedforward` | — | switch | false / true | — | no |" in lines
    assert "| `k_r` | N·m/rad | vector3 | 2 – 300 | log | yes |" in lines


# --- arm gains (a torque-actuated arm, SPEC §11) ------------------------------------------
def _arm_meta(kind: str) -> dict[str, dict[str, object]]:
    from uamkit import _core

    return {f"arm.controller.{d['name']}": d for d in _core.gain_metadata(kind)}


def test_arm_gains_are_searched_only_when_named_with_the_catalogue_ranges() -> None:
    meta = _arm_meta("joint-pd")
    assert tspace.search_space("proposed", None, None, "joint-pd") == tspace.search_space(
        "proposed"
    )
    k_p, k_d = meta["arm.controller.k_p"], meta["arm.controller.k_d"]
    assert tspace.search_space(
        "proposed", ["arm.controller.k_d", "lambda", "arm.controller.k_p"], None, "joint-pd"
    ) == [
        *tspace.search_space("proposed", ["lambda"]),  # the flight gains first
        tune.Param("arm.controller.k_p", "arm.controller.k_p", k_p["low"], k_p["high"], "log"),
        tune.Param("arm.controller.k_d", "arm.controller.k_d", k_d["low"], k_d["high"], "log"),
    ]
    # A range alone names the gain; a switch is searched over false/true.
    assert tspace.search_space(
        "se3",
        ["arm.controller.gravity_compensation"],
        {"arm.controller.k_p": (5.0, 50.0)},
        "joint-pd",
    ) == [
        tune.Param("arm.controller.k_p", "arm.controller.k_p", 5.0, 50.0, "log"),
        tune.Param(
            "arm.controller.gravity_compensation",
            "arm.controller.gravity_compensation",
            0.0,
            1.0,
            "linear",
            True,
        ),
    ]
    assert tspace.search_space(
        "se3", [], {"arm.controller.omega_n": (5.0, 50.0)}, "computed-torque"
    ) == [tune.Param("arm.controller.omega_n", "arm.controller.omega_n", 5.0, 50.0, "log")]


@pytest.mark.parametrize(
    ("gains", "ranges", "arm", "message"),
    [
        (
            ["arm.controller.k_p"],
            {"arm.controller.k_p": (0.0, 5.0, "linear")},
            "joint-pd",
            "invalid range for gain `arm.controller.k_p`: 0.0:5.0:linear (expected values the "
            "controller accepts: a finite number > 0)",
        ),
        (
            [],
            {"arm.controller.zeta": (-1.0, 1.0)},
            "computed-torque",
            "invalid range for gain `arm.controller.zeta`: -1.0:1.0:linear (expected values "
            "the controller accepts: a finite number >= 0)",
        ),
        (
            [],
            {"arm.controller.k_d": (1.0, 1e9)},
            "joint-pd",
            "invalid range for gain `arm.controller.k_d`: 1.0:1000000000.0:log (expected "
            "values the controller accepts: a gain of magnitude <= 1e6 (larger gains overflow the "
            "commands))",
        ),
        (
            ["arm.controller.k_q"],
            None,
            "joint-pd",
            "unknown gain `arm.controller.k_q` of arm controller joint-pd (known: "
            "arm.controller.k_p, arm.controller.k_d, arm.controller.gravity_compensation)",
        ),
        (
            ["arm.controller.k_p"],
            None,
            "computed-torque",
            "unknown gain `arm.controller.k_p` of arm controller computed-torque (known: "
            "arm.controller.omega_n, arm.controller.zeta)",
        ),
        (
            ["lambda", "arm.controller.k_p"],
            None,
            None,
            "gain `arm.controller.k_p` is an arm controller's gain (expected a scenario with a "
            'torque-actuated arm, arm.actuation = "torque")',
        ),
    ],
)
def test_bad_arm_gains_are_refused_exactly(
    gains: list[str], ranges: dict[str, tuple[float, ...]] | None, arm: str | None, message: str
) -> None:
    with pytest.raises(tune.TuneError) as e:
        tspace.search_space("proposed", gains, ranges, arm)
    assert str(e.value) == message


def test_the_arm_controller_and_its_gains_in_force() -> None:
    import uamkit

    reach = uamkit.load_scenario("hover-reach")
    assert tspace.arm_controller(uamkit.load_scenario("hover")) is None
    assert tspace.arm_gains(uamkit.load_scenario("hover")) == {}
    assert tspace.arm_controller(reach) == tspace.DEFAULT_ARM_CONTROLLER
    meta = _arm_meta("joint-pd")
    assert tspace.arm_gains(reach) == {k: d["default"] for k, d in meta.items()}
    # The core's default arm controller is DEFAULT_ARM_CONTROLLER: a changed gain writes it.
    stiff = reach.with_overrides(None, [("arm.controller.k_p", "20.0")])
    assert stiff.to_dict()["arm"]["controller"]["type"] == tspace.DEFAULT_ARM_CONTROLLER
    assert tspace.arm_gains(stiff)["arm.controller.k_p"] == 20.0
    ct = reach.with_overrides(
        None, [("arm.controller.type", '"computed-torque"'), ("arm.controller.zeta", "0.7")]
    )
    assert tspace.arm_controller(ct) == "computed-torque"
    assert tspace.arm_gains(ct) == {
        "arm.controller.omega_n": _arm_meta("computed-torque")["arm.controller.omega_n"]["default"],
        "arm.controller.zeta": 0.7,
    }


def test_the_arm_controllers_are_the_cores() -> None:
    import uamkit

    reach = uamkit.load_scenario("hover-reach")
    with pytest.raises(uamkit.ScenarioError) as e:
        reach.with_overrides(None, [("arm.controller.type", '"lqr"')])
    assert str(e.value).endswith(f"(known: {', '.join(tspace.ARM_CONTROLLERS)})")
    for kind in tspace.ARM_CONTROLLERS:
        chosen = reach.with_overrides(None, [("arm.controller.type", f'"{kind}"')])
        assert tspace.arm_controller(chosen) == kind
        assert [i.name for i in tspace.arm_info(kind)] == list(_arm_meta(kind))
