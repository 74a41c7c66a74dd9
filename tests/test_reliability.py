"""Reliability (issue 11), in-process: no aborts, no silent drops, exact messages.

The property-based tests run in this interpreter on purpose: an abort or a segfault in
the extension kills the pytest process (pytest's faulthandler prints the stack), so the
whole test run fails. Budget: the ``ci`` profile (default, a few seconds);
``UAMKIT_HYPOTHESIS_PROFILE=thorough`` runs 50x more examples by hand.
"""

from __future__ import annotations

import math
import os
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import uamkit
from uamkit import _core
from uamkit.cli.common import CliError
from uamkit.cli.scenario_args import apply_settings, split_setting

settings.register_profile(
    "ci", max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.register_profile(
    "thorough", max_examples=1500, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.load_profile(os.environ.get("UAMKIT_HYPOTHESIS_PROFILE", "ci"))

ROW_BYTES = 8 * sum(int(c["width"]) for c in uamkit.columns())


# --- 1. aborts: the log budget ------------------------------------------------------


def test_a_run_too_long_to_log_is_rejected_before_it_allocates() -> None:
    with pytest.raises(uamkit.ScenarioError) as info:
        uamkit.simulate("hover", duration=1e6)  # 1e8 rows: tens of GB, used to abort
    e = info.value
    assert (e.field, e.value) == ("duration", "1000000")
    rows = 100_000_001
    gib = rows * ROW_BYTES / 2**30
    assert str(e) == (
        "invalid value for `duration`: 1000000 (expected a run whose log fits in 4.000 GiB "
        "(set UAMKIT_MAX_LOG_BYTES in bytes to raise it): "
        f"{rows} rows at rates.log_dt = 0.01 s × {ROW_BYTES} B = {gib:.3f} GiB; "
        "shorten the run or raise rates.log_dt)"
    )


def test_the_log_limit_is_overridable_and_counts_the_inner_record(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    need = 101 * ROW_BYTES  # 1 s at log_dt = 0.01 s
    monkeypatch.setenv("UAMKIT_MAX_LOG_BYTES", str(need))
    assert len(uamkit.simulate("hover", duration=1.0)) == 101  # exactly at the limit
    with pytest.raises(uamkit.ScenarioError, match=r"\+ 1000 inner records"):
        uamkit.simulate("hover", duration=1.0, record_inputs=True)
    monkeypatch.setenv("UAMKIT_MAX_LOG_BYTES", str(need - 1))
    with pytest.raises(uamkit.ScenarioError, match=f"101 rows .* = {need} B"):
        uamkit.simulate("hover", duration=1.0)
    monkeypatch.setenv("UAMKIT_MAX_LOG_BYTES", "lots")
    with pytest.raises(uamkit.ScenarioError) as info:
        uamkit.simulate("hover", duration=1.0)
    assert str(info.value) == (
        'invalid value for `UAMKIT_MAX_LOG_BYTES`: "lots" '
        "(expected a positive integer number of bytes)"
    )


# --- 2. interrupts raised inside Python parts propagate as themselves ---------------


class _Hover:
    """A minimal Python controller (hover thrust, level attitude, zero torque)."""

    def __init__(self, raise_at: float = math.inf, exc: type[BaseException] = KeyboardInterrupt):
        self.raise_at, self.exc = raise_at, exc

    def outer(self, t: float, state: Any, ref: Any, dt: float) -> Any:
        if t >= self.raise_at:
            raise self.exc()
        return 2.0 * 9.81, [0.0, 0.0, 0.0]

    def inner(self, t: float, state: Any, dt: float) -> Any:
        return [0.0, 0.0, 0.0]


@pytest.mark.parametrize("exc", [KeyboardInterrupt, SystemExit])
def test_interrupts_inside_a_python_controller_are_not_controller_errors(
    exc: type[BaseException],
) -> None:
    with pytest.raises(exc):
        uamkit.simulate("hover", _Hover(0.05, exc), duration=0.2)
    # A plain exception is still a ControllerError naming the time.
    with pytest.raises(uamkit.ControllerError, match=r"t = 0\.0500 s"):
        uamkit.simulate("hover", _Hover(0.05, RuntimeError), duration=0.2)


@pytest.mark.parametrize("exc", [KeyboardInterrupt, SystemExit])
def test_interrupts_inside_reference_and_disturbance_callables(
    exc: type[BaseException],
) -> None:
    def ref(t: float) -> uamkit.RefPoint:
        if t > 0.03:
            raise exc()
        return uamkit.RefPoint([0.0, 0.0, 1.0])

    def dist(t: float, state: Any) -> Any:
        if t > 0.03:
            raise exc()
        return [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]

    with pytest.raises(exc):
        uamkit.simulate("hover", reference=ref, duration=0.2)
    with pytest.raises(exc):
        uamkit.simulate("hover", disturbance=dist, duration=0.2)


class _Strict(_Hover):
    """A Python controller that fails (a plain exception) on a NaN reference."""

    def outer(self, t: float, state: Any, ref: Any, dt: float) -> Any:
        if not np.all(np.isfinite(ref.pos)):
            raise ValueError("NaN reference")
        return super().outer(t, state, ref, dt)


@pytest.mark.parametrize("exc", [KeyboardInterrupt, SystemExit])
def test_an_interrupt_in_a_reference_outranks_the_controller_failure_it_causes(
    exc: type[BaseException],
) -> None:
    """The reference's interrupt comes first (the controller then fails on the NaN it
    left): the interrupt propagates as itself, never as that ControllerError."""

    def ref(t: float) -> uamkit.RefPoint:
        if t > 0.03:
            raise exc()
        return uamkit.RefPoint([0.0, 0.0, 1.0])

    with pytest.raises(exc):
        uamkit.simulate("hover", _Strict(), reference=ref, duration=0.2)


# --- 4. silent drops ------------------------------------------------------------------


class _Estimating(_Hover):
    def __init__(self, estimates: Any) -> None:
        super().__init__()
        self._estimates = estimates

    def estimates(self) -> Any:
        if isinstance(self._estimates, BaseException):
            raise self._estimates
        return self._estimates


@pytest.mark.parametrize(
    ("value", "needle"),
    [
        (ValueError("no estimate yet"), "estimates() raised ValueError: no estimate yet"),
        (([0.1, 0.2, math.nan], [0.0, 0.0, 0.0]), "estimates()[0] (moment) must be finite"),
        (([0.1, 0.2], [0.0, 0.0, 0.0]), "estimates()[0] (moment) must have 3 entries, got 2"),
        (
            ([0.0, 0.0, 0.0], np.zeros(4)),
            "estimates()[1] (internal) must have 3 entries, got 4",
        ),
        (([0.0] * 3,), "estimates() must return 2 items (moment[3], internal[3]), got 1"),
        ("abc", "estimates() must return (moment[3], internal[3]) of finite numbers"),
        (
            (np.array([1j, 0, 0]), [0.0] * 3),
            "estimates()[0] (moment) must be real numbers, got a complex array",
        ),
    ],
)
def test_bad_estimates_are_controller_errors_naming_the_method(value: Any, needle: str) -> None:
    with pytest.raises(uamkit.ControllerError) as info:
        uamkit.simulate("hover", _Estimating(value), duration=0.1)
    assert needle in str(info.value)


def test_good_estimates_are_logged_and_an_interrupt_in_estimates_propagates() -> None:
    r = uamkit.simulate("hover", _Estimating(([0.1, 0.2, 0.3], [1.0, 2.0, 3.0])), duration=0.1)
    assert np.array_equal(r.f_hat, np.tile([0.1, 0.2, 0.3], (len(r), 1)))
    assert np.array_equal(r.delta_hat, np.tile([1.0, 2.0, 3.0], (len(r), 1)))
    with pytest.raises(KeyboardInterrupt):
        uamkit.simulate("hover", _Estimating(KeyboardInterrupt()), duration=0.1)


def test_a_set_value_with_a_line_break_is_an_error() -> None:
    with pytest.raises(CliError) as info:
        split_setting("plant.body_mass=2.0\nduration=5")
    assert str(info.value) == (
        "--set plant.body_mass=2.0...: the setting holds a line break; give one KEY=VALUE per --set"
    )


# --- 6. low-level inputs are checked in the conversion layer --------------------------


@pytest.mark.parametrize(
    ("call", "exc", "message"),
    [
        (lambda: uamkit.RefPoint([math.nan, 0, 0]), ValueError, "pos must be finite"),
        (lambda: uamkit.RefPoint([0, 0, 0], vel=[0, math.inf, 0]), ValueError, "vel must be"),
        (lambda: uamkit.RefPoint([0, 0, 0], yaw=math.nan), ValueError, "yaw must be a finite"),
        (
            lambda: uamkit.RefPoint(np.array([1 + 2j, 0, 0])),
            TypeError,
            "pos must be real numbers, got a complex array",
        ),
        (
            lambda: uamkit.RefPoint([0, 1j, 0]),
            TypeError,
            "pos[1] must be a real number, got the complex 1j",
        ),
        (lambda: uamkit.RefPoint("xyz"), TypeError, "pos must be a sequence of real numbers"),
        (
            lambda: uamkit.euler_from_quat([0, 0, 0, 0]),
            ValueError,
            "q must be a non-zero quaternion (norm > 1e-9), got [0.0, 0.0, 0.0, 0.0]",
        ),
        (lambda: uamkit.euler_from_quat([1, math.nan, 0, 0]), ValueError, "q must be finite"),
        (
            lambda: uamkit.euler_from_quat(np.array([1, 0, 0, 0], dtype=complex)),
            TypeError,
            "complex",
        ),
        (lambda: uamkit.quat_from_euler([0, 0, math.inf]), ValueError, "euler must be finite"),
        (
            lambda: uamkit.reference(uamkit.load_scenario("hover"), math.nan),
            ValueError,
            "t must be a finite time in s, got NaN",
        ),
        (
            lambda: uamkit.arm_points(uamkit.load_scenario("hover"), math.inf),
            ValueError,
            "t must be a finite time in s, got inf",
        ),
        (
            lambda: uamkit.Proposed().outer(math.nan, [0] * 6 + [1, 0, 0, 0] + [0] * 3, _ref()),
            ValueError,
            "t must be a finite time in s",
        ),
        (
            lambda: uamkit.Proposed().inner(0.0, np.zeros(13, dtype=complex)),
            TypeError,
            "state must be real numbers, got a complex array",
        ),
    ],
)
def test_low_level_inputs_reject_non_finite_zero_and_complex(
    call: Any, exc: type[Exception], message: str
) -> None:
    with pytest.raises(exc) as info:
        call()
    assert message in str(info.value)


def _ref() -> uamkit.RefPoint:
    return uamkit.RefPoint([0.0, 0.0, 1.0])


def test_valid_low_level_inputs_still_work() -> None:
    q = uamkit.quat_from_euler([0.1, -0.2, 0.3])
    assert np.allclose(uamkit.euler_from_quat(q), [0.1, -0.2, 0.3])
    # A non-unit quaternion is normalised; numpy float32 and ints are real numbers.
    assert np.allclose(
        uamkit.euler_from_quat(2 * np.asarray(q, dtype=np.float32)), [0.1, -0.2, 0.3], atol=1e-6
    )
    assert np.array_equal(uamkit.RefPoint([1, 2, 3]).pos, [1.0, 2.0, 3.0])


# --- 7. messages ----------------------------------------------------------------------


def test_run_batch_rejects_a_single_scenario_instead_of_iterating_it() -> None:
    with pytest.raises(TypeError) as info:
        uamkit.run_batch("hover")  # type: ignore[arg-type]
    assert str(info.value) == (
        "run_batch takes an iterable of scenarios (e.g. a list), got a single str 'hover'; "
        "write run_batch([...])"
    )
    with pytest.raises(TypeError, match="got a single Scenario"):
        uamkit.run_batch(uamkit.load_scenario("hover"))  # type: ignore[arg-type]


def test_a_typo_in_a_gain_is_reported_at_its_line() -> None:
    text = "name = 'x'\nduration = 1.0\n[controller]\ntype = 'proposed'\nbeta = 1.0\nbetta = 2.0\n"
    with pytest.raises(uamkit.ScenarioError) as info:
        uamkit.Scenario.from_toml(text)
    assert str(info.value).startswith(
        "cannot parse scenario: line 6, column 1 (`betta = 2.0`): unknown field `betta`"
    )


def test_values_the_run_would_trip_on_are_rejected_as_input() -> None:
    with pytest.raises(uamkit.ScenarioError) as info:
        uamkit.simulate("paper-attitude-s1", controller__beta=1e300)
    assert (info.value.field, info.value.value) == ("controller.beta", "1e300")
    with pytest.raises(uamkit.ScenarioError) as info:
        uamkit.simulate("hover", initial__omega=[0.0, 0.0, 5e3])
    assert str(info.value) == (
        "invalid value for `initial.omega[2]`: 5000 "
        "(expected |value| <= 1e3 rad/s (the divergence bound of a run))"
    )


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

_floats = st.floats(allow_nan=True, allow_infinity=True) | st.sampled_from(
    [0.0, -1.0, 1e-300, 1e300, 0.01, 0.5, 2.0]
)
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


_toml_text = st.sampled_from(
    [uamkit.load_scenario(n).to_toml() for n in ("hover", "paper-attitude-s1")]
)


@given(text=_toml_text, cut=st.integers(0, 4000), junk=st.text(max_size=20))
def test_mangled_scenario_files_never_crash(text: str, cut: int, junk: str) -> None:
    mangled = text[:cut] + junk + text[cut + len(junk) :]
    try:
        uamkit.Scenario.from_toml(mangled)
    except uamkit.ScenarioError as exc:
        assert len(str(exc)) < 1000


_leaf = _floats | st.integers(-(10**30), 10**30) | st.booleans() | st.text(max_size=5) | st.none()
_tree = st.recursive(
    _leaf,
    lambda kids: (
        st.lists(kids, max_size=4)
        | st.dictionaries(
            st.sampled_from(["type", "mass", "position", "dh", "a", "x"]), kids, max_size=3
        )
    ),
    max_leaves=10,
)


@given(
    tables=st.dictionaries(
        st.sampled_from(
            ["plant", "arm", "payload", "rates", "initial", "controller", "trajectory"]
        ),
        _tree,
        max_size=3,
    )
)
def test_scenario_dicts_never_crash(tables: dict[str, Any]) -> None:
    doc: dict[str, Any] = {"name": "h", "duration": 0.02, **tables}
    try:
        sc = uamkit.Scenario.from_dict(doc)
    except uamkit.ScenarioError:
        return
    try:
        uamkit.simulate(sc)
    except uamkit.UamkitError:
        pass


_outputs = st.one_of(
    st.none(),
    _floats,
    st.text(max_size=3),
    st.lists(_floats, max_size=4),
    st.tuples(_floats, st.lists(_floats, max_size=4)),
    st.tuples(_floats, st.lists(_floats, min_size=3, max_size=3)),
    st.tuples(_floats, st.lists(_floats, min_size=3, max_size=3), st.lists(_floats, max_size=4)),
    st.just((1j, [0.0, 0.0, 0.0])),
    st.just(np.zeros(3, dtype=complex)),
)


class _Scripted:
    def __init__(self, outer: Any, inner: Any, estimates: Any) -> None:
        self._o, self._i, self._e = outer, inner, estimates

    def outer(self, t: float, state: Any, ref: Any, dt: float) -> Any:
        return self._o

    def inner(self, t: float, state: Any, dt: float) -> Any:
        return self._i

    def estimates(self) -> Any:
        return self._e


@given(outer=_outputs, inner=_outputs, estimates=_outputs)
def test_python_controller_outputs_never_crash(outer: Any, inner: Any, estimates: Any) -> None:
    try:
        uamkit.simulate("hover", _Scripted(outer, inner, estimates), duration=0.02)
    except uamkit.UamkitError as exc:
        assert isinstance(exc, uamkit.ControllerError | uamkit.DivergenceError), repr(exc)


def test_core_columns_cover_the_row_bytes() -> None:
    """The Python column table and the core's agree on the width (the budget's basis)."""
    assert ROW_BYTES == 8 * sum(len(c["components"]) or 1 for c in _core.columns())


# --- 2. a signal during a native run ----------------------------------------------------


class _Alarm(Exception):
    pass


class _AlarmInterrupt(KeyboardInterrupt):
    """A handler's exception that is not an ``Exception`` (as the CLI's ``Terminated``)."""


def _raise_alarm(signum: int, frame: object) -> None:
    raise _Alarm()


def _raise_alarm_interrupt(signum: int, frame: object) -> None:
    raise _AlarmInterrupt()


LONG = {"duration": 20000.0, "rates__log_dt": 1.0}  # ~10 s of native work, 20001 rows


class _Delegating:
    """A Python controller that hovers for ever: the native controller's commands."""

    def __init__(self) -> None:
        self.native = uamkit.Proposed(uamkit.load_scenario("hover"))

    def outer(self, t: float, state: Any, ref: Any, dt: float) -> Any:
        return self.native.outer(t, state, ref, dt)

    def inner(self, t: float, state: Any, dt: float) -> Any:
        return self.native.inner(t, state, dt)


@pytest.mark.parametrize(
    ("run", "raised"),
    [
        (lambda: uamkit.simulate("hover", **LONG), _Alarm),
        (lambda: uamkit.run_batch([("hover", None, LONG)] * 3, workers=2), _Alarm),
        # A Python controller (runs on this thread; a native one inside keeps it hovering):
        # 20000 s is far more than 0.3 s of work. A handler's plain exception raised while
        # the controller's own code runs is that code's failure (a ControllerError), so
        # the handler raises a KeyboardInterrupt here.
        (lambda: uamkit.simulate("hover", _Delegating(), **LONG), _AlarmInterrupt),
    ],
    ids=["simulate", "run_batch", "python-controller"],
)
def test_a_signal_handler_stops_a_native_run_within_milliseconds(
    run: Any, raised: type[BaseException]
) -> None:
    """Whatever the handler raises (here a plain exception from SIGALRM; Ctrl-C's
    KeyboardInterrupt alike) comes out of a native run, which stops at once."""
    import signal
    import time

    handler = _raise_alarm if raised is _Alarm else _raise_alarm_interrupt
    previous = signal.signal(signal.SIGALRM, handler)
    try:
        signal.setitimer(signal.ITIMER_REAL, 0.3)
        start = time.monotonic()
        with pytest.raises(raised):
            run()
        took = time.monotonic() - start
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
    assert 0.3 <= took < 0.8, f"{took:.3f} s"
    # The next run is not cancelled (a fresh flag per call).
    assert len(uamkit.simulate("hover", duration=0.1)) == 11
