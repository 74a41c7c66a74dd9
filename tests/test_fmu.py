"""The FMUs (SPEC §7): validation, co-simulation against the native Rust loop, FMU
state, two instances, robustness, and the trivial first-order FMU (the benchmark's
per-step reference) against its analytic response. Needs the FMU library installed in the package
(``scripts/install.sh``) or a source checkout with cargo; a missing library fails
these tests with a clear message instead of skipping them.

The FMU packaging helpers (SPEC §7) one by one: platform tuples, binaries folders and
library names for every platform the module knows, the argument checks and their exact
messages, where the library is looked up (environment, shipped copy, source checkout,
cargo) and what each step says when it fails, and what an FMU archive holds (found by
mutation testing: the FMU tests only build host FMUs from the shipped library).

Every install ships the FMU library (issue 13, item 8): a wheel built through the
package's PEP 517 backend (``pip wheel .``) contains ``uamkit/_fmu/``, and installed into
a fresh venv it builds and simulates an FMU from a folder outside the checkout, with no
``UAMKIT_FMU_LIBRARY`` and no cargo on PATH.

Slow (a release build of the extension plus a venv with the dependencies, 1–3 min on 2
busy cores): it runs only with ``UAMKIT_WHEEL_TEST=1``.
"""

from __future__ import annotations

import ctypes
import math
import os
import platform
import re
import shutil
import stat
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
from tests.helpers import ROOT
from uamkit import fmu
from uamkit.fmu import (
    FMI_VERSIONS,
    PLATFORMS,
    binary_path,
    build_fmu,
    fmu_library,
    host_platform,
    library_name,
    model_description,
    model_identifier,
)
from uamkit.fmu import MODELS as MODELS_FMU

pytestmark = pytest.mark.fmu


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


@pytest.mark.subprocess
@pytest.mark.slow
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
        import actuated_arm
        import me_plant_controller
        import python_controller
        import two_fmus
    finally:
        sys.path.pop(0)
    # the torque-actuated arm (hover-reach through the servo saturation): bit for bit
    err = actuated_arm.run(fmus[(2, "plant")], fmus[(2, "controller")], duration=1.3)
    assert err == 0.0
    err = python_controller.run(fmus[(2, "plant")], duration=2.0)
    assert err < 1e-9
    err = two_fmus.run(fmus[(2, "plant")], fmus[(2, "controller")], duration=2.0)
    assert err < 1e-9
    # the Model Exchange plant integrated by the host (RK4 at 1 ms) with the controller
    # FMU: the native run to rounding (4e-14 m over 2 s)
    err = me_plant_controller.run(fmus[(2, "plant")], fmus[(2, "controller")], duration=2.0)
    assert err < 1e-11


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
        ("plant", "joint_trajectory"): ["paper", "fixed", "samples"],
        ("plant", "arm_actuation"): ["prescribed", "torque"],
        ("plant", "joint_interpolation"): ["cubic", "quintic"],
        ("controller", "arm_actuation"): ["prescribed", "torque"],
        ("controller", "arm_controller"): ["joint_pd", "computed_torque"],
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


KNOWN = (
    "x86_64-linux, x86-linux, aarch64-linux, x86_64-windows, x86-windows, "
    "aarch64-windows, x86_64-darwin, aarch64-darwin"
)


def test_the_constants() -> None:
    assert FMI_VERSIONS == (2, 3)
    assert MODELS_FMU == ("plant", "controller", "trivial", "reference")
    assert ", ".join(PLATFORMS) == KNOWN
    assert fmu.LIBRARY_NAME == "libuamkit_fmu.so"  # this machine: Linux


