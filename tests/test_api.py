"""The Python API against the native Rust paths (exact agreement) and physics."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from numpy.typing import NDArray

import uamkit

PAPER = ["paper-position", "paper-attitude-s1", "paper-attitude-s2"]


def test_scenarios_are_discoverable() -> None:
    names = uamkit.scenarios()
    for n in PAPER + ["hover"]:
        assert n in names
    sc = uamkit.load_scenario("paper-attitude-s1")
    assert sc.name == "paper-attitude-s1" and sc.duration == 50.0
    again = uamkit.Scenario.from_toml(sc.to_toml())
    assert again == sc


def test_simulate_equals_rust_example_exactly(tmp_path: Path, cargo: str, repo_root: Path) -> None:
    out = tmp_path / "paper.json"
    subprocess.run(
        [cargo, "run", "-q", "-p", "uamkit-core", "--example", "paper", "--", "--json", str(out)],
        cwd=repo_root,
        check=True,
        capture_output=True,
    )
    rows = json.loads(out.read_text())
    assert len(rows) == 6
    for row in rows:
        r = uamkit.simulate(row["scenario"], row["controller"])
        key = "position" if row["scenario"] == "paper-position" else "attitude"
        assert r.rmse()[key].tolist() == row["rmse"], row


def test_result_columns_and_csv(tmp_path: Path) -> None:
    r = uamkit.simulate("paper-attitude-s1", duration=1.0)
    assert len(r) == 101 and r.t[0] == 0.0 and r.t[-1] == pytest.approx(1.0)
    assert r.x.shape == (101, 3) and r.q.shape == (101, 4) and r.thrust.shape == (101,)
    assert np.allclose(np.linalg.norm(r.q, axis=1), 1.0, atol=1e-12)
    # tau_ext is the scenario's constant moment; mass includes the 1 kg payload.
    assert np.allclose(r.tau_ext, [0.25, 0.25, 0.10]) and np.allclose(r.mass, 2.9)
    path = r.to_csv(tmp_path / "log.csv")
    data = np.genfromtxt(path, delimiter=",", names=True)
    assert np.array_equal(data["x_z"], r.x[:, 2]) and np.array_equal(data["t"], r.t)


def test_plant_step_reproduces_simulate_from_logged_inputs() -> None:
    r = uamkit.simulate("paper-attitude-s1", duration=5.0, record_inputs=True)
    sc = r.scenario
    plant = uamkit.Plant(sc)
    plant.reset()
    n_inner = r.inner_t.shape[0]
    assert n_inner == 5000
    f_ext, tau_ext = [0.5, 0.3, -0.2], [0.25, 0.25, 0.10]
    states = [plant.state]
    for k in range(n_inner):
        plant.step(r.inner_input[k], 0.001, f_ext=f_ext, tau_ext=tau_ext)
        if (k + 1) % 10 == 0:
            states.append(plant.state)
    s = np.array(states)
    assert s.shape == (501, 13)
    np.testing.assert_allclose(s[:, 0:3], r.x, atol=1e-9, rtol=0)
    np.testing.assert_allclose(s[:, 3:6], r.v, atol=1e-9, rtol=0)
    np.testing.assert_allclose(s[:, 6:10], r.q, atol=1e-9, rtol=0)
    np.testing.assert_allclose(s[:, 10:13], r.omega, atol=1e-9, rtol=0)


def test_plant_step_reproduces_simulate_in_ideal_attitude_mode() -> None:
    # paper-position: ideal attitude, constant F_ext. The loop holds q(Φ_r) from each
    # outer tick; Plant.step(attitude=Φ_r) does the same through the same core stepper.
    r = uamkit.simulate("paper-position", duration=3.0, record_inputs=True)
    plant = uamkit.Plant(r.scenario)
    assert plant.ideal_attitude
    plant.reset()
    states = [plant.state]
    for k in range(300):
        for j in range(10):
            att = r.euler_ref[k] if j == 0 else None
            plant.step(r.inner_input[10 * k + j], 0.001, f_ext=[0.5, 0.3, -0.2], attitude=att)
        states.append(plant.state)
    s = np.array(states)
    np.testing.assert_allclose(s[:, 0:3], r.x, atol=1e-9, rtol=0)
    np.testing.assert_allclose(s[:, 3:6], r.v, atol=1e-9, rtol=0)
    # Through outer period k the attitude is the held q(Φ_r(t_k)), logged at row k.
    np.testing.assert_allclose(s[1:, 6:10], r.q[:-1], atol=1e-12, rtol=0)
    assert np.all(s[:, 10:13] == 0.0)
    with pytest.raises(ValueError, match="plant.ideal_attitude = false"):
        uamkit.Plant().step([20.0, 0.0, 0.0, 0.0], 0.001, attitude=[0.0, 0.0, 0.0])


def test_native_controller_objects_in_a_python_loop_match_simulate() -> None:
    sc = uamkit.load_scenario("paper-attitude-s1")
    r = uamkit.simulate(sc, duration=3.0)
    plant, ctrl = uamkit.Plant(sc), uamkit.Proposed(sc)
    xs = []
    for k in range(301):
        t = 0.01 * k
        ref = uamkit.reference(sc, t)
        thrust, att, _rate = ctrl.outer(t, plant.state, ref, 0.01)
        xs.append(plant.state[:3].copy())
        if k == 300:
            break
        for j in range(10):
            tau = ctrl.inner(0.01 * k + 0.001 * j, plant.state, 0.001)
            plant.step([thrust, *tau], 0.001, f_ext=[0.5, 0.3, -0.2], tau_ext=[0.25, 0.25, 0.1])
    np.testing.assert_allclose(np.array(xs), r.x, atol=1e-9, rtol=0)


class PythonPD:
    """A pure-Python cascade: PD on position with attitude decoupling, PD on attitude."""

    def __init__(self, mass: float) -> None:
        self.m = mass
        self.att = np.zeros(3)
        self.resets = 0

    def reset(self) -> None:
        self.resets += 1

    def outer(self, t: float, s: np.ndarray, ref: uamkit.RefPoint, dt: float) -> tuple:
        a = ref.acc - 4.0 * (s[0:3] - ref.pos) - 3.0 * (s[3:6] - ref.vel) + [0.0, 0.0, 9.81]
        thrust = self.m * float(np.linalg.norm(a))
        b = a / np.linalg.norm(a)
        self.att = np.array([np.arcsin(-b[1]), np.arctan2(b[0], b[2]), ref.yaw])
        return thrust, self.att

    def inner(self, t: float, s: np.ndarray, dt: float) -> list[float]:
        e = uamkit.euler_from_quat(s[6:10]) - self.att
        return list(-0.4 * e - 0.08 * s[10:13])


def test_pure_python_controller_flies_hover() -> None:
    sc = uamkit.load_scenario("hover")
    pd = PythonPD(mass=1.9)
    r = uamkit.simulate(sc, pd, duration=6.0)
    assert pd.resets == 1 and r.controller == "PythonPD"
    assert np.linalg.norm(r.x[-1] - [0.0, 0.0, 1.0]) < 0.02
    assert np.abs(r.euler[-100:]).max() < 0.01


def test_python_controller_errors_are_reported_with_time_and_cause() -> None:
    class Broken(PythonPD):
        def inner(self, t: float, s: np.ndarray, dt: float) -> list[float]:
            if t >= 0.5:
                raise RuntimeError("boom")
            return super().inner(t, s, dt)

    with pytest.raises(uamkit.ControllerError, match=r"t = 0\.5.*boom") as info:
        uamkit.simulate("hover", Broken(1.9), duration=1.0)
    assert isinstance(info.value.__cause__, RuntimeError)

    class WrongShape(PythonPD):
        def inner(self, t: float, s: np.ndarray, dt: float) -> list[float]:
            return [0.0, 0.0]

    with pytest.raises(uamkit.ControllerError, match="3 entries"):
        uamkit.simulate("hover", WrongShape(1.9), duration=1.0)
    with pytest.raises(uamkit.ControllerError, match="outer"):
        uamkit.simulate("hover", object(), duration=1.0)


def test_divergence_names_time_and_state() -> None:
    class Flip(PythonPD):
        def inner(self, t: float, s: np.ndarray, dt: float) -> list[float]:
            return [50.0, 0.0, 0.0]

    with pytest.raises(uamkit.DivergenceError, match=r"t = \d+\.\d+ s: (omega|V|X)\[\d\]"):
        uamkit.simulate("hover", Flip(1.9), duration=10.0)


def test_bad_input_names_field_and_range() -> None:
    with pytest.raises(uamkit.ScenarioError, match=r"plant\.body_mass.*-1.*> 0"):
        uamkit.simulate("hover", plant__body_mass=-1.0)
    with pytest.raises(uamkit.ScenarioError, match=r"rates\.outer_dt.*multiple"):
        uamkit.simulate("hover", rates__outer_dt=0.0105)
    with pytest.raises(uamkit.ScenarioError, match="known: proposed"):
        uamkit.simulate("hover", "magic")
    with pytest.raises(uamkit.ScenarioError, match="paper-position"):
        uamkit.load_scenario("no-such-scenario")
    with pytest.raises(uamkit.ScenarioError, match="plant.bogus"):
        uamkit.simulate("hover", plant__bogus=1)
    plant = uamkit.Plant()
    with pytest.raises(ValueError, match="u must have 4 entries"):
        plant.step([1.0, 2.0], 0.001)
    with pytest.raises(ValueError, match="dt must be"):
        plant.step([1.0, 0, 0, 0], -0.1)
    with pytest.raises(ValueError, match="state must have 13"):
        plant.reset([0.0] * 12)
    with pytest.raises(uamkit.ScenarioError, match=r"controller\.beta"):
        uamkit.Proposed(beta=-2.0)


def test_gains_and_ablation_switches_reach_the_native_controller() -> None:
    full = uamkit.simulate("paper-attitude-s1", duration=5.0).rmse()["attitude"]
    off = uamkit.simulate("paper-attitude-s1", uamkit.Proposed(dob=False), duration=5.0)
    assert not np.allclose(off.rmse()["attitude"], full)
    same = uamkit.simulate("paper-attitude-s1", uamkit.Proposed(), duration=5.0)
    assert same.rmse()["attitude"].tolist() == full.tolist()


def test_run_batch_equals_sequential() -> None:
    items = [("paper-attitude-s1", "proposed"), ("paper-attitude-s2", "baseline"), "hover"]
    short = [
        (uamkit.load_scenario(i[0]).with_override("duration", "2.0"), i[1])
        if isinstance(i, tuple)
        else uamkit.load_scenario(i).with_override("duration", "2.0")
        for i in items
    ]
    batch = uamkit.run_batch(short, workers=2)
    for item, res in zip(short, batch, strict=True):
        seq = uamkit.simulate(*item) if isinstance(item, tuple) else uamkit.simulate(item)
        assert np.array_equal(res.x, seq.x) and np.array_equal(res.f_hat, seq.f_hat)
    with pytest.raises(ValueError, match="workers"):
        uamkit.run_batch(short, workers=0)


def test_momentum_conserved_through_python_plant() -> None:
    sc = uamkit.load_scenario("paper-attitude-s1").with_override("plant.gravity", "0.0")
    plant = uamkit.Plant(sc)
    plant.reset([0, 0, 0, 0.1, 0, 0, 1, 0, 0, 0, 0.2, -0.1, 0.3])
    p0, l0 = plant.momentum()
    for _ in range(2000):
        plant.step([0.0, 0.0, 0.0, 0.0], 0.001)
    p1, l1 = plant.momentum()
    np.testing.assert_allclose(p1, p0, atol=1e-10)
    np.testing.assert_allclose(l1, l0, atol=1e-10)
    assert np.abs(plant.state[10:13] - [0.2, -0.1, 0.3]).max() > 1e-4  # the arm moved it


def test_plant_from_parameters() -> None:
    light = uamkit.Plant(payload__mass=0.0)
    assert light.mass == pytest.approx(1.9)
    heavy = uamkit.Plant(plant__body_mass=2.68, payload__mass=0.5)
    assert heavy.mass == pytest.approx(3.4)
    with pytest.raises(uamkit.ScenarioError, match="payload.mass"):
        uamkit.Plant(payload__mass=-1.0)
    # A free fall with no thrust: z = -g t² / 2 whatever the arm does (ThroughCog, no torque).
    p = uamkit.Plant(arm__joints__type="paper")
    for _ in range(500):
        p.step([0.0, 0.0, 0.0, 0.0], 0.001)
    assert p.state[2] + 0.5 * 9.81 * 0.5**2 == pytest.approx(0.0, abs=0.05)


def test_callable_reference_and_disturbance_replace_the_scenarios() -> None:
    # The scenario's own trajectory and disturbance given back as callables: same run.
    sc = uamkit.load_scenario("paper-attitude-s1")
    direct = uamkit.simulate(sc, duration=2.0)
    torque = [0.25, 0.25, 0.10]  # paper-attitude-s1's constant moment
    force = [0.5, 0.3, -0.2]

    def ref(t: float) -> uamkit.RefPoint:
        return uamkit.reference(direct.scenario, t)

    def dist(t: float, state: NDArray[np.float64]) -> tuple[list[float], list[float]]:
        assert state.shape == (13,)
        return force, torque

    via = uamkit.simulate(sc, duration=2.0, reference=ref, disturbance=dist)
    np.testing.assert_array_equal(via.x, direct.x)
    np.testing.assert_array_equal(via.tau_ext, direct.tau_ext)
    # A hover reference of our own at 2 m with a 1 N push along x is flown.
    hover = uamkit.simulate(
        "hover",
        duration=10.0,
        reference=lambda t: uamkit.RefPoint([0.0, 0.0, 2.0]),
        disturbance=lambda t, s: ([1.0, 0.0, 0.0], [0.0, 0.0, 0.0]),
    )
    assert np.linalg.norm(hover.x[-1] - [0.0, 0.0, 2.0]) < 0.05
    np.testing.assert_array_equal(hover.f_ext[-1], [1.0, 0.0, 0.0])


def test_a_raising_callable_propagates_as_itself() -> None:
    class Boom(RuntimeError):
        pass

    def dist(t: float, state: NDArray[np.float64]) -> tuple[list[float], list[float]]:
        if t > 0.5:
            raise Boom(f"no wind data at t = {t}")
        return [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]

    with pytest.raises(Boom, match="no wind data"):
        uamkit.simulate("hover", duration=2.0, disturbance=dist)
    with pytest.raises(TypeError, match="must return a uamkit.RefPoint"):
        uamkit.simulate("hover", duration=1.0, reference=lambda t: (0.0, 0.0, 1.0))
    with pytest.raises(TypeError, match="reference must be callable"):
        uamkit.simulate("hover", duration=1.0, reference=3.0)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("cls", "name"),
    [
        (uamkit.Proposed, "proposed"),
        (uamkit.Baseline, "baseline"),
        (uamkit.Se3, "se3"),
        (uamkit.Pid, "pid"),
    ],
)
def test_native_controller_keywords_are_the_catalogue(cls: Any, name: str) -> None:
    """A native controller class accepts exactly its catalogue's gains as keywords."""
    import tomllib

    names = [d["name"] for d in uamkit._core.gain_metadata(name)]
    with pytest.raises(uamkit.ScenarioError) as e:
        cls(no_such_gain=1.0)
    assert str(e.value) == f"unknown {name} gain `no_such_gain` (known: {', '.join(names)})"
    # Every catalogue name is a keyword: the defaults given back build the same controller.
    table = tomllib.loads(cls().config_toml())["controller"]
    assert sorted(k for k in table if k != "type") == sorted(names)
    given = {k: v for k, v in table.items() if k != "type"}
    assert cls(**given).config_toml() == cls().config_toml()
    # The magnitude cap of the catalogue, with the scenario's message.
    real = next(d["name"] for d in uamkit._core.gain_metadata(name) if d["kind"] == "float")
    with pytest.raises(uamkit.ScenarioError, match=rf"controller\.{real}`: 2e6 \(expected a gain"):
        cls(**{real: 2e6})
