"""The Python API against the native Rust paths (exact agreement) and physics.

The public API (``uamkit``) and the output rules (``uamkit.output``): exact errors,
column names, the results of each entry point (found by mutation testing, TESTING.md).

Reliability (issue 11), in-process: no aborts, no silent drops, exact messages.

The property-based tests run in this interpreter on purpose: an abort or a segfault in
the extension kills the pytest process (pytest's faulthandler prints the stack), so the
whole test run fails. Budget: the ``ci`` profile (default, a few seconds);
``UAMKIT_HYPOTHESIS_PROFILE=thorough`` runs 50x more examples by hand.
"""

from __future__ import annotations

import json
import math
import os
import pickle
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from numpy.typing import NDArray

import uamkit
from tests.helpers import _floats, _names
from uamkit import _core, api, output
from uamkit.output import OutputFolderError
from uamkit.runs.overrides import with_overrides

PAPER = ["paper-position", "paper-attitude-s1", "paper-attitude-s2"]


def test_scenarios_are_discoverable() -> None:
    names = uamkit.scenarios()
    for n in PAPER + ["hover"]:
        assert n in names
    sc = uamkit.load_scenario("paper-attitude-s1")
    assert sc.name == "paper-attitude-s1" and sc.duration == 50.0
    again = uamkit.Scenario.from_toml(sc.to_toml())
    assert again == sc


@pytest.mark.subprocess
@pytest.mark.slow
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


def test_run_batch_logs_equal_one_by_one_simulate_byte_for_byte() -> None:
    """Every logged column and the summary of each ``run_batch`` result equal the one-by-one
    ``simulate`` run's, byte for byte: a group of ten that shares the arm table (and runs
    in lock step), beside scenarios of other structures (torque-actuated arm, sensors,
    turbulence, a grasp)."""
    base = uamkit.load_scenario("paper-attitude-s1").with_override("duration", "1.0")
    items = [
        base.with_overrides(
            None,
            [
                ("payload.mass", repr(0.3 + 0.1 * i)),
                ("disturbance.force.value[0]", repr(0.05 * i)),
            ],
        )
        for i in range(10)
    ]
    for name in ("hover-reach", "gusty-circle", "waypoints-grasp", "paper-attitude-s1-gnss"):
        items.append(uamkit.load_scenario(name).with_override("duration", "1.0"))
    batch = uamkit.run_batch(items, workers=2)
    names = (*uamkit.Result.COLUMNS, "inner_t", "inner_input", "inner_saturated")
    for sc, res in zip(items, batch, strict=True):
        one = uamkit.simulate(sc)
        for name in names:
            a, b = np.asarray(getattr(res, name)), np.asarray(getattr(one, name))
            assert (a.dtype, a.shape) == (b.dtype, b.shape), (sc.name, name)
            assert a.tobytes() == b.tobytes(), (sc.name, name)
        assert repr(res.summary()) == repr(one.summary()), sc.name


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


# --- discovery, scenarios ---------------------------------------------------------
def test_names_of_scenarios_and_controllers() -> None:
    assert uamkit.controllers() == ["proposed", "baseline", "se3", "pid"]
    names = uamkit.scenarios()
    assert names == list(_core.builtin_scenarios()) and isinstance(names, list)
    assert names[:3] == ["paper-position", "paper-attitude-s1", "paper-attitude-s2"]
    assert {"hover", "paper-attitude-s1-gnss"} <= set(names)


def test_native_controller_classes_carry_their_type_and_gains() -> None:
    for cls, name in (
        (uamkit.Proposed, "proposed"),
        (uamkit.Baseline, "baseline"),
        (uamkit.Se3, "se3"),
        (uamkit.Pid, "pid"),
    ):
        c = cls()
        assert isinstance(c, uamkit.NativeController) and isinstance(c, cls)
        assert c.name == name
    hover = uamkit.load_scenario("hover")
    r = uamkit.simulate(hover, uamkit.Se3(hover, k_x=9.0), duration=1.0)
    assert r.scenario.to_dict()["controller"]["k_x"] == 9.0
    assert r.controller == "se3"
    with pytest.raises(uamkit.ScenarioError, match=r"controller\.k_x"):
        uamkit.Se3(k_x=-1.0)


