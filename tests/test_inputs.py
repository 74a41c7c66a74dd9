"""Values from Python as the binding reads them (issue 28 findings 4, 8 and 13; issue 23
item 2): NumPy complex numbers are refused exactly as Python ``complex`` is, naming the
field; ``None``, huge integers and ``bytes`` name their field; dict scenarios name the
field, not a line of a text; ``workers`` and batch sizes are bounded before any work; and
overrides given as Python values equal the same overrides given as TOML text."""

from __future__ import annotations

import contextlib
import time
import warnings
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import uamkit
from uamkit import _core

COMPLEX_SCALARS = [
    pytest.param(2 + 5j, id="complex"),
    pytest.param(np.complex128(2 + 5j), id="complex128"),
    pytest.param(np.complex64(2 + 5j), id="complex64"),
]
COMPLEX_ARRAYS = [
    pytest.param([0.25 + 9j, 0.5, 0.75], id="list"),
    pytest.param(np.array([0.25 + 9j, 0.5, 0.75]), id="array"),
    pytest.param(np.array([0.25 + 9j, 0.5, 0.75], dtype=np.complex64), id="array64"),
]
NOT_COMPLEX = "(expected a real number (TOML has no complex numbers))"


# --- complex numbers (finding 8) ----------------------------------------------------


@pytest.mark.parametrize("value", COMPLEX_SCALARS)
def test_a_complex_override_is_refused_naming_the_field(value: Any) -> None:
    with _no_warning():  # no ComplexWarning either
        with pytest.raises(uamkit.ScenarioError) as info:
            uamkit.simulate("hover", duration=value)
    assert str(info.value) == f"invalid value for `duration`: (2+5j) {NOT_COMPLEX}"
    assert (info.value.field, info.value.value) == ("duration", "(2+5j)")
    with pytest.raises(uamkit.ScenarioError) as gain:
        uamkit.Proposed(beta=value)
    assert str(gain.value) == f"invalid value for `controller.beta`: (2+5j) {NOT_COMPLEX}"
    with pytest.raises(uamkit.ScenarioError) as param:
        uamkit.Plant(plant__body_mass=value)
    assert str(param.value) == f"invalid value for `plant.body_mass`: (2+5j) {NOT_COMPLEX}"
    with pytest.raises(uamkit.ScenarioError) as data:
        uamkit.Scenario.from_dict({"name": "c", "duration": value})
    assert str(data.value) == f"invalid value for `duration`: (2+5j) {NOT_COMPLEX}"


@pytest.mark.parametrize("value", COMPLEX_ARRAYS)
def test_a_complex_array_is_refused_naming_the_element(value: Any) -> None:
    want = f"invalid value for `plant.body_inertia[0]`: (0.25+9j) {NOT_COMPLEX}"
    with _no_warning():
        with pytest.raises(uamkit.ScenarioError) as info:
            uamkit.simulate("hover", plant__body_inertia=value)
    assert str(info.value) == want
    d = uamkit.load_scenario("hover").to_dict()
    d["plant"]["body_inertia"] = value
    with pytest.raises(uamkit.ScenarioError) as data:
        uamkit.Scenario.from_dict(d)
    assert str(data.value) == want


@pytest.mark.parametrize(
    "u",
    [
        pytest.param(np.array([18.6 + 1000j, 0, 0, 0]), id="array"),
        pytest.param(np.array([18.6 + 1000j, 0, 0, 0], dtype=np.complex64), id="array64"),
    ],
)
def test_plant_inputs_refuse_complex_arrays_as_lists_are_refused(u: Any) -> None:
    plant = uamkit.Plant(uamkit.load_scenario("hover"))
    with _no_warning():
        with pytest.raises(TypeError, match=r"^u must be real numbers, got a complex array$"):
            plant.step(u, 0.001)
        with pytest.raises(TypeError, match=r"^u\[0\] must be a real number, got the complex"):
            plant.step(list(u), 0.001)
        with pytest.raises(TypeError, match=r"^f_ext must be real numbers, got a complex array"):
            plant.step([18.6, 0, 0, 0], 0.001, f_ext=np.zeros(3, dtype=complex))
        with pytest.raises(TypeError, match=r"^u must be real numbers, got a complex array$"):
            plant.derivative(u)
    before = plant.state.copy()
    for dt in (0.001 + 1j, np.complex128(0.001 + 1j)):
        with pytest.raises(TypeError) as info:
            plant.step([18.6, 0, 0, 0], dt)
        assert str(info.value) == "dt must be a real number, got the complex (0.001+1j)"
    assert np.array_equal(plant.state, before)  # nothing stepped
    # Real numbers of every kind still work.
    plant.step(np.array([18.6, 0, 0, 0], dtype=np.float32), np.float64(0.001))


STATE = [0.0] * 6 + [1.0, 0.0, 0.0, 0.0] + [0.0] * 3


