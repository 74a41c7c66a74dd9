"""The plant FMU as Model Exchange, integrated by the host, with the controller FMU.

    python examples/fmu/me_plant_controller.py [--duration 50] [--out out/fmu]

The wiring of docs/fmu.md ("Wire the Model Exchange plant with the controller FMU") with
fmpy's low-level classes, FMI 2: at every 1 ms tick the plant is in Event Mode, the
controller FMU (Co-Simulation) reads the plant's state and the reference and gives the
command, which is set on the plant there (held over the tick: the native loop's
zero-order hold); then the host integrates the plant's derivatives over the tick with
classic RK4 (the integrator the Co-Simulation plant runs inside), stopping at the
plant's time events, and calls ``completedIntegratorStep`` (the quaternion
renormalised). Prints the largest deviation from the native ``uamkit.simulate`` run.
"""

from __future__ import annotations

import argparse
import ctypes
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Model
from two_fmus import DISTURBANCE, REF, STATE, U, _open  # the example beside this one

import uamkit
from uamkit.fmu import build_fmu

H = 0.001  # the controller's inner period and the native plant step, s


class MePlant:
    """The plant FMU instantiated for Model Exchange (FMI 2)."""

    def __init__(self, path: str | Path) -> None:
        unzipdir = extract(str(path))
        md = read_model_description(unzipdir)
        self.fmu = FMU2Model(
            guid=md.guid,
            unzipDirectory=unzipdir,
            modelIdentifier=md.modelExchange.modelIdentifier,
            instanceName="plant",
        )
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.fmu.setReal([self.vr[k] for k in DISTURBANCE], list(DISTURBANCE.values()))
        self.fmu.exitInitializationMode()  # now in Event Mode
        self.next_event = self._event_update()
        # host buffers and the pointers fmpy's ctypes calls take
        # X, V, q, omega, then theta, theta_dot (inert with the default prescribed arm)
        self.nx = len(md.derivatives)
        self.x, self.dx = np.zeros(self.nx), np.zeros(self.nx)
        self._px = self.x.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
        self._pdx = self.dx.ctypes.data_as(ctypes.POINTER(ctypes.c_double))

    def _event_update(self) -> float:
        """``newDiscreteStates`` until done; the next time event (inf: none)."""
        while True:
            needed, terminate, _, _, defined, t_next = self.fmu.newDiscreteStates()
            if terminate:
                raise RuntimeError("the plant FMU asked to terminate")
            if not needed:
                return t_next if defined else np.inf

    def state(self) -> list[float]:
        self.fmu.getContinuousStates(self._px, self.nx)
        return list(self.x)

    def set_state(self, x: np.ndarray) -> None:
        self.x[:] = x
        self.fmu.setContinuousStates(self._px, self.nx)

    def f(self, t: float, x: np.ndarray) -> np.ndarray:
        self.fmu.setTime(t)
        self.set_state(x)
        self.fmu.getDerivatives(self._pdx, self.nx)
        return self.dx.copy()

    def tick(self, t0: float, t1: float, u: list[float]) -> None:
        """In Event Mode at `t0`: sets the command `u`; integrates to `t1` (RK4 steps
        ending at the time events inside, each handled in Event Mode); back in Event
        Mode at `t1`."""
        self.fmu.setReal([self.vr[k] for k in U], u)
        self.next_event = self._event_update()
        self.fmu.enterContinuousTimeMode()
        t = t0
        while t < t1:
            end = min(t1, self.next_event)
            h = end - t
            x = np.array(self.state())
            k1 = self.f(t, x)
            k2 = self.f(t + h / 2, x + h / 2 * k1)
            k3 = self.f(t + h / 2, x + h / 2 * k2)
            k4 = self.f(end, x + h * k3)
            self.fmu.setTime(end)
            self.set_state(x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4))
            _, terminate = self.fmu.completedIntegratorStep()
            if terminate:
                raise RuntimeError(f"the plant FMU asked to terminate at t = {end} s")
            t = end
            self.fmu.enterEventMode()
            if t < t1:  # a time event inside the tick
                self.next_event = self._event_update()
                self.fmu.enterContinuousTimeMode()

    def close(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()


def run(plant_fmu: str | Path, controller_fmu: str | Path, duration: float = 50.0) -> float:
    """Runs the ME plant with the controller FMU; returns max |run - native| over X, V,
    q, omega at the 100 Hz rows."""
    plant = MePlant(plant_fmu)
    ctrl, cvr, _ = _open(controller_fmu, "controller")
    sc = uamkit.load_scenario("paper-attitude-s1")
    c_in = [cvr[n] for n in STATE + REF]
    c_u = [cvr[n] for n in U]
    rows = []
    n_steps = round(duration / H)
    for n in range(n_steps + 1):
        t = (n // 10) * 0.01 if n % 10 == 0 else n * H
        y = plant.state()[: len(STATE)]  # the base's states (the arm is prescribed)
        if n % 10 == 0:
            rows.append(y)
        if n == n_steps:
            break
        r = uamkit.reference(sc, t)
        ctrl.setReal(c_in, [*y, *r.pos, *r.vel, *r.acc, r.yaw])
        u = list(ctrl.getReal(c_u))
        t1 = (n + 1) * H
        plant.tick(t, t1, u)
        ctrl.doStep(currentCommunicationPoint=t, communicationStepSize=t1 - t)
    plant.close()
    ctrl.terminate()
    ctrl.freeInstance()
    native = uamkit.simulate("paper-attitude-s1", "proposed", duration=duration)
    want = np.hstack([native.x, native.v, native.q, native.omega])
    return float(np.max(np.abs(np.asarray(rows) - want)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=50.0)
    ap.add_argument("--out", default="out/fmu")
    a = ap.parse_args()
    plant = build_fmu(2, "plant", a.out)
    ctrl = build_fmu(2, "controller", a.out)
    err = run(plant, ctrl, a.duration)
    print(f"FMI 2: max |ME plant (host RK4) + controller FMU - native| = {err:.3e}")


if __name__ == "__main__":
    main()