def test_load_scenario_from_every_kind_of_source(tmp_path: Path) -> None:
    sc = uamkit.load_scenario("hover")
    assert uamkit.load_scenario(sc) is sc
    assert uamkit.load_scenario(sc.to_dict()) == sc
    text = sc.to_toml().replace('name = "hover"', 'name = "mine"')
    path = tmp_path / "mine.toml"
    path.write_text(text)
    for given_ in (path, str(path)):
        assert uamkit.load_scenario(given_).name == "mine"
    # a path without the suffix: found because it exists
    bare = tmp_path / "noext"
    bare.write_text(text)
    assert uamkit.load_scenario(str(bare)).name == "mine"
    # a relative path with a separator that does not exist: a file error, not a name error
    with pytest.raises(uamkit.ScenarioError) as e:
        uamkit.load_scenario(os.path.join("nowhere", "x"))
    assert e.value.value is not None and "nowhere" in e.value.value
    assert e.value.field is None
    with pytest.raises(uamkit.ScenarioError) as e:
        uamkit.load_scenario(str(tmp_path / "missing.toml"))
    assert e.value.field is None and "missing.toml" in str(e.value)
    # a file named like a shipped scenario in the current folder: the name wins
    with pytest.raises(uamkit.ScenarioError) as e:
        uamkit.load_scenario("no-such")
    assert str(e.value) == (f"unknown scenario `no-such` (known: {', '.join(uamkit.scenarios())})")
    assert (e.value.field, e.value.value) == ("scenario", "no-such")


def test_a_shipped_name_wins_over_a_file_of_that_name(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "hover").write_text("not toml at all [")
    assert uamkit.load_scenario("hover").name == "hover"


def test_scenario_schema_is_the_cores() -> None:
    schema = uamkit.scenario_schema()
    assert schema == json.loads(_core.scenario_schema())
    assert schema["type"] == "object" and "plant" in schema["properties"]


def test_overrides_rule_double_underscore_and_python_values() -> None:
    sc = uamkit.load_scenario("paper-attitude-s1")
    got = with_overrides(
        sc,
        {"plant__body_mass": 2.0, "controller.tau_d": 0.07, "initial__position": [1, 2, 3]},
        "proposed",
    ).to_dict()
    assert got["plant"]["body_mass"] == 2.0
    assert got["controller"]["tau_d"] == 0.07 and got["controller"]["type"] == "proposed"
    assert got["initial"]["position"] == [1.0, 2.0, 3.0]
    same = with_overrides(sc, {"duration": 3.0}).to_dict()
    assert same["duration"] == 3.0 and same["controller"]["type"] == sc.controller
    # the controller type first, then the overrides: a gain of the new type is accepted
    se3 = with_overrides(sc, {"controller__k_x": 4.0}, "se3").to_dict()
    assert (se3["controller"]["type"], se3["controller"]["k_x"]) == ("se3", 4.0)


# --- Result -------------------------------------------------------------------------


@pytest.fixture(scope="module")
def run() -> uamkit.Result:
    return uamkit.simulate("paper-attitude-s1", "baseline", duration=0.2)


def test_result_len_repr_rmse_summary(run: uamkit.Result) -> None:
    assert len(run) == 21 and isinstance(len(run), int)
    assert repr(run) == "Result(scenario='paper-attitude-s1', controller='baseline', rows=21)"
    rmse = run.rmse()
    s = run.summary()
    assert list(rmse) == ["position", "attitude"]
    assert rmse["position"].dtype == np.float64 and rmse["attitude"].dtype == np.float64
    assert rmse["position"].tolist() == list(s["position_rmse"])
    assert rmse["attitude"].tolist() == list(s["attitude_rmse"])
    # the RMSE of the logged errors, over all rows
    want = np.sqrt(np.mean((run.euler - run.euler_ref) ** 2, axis=0))
    assert np.allclose(rmse["attitude"], want, rtol=1e-9)
    s["position_rmse"] = None
    assert run.summary()["position_rmse"] is not None  # a copy


