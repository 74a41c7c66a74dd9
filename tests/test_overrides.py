"""The one override rule (issue 9, item 1) and batches of anything (item 2).

The controller type is chosen first (a name, a native controller object or a
``controller.type`` override), then every override applies to it, then the scenario is
validated once; the same rule in ``simulate``, ``sweep``, ``run_batch`` and the CLI.

Reliability (issue 11), in-process: no aborts, no silent drops, exact messages.

The property-based tests run in this interpreter on purpose: an abort or a segfault in
the extension kills the pytest process (pytest's faulthandler prints the stack), so the
whole test run fails. Budget: the ``ci`` profile (default, a few seconds);
``UAMKIT_HYPOTHESIS_PROFILE=thorough`` runs 50x more examples by hand.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import tomllib
from hypothesis import given
from hypothesis import strategies as st

import uamkit
from tests.helpers import _floats
from uamkit import cli
from uamkit.cli import scenario_args
from uamkit.cli.common import CliError
from uamkit.cli.scenario_args import apply_settings
from uamkit.sweep import sweep


def gains(sc: uamkit.Scenario) -> dict[str, Any]:
    """The scenario's ``[controller]`` table, as written in its TOML."""
    table: dict[str, Any] = tomllib.loads(sc.to_toml())["controller"]
    return table


def test_a_gain_of_a_named_controller_is_applied() -> None:
    r = uamkit.simulate("paper-attitude-s1", "baseline", duration=1.0, controller__rho1=1.2)
    assert r.controller == "baseline"
    assert gains(r.scenario)["type"] == "baseline"
    assert gains(r.scenario)["rho1"] == 1.2
    default = uamkit.simulate("paper-attitude-s1", "baseline", duration=1.0)
    assert gains(default.scenario)["rho1"] == 0.6
    # The gain reaches the loop: the run differs from the default gains' run.
    assert not np.array_equal(r.torque, default.torque)


def test_a_gain_only_the_named_type_has() -> None:
    r = uamkit.simulate("hover", "se3", duration=1.0, controller__k_x=5)
    assert gains(r.scenario)["k_x"] == 5.0
    # controller__type is the same choice as the controller argument, in any position.
    by_type = uamkit.simulate("hover", controller__k_x=5, controller__type="se3", duration=1.0)
    assert by_type.controller == "se3"
    assert by_type.scenario == r.scenario
    np.testing.assert_array_equal(by_type.x, r.x)


def test_two_different_types_is_an_error_naming_both() -> None:
    with pytest.raises(uamkit.ScenarioError, match=r"controller\.type.*se3.*pid"):
        uamkit.simulate("hover", "pid", controller__type="se3")
    with pytest.raises(
        uamkit.ScenarioError,
        match=r"^unknown controller.type `magic` \(known: proposed, baseline, se3, pid\)$",
    ):
        uamkit.simulate("hover", controller__type="magic")


def test_a_native_controller_brings_its_gains_and_overrides_apply_to_it() -> None:
    se3 = uamkit.Se3(k_x=5.0)
    r = uamkit.simulate("hover", se3, duration=1.0, controller__k_v=3.0)
    g = gains(r.scenario)
    assert (g["type"], g["k_x"], g["k_v"]) == ("se3", 5.0, 3.0)
    by_name = uamkit.simulate("hover", "se3", duration=1.0, controller__k_x=5.0, controller__k_v=3)
    np.testing.assert_array_equal(r.x, by_name.x)


def test_choosing_the_files_type_keeps_its_gains(tmp_path: Path) -> None:
    tuned = uamkit.load_scenario("hover").with_override("controller.beta", "3.5")
    path = tmp_path / "tuned.toml"
    path.write_text(tuned.to_toml(), encoding="utf-8")
    assert gains(uamkit.simulate(path, "proposed", duration=0.5).scenario)["beta"] == 3.5
    # The CLI: `--controller proposed` keeps the file's gains, another type resets them.
    kept = scenario_args.apply_settings(uamkit.load_scenario(path), ["duration=0.5"], "proposed")
    assert gains(kept)["beta"] == 3.5
    other = scenario_args.apply_settings(uamkit.load_scenario(path), [], "baseline")
    assert gains(other) == gains(uamkit.load_scenario("hover").with_controller("baseline"))
    # The CLI gains of another type, after --controller, on any order of --set.
    se3 = scenario_args.apply_settings(uamkit.load_scenario(path), ["controller.k_x=5"], "se3")
    assert gains(se3)["k_x"] == 5.0


