"""Co-simulation with fmpy's ``simulate_fmu``: the uamkit plant FMU in the loop with the
package's Proposed controller running in Python (``step_finished`` callback).

    python examples/fmu/python_controller.py [--duration 50] [--out out/fmu]

fmpy calls ``step_finished`` after every communication step (1 ms); the callback reads
the plant outputs, runs the controller (outer update every 10 ms, inner every 1 ms,
as the native loop of SPEC §6) and sets the plant inputs for the next step. The
inputs for the very first step come from the controller at t = 0 with the initial
state, passed as start values. Prints the largest deviation from the native
``uamkit.simulate`` run of the same scenario.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave

import uamkit
from uamkit.fmu import build_fmu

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
INPUTS = ["f", "tau[1]", "tau[2]", "tau[3]"]
# paper-attitude-s1 disturbances (SPEC §4)
DISTURBANCE = {
    "F_ext[1]": 0.5,
    "F_ext[2]": 0.3,
    "F_ext[3]": -0.2,
    "tau_ext[1]": 0.25,
    "tau_ext[2]": 0.25,
    "tau_ext[3]": 0.10,
}


def run(plant_fmu: str | Path, duration: float = 50.0) -> float:
    """Runs the co-simulation; returns max |FMU - native| over X, V, q, omega."""
    unzipdir = extract(str(plant_fmu))
    md = read_model_description(unzipdir)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(
        guid=md.guid,
        unzipDirectory=unzipdir,
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="plant",
    )
    fmu.instantiate()
    sc = uamkit.load_scenario("paper-attitude-s1")
    ctrl = uamkit.Proposed(sc)
    thrust = [0.0]

    def control(t_comm: float, state: np.ndarray) -> list[float]:
        n = round(t_comm / 0.001)
        t = (n // 10) * 0.01 if n % 10 == 0 else n * 0.001  # the native loop's times
        if n % 10 == 0:
            thrust[0] = float(ctrl.outer(t, state, uamkit.reference(sc, t), 0.01)[0])
        tau = ctrl.inner(t, state, 0.001)
        return [thrust[0], float(tau[0]), float(tau[1]), float(tau[2])]

    x0 = np.array([0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0], dtype=float)  # initial state
    start = {**DISTURBANCE, **dict(zip(INPUTS, control(0.0, x0), strict=True))}
    state_refs = [vr[n] for n in STATE]
    input_refs = [vr[n] for n in INPUTS]

    def step_finished(time: float, recorder: Any) -> bool:
        state = np.asarray(fmu.getReal(state_refs))
        fmu.setReal(input_refs, control(time, state))
        return True

    res = simulate_fmu(
        unzipdir,
        stop_time=duration,
        output_interval=0.001,
        fmu_instance=fmu,
        start_values=start,
        step_finished=step_finished,
        output=STATE,
    )
    fmu.freeInstance()
    native = uamkit.simulate("paper-attitude-s1", "proposed", duration=duration)
    got = np.column_stack([res[n] for n in STATE])[::10]
    want = np.hstack([native.x, native.v, native.q, native.omega])
    return float(np.max(np.abs(got - want)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=50.0)
    ap.add_argument("--out", default="out/fmu")
    a = ap.parse_args()
    path = build_fmu(2, "plant", a.out)
    err = run(path, a.duration)
    print(f"{path}: max |FMU co-simulation - native| = {err:.3e}")


if __name__ == "__main__":
    main()