def test_result_table_csv_and_units(run: uamkit.Result, tmp_path: Path) -> None:
    header, table = run._table()
    want = [n for c in uamkit.Result.COLUMNS for n in uamkit.component_names(c, run.joints)]
    assert run.joints == 0 and not any(n.startswith("theta") for n in want)  # prescribed
    assert header == want
    assert table.shape == (21, len(want)) and table.dtype == np.float64
    assert np.array_equal(table[:, header.index("t")], run.t)
    assert np.array_equal(table[:, header.index("q_y")], run.q[:, 2])
    assert np.array_equal(table[:, header.index("mass")], run.mass)
    out = run.to_csv(str(tmp_path / "log.csv"))
    assert out == tmp_path / "log.csv"
    lines = out.read_text().splitlines()
    assert lines[0] == ",".join(want)  # no comment marker before the header
    back = np.loadtxt(out, delimiter=",", skiprows=1)
    assert np.array_equal(back, table)  # 17 digits: exact
    units = run.units()
    assert list(units) == want
    assert units["omega_y"] == {
        "unit": "rad/s",
        "frame": "B",
        "doc": next(c["doc"] for c in uamkit.columns() if c["name"] == "omega"),
        "column": "omega",
    }
    assert units["t"]["unit"] == "s" and units["x_m_z"]["column"] == "x_m"


def test_result_to_pandas_and_parquet(run: uamkit.Result, tmp_path: Path) -> None:
    pd = pytest.importorskip("pandas")
    pq = pytest.importorskip("pyarrow.parquet")
    df = run.to_pandas()
    assert isinstance(df, pd.DataFrame)
    header, table = run._table()
    assert list(df.columns) == header and np.array_equal(df.to_numpy(), table)
    assert df.attrs["units"]["v_x"] == "m/s" and df.attrs["columns"] == run.units()
    assert df.attrs["scenario"] == run.scenario.to_toml()
    assert df.attrs["controller"] == "baseline"
    path = run.to_parquet(str(tmp_path / "log.parquet"))
    assert path == tmp_path / "log.parquet"
    t = pq.read_table(path)
    assert t.column_names == header
    assert np.array_equal(t.column("euler_psi").to_numpy(), run.euler[:, 2])
    meta = {k.decode(): v.decode() for k, v in t.schema.metadata.items()}
    assert meta["uamkit.scenario"] == run.scenario.to_toml()
    assert meta["uamkit.controller"] == "baseline"
    assert meta["uamkit.quaternion"] == "q_w, q_x, q_y, q_z: scalar first, body to world"
    field = {k.decode(): v.decode() for k, v in t.schema.field("tau_ext_z").metadata.items()}
    assert field == run.units()["tau_ext_z"]
    assert str(t.schema.field("t").type) == "double"


