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


@pytest.mark.parametrize("name", ["hover", "paper-attitude-s1"])
def test_cvode_agrees_with_the_native_adaptive_dormand_prince_flow(plant: str, name: str) -> None:
    """CVode against the native adaptive Dormand–Prince 5(4) replay of the same inputs
    (`uamkit.replay`, rtol 1e-12): both integrate the same flow through the grasp and
    the torque step, so they agree to the integrators' own errors (SPEC §7: 1e-6)."""
    d = _case(name)
    res = uamkit.simulate(d, record_inputs=True)
    y, _ = _me(plant, d, "CVode", relative_tolerance=1e-12, output_interval=0.01)
    flow = uamkit.replay(d, res.inner_t, res.inner_input, method="dopri5", rtol=1e-12)
    ref = flow.state[::10]  # at the log's 10 ms rows
    e_x = np.max(np.abs(y[:, :3] - ref[:, :3]))
    e_q = np.max(np.abs(y[:, 6:10] - ref[:, 6:10]))
    print(f"{name}: CVode vs native Dormand–Prince: |X| {e_x:.2e} m, |q| {e_q:.2e}")
    assert e_x <= 1e-6
    assert e_q <= 1e-7


# ------------------------------------------------ the torque-actuated arm (SPEC §11)

JOINT_INPUTS = ["tau_joint[1]", "tau_joint[2]", "tau_joint[3]"]


class _RecordingJointPd:
    """The default joint-PD law (gains of the arm catalogue) in Python, recording every
    command it returns: the joint torques of the native run, one per inner step."""

    model_terms = "gravity"

    def __init__(self) -> None:
        self.commands: list[np.ndarray] = []

    def update(
        self,
        measured: dict[str, np.ndarray],
        reference: dict[str, np.ndarray],
        model: dict[str, np.ndarray],
        dt: float,
    ) -> np.ndarray:
        e = reference["theta"] - measured["theta"]
        e_dot = reference["theta_dot"] - measured["theta_dot"]
        tau = 12.8 * e + 1.28 * e_dot + model["gravity"]
        self.commands.append(np.array(tau, dtype=np.float64))
        return tau


def _actuated_run(d: dict[str, Any]) -> tuple[uamkit.Result, np.ndarray]:
    """The native closed loop of the actuated scenario `d` with its inner inputs and
    joint torques recorded, and those as an fmpy input signal (piecewise constant)."""
    arm = _RecordingJointPd()
    res = uamkit.simulate(uamkit.Scenario.from_dict(d), record_inputs=True, arm_controller=arm)
    t = np.asarray(res.inner_t)
    u = np.hstack([np.asarray(res.inner_input), np.array(arm.commands)])
    assert u.shape == (len(t), 7)
    names = INPUTS + JOINT_INPUTS
    rows = np.zeros(2 * len(t), dtype=[("time", np.float64)] + [(k, np.float64) for k in names])
    rows["time"][0::2] = t
    rows["time"][1::2] = np.append(t[1:], d["duration"])
    for i, k in enumerate(names):
        rows[k][0::2] = u[:, i]
        rows[k][1::2] = u[:, i]
    return res, rows


def _replay(
    path: str, d: dict[str, Any], rows: np.ndarray, times: np.ndarray, **kw: Any
) -> np.ndarray:
    """The plant FMU driven by the recorded inputs `rows` (``ModelExchange`` with
    ``solver``, or ``CoSimulation``), its 19 states at `times`."""
    out = simulate_fmu(
        path,
        stop_time=d["duration"],
        start_values={**_start_values(path, d), **kw.pop("start_values", {})},
        input=rows,
        output=ME_STATE,
        **kw,
    )
    r = _at(out, times)
    return np.column_stack([r[k] for k in ME_STATE])


def _native_full(res: uamkit.Result) -> np.ndarray:
    return np.hstack([res.x, res.v, res.q, res.omega, res.theta, res.theta_dot])


