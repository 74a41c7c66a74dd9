"""The torque-actuated arm (SPEC §11) as two FMUs: plant FMU + controller FMU, wired by hand.

    python examples/fmu/actuated_arm.py [--scenario hover-reach] [--duration 6] [--fmi 2|3]

Both FMUs get the scenario's parameters (``uamkit.ssp.system_parameters``: the plant's
``arm_actuation = torque``, drives and joint reference; the controller's arm controller
and its nominal arm). A Gauss–Seidel master at 1 ms on the native inner grid
``t_k + j h``: read the plant's state and joint encoders (``theta_m``, ``theta_dot_m``),
set them and the reference as controller inputs (``theta``, ``theta_dot``), read the
controller's thrust, torques and joint torques ``tau_joint``, set them as plant inputs,
then step both. Prints the largest deviation from the native ``uamkit.simulate`` run over
X, V, q, omega, the joint angles and rates and the joint torque commands (0: bit for bit).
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
from uamkit.ssp import system_parameters

STATE = [f"X[{i}]" for i in (1, 2, 3)] + [f"V[{i}]" for i in (1, 2, 3)]
STATE += [f"q[{i}]" for i in (1, 2, 3, 4)] + [f"omega[{i}]" for i in (1, 2, 3)]
JOINTS = [f"theta[{j}]" for j in (1, 2, 3)] + [f"theta_dot[{j}]" for j in (1, 2, 3)]
ENCODERS = [f"theta_m[{j}]" for j in (1, 2, 3)] + [f"theta_dot_m[{j}]" for j in (1, 2, 3)]
REF = [f"X_d[{i}]" for i in (1, 2, 3)] + [f"V_d[{i}]" for i in (1, 2, 3)]
REF += [f"A_d[{i}]" for i in (1, 2, 3)] + ["yaw_d"]
U = ["f", "tau[1]", "tau[2]", "tau[3]"] + [f"tau_joint[{j}]" for j in (1, 2, 3)]


class _Fmu:
    """One FMU behind fmpy's slave classes, initialized with `params` (choices by name)."""

    def __init__(self, path: str | Path, name: str, params: dict[str, Any]) -> None:
        unzipdir = extract(str(path))
        md = read_model_description(unzipdir)
        self.fmi3 = md.fmiVersion.startswith("3")
        cls: Any = FMU3Slave if self.fmi3 else FMU2Slave
        self.fmu: Any = cls(
            guid=md.guid,
            unzipDirectory=unzipdir,
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        self.vars = {v.name: v for v in md.modelVariables}
        self.fmu.instantiate()
        if self.fmi3:
            self.fmu.enterInitializationMode(startTime=0.0)
        else:
            self.fmu.setupExperiment(startTime=0.0)
            self.fmu.enterInitializationMode()
        for key, value in params.items():
            v = self.vars[key]
            if v.type == "Enumeration":
                items = {i.name: int(i.value) for i in v.declaredType.items}
                setter = self.fmu.setInt64 if self.fmi3 else self.fmu.setInteger
                setter([v.valueReference], [items[str(value)]])
            elif v.type == "Boolean":
                self.fmu.setBoolean([v.valueReference], [bool(value)])
            elif v.type in ("Integer", "Int64", "Int32"):
                setter = self.fmu.setInt64 if self.fmi3 else self.fmu.setInteger
                setter([v.valueReference], [int(value)])
            else:
                self.set([key], [float(value)])
        self.fmu.exitInitializationMode()

    def set(self, names: list[str], values: list[float]) -> None:
        refs = [self.vars[n].valueReference for n in names]
        (self.fmu.setFloat64 if self.fmi3 else self.fmu.setReal)(refs, values)

    def get(self, names: list[str]) -> list[float]:
        refs = [self.vars[n].valueReference for n in names]
        return list((self.fmu.getFloat64 if self.fmi3 else self.fmu.getReal)(refs))

    def close(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()


def run(
    plant_fmu: str | Path,
    controller_fmu: str | Path,
    scenario: str = "hover-reach",
    duration: float = 6.0,
) -> float:
    """Runs the two FMUs over `duration` s of the actuated `scenario`; returns the largest
    |FMU - native| over the state, the joints and the joint torque commands."""
    d = uamkit.load_scenario(scenario).to_dict()
    d["duration"] = duration
    sc = uamkit.Scenario.from_dict(d)
    params = system_parameters(sc)
    plant = _Fmu(plant_fmu, "plant", params["plant"])
    ctrl = _Fmu(controller_fmu, "controller", params["controller"])
    rows = []
    grid = [k * 0.01 + j * 0.001 for k in range(round(duration / 0.01)) for j in range(10)]
    grid.append(duration)
    for n, t in enumerate(grid):
        y = plant.get(STATE)
        joints = plant.get(JOINTS)
        r = uamkit.reference(sc, t)
        ctrl.set(STATE + ["theta[1]", "theta[2]", "theta[3]"], y + plant.get(ENCODERS)[:3])
        ctrl.set(["theta_dot[1]", "theta_dot[2]", "theta_dot[3]"], plant.get(ENCODERS)[3:])
        ctrl.set(REF, [*r.pos, *r.vel, *r.acc, r.yaw])
        u = ctrl.get(U)
        if n % 10 == 0:
            rows.append(y + joints + u[4:])
        if n + 1 == len(grid):
            break
        plant.set(U, u)
        h = grid[n + 1] - t
        plant.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        ctrl.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
    plant.close()
    ctrl.close()
    native = uamkit.simulate(sc)
    want = np.hstack([native.x, native.v, native.q, native.omega])
    want = np.hstack([want, native.theta, native.theta_dot, native.tau_joint_cmd])
    got = np.asarray(rows)
    # (the last row's command: the native log repeats the last one applied)
    return float(max(np.max(np.abs(got[:-1] - want[:-1])), np.max(np.abs(got - want)[-1, :-3])))


def main() -> None:
    from uamkit.fmu import build_fmu

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default="hover-reach")
    ap.add_argument("--duration", type=float, default=6.0)
    ap.add_argument("--fmi", type=int, default=2, choices=[2, 3])
    ap.add_argument("--out", default="out/fmu")
    a = ap.parse_args()
    plant = build_fmu(a.fmi, "plant", a.out)
    ctrl = build_fmu(a.fmi, "controller", a.out)
    err = run(plant, ctrl, a.scenario, a.duration)
    print(f"FMI {a.fmi}, {a.scenario}: max |plant FMU + controller FMU - native| = {err:.3e}")


if __name__ == "__main__":
    main()