def test_result_animate_hands_its_options_to_the_renderer(
    run: uamkit.Result, monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    from uamkit import animate

    seen: list[Any] = []

    def fake_render(result: Any, out: Any, opts: Any, *, progress: bool) -> Path:
        seen.append((result, out, opts, progress))
        return Path(out)

    monkeypatch.setattr(animate, "render", fake_render)
    got = run.animate(tmp_path / "a.gif", fps=7, speed=2.0)
    assert got == tmp_path / "a.gif"
    ((result, out, opts, progress),) = seen
    assert result is run and out == tmp_path / "a.gif" and progress is False
    assert opts == animate.Options(fps=7, speed=2.0)
    run.animate(tmp_path / "b.gif", progress=True)
    assert seen[1][2] == animate.Options() and seen[1][3] is True


# --- simulate, run_batch ------------------------------------------------------------


class Hold:
    """A Python controller: hover thrust, level attitude."""

    def outer(self, t: float, state: Any, ref: Any, dt: float) -> Any:
        return 1.9 * 9.81, [0.0, 0.0, 0.0]

    def inner(self, t: float, state: Any, dt: float) -> Any:
        return [0.0, 0.0, 0.0]


def test_controller_names() -> None:
    assert api._controller_name(None) == ""
    assert api._controller_name("pid") == "pid"
    assert api._controller_name(uamkit.Baseline()) == "baseline"
    assert api._controller_name(Hold()) == "Hold"


def test_simulate_with_every_kind_of_controller() -> None:
    own = uamkit.simulate("hover", duration=0.5)
    assert own.controller == uamkit.load_scenario("hover").controller
    by_name = uamkit.simulate("hover", "pid", duration=0.5)
    assert by_name.controller == "pid" and by_name.scenario.controller == "pid"
    assert by_name.scenario.duration == 0.5 and len(by_name) == 51
    native = uamkit.simulate("hover", uamkit.Pid(), duration=0.5)
    assert np.array_equal(native.x, by_name.x)
    py = uamkit.simulate("hover", Hold(), duration=0.5, plant__body_mass=1.8)
    assert py.controller == "Hold"
    assert py.scenario.to_dict()["plant"]["body_mass"] == 1.8
    assert py.scenario.duration == 0.5
    # the inputs at the inner rate only when asked
    rec = uamkit.simulate("hover", "pid", duration=0.5, record_inputs=True)
    assert rec.inner_input.shape == (500, 4) and len(by_name.inner_input) == 0


def test_divergence_carries_the_partial_result() -> None:
    class Spin(Hold):
        def inner(self, t: float, state: Any, dt: float) -> Any:
            return [50.0, 0.0, 0.0]

    with pytest.raises(uamkit.DivergenceError) as e:
        uamkit.simulate("hover", Spin(), duration=10.0)
    r = e.value.result
    assert isinstance(r, uamkit.Result) and r.controller == "Spin"
    assert r.scenario.name == "hover" and 0 < len(r) < 1001
    with pytest.raises(uamkit.DivergenceError) as e:
        uamkit.simulate("paper-attitude-s1-gnss", "proposed", duration=5.0)
    r = e.value.result
    assert isinstance(r, uamkit.Result) and r.controller == "proposed"
    assert r.scenario.name == "paper-attitude-s1-gnss" and 0 < len(r) < 501
    assert e.value.time is not None and r.t[-1] <= e.value.time


def test_batch_item_errors_are_exact() -> None:
    with pytest.raises(TypeError) as e:
        api._batch_item(("hover",))
    assert str(e.value) == (
        "expected a scenario, (scenario, controller), (scenario, controller, overrides) "
        "or (scenario, controller, overrides, arm_controller), got a tuple of 1"
    )
    with pytest.raises(TypeError) as e:
        api._batch_item(("hover", None, {}, None, 4))
    assert str(e.value).endswith("got a tuple of 5")
    with pytest.raises(TypeError) as e:
        api._batch_item(("hover", None, {}, 4))
    assert str(e.value) == "arm controller 4 is not an object with an `update` method"
    with pytest.raises(TypeError) as e:
        api._batch_item(("hover", "pid", [("duration", 1.0)]))
    assert str(e.value) == "overrides must be a mapping, got list"

    class NoInner:
        def outer(self) -> None: ...

        def __repr__(self) -> str:
            return "<NoInner>"

    with pytest.raises(TypeError) as e:
        api._batch_item(("hover", NoInner()))
    assert str(e.value) == (
        "controller <NoInner> is neither a name, a NativeController nor an object with "
        "outer/inner methods (no `inner`)"
    )

    class NotCallable:
        outer = 3
        inner = 4

        def __repr__(self) -> str:
            return "<NC>"

    with pytest.raises(TypeError, match=r"\(no `outer`\)$"):
        api._batch_item(("hover", NotCallable()))


def test_batch_items_of_every_form() -> None:
    sc, obj, arm = api._batch_item("hover")
    assert (sc.name, obj, arm) == ("hover", None, None)
    sc, obj, arm = api._batch_item(("hover", None))
    assert sc.controller == uamkit.load_scenario("hover").controller and obj is None
    sc, obj, arm = api._batch_item(("hover", "se3", {"duration": 2.0}))
    assert (sc.controller, sc.duration, obj, arm) == ("se3", 2.0, None, None)
    sc, obj, arm = api._batch_item(("hover", uamkit.Pid()))
    assert sc.controller == "pid" and obj is None
    hold = Hold()
    p = api._batch_item(("hover", hold, {"duration": 1.5}))
    assert p.controller is hold and p.scenario.duration == 1.5 and not p.native

    class Servo:
        def update(self, *args: Any) -> list[float]:
            return [0.0, 0.0, 0.0]

    servo = Servo()
    p = api._batch_item(("hover", "pid", {}, servo))
    assert p.arm_controller is servo and p.controller is None and not p.native
    assert p.scenario.controller == "pid"
    assert api._batch_item(("hover", None, {}, None)).native


def test_run_batch_refuses_a_single_scenario() -> None:
    for single, kind in (
        ("hover", "str"),
        (b"hover", "bytes"),
        (Path("hover.toml"), "PosixPath"),
        ({"name": "x"}, "dict"),
        (uamkit.load_scenario("hover"), "Scenario"),
        ({"name": "x" * 100}, "dict"),
    ):
        with pytest.raises(TypeError) as e:
            uamkit.run_batch(single)  # type: ignore[arg-type]
        shown = f"{single!r:.60}"
        assert str(e.value) == (
            f"run_batch takes an iterable of scenarios (e.g. a list), got a single {kind} "
            f"{shown}; write run_batch([...])"
        ), kind
    assert len(f"{ {'name': 'x' * 100}!r:.60}") == 60  # a long one is cut


def test_run_batch_mixes_native_and_python_items_in_order() -> None:
    items: list[Any] = [
        ("hover", Hold(), {"duration": 0.3}),
        ("hover", "pid", {"duration": 0.2}),
        uamkit.load_scenario("hover").with_override("duration", "0.1"),
    ]
    out = uamkit.run_batch(items, workers=1)
    assert [(r.controller, len(r)) for r in out] == [
        ("Hold", 31),
        ("pid", 21),
        (uamkit.load_scenario("hover").controller, 11),
    ]
    assert np.array_equal(out[0].x, uamkit.simulate("hover", Hold(), duration=0.3).x)
    assert np.array_equal(out[1].x, uamkit.simulate("hover", "pid", duration=0.2).x)
    assert uamkit.run_batch([]) == []


def test_run_batch_errors_name_the_item() -> None:
    with pytest.raises(TypeError) as e:
        uamkit.run_batch(["hover", ("hover",)])
    assert str(e.value).startswith("scenario #1: expected a scenario,")
    with pytest.raises(uamkit.ScenarioError) as e:
        uamkit.run_batch(["hover", "hover", "nope"])
    assert str(e.value).startswith("scenario #2: unknown scenario `nope`")
    assert e.value.value == "nope"
    with pytest.raises(uamkit.ScenarioError) as e:
        uamkit.run_batch([("hover", "pid", {"plant.body_mass": -1.0})])
    assert str(e.value).startswith("scenario #0: invalid value for `plant.body_mass`")

    class Boom(Hold):
        def inner(self, t: float, state: Any, dt: float) -> Any:
            raise RuntimeError("boom")

    with pytest.raises(uamkit.ControllerError) as ce:
        uamkit.run_batch([("hover", "pid", {"duration": 0.1}), ("hover", Boom())])
    assert str(ce.value).startswith("scenario #1: ")
    assert isinstance(ce.value.__cause__, RuntimeError)


def _dead_pid() -> int:
    out = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"],
        capture_output=True,
        text=True,
        check=True,
    )
    return int(out.stdout)