def test_cvode_of_the_actuated_plant_is_the_limit_of_the_native_rk4(plant: str) -> None:
    """CVode on the 13 + 2n states of paper-attitude-s1-actuated (1 s, the recorded
    thrust, torques and joint torques replayed open loop) against the native run (RK4 at
    1 ms). Open loop the joints integrate the recorded torques freely, and the native
    RK4's own error shows (measured: |X| 1.5e-4 m, |theta| 2.5e-4 rad over 1 s); that it
    is the RK4's error, not a different model, shows the Co-Simulation plant (the native
    stepper, bit for bit) with ever finer internal steps converging onto CVode at third
    to fourth order (|theta| 2.5e-4, 3.8e-5, 4.4e-6, 3.3e-7 rad at 1, 1/2, 1/4, 1/8 ms)."""
    d = uamkit.load_scenario("paper-attitude-s1-actuated").to_dict()
    d["duration"] = 1.0
    res, rows = _actuated_run(d)
    times = np.asarray(res.t)
    native = _native_full(res)
    me = _replay(
        plant,
        d,
        rows,
        times,
        fmi_type="ModelExchange",
        solver="CVode",
        relative_tolerance=1e-12,
        output_interval=0.01,
    )
    e_x = np.max(np.abs(me[:, :3] - native[:, :3]))
    e_theta = np.max(np.abs(me[:, 13:16] - native[:, 13:16]))
    print(f"CVode vs native: |X| {e_x:.2e} m, |theta| {e_theta:.2e} rad")
    assert e_x <= 2e-3 and e_theta <= 2e-3
    errors = []
    for h in (1e-3, 5e-4, 2.5e-4, 1.25e-4):
        cs = _replay(
            plant,
            d,
            rows,
            times,
            fmi_type="CoSimulation",
            step_size=1e-3,
            output_interval=1e-3,
            start_values={"internal_step": h},
        )
        if h == 1e-3:  # the Co-Simulation plant is the native run
            np.testing.assert_allclose(cs, native, rtol=0, atol=1e-13)
        errors.append(np.max(np.abs(cs[:, 13:16] - me[:, 13:16])))
    print("RK4 vs CVode, |theta|:", " ".join(f"{e:.2e}" for e in errors))
    assert all(a > 5 * b for a, b in zip(errors, errors[1:], strict=False))
    assert errors[-1] <= 2e-6


def test_joint_limit_contact_is_a_state_event(plant: str) -> None:
    """hover-reach with soft limits on joint 2, [-1.5, -0.5] rad: the reach drives the
    joint into its upper limit (the indicator limit_upper - theta changes sign) while
    the servos saturate; CVode, stopping at the contact, agrees with the finest RK4 of
    the Co-Simulation plant (measured: |theta| 8.6e-5 rad over 1.3 s: the limit's
    spring-damper is not smooth where it stops pulling, which RK4 steps over)."""
    d = uamkit.load_scenario("hover-reach").to_dict()
    d["duration"] = 1.3
    d["arm"]["drive"] = {"limits": [[-3.0, 3.0], [-1.5, -0.5], [-3.0, 3.0]]}
    res, rows = _actuated_run(d)
    assert res.joint_limit.max() == 1.0 and res.joint_saturated.max() == 1.0
    times = np.asarray(res.t)
    out = simulate_fmu(
        plant,
        fmi_type="ModelExchange",
        solver="CVode",
        relative_tolerance=1e-12,
        stop_time=d["duration"],
        start_values=_start_values(plant, d),
        input=rows,
        output=[*ME_STATE, "joint_margin_upper[2]", "joint_margin_lower[2]"],
        output_interval=0.01,
    )
    margin = out["joint_margin_upper[2]"]
    assert margin[0] > 0 and margin.min() < -0.1
    r = _at(out, times)
    me = np.column_stack([r[k] for k in ME_STATE])
    fine = _replay(
        plant,
        d,
        rows,
        times,
        fmi_type="CoSimulation",
        step_size=1e-3,
        output_interval=1e-3,
        start_values={"internal_step": 1.25e-4},
    )
    e_theta = np.max(np.abs(fine[:, 13:16] - me[:, 13:16]))
    print(f"CVode vs RK4 at 1/8 ms: |theta| {e_theta:.2e} rad")
    assert e_theta <= 2e-4
