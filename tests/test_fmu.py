"""The FMUs (SPEC §7): validation, co-simulation against the native Rust loop, FMU
state, two instances, robustness, and the trivial first-order FMU (the benchmark's
per-step reference) against its analytic response. Needs the FMU library installed in the package
(``scripts/install.sh``) or a source checkout with cargo; a missing library fails
these tests with a clear message instead of skipping them."""

from __future__ import annotations

import ctypes
import math
import re
import subprocess
import sys
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu

import uamkit
from uamkit.fmu import build_fmu, fmu_library

ROOT = Path(__file__).resolve().parents[1]
STATE = [
    "X[1]",
    "X[2]",
    "X[3]",
    "V[1]",
    "V[2]",
    "V[3]",
    "q[1]",
    "q[2]",
    "q[3]",
    "q[4]",
    "omega[1]",
    "omega[2]",
    "omega[3]",
]
DIST = {
    "F_ext[1]": 0.5,
    "F_ext[2]": 0.3,
    "F_ext[3]": -0.2,
    "tau_ext[1]": 0.25,
    "tau_ext[2]": 0.25,
    "tau_ext[3]": 0.10,
}
CTRL_IN = [
    *STATE,
    "X_d[1]",
    "X_d[2]",
    "X_d[3]",
    "V_d[1]",
    "V_d[2]",
    "V_d[3]",
    "A_d[1]",
    "A_d[2]",
    "A_d[3]",
    "yaw_d",
]
MODELS = ("plant", "controller", "trivial", "reference")
TRIVIAL_U = [f"u[{i}]" for i in range(1, 5)]
TRIVIAL_Y = [f"y[{i}]" for i in range(1, 13)]


@pytest.fixture(scope="session")
def library() -> Path:
    try:
        return fmu_library(build=True)
    except (FileNotFoundError, RuntimeError) as e:
        pytest.fail(f"the FMU library is missing and could not be built: {e}")