def test_host_platform_of_every_spelling() -> None:
    cases = {
        ("Linux", "x86_64"): "x86_64-linux",
        ("linux", "AMD64"): "x86_64-linux",
        ("Windows", "amd64"): "x86_64-windows",
        ("Windows", "i386"): "x86-windows",
        ("Linux", "i686"): "x86-linux",
        ("Windows", "x86"): "x86-windows",
        ("Linux", "aarch64"): "aarch64-linux",
        ("Darwin", "arm64"): "aarch64-darwin",
        ("DARWIN", "X86_64"): "x86_64-darwin",
        ("Windows", "ARM64"): "aarch64-windows",
    }
    for (system, machine), want in cases.items():
        assert host_platform(system, machine) == want, (system, machine)
    for system, machine in [("SunOS", "x86_64"), ("Linux", "sparc"), ("FreeBSD", "riscv64")]:
        msg = f"no FMI platform for {system} {machine} (known: {KNOWN})"
        with pytest.raises(RuntimeError, match=f"^{re.escape(msg)}$"):
            host_platform(system, machine)


def test_host_platform_defaults_to_this_machine(monkeypatch: pytest.MonkeyPatch) -> None:
    assert host_platform() == "x86_64-linux"
    monkeypatch.setattr(platform, "system", lambda: "Darwin")
    monkeypatch.setattr(platform, "machine", lambda: "arm64")
    assert host_platform() == "aarch64-darwin"
    assert host_platform(machine="x86_64") == "x86_64-darwin"
    assert host_platform(system="Windows") == "aarch64-windows"
    monkeypatch.setattr(platform, "system", lambda: "Plan9")
    msg = f"no FMI platform for Plan9 arm64 (known: {KNOWN})"
    with pytest.raises(RuntimeError, match=f"^{re.escape(msg)}$"):
        host_platform()
    msg = f"no FMI platform for Plan9 mips (known: {KNOWN})"
    with pytest.raises(RuntimeError, match=f"^{re.escape(msg)}$"):
        host_platform(machine="mips")
    # Without a known host, the module's library name falls back to the Linux one.
    assert fmu._host_library_name() == "libuamkit_fmu.so"
    monkeypatch.setattr(platform, "system", lambda: "Windows")
    assert fmu._host_library_name() == "uamkit_fmu.dll"
    monkeypatch.setattr(platform, "system", lambda: "Darwin")
    assert fmu._host_library_name() == "libuamkit_fmu.dylib"


def test_binary_paths_of_every_platform_and_version() -> None:
    folders2 = {
        "x86_64-linux": "linux64",
        "x86-linux": "linux32",
        "x86_64-windows": "win64",
        "x86-windows": "win32",
        "x86_64-darwin": "darwin64",
        "aarch64-darwin": "darwin64",
    }
    suffix = {"linux": ".so", "windows": ".dll", "darwin": ".dylib"}
    for plat in PLATFORMS:
        ext = suffix[plat.split("-")[1]]
        for model in MODELS_FMU:
            name = f"uamkit_{model}{ext}"
            assert binary_path(3, model, plat) == f"binaries/{plat}/{name}"
            if plat in folders2:
                assert binary_path(2, model, plat) == f"binaries/{folders2[plat]}/{name}"
            else:
                msg = f"FMI 2.0 defines no binaries folder for {plat}: build an FMI 3 FMU"
                with pytest.raises(ValueError, match=f"^{re.escape(msg)}$"):
                    binary_path(2, model, plat)
    assert binary_path(2, "plant") == "binaries/linux64/uamkit_plant.so"
    assert binary_path(3, "trivial") == "binaries/x86_64-linux/uamkit_trivial.so"
    msg = f"platform must be one of {KNOWN}, got 'riscv-linux'"
    with pytest.raises(ValueError, match=f"^{re.escape(msg)}$"):
        binary_path(3, "plant", "riscv-linux")
    with pytest.raises(ValueError, match="^fmi_version must be one of 2, 3, got 1$"):
        binary_path(1, "plant", "x86_64-linux")
    with pytest.raises(ValueError, match="^model must be one of"):
        binary_path(2, "arm", "x86_64-linux")


