"""uamkit.envs.UamEnv: gymnasium conformance, seeding, the physics of the actions, the
termination and truncation rules, and one clear error per bad argument."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import uamkit
from uamkit.envs import TASKS, Spread, Task, UamEnv

ROTORS = (("plant.actuators.type", '"rotors"'),)

# Hover at the origin from rest: the hover scenario's start, no spread, no disturbance.
STILL = Task(name="still", scenario="hover", target=(0.0, 0.0, 0.0), duration=1.0)


def run(env: UamEnv, actions: np.ndarray, seed: int) -> list[tuple[object, ...]]:
    obs, _ = env.reset(seed=seed)
    out: list[tuple[object, ...]] = [(obs,)]
    for a in actions:
        obs, r, te, tr, info = env.step(a)
        out.append((obs, r, te, tr))
        if te or tr:
            break
    return out


@pytest.mark.filterwarnings("ignore::UserWarning")
@pytest.mark.parametrize("name", sorted(TASKS))
def test_check_env_passes_for_every_shipped_task(name: str) -> None:
    check_env(UamEnv(name))


@pytest.mark.filterwarnings("ignore::UserWarning")
@pytest.mark.parametrize(
    "changes",
    [{"action": "rates"}, {"action": "rotors", "overrides": ROTORS}],
    ids=["rates", "rotors"],
)
def test_check_env_passes_for_every_action_kind(changes: dict[str, object]) -> None:
    check_env(UamEnv("hover", **changes))


def test_the_spaces_and_the_observation_layout() -> None:
    env = UamEnv("hold-arm")
    # 14 state values + the arm's 3 joint angles and 3 joint rates.
    assert env.observation_space.shape == (20,)
    assert env.observation_space.dtype == np.float64
    assert env.action_space.shape == (4,)
    assert (env.action_space.low == -1).all() and (env.action_space.high == 1).all()
    obs, info = env.reset(seed=0)
    assert info == {}
    # A unit quaternion with w >= 0, and the joint angles and rates of Eq. 48 at t = 0...
    assert math.isclose(float(np.linalg.norm(obs[6:10])), 1.0, rel_tol=1e-12)
    assert obs[6] >= 0
    k = 0.01 * math.pi
    np.testing.assert_allclose(obs[14:17], [0.0, 25 * k, -60 * k], atol=1e-12)
    np.testing.assert_allclose(obs[17:], [k, -k, 1.2 * k], atol=1e-15)
    # ...and at t = 0.3 s after 30 steps.
    for _ in range(30):
        obs = env.step(np.zeros(4))[0]
    np.testing.assert_allclose(obs[14:17], [0.3 * k, 24.7 * k, -59.64 * k], atol=1e-12)


def test_episodes_are_reproducible_from_a_seed() -> None:
    actions = np.random.default_rng(5).uniform(-0.2, 0.2, (40, 4))
    # Sensors (noise, latency) and a spread start: both seeded by the episode.
    task = Task(
        name="noisy",
        scenario="paper-attitude-s1-mocap",
        duration=2.0,
        initial=Spread(position=0.2, velocity=0.1, euler=0.05, omega=0.05),
    )
    a = run(UamEnv(task), actions, seed=7)
    b = run(UamEnv(task), actions, seed=7)
    assert len(a) == len(b) == 41
    for x, y in zip(a, b, strict=True):
        assert np.array_equal(x[0], y[0]) and x[1:] == y[1:]
    c = run(UamEnv(task), actions, seed=8)
    assert not np.array_equal(a[0][0], c[0][0])
    # The same env re-seeded repeats itself too.
    env = UamEnv(task)
    first = run(env, actions, seed=7)
    run(env, actions, seed=99)
    again = run(env, actions, seed=7)
    assert all(np.array_equal(x[0], y[0]) for x, y in zip(first, again, strict=True))


def test_the_sensors_noise_is_in_the_observation_and_seeded_per_episode() -> None:
    task = Task(name="mocap", scenario="paper-attitude-s1-mocap", duration=1.0)
    env = UamEnv(task)
    zero = np.zeros(4)
    env.reset(seed=1)
    o1 = env.step(zero)[0]
    true = env.fleet.state(0)
    # Measured, not true: mocap noise on the position (the target is the start).
    start = uamkit.load_scenario("paper-attitude-s1-mocap").to_dict()["initial"]["position"]
    target = np.asarray(start)
    err = o1[:3] - (true[:3] - target)
    assert 0 < np.abs(err).max() < 0.01
    env.reset(seed=2)
    o2 = env.step(zero)[0]
    assert not np.array_equal(o1, o2)


def test_a_hover_with_the_exact_hover_thrust_stays_put() -> None:
    env = UamEnv(STILL)
    m = uamkit.Plant(uamkit.load_scenario("hover")).mass
    # The nominal total mass (the controllers' m), summed in its own order.
    assert math.isclose(env.fleet.hover_thrust(0), m * 9.81, rel_tol=1e-15)
    env.reset(seed=0)
    for _ in range(99):
        obs, r, te, tr, _ = env.step(np.zeros(4))
        assert not (te or tr)
    obs, r, te, tr, _ = env.step(np.zeros(4))
    assert tr and not te  # 1 s of 0.01 s steps: truncated at the 100th
    assert np.abs(obs[:6]).max() < 1e-9 and np.abs(obs[10:13]).max() < 1e-12
    assert abs(r - 1.0) < 1e-8  # alive, no error, no action
    # 1 % more thrust climbs: the hover above is not a fixed point by accident.
    env.reset(seed=0)
    for _ in range(50):
        obs = env.step(np.array([0.01, 0.0, 0.0, 0.0]))[0]
    assert obs[2] > 1e-3 and abs(obs[0]) < 1e-9


def test_a_termination_triggers_at_the_divergence_bound() -> None:
    env = UamEnv(STILL, bounds=(1.5, 1e3, 1e3), max_distance=math.inf)
    env.reset(seed=0)
    full = np.array([1.0, 0.0, 0.0, 0.0])  # 2 m g: upwards at g
    steps, te, tr = 0, False, False
    while not (te or tr):
        obs, r, te, tr, _ = env.step(full)
        steps += 1
    # z = g t²/2 passes 1.5 m at t = sqrt(3/g) = 0.553 s: in step 56; the state kept is
    # the last one inside the bound.
    assert (steps, te, tr) == (56, True, False)
    z = env.fleet.state(0)[2]
    assert 1.4 < z <= 1.5 and obs[2] == z
    with pytest.raises(gym.error.ResetNeeded, match="call reset"):
        env.step(full)


def test_the_distance_and_tilt_limits_terminate() -> None:
    env = UamEnv(STILL, max_distance=0.1)
    env.reset(seed=0)
    steps, te = 0, False
    while not te:
        obs, _, te, tr, _ = env.step(np.array([1.0, 0.0, 0.0, 0.0]))
        steps += 1
    # 0.1 m at g/2 t² -> t = 0.143 s: step 15.
    assert steps == 15 and np.linalg.norm(obs[:3]) > 0.1 and not tr
    env = UamEnv(STILL, max_tilt=0.3)
    env.reset(seed=0)
    steps, te = 0, False
    while not te and steps < 100:
        obs, _, te, _, _ = env.step(np.array([0.0, 0.2, 0.0, 0.0]))
        steps += 1
    x, y = obs[7], obs[8]
    tilt = math.acos(1 - 2 * (x * x + y * y))
    assert te and 0.3 < tilt < 0.5, (steps, tilt)


def test_the_body_rate_action_is_tracked_by_the_rate_loop() -> None:
    env = UamEnv(STILL, action="rates", max_tilt=math.inf, max_distance=math.inf)
    env.reset(seed=0)
    # Set points 1.5 rad/s roll and 0.5 rad/s yaw (a · rate_max): the PI rate loop
    # overshoots by about 15 % at 0.1 s and settles within 0.5 s.
    rates = []
    for _ in range(50):
        rates.append(env.step(np.array([0.0, 0.5, 0.0, 0.25]))[0][10:13])
    assert 1.6 < max(r[0] for r in rates) < 1.8
    np.testing.assert_allclose(rates[-1], [1.5, 0.0, 0.5], atol=0.005)


def test_the_rotor_action_commands_each_rotor() -> None:
    env = UamEnv(STILL, action="rotors", overrides=ROTORS, max_tilt=math.inf)
    env.reset(seed=0)
    # Rotors in [0, 10] N: a = 2 T/10 - 1; hover: T = m g / 4 on each.
    m = uamkit.Plant(uamkit.load_scenario("hover")).mass
    a = np.full(4, 2 * (m * 9.81 / 4) / 10 - 1)
    for _ in range(50):
        obs = env.step(a)[0]
    assert np.abs(obs[:6]).max() < 1e-6
    # More thrust on the two left rotors (front-left 0, back-left 1; y is left) rolls
    # about +x_B, with no pitch.
    env.reset(seed=0)
    obs = env.step(a + np.array([0.02, 0.02, -0.02, -0.02]))[0]
    assert obs[10] > 0.01 and abs(obs[11]) < 1e-4 * obs[10]


@pytest.mark.parametrize(
    ("changes", "field", "value"),
    [
        ({"control_dt": 0.0015}, "task.control_dt", "0.0015"),
        ({"duration": 0.015}, "task.duration", "0.015"),
        ({"action": "thrust"}, "task.action", '"thrust"'),
        ({"reference": "circle"}, "task.reference", "'circle'"),
        ({"max_tilt": 0.0}, "task.max_tilt", "0"),
        ({"torque_max": (1.0, -1.0, 1.0)}, "task.torque_max[1]", "-1"),
        ({"initial": Spread(euler=-0.1)}, "task.initial.euler", "-0.1"),
        ({"speed": 3}, "task.speed", "3"),
        ({"torque_max": (1.0, 1.0)}, "task.torque_max", "(1.0, 1.0)"),
        ({"target": (0.0, "up", 1.0)}, "task.target", "(0.0, 'up', 1.0)"),
        ({"duration": "5"}, "task.duration", "'5'"),
        ({"initial": 0.1}, "task.initial", "0.1"),
        ({"action": "rotors"}, "plant.actuators.type", '"ideal"'),
        ({"overrides": (("plant.ideal_attitude", "true"),)}, "plant.ideal_attitude", "true"),
        ({"overrides": (("plant.body_mass", "-1.0"),)}, "plant.body_mass", "-1"),
    ],
)
def test_bad_arguments_give_one_error_naming_field_value_and_range(
    changes: dict[str, object], field: str, value: str
) -> None:
    with pytest.raises(uamkit.ScenarioError) as e:
        UamEnv("hover", **changes)
    assert e.value.field == field
    assert e.value.value == value
    assert e.value.expected
    assert str(e.value).startswith(f"invalid value for `{field}`: {value} (expected ")


def test_bad_actions_name_the_problem() -> None:
    env = UamEnv(STILL)
    env.reset(seed=0)
    with pytest.raises(uamkit.ScenarioError, match=r"`action`.*\(5,\).*shape \(4,\)"):
        env.step(np.zeros(5))
    with pytest.raises(
        uamkit.ScenarioError,
        match=r"^invalid value for `actions\[0, 2\]`: NaN \(expected a finite number",
    ):
        env.step(np.array([0.0, 0.0, math.nan, 0.0]))
    with pytest.raises(uamkit.ScenarioError, match="unknown task `nope`"):
        UamEnv("nope")
    with pytest.raises(gym.error.ResetNeeded):
        UamEnv(STILL).step(np.zeros(4))


def test_actions_are_clipped_to_the_unit_box() -> None:
    a = run(UamEnv(STILL), np.array([[3.0, -7.0, 2.0, 9.0]] * 5), seed=0)
    b = run(UamEnv(STILL), np.array([[1.0, -1.0, 1.0, 1.0]] * 5), seed=0)
    assert all(np.array_equal(x[0], y[0]) for x, y in zip(a, b, strict=True))


def test_domain_randomisation_draws_the_campaign_vary_table_at_each_reset() -> None:
    env = UamEnv("hold-arm", vary="paper-s1-payload")
    base = uamkit.Plant(uamkit.load_scenario("paper-attitude-s1"), payload__mass=0.0).mass
    thrusts = []
    for seed in range(6):
        env.reset(seed=seed)
        thrusts.append(env.fleet.hover_thrust(0))
    masses = np.array(thrusts) / 9.81 - base
    # payload.mass ~ U(0, 1.5) kg, a new draw at each reset, the same for the same seed.
    assert ((masses >= 0) & (masses <= 1.5)).all() and len(set(thrusts)) == 6
    env.reset(seed=3)
    assert env.fleet.hover_thrust(0) == thrusts[3]