def test_temporary_names(tmp_path: Path) -> None:
    a = output._tmp_sibling(tmp_path / "res", ".tag-")
    b = output._tmp_sibling(tmp_path / "res", ".tag-")
    assert a.parent == tmp_path and a != b
    prefix = f".res.tag-{os.getpid()}-"
    assert a.name.startswith(prefix) and len(a.name) == len(prefix) + 8
    int(a.name[len(prefix) :], 16)
    with output.atomic_path(tmp_path / "f.csv") as tmp:
        assert tmp.name.startswith(f".f.csv.part-{os.getpid()}-") and tmp.name.endswith(".csv")
        assert len(tmp.name) == len(f".f.csv.part-{os.getpid()}-") + 8 + 4
        tmp.write_text("x")


def test_write_atomic_text_bytes_and_the_writer_that_writes_nothing(tmp_path: Path) -> None:
    target = tmp_path / "t.txt"
    assert output.write_atomic(str(target), "é") == target
    assert target.read_bytes() == "é".encode()
    output.write_atomic(target, b"\x00\x01")
    assert target.read_bytes() == b"\x00\x01"
    with pytest.raises(OSError) as e, output.atomic_path(target):
        pass
    assert str(e.value) == f"the writer of '{target}' wrote no file"
    assert _names(tmp_path) == ["t.txt"]
    # a folder where the file should be: not a file, refused the same way
    with pytest.raises(OSError, match="wrote no file"), output.atomic_path(target) as tmp:
        tmp.mkdir()
    assert target.read_bytes() == b"\x00\x01"


def test_read_manifest_only_of_a_json_object(tmp_path: Path) -> None:
    assert output.read_manifest(tmp_path) is None
    (tmp_path / "manifest.json").write_text("[1, 2]")
    assert output.read_manifest(str(tmp_path)) is None
    (tmp_path / "manifest.json").write_text('{"kind": "run"}')
    assert output.read_manifest(tmp_path) == {"kind": "run"}
    (tmp_path / "manifest.json").write_bytes(b"\xff\xfe")
    assert output.read_manifest(tmp_path) is None


