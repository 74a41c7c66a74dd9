"""Errors as data: the exceptions carry the numbers and names of their messages as
attributes, keep their messages and hierarchy, and survive pickling."""

from __future__ import annotations

import concurrent.futures
import doctest
import math
import multiprocessing
import pickle
import re
import tempfile
from pathlib import Path
from typing import Any, cast

import numpy as np
import pytest

import uamkit
import uamkit.errors

# Where each state component named by a DivergenceError sits in the 13-vector
# [X (3), V (3), q (w, x, y, z), Omega (3)].
STATE_INDEX = {
    **{f"X[{i}]": i for i in range(3)},
    **{f"V[{i}]": 3 + i for i in range(3)},
    **{f"q[{c}]": 6 + i for i, c in enumerate("wxyz")},
    **{f"omega[{i}]": 10 + i for i in range(3)},
}
DIVERGED = re.compile(r"simulation diverged at t = (\d+\.\d{4}) s: (\S+) = (\S+) \(bound (\S+)\)$")
FORCE = 1e6  # N along x_W: the hover UAM passes |V_x| = 1e3 m/s within 2 ms.


def rust_exp(x: float) -> str:
    """``format!("{x:e}")`` of Rust: the shortest round-trip mantissa, bare exponent."""
    if math.isnan(x):
        return "NaN"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return np.format_float_scientific(x, unique=True, trim="-", exp_digits=1).replace("e+", "e")


def pushed_hover(force: float = FORCE) -> uamkit.Scenario:
    """Hover with a constant push `force` (N) along x_W."""
    return uamkit.load_scenario("hover").with_override(
        "disturbance.force", f'{{type = "constant", value = [{force}, 0.0, 0.0]}}'
    )


def divergence_of(run: object) -> uamkit.DivergenceError:
    assert callable(run)
    with pytest.raises(uamkit.DivergenceError) as info:
        run()
    return info.value


def assert_consistent(e: uamkit.DivergenceError) -> None:
    """The attributes are the numbers of the message, and `.state` holds `.value`."""
    assert e.time is not None and e.variable is not None
    assert e.value is not None and e.bound is not None and e.state is not None
    m = DIVERGED.match(str(e))
    assert m, str(e)
    assert m.group(1) == f"{e.time:.4f}"
    assert m.group(2) == e.variable
    assert float(m.group(3)) == e.value and float(m.group(4)) == e.bound
    assert str(e) == (
        f"simulation diverged at t = {e.time:.4f} s: {e.variable} = "
        f"{rust_exp(e.value)} (bound {rust_exp(e.bound)})"
    )
    assert isinstance(e.state, np.ndarray)
    assert e.state.shape == (13,) and e.state.dtype == np.float64
    assert e.state[STATE_INDEX[e.variable]] == e.value
    assert not abs(e.value) <= e.bound


@pytest.mark.parametrize("force", [4e5, FORCE, 2e6])
def test_divergence_carries_time_variable_value_bound_and_state(force: float) -> None:
    sc = pushed_hover(force)
    e = divergence_of(lambda: uamkit.simulate(sc))
    assert_consistent(e)
    assert isinstance(e, uamkit.UamkitError)
    # Constant acceleration a = F/m along x from rest at level attitude (the first outer
    # update, at t = 0, commands level; the next is at 10 ms): V_x = a t, X_x = a t²/2,
    # exact under RK4. The run stops at the first 1 ms inner step with V_x > 1e3 m/s.
    m = uamkit.Plant(sc).mass
    a = force / m
    assert (e.variable, e.bound) == ("V[0]", 1e3)
    assert e.time is not None and e.state is not None
    assert e.time == pytest.approx(math.ceil(1e3 / a / 1e-3) * 1e-3, abs=1e-12)
    assert e.value == pytest.approx(a * e.time, rel=1e-12)
    assert e.state[0] == pytest.approx(0.5 * a * e.time**2, rel=1e-9)
    np.testing.assert_array_equal(e.state[6:10], [1.0, 0.0, 0.0, 0.0])


def test_divergence_of_a_closed_loop_instability() -> None:
    class Flip:
        def outer(self, t: float, s: object, ref: object, dt: float) -> tuple[float, list[float]]:
            return 18.6, [0.0, 0.0, 0.0]

        def inner(self, t: float, s: object, dt: float) -> list[float]:
            return [50.0, 0.0, 0.0]

    e = divergence_of(lambda: uamkit.simulate("hover", Flip(), duration=10.0))
    assert_consistent(e)
    assert e.time is not None and 0.0 < e.time < 10.0


def test_run_batch_keeps_the_attributes_and_prefixes_the_index() -> None:
    sc = pushed_hover()
    direct = divergence_of(lambda: uamkit.simulate(sc))
    out = uamkit._core.run_batch([uamkit.load_scenario("hover"), sc], None, True, True)
    assert isinstance(out[0], dict)
    e = out[1]
    assert isinstance(e, uamkit.DivergenceError)
    assert str(e) == f"scenario #1: {direct}"
    assert (e.time, e.variable, e.value, e.bound) == (
        direct.time,
        direct.variable,
        direct.value,
        direct.bound,
    )
    assert e.state is not None and direct.state is not None
    np.testing.assert_array_equal(e.state, direct.state)
    with pytest.raises(uamkit.DivergenceError, match=r"^scenario #1: simulation diverged"):
        uamkit.run_batch(["hover", sc])


