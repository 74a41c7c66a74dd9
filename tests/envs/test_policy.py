"""uamkit.envs.PolicyController: a policy on observations run by ``uamkit.simulate``
sees and does exactly what it sees and does stepping ``UamEnv`` (observations, actions,
states bit for bit, for every action kind, a moving arm and sensors), and one clear
error per bad input."""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from gymnasium.utils import seeding

import uamkit
from uamkit.envs import PolicyController, Task, UamEnv, as_policy

ROOT = Path(__file__).resolve().parents[2]
ROTORS = (("plant.actuators.type", '"rotors"'),)
FREE = {"max_distance": math.inf, "max_tilt": math.inf}


def linear(obs: np.ndarray) -> np.ndarray:
    """A hand-written hover policy on observations (docs/envs.md's layout): PD on the
    position and velocity errors through a small tilt, PD on the attitude."""
    ex, ev, q, w, yaw = obs[0:3], obs[3:6], obs[6:10], obs[10:13], obs[13]
    ax, ay = -1.0 * ex[0] - 0.8 * ev[0], -1.0 * ex[1] - 0.8 * ev[1]
    roll, pitch = 2.0 * q[1], 2.0 * q[2]
    return np.array(
        [
            -0.3 * ex[2] - 0.2 * ev[2],
            0.3 * (-ay / 9.81 - roll) - 0.05 * w[0],
            0.3 * (ax / 9.81 - pitch) - 0.05 * w[1],
            -0.05 * yaw - 0.01 * w[2],
        ]
    )


class Recorder:
    """Calls ``policy`` and keeps every observation and action, as copies."""

    def __init__(self, policy: Any = linear) -> None:
        self.policy = policy
        self.obs: list[np.ndarray] = []
        self.actions: list[np.ndarray] = []

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        a = np.asarray(self.policy(obs), dtype=np.float64)
        self.obs.append(np.array(obs, copy=True))
        self.actions.append(a.copy())
        return a


def env_run(task: Task, seed: int) -> tuple[Recorder, np.ndarray]:
    """The policy stepping ``UamEnv(task)`` to truncation: its record and the true states
    ``[X, V, q, Ω]`` from the start on."""
    env = UamEnv(task)
    rec = Recorder()
    obs, _ = env.reset(seed=seed)
    states = [env.fleet.state(0)]
    done = False
    while not done:
        obs, _, te, tr, _ = env.step(rec(obs))
        states.append(env.fleet.state(0))
        assert not te, f"terminated at step {len(states) - 1}"
        done = tr
    rec.obs.append(obs)  # the last observation (the policy's next input)
    return rec, np.array(states)


