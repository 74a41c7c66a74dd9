"""FMI 2.0 and 3.0 Model Exchange of the plant FMU, run by fmpy's own integrators (CVode, Euler)
against the native uamkit run: recorded controller inputs replayed as piecewise-constant
input signals, a payload grasp and a disturbance step as time events."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

import uamkit
from uamkit.fmu import build_fmu
from uamkit.ssp import system_parameters

pytestmark = pytest.mark.fmu

STATE = [
    *(f"X[{i}]" for i in (1, 2, 3)),
    *(f"V[{i}]" for i in (1, 2, 3)),
    *(f"q[{i}]" for i in (1, 2, 3, 4)),
    *(f"omega[{i}]" for i in (1, 2, 3)),
]
#: The continuous states: the base's, then the joints of the torque-actuated arm (13 + 2n).
ME_STATE = [
    *STATE,
    *(f"theta[{j}]" for j in (1, 2, 3)),
    *(f"theta_dot[{j}]" for j in (1, 2, 3)),
]
INPUTS = ["f", "tau[1]", "tau[2]", "tau[3]"]
T_GRASP = 2.5
T_STEP = 1.2345
DURATION = 4.0


@pytest.fixture(scope="module", params=[2, 3], ids=["fmi2", "fmi3"])
def plant(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> str:
    return str(build_fmu(request.param, "plant", tmp_path_factory.mktemp("me")))


def _case(name: str) -> dict[str, Any]:
    """The scenario `name` over DURATION s with a payload grasped at T_GRASP and (on top
    of its own disturbance force) a torque step at T_STEP: two time events."""
    d = uamkit.load_scenario(name).to_dict()
    d["duration"] = DURATION
    d["payload"] = {"mass": 1.0, "t_grasp": T_GRASP}
    d["disturbance"]["torque"] = {"type": "step", "t0": T_STEP, "value": [0.05, -0.04, 0.02]}
    return d


def _start_values(path: str, d: dict[str, Any]) -> dict[str, float | int | bool]:
    """The plant FMU parameters of scenario `d`, choices as their integer values."""
    md = read_model_description(path)
    items = {
        v.name: {i.name: int(i.value) for i in v.declaredType.items}
        for v in md.modelVariables
        if v.type == "Enumeration"
    }
    out: dict[str, float | int | bool] = {}
    for k, v in system_parameters(uamkit.Scenario.from_dict(d))["plant"].items():
        out[k] = items[k][v] if isinstance(v, str) else v
    return out


def _inputs(res: uamkit.Result) -> np.ndarray:
    """The native run's inner inputs (held over each 1 ms step) as an fmpy input signal:
    two rows per change, so that fmpy applies them as piecewise-constant with input
    events instead of interpolating."""
    t = np.asarray(res.inner_t)
    u = np.asarray(res.inner_input)
    n = len(t)
    rows = np.zeros(2 * n, dtype=[("time", np.float64)] + [(k, np.float64) for k in INPUTS])
    rows["time"][0::2] = t
    rows["time"][1::2] = np.append(t[1:], DURATION)
    for i, k in enumerate(INPUTS):
        rows[k][0::2] = u[:, i]
        rows[k][1::2] = u[:, i]
    # the value at a time repeated is the one after it (fmpy's input events)
    return rows


def _at(r: np.ndarray, times: np.ndarray) -> np.ndarray:
    """The rows of `r` at `times` (after the event where a time is recorded twice)."""
    idx = [int(np.nonzero(np.abs(r["time"] - t) <= 1e-9)[0][-1]) for t in times]
    return r[idx]


def _native_state(res: uamkit.Result) -> np.ndarray:
    return np.hstack([res.x, res.v, res.q, res.omega])


def _me(path: str, d: dict[str, Any], solver: str, **kw: Any) -> tuple[np.ndarray, np.ndarray]:
    res = uamkit.simulate(d, record_inputs=True)
    out = simulate_fmu(
        path,
        fmi_type="ModelExchange",
        solver=solver,
        stop_time=DURATION,
        start_values=_start_values(path, d),
        input=_inputs(res),
        output=STATE,
        **kw,
    )
    rows = _at(out, np.asarray(res.t))
    y = np.column_stack([rows[k] for k in STATE])
    return y, _native_state(res)


def test_the_model_description_declares_both_interfaces(plant: str) -> None:
    assert validate_fmu(plant) == []
    md = read_model_description(plant, validate=True)
    assert md.modelExchange.modelIdentifier == md.coSimulation.modelIdentifier == "uamkit_plant"
    # the rotor saturation switches: per rotor rotor[i] - min and max - rotor[i]; the
    # joint-limit contact switches: per joint theta[j] - lower and upper - theta[j]
    assert md.numberOfEventIndicators == 14
    names = [f"rotor_margin_{b}[{i}]" for i in (1, 2, 3, 4) for b in ("min", "max")]
    names += [f"joint_margin_{b}[{j}]" for j in (1, 2, 3) for b in ("lower", "upper")]
    if md.fmiVersion.startswith("3"):
        assert [u.variable.name for u in md.eventIndicators] == names
    else:
        assert {*names} <= {v.name for v in md.modelVariables}
    assert [d.variable.name for d in md.derivatives] == [f"der({s})" for s in ME_STATE]
    assert [d.variable.derivative.name for d in md.derivatives] == ME_STATE
    # der(X) depends on V alone, der(q) on q and omega; der(V) on the inputs too
    deps = {d.variable.name: {v.name for v in d.dependencies} for d in md.derivatives}
    assert deps["der(X[2])"] == {"V[2]"}
    assert deps["der(q[1])"] == {*STATE[6:]}
    assert {*INPUTS, "F_ext[1]", "tau_joint[2]", *ME_STATE} <= deps["der(V[3])"]
    assert deps["der(theta[2])"] == {"theta_dot[2]"}
    assert {"tau_joint[3]", *ME_STATE} <= deps["der(theta_dot[1])"]
    # the other models stay Co-Simulation only
    fmi = 3 if md.fmiVersion.startswith("3") else 2
    ctrl = build_fmu(fmi, "controller", Path(plant).parent)
    assert read_model_description(str(ctrl)).modelExchange is None


@pytest.mark.parametrize("name", ["hover", "paper-attitude-s1"])
def test_cvode_agrees_with_the_native_run_across_the_events(plant: str, name: str) -> None:
    """CVode against the native RK4 at 1 ms. The difference is CVode's own error: it
    scales with the tolerance (hover, max |X|: 1.1e-4 m at rtol 1e-8, 2.2e-6 m at 1e-10,
    2.7e-8 m at 1e-12), so at 1e-12 both runs are the same flow to about 1e-7 m."""
    d = _case(name)
    y, native = _me(plant, d, "CVode", relative_tolerance=1e-12, output_interval=0.01)
    e_x = np.max(np.abs(y[:, :3] - native[:, :3]))
    e_q = np.max(np.abs(y[:, 6:10] - native[:, 6:10]))
    print(f"{name}: CVode vs native: |X| {e_x:.2e} m, |q| {e_q:.2e}")
    assert e_x <= 1e-6
    assert e_q <= 1e-7
    # the grasp is in the run: the mass jumps there (the native log)
    res = uamkit.simulate(d)
    k = int(round(T_GRASP / 0.01))
    assert res.mass[k + 1] - res.mass[k - 1] == pytest.approx(1.0)


def test_euler_converges_at_first_order(plant: str) -> None:
    d = _case("paper-attitude-s1")
    errors = []
    # (steps that divide the 1 ms grid of the recorded inputs)
    for h in (1e-3, 5e-4):
        y, native = _me(plant, d, "Euler", step_size=h, output_interval=h)
        errors.append(np.max(np.abs(y[:, :3] - native[:, :3])))
    ratio = errors[0] / errors[1]
    e1, e2 = errors
    print(f"Euler: max |X - native| {e1:.3e} (1 ms), {e2:.3e} (0.5 ms), ratio {ratio:.3f}")
    assert 1.8 < ratio < 2.2


def test_rotor_saturation_applies_at_the_events(plant: str) -> None:
    """Rotor mode, level and at rest with the arm fixed: 5 N per rotor, then from 0.5 s
    12 N per rotor, clamped to rotor_thrust_max = 10 N at the event. The vertical flight
    is the analytic one of the clamped thrust (a = T/M - g, piecewise constant), the
    accelerometer reads the clamped thrust, the indicator max - rotor is negative."""
    rotors = [f"rotor[{i}]" for i in (1, 2, 3, 4)]
    rows = np.zeros(4, dtype=[("time", np.float64)] + [(k, np.float64) for k in rotors])
    rows["time"] = [0.0, 0.5, 0.5, 1.0]
    for k in rotors:
        rows[k] = [5.0, 5.0, 12.0, 12.0]
    out = simulate_fmu(
        plant,
        fmi_type="ModelExchange",
        solver="CVode",
        relative_tolerance=1e-10,
        stop_time=1.0,
        start_values={"actuators": 2, "joint_trajectory": 2, "rotor_thrust_max": 10.0},
        input=rows,
        output=["X[3]", "acc_m[3]", "mass", "rotor_margin_max[1]"],
        output_interval=0.01,
    )
    m, g = out["mass"][0], 9.81
    a1, a2 = 4 * 5.0 / m - g, 4 * 10.0 / m - g
    z = 0.5 * a1 * 0.5**2 + a1 * 0.5 * 0.5 + 0.5 * a2 * 0.5**2
    assert out["X[3]"][-1] == pytest.approx(z, abs=1e-7)
    assert out["acc_m[3]"][-1] == pytest.approx(40.0 / m, rel=1e-12)
    assert out["rotor_margin_max[1]"][-1] == -2.0