@pytest.mark.parametrize("value", COMPLEX_SCALARS)
def test_scalar_arguments_refuse_complex_naming_the_argument(value: Any) -> None:
    hover = uamkit.load_scenario("hover")
    ref = uamkit.RefPoint([0.0, 0.0, 1.0])
    calls = {
        "yaw": lambda: uamkit.RefPoint([0.0, 0.0, 1.0], yaw=value),
        "t": lambda: uamkit.Proposed().inner(value, STATE),
        "dt": lambda: uamkit.Proposed().outer(0.0, STATE, ref, dt=value),
    }
    calls_t = [lambda: uamkit.reference(hover, value), lambda: uamkit.arm_points(hover, value)]
    with _no_warning():
        for name, call in [*calls.items(), *(("t", c) for c in calls_t)]:
            with pytest.raises(TypeError) as info:
                call()
            assert str(info.value) == f"{name} must be a real number, got the complex (2+5j)"
    # The defaults are unchanged.
    assert uamkit.RefPoint([0.0, 0.0, 1.0]).yaw == 0.0
    assert np.array_equal(
        uamkit.Proposed().inner(0.0, STATE), uamkit.Proposed().inner(0.0, STATE, 0.001)
    )


@contextlib.contextmanager
def _no_warning() -> Iterator[None]:
    """Fails on any warning inside (a ComplexWarning means a silent cast happened)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        yield


# --- values that name their field (finding 13) ----------------------------------------


def test_none_huge_integers_and_bytes_name_the_field() -> None:
    with pytest.raises(uamkit.ScenarioError) as none:
        uamkit.simulate("hover", duration=None)
    assert str(none.value) == (
        "invalid value for `duration`: None (expected a number, bool, string, list or dict "
        "(TOML has no None and no bytes))"
    )
    with pytest.raises(uamkit.ScenarioError) as huge:
        uamkit.simulate("hover", duration=10**400)
    assert huge.value.field == "duration"
    assert str(huge.value) == (
        f"invalid value for `duration`: {'1' + '0' * 59}… (expected an integer within the "
        "64-bit range)"
    )
    with pytest.raises(TypeError) as raw:
        uamkit.simulate(b"hover")  # type: ignore[arg-type]
    assert str(raw.value) == (
        "scenario must be a Scenario, a shipped name, a TOML path (str or os.PathLike of str) "
        "or a dict, got bytes b'hover'"
    )


def test_dict_scenario_errors_name_the_field_not_a_line() -> None:
    d = uamkit.load_scenario("waypoints-grasp").to_dict()
    d["arm"]["dh"][1]["a"] = "long"
    with pytest.raises(uamkit.ScenarioError) as info:
        uamkit.simulate(d)
    assert info.value.field == "arm.dh[1].a"
    assert "line" not in str(info.value)
    d = uamkit.load_scenario("hover").to_dict()
    d["rates"]["inner_dtt"] = 0.001
    with pytest.raises(uamkit.ScenarioError) as unknown:
        uamkit.simulate(d)
    assert str(unknown.value).startswith("unknown scenario key `rates.inner_dtt` (known: ")


# --- bounds on batches (finding 4) ----------------------------------------------------


@pytest.mark.parametrize(
    ("workers", "error"),
    [
        (0, ValueError),
        (-1, ValueError),
        (1025, ValueError),
        (2**40, ValueError),
        (2**80, ValueError),
    ]
    + [(1.5, TypeError), (True, TypeError), ("2", TypeError)],
)
def test_workers_out_of_range_is_one_error_at_once(workers: Any, error: type) -> None:
    start = time.monotonic()
    with pytest.raises(error) as info:
        uamkit.run_batch([("hover", None, {"duration": 0.1})], workers=workers)
    assert str(info.value) == (
        f"workers must be an integer from 1 to 1024 (or None for all cores), got {workers!r}"
    )
    assert time.monotonic() - start < 5.0  # no thread was created


def test_workers_at_the_bounds_run() -> None:
    for workers in (1, 1024, None):
        (r,) = uamkit.run_batch([("hover", None, {"duration": 0.1})], workers=workers)
        assert len(r) == 11


def test_a_batch_larger_than_the_bound_is_refused_before_it_is_read() -> None:
    class Huge:
        """A sequence that claims more scenarios than a call takes; never read."""

        def __len__(self) -> int:
            return 100_001

        def __getitem__(self, i: int) -> Any:
            raise AssertionError("read before the size was checked")

    with pytest.raises(ValueError) as info:
        _core.run_batch(Huge())  # type: ignore[arg-type]
    assert str(info.value) == (
        "scenarios must hold at most 100000 scenarios per call (run more in chunks), got 100001"
    )


# --- overrides as values (issue 23 item 2) --------------------------------------------

VALUES = st.one_of(
    st.floats(allow_nan=False, width=64),
    st.floats(allow_nan=False, width=32).map(np.float32),
    st.integers(min_value=-(2**63), max_value=2**63 - 1),
    st.booleans(),
    st.text(max_size=8),
    st.lists(st.floats(allow_nan=False), max_size=4),
)
KEYS = ["duration", "payload.mass", "plant.body_inertia", "plant.thrust_line", "controller.dob"]


@settings(max_examples=150, deadline=None)
@given(key=st.sampled_from(KEYS), value=VALUES)
def test_a_value_override_equals_its_toml_text(key: str, value: Any) -> None:
    """The value path and the text path are one rule: same scenario or same error."""
    sc = uamkit.load_scenario("hover")

    def outcome(run: Any) -> Any:
        try:
            return run().to_toml()
        except uamkit.ScenarioError as e:
            return (type(e).__name__, str(e))

    by_value = outcome(lambda: sc.with_override_values(None, [(key, value)]))
    by_text = outcome(lambda: sc.with_overrides(None, [(key, _core.to_toml_literal(value))]))
    assert by_value == by_text
