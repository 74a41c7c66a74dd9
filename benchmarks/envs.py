"""Env throughput of ``uamkit.envs`` beside RotorPy's vectorised environment and
gym-pybullet-drones (issue 26 item 5), at the same control and physics rates:

    RAYON_NUM_THREADS=1 python benchmarks/envs.py --threads 1
    python benchmarks/envs.py --threads 2

- **uamkit**: ``UamVecEnv("hover", N)`` (control 100 Hz, physics 1 kHz: 10 RK4 steps of
  the arm-carrying vehicle per env step), zero actions (the exact hover: no episode ends
  while timed), ``copy=True``;
- **RotorPy** (``rotorpy.learning.quadrotor_environments.QuadrotorEnv``, its batched
  torch vehicle, CPU): ``sim_rate = 1000`` Hz (one RK4 step per ``step``) with the action
  held over 10 calls, so one control step at 100 Hz is 10 physics steps, as for uamkit;
  ``cmd_ctbm`` (collective thrust + body moments, uamkit's ``wrench``), ``aero=False``;
- **gym-pybullet-drones** (``MultiHoverAviary``, N drones in one PyBullet world, not
  vectorised over processes): ``pyb_freq = 1000``, ``ctrl_freq = 100`` (10 PyBullet steps
  per env step), ``Physics.PYB``, hover RPM actions.

Each figure is the median of ``--repeats`` timed runs of ``--seconds`` s after a warm-up;
"env steps/s" counts vehicles × control steps, "physics steps/s" vehicles × physics
steps. A simulator that does not import is reported with the reason. ``--threads``
sets ``torch.set_num_threads`` and must match ``RAYON_NUM_THREADS`` (uamkit's pool, read
at its first use) for a per-core figure. Prints a Markdown table.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np

CONTROL_HZ = 100
PHYSICS_HZ = 1000
SUB = PHYSICS_HZ // CONTROL_HZ


def timed(step: Callable[[], None], per_call: int, seconds: float, repeats: int) -> float:
    """Median over ``repeats`` runs of ``seconds`` s of ``per_call`` env steps per call
    of ``step``: env steps per second."""
    t_end = time.perf_counter() + min(0.5, seconds)
    while time.perf_counter() < t_end:  # warm-up
        step()
    rates = []
    for _ in range(repeats):
        n, t0 = 0, time.perf_counter()
        while (t := time.perf_counter() - t0) < seconds:
            step()
            n += 1
        rates.append(n * per_call / t)
    return statistics.median(rates)


def uamkit_env(n: int) -> tuple[Callable[[], None], int]:
    from uamkit.envs import UamVecEnv

    # zero actions hold the hover exactly: no episode ends while timed (an ended
    # vehicle would be skipped, not stepped, and inflate the count)
    env = UamVecEnv("hover", n, duration=1e4)
    env.reset(seed=0)
    zeros = np.zeros((n, 4))
    return lambda: env.step(zeros) and None, n


def rotorpy_env(n: int) -> tuple[Callable[[], None], int]:
    import torch
    from rotorpy.learning.quadrotor_environments import QuadrotorEnv
    from rotorpy.vehicles.crazyflie_params import quad_params

    eta = float(np.sqrt(quad_params["mass"] * 9.81 / (4 * quad_params["k_eta"])))
    init = {
        "x": torch.zeros(n, 3).double(),
        "v": torch.zeros(n, 3).double(),
        "q": torch.tensor([0, 0, 0, 1]).repeat(n, 1).double(),
        "w": torch.zeros(n, 3).double(),
        "wind": torch.zeros(n, 3).double(),
        "rotor_speeds": torch.full((n, 4), eta).double(),
    }
    env = QuadrotorEnv(
        n,
        initial_states=init,
        control_mode="cmd_ctbm",
        sim_rate=PHYSICS_HZ,
        aero=False,
        max_time=1e4,
        reset_options={**_rotorpy_reset(), "initial_states": "deterministic"},
    )
    env.reset()
    # thrust a0 = 0 is the middle of RotorPy's [min, max] thrust range; hold it
    action = np.zeros((n, 4), dtype=np.float32)

    def control_step() -> None:
        for _ in range(SUB):
            env.step(action)

    return control_step, n


def _rotorpy_reset() -> dict[str, Any]:
    from rotorpy.learning.quadrotor_environments import DEFAULT_RESET_OPTIONS

    return dict(DEFAULT_RESET_OPTIONS)


def pybullet_env(n: int) -> tuple[Callable[[], None], int]:
    from gym_pybullet_drones.envs.MultiHoverAviary import MultiHoverAviary

    xyz = np.array([[2.0 * (i % 32), 2.0 * (i // 32), 1.0] for i in range(n)])
    env = MultiHoverAviary(
        num_drones=n, initial_xyzs=xyz, pyb_freq=PHYSICS_HZ, ctrl_freq=CONTROL_HZ
    )
    env.reset(seed=0)
    action = np.zeros((n, 4), dtype=np.float32)  # 0 -> the hover RPM
    return lambda: env.step(action) and None, n


SIMULATORS: dict[str, Callable[[int], tuple[Callable[[], None], int]]] = {
    "uamkit": uamkit_env,
    "RotorPy": rotorpy_env,
    "gym-pybullet-drones": pybullet_env,
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--seconds", type=float, default=2.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--num-envs", type=int, nargs="+", default=[1, 64, 1024])
    ap.add_argument("--only", nargs="+", choices=list(SIMULATORS), default=list(SIMULATORS))
    ap.add_argument("--max-pybullet", type=int, default=1024)
    a = ap.parse_args()
    try:
        import torch

        torch.set_num_threads(a.threads)
    except ImportError:
        pass
    rayon = os.environ.get("RAYON_NUM_THREADS", "all cores")
    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"load average {os.getloadavg()[0]:.1f}; torch threads {a.threads}, "
        f"RAYON_NUM_THREADS {rayon}; control {CONTROL_HZ} Hz, physics {PHYSICS_HZ} Hz\n"
    )
    print("| simulator | num_envs | env steps/s | physics steps/s |")
    print("|---|---|---|---|")
    for name in a.only:
        for n in a.num_envs:
            if name == "gym-pybullet-drones" and n > a.max_pybullet:
                print(f"| {name} | {n} | not run (--max-pybullet {a.max_pybullet}) | |")
                continue
            try:
                step, per = SIMULATORS[name](n)
            except Exception as exc:  # an import or setup failure: reported, not fatal
                print(f"| {name} | {n} | not run: {type(exc).__name__}: {exc} | |")
                continue
            rate = timed(step, per, a.seconds, a.repeats)
            print(f"| {name} | {n} | {rate:,.0f} | {rate * SUB:,.0f} |", flush=True)


if __name__ == "__main__":
    main()