CASES = {
    "hover-wrench": Task(name="h", scenario="hover", target=(0.1, -0.1, 0.2), **FREE),
    "hover-rates": Task(name="h", scenario="hover", target=(0.1, -0.1, 0.2), action="rates"),
    "hover-rotors": Task(
        name="h", scenario="hover", target=(0.1, 0, 0.2), action="rotors", overrides=ROTORS, **FREE
    ),
    # the arm moving per Eq. 48 (joint states observed), 1 kg payload, constant loads
    "hold-arm": Task(name="a", scenario="paper-attitude-s1", **FREE),
    # the scenario's trajectory as the reference, sensors (noise, latency, estimator)
    "track-sensors": Task(
        name="s", scenario="paper-attitude-s1-mocap", reference="scenario", **FREE
    ),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_a_policy_in_simulate_equals_stepping_the_env_bit_for_bit(name: str) -> None:
    seed = 11
    task = Task(**{**CASES[name].__dict__, "duration": 1.5})
    want, states = env_run(task, seed)
    # The env's episode seed is its sensors' seed (docs/envs.md, "Seeding and resets").
    episode_seed = int(seeding.np_random(seed)[0].integers(0, 2**63))
    rec = Recorder()
    ctrl = PolicyController(rec, task)
    sc = ctrl.scenario.with_overrides(None, [("duration", "1.5")])
    if sc.to_dict().get("sensors") is not None:
        sc = sc.with_overrides(None, [("sensors.seed", str(episode_seed))])
    res = uamkit.simulate(sc, PolicyController(rec, task, scenario=sc))
    # One outer update per control step and one at the end: 151 observations.
    assert len(rec.obs) == len(want.obs) == 151
    for k, (a, b) in enumerate(zip(rec.obs, want.obs, strict=True)):
        assert np.array_equal(a, b), f"observation {k}: {a - b}"
    # The env's episode ends before a 151st action.
    assert len(rec.actions) == 151 and len(want.actions) == 150
    for k, (a, b) in enumerate(zip(rec.actions[:150], want.actions, strict=True)):
        assert np.array_equal(a, b), f"action {k}"
    got = np.hstack([res.x, res.v, res.q, res.omega])
    assert got.shape == states.shape == (151, 13)
    assert np.array_equal(got, states), np.abs(got - states).max()
    # It flew: the policy acted (not a hover at rest that any action would keep).
    assert np.abs(np.array(rec.actions)).max() > 1e-3


def test_the_hand_written_policy_hovers_at_the_target() -> None:
    # The record above is not of a vehicle at rest: the policy moves it to the target.
    task = CASES["hover-wrench"]
    ctrl = PolicyController(linear, task)
    res = uamkit.simulate(ctrl.scenario, ctrl, duration=8.0)
    assert np.linalg.norm(res.x[0] - [0.0, 0.0, 0.0]) < 1e-12
    assert np.linalg.norm(res.x[-1] - [0.1, -0.1, 0.2]) < 0.005
    assert res.controller == "PolicyController"


def test_run_batch_flies_it_as_simulate_does() -> None:
    ctrl = PolicyController(linear, CASES["hover-rates"])
    one = uamkit.simulate(ctrl.scenario, ctrl, duration=1.0)
    native, again = uamkit.run_batch(
        [(ctrl.scenario, "se3", {"duration": 1.0}), (ctrl.scenario, ctrl, {"duration": 1.0})]
    )
    assert again.controller == "PolicyController" and native.controller == "se3"
    # The run's start resets the rate loop: the second run repeats the first exactly.
    for name in ("x", "v", "q", "omega"):
        assert np.array_equal(getattr(again, name), getattr(one, name)), name
    assert not np.array_equal(native.x, one.x)


def test_a_stable_baselines3_style_model_is_asked_deterministically() -> None:
    class Model:
        def __init__(self) -> None:
            self.flags: list[bool] = []

        def predict(self, obs: np.ndarray, deterministic: bool = False) -> Any:
            self.flags.append(deterministic)
            return linear(obs), None

    model = Model()
    obs = np.zeros(20)
    obs[6] = 1.0
    assert np.array_equal(as_policy(model)(obs), linear(obs))
    as_policy(model, deterministic=False)(obs)
    assert model.flags == [True, False]
    # A plain callable returning (action, state) is read the same way.
    assert np.array_equal(as_policy(lambda o: (linear(o), None))(obs), linear(obs))
    ctrl = PolicyController(model, "hover")
    res = uamkit.simulate(ctrl.scenario, ctrl, duration=0.5)
    assert len(model.flags) == 2 + 51 and all(model.flags[2:])
    assert res.x.shape == (51, 3)


def test_the_command_is_the_env_action_mapping() -> None:
    ctrl = PolicyController(linear, "hover")
    hover = ctrl.fleet.hover_thrust(0)
    state = np.array([0.0, 0.0, 1.0, 0, 0, 0, 1.0, 0, 0, 0, 0, 0, 0])

    def outer_inner(action: list[float]) -> tuple[float, Any]:
        c = PolicyController(lambda o: np.array(action), "hover")
        thrust, att = c.outer(0.0, state, uamkit.RefPoint([0, 0, 1], yaw=0.25), 0.01)
        assert att == [0.0, 0.0, 0.25]
        return thrust, c.inner(0.0, state, 0.001)

    thrust, tau = outer_inner([0.5, 1.0, -0.5, 2.0])  # a₃ clipped to 1
    assert thrust == 1.5 * hover
    assert list(tau) == [1.0, -0.5, 0.5]  # × torque_max (1, 1, 0.5) N·m
    thrust, _ = outer_inner([-3.0, 0.0, 0.0, 0.0])
    assert thrust == 0.0


def test_bad_inputs_are_one_clear_error() -> None:
    with pytest.raises(uamkit.ScenarioError) as info:
        PolicyController(42, "hover")
    assert str(info.value) == (
        "invalid value for `policy`: 42 (expected a callable on observations or an object "
        "with predict() (a stable-baselines3 model))"
    )
    assert info.value.field == "policy"
    with pytest.raises(uamkit.ScenarioError) as info:
        PolicyController(linear, "hover", control_dt=0.02)
    assert str(info.value) == (
        "invalid value for `task.control_dt`: 0.02 (expected the scenario's rates.outer_dt "
        "= 0.01 s (the policy acts at the outer rate))"
    )
    with pytest.raises(uamkit.ScenarioError, match="unknown task `hoover`"):
        PolicyController(linear, "hoover")
    with pytest.raises(uamkit.ScenarioError, match=r"`task\.bogus`"):
        PolicyController(linear, "hover", bogus=1)


@pytest.mark.parametrize(
    ("action", "message"),
    [
        (
            [0.0, 0.0, 0.0],
            r"invalid value for `action`: 'array of shape \(3,\)' "
            r"\(expected shape \(4,\)\)",
        ),
        (
            [0.0, 0.0, math.nan, 0.0],
            r"invalid value for `action\[2\]`: NaN "
            r"\(expected a finite number \(clipped to \[-1, 1\]\)\)",
        ),
    ],
    ids=["shape", "nan"],
)
def test_a_bad_action_fails_the_run_at_its_time(action: list[float], message: str) -> None:
    calls: list[int] = []

    def policy(obs: np.ndarray) -> list[float]:
        calls.append(1)
        return [0.0] * 4 if len(calls) <= 30 else action  # the 31st call: t = 0.3 s

    ctrl = PolicyController(policy, "hover")
    with pytest.raises(
        uamkit.ControllerError,
        match=r"controller error at t = 0\.3000 s: ScenarioError: " + message,
    ):
        uamkit.simulate(ctrl.scenario, ctrl, duration=1.0)


def test_another_scenario_s_rates_are_refused_while_running() -> None:
    ctrl = PolicyController(linear, "hover")
    slow = ctrl.scenario.with_overrides(
        None, [("rates.outer_dt", "0.02"), ("rates.log_dt", "0.02")]
    )
    with pytest.raises(
        uamkit.ControllerError,
        match=r"invalid value for `rates\.outer_dt`: 0\.02 \(expected 0\.01 s, the rate of "
        r"the scenario the controller was built for\)",
    ):
        uamkit.simulate(slow, ctrl, duration=0.1)


@pytest.mark.fmu
def test_the_fmu_example_flies_the_plant_fmu_as_simulate_does(tmp_path: Path) -> None:
    from uamkit.fmu import build_fmu

    sys.path.insert(0, str(ROOT / "examples" / "fmu"))
    try:
        import policy_controller
    finally:
        sys.path.pop(0)
    calls: list[np.ndarray] = []

    def policy(obs: np.ndarray) -> np.ndarray:
        calls.append(obs)
        return policy_controller.linear(obs)

    err = policy_controller.run(build_fmu(2, "plant", tmp_path), duration=1.0, policy=policy)
    assert err < 1e-9
    # 101 outer updates (t = 0, 0.01, ..., 1 s) in the co-simulation and 101 in the
    # native run; the joint states of the moving arm observed.
    assert len(calls) == 202
    for a, b in zip(calls[:101], calls[101:], strict=True):
        assert np.allclose(a, b, rtol=0, atol=1e-9)
    assert not np.array_equal(calls[0][14:17], calls[100][14:17])
