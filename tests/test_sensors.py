"""Sensing in the loop (SPEC §10) from Python: measured columns, ``uamkit.Sensors`` in a
hand-written loop (the closed loop's own streams), statistics, latency, errors, plots."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from numpy.typing import NDArray

import uamkit
from uamkit import plots

MEASURED = ("x_m", "v_m", "q_m", "euler_m", "omega_m", "acc_m")
S1_LOADS = {"f_ext": [0.5, 0.3, -0.2], "tau_ext": [0.25, 0.25, 0.1]}


def test_without_sensors_the_measured_columns_are_the_truth() -> None:
    r = uamkit.simulate("paper-attitude-s1", duration=1.0)
    for name in MEASURED:
        assert name in uamkit.Result.COLUMNS
        assert getattr(r, name).shape[0] == len(r)
    for m, truth in [("x_m", "x"), ("v_m", "v"), ("q_m", "q"), ("euler_m", "euler")]:
        assert np.array_equal(getattr(r, m), getattr(r, truth)), m
    assert np.array_equal(r.omega_m, r.omega)
    # acc_m is the true specific force Rᵀ(Ẍ + g e3), Ẍ the plant's derivative at the row's
    # state with the input held over the inner step that ends there.
    r = uamkit.simulate("paper-attitude-s1", duration=1.0, record_inputs=True)
    plant = uamkit.Plant(r.scenario)
    for k in (1, 37, 100):
        plant.reset(np.concatenate([r.x[k], r.v[k], r.q[k], r.omega[k]]), r.t[k])
        u_prev = r.inner_input[10 * k - 1]
        xdd = plant.derivative(list(u_prev), **S1_LOADS)[3:6]
        want = plots.quat_to_rot(r.q[k]).T @ (xdd + [0.0, 0.0, 9.81])
        np.testing.assert_allclose(r.acc_m[k], want, atol=1e-9, rtol=0)


def test_the_ideal_profile_is_bit_identical_to_no_sensors() -> None:
    plain = uamkit.simulate("paper-attitude-s1", duration=1.0)
    ideal = uamkit.simulate("paper-attitude-s1", duration=1.0, sensors__profile="ideal")
    assert ideal.scenario.to_dict()["sensors"]["profile"] == "ideal"
    for name in uamkit.Result.COLUMNS:
        assert np.array_equal(getattr(plain, name), getattr(ideal, name)), name


def _loop(name: str, duration: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The closed loop by hand: ``Plant`` + ``Sensors`` + a native controller."""
    sc = uamkit.load_scenario(name)
    plant, ctrl, sensors = uamkit.Plant(sc), uamkit.Proposed(sc), uamkit.Sensors(sc)
    u = [0.0, 0.0, 0.0, 0.0]
    xs, xm = [], []
    n = round(duration / 0.01)
    for k in range(n + 1):
        t = 0.01 * k
        m = sensors.measure(plant, u, **S1_LOADS)
        thrust, att, _rate = ctrl.outer(t, m["state"], uamkit.reference(sc, t), 0.01)
        xs.append(plant.state[:3].copy())
        xm.append(m["x"])
        if k == n:
            break
        for j in range(10):
            if j > 0:
                m = sensors.measure(plant, u, **S1_LOADS)
            tau = ctrl.inner(t + 0.001 * j, m["state"], 0.001)
            u = [thrust, *tau]
            plant.step(u, 0.001, **S1_LOADS)
    return np.array(xs), np.array(xm)


def test_a_hand_written_loop_with_sensors_reproduces_simulate() -> None:
    r = uamkit.simulate("paper-attitude-s1-mocap", duration=1.0)
    xs, xm = _loop("paper-attitude-s1-mocap", 1.0)
    np.testing.assert_allclose(xs, r.x, atol=1e-9, rtol=0)
    np.testing.assert_allclose(xm, r.x_m, atol=1e-12, rtol=0)
    # The sensed loop differs from the ideal one.
    assert not np.allclose(r.x, uamkit.simulate("paper-attitude-s1", duration=1.0).x, atol=1e-9)


def test_position_noise_in_the_log_has_the_configured_variance() -> None:
    sigma = 0.01
    r = uamkit.simulate(
        "hover",
        duration=20.0,
        sensors__position__sigma_position=sigma,
        sensors__seed=5,
    )
    e = r.x_m - r.x
    n = e.shape[0]
    for i in range(3):
        assert abs(e[:, i].mean()) < 4 * sigma / np.sqrt(n)
        chi = (n - 1) * e[:, i].var(ddof=1) / sigma**2
        assert abs(chi - (n - 1)) < 4 * np.sqrt(2 * (n - 1)), i


def test_measure_state_delivers_each_sample_d_later_exactly() -> None:
    sc = uamkit.load_scenario("hover").with_overrides(
        None,
        [
            ("sensors.position.latency", "0.003"),
            ("sensors.gyro.noise_density", "0.001"),
            ("sensors.gyro.latency", "0.002"),
        ],
    )
    undelayed = [("sensors.gyro.latency", "0.0"), ("sensors.position.latency", "0.0")]
    fast = uamkit.Sensors(sc.with_overrides(None, undelayed))
    slow = uamkit.Sensors(sc)
    a, b = [], []
    for n in range(50):
        t = 0.001 * n
        state = [np.sin(t), t, 0.0, np.cos(t), 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.1, 0.0, t]
        a.append(fast.measure_state(t, state, [0.0, 0.0, 0.0]))
        b.append(slow.measure_state(t, state, [0.0, 0.0, 0.0]))
    for n in range(5, 50):
        assert np.array_equal(b[n]["x"], a[n - 3]["x"]), n
        assert np.array_equal(b[n]["gyro"], a[n - 2]["gyro"]), n
    assert not np.array_equal(a[5]["gyro"], a[6]["gyro"])


