"""``uamkit.Plant`` with a torque-actuated arm (SPEC §11): the ``13 + 2n`` state, joint
torques as inputs, the derivative, momentum and mass matrix, and the argument errors."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

import uamkit

ANGLES = [0.3, -0.4, 0.5]


def actuated(**overrides: Any) -> uamkit.Scenario:
    """paper-attitude-s1 with torque actuation (thrust at O), joints from ``ANGLES``."""
    values: list[tuple[str, Any]] = [
        ("plant.thrust_line", "at-body-origin"),
        ("arm.actuation", "torque"),
        ("arm.joints", {"type": "fixed", "angles": ANGLES}),
        *overrides.items(),
    ]
    return uamkit.Scenario.builtin("paper-attitude-s1").with_override_values(overrides=values)


def full_state(rng: np.random.Generator, n: int = 3) -> np.ndarray[Any, np.dtype[np.float64]]:
    q = rng.normal(size=4)
    return np.concatenate(
        [
            rng.normal(size=6),
            q / np.linalg.norm(q),
            rng.normal(size=3),
            rng.uniform(-1, 1, n),
            rng.uniform(-1, 1, n),
        ]
    )


def test_the_state_has_the_joints_and_round_trips() -> None:
    plant = uamkit.Plant(actuated())
    assert plant.joints == 3
    assert uamkit.Plant().joints == 0
    # The default state: at rest at the origin, joints at the reference's start.
    np.testing.assert_array_equal(plant.state[13:], ANGLES + [0.0, 0.0, 0.0])
    y = full_state(np.random.default_rng(1))
    plant.reset(y, 2.5)
    # bit for bit but the quaternion, renormalised (as with a prescribed arm)
    np.testing.assert_array_equal(np.delete(plant.state, range(6, 10)), np.delete(y, range(6, 10)))
    np.testing.assert_allclose(plant.state[6:10], y[6:10], rtol=0, atol=1e-15)
    assert plant.t == 2.5
    # 13 entries: the base only; the joints restart from the reference.
    plant.reset(y[:13])
    np.testing.assert_array_equal(plant.state[13:], ANGLES + [0.0] * 3)
    np.testing.assert_array_equal(plant.state[10:13], y[10:13])


def test_step_holds_the_joint_torques_and_the_drive_limits_them() -> None:
    plant = uamkit.Plant(actuated(**{"arm.drive.torque_max": 1.5}))
    y = full_state(np.random.default_rng(2))
    plant.reset(y)
    np.testing.assert_array_equal(plant.joint_torques()[0], [0.0, 0.0, 0.0])
    u = [25.0, 0.01, -0.02, 0.0]
    d0 = plant.derivative(u, tau_joint=[0.2, -0.1, 3.0])
    # derivative leaves the held command alone
    np.testing.assert_array_equal(plant.joint_torques()[0], [0.0, 0.0, 0.0])
    out = plant.step(u, 1e-4, tau_joint=[0.2, -0.1, 3.0])
    cmd, applied = plant.joint_torques()
    np.testing.assert_array_equal(cmd, [0.2, -0.1, 3.0])
    np.testing.assert_array_equal(applied, [0.2, -0.1, 1.5])
    # one short RK4 step moves along the derivative (first order in dt)
    np.testing.assert_allclose((out - y) / 1e-4, d0, rtol=0, atol=1e-2 * np.max(np.abs(d0)))
    # held: the next step without tau_joint keeps the command, a derivative with None too
    plant.step(u, 1e-4)
    np.testing.assert_array_equal(plant.joint_torques()[0], [0.2, -0.1, 3.0])
    np.testing.assert_array_equal(
        plant.derivative(u), plant.derivative(u, tau_joint=[0.2, -0.1, 3.0])
    )
    assert not np.array_equal(plant.derivative(u), plant.derivative(u, tau_joint=[0.0] * 3))


def test_momentum_is_conserved_without_external_loads() -> None:
    """SPEC §11c: no gravity, thrust, loads or friction, arbitrary joint torques: linear
    momentum and angular momentum about the CoG stay (to integrator tolerance)."""
    sc = actuated(
        **{
            "plant.gravity": 0.0,
            "arm.drive.viscous": 0.0,
            "arm.drive.coulomb": 0.0,
            "arm.link_inertias": [[1e-5, 2e-5, 2.5e-5]] * 3,
        }
    )
    plant = uamkit.Plant(sc)
    rng = np.random.default_rng(3)
    plant.reset(full_state(rng))
    p0, l0 = plant.momentum()
    assert np.linalg.norm(l0) > 1e-3 and np.linalg.norm(p0) > 1e-2
    for k in range(500):
        plant.step(
            [0.0, 0.0, 0.0, 0.0], 1e-3, tau_joint=0.3 * np.sin([k * 0.01, k * 0.02, k * 0.03])
        )
    p1, l1 = plant.momentum()
    assert np.max(np.abs(p1 - p0)) < 1e-9
    assert np.max(np.abs(l1 - l0)) < 1e-9
    assert np.max(np.abs(plant.state[13:16] - ANGLES)) > 0.05  # the arm really moved


def test_mass_matrix_and_cog_follow_the_joints() -> None:
    plant = uamkit.Plant(actuated())
    y = full_state(np.random.default_rng(4))
    plant.reset(y)
    m = plant.mass_matrix()
    assert m.shape == (9, 9)
    np.testing.assert_allclose(m[:3, :3], plant.mass * np.eye(3), rtol=1e-15)
    assert np.all(np.linalg.eigvalsh(m) > 0)
    cog = plant.cog
    y[13] += 0.5
    plant.reset(y)
    assert np.linalg.norm(plant.cog - cog) > 1e-3
    assert not np.array_equal(plant.mass_matrix(), m)


@pytest.mark.parametrize(
    ("call", "kind", "message"),
    [
        (
            lambda p: p.reset(np.r_[np.zeros(6), 1.0, np.zeros(7)]),
            ValueError,
            "state must have 19 entries [X(3), V(3), q(w,x,y,z), omega(3), theta(3), "
            "theta_dot(3)] (or 13 for the base alone), got 14",
        ),
        (
            lambda p: p.reset(np.r_[np.zeros(6), 1.0, np.zeros(9), np.nan, 0.0, 0.0]),
            ValueError,
            "state must be finite, got NaN at entry 16",
        ),
        (
            lambda p: p.step([20.0, 0, 0, 0], 0.001, tau_joint=[1.0, 2.0]),
            uamkit.ScenarioError,
            "invalid value for `tau_joint`: 2 torques (expected 3 torques, one per joint)",
        ),
        (
            lambda p: p.derivative([20.0, 0, 0, 0], tau_joint=[1.0, 2.0, float("inf")]),
            uamkit.ScenarioError,
            "invalid value for `tau_joint[2]`: inf (expected a finite torque, N·m)",
        ),
        (
            lambda p: p.derivative([20.0, 0, 0, 0], tau_joint="abc"),
            TypeError,
            "tau_joint must be a sequence of real numbers, got a str",
        ),
    ],
)
def test_wrong_arguments_name_the_field_value_and_range(
    call: Any, kind: type[Exception], message: str
) -> None:
    plant = uamkit.Plant(actuated())
    before = plant.state
    with pytest.raises(kind) as e:
        call(plant)
    assert str(e.value) == message
    np.testing.assert_array_equal(plant.state, before)
    np.testing.assert_array_equal(plant.joint_torques()[0], [0.0, 0.0, 0.0])


def test_a_prescribed_plant_refuses_the_joint_inputs() -> None:
    plant = uamkit.Plant()
    with pytest.raises(ValueError) as e:
        plant.step([20.0, 0, 0, 0], 0.001, tau_joint=[0.0, 0.0, 0.0])
    assert str(e.value) == (
        "tau_joint is the joint torque input of a torque-actuated arm; this plant has "
        'arm.actuation = "prescribed" (expected tau_joint=None)'
    )
    with pytest.raises(uamkit.ScenarioError) as e2:
        plant.mass_matrix()
    assert str(e2.value) == (
        'invalid value for `arm.actuation`: "prescribed" (expected "torque" for the mass matrix)'
    )
    assert plant.state.shape == (13,)
    assert plant.derivative([20.0, 0, 0, 0]).shape == (13,)


def test_base_rows_under_the_prescribed_motion_are_spec_3b() -> None:
    """SPEC §11c: with the joint torques that make ``θ̈`` the prescribed trajectory's
    (Eq. 48: ``θ̈ = 0``), the actuated plant's base rows are SPEC §3b's (the prescribed
    plant with thrust at O) to 1e-12 relative; random states, times and inputs."""
    prescribed = uamkit.Scenario.builtin("paper-attitude-s1").with_override_values(
        overrides=[("plant.thrust_line", "at-body-origin")]
    )
    torque = prescribed.with_override_values(
        overrides=[
            ("arm.actuation", "torque"),
            ("arm.drive.viscous", 0.0),
            ("arm.drive.coulomb", 0.0),
            ("arm.drive.torque_max", float("inf")),
        ]
    )
    pp, pa = uamkit.Plant(prescribed), uamkit.Plant(torque)
    rng = np.random.default_rng(5)
    c = 0.01 * np.pi
    for _ in range(100):
        t = float(rng.uniform(0.0, 50.0))
        y = full_state(rng)
        y[13:] = [c * t, c * (25 - t), c * (1.2 * t - 60), c, -c, 1.2 * c]
        u = np.r_[rng.uniform(0.0, 40.0), rng.uniform(-1, 1, 3)]
        f_ext, tau_ext = rng.normal(size=3), rng.normal(size=3)
        pp.reset(y[:13], t)
        want = pp.derivative(u, f_ext, tau_ext)
        pa.reset(y, t)
        free = pa.derivative(u, f_ext, tau_ext, tau_joint=np.zeros(3))
        # ν̇ is affine in the joint torques with slope M⁻¹ on the joint columns
        m_inv = np.linalg.inv(pa.mass_matrix())
        tau = np.linalg.solve(m_inv[6:, 6:], -free[16:])
        got = pa.derivative(u, f_ext, tau_ext, tau_joint=tau)
        assert np.max(np.abs(got[16:])) < 1e-12
        a, b = np.r_[got[3:6], got[10:13]], np.r_[want[3:6], want[10:13]]
        assert np.max(np.abs(a - b)) <= 1e-12 * np.max(np.abs(b))


def test_sensors_read_an_actuated_plant_with_its_held_joint_torques() -> None:
    """``Sensors.measure(plant, u)`` reads the base state of the ``13 + 2n`` state, and its
    accelerometer the acceleration under the held joint torques."""
    sc = actuated(**{"sensors.profile": "ideal"})
    plant, sensors = uamkit.Plant(sc), uamkit.Sensors(sc)
    u = [28.0, 0.0, 0.0, 0.0]
    sensors.measure(plant, u)
    tau = [0.5, -0.3, 0.2]
    plant.step(u, 0.001, tau_joint=tau)
    m = sensors.measure(plant, u)
    np.testing.assert_array_equal(m["state"], plant.state[:13])
    g = 9.81 * np.array([0.0, 0.0, 1.0])
    specific = plant.derivative(u)[3:6] + g  # the held command
    assert abs(np.linalg.norm(m["acc"]) - np.linalg.norm(specific)) < 1e-12 * np.linalg.norm(g)
    unforced = plant.derivative(u, tau_joint=[0.0, 0.0, 0.0])[3:6] + g
    assert abs(np.linalg.norm(unforced) - np.linalg.norm(specific)) > 1e-3