def test_plant_step_divergence_agrees_with_the_fmu() -> None:
    """Plant.step's message and attributes; the same run in the plant FMU (as in
    test_fmu: tau[1] = 200 N·m from rest, 1 ms steps) names the same step and value."""
    plant = uamkit.Plant()
    before = None
    with pytest.raises(uamkit.DivergenceError) as info:
        for _ in range(1000):
            before = plant.state
            plant.step([0.0, 200.0, 0.0, 0.0], 0.001)
    e = info.value
    assert_consistent(e)
    assert e.variable == "omega[0]" and e.bound == 1e3
    assert e.time == pytest.approx(0.108, abs=1e-12)
    # The failed step is not committed: the plant keeps the last good state.
    np.testing.assert_array_equal(plant.state, before)
    assert plant.t == pytest.approx(0.107, abs=1e-12)
    fmu_message = fmu_divergence_message()
    m = re.search(
        r"early termination at t = 0\.107 s: the state diverged in the sub-step from "
        r"t = 0\.107 s to 0\.108 s: omega\[1\] = (\S+) \(bound 1e3\); stopped at t = 0\.107 s$",
        fmu_message,
    )
    assert m, fmu_message
    assert float(m.group(1)) == pytest.approx(e.value, rel=1e-12)


def fmu_divergence_message() -> str:
    from fmpy import simulate_fmu
    from fmpy.fmi1 import FMICallException

    from uamkit.fmu import build_fmu, fmu_library

    messages: list[str] = []

    # FMI 3: its log callback belongs to the instance. (fmpy routes an FMI 2 `logger`
    # through one process-wide proxy that would outlive this function and crash the
    # FMI 2 instances of later tests.)
    def logger(env: object, status: int, category: bytes, message: bytes) -> None:
        messages.append(message.decode())

    with tempfile.TemporaryDirectory() as tmp:
        fmu = build_fmu(3, "plant", Path(tmp), library=fmu_library(build=True))
        # fmpy raises on the FMI 3 doStep's Discard; the reason is in the log.
        with pytest.raises(FMICallException, match="fmi3DoStep.*discard"):
            simulate_fmu(
                str(fmu),
                stop_time=1.0,
                output_interval=0.001,
                start_values={"tau[1]": 200.0},
                output=["omega[1]"],
                logger=logger,
            )
    found = [m for m in messages if "early termination" in m]
    assert len(found) == 1, messages
    return found[0]


def test_invalid_field_gives_field_value_expected() -> None:
    sc = uamkit.load_scenario("hover")
    with pytest.raises(uamkit.ScenarioError) as info:
        sc.with_override("plant.body_mass", "-1")
    e = info.value
    assert (e.field, e.value, e.expected) == ("plant.body_mass", "-1", "a finite mass > 0 kg")
    assert str(e) == "invalid value for `plant.body_mass`: -1 (expected a finite mass > 0 kg)"
    with pytest.raises(uamkit.ScenarioError) as info:
        sc.with_override("plant.body_inertia", "[0.02, -0.5, 0.03]")
    e = info.value
    assert (e.field, e.value) == ("plant.body_inertia[1]", "-0.5")
    assert str(e) == f"invalid value for `{e.field}`: {e.value} (expected {e.expected})"
    # Through the keyword API too.
    with pytest.raises(uamkit.ScenarioError) as info:
        uamkit.simulate("hover", plant__body_mass=-1.0)
    assert (info.value.field, info.value.value) == ("plant.body_mass", "-1")


def test_unknown_names_parse_and_io_errors() -> None:
    sc = uamkit.load_scenario("hover")
    with pytest.raises(uamkit.ScenarioError) as info:
        sc.with_controller("magic")
    e = info.value
    assert (e.field, e.value, e.expected) == (
        "controller",
        "magic",
        ", ".join(uamkit.controllers()),
    )
    assert str(e) == f"unknown controller `magic` (known: {e.expected})"
    with pytest.raises(uamkit.ScenarioError) as info:
        uamkit.load_scenario("no-such-scenario")
    e = info.value
    assert (e.field, e.value) == ("scenario", "no-such-scenario")
    assert e.expected == ", ".join(uamkit.scenarios())
    with pytest.raises(uamkit.ScenarioError) as info:
        sc.with_override("plant.bogus", "1")
    assert (info.value.field, info.value.value) == ("scenario key", "plant.bogus")
    assert info.value.expected is not None and "body_mass" in info.value.expected.split(", ")
    with pytest.raises(uamkit.ScenarioError, match="cannot parse scenario") as info:
        uamkit.Scenario.from_toml("x = [")
    assert (info.value.field, info.value.value, info.value.expected) == (None, None, None)
    missing = Path("/nonexistent/dir/s.toml")
    with pytest.raises(uamkit.ScenarioError, match="i/o error") as info:
        uamkit.Scenario.from_path(missing)
    assert (info.value.field, info.value.value, info.value.expected) == (None, str(missing), None)


