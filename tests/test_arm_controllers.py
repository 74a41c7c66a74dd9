"""Python arm controllers in the Rust loop (``simulate(..., arm_controller=obj)``, SPEC §11):
equal to the native laws bit for bit, and their failures surfacing as the flight
controller's do."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

import uamkit

_F = np.ndarray[Any, np.dtype[np.float64]]

#: Simulated time of each run, s.
DURATION = 0.5


def actuated(**overrides: Any) -> uamkit.Scenario:
    """paper-attitude-s1 with torque-actuated joints (thrust at O), 0.5 s."""
    values: list[tuple[str, Any]] = [
        ("plant.thrust_line", "at-body-origin"),
        ("arm.actuation", "torque"),
        ("duration", DURATION),
        *overrides.items(),
    ]
    return uamkit.Scenario.builtin("paper-attitude-s1").with_override_values(overrides=values)


class JointPd:
    """SPEC §11's joint-pd in Python: ``K_p (θ_r - θ_m) + K_d (θ̇_r - θ̇_m) + ĝ``."""

    model_terms = "gravity"

    def __init__(self, k_p: float, k_d: float) -> None:
        self.k_p, self.k_d = k_p, k_d
        self.calls = 0
        self.resets = 0

    def reset(self) -> None:
        self.resets += 1

    def update(
        self, measured: dict[str, _F], reference: dict[str, _F], model: dict[str, _F], dt: float
    ) -> _F:
        self.calls += 1
        assert set(model) == {"gravity"} and dt == 0.001
        e = reference["theta"] - measured["theta"]
        e_dot = reference["theta_dot"] - measured["theta_dot"]
        out: _F = self.k_p * e + self.k_d * e_dot + model["gravity"]
        return out


class ComputedTorque:
    """SPEC §11's computed-torque in Python: ``M̂ (θ̈_r + K_p e + K_d ė) + n̂ + ĝ``."""

    def __init__(self, omega_n: float, zeta: float) -> None:
        self.k_p, self.k_d = omega_n * omega_n, 2.0 * zeta * omega_n

    def update(
        self, measured: dict[str, _F], reference: dict[str, _F], model: dict[str, _F], dt: float
    ) -> list[float]:
        n = len(measured["theta"])
        assert model["inertia"].shape == (n, n)
        a = (
            reference["theta_ddot"]
            + self.k_p * (reference["theta"] - measured["theta"])
            + self.k_d * (reference["theta_dot"] - measured["theta_dot"])
        )
        m = model["inertia"]
        return [
            sum((m[i, k] * a[k] for k in range(n)), 0.0)
            + model["velocity"][i]
            + model["gravity"][i]
            for i in range(n)
        ]


def run(sc: uamkit.Scenario, arm: Any = None) -> dict[str, Any]:
    """The raw log of ``uamkit._core.simulate`` (every column, the per-joint ones too)."""
    return uamkit._core.simulate(sc, None, False, None, None, arm)


def _assert_same_log(a: dict[str, Any], b: dict[str, Any]) -> None:
    assert a.keys() == b.keys()
    for name in ("theta", "theta_dot", "theta_ref", "tau_joint_cmd", "tau_joint", "x", "q"):
        assert name in a, name
    for name, x in a.items():
        if name == "summary":
            assert x == b[name]
        else:
            np.testing.assert_array_equal(np.asarray(x), np.asarray(b[name]), err_msg=name)


def test_a_python_joint_pd_gives_the_native_log_bit_for_bit() -> None:
    gains = {"type": "joint-pd", "k_p": 9.5, "k_d": 0.75, "gravity_compensation": True}
    sc = actuated(**{"arm.controller": gains})
    native = run(sc)
    pd = JointPd(k_p=9.5, k_d=0.75)
    ours = run(sc, pd)
    assert pd.calls == round(DURATION / 0.001) and pd.resets == 1
    _assert_same_log(native, ours)
    # through the public API too, and the law matters: other gains give another run
    public = uamkit.simulate(sc, arm_controller=JointPd(k_p=9.5, k_d=0.75))
    np.testing.assert_array_equal(public.x, native["x"])
    other = uamkit.simulate(sc, arm_controller=JointPd(k_p=6.4, k_d=0.75))
    assert not np.array_equal(other.x, native["x"])