def test_pid_alive_and_writer_gone(monkeypatch: pytest.MonkeyPatch) -> None:
    dead = _dead_pid()
    assert output._pid_alive(os.getpid()) is True
    assert output._pid_alive(dead) is False
    assert output._writer_gone(f".res.uamkit-staging-{dead}-ab12", ".res", ".uamkit-staging-")
    assert not output._writer_gone(
        f".res.uamkit-staging-{os.getpid()}-ab12", ".res", ".uamkit-staging-"
    )
    assert not output._writer_gone(f".other.uamkit-staging-{dead}-a", ".res", ".uamkit-staging-")
    assert not output._writer_gone(".res.uamkit-staging-x12-ab", ".res", ".uamkit-staging-")
    assert output._writer_gone(f".res.uamkit-old-{dead}", ".res", ".uamkit-old-")

    def denied(pid: int, sig: int) -> None:
        raise PermissionError

    monkeypatch.setattr(output.os, "kill", denied)
    assert output._pid_alive(dead) is True  # someone else's process: alive


def test_stale_siblings_of_dead_writers_are_removed(tmp_path: Path) -> None:
    dead = _dead_pid()
    names = [
        f".res.uamkit-staging-{dead}-aa",
        f".res.uamkit-old-{dead}-bb",
        f".res.uamkit-staging-{os.getpid()}-cc",  # a live writer
        f".other.uamkit-staging-{dead}-dd",  # another folder's
        "res2",
    ]
    for n in names:
        (tmp_path / n).mkdir()
        (tmp_path / n / "f").write_text("x")
    output._remove_stale(tmp_path / "res")
    assert _names(tmp_path) == sorted(names[2:])
    output._remove_stale(tmp_path / "nowhere" / "res")  # a missing parent: nothing to do


def test_remove_stale_parts_of_files(tmp_path: Path) -> None:
    dead = _dead_pid()
    keep = [
        f".a.csv.part-{os.getpid()}-11.csv",  # live writer
        f"a.csv.part-{dead}-11.csv",  # not hidden: not ours
        f".b.csv.tmp-{dead}-11.csv",  # not a part
        "plain.txt",
    ]
    gone = [f".a.csv.part-{dead}-22.csv", f".chunk-1.parquet.part-{dead}-33.parquet"]
    for n in keep + gone:
        (tmp_path / n).write_text("x")
    (tmp_path / f".dir.part-{dead}-44").mkdir()  # a folder is never removed
    output.remove_stale_parts(tmp_path, "chunk-")
    assert f".chunk-1.parquet.part-{dead}-33.parquet" not in _names(tmp_path)
    assert f".a.csv.part-{dead}-22.csv" in _names(tmp_path)
    output.remove_stale_parts(str(tmp_path))
    assert _names(tmp_path) == sorted([*keep, f".dir.part-{dead}-44"])
    output.remove_stale_parts(tmp_path / "missing")


# --- output: result folders ---------------------------------------------------------