def test_controller_error_carries_the_time() -> None:
    class Broken:
        def outer(self, t: float, s: object, ref: object, dt: float) -> tuple[float, list[float]]:
            return 18.6, [0.0, 0.0, 0.0]

        def inner(self, t: float, s: object, dt: float) -> list[float]:
            if t >= 0.25:
                raise RuntimeError("boom")
            return [0.0, 0.0, 0.0]

    with pytest.raises(uamkit.ControllerError) as info:
        uamkit.simulate("hover", Broken(), duration=1.0)
    e = info.value
    assert e.time is not None and 0.25 <= e.time < 0.25 + 1e-9
    assert str(e).startswith(f"controller error at t = {e.time:.4f} s: ")
    assert "boom" in str(e) and isinstance(e.__cause__, RuntimeError)
    with pytest.raises(uamkit.ControllerError, match="no `outer` method") as info:
        uamkit.simulate("hover", cast(Any, object()), duration=1.0)
    assert info.value.time is None


def test_exceptions_pickle_with_their_attributes() -> None:
    div = divergence_of(lambda: uamkit.simulate(pushed_hover()))
    with pytest.raises(uamkit.ScenarioError) as bad:
        uamkit.load_scenario("hover").with_override("plant.body_mass", "-1")
    ctl = uamkit.ControllerError("controller error at t = 0.5000 s: x", time=0.5)
    for e in (div, bad.value, ctl, uamkit.NumericalError("numerical failure: y")):
        back = pickle.loads(pickle.dumps(e))
        assert type(back) is type(e) and str(back) == str(e) and back.args == e.args
        keys = set(vars(e))
        assert set(vars(back)) == keys
        for k in keys - {"result"}:  # the run's Result stays behind (see the class docs)
            np.testing.assert_array_equal(getattr(back, k), getattr(e, k))
    back_div = pickle.loads(pickle.dumps(div))
    assert back_div.variable == "V[0]" and back_div.state is not None
    assert back_div.state[3] == back_div.value
    assert pickle.loads(pickle.dumps(bad.value)).field == "plant.body_mass"


def _diverge_in_worker(force: float) -> None:
    uamkit.simulate(pushed_hover(force))


def test_exceptions_cross_process_boundaries() -> None:
    """A worker process's DivergenceError arrives in the parent with its attributes."""
    here = divergence_of(lambda: _diverge_in_worker(FORCE))
    ctx = multiprocessing.get_context("spawn")
    with concurrent.futures.ProcessPoolExecutor(1, mp_context=ctx) as pool:
        there = pool.submit(_diverge_in_worker, FORCE).exception(timeout=60)
    assert isinstance(there, uamkit.DivergenceError) and str(there) == str(here)
    assert (there.time, there.variable, there.value, there.bound) == (
        here.time,
        here.variable,
        here.value,
        here.bound,
    )
    assert there.state is not None and here.state is not None
    np.testing.assert_array_equal(there.state, here.state)


def test_hierarchy_and_hand_made_exceptions() -> None:
    for cls in (
        uamkit.ScenarioError,
        uamkit.DivergenceError,
        uamkit.ControllerError,
        uamkit.NumericalError,
    ):
        assert issubclass(cls, uamkit.UamkitError) and issubclass(cls, Exception)
        assert getattr(uamkit._core, cls.__name__) is cls
    e = uamkit.DivergenceError("simulation diverged at t = 1.2300 s: omega[1] = inf")
    assert str(e) == "simulation diverged at t = 1.2300 s: omega[1] = inf"
    assert (e.time, e.variable, e.value, e.bound, e.state) == (None,) * 5
    assert uamkit.ScenarioError("x").field is None


def test_errors_module_docstring_examples() -> None:
    result = doctest.testmod(uamkit.errors, optionflags=doctest.ELLIPSIS)
    assert result.attempted >= 2 and result.failed == 0


def test_rust_exp_matches_the_known_formatting() -> None:
    assert [rust_exp(x) for x in (1e3, 1234.5, 1.5e-3, -2.0, math.inf, math.nan)] == [
        "1e3",
        "1.2345e3",
        "1.5e-3",
        "-2e0",
        "inf",
        "NaN",
    ]


def test_divergence_keeps_the_result_up_to_the_divergence() -> None:
    # ~3.8 kN along x: |V_x| passes 1e3 m/s after ~0.5 s, ~50 rows in.
    e = divergence_of(lambda: uamkit.simulate(pushed_hover(3.8e3)))
    assert e.time is not None and 0.3 < e.time < 1.0
    r = e.result
    assert isinstance(r, uamkit.Result)
    assert r.t[-1] <= e.time < r.t[-1] + 0.01 + 1e-12
    # The rows are the run's own: a run that stops before the divergence has them too.
    short = uamkit.simulate(pushed_hover(3.8e3), duration=0.3)
    np.testing.assert_array_equal(short.x, r.x[: short.t.shape[0]])
    # Pickling leaves the result behind, keeps the rest.
    back = pickle.loads(pickle.dumps(e))
    assert back.result is None and back.time == e.time
