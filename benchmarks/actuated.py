"""Section (i) of ``benchmarks/run.py``: one torque-actuated inner step (SPEC §11) beside
the same UAM in MuJoCo.

- uamkit: ``uamkit.simulate`` of an actuated scenario — per inner step the physics (RK4 of
  the ``(6 + n)``-DOF floating base), both flight-controller loops, the arm controller
  and the log — median of repeats, divided by the number of inner steps.
- MuJoCo: the model of ``benchmarks/mujoco_uam.py`` built from the same scenario's data,
  RK4 at the same 1 ms step, physics only (the controls held), stepped by the ``mujoco``
  package's own C loop (``mujoco.rollout.rollout``); for reference also ``mj_step``
  called from a Python loop.
- Agreement: MuJoCo's accelerations against ``uamkit.Plant.derivative`` at random states
  and inputs (they differ by MuJoCo's :data:`mujoco_uam.TINY_INERTIA` on point masses).

Standalone: ``python benchmarks/actuated.py`` prints the figures (``pip install
'.[bench]'`` for MuJoCo).
"""

from __future__ import annotations

import statistics
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

import uamkit

sys.path.insert(0, str(Path(__file__).resolve().parent))

FloatArray = NDArray[np.float64]

#: The actuated scenario timed (the paper's s1 with servos, SPEC §11).
SCENARIO = "paper-attitude-s1-actuated"
#: Inner step, s (1 kHz, the scenarios' rate and MuJoCo's timestep here).
DT = 0.001
#: SPEC §11: the rate scale of the smoothed Coulomb friction, rad/s.
COULOMB_RATE = 0.01


@dataclass
class Actuated:
    """The figures of section (i); times per inner step in µs (medians over repeats)."""

    scenario: str
    steps: int
    uamkit_us: float
    uamkit_samples: list[float]
    mujoco_rollout_us: float
    mujoco_python_us: float
    mujoco_version: str
    agreement: float
    agreement_samples: int
    tiny_inertia: float

    @property
    def ratio(self) -> float:
        """uamkit's whole step over MuJoCo's physics-only RK4 step (C loop)."""
        return self.uamkit_us / self.mujoco_rollout_us


def _hover_controls(m: Any, sc: dict[str, Any], steps: int) -> FloatArray:
    """Held controls: hover thrust (N), no torques (the physics-only baseline)."""
    mass = float(np.sum(m.body_mass))
    ctrl = np.zeros((1, steps, m.nu))
    ctrl[..., 0] = mass * float(sc["plant"]["gravity"])
    return ctrl


def bench_mujoco(sc: dict[str, Any], steps: int, repeats: int) -> tuple[float, float]:
    """Per-step µs of MuJoCo RK4 (C loop via rollout, then a Python ``mj_step`` loop)."""
    import mujoco
    import mujoco_uam
    from mujoco import rollout

    m = mujoco_uam.model(sc, DT)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    s0 = np.zeros(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, d, s0, spec)
    ctrl = _hover_controls(m, sc, steps)
    out = np.zeros((1, steps, s0.size))
    c_loop = []
    for _ in range(repeats + 1):
        t0 = time.perf_counter()
        rollout.rollout(m, d, s0[None], ctrl, nstep=steps, state=out)
        c_loop.append((time.perf_counter() - t0) / steps * 1e6)
    py_steps = max(steps // 10, 1)
    py_loop = []
    for _ in range(max(repeats // 3, 1)):
        mujoco.mj_setState(m, d, s0, spec)
        d.ctrl[:] = ctrl[0, 0]
        t0 = time.perf_counter()
        for _ in range(py_steps):
            mujoco.mj_step(m, d)
        py_loop.append((time.perf_counter() - t0) / py_steps * 1e6)
    return statistics.median(c_loop[1:]), statistics.median(py_loop)


def agreement(sc: uamkit.Scenario, samples: int, seed: int = 11) -> float:
    """Largest ``|ν̇_mujoco - ν̇_uamkit| / max|ν̇_uamkit|`` over random states and inputs
    (uamkit's Coulomb friction given to MuJoCo as a motor input)."""
    import mujoco
    import mujoco_uam

    d_sc = sc.to_dict()
    m = mujoco_uam.model(d_sc, DT)
    d = mujoco.MjData(m)
    plant = uamkit.Plant(sc)
    n = plant.joints
    coulomb = np.array(mujoco_uam.per_joint(d_sc["arm"].get("drive", {}), "coulomb", n))
    rng = np.random.default_rng(seed)
    worst = 0.0
    for _ in range(samples):
        quat = rng.normal(size=4)
        y = np.concatenate(
            [
                rng.uniform(-1, 1, 3),
                rng.uniform(-1, 1, 3),
                quat / np.linalg.norm(quat),
                rng.uniform(-1, 1, 3),
                rng.uniform(-1, 1, n),
                rng.uniform(-1, 1, n),
            ]
        )
        u = np.concatenate([[rng.uniform(10, 40)], rng.uniform(-0.2, 0.2, 3)])
        tau = rng.uniform(-0.5, 0.5, n)
        plant.reset(y, 0.0)
        got = plant.derivative(u, tau_joint=tau)
        nu_dot = np.concatenate([got[3:6], got[10:13], got[13 + n :]])
        friction = -coulomb * np.tanh(y[13 + n :] / COULOMB_RATE)
        ref = mujoco_uam.accelerations(m, d, y, n, np.concatenate([u, tau + friction]))
        worst = max(worst, float(np.max(np.abs(ref - nu_dot)) / np.max(np.abs(nu_dot))))
    return worst


def bench_uamkit(sc: uamkit.Scenario, duration: float, repeats: int) -> list[float]:
    """Per-inner-step µs of ``uamkit.simulate`` of ``sc`` shortened to ``duration`` s."""
    sc = sc.with_override_values(overrides=[("duration", duration)])
    steps = round(duration / DT)
    uamkit.simulate(sc)
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        uamkit.simulate(sc)
        out.append((time.perf_counter() - t0) / steps * 1e6)
    return out


def bench_actuated(duration: float, repeats: int, name: str = SCENARIO) -> Actuated:
    """Section (i): uamkit and MuJoCo in the same run, on the same UAM."""
    import mujoco
    import mujoco_uam

    steps = round(duration / DT)
    sc = uamkit.Scenario.builtin(name)
    samples = bench_uamkit(sc, duration, repeats)
    rollout_us, python_us = bench_mujoco(sc.to_dict(), steps, repeats)
    n_agree = 200
    return Actuated(
        scenario=name,
        steps=steps,
        uamkit_us=statistics.median(samples),
        uamkit_samples=samples,
        mujoco_rollout_us=rollout_us,
        mujoco_python_us=python_us,
        mujoco_version=mujoco.__version__,
        agreement=agreement(sc, n_agree),
        agreement_samples=n_agree,
        tiny_inertia=mujoco_uam.TINY_INERTIA,
    )


def main() -> int:
    r = bench_actuated(10.0, 5)
    print(f"scenario {r.scenario}, {r.steps:,} inner steps (MuJoCo {r.mujoco_version})")
    print(f"uamkit whole step       {r.uamkit_us:8.3f} µs")
    print(f"MuJoCo RK4 (C loop)     {r.mujoco_rollout_us:8.3f} µs")
    print(f"MuJoCo RK4 (mj_step)    {r.mujoco_python_us:8.3f} µs")
    print(f"ratio uamkit / MuJoCo   {r.ratio:8.3f} (goal <= 0.2)")
    print(f"agreement (max rel)     {r.agreement:8.1e} over {r.agreement_samples} states")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