def test_cli_override_errors_name_the_flag(capsys: pytest.CaptureFixture[str]) -> None:
    code = cli.main(["run", "hover", "--controller", "se3", "--set", "controller.beta=2"])
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith("uamkit: error: --set controller.beta=2:"), err
    assert "k_x" in err  # the keys the se3 controller has


def test_rate_overrides_in_either_order() -> None:
    sc = uamkit.load_scenario("hover")
    with pytest.raises(uamkit.ScenarioError, match="rates.outer_dt"):
        sc.with_override("rates.outer_dt", "0.02")  # alone: above log_dt
    a = uamkit.simulate(sc, duration=1.0, rates__outer_dt=0.02, rates__log_dt=0.04)
    b = uamkit.simulate(sc, duration=1.0, rates__log_dt=0.04, rates__outer_dt=0.02)
    assert a.scenario == b.scenario
    assert len(a) == 26  # 1 s at 0.04 s, both ends
    np.testing.assert_array_equal(a.x, b.x)
    settings = ["rates.log_dt=0.04", "rates.outer_dt=0.02"]
    apply = scenario_args.apply_settings
    assert apply(sc, settings) == apply(sc, settings[::-1])


def test_sweep_applies_the_gain_to_the_named_controller() -> None:
    res = sweep(
        "hover",
        {"duration": [0.5, 1.0]},
        samples=2,
        controller="baseline",
        controller__rho1=1.2,
    )
    assert res.controller == "baseline"
    assert gains(res.scenario)["rho1"] == 1.2
    # A gain of a type only the controller argument names.
    res = sweep("hover", {"controller.k_x": (4.0, 6.0)}, samples=3, controller="se3")
    assert res.failed == 0
    assert sorted(gains(res.scenario)) == sorted(
        gains(uamkit.load_scenario("hover").with_controller("se3"))
    )


# ------------------------------------------------------------------ batches (item 2)


class Hold:
    """A Python controller: hover thrust, no torque."""

    def outer(self, t: float, state: Any, ref: Any, dt: float) -> Any:
        return 1.0, [0.0, 0.0, 0.0]

    def inner(self, t: float, state: Any, dt: float) -> Any:
        return [0.0, 0.0, 0.0]


def test_batches_of_anything_equal_simulate() -> None:
    short = {"duration": 1.0}
    items: list[Any] = [
        ("hover", "se3", {**short, "controller.k_x": 5.0}),
        ("hover", uamkit.Se3(k_x=5.0), short),
        ("hover", uamkit.Pid(), {"duration": 1.0, "controller__type": "pid"}),
        ("hover", Hold(), short),
        ("hover", "baseline", {**short, "controller__rho1": 1.2}),
    ]
    out = uamkit.run_batch(items, workers=2)
    assert [r.controller for r in out] == ["se3", "se3", "pid", "Hold", "baseline"]
    direct = [
        uamkit.simulate("hover", "se3", duration=1.0, controller__k_x=5.0),
        uamkit.simulate("hover", uamkit.Se3(k_x=5.0), duration=1.0),
        uamkit.simulate("hover", "pid", duration=1.0),
        uamkit.simulate("hover", Hold(), duration=1.0),
        uamkit.simulate("hover", "baseline", duration=1.0, controller__rho1=1.2),
    ]
    for got, want in zip(out, direct, strict=True):
        assert got.scenario == want.scenario
        for col in uamkit.Result.COLUMNS:
            np.testing.assert_array_equal(getattr(got, col), getattr(want, col))
    np.testing.assert_array_equal(out[0].x, out[1].x)


