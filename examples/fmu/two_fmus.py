"""Plant FMU + controller FMU wired together with fmpy's low-level classes.

    python examples/fmu/two_fmus.py [--duration 50] [--fmi 2|3] [--out out/fmu]

A Gauss–Seidel master at 1 ms: read the plant outputs, set them and the reference
(paper trajectory) as controller inputs, read the controller outputs (they have direct
feedthrough: the controller FMU runs the updates due at this time), set them as plant
inputs, then step both FMUs. The controller FMU runs its outer update every
``outer_period`` (10 ms) and its inner update every ``inner_period`` (1 ms) itself.
Prints the largest deviation from the native ``uamkit.simulate`` run.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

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
REF = [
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
U = ["f", "tau[1]", "tau[2]", "tau[3]"]
DISTURBANCE = {
    "F_ext[1]": 0.5,
    "F_ext[2]": 0.3,
    "F_ext[3]": -0.2,
    "tau_ext[1]": 0.25,
    "tau_ext[2]": 0.25,
    "tau_ext[3]": 0.10,
}


def _open(path: str | Path, name: str) -> tuple[Any, dict[str, int], bool]:
    unzipdir = extract(str(path))
    md = read_model_description(unzipdir)
    fmi3 = md.fmiVersion.startswith("3")
    cls: Any = FMU3Slave if fmi3 else FMU2Slave
    fmu = cls(
        guid=md.guid,
        unzipDirectory=unzipdir,
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName=name,
    )
    fmu.instantiate()
    if fmi3:
        fmu.enterInitializationMode(startTime=0.0)
    else:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    return fmu, {v.name: v.valueReference for v in md.modelVariables}, fmi3


def run(plant_fmu: str | Path, controller_fmu: str | Path, duration: float = 50.0) -> float:
    """Runs the two FMUs; returns max |FMU - native| over X, V, q, omega."""
    plant, pvr, fmi3 = _open(plant_fmu, "plant")
    ctrl, cvr, _ = _open(controller_fmu, "controller")
    get = "getFloat64" if fmi3 else "getReal"
    put = "setFloat64" if fmi3 else "setReal"
    getattr(plant, put)([pvr[k] for k in DISTURBANCE], list(DISTURBANCE.values()))
    sc = uamkit.load_scenario("paper-attitude-s1")
    p_state = [pvr[n] for n in STATE]
    p_u = [pvr[n] for n in U]
    c_in = [cvr[n] for n in STATE + REF]
    c_u = [cvr[n] for n in U]
    rows = []
    n_steps = round(duration / 0.001)
    for n in range(n_steps + 1):
        t = (n // 10) * 0.01 if n % 10 == 0 else n * 0.001
        y = list(getattr(plant, get)(p_state))
        if n % 10 == 0:
            rows.append(y)
        if n == n_steps:
            break
        r = uamkit.reference(sc, t)
        getattr(ctrl, put)(c_in, [*y, *r.pos, *r.vel, *r.acc, r.yaw])
        getattr(plant, put)(p_u, list(getattr(ctrl, get)(c_u)))
        h = (n + 1) * 0.001 - t
        plant.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        ctrl.doStep(currentCommunicationPoint=t, communicationStepSize=h)
    for fmu in (plant, ctrl):
        fmu.terminate()
        fmu.freeInstance()
    native = uamkit.simulate("paper-attitude-s1", "proposed", duration=duration)
    want = np.hstack([native.x, native.v, native.q, native.omega])
    return float(np.max(np.abs(np.asarray(rows) - want)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=50.0)
    ap.add_argument("--fmi", type=int, default=2, choices=[2, 3])
    ap.add_argument("--out", default="out/fmu")
    a = ap.parse_args()
    plant = build_fmu(a.fmi, "plant", a.out)
    ctrl = build_fmu(a.fmi, "controller", a.out)
    err = run(plant, ctrl, a.duration)
    print(f"FMI {a.fmi}: max |plant FMU + controller FMU - native| = {err:.3e}")


if __name__ == "__main__":
    main()