def test_run_batch_runs_python_arm_controllers_in_place_beside_native_items() -> None:
    gains = {"type": "joint-pd", "k_p": 9.5, "k_d": 0.75, "gravity_compensation": True}
    sc = actuated(**{"arm.controller": gains})
    pd, soft = JointPd(k_p=9.5, k_d=0.75), JointPd(k_p=6.4, k_d=0.75)
    batch = uamkit.run_batch(
        [(sc, None, {}, pd), sc, (sc, "pid", {"duration": 0.25}, soft)], workers=2
    )
    assert pd.calls == round(DURATION / 0.001) and soft.calls == 250
    native = uamkit.simulate(sc)
    np.testing.assert_array_equal(batch[0].x, native.x)  # the Python law = the native one
    np.testing.assert_array_equal(batch[1].x, native.x)
    np.testing.assert_array_equal(batch[0].tau_joint, native.tau_joint)
    alone = uamkit.simulate(sc, "pid", duration=0.25, arm_controller=JointPd(k_p=6.4, k_d=0.75))
    assert batch[2].controller == "pid" and len(batch[2]) == len(alone)
    np.testing.assert_array_equal(batch[2].x, alone.x)
    assert not np.array_equal(batch[2].x, native.x[: len(alone)])


def test_a_python_computed_torque_gives_the_native_log() -> None:
    sc = actuated(**{"arm.controller": {"type": "computed-torque", "omega_n": 20.0, "zeta": 1.0}})
    native = run(sc)
    ours = run(sc, ComputedTorque(20.0, 1.0))
    for name in ("x", "euler", "theta", "tau_joint"):
        np.testing.assert_allclose(ours[name], native[name], rtol=0, atol=1e-12, err_msg=name)
    assert np.max(np.abs(native["tau_joint"])) > 0.01


class Raising:
    model_terms = "none"

    def __init__(self, exc: BaseException, after: int = 3) -> None:
        self.exc, self.after, self.calls = exc, after, 0

    def update(self, measured: Any, reference: Any, model: Any, dt: float) -> list[float]:
        assert model == {}
        self.calls += 1
        if self.calls > self.after:
            raise self.exc
        return [0.0, 0.0, 0.0]


def test_an_exception_in_update_is_a_controller_error_with_its_cause() -> None:
    with pytest.raises(uamkit.ControllerError) as e:
        uamkit.simulate(actuated(), arm_controller=Raising(ValueError("servo table missing")))
    assert "servo table missing" in str(e.value)
    assert isinstance(e.value.__cause__, ValueError)
    assert e.value.time == pytest.approx(0.003, abs=1e-12)


@pytest.mark.parametrize("exc", [KeyboardInterrupt(), SystemExit(3)])
def test_control_flow_exceptions_propagate_as_themselves(exc: BaseException) -> None:
    with pytest.raises(type(exc)):
        uamkit.simulate(actuated(), arm_controller=Raising(exc))


@pytest.mark.parametrize(
    ("result", "message"),
    [
        (
            [1.0, 2.0],
            "arm controller update() joint torques must have 3 entries (one per joint), got 2",
        ),
        (
            "abc",
            "arm controller update() joint torques must be a sequence of 3 real numbers, got str",
        ),
        (
            None,
            "arm controller update() joint torques must be a sequence of 3 real numbers, "
            "got NoneType",
        ),
    ],
)
def test_a_wrong_result_names_what_was_expected(result: Any, message: str) -> None:
    class Wrong:
        def update(self, *args: Any) -> Any:
            return result

    with pytest.raises(uamkit.ControllerError) as e:
        uamkit.simulate(actuated(), arm_controller=Wrong())
    assert message in str(e.value)


def test_a_non_finite_torque_is_refused() -> None:
    class Nan:
        def update(self, *args: Any) -> list[float]:
            return [0.0, float("nan"), 0.0]

    with pytest.raises(uamkit.ControllerError) as e:
        uamkit.simulate(actuated(), arm_controller=Nan())
    assert "non-finite arm joint torque command[1]" in str(e.value)


def test_bad_arm_controller_objects_are_refused_before_the_run() -> None:
    with pytest.raises(uamkit.ControllerError) as e:
        uamkit.simulate(actuated(), arm_controller=object())
    assert "has no `update` method" in str(e.value)

    class BadTerms:
        model_terms = "all"

        def update(self, *args: Any) -> list[float]:
            return [0.0] * 3

    with pytest.raises(ValueError) as e2:
        uamkit.simulate(actuated(), arm_controller=BadTerms())
    assert str(e2.value) == (
        'arm controller model_terms must be "none", "gravity" or "full", got \'all\''
    )
    with pytest.raises(ValueError) as e3:
        uamkit.simulate("paper-attitude-s1", arm_controller=JointPd(1.0, 0.1), duration=0.1)
    assert str(e3.value) == (
        "arm_controller drives a torque-actuated arm; this scenario has arm.actuation = "
        '"prescribed" (set arm.actuation = "torque" or pass arm_controller=None)'
    )


def test_a_failing_reset_is_a_controller_error_with_its_cause() -> None:
    class BadReset(JointPd):
        def reset(self) -> None:
            raise RuntimeError("no encoder zero")

    with pytest.raises(uamkit.ControllerError) as e:
        uamkit.simulate(actuated(), arm_controller=BadReset(1.0, 0.1))
    assert "no encoder zero" in str(e.value)
    assert isinstance(e.value.__cause__, RuntimeError)