@pytest.mark.parametrize(
    "bad, error, needle",
    [
        (("hover", "magic"), uamkit.ScenarioError, r"^scenario #1: .*magic"),
        (("hover", None, {"plant.body_mass": -1}), uamkit.ScenarioError, "plant.body_mass"),
        (("hover", 3.0), TypeError, r"^scenario #1: .*neither a name"),
        (("hover", None, [1]), TypeError, r"^scenario #1: overrides must be a mapping"),
        (("hover", None, {}, 1), TypeError, r"^scenario #1: arm controller 1 is not an object"),
        (("hover", None, {}, None, 1), TypeError, r"^scenario #1: .*tuple of 5"),
        ("no-such-scenario", uamkit.ScenarioError, r"^scenario #1: .*hover"),
    ],
)
def test_a_bad_item_is_named_by_its_index(bad: Any, error: type, needle: str) -> None:
    with pytest.raises(error, match=needle) as info:
        uamkit.run_batch(["hover", bad])
    assert str(info.value).startswith("scenario #1: ")


def test_a_failing_run_is_named_by_its_index_among_mixed_items() -> None:
    class Flip(Hold):
        def inner(self, t: float, state: Any, dt: float) -> Any:
            return [50.0, 0.0, 0.0]

    pushed = uamkit.load_scenario("hover").with_override(
        "disturbance.force", '{type = "constant", value = [1e6, 0.0, 0.0]}'
    )
    with pytest.raises(uamkit.DivergenceError, match=r"^scenario #2: simulation diverged"):
        uamkit.run_batch([("hover", Hold(), {"duration": 0.5}), "hover", ("hover", Flip())])
    with pytest.raises(uamkit.UamkitError, match=r"^scenario #1: "):
        uamkit.run_batch([("hover", Hold(), {"duration": 0.5}), (pushed, None, {})])


# ------------------------------------------------------ fixed lengths (item 3)


@pytest.mark.parametrize(
    "key",
    ["plant.body_inertia", "initial.position", "arm.mount.translation", "disturbance.wind.mean"],
)
def test_extra_elements_are_an_error_naming_the_field(key: str) -> None:
    sc = uamkit.load_scenario("gusty-circle")
    with pytest.raises(uamkit.ScenarioError) as info:
        uamkit.simulate(sc, **{key.replace(".", "__"): [0.1, 0.1, 0.1, 0.1]})
    assert str(info.value) == (
        f"invalid value for `{key}`: [0.1, 0.1, 0.1, 0.1] "
        "(expected an array of exactly 3 entries (got 4))"
    )
    assert info.value.field == key


def test_extra_elements_in_a_file_are_an_error(tmp_path: Path) -> None:
    path = tmp_path / "long.toml"
    path.write_text('name = "x"\nduration = 1.0\n[initial]\nomega = [0, 0, 0, 1]\n', "utf-8")
    with pytest.raises(uamkit.ScenarioError, match=r"`initial.omega`: \[0, 0, 0, 1\]"):
        uamkit.load_scenario(path)


# --- property-based: nothing crashes, every failure is a uamkit error -----------------
_KEYS = [
    "duration",
    "plant.body_mass",
    "plant.body_inertia",
    "plant.gravity",
    "rates.inner_dt",
    "rates.outer_dt",
    "rates.log_dt",
    "initial.position",
    "initial.omega",
    "initial.euler",
    "payload.mass",
    "payload.t_grasp",
    "controller.beta",
    "controller.k_rate",
    "controller.type",
    "trajectory.type",
    "disturbance.force.value",
    "no.such.key",
    "arm.dh[1].a",
    "plant.body_inertia[5]",
]


_scalars = (
    _floats.map(repr)
    | st.integers(-(10**20), 10**20).map(str)
    | st.sampled_from(["true", "'proposed'", "pid", "[", "]", '"\\u0000"', "{}", "nan", "-inf"])
    | st.text(max_size=12)
)
_values = _scalars | st.lists(_floats.map(repr), max_size=5).map(lambda xs: f"[{', '.join(xs)}]")


@given(pairs=st.lists(st.tuples(st.sampled_from(_KEYS), _values), max_size=4))
def test_overrides_never_crash(pairs: list[tuple[str, str]]) -> None:
    base = uamkit.load_scenario("hover")
    items = [f"{k}={v}" for k, v in pairs]
    try:
        sc = apply_settings(base, items)
    except CliError as exc:
        assert str(exc).startswith("--set")
        assert "\n" not in str(exc)
        return
    try:
        uamkit.simulate(sc, duration=2 * float(sc.to_dict()["rates"]["log_dt"]))
    except uamkit.UamkitError:
        pass