def test_library_names_of_every_platform() -> None:
    for plat in PLATFORMS:
        os_name = plat.split("-")[1]
        want = {
            "linux": "libuamkit_fmu.so",
            "windows": "uamkit_fmu.dll",
            "darwin": "libuamkit_fmu.dylib",
        }[os_name]
        assert library_name(plat) == want, plat
    assert library_name("riscv-plan9") == "libuamkit_fmu.so"
    assert library_name() == "libuamkit_fmu.so"


def test_model_identifiers_and_argument_checks() -> None:
    assert [model_identifier(m) for m in MODELS_FMU] == [
        "uamkit_plant",
        "uamkit_controller",
        "uamkit_trivial",
        "uamkit_reference",
    ]
    for bad in ("arm", "Plant", "", None, 2):
        msg = f"model must be one of plant, controller, trivial, reference, got {bad!r}"
        with pytest.raises(ValueError, match=f"^{re.escape(msg)}$"):
            model_identifier(bad)  # type: ignore[arg-type]
    assert fmu._check_model("plant") == "plant"
    assert fmu._check_fmi(2) == 2 and fmu._check_fmi(3) == 3
    for bad_fmi in (True, False, 1, 4, 2.0, "2", None):
        msg = f"fmi_version must be one of 2, 3, got {bad_fmi!r}"
        with pytest.raises(ValueError, match=f"^{re.escape(msg)}$"):
            fmu._check_fmi(bad_fmi)


# ------------------------------------------------------------------ the library


def _checkout(root: Path, name: str = "uamkit-fmu") -> Path:
    (root / "fmu").mkdir(parents=True)
    (root / "fmu" / "Cargo.toml").write_text(f'[package]\nname = "{name}"\n', encoding="utf-8")
    return root