def test_check_replaceable_messages(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    assert output.check_replaceable(tmp_path / "new", "run") == tmp_path / "new"
    (tmp_path / "empty").mkdir()
    assert output.check_replaceable(tmp_path / "empty", "run") == tmp_path / "empty"
    (tmp_path / "file").write_text("")
    with pytest.raises(OutputFolderError) as e:
        output.check_replaceable(tmp_path / "file", "run")
    assert str(e.value) == f"output folder '{tmp_path / 'file'}' exists and is not a folder"
    assert e.value.path == str(tmp_path / "file")
    monkeypatch.chdir(tmp_path / "empty")
    for given_ in (".", str(tmp_path)):
        with pytest.raises(OutputFolderError) as e:
            output.check_replaceable(given_, "run")
        assert str(e.value) == (
            f"output folder '{given_}' is the current folder or holds it; name a subfolder"
        )
        assert e.value.path == given_
    monkeypatch.chdir(tmp_path)
    many = tmp_path / "many"
    many.mkdir()
    for i in range(7):
        (many / f"f{i}").write_text("")
    with pytest.raises(OutputFolderError) as e:
        output.check_replaceable("many", "run")
    assert str(e.value) == (
        f"output folder '{many}' holds files uamkit did not write (f0, f1, f2, f3, f4 and 2 "
        "more); choose a new or empty folder, or remove them"
    )
    assert e.value.path == str(many)
    for i in range(2, 7):
        (many / f"f{i}").unlink()
    with pytest.raises(OutputFolderError, match=r"did not write \(f0, f1\);"):
        output.check_replaceable(many, "run")


def test_check_replaceable_accepts_what_its_manifest_lists(tmp_path: Path) -> None:
    out = tmp_path / "res"
    (out / "sub" / "deep").mkdir(parents=True)
    (out / "sub" / "deep" / "a.txt").write_text("")
    (out / "log.csv").write_text("")
    manifest = {"kind": "run", "files": ["log.csv", "sub/deep/a.txt"]}
    (out / "manifest.json").write_text(json.dumps(manifest))
    assert output.check_replaceable(out, "run") == out
    (out / "sub" / "b.txt").write_text("")  # a file in the subfolder the manifest omits
    with pytest.raises(OutputFolderError, match=r"\(sub\)"):
        output.check_replaceable(out, "run")
    (out / "sub" / "b.txt").unlink()
    (out / "emptydir").mkdir()  # a folder with no files at all is not listed either
    with pytest.raises(OutputFolderError, match=r"\(emptydir\)"):
        output.check_replaceable(out, "run")
    (out / "emptydir").rmdir()
    (out / "manifest.json").write_text('{"kind": "run", "files": []}')  # lists nothing
    with pytest.raises(OutputFolderError, match=r"\(log.csv, sub\);"):
        output.check_replaceable(out, "run")
    (out / "manifest.json").write_text("{}")  # an empty object is no manifest
    with pytest.raises(OutputFolderError, match=r"\(log.csv, manifest.json, sub\);"):
        output.check_replaceable(out, "run")


def test_all_listed(tmp_path: Path) -> None:
    (tmp_path / "d").mkdir()
    (tmp_path / "d" / "x").write_text("")
    assert output._all_listed(tmp_path / "d", tmp_path, {"d/x"})
    assert not output._all_listed(tmp_path / "d", tmp_path, {"d/y"})
    assert not output._all_listed(tmp_path / "d" / "x", tmp_path, {"d/x"})  # not a folder
    (tmp_path / "link").symlink_to(tmp_path / "d")
    assert not output._all_listed(tmp_path / "link", tmp_path, {"link/x", "d/x"})


def test_staged_folder_manifest(tmp_path: Path) -> None:
    import datetime as dt

    out = tmp_path / "a" / "res"  # the parent is made
    before = dt.datetime.now(dt.timezone.utc).replace(microsecond=0)
    with output.staged_folder(str(out), kind="sweep", info={"status": "diverged", "n": 2}) as st:
        assert st.parent == out.parent and st.name.startswith(f".res.uamkit-staging-{os.getpid()}-")
        (st / "z.txt").write_text("")
        (st / "d").mkdir()
        (st / "d" / "a.txt").write_text("")
    text = (out / "manifest.json").read_text()
    assert text.endswith("}\n") and text.startswith('{\n  "uamkit_manifest": 1,')
    doc = json.loads(text)
    assert list(doc) == ["uamkit_manifest", "kind", "status", "written", "files", "n"]
    assert doc["uamkit_manifest"] == output.MANIFEST_VERSION == 1
    assert (doc["kind"], doc["status"], doc["n"]) == ("sweep", "diverged", 2)
    assert doc["files"] == ["d/a.txt", "z.txt"]  # files only, relative, sorted
    written = dt.datetime.fromisoformat(doc["written"])
    assert written.tzinfo is not None and written.microsecond == 0
    assert before <= written <= dt.datetime.now(dt.timezone.utc)
    assert _names(out.parent) == ["res"]
    with output.staged_folder(out, kind="sweep"):  # the same kind replaces it (issue 28)
        pass
    assert output.read_manifest(out)["status"] == "complete"  # type: ignore[index]
    assert output.read_manifest(out)["files"] == []  # type: ignore[index]


def test_swap_in_restores_the_old_folder_when_the_rename_fails(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "res"
    out.mkdir()
    (out / "old.txt").write_text("old")
    stage = tmp_path / "stage"
    stage.mkdir()
    real = os.replace
    calls: list[tuple[str, str]] = []

    def flaky(a: Any, b: Any) -> None:
        calls.append((Path(a).name, Path(b).name))
        if Path(a) == stage:
            raise OSError("rename failed")
        real(a, b)

    monkeypatch.setattr(output.os, "replace", flaky)
    with pytest.raises(OSError, match="rename failed"):
        output._swap_in(stage, out)
    assert (out / "old.txt").read_text() == "old"
    assert _names(tmp_path) == ["res", "stage"]
    assert calls[0][0] == "res" and calls[0][1].startswith(".res.uamkit-old-")
    monkeypatch.setattr(output.os, "replace", real)
    (stage / "new.txt").write_text("new")
    output._swap_in(stage, out)
    assert _names(tmp_path) == ["res"] and _names(out) == ["new.txt"]
    # no old folder: a plain rename
    stage.mkdir()
    output._swap_in(stage, tmp_path / "fresh")
    assert _names(tmp_path) == ["fresh", "res"]


def test_output_folder_error_pickles_with_its_path() -> None:
    e = OutputFolderError("msg", path="/x")
    back = pickle.loads(pickle.dumps(e))
    assert isinstance(back, OutputFolderError) and isinstance(back, uamkit.UamkitError)
    assert (str(back), back.path) == ("msg", "/x")
    assert OutputFolderError("m").path is None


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
    fixed = [c for c in _core.columns() if not c["per_joint"]]  # a prescribed arm's row
    assert ROW_BYTES == 8 * sum(len(c["components"]) or 1 for c in fixed)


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


def test_replay_of_a_runs_inner_inputs_is_the_run_and_dopri5_its_flow() -> None:
    r = uamkit.simulate("paper-attitude-s1", duration=1.5, record_inputs=True)
    rk4 = uamkit.replay(r.scenario, r.inner_t, r.inner_input)
    assert rk4.state.shape == (len(r.inner_t) + 1, 13) and rk4.evaluations == 0
    assert rk4.t[-1] == 1.5 and np.array_equal(rk4.t[:-1], r.inner_t)
    logged = np.hstack([r.x, r.v, r.q, r.omega])
    np.testing.assert_array_equal(rk4.state[::10], logged)  # 10 inner steps per row
    dp = uamkit.replay(r.scenario, r.inner_t, r.inner_input, method="dopri5", rtol=1e-12)
    assert dp.evaluations >= 6 * len(r.inner_t)
    gap = np.abs(dp.state[::10, :3] - r.x).max()
    assert 0.0 < gap < 1e-9  # RK4's own error at 1 ms, m
    # the inputs matter: another thrust history gives another flight
    other = uamkit.replay(r.scenario, r.inner_t, r.inner_input * [1.01, 1.0, 1.0, 1.0])
    assert other.state[-1, 2] > rk4.state[-1, 2] + 1e-3


def test_replay_refuses_bad_histories_by_name() -> None:
    t, u = [0.0, 0.5], np.zeros((2, 4))
    with pytest.raises(uamkit.ScenarioError) as e:
        uamkit.replay("hover", [0.0, 0.0], u, t_end=1.0)
    assert str(e.value) == ("invalid value for `t[1]`: 0 (expected a finite time after t[0] = 0)")
    with pytest.raises(uamkit.ScenarioError) as e:
        uamkit.replay("hover", t, u, t_end=0.25)
    assert str(e.value) == (
        "invalid value for `t_end`: 0.25 (expected a finite time after the last input time 0.5)"
    )
    with pytest.raises(uamkit.ScenarioError) as e:
        uamkit.replay("hover", t, u, method="dopri5", rtol=-1.0)
    assert str(e.value) == "invalid value for `rtol`: -1 (expected a finite tolerance > 0)"
    with pytest.raises(ValueError) as v:
        uamkit.replay("hover", t, u, method="euler")
    assert str(v.value) == 'method = \'euler\'; expected "rk4" or "dopri5"'
    with pytest.raises(ValueError) as v:
        uamkit.replay("hover", t, np.zeros((2, 3)))
    assert str(v.value) == "t and u have shapes (2,) and (2, 3); expected (n,) and (n, 4)"
    ideal = uamkit.load_scenario("paper-attitude-s1").to_dict()
    ideal["plant"]["ideal_attitude"] = True
    with pytest.raises(uamkit.ScenarioError, match=r"^invalid value for `plant.ideal_attitude`"):
        uamkit.replay(ideal, t, u)