def test_same_seed_same_noise_other_seed_other_noise() -> None:
    def run(seed: int) -> uamkit.Result:
        return uamkit.simulate("paper-attitude-s1-mocap", duration=0.5, sensors__seed=seed)

    a, b, c = run(3), run(3), run(4)
    for name in uamkit.Result.COLUMNS:
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert not np.array_equal(a.x_m, c.x_m)


def test_bad_sensor_values_and_calls_are_clear_errors() -> None:
    with pytest.raises(uamkit.ScenarioError) as e:
        uamkit.simulate("hover", duration=0.1, sensors__position__latency=0.0015)
    assert str(e.value) == (
        "invalid value for `sensors.position.latency`: 0.0015 (expected a multiple of "
        "rates.inner_dt = 0.001 s in [0, 1] s)"
    )
    with pytest.raises(uamkit.ScenarioError, match="sensors.gyro.noise"):
        uamkit.simulate("hover", duration=0.1, sensors__gyro__noise=1.0)
    s = uamkit.Sensors(uamkit.load_scenario("hover"))
    state = [0.0] * 6 + [1.0, 0.0, 0.0, 0.0] + [0.0] * 3
    s.measure_state(0.0, state, [0.0, 0.0, 0.0])
    with pytest.raises(uamkit.ScenarioError) as e2:
        s.measure_state(0.005, state, [0.0, 0.0, 0.0])
    assert "the next sensor tick 0.001 s" in str(e2.value)


def test_the_shipped_sensed_scenarios_run_and_sense() -> None:
    for name in ("paper-attitude-s1-mocap", "paper-attitude-s2-mocap"):
        assert name in uamkit.scenarios()
        r = uamkit.simulate(name, duration=2.0)
        assert r.scenario.to_dict()["sensors"]["profile"] == "mocap-lab"
        # 1 mm noise plus 5 ms of flight at < 1 m/s.
        err = np.abs(r.x_m - r.x).max()
        assert 0.0 < err < 0.02, (name, err)
        # The Mahony estimate stays close to the true attitude.
        assert np.abs(r.euler_m - r.euler)[:, :2].max() < 0.05, name
    # GNSS: a new fix every 10 rows (10 Hz), delivered 100 ms after it was taken.
    r = uamkit.simulate("paper-attitude-s1-gnss", duration=1.0)
    assert r.scenario.to_dict()["sensors"]["profile"] == "gnss-imu"
    changed = np.flatnonzero(np.any(np.diff(r.x_m, axis=0) != 0.0, axis=1)) + 1
    assert len(changed) > 0 and np.all(changed % 10 == 0), changed
    assert np.array_equal(r.x_m[:10], np.repeat(r.x_m[:1], 10, axis=0))


def _sensed_lines(fig: Figure) -> list[Line2D]:
    return [ln for ln in fig.axes[0].get_lines() if str(ln.get_label()).endswith(": sensed")]


def test_plots_overlay_the_measured_streams() -> None:
    r = uamkit.simulate("paper-attitude-s1-gnss", duration=1.0)
    pos = _sensed_lines(plots.position_figure([r], measured=True))
    att = _sensed_lines(plots.attitude_figure([r], measured=True))
    assert len(pos) == 1 and np.array_equal(np.asarray(pos[0].get_ydata()), r.x_m[:, 0])
    assert len(att) == 1 and np.array_equal(np.asarray(att[0].get_ydata()), r.euler_m[:, 0])
    assert _sensed_lines(plots.position_figure([r])) == []


class GyroOnly:
    """A user estimator: dead reckoning on the gyro, counting its calls."""

    def __init__(self) -> None:
        self.q = np.array([1.0, 0.0, 0.0, 0.0])
        self.resets = 0
        self.updates = 0
        self.references = 0

    def reset(self, q0: list[float]) -> None:
        self.q = np.asarray(q0, dtype=float)
        self.resets += 1

    def update(
        self, dt: float, gyro: list[float], accel: list[float], reference: list[float] | None
    ) -> tuple[list[float], list[float]]:
        self.updates += 1
        self.references += reference is not None
        return list(self.q), list(gyro)


def test_a_python_estimator_replaces_mahony() -> None:
    sc = uamkit.load_scenario("paper-attitude-s1-mocap")
    est = GyroOnly()
    s = uamkit.Sensors(sc, est)
    level = [0.0] * 6 + [1.0, 0.0, 0.0, 0.0] + [0.3, 0.0, 0.0]
    for n in range(25):
        r = s.measure_state(0.001 * n, level, [0.0, 0.0, 0.0])
        assert np.array_equal(r["q"], [1.0, 0.0, 0.0, 0.0])
        assert np.array_equal(r["omega"], r["gyro"])
    # Reset once at the first tick, then one update per tick; the 100 Hz mocap attitude,
    # 5 ms late, arrives at ticks 5 and 15.
    assert (est.resets, est.updates, est.references) == (1, 24, 2)

    class Broken(GyroOnly):
        def update(self, *args: object) -> tuple[list[float], list[float]]:
            raise RuntimeError("filter diverged")

    s = uamkit.Sensors(sc, Broken())
    s.measure_state(0.0, level, [0.0, 0.0, 0.0])
    with pytest.raises(RuntimeError, match="filter diverged"):
        s.measure_state(0.001, level, [0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="truth\\+noise"):
        uamkit.Sensors(uamkit.load_scenario("hover"), GyroOnly())