@pytest.fixture(scope="session")
def fmus(library: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[tuple[int, str], Path]:
    out = tmp_path_factory.mktemp("fmus")
    return {(v, m): build_fmu(v, m, out, library=library) for v in (2, 3) for m in MODELS}


@pytest.fixture(scope="session")
def unzipped(fmus: dict[tuple[int, str], Path]) -> dict[tuple[int, str], str]:
    return {k: extract(str(p)) for k, p in fmus.items()}


class Slave:
    """A thin wrapper over fmpy's low-level FMU2Slave/FMU3Slave with names."""

    def __init__(self, unzipdir: str, name: str = "inst") -> None:
        md = read_model_description(unzipdir)
        self.md = md
        self.fmi3 = md.fmiVersion.startswith("3")
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        cls: Any = FMU3Slave if self.fmi3 else FMU2Slave
        ident = md.coSimulation.modelIdentifier
        self.fmu = cls(
            guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=ident, instanceName=name
        )
        self.fmu.instantiate()

    def init(
        self, ints: dict[str, int] | None = None, reals: dict[str, float] | None = None
    ) -> None:
        f = self.fmu
        if self.fmi3:
            if ints:
                f.setInt64([self.vr[k] for k in ints], list(ints.values()))
            f.enterInitializationMode(startTime=0.0)
        else:
            if ints:
                f.setInteger([self.vr[k] for k in ints], list(ints.values()))
            f.setupExperiment(startTime=0.0)
            f.enterInitializationMode()
        if reals:
            self.set(reals)
        f.exitInitializationMode()

    def set(self, values: dict[str, float]) -> None:
        refs = [self.vr[k] for k in values]
        if self.fmi3:
            self.fmu.setFloat64(refs, list(values.values()))
        else:
            self.fmu.setReal(refs, list(values.values()))

    def get(self, names: list[str]) -> list[float]:
        refs = [self.vr[k] for k in names]
        return list(self.fmu.getFloat64(refs) if self.fmi3 else self.fmu.getReal(refs))

    def step(self, t: float, h: float) -> None:
        self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)

    def free(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()


def test_every_fmu_validates(fmus: dict[tuple[int, str], Path]) -> None:
    for key, path in fmus.items():
        problems = validate_fmu(str(path))
        assert problems == [], f"{key}: {problems}"
        md = read_model_description(str(path))
        ident = f"uamkit_{key[1]}"
        assert md.coSimulation.modelIdentifier == ident
        names = zipfile.ZipFile(path).namelist()
        plat = "linux64" if key[0] == 2 else "x86_64-linux"
        assert f"binaries/{plat}/{ident}.so" in names
        assert "documentation/index.html" in names
        assert md.guid in zipfile.ZipFile(path).read("documentation/index.html").decode()
        units = {v.unit for v in md.modelVariables if v.unit}
        want = {
            "trivial": {"s"},
            "reference": {"m", "m/s", "m/s2", "rad", "rad/s"},
        }.get(key[1], {"N", "m", "rad/s", "kg"})
        assert want <= units, f"{key}: {units}"
    guids = {read_model_description(str(p)).guid for p in fmus.values()}
    assert len(guids) == len(MODELS), "one GUID/token per model, shared by FMI 2 and 3"


def test_every_declared_function_is_exported(library: Path) -> None:
    import fmpy

    lib = ctypes.CDLL(str(library))
    headers = Path(fmpy.__file__).parent / "c-code"
    for header, pattern in [
        ("fmi2Functions.h", r"#define (fmi2\w+)\s+fmi2FullName"),
        ("fmi3Functions.h", r"#define (fmi3\w+)\s+fmi3FullName"),
    ]:
        names = re.findall(pattern, (headers / header).read_text())
        assert len(names) > 30, header
        missing = [n for n in names if not hasattr(lib, n)]
        assert missing == [], f"{header}: not exported: {missing}"


def test_build_fmu_rejects_bad_arguments(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="fmi_version must be one of 2, 3"):
        build_fmu(1, "plant", tmp_path)
    with pytest.raises(
        ValueError, match="model must be one of plant, controller, trivial, reference"
    ):
        build_fmu(2, "arm", tmp_path)


def _native(controller: str, duration: float) -> Any:
    return uamkit.simulate("paper-attitude-s1", controller, duration=duration)


def _max_err(res: Any, k: int, y: list[float]) -> float:
    want = np.concatenate([res.x[k], res.v[k], res.q[k], res.omega[k]])
    return float(np.max(np.abs(want - np.asarray(y))))


@pytest.mark.parametrize("fmi", [2, 3])
def test_python_controller_cosimulation_matches_native(
    unzipped: dict[tuple[int, str], str], fmi: int
) -> None:
    """Plant FMU + the package's Proposed controller in Python vs native simulate."""
    duration = 50.0 if fmi == 2 else 10.0
    res = _native("proposed", duration)
    sc = uamkit.load_scenario("paper-attitude-s1")
    ctrl = uamkit.Proposed(sc)
    plant = Slave(unzipped[(fmi, "plant")])
    plant.init(reals=DIST)
    worst = 0.0
    thrust = 0.0
    n_steps = round(duration / 0.001)
    for n in range(n_steps + 1):
        t = (n // 10) * 0.01 if n % 10 == 0 else n * 0.001
        y = plant.get(STATE)
        state = np.asarray(y)
        if n % 10 == 0:
            worst = max(worst, _max_err(res, n // 10, y))
            if n == n_steps:
                break
            thrust = ctrl.outer(t, state, uamkit.reference(sc, t), 0.01)[0]
        tau = ctrl.inner(t, state, 0.001)
        plant.set({"f": thrust, "tau[1]": tau[0], "tau[2]": tau[1], "tau[3]": tau[2]})
        plant.step(t, (n + 1) * 0.001 - t)
    plant.free()
    print(f"FMI {fmi}: max |FMU - native| over {duration} s = {worst:.3e}")
    assert worst < 1e-9


@pytest.mark.parametrize(("fmi", "controller"), [(2, "proposed"), (2, "baseline"), (3, "proposed")])
def test_plant_and_controller_fmus_match_native(
    unzipped: dict[tuple[int, str], str], fmi: int, controller: str
) -> None:
    duration = 50.0 if (fmi, controller) == (2, "proposed") else 5.0
    res = _native(controller, duration)
    sc = uamkit.load_scenario("paper-attitude-s1")
    plant = Slave(unzipped[(fmi, "plant")], "plant")
    ctrl = Slave(unzipped[(fmi, "controller")], "ctrl")
    plant.init(reals=DIST)
    ctrl.init(ints={"controller": 1 if controller == "proposed" else 2})
    worst = 0.0
    n_steps = round(duration / 0.001)
    for n in range(n_steps + 1):
        t = (n // 10) * 0.01 if n % 10 == 0 else n * 0.001
        y = plant.get(STATE)
        if n % 10 == 0:
            worst = max(worst, _max_err(res, n // 10, y))
            if n == n_steps:
                break
        r = uamkit.reference(sc, t)
        ctrl.set(dict(zip(CTRL_IN, [*y, *r.pos, *r.vel, *r.acc, r.yaw], strict=True)))
        u = ctrl.get(["f", "tau[1]", "tau[2]", "tau[3]"])
        plant.set(dict(zip(["f", "tau[1]", "tau[2]", "tau[3]"], u, strict=True)))
        h = (n + 1) * 0.001 - t
        plant.step(t, h)
        ctrl.step(t, h)
    print(f"FMI {fmi} {controller}: max |FMU - native| over {duration} s = {worst:.3e}")
    assert worst < 1e-9
    plant.free()
    ctrl.free()


def test_replaying_recorded_inputs_reproduces_native(unzipped: dict[tuple[int, str], str]) -> None:
    res = uamkit.simulate("paper-attitude-s1", duration=20.0, record_inputs=True)
    plant = Slave(unzipped[(2, "plant")])
    plant.init(reals=DIST)
    ts, us = res.inner_t, res.inner_input
    worst = 0.0
    for j in range(len(ts)):
        t_b = ts[j + 1] if j + 1 < len(ts) else (j + 1) * 0.001
        plant.set({"f": us[j, 0], "tau[1]": us[j, 1], "tau[2]": us[j, 2], "tau[3]": us[j, 3]})
        plant.step(ts[j], t_b - ts[j])
        if (j + 1) % 10 == 0:
            worst = max(worst, _max_err(res, (j + 1) // 10, plant.get(STATE)))
    print(f"replay: max |FMU - native| over 20 s = {worst:.3e}")
    assert worst < 1e-9


def _hover_run(s: Slave, t0: float, t1: float) -> list[list[float]]:
    rows = []
    n0, n1 = round(t0 / 0.01), round(t1 / 0.01)
    for n in range(n0, n1):
        t = n * 0.01
        y = s.get(STATE)
        # a simple PD attitude hold so the state stays bounded and keeps changing
        s.set(
            {
                "f": 29.0 + 0.5 * math.sin(t),
                "tau[1]": -0.2 * y[10],
                "tau[2]": -0.2 * y[11],
                "tau[3]": 0.01 * math.cos(t),
            }
        )
        s.step(t, 0.01)
        rows.append(s.get(STATE))
    return rows


@pytest.mark.parametrize("fmi", [2, 3])
def test_fmu_state_restore_and_serialization(
    unzipped: dict[tuple[int, str], str], fmi: int
) -> None:
    s = Slave(unzipped[(fmi, "plant")])
    s.init(reals=DIST)
    _hover_run(s, 0.0, 20.0)
    f = s.fmu
    st = f.getFMUState() if fmi == 3 else f.getFMUstate()
    first = _hover_run(s, 20.0, 50.0)
    if fmi == 3:
        f.setFMUState(st)
    else:
        f.setFMUstate(st)
    again = _hover_run(s, 20.0, 50.0)
    assert first == again
    data = f.serializeFMUState(st) if fmi == 3 else f.serializeFMUstate(st)
    # FMU states belong to the instance that made them: deserialize into the other one.
    other = Slave(unzipped[(fmi, "plant")], "other")
    g = other.fmu
    if fmi == 3:
        g.setFMUState(g.deserializeFMUState(data))
    else:
        g.setFMUstate(g.deSerializeFMUstate(data))
    assert _hover_run(other, 20.0, 50.0) == first
    bad = bytearray(data)
    bad[:8] = b"XXXXXXXX"
    with pytest.raises(Exception, match="3|Error"):
        f.deserializeFMUState(bytes(bad)) if fmi == 3 else f.deSerializeFMUstate(bytes(bad))
    s.free()
    other.free()


MEASURED = [
    *(f"X_m[{i}]" for i in (1, 2, 3)),
    *(f"V_m[{i}]" for i in (1, 2, 3)),
    *(f"q_m[{i}]" for i in (1, 2, 3, 4)),
    *(f"omega_m[{i}]" for i in (1, 2, 3)),
]


@pytest.mark.parametrize("fmi", [2, 3])
def test_plant_measured_outputs_through_fmpy(
    unzipped: dict[tuple[int, str], str], fmi: int
) -> None:
    """Sensing off: the measured outputs are the true state exactly; mocap_lab: close to
    it (1 mm, 0.01 m/s noise, Mahony attitude) but not equal; FMU states refused."""
    off = Slave(unzipped[(fmi, "plant")], "off")
    off.init(reals=DIST)
    mocap = Slave(unzipped[(fmi, "plant")], "mocap")
    mocap.init(ints={"sensor_profile": 3}, reals=DIST)
    _hover_run(off, 0.0, 2.0)
    _hover_run(mocap, 0.0, 2.0)
    assert off.get(MEASURED) == off.get(STATE)
    truth, meas = np.array(mocap.get(STATE)), np.array(mocap.get(MEASURED))
    # The position sample is up to 5 ms latency + 10 ms (100 Hz) old, with 1 mm noise.
    speed = float(np.linalg.norm(truth[3:6]))
    assert np.all(np.abs(meas[:3] - truth[:3]) < 0.02 * speed + 0.01), (meas, truth)
    assert np.any(meas[:3] != truth[:3])
    assert abs(np.linalg.norm(meas[6:10]) - 1.0) < 1e-12
    acc = np.array(mocap.get(["acc_m[1]", "acc_m[2]", "acc_m[3]"]))
    assert 5.0 < acc[2] < 15.0, acc
    f = mocap.fmu
    with pytest.raises(Exception, match="3|Error"):
        f.getFMUState() if fmi == 3 else f.getFMUstate()
    off.free()
    mocap.free()


def test_two_instances_do_not_interfere(unzipped: dict[tuple[int, str], str]) -> None:
    def run(with_other: bool) -> list[float]:
        a = Slave(unzipped[(2, "plant")], "a")
        a.init()
        b = Slave(unzipped[(2, "plant")], "b") if with_other else None
        if b is not None:
            b.init(reals={"tau_ext[1]": 0.3})
        for n in range(1000):
            a.set({"f": 30.0, "tau[3]": 0.002})
            if b is not None:
                b.set({"f": 10.0})
                b.step(n * 0.005, 0.005)
            a.step(n * 0.005, 0.005)
        y = a.get(STATE)
        a.free()
        if b is not None:
            assert b.get(STATE) != y
            b.free()
        return y

    assert run(False) == run(True)


def test_divergence_terminates_early(fmus: dict[tuple[int, str], Path]) -> None:
    from fmpy import simulate_fmu

    res = simulate_fmu(
        str(fmus[(2, "plant")]),
        stop_time=20.0,
        output_interval=0.5,
        start_values={"tau[1]": 200.0},
        output=["omega[1]"],
    )
    assert res["time"][-1] < 20.0
    assert abs(res["omega[1]"][-1]) <= 1e3


def test_random_call_sequences_never_crash(library: Path) -> None:
    """Thousands of random FMI call sequences in a subprocess (a crash fails the test)."""
    cmd = [
        sys.executable,
        str(ROOT / "tests" / "fuzz_fmu.py"),
        "--library",
        str(library),
        "--iterations",
        "20000",
        "--seed",
        "11",
        "--time-limit",
        "45",
    ]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, f"fuzzer exit {p.returncode}\n{p.stdout}\n{p.stderr}"
    m = re.search(r"fuzz: (\d+) sequences", p.stdout)
    assert m and int(m.group(1)) >= 2000, p.stdout


def test_examples_run(
    unzipped: dict[tuple[int, str], str], fmus: dict[tuple[int, str], Path]
) -> None:
    sys.path.insert(0, str(ROOT / "examples" / "fmu"))
    try:
        import python_controller
        import two_fmus
    finally:
        sys.path.pop(0)
    err = python_controller.run(fmus[(2, "plant")], duration=2.0)
    assert err < 1e-9
    err = two_fmus.run(fmus[(2, "plant")], fmus[(2, "controller")], duration=2.0)
    assert err < 1e-9


# --- the trivial FMU ----------------------------------------------------------------


def _lag_step(u: float, tau: float, t: float) -> float:
    """Step response of dy/dt = (u - y)/tau from y(0) = 0."""
    return -u * math.expm1(-t / tau)


@pytest.mark.parametrize("fmi", [2, 3])
def test_trivial_fmu_validates_and_declares_its_table(
    fmus: dict[tuple[int, str], Path], fmi: int
) -> None:
    path = fmus[(fmi, "trivial")]
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path))
    assert md.coSimulation.modelIdentifier == "uamkit_trivial"
    assert md.coSimulation.canHandleVariableCommunicationStepSize
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    by_name = {v.name: v for v in md.modelVariables}
    inputs = [v.name for v in md.modelVariables if v.causality == "input"]
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    assert inputs == TRIVIAL_U and outputs == TRIVIAL_Y
    assert all(float(by_name[n].start) == 0.0 for n in TRIVIAL_U)
    tau = by_name["tau"]
    assert (tau.causality, tau.variability, tau.unit, float(tau.start)) == (
        "parameter",
        "fixed",
        "s",
        0.1,
    )
    assert [v.valueReference for v in md.modelVariables] == list(range(18))
    # No direct feedthrough; the initial outputs depend on nothing.
    assert [u.variable.name for u in md.outputs] == TRIVIAL_Y
    assert all(u.dependencies == [] for u in md.outputs)
    assert all(u.dependencies == [] for u in md.initialUnknowns)


@pytest.mark.parametrize("fmi", [2, 3])
def test_trivial_simulate_fmu_gives_the_analytic_step_response(
    fmus: dict[tuple[int, str], Path], fmi: int
) -> None:
    from fmpy import simulate_fmu

    u = [1.0, -2.0, 0.5, 3.0]
    tau = 0.05
    res = simulate_fmu(
        str(fmus[(fmi, "trivial")]),
        stop_time=0.5,
        output_interval=0.001,
        start_values={**dict(zip(TRIVIAL_U, u, strict=True)), "tau": tau},
        output=TRIVIAL_Y,
    )
    t = np.asarray(res["time"])
    assert len(t) == 501 and t[-1] == pytest.approx(0.5)
    worst = 0.0
    for i, name in enumerate(TRIVIAL_Y):
        want = -u[i % 4] * np.expm1(-t / tau)
        worst = max(worst, float(np.max(np.abs(np.asarray(res[name]) - want))))
    print(f"FMI {fmi} trivial simulate_fmu: max |y - analytic| = {worst:.3e}")
    assert worst < 1e-12


@pytest.mark.parametrize("fmi", [2, 3])
def test_trivial_low_level_loop_is_exact(unzipped: dict[tuple[int, str], str], fmi: int) -> None:
    """Variable steps: the analytic step response, then changing inputs against the exact
    zero-order-hold recursion; the FMU state round trip repeats the run exactly."""
    tau = 0.2
    s = Slave(unzipped[(fmi, "trivial")], "trivial")
    s.init(reals={"tau": tau})
    assert s.get(TRIVIAL_Y) == [0.0] * 12
    u = [0.3, -1.0, 2.0, 0.0]
    s.set(dict(zip(TRIVIAL_U, u, strict=True)))
    t = 0.0
    worst = 0.0
    for n in range(3000):
        h = (0.001, 0.0037, 0.01, 0.0005)[n % 4] if n % 500 else 0.25
        s.step(t, h)
        t += h
        y = s.get(TRIVIAL_Y)
        worst = max(worst, max(abs(y[i] - _lag_step(u[i % 4], tau, t)) for i in range(12)))
    assert worst < 1e-12, f"step response: {worst:.3e}"

    def changing(s: Slave, t: float, y0: list[float], n_steps: int) -> list[list[float]]:
        want = list(y0)
        rows = []
        for n in range(n_steps):
            h = (0.001, 0.002, 0.0005)[n % 3]
            uk = [math.sin(t), math.cos(3.0 * t), 1.0 - t, -0.25]
            s.set(dict(zip(TRIVIAL_U, uk, strict=True)))
            s.step(t, h)
            t += h
            decay = math.exp(-h / tau)
            want = [uk[i % 4] + (want[i] - uk[i % 4]) * decay for i in range(12)]
            y = s.get(TRIVIAL_Y)
            assert max(abs(a - b) for a, b in zip(y, want, strict=True)) < 1e-12, t
            rows.append(y)
        return rows

    f = s.fmu
    y0 = s.get(TRIVIAL_Y)
    state = f.getFMUState() if fmi == 3 else f.getFMUstate()
    first = changing(s, t, y0, 2000)
    if fmi == 3:
        f.setFMUState(state)
    else:
        f.setFMUstate(state)
    assert changing(s, t, y0, 2000) == first
    s.free()


# --- defaults that work, declared ranges, enumerations, display units ---------------


@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("model", MODELS)
def test_default_experiment_runs_to_its_stop_time(
    fmus: dict[tuple[int, str], Path], fmi: int, model: str
) -> None:
    """``simulate_fmu`` with no arguments: the whole default experiment, no Discard."""
    from fmpy import simulate_fmu

    path = str(fmus[(fmi, model)])
    md = read_model_description(path)
    stop = float(md.defaultExperiment.stopTime)
    res = simulate_fmu(path)
    assert float(res["time"][-1]) == pytest.approx(stop, abs=1e-9), (fmi, model)
    if model == "plant":
        # Start values trim the default vehicle to hover: f = M g at t = 0 ...
        by_name = {v.name: v for v in md.modelVariables}
        s = Slave(extract(path), "trim")
        s.init()
        (mass,) = s.get(["mass"])
        s.free()
        g = float(by_name["gravity"].start)
        assert float(by_name["f"].start) == pytest.approx(mass * g, rel=1e-15)
        assert all(
            float(by_name[f"rotor[{i}]"].start) * 4 == float(by_name["f"].start)
            for i in range(1, 5)
        )
        # ... and the open-loop run (the arm moving by Eq. 48) stays within the bounds.
        bound = float(by_name["bound_position"].start)
        assert max(abs(float(res[f"X[{i}]"][-1])) for i in (1, 2, 3)) < bound / 10


@pytest.mark.parametrize("fmi", [2, 3])
def test_choices_are_enumerations_ranges_and_degrees_are_declared(
    fmus: dict[tuple[int, str], Path], fmi: int
) -> None:
    import xml.etree.ElementTree as ET

    want_items = {
        ("plant", "joint_trajectory"): ["paper", "fixed"],
        ("plant", "thrust_line"): ["through_cog", "at_body_origin"],
        ("plant", "actuators"): ["ideal", "rotors"],
        ("controller", "controller"): ["proposed", "baseline", "se3", "pid"],
    }
    for (model, name), items in want_items.items():
        md = read_model_description(str(fmus[(fmi, model)]))
        v = next(v for v in md.modelVariables if v.name == name)
        assert v.type == "Enumeration", (fmi, model, name, v.type)
        assert v.declaredType is not None
        assert [i.name for i in v.declaredType.items] == items
        assert [int(i.value) for i in v.declaredType.items] == list(range(1, len(items) + 1))
    md = read_model_description(str(fmus[(fmi, "plant")]))
    by_name = {v.name: v for v in md.modelVariables}
    assert by_name["euler[1]"].displayUnit == "deg" and by_name["omega[1]"].displayUnit == "deg/s"
    assert by_name["mount_rpy[1]"].displayUnit == "deg"
    assert float(by_name["body_mass"].min) == 0.0 and by_name["body_mass"].max is None
    assert (float(by_name["internal_step"].min), float(by_name["internal_step"].max)) == (0.0, 0.1)
    xml = zipfile.ZipFile(fmus[(fmi, "plant")]).read("modelDescription.xml").decode()
    unit = ET.fromstring(xml).find("UnitDefinitions/Unit[@name='rad']/DisplayUnit")
    assert unit is not None and unit.attrib["name"] == "deg"
    assert float(unit.attrib["factor"]) == pytest.approx(180.0 / math.pi, rel=1e-15)


@pytest.mark.parametrize("fmi", [2, 3])
def test_values_outside_the_declared_range_are_refused_at_the_set(
    unzipped: dict[tuple[int, str], str], fmi: int
) -> None:
    s = Slave(unzipped[(fmi, "plant")], "range")
    with pytest.raises(Exception, match="3|Error"):
        s.set({"body_mass": -1.0})
    with pytest.raises(Exception, match="3|Error"):
        s.set({"internal_step": 0.5})
    s.set({"body_mass": 2.0, "internal_step": 0.002})
    ref = [s.vr["thrust_line"]]
    with pytest.raises(Exception, match="3|Error"):
        s.fmu.setInt64(ref, [3]) if fmi == 3 else s.fmu.setInteger(ref, [3])
    s.fmu.freeInstance()


# --- the reference FMU ----------------------------------------------------------------

REF_OUT = [*(f"X_d[{i}]" for i in (1, 2, 3)), *(f"V_d[{i}]" for i in (1, 2, 3))]
REF_OUT += [*(f"A_d[{i}]" for i in (1, 2, 3)), "yaw_d"]


@pytest.mark.parametrize("fmi", [2, 3])
def test_reference_fmu_equals_the_core_reference(
    fmus: dict[tuple[int, str], Path], fmi: int
) -> None:
    """simulate_fmu of the reference FMU (default: the paper reference) against the
    package's ``uamkit.reference`` of the paper scenarios, to 1e-12."""
    from fmpy import simulate_fmu

    res = simulate_fmu(str(fmus[(fmi, "reference")]), stop_time=50.0, output=REF_OUT)
    sc = uamkit.load_scenario("paper-attitude-s1")
    worst = 0.0
    for k in range(0, len(res), 97):
        t = float(res["time"][k])
        r = uamkit.reference(sc, t)
        want = [*r.pos, *r.vel, *r.acc, r.yaw]
        worst = max(
            worst, max(abs(float(res[n][k]) - w) for n, w in zip(REF_OUT, want, strict=True))
        )
    print(f"FMI {fmi} reference FMU vs core: {worst:.3e}")
    assert worst < 1e-12
    assert float(res["time"][-1]) == pytest.approx(50.0)


@pytest.mark.parametrize("fmi", [2, 3])
def test_reference_fmu_circle_and_waypoints(unzipped: dict[tuple[int, str], str], fmi: int) -> None:
    """The circle against its closed form; waypoints pass through their points at
    their times with zero velocity (minimum-jerk segments)."""
    s = Slave(unzipped[(fmi, "reference")], "circle")
    s.init(ints={"trajectory": 3}, reals={"radius": 2.0, "omega": 0.5, "center[3]": 1.5})
    t = 0.0
    for n in range(1, 400):
        h = (0.01, 0.037, 0.2)[n % 3]
        s.step(t, h)
        t += h
        x, y, z, vx, vy, _, ax, ay, _, _ = s.get(REF_OUT)
        c, sn = math.cos(0.5 * t), math.sin(0.5 * t)
        assert abs(x - 2.0 * c) < 1e-12 and abs(y - 2.0 * sn) < 1e-12 and z == 1.5
        assert abs(vx + sn) < 1e-12 and abs(vy - c) < 1e-12
        assert abs(ax + 0.5 * c) < 1e-12 and abs(ay + 0.5 * sn) < 1e-12
    s.free()
    w = Slave(unzipped[(fmi, "reference")], "waypoints")
    w.init(ints={"trajectory": 6, "waypoint_count": 3})
    t = 0.0
    for target, point in [(5.0, (1.0, 0.0, 1.0)), (10.0, (1.0, 1.0, 1.0))]:
        while t < target - 1e-9:
            w.step(t, 0.25)
            t += 0.25
        out = w.get(REF_OUT)
        assert max(abs(a - b) for a, b in zip(out[:3], point, strict=True)) < 1e-12
        assert max(abs(v) for v in out[3:6]) < 1e-12
    w.free()


def test_reference_fmu_state_restore_and_two_instances(
    unzipped: dict[tuple[int, str], str],
) -> None:
    a = Slave(unzipped[(3, "reference")], "a")
    a.init(ints={"trajectory": 5})
    b = Slave(unzipped[(3, "reference")], "b")
    b.init()
    for n in range(100):
        a.step(n * 0.05, 0.05)
        b.step(n * 0.05, 0.05)
    state = a.fmu.getFMUState()
    first = []
    for n in range(100, 200):
        a.step(n * 0.05, 0.05)
        first.append(a.get(REF_OUT))
    blob = a.fmu.serializeFMUState(state)
    a.fmu.setFMUState(a.fmu.deserializeFMUState(blob))
    again = []
    for n in range(100, 200):
        a.step(n * 0.05, 0.05)
        again.append(a.get(REF_OUT))
    assert first == again
    r = uamkit.reference(uamkit.load_scenario("paper-attitude-s1"), 5.0)
    assert b.get(["X_d[1]", "X_d[2]", "X_d[3]"]) == pytest.approx(list(r.pos), abs=1e-12)
    a.free()
    b.free()


# --- platforms ------------------------------------------------------------------------


def test_platform_folders_and_library_names_follow_the_standards(tmp_path: Path) -> None:
    from uamkit.fmu import binary_path, host_platform, library_name

    assert host_platform("Linux", "x86_64") == "x86_64-linux"
    assert host_platform("Darwin", "arm64") == "aarch64-darwin"
    assert host_platform("Windows", "AMD64") == "x86_64-windows"
    assert host_platform("Linux", "aarch64") == "aarch64-linux"
    with pytest.raises(RuntimeError, match="no FMI platform for SunOS sparc"):
        host_platform("SunOS", "sparc")
    assert binary_path(2, "plant", "x86_64-linux") == "binaries/linux64/uamkit_plant.so"
    assert binary_path(3, "plant", "x86_64-linux") == "binaries/x86_64-linux/uamkit_plant.so"
    assert binary_path(2, "controller", "x86_64-windows") == "binaries/win64/uamkit_controller.dll"
    assert binary_path(3, "reference", "aarch64-darwin") == (
        "binaries/aarch64-darwin/uamkit_reference.dylib"
    )
    assert binary_path(2, "plant", "x86_64-darwin") == "binaries/darwin64/uamkit_plant.dylib"
    with pytest.raises(ValueError, match="FMI 2.0 defines no binaries folder for aarch64-linux"):
        binary_path(2, "plant", "aarch64-linux")
    with pytest.raises(ValueError, match="platform must be one of"):
        binary_path(3, "plant", "riscv-linux")
    assert library_name("x86_64-linux") == "libuamkit_fmu.so"
    assert library_name("x86_64-windows") == "uamkit_fmu.dll"
    assert library_name("aarch64-darwin") == "libuamkit_fmu.dylib"
    # A library cross-compiled for another platform is packaged under that platform's
    # folder and suffix, with the XML of this machine's library.
    fake = tmp_path / "uamkit_fmu.dll"
    fake.write_bytes(b"MZ not really a DLL")
    path = build_fmu(3, "plant", tmp_path, library=fake, platform_tuple="x86_64-windows")
    with zipfile.ZipFile(path) as zf:
        assert zf.read("binaries/x86_64-windows/uamkit_plant.dll") == fake.read_bytes()
        assert b"uamkit_plant" in zf.read("modelDescription.xml")
    with pytest.raises(ValueError, match="pass library="):
        build_fmu(3, "plant", tmp_path, platform_tuple="x86_64-windows")


def test_a_full_disk_during_build_leaves_no_partial_file(library: Path, tmp_path: Path) -> None:
    """Issue 28: a file-size limit (as a full disk) while the FMU is zipped: one line,
    exit 1, the previous FMU byte for byte, no temporary file left."""
    import os
    import resource
    import signal

    out = tmp_path / "F"
    old = build_fmu(2, "plant", out)
    before = old.read_bytes()

    def small_files() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (4000, 4000))

    proc = subprocess.run(
        [sys.executable, "-m", "uamkit.cli", "fmu", "build", "--fmi", "2", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
        preexec_fn=small_files,
        env={**os.environ, "UAMKIT_FMU_LIBRARY": str(library)},
    )
    assert proc.returncode == 1, proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("uamkit: error: FMU build failed: "), lines
    assert "File too large" in lines[0]
    assert sorted(p.name for p in out.iterdir()) == [old.name]  # no .part, no temporary
    assert old.read_bytes() == before
