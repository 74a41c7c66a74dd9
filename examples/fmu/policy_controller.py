"""Co-simulation with fmpy's ``simulate_fmu``: the uamkit plant FMU flown by a policy on
observations (``uamkit.envs.PolicyController``) running in Python (``step_finished``
callback), as ``python_controller.py`` flies the Proposed controller.

    python examples/fmu/policy_controller.py [--duration 5] [--model hold_ppo.zip] [--out out/fmu]

The policy is the ``hold-arm`` task's (paper-attitude-s1: hold the initial position while
the arm moves, 1 kg payload, the paper's constant disturbances as FMU inputs): a
stable-baselines3 model trained on that task (``--model``, needs the ``rl`` extra) or,
by default, the hand-written linear feedback :func:`linear` on the env's observation.
Every 10 ms the callback observes the plant's outputs through the env's own
observation, asks the policy and holds its thrust; every 1 ms it sets the held torques
(the outer and inner rates of the native loop). Prints the largest deviation from
``uamkit.simulate`` of the same scenario with the same ``PolicyController``.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave
from python_controller import DISTURBANCE, INPUTS, STATE

import uamkit
from uamkit.envs import PolicyController
from uamkit.fmu import build_fmu

TASK = "hold-arm"


def linear(obs: np.ndarray) -> np.ndarray:
    """A hand-written policy on the env's observation (docs/envs.md): thrust on the
    height error, a tilt towards the target, the attitude and heading held by PD. It has
    no integral action, so the scenario's constant loads leave an offset of about 8 cm
    after 5 s."""
    ex, ev, q, w, yaw = obs[0:3], obs[3:6], obs[6:10], obs[10:13], obs[13]
    ax, ay = -4.0 * ex[0] - 4.0 * ev[0], -4.0 * ex[1] - 4.0 * ev[1]
    return np.array(
        [
            -3.0 * ex[2] - 1.5 * ev[2],
            15.0 * (-ay / 9.81 - 2.0 * q[1]) - 1.0 * w[0],
            15.0 * (ax / 9.81 - 2.0 * q[2]) - 1.0 * w[1],
            -15.0 * yaw - 1.0 * w[2],
        ]
    )


def policy_of(model: str | Path | None) -> Any:
    """The saved stable-baselines3 PPO model at ``model``, or :func:`linear`."""
    if model is None:
        return linear
    from stable_baselines3 import PPO

    return PPO.load(model, device="cpu")


def run(plant_fmu: str | Path, duration: float = 5.0, policy: Any = linear) -> float:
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
    ctrl = PolicyController(policy, TASK)
    sc = ctrl.scenario.with_overrides(None, [("duration", repr(float(duration)))])
    thrust = [0.0]

    def control(t_comm: float, state: np.ndarray) -> list[float]:
        n = round(t_comm / 0.001)
        t = (n // 10) * 0.01 if n % 10 == 0 else n * 0.001  # the native loop's times
        if n % 10 == 0:
            thrust[0] = float(ctrl.outer(t, state, uamkit.reference(sc, t), 0.01)[0])
        tau = ctrl.inner(t, state, 0.001)
        return [thrust[0], float(tau[0]), float(tau[1]), float(tau[2])]

    x0 = np.array([0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0], dtype=float)  # initial state
    ctrl.reset()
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
    native = uamkit.simulate(sc, PolicyController(policy, TASK, scenario=sc))
    got = np.column_stack([res[n] for n in STATE])[::10]
    want = np.hstack([native.x, native.v, native.q, native.omega])
    return float(np.max(np.abs(got - want)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=5.0)
    ap.add_argument("--model", type=Path, help="a stable-baselines3 model of the hold-arm task")
    ap.add_argument("--out", default="out/fmu")
    a = ap.parse_args()
    path = build_fmu(2, "plant", a.out)
    err = run(path, a.duration, policy_of(a.model))
    print(f"{path}: max |FMU co-simulation - native| = {err:.3e}")


if __name__ == "__main__":
    main()