def test_the_source_root_is_found_beside_the_package_or_above_the_cwd(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    repo = _checkout(tmp_path / "repo")
    monkeypatch.setattr(fmu, "__file__", str(repo / "python" / "uamkit" / "fmu.py"))
    elsewhere = tmp_path / "elsewhere" / "deep"
    elsewhere.mkdir(parents=True)
    monkeypatch.chdir(elsewhere)
    assert fmu._source_root() == repo.resolve()
    # Another crate's manifest, or a folder named Cargo.toml, is not the checkout.
    other = _checkout(tmp_path / "other", name="uamkit-core")
    monkeypatch.setattr(fmu, "__file__", str(other / "python" / "uamkit" / "fmu.py"))
    assert fmu._source_root() is None
    odd = tmp_path / "odd"
    (odd / "fmu" / "Cargo.toml").mkdir(parents=True)
    monkeypatch.setattr(fmu, "__file__", str(odd / "python" / "uamkit" / "fmu.py"))
    assert fmu._source_root() is None
    # Above the working directory, or the working directory itself.
    work = _checkout(tmp_path / "work")
    (work / "a" / "b").mkdir(parents=True)
    monkeypatch.chdir(work / "a" / "b")
    assert fmu._source_root() == work.resolve()
    monkeypatch.chdir(work)
    assert fmu._source_root() == work.resolve()


@pytest.fixture
def no_shipped_library(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """The module as if installed without its library, in a source checkout at the
    returned path; no $UAMKIT_FMU_LIBRARY."""
    repo = _checkout(tmp_path / "repo")
    monkeypatch.setattr(fmu, "__file__", str(repo / "python" / "uamkit" / "fmu.py"))
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("UAMKIT_FMU_LIBRARY", raising=False)
    return repo


def _fake_cargo(tmp: Path, code: int, built: Path | None) -> Path:
    log = tmp / "cargo.log"
    script = tmp / "bin" / "cargo"
    script.parent.mkdir(exist_ok=True)
    make = f"mkdir -p {built.parent} && touch {built}\n" if built is not None else ""
    script.write_text(f'#!/bin/sh\necho "$PWD $*" >> {log}\n{make}exit {code}\n')
    script.chmod(script.stat().st_mode | stat.S_IEXEC)
    return script


def test_the_library_from_the_environment(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, library_fmu: Path
) -> None:
    fake = tmp_path / "lib.so"
    fake.write_bytes(b"x")
    monkeypatch.setenv("UAMKIT_FMU_LIBRARY", str(fake))
    assert fmu_library() == fake and fmu_library(build=False) == fake
    missing = tmp_path / "missing.so"
    monkeypatch.setenv("UAMKIT_FMU_LIBRARY", str(missing))
    with pytest.raises(
        FileNotFoundError, match=f"^UAMKIT_FMU_LIBRARY={re.escape(str(missing))} does not exist$"
    ):
        fmu_library()
    monkeypatch.setenv("UAMKIT_FMU_LIBRARY", "")
    assert fmu_library() == library_fmu
    monkeypatch.delenv("UAMKIT_FMU_LIBRARY")
    shipped = Path(fmu.__file__).resolve().parent / "_fmu" / "libuamkit_fmu.so"
    assert fmu_library() == shipped == library_fmu


def test_without_the_shipped_library_outside_a_checkout(
    no_shipped_library: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(fmu, "_source_root", lambda: None)
    shipped = no_shipped_library.resolve() / "python" / "uamkit" / "_fmu" / "libuamkit_fmu.so"
    msg = (
        f"the FMU library is not installed ({shipped} is missing) and this is not a "
        "source checkout; reinstall uamkit with scripts/install.sh, which builds it"
    )
    with pytest.raises(FileNotFoundError, match=f"^{re.escape(msg)}$"):
        fmu_library()


def test_in_a_checkout_cargo_builds_the_library(
    no_shipped_library: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    root = no_shipped_library.resolve()
    built = root / "target" / "release" / "libuamkit_fmu.so"
    shipped = root / "python" / "uamkit" / "_fmu" / "libuamkit_fmu.so"
    # build=False: only the built file counts.
    msg = f"{built} is missing: run `cargo build --release -p uamkit-fmu`"
    with pytest.raises(FileNotFoundError, match=f"^{re.escape(msg)}$"):
        fmu_library(build=False)
    # No cargo on PATH.
    monkeypatch.setattr(shutil, "which", lambda name: None)
    msg = f"{shipped} is missing and cargo is not on PATH to build it"
    with pytest.raises(FileNotFoundError, match=f"^{re.escape(msg)}$"):
        fmu_library()
    # cargo fails.
    cargo = _fake_cargo(tmp_path, 3, None)
    asked: list[str] = []

    def which(name: str) -> str:
        asked.append(name)
        return str(cargo)

    monkeypatch.setattr(shutil, "which", which)
    msg = f"`cargo build --release -p uamkit-fmu` failed in {root} (exit 3)"
    with pytest.raises(RuntimeError, match=f"^{re.escape(msg)}$"):
        fmu_library(build=True)
    assert asked == ["cargo"]
    # cargo succeeds without producing the library: said so.
    (tmp_path / "cargo.log").unlink()
    _fake_cargo(tmp_path, 0, None)
    with pytest.raises(FileNotFoundError, match=re.escape(f"{built} is missing")):
        fmu_library()
    # cargo builds it (the default is to build), in the checkout, with these arguments.
    (tmp_path / "cargo.log").unlink()
    _fake_cargo(tmp_path, 0, built)
    assert fmu_library() == built
    log = (tmp_path / "cargo.log").read_text().splitlines()
    assert log == [f"{root} build --release -p uamkit-fmu"]
    assert fmu_library(build=False) == built
    assert len((tmp_path / "cargo.log").read_text().splitlines()) == 1


# ------------------------------------------------------------------ descriptions


def test_model_descriptions_come_from_the_library(library_fmu: Path) -> None:
    lib = ctypes.CDLL(str(library_fmu))
    for fmi in FMI_VERSIONS:
        for model in MODELS_FMU:
            xml = model_description(fmi, model, library=library_fmu)
            assert xml.startswith('<?xml version="1.0" encoding="UTF-8"?>'), (fmi, model)
            assert f'fmiVersion="{fmi}.0"' in xml and f'modelName="uamkit_{model}"' in xml
            assert xml.rstrip().endswith("</fmiModelDescription>")
            assert xml == fmu._describe(lib, 0, fmi, model)
            html = fmu._describe(lib, 1, fmi, model)
            assert html.startswith("<!DOCTYPE html>") and html.rstrip().endswith("</html>")
            assert f"<h1>uamkit_{model} (FMI {fmi}.0 Co-Simulation)</h1>" in html
    assert model_description() == model_description(2, "plant", library=str(library_fmu))
    for what, fmi, model in [(0, 2, "arm"), (0, 4, "plant"), (1, 3, "arm")]:
        msg = f"the FMU library cannot describe {model!r} for FMI {fmi}"
        with pytest.raises(RuntimeError, match=f"^{re.escape(msg)}$"):
            fmu._describe(lib, what, fmi, model)
    # The arguments are checked before the library is loaded.
    with pytest.raises(ValueError, match="^fmi_version must be one of 2, 3, got 1$"):
        model_description(1, "plant", library="/nonexistent.so")
    with pytest.raises(ValueError, match="^model must be one of"):
        model_description(2, "arm", library="/nonexistent.so")
    with pytest.raises(OSError):
        model_description(2, "plant", library="/nonexistent.so")


@pytest.mark.parametrize("fmi", FMI_VERSIONS)
def test_an_fmu_holds_its_description_library_and_documentation(
    tmp_path: Path, library_fmu: Path, fmi: int
) -> None:
    lib = ctypes.CDLL(str(library_fmu))
    out = tmp_path / "a" / "b"
    for model in MODELS_FMU:
        path = build_fmu(fmi, model, out, library=library_fmu)
        assert path == out / f"uamkit_{model}_fmi{fmi}.fmu"
        folder = "linux64" if fmi == 2 else "x86_64-linux"
        with zipfile.ZipFile(path) as zf:
            assert sorted(zf.namelist()) == sorted(
                [
                    "modelDescription.xml",
                    f"binaries/{folder}/uamkit_{model}.so",
                    "documentation/index.html",
                ]
            )
            assert zf.read("modelDescription.xml").decode() == fmu._describe(lib, 0, fmi, model)
            assert zf.read("documentation/index.html").decode() == fmu._describe(lib, 1, fmi, model)
            assert zf.read(f"binaries/{folder}/uamkit_{model}.so") == library_fmu.read_bytes()
            assert all(i.compress_type == zipfile.ZIP_DEFLATED for i in zf.infolist())
    assert sorted(p.name for p in out.iterdir()) == sorted(
        f"uamkit_{m}_fmi{fmi}.fmu" for m in MODELS_FMU
    )


def test_build_fmu_defaults_and_the_host_platform_by_name(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, library_fmu: Path
) -> None:
    monkeypatch.chdir(tmp_path)
    path = build_fmu()
    assert path == Path("uamkit_plant_fmi2.fmu")
    with zipfile.ZipFile(path) as zf:
        assert "binaries/linux64/uamkit_plant.so" in zf.namelist()
        assert zf.read("modelDescription.xml").decode() == model_description(2, "plant")
    named = build_fmu(3, "trivial", "x", platform_tuple="x86_64-linux")
    with zipfile.ZipFile(named) as zf:
        assert zf.read("binaries/x86_64-linux/uamkit_trivial.so") == library_fmu.read_bytes()
    with pytest.raises(ValueError, match="^fmi_version must be one of 2, 3, got 4$"):
        build_fmu(4, "plant", tmp_path)
    with pytest.raises(ValueError, match="^model must be one of"):
        build_fmu(2, "arm", tmp_path)
    msg = "platform_tuple='x86_64-windows' is not this machine's (x86_64-linux): pass library="
    with pytest.raises(ValueError, match=f"^{re.escape(msg)}$"):
        build_fmu(3, "plant", tmp_path, platform_tuple="x86_64-windows")
    with pytest.raises(ValueError, match="FMI 2.0 defines no binaries folder for aarch64-linux"):
        build_fmu(2, "plant", tmp_path, library=library_fmu, platform_tuple="aarch64-linux")
    # A library for this machine is loaded to describe the FMU: a fake one fails ...
    fake = tmp_path / "fake.so"
    fake.write_bytes(b"not a library")
    with pytest.raises(OSError):
        build_fmu(2, "plant", tmp_path / "f", library=fake)
    # ... one for another platform is only copied; the description is this machine's.
    cross = build_fmu(2, "controller", tmp_path / "c", library=fake, platform_tuple="x86-windows")
    with zipfile.ZipFile(cross) as zf:
        assert zf.read("binaries/win32/uamkit_controller.dll") == b"not a library"
        assert zf.read("modelDescription.xml").decode() == model_description(2, "controller")
    assert not list(tmp_path.rglob("*.part"))
    assert os.path.isfile(cross)


SCRIPT = """
import shutil, sys
from pathlib import Path
import uamkit.fmu
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu
assert shutil.which("cargo") is None, "cargo must not be reachable"
lib = uamkit.fmu.fmu_library(build=False)
assert "site-packages" in str(lib), lib
for fmi in (2, 3):
    path = uamkit.fmu.build_fmu(fmi, "plant", "fmus")
    assert validate_fmu(str(path)) == [], path
    res = simulate_fmu(str(path), stop_time=2.0, output=["X[3]"])
    print(fmi, float(res["time"][-1]), abs(float(res["X[3]"][-1])))
"""


@pytest.mark.skipif(
    os.environ.get("UAMKIT_WHEEL_TEST") != "1",
    reason="slow wheel build and fresh venv: set UAMKIT_WHEEL_TEST=1",
)
@pytest.mark.slow
@pytest.mark.subprocess
def test_a_wheel_ships_the_fmu_library_and_works_outside_the_checkout(tmp_path: Path) -> None:
    env = {k: v for k, v in os.environ.items() if k != "UAMKIT_FMU_LIBRARY"}
    wheels = tmp_path / "wheels"
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", str(ROOT), "--no-deps", "-q", "-w", str(wheels)],
        check=True,
        env=env,
        timeout=1200,
    )
    (wheel,) = wheels.glob("uamkit-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    assert any(n.startswith("uamkit/_fmu/") and "uamkit_fmu" in n for n in names), names
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    py = venv / "bin" / "python"
    subprocess.run(
        [str(py), "-m", "pip", "install", "-q", str(wheel), "fmpy>=0.3.20"],
        check=True,
        env=env,
        timeout=900,
    )
    outside = tmp_path / "elsewhere"
    outside.mkdir()
    no_cargo = {**env, "PATH": str(venv / "bin") + os.pathsep + "/usr/bin:/bin"}
    p = subprocess.run(
        [str(py), "-c", SCRIPT],
        cwd=outside,
        env=no_cargo,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert p.returncode == 0, p.stderr
    rows = [line.split() for line in p.stdout.strip().splitlines()]
    assert [r[0] for r in rows] == ["2", "3"]
    for _, t_end, z in rows:
        assert float(t_end) == pytest.approx(2.0)
        assert float(z) < 0.1  # hover trim: only the arm's reaction moves it (Eq. 48)
    cli = subprocess.run(
        [str(venv / "bin" / "uamkit"), "fmu", "build", "--model", "reference", "--out", "f"],
        cwd=outside,
        env=no_cargo,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert cli.returncode == 0, cli.stderr
    assert (outside / "f" / "uamkit_reference_fmi2.fmu").is_file()
