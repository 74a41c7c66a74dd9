"""uamkit performance benchmarks: ``python benchmarks/run.py`` (from the repository root).

Measures, in one run and on one machine:

(a) ``uamkit.simulate`` of each paper scenario (50 s, 50 000 inner steps), median of repeats;
(b) an independent NumPy implementation of the same model, controller and loop
    (``benchmarks/numpy_uam.py``), first checked against uamkit to 1e-6 on a 1 s run of
    paper-attitude-s1 (``x, v, euler, thrust`` over all rows; the script stops with the
    largest difference if not), then timed;
(c) SciPy ``solve_ivp`` (RK45) integrating the NumPy plant over every 1 ms inner step with the
    control held, as a SciPy user would write the same closed loop;
(d) FMU co-simulation overhead under fmpy: the plant FMU stepped at 1 kHz by a Python
    controller against a trivial FMU with the same call pattern (set 4 inputs, doStep, get
    12 outputs), FMI 2 and FMI 3 (needs ``uamkit.fmu``; skipped with the reason otherwise);
(e) ``uamkit.run_batch`` of 200 scenarios (paper-attitude-s1 shortened to 5 s) with 1 and 2
    worker threads;
(f) the floor of issue 14: a std-only Rust RK4 of a bare 12-state quadrotor with a PD
    controller (``benchmarks/floor/``, 5 000 steps at 0.01 s), compiled here with ``rustc``
    and run as a subprocess; uamkit's inner step is reported as a multiple of its step;
(g) a campaign: 1 000 samples of paper-attitude-s1 (shortened) varying the payload mass and
    the disturbance, as one ``run_batch`` (2 workers) against the same 1 000 scenarios run
    one by one with ``uamkit.simulate`` in this process;
(h) the Python-controller hook: a do-nothing Python controller in the Rust loop against the
    native controller, per inner step; and the log's memory per simulated second;
(i) the torque-actuated arm (SPEC §11, ``benchmarks/actuated.py``): one whole inner step of
    ``uamkit.simulate`` of an actuated scenario against the same UAM in MuJoCo (free joint,
    hinges, point-mass links, RK4 at 1 kHz, physics only, the ``mujoco`` package's own C
    loop; ``pip install '.[bench]'``; skipped with the reason otherwise).

It prints a table and writes ``BENCHMARKS.md`` at the repository root: figures, ratios
against the baselines measured in the same run, the issue's targets with
achieved/missed, the machine, date, command and versions. The hand-written profile
analysis in ``benchmarks/ANALYSIS.md`` (why a target is missed) is appended verbatim.

Times are wall-clock (``time.perf_counter``), in seconds unless a unit says otherwise; a
"step" is one inner step of the closed loop (1 ms of simulated time: one inner controller
update, one RK4 plant step, plus a tenth of an outer update and of a log row).
"""

from __future__ import annotations

import argparse
import datetime as dt
import importlib.util
import math
import os
import platform
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np
from numpy.typing import NDArray

import uamkit

ROOT = Path(__file__).resolve().parents[1]
HERE = Path(__file__).resolve().parent
FloatArray = NDArray[np.float64]

PAPER_SCENARIOS = ("paper-position", "paper-attitude-s1", "paper-attitude-s2")
AGREEMENT_TOL = 1e-6
AGREEMENT_COLUMNS = ("x", "v", "euler", "thrust")
INNER_DT = 0.001
OUTER_DT = 0.01

# Targets from the issue.
TARGET_SCENARIO_MS = 25.0
TARGET_STEP_US = 0.5
TARGET_NUMPY_RATIO = 500.0
TARGET_FMU_RATIO = 1.2
TARGET_BATCH_SPEEDUP = 1.8
TARGET_FLOOR_RATIO = 2.0
TARGET_CAMPAIGN_SPEEDUP = 5.0
TARGET_MUJOCO_RATIO = 0.2
CAMPAIGN_DURATION = 5.0

ANCHORS = (
    "std-only Rust RK4 of a bare 12-state quadrotor: 0.15–0.3 µs/step",
    "NumPy RK4 of a bare quadrotor with PD: ~150 µs/step",
    "RotorPy 3.0.0: ~460 steps/s at 100 Hz",
    "fmpy + trivial C FMU: ~7 µs/step (FMI 2), 8.6 µs/step (FMI 3)",
    "Python-exported FMU (pythonfmu-style): ~14.6 µs/step",
)


def load_numpy_uam() -> ModuleType:
    """Imports ``benchmarks/numpy_uam.py`` by path (the folder is not a package)."""
    name = "numpy_uam"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, HERE / "numpy_uam.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


def timed(fn: Callable[[], Any], repeats: int, warmup: int = 1) -> list[float]:
    """Wall-clock seconds of ``repeats`` calls of ``fn`` after ``warmup`` untimed calls."""
    for _ in range(warmup):
        fn()
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


# --- machine ------------------------------------------------------------------------


def _read(path: str) -> str:
    try:
        return Path(path).read_text()
    except OSError:
        return ""


def _cmd(args: Sequence[str]) -> str:
    try:
        res = subprocess.run(list(args), capture_output=True, text=True, cwd=ROOT, timeout=20)
    except (OSError, subprocess.TimeoutExpired):
        return ""
    return res.stdout.strip() if res.returncode == 0 else ""


def _cores(fields: dict[str, str]) -> str:
    try:
        phys = int(fields["cpu cores"])
        tpc = int(fields["siblings"]) // phys
    except (KeyError, ValueError, ZeroDivisionError):
        return f"{os.cpu_count()} logical"
    return f"{os.cpu_count()} logical, {phys} physical per socket, {tpc} thread(s) per core"


def machine_info() -> dict[str, str]:
    """CPU model, logical cores, memory, OS, Python/NumPy/SciPy/fmpy/rustc versions, commit."""
    fields: dict[str, str] = {}
    for line in _read("/proc/cpuinfo").splitlines():
        key, _, value = line.partition(":")
        fields.setdefault(key.strip(), value.strip())
    cpu = fields.get("model name", "unknown")
    if "cpu MHz" in fields:
        cpu += f", {float(fields['cpu MHz']):.0f} MHz"
    if "hypervisor" in fields.get("flags", "").split():
        cpu += " (virtual machine)"
    mem = "unknown"
    for line in _read("/proc/meminfo").splitlines():
        if line.startswith("MemTotal"):
            mem = f"{int(line.split()[1]) / 1024**2:.1f} GiB"
            break
    info = {
        "CPU": cpu,
        "cores": _cores(fields),
        "memory": mem,
        "OS": f"{platform.system()} {platform.release()} ({platform.machine()})",
        "Python": platform.python_version(),
        "NumPy": np.__version__,
        "uamkit": uamkit.__version__,
    }
    for mod, label in (("scipy", "SciPy"), ("fmpy", "fmpy"), ("mujoco", "MuJoCo")):
        try:
            info[label] = str(importlib.import_module(mod).__version__)
        except ImportError:
            info[label] = "not installed"
    info["rustc"] = _cmd(["rustc", "--version"]) or "unknown"
    commit = _cmd(["git", "rev-parse", "--short", "HEAD"])
    dirty = _cmd(["git", "status", "--porcelain", "--untracked-files=no"])
    info["commit"] = (commit + (" (with uncommitted changes)" if dirty else "")) or "unknown"
    load = _read("/proc/loadavg").split()
    if load:
        info["load average at start (1/5/15 min)"] = " ".join(load[:3])
    return info


# --- (a) uamkit.simulate ---------------------------------------------------------------


@dataclass
class Figure:
    """One measured row of the table."""

    name: str
    seconds: float
    steps: int
    note: str = ""
    samples: list[float] = field(default_factory=list)
    # CPU seconds of the calling thread per sample (time.thread_time), where measured.
    cpu_samples: list[float] = field(default_factory=list)

    @property
    def per_step_us(self) -> float:
        return self.seconds / self.steps * 1e6


def bench_simulate(repeats: int) -> dict[str, Figure]:
    out = {}
    for name in PAPER_SCENARIOS:
        sc = uamkit.load_scenario(name)
        steps = round(sc.duration / INNER_DT)

        uamkit.simulate(sc)
        samples: list[float] = []
        cpu: list[float] = []
        for _ in range(repeats):
            c0, t0 = time.thread_time(), time.perf_counter()
            uamkit.simulate(sc)
            samples.append(time.perf_counter() - t0)
            cpu.append(time.thread_time() - c0)
        out[name] = Figure(
            f"uamkit.simulate {name}",
            statistics.median(samples),
            steps,
            samples=samples,
            cpu_samples=cpu,
        )
    return out


# --- (b) NumPy --------------------------------------------------------------------------


def check_agreement(nu: ModuleType) -> dict[str, float]:
    """Max |numpy - uamkit| per column over a 1 s run; exits loudly beyond the tolerance."""
    ref = nu.simulate(1.0)
    res = uamkit.simulate("paper-attitude-s1", duration=1.0)
    diffs = {}
    for col in AGREEMENT_COLUMNS:
        a = np.asarray(getattr(ref, col))
        b = np.asarray(getattr(res, col))
        if a.shape != b.shape:
            sys.exit(f"NumPy reference disagrees with uamkit: {col} shape {a.shape} vs {b.shape}")
        diffs[col] = float(np.max(np.abs(a - b)))
    worst = max(diffs, key=lambda c: diffs[c])
    if not diffs[worst] <= AGREEMENT_TOL:
        sys.exit(
            "NumPy reference disagrees with uamkit on the 1 s paper-attitude-s1 run: "
            f"max |{worst} difference| = {diffs[worst]:.3e} > {AGREEMENT_TOL:.0e} "
            f"(all: {', '.join(f'{c} {d:.3e}' for c, d in diffs.items())})"
        )
    return diffs


def bench_numpy(nu: ModuleType, duration: float, repeats: int) -> Figure:
    steps = round(duration / INNER_DT)
    samples = timed(lambda: nu.simulate(duration), repeats, warmup=0)
    return Figure(
        "NumPy reference (numpy_uam.py)",
        statistics.median(samples),
        steps,
        note=f"paper-attitude-s1, {duration:g} s simulated",
        samples=samples,
    )


# --- (c) SciPy solve_ivp ------------------------------------------------------------------


def simulate_solve_ivp(
    nu: ModuleType, duration: float, rtol: float, atol: float
) -> tuple[FloatArray, int]:
    """The NumPy closed loop with each 1 ms plant step integrated by ``solve_ivp`` (RK45).

    Same plant right-hand side, controller and loop order as ``numpy_uam.simulate``; the
    control ``(f, τ)`` is held over each inner step and the quaternion renormalised after.
    Returns the 100 Hz log of ``x`` (m, W) and the number of right-hand-side evaluations.
    """
    from scipy.integrate import solve_ivp

    n_inner = round(OUTER_DT / INNER_DT)
    n_outer = round(duration / OUTER_DT)
    plant = nu.ThroughCogPlant()
    ctrl = nu.ProposedController()
    x_log = np.empty((n_outer + 1, 3))
    y = np.zeros(13)
    y[6] = 1.0
    nfev = 0
    for k in range(n_outer + 1):
        t_k = k * OUTER_DT
        thrust, _att = ctrl.outer(y[0:3], y[3:6], nu.paper_reference(t_k), 0.0, OUTER_DT)
        x_log[k] = y[0:3]
        if k == n_outer:
            break
        for j in range(n_inner):
            n = k * n_inner + j
            t_a = t_k if j == 0 else n * INNER_DT
            t_b = (n + 1) * INNER_DT
            tau = ctrl.inner(nu.euler_from_quat(y[6:10]), y[10:13], INNER_DT)
            sol = solve_ivp(
                plant.derivative,
                (t_a, t_b),
                y,
                method="RK45",
                rtol=rtol,
                atol=atol,
                args=(thrust, tau),
            )
            if not sol.success:
                raise RuntimeError(f"solve_ivp failed at t = {t_a}: {sol.message}")
            nfev += int(sol.nfev)
            y = sol.y[:, -1].copy()
            y[6:10] /= math.sqrt(float(y[6:10] @ y[6:10]))
    return x_log, nfev


def bench_solve_ivp(
    nu: ModuleType, duration: float, repeats: int, rtol: float = 1e-8, atol: float = 1e-10
) -> tuple[Figure, float]:
    import scipy.integrate  # noqa: F401 - import outside the timed runs

    steps = round(duration / INNER_DT)
    samples = timed(lambda: simulate_solve_ivp(nu, duration, rtol, atol), repeats, warmup=0)
    x, nfev = simulate_solve_ivp(nu, duration, rtol, atol)
    res = uamkit.simulate("paper-attitude-s1", duration=duration)
    diff = float(np.max(np.abs(x - res.x)))
    fig = Figure(
        "SciPy solve_ivp RK45 per inner step",
        statistics.median(samples),
        steps,
        note=f"rtol {rtol:g}, atol {atol:g}, {duration:g} s simulated, "
        f"{nfev / steps:.1f} RHS evaluations per step",
        samples=samples,
    )
    return fig, diff


# --- (d) FMU -----------------------------------------------------------------------------


@dataclass
class FmuResult:
    """Per-step costs (µs) of one FMI version; ``trivial_us`` is None with ``trivial_skip``
    saying why when the trivial FMU could not be built."""

    version: int
    plant_us: float
    loop_us: float
    x_diff: float
    trivial_us: float | None
    trivial_io: tuple[int, int]
    trivial_skip: str = ""
    breakdown_us: dict[str, float] = field(default_factory=dict)

    @property
    def ratio(self) -> float | None:
        return None if self.trivial_us is None else self.plant_us / self.trivial_us


class _FmuHandle:
    """Instantiates an FMU with fmpy and exposes set/step/get of Float64 variables."""

    def __init__(self, path: Path, version: int, name: str) -> None:
        from fmpy import extract, read_model_description

        self.md = read_model_description(str(path))
        self.dir = extract(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.inputs = [v.valueReference for v in self.md.modelVariables if v.causality == "input"]
        self.outputs = [
            v.valueReference
            for v in self.md.modelVariables
            if v.causality == "output" and v.type in ("Real", "Float64")
        ]
        ident = self.md.coSimulation.modelIdentifier
        if version == 2:
            from fmpy.fmi2 import FMU2Slave

            fmu: Any = FMU2Slave(
                guid=self.md.guid, unzipDirectory=self.dir, modelIdentifier=ident, instanceName=name
            )
            fmu.instantiate()
            fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()
            fmu.exitInitializationMode()
            self.set: Callable[[list[int], list[float]], Any] = fmu.setReal
            self.get: Callable[[list[int]], Any] = fmu.getReal
        else:
            from fmpy.fmi3 import FMU3Slave

            fmu = FMU3Slave(
                guid=self.md.guid, unzipDirectory=self.dir, modelIdentifier=ident, instanceName=name
            )
            fmu.instantiate()
            fmu.enterInitializationMode(startTime=0.0)
            fmu.exitInitializationMode()
            self.set = fmu.setFloat64
            self.get = fmu.getFloat64
        self.fmu = fmu
        self.do_step: Callable[[float, float], Any] = fmu.doStep

    def close(self) -> None:
        import shutil

        self.fmu.terminate()
        self.fmu.freeInstance()
        shutil.rmtree(self.dir, ignore_errors=True)

    def refs(self, names: Sequence[str]) -> list[int]:
        missing = [n for n in names if n not in self.vr]
        if missing:
            raise KeyError(f"FMU has no variables {missing}")
        return [self.vr[n] for n in names]


def _cycle(refs: list[int], n: int) -> list[int]:
    if not refs:
        raise ValueError("the FMU declares no Float64 variables of that causality")
    return [refs[i % len(refs)] for i in range(n)]


CHUNK = 50
"""Steps per chunk: FMU per-step costs are chunk means, summarised by the median chunk,
which ignores the occasional multi-millisecond stall of the virtual machine."""


def _chunk_means(step_times: FloatArray) -> FloatArray:
    n = len(step_times) // CHUNK * CHUNK
    means: FloatArray = step_times[:n].reshape(-1, CHUNK).mean(axis=1)
    return means


def _fmu_plant_loop(
    fmu: _FmuHandle, nu: ModuleType, duration: float
) -> tuple[FloatArray, float, FloatArray]:
    """Closed loop: the NumPy Proposed controller steps the plant FMU at 1 kHz.

    Returns (seconds in FMU calls of every step, seconds per step of the whole loop,
    x log at 100 Hz (m)).
    """
    u_ref = fmu.refs(["f", "tau[1]", "tau[2]", "tau[3]"])
    y_ref = fmu.refs([f"{b}[{i}]" for b in ("X", "V", "euler", "omega") for i in (1, 2, 3)])
    fmu.set(fmu.refs([f"F_ext[{i}]" for i in (1, 2, 3)]), list(map(float, nu.F_EXT)))
    fmu.set(fmu.refs([f"tau_ext[{i}]" for i in (1, 2, 3)]), list(map(float, nu.TAU_EXT)))
    ctrl = nu.ProposedController()
    n_inner = round(OUTER_DT / INNER_DT)
    n_outer = round(duration / OUTER_DT)
    x_log = np.empty((n_outer + 1, 3))
    step_times = np.empty(n_outer * n_inner)
    out = np.asarray(fmu.get(y_ref), dtype=np.float64)
    clock = time.perf_counter
    t_start = clock()
    for k in range(n_outer + 1):
        t_k = k * OUTER_DT
        thrust, _att = ctrl.outer(out[0:3], out[3:6], nu.paper_reference(t_k), 0.0, OUTER_DT)
        x_log[k] = out[0:3]
        if k == n_outer:
            break
        for j in range(n_inner):
            n = k * n_inner + j
            tau = ctrl.inner(out[6:9], out[9:12], INNER_DT)
            u = [thrust, float(tau[0]), float(tau[1]), float(tau[2])]
            t0 = clock()
            fmu.set(u_ref, u)
            fmu.do_step(n * INNER_DT, INNER_DT)
            vals = fmu.get(y_ref)
            step_times[n] = clock() - t0
            out = np.asarray(vals, dtype=np.float64)
    total = clock() - t_start
    return step_times, total / len(step_times), x_log


def _fmu_breakdown(fmu: _FmuHandle, steps: int) -> dict[str, float]:
    """µs per call of each part of the plant FMU step, timed separately (open loop, hover).

    ``set`` (4 inputs), ``doStep`` (1 ms: one internal RK4 step) and ``get`` (12 outputs),
    each looped ``steps`` times; the plant is held in hover (``f = M g``, ``τ = 0``).
    """
    u_ref = fmu.refs(["f", "tau[1]", "tau[2]", "tau[3]"])
    y_ref = fmu.refs([f"{b}[{i}]" for b in ("X", "V", "euler", "omega") for i in (1, 2, 3)])
    u = [2.9 * 9.81, 0.0, 0.0, 0.0]
    clock = time.perf_counter
    t0 = clock()
    for _ in range(steps):
        fmu.set(u_ref, u)
    t_set = clock() - t0
    t0 = clock()
    for n in range(steps):
        fmu.do_step(n * INNER_DT, INNER_DT)
    t_step = clock() - t0
    t0 = clock()
    for _ in range(steps):
        fmu.get(y_ref)
    t_get = clock() - t0
    return {"set": t_set / steps * 1e6, "doStep": t_step / steps * 1e6, "get": t_get / steps * 1e6}


def _fmu_trivial_loop(fmu: _FmuHandle, nu: ModuleType, steps: int) -> FloatArray:
    """The same call pattern on the trivial FMU: set 4 inputs, doStep, get 12 outputs.

    The NumPy controller still runs between the calls (untimed, on a fixed state), so
    that both loops see the same interpreter and cache traffic around the FMU calls.
    Returns the seconds in FMU calls of every step.
    """
    u_ref = _cycle(fmu.inputs, 4)
    y_ref = _cycle(fmu.outputs, 12)
    ctrl = nu.ProposedController()
    ctrl.outer(np.zeros(3), np.zeros(3), nu.paper_reference(0.0), 0.0, OUTER_DT)
    euler, omega = np.zeros(3), np.zeros(3)
    clock = time.perf_counter
    step_times = np.empty(steps)
    for n in range(steps):
        tau = ctrl.inner(euler, omega, INNER_DT)
        u = [1.0, float(tau[0]), float(tau[1]), float(tau[2])]
        t0 = clock()
        fmu.set(u_ref, u)
        fmu.do_step(n * INNER_DT, INNER_DT)
        vals = fmu.get(y_ref)
        step_times[n] = clock() - t0
        del vals
    return step_times


def bench_fmu(nu: ModuleType, duration: float, repeats: int) -> list[FmuResult] | str:
    """FMI 2 and FMI 3 results, or the reason the benchmark was skipped."""
    try:
        from uamkit import fmu as ufmu
    except ImportError as exc:
        return f"uamkit.fmu is not importable ({exc})"
    try:
        import fmpy  # noqa: F401
    except ImportError as exc:
        return f"fmpy is not installed ({exc})"
    results = []
    ref = uamkit.simulate("paper-attitude-s1", duration=duration)
    with tempfile.TemporaryDirectory(prefix="uamkit-fmu-bench-") as tmp:
        for version in (2, 3):
            out_dir = Path(tmp) / f"fmi{version}"
            try:
                plant_path = Path(ufmu.build_fmu(version, "plant", out_dir))
            except Exception as exc:  # noqa: BLE001 - report any build failure as a skip
                return f"uamkit.fmu.build_fmu({version}, 'plant', ...) failed: {exc!r}"
            triv_path: Path | None = None
            triv_skip = ""
            try:
                triv_path = Path(ufmu.build_fmu(version, "trivial", out_dir))
            except Exception as exc:  # noqa: BLE001 - measure the plant anyway
                triv_skip = f"uamkit.fmu.build_fmu({version}, 'trivial', ...) failed: {exc}"
            plant_s: list[FloatArray] = []
            loop_s: list[float] = []
            triv_s: list[FloatArray] = []
            x_diff = math.nan
            io = (0, 0)
            try:
                for _ in range(repeats):
                    h = _FmuHandle(plant_path, version, "plant")
                    try:
                        p, lp, x = _fmu_plant_loop(h, nu, duration)
                    finally:
                        h.close()
                    plant_s.append(_chunk_means(p))
                    loop_s.append(lp)
                    x_diff = float(np.max(np.abs(x - ref.x)))
                    if triv_path is None:
                        continue
                    t = _FmuHandle(triv_path, version, "trivial")
                    try:
                        io = (len(t.inputs), len(t.outputs))
                        tr = _fmu_trivial_loop(t, nu, round(duration / INNER_DT))
                        triv_s.append(_chunk_means(tr))
                    finally:
                        t.close()
                h = _FmuHandle(plant_path, version, "plant")
                try:
                    breakdown = _fmu_breakdown(h, round(duration / INNER_DT))
                finally:
                    h.close()
            except Exception as exc:  # noqa: BLE001 - report, keep the other benchmarks
                return f"FMI {version} co-simulation failed: {exc!r}"
            results.append(
                FmuResult(
                    version,
                    float(np.median(np.concatenate(plant_s))) * 1e6,
                    statistics.median(loop_s) * 1e6,
                    x_diff,
                    float(np.median(np.concatenate(triv_s))) * 1e6 if triv_s else None,
                    io,
                    triv_skip,
                    breakdown,
                )
            )
    return results


# --- (e) run_batch -----------------------------------------------------------------------


def bench_batch(n: int, duration: float, repeats: int) -> dict[int, Figure]:
    """``run_batch`` of ``n`` copies of paper-attitude-s1 cut to ``duration`` s, with 1 and
    2 workers; the two settings alternate run by run so that drifting machine load hits
    both alike (one untimed warm-up each)."""
    sc = uamkit.load_scenario("paper-attitude-s1").with_override("duration", repr(duration))
    scs = [sc] * n
    steps = n * round(duration / INNER_DT)
    samples: dict[int, list[float]] = {1: [], 2: []}
    for w in (1, 2):
        uamkit.run_batch(scs, workers=w)
    for _ in range(repeats):
        for w in (1, 2):
            t0 = time.perf_counter()
            uamkit.run_batch(scs, workers=w)
            samples[w].append(time.perf_counter() - t0)
    return {
        w: Figure(
            f"uamkit.run_batch, {w} worker{'s' if w > 1 else ''}",
            statistics.median(samples[w]),
            steps,
            note=f"{n} × paper-attitude-s1 shortened to {duration:g} s",
            samples=samples[w],
        )
        for w in (1, 2)
    }


# --- (f) the floor -------------------------------------------------------------------------


@dataclass
class Floor:
    """The floor program's figures: median and fastest ns per step over its repeats."""

    ns_median: float
    ns_min: float
    cpu_ns_mean: float | None
    repeats: int
    steps: int
    dt: float
    rustc: str


def bench_floor(repeats: int) -> Floor | str:
    """Compiles ``benchmarks/floor/main.rs`` with ``rustc -C opt-level=3`` into a temporary
    directory and runs it; checks that its PD loop reached the target (so the figure is of
    a working closed loop). Returns the reason as a string if ``rustc`` is missing."""
    import json

    src = HERE / "floor" / "main.rs"
    with tempfile.TemporaryDirectory() as tmp:
        exe = Path(tmp) / "floor"
        cmd = ["rustc", "-C", "opt-level=3", "-C", "codegen-units=1", str(src), "-o", str(exe)]
        try:
            subprocess.run(cmd, check=True, capture_output=True, text=True, timeout=300)
        except (OSError, subprocess.CalledProcessError, subprocess.TimeoutExpired) as exc:
            return f"could not build the floor ({' '.join(cmd)}): {exc}"
        out = subprocess.run(
            [str(exe), str(repeats)], check=True, capture_output=True, text=True, timeout=600
        )
    data = json.loads(out.stdout)
    final = data["final_state"]
    target = (1.0, -0.5, 2.0)
    if max(abs(final[i] - target[i]) for i in range(3)) > 1e-6:
        raise RuntimeError(f"the floor's PD loop did not reach {target}: {final[:3]}")
    return Floor(
        float(data["ns_per_step_median"]),
        float(data["ns_per_step_min"]),
        None if data["cpu_ns_per_step_mean"] is None else float(data["cpu_ns_per_step_mean"]),
        int(data["repeats"]),
        int(data["steps"]),
        float(data["dt"]),
        _cmd(["rustc", "--version"]),
    )


# --- (g) campaign --------------------------------------------------------------------------


def campaign_scenarios(n: int, duration: float, seed: int = 14) -> list[uamkit.Scenario]:
    """``n`` samples of paper-attitude-s1 cut to ``duration`` s: payload mass uniform in
    [0.5, 1.5] kg, each component of the constant ``F_ext`` uniform in [-1, 1] N and of
    ``tau_ext`` in [-0.3, 0.3] N·m (the arm is not varied)."""
    rng = np.random.default_rng(seed)
    base = uamkit.load_scenario("paper-attitude-s1").with_override("duration", repr(duration))
    out = []
    for _ in range(n):
        items = [("payload.mass", repr(float(rng.uniform(0.5, 1.5))))]
        for i, f in enumerate(rng.uniform(-1.0, 1.0, 3)):
            items.append((f"disturbance.force.value[{i}]", repr(float(f))))
        for i, tq in enumerate(rng.uniform(-0.3, 0.3, 3)):
            items.append((f"disturbance.torque.value[{i}]", repr(float(tq))))
        out.append(base.with_overrides(None, items))
    return out


@dataclass
class Campaign:
    """One campaign measurement: the same scenarios as single runs and as batches."""

    n: int
    duration: float
    single: list[float]
    batch: dict[int, list[float]]
    max_diff: float
    # CPU seconds of the whole process (all threads) per repetition, same keys.
    single_cpu: list[float] = field(default_factory=list)
    batch_cpu: dict[int, list[float]] = field(default_factory=dict)

    @property
    def work_ratio(self) -> float:
        """CPU of the single runs over CPU of the 2-worker batch: the work sharing saves,
        whatever the other processes on the machine do."""
        return statistics.median(self.single_cpu) / statistics.median(self.batch_cpu[2])

    @property
    def speedup(self) -> float:
        return statistics.median(self.single) / statistics.median(self.batch[2])


def bench_campaign(n: int, duration: float, repeats: int) -> Campaign:
    """``n`` samples (:func:`campaign_scenarios`) as ``n`` sequential ``uamkit.simulate``
    calls and as one ``uamkit.run_batch`` with 1 and with 2 workers, alternating (one
    untimed warm-up each); also checks that both give the same ``x`` for every sample."""
    scs = campaign_scenarios(n, duration)
    single: list[float] = []
    batch: dict[int, list[float]] = {1: [], 2: []}
    ones = [uamkit.simulate(sc) for sc in scs]
    many = uamkit.run_batch(scs, workers=2)
    max_diff = max(float(np.max(np.abs(a.x - b.x))) for a, b in zip(ones, many, strict=True))
    del ones, many
    uamkit.run_batch(scs, workers=1)
    single_cpu: list[float] = []
    batch_cpu: dict[int, list[float]] = {1: [], 2: []}
    for _ in range(repeats):
        c0, t0 = time.process_time(), time.perf_counter()
        for sc in scs:
            uamkit.simulate(sc)
        single.append(time.perf_counter() - t0)
        single_cpu.append(time.process_time() - c0)
        for w in (1, 2):
            c0, t0 = time.process_time(), time.perf_counter()
            uamkit.run_batch(scs, workers=w)
            batch[w].append(time.perf_counter() - t0)
            batch_cpu[w].append(time.process_time() - c0)
    return Campaign(n, duration, single, batch, max_diff, single_cpu, batch_cpu)


# --- (h) Python hook and log memory --------------------------------------------------------


class _DoNothing:
    """A Python controller that returns constants: hover thrust, level attitude, no torque."""

    def __init__(self, thrust: float) -> None:
        self.thrust = thrust
        self.zero = np.zeros(3)

    def outer(self, t: float, state: Any, ref: Any, dt: float) -> tuple[float, FloatArray]:
        return self.thrust, self.zero

    def inner(self, t: float, state: Any, dt: float) -> FloatArray:
        return self.zero


def bench_python_hook(duration: float, repeats: int) -> tuple[float, float, float]:
    """(native µs/step, do-nothing Python controller µs/step, overhead µs/step) on
    ``hover`` for ``duration`` s, medians of alternating runs."""
    sc = uamkit.load_scenario("hover").with_override("duration", repr(duration))
    mass = float(uamkit.simulate(sc).mass[0])
    ctrl = _DoNothing(mass * 9.81)
    steps = round(duration / INNER_DT)
    native: list[float] = []
    python: list[float] = []
    uamkit.simulate(sc, ctrl)
    for _ in range(repeats):
        t0 = time.perf_counter()
        uamkit.simulate(sc)
        native.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        uamkit.simulate(sc, ctrl)
        python.append(time.perf_counter() - t0)
    n_us = statistics.median(native) / steps * 1e6
    p_us = statistics.median(python) / steps * 1e6
    return n_us, p_us, p_us - n_us


def log_memory(duration: float) -> tuple[float, int]:
    """(bytes of the result's NumPy columns per simulated second, floats per row) of a
    ``duration``-s run of paper-attitude-s1 at the default 100 Hz log rate."""
    res = uamkit.simulate("paper-attitude-s1", duration=duration)
    names = [c["name"] for c in uamkit.columns()]
    total = sum(np.asarray(getattr(res, n)).nbytes for n in names)
    width = sum(int(c["width"]) for c in uamkit.columns())
    return total / duration, width


# --- report --------------------------------------------------------------------------------


def _status(ok: bool | None) -> str:
    return "not measured" if ok is None else ("achieved" if ok else "missed")


def _fmt_s(s: float) -> str:
    if s >= 1.0:
        return f"{s:.3f} s"
    return f"{s * 1e3:.2f} ms"


def _fmt_us(us: float) -> str:
    return f"{us:.3f} µs" if us < 10 else f"{us:.1f} µs"


def _cpu_seconds() -> tuple[float, float, float]:
    """(wall clock s, busy CPU-s of the whole machine from /proc/stat, CPU-s of this
    process and its children) — their differences show how much CPU other processes took."""
    import resource

    busy = math.nan
    line = _read("/proc/stat").partition("\n")[0].split()
    if line and line[0] == "cpu":
        ticks = [int(x) for x in line[1:]]
        # user nice system idle iowait irq softirq steal ...: busy = all but idle, iowait
        busy = (sum(ticks[:8]) - ticks[3] - ticks[4]) / os.sysconf("SC_CLK_TCK")
    own = 0.0
    for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN):
        r = resource.getrusage(who)
        own += r.ru_utime + r.ru_stime
    return time.perf_counter(), busy, own


_CPU_AT_START: list[tuple[float, float, float]] = []


def _interference() -> tuple[float, float]:
    """(CPU-s used by other processes since the start, as a fraction of one core)."""
    w0, b0, o0 = _CPU_AT_START[0]
    w1, b1, o1 = _cpu_seconds()
    others = max(0.0, (b1 - b0) - (o1 - o0))
    return others, others / max(w1 - w0, 1e-9)


def _busy_warning() -> str:
    """A warning when other processes took noticeable CPU during the run."""
    others, frac = _interference()
    if not frac > 0.05:
        return ""
    return (
        f"other processes used {others:.1f} CPU-s during this run ({frac:.0%} of one core "
        f"on average, {os.cpu_count()} cores); they inflate the times and deflate the "
        "2-worker speed-up. Rerun on an idle machine for reference figures."
    )


def bench_actuated_or_reason(duration: float, repeats: int) -> Any:
    """Section (i) (``benchmarks/actuated.py``), or why it cannot run here."""
    try:
        import mujoco  # noqa: F401
    except ImportError as e:
        return f"MuJoCo is not installed ({e}; `pip install '.[bench]'`)"
    sys.path.insert(0, str(HERE))
    import actuated

    return actuated.bench_actuated(duration, repeats)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats, shorter runs")
    ap.add_argument(
        "--output", type=Path, default=ROOT / "BENCHMARKS.md", help="Markdown report path"
    )
    ap.add_argument("--no-write", action="store_true", help="print only")
    args = ap.parse_args(argv)
    quick: bool = args.quick
    reps = 2 if quick else 9
    command = "python " + " ".join(
        shlex.quote(a) for a in [os.path.relpath(__file__, ROOT), *(argv or sys.argv[1:])]
    )
    started = dt.datetime.now(dt.timezone.utc)
    _CPU_AT_START.append(_cpu_seconds())
    info = machine_info()
    nu = load_numpy_uam()

    print("(b) NumPy reference: agreement with uamkit on 1 s of paper-attitude-s1 ...")
    diffs = check_agreement(nu)
    print("    max |difference|: " + ", ".join(f"{c} {d:.2e}" for c, d in diffs.items()))
    print("(a) uamkit.simulate of the paper scenarios ...")
    sims = bench_simulate(reps)
    s1 = sims["paper-attitude-s1"]
    print("(b) NumPy reference timing ...")
    np_fig = bench_numpy(nu, 1.0 if quick else 2.0, 1 if quick else 3)
    print("(c) SciPy solve_ivp ...")
    ivp_fig, ivp_diff = bench_solve_ivp(nu, 0.05 if quick else 0.2, 1 if quick else 3)
    print("(d) FMU co-simulation under fmpy ...")
    fmu = bench_fmu(nu, 0.5 if quick else 1.0, 1 if quick else 9)
    if isinstance(fmu, str):
        print(f"FMU benchmark skipped: {fmu}")
    print("(e) uamkit.run_batch ...")
    batch = bench_batch(200, 5.0, 2 if quick else 7)
    speedup = batch[1].seconds / batch[2].seconds
    print("(f) the floor: std-only Rust RK4 of a bare quadrotor with PD ...")
    floor = bench_floor(51 if quick else 401)
    if isinstance(floor, str):
        print(f"floor skipped: {floor}")
    print("(g) campaign: 1 000 samples as single runs and as one run_batch ...")
    camp = bench_campaign(200 if quick else 1000, CAMPAIGN_DURATION, 1 if quick else 3)
    print("(h) Python-controller hook and log memory ...")
    hook = bench_python_hook(1.0 if quick else 2.0, 3 if quick else 7)
    log_bytes, log_width = log_memory(10.0)
    print("(i) the actuated arm: uamkit against MuJoCo ...")
    act = bench_actuated_or_reason(5.0 if quick else 20.0, 3 if quick else 9)
    if isinstance(act, str):
        print(f"actuated benchmark skipped: {act}")

    np_ratio = np_fig.per_step_us / s1.per_step_us
    ivp_ratio = ivp_fig.per_step_us / s1.per_step_us

    rows: list[tuple[str, str, str, str]] = []  # what, time, per step, ratio/notes
    for f in sims.values():
        rows.append((f.name, _fmt_s(f.seconds), _fmt_us(f.per_step_us), f"{f.steps:,} inner steps"))
    rows.append(
        (
            np_fig.name,
            _fmt_s(np_fig.seconds),
            _fmt_us(np_fig.per_step_us),
            f"{np_ratio:,.0f}× uamkit per step ({np_fig.note})",
        )
    )
    rows.append(
        (
            ivp_fig.name,
            _fmt_s(ivp_fig.seconds),
            _fmt_us(ivp_fig.per_step_us),
            f"{ivp_ratio:,.0f}× uamkit per step ({ivp_fig.note})",
        )
    )
    if isinstance(fmu, list):
        for r in fmu:
            ratio = r.ratio
            rows.append(
                (
                    f"fmpy + plant FMU, FMI {r.version} (set 4, doStep, get 12)",
                    "—",
                    _fmt_us(r.plant_us),
                    (f"{ratio:.2f}× trivial FMU; " if ratio is not None else "")
                    + f"whole loop with the Python controller {_fmt_us(r.loop_us)}/step; "
                    + "separately: "
                    + ", ".join(f"{k} {_fmt_us(v)}" for k, v in r.breakdown_us.items()),
                )
            )
            if r.trivial_us is not None:
                rows.append(
                    (
                        f"fmpy + trivial FMU, FMI {r.version} (same calls)",
                        "—",
                        _fmt_us(r.trivial_us),
                        f"trivial FMU has {r.trivial_io[0]} inputs / {r.trivial_io[1]} outputs",
                    )
                )
            else:
                print(f"FMU benchmark (trivial FMU, FMI {r.version}) skipped: {r.trivial_skip}")
    for w, f in batch.items():
        rows.append(
            (
                f.name,
                _fmt_s(f.seconds),
                _fmt_us(f.per_step_us),
                f.note + (f"; {speedup:.2f}× faster than 1 worker" if w == 2 else ""),
            )
        )

    camp_steps = camp.n * round(camp.duration / INNER_DT)
    camp_single = statistics.median(camp.single)
    rows.append(
        (
            f"{camp.n:,} single runs (uamkit.simulate, one after another)",
            _fmt_s(camp_single),
            _fmt_us(camp_single / camp_steps * 1e6),
            f"paper-attitude-s1 shortened to {camp.duration:g} s, payload mass and "
            "disturbance sampled",
        )
    )
    for w in (1, 2):
        t_batch = statistics.median(camp.batch[w])
        rows.append(
            (
                f"campaign: uamkit.run_batch of the same {camp.n:,}, {w} worker"
                + ("s" if w > 1 else ""),
                _fmt_s(t_batch),
                _fmt_us(t_batch / camp_steps * 1e6),
                f"{camp_single / t_batch:.2f}× faster than the single runs; same `x` as the single "
                f"runs to {camp.max_diff:.1e} m",
            )
        )
    floor_ratio: float | None = None
    floor_ratio_fastest: float | None = None
    floor_ratio_cpu: float | None = None
    if isinstance(floor, Floor):
        floor_ratio = s1.per_step_us * 1e3 / floor.ns_median
        # Fastest against fastest: the least disturbed runs of both (a loaded machine
        # preempts the 50 ms scenario runs more often than the 0.5 ms floor runs).
        floor_ratio_fastest = min(s1.samples) / s1.steps * 1e9 / floor.ns_min
        if floor.cpu_ns_mean and s1.cpu_samples:
            # CPU time against CPU time: not inflated by time slices of other processes.
            floor_ratio_cpu = statistics.median(s1.cpu_samples) / s1.steps * 1e9 / floor.cpu_ns_mean
        rows.append(
            (
                "floor: std-only Rust RK4, bare 12-state quadrotor + PD",
                "—",
                _fmt_us(floor.ns_median / 1e3),
                f"{floor.steps:,} steps at {floor.dt:g} s, median of {floor.repeats} runs "
                f"(fastest {_fmt_us(floor.ns_min / 1e3)}); uamkit paper-attitude-s1 step = "
                f"{floor_ratio:.2f}× this",
            )
        )
    rows.append(
        (
            "Python controller hook (do-nothing Python controller, hover)",
            "—",
            _fmt_us(hook[2]),
            f"overhead per inner step: {_fmt_us(hook[1])} with the Python controller vs "
            f"{_fmt_us(hook[0])} native",
        )
    )
    rows.append(
        (
            "log memory",
            "—",
            "—",
            f"{log_bytes / 1024:.1f} KiB per simulated second ({log_width} floats per row "
            "at 100 Hz, NumPy columns of the result)",
        )
    )

    if not isinstance(act, str):
        rows.append(
            (
                f"uamkit.simulate {act.scenario} (torque-actuated arm)",
                "—",
                _fmt_us(act.uamkit_us),
                f"whole inner step (physics, both flight loops, the arm controller, the log); "
                f"{act.steps:,} inner steps, fastest {_fmt_us(min(act.uamkit_samples))}; "
                f"{act.uamkit_us / s1.per_step_us:.2f}× the prescribed paper-attitude-s1 step",
            )
        )
        rows.append(
            (
                "MuJoCo RK4 of the same UAM, physics only (rollout, C loop)",
                "—",
                _fmt_us(act.mujoco_rollout_us),
                f"MuJoCo {act.mujoco_version}, 1 kHz, controls held; uamkit's whole step = "
                f"{act.ratio:.3f}× this; `mj_step` from a Python loop "
                f"{_fmt_us(act.mujoco_python_us)}",
            )
        )

    targets: list[tuple[str, str, str]] = []
    if floor_ratio is not None and floor_ratio_fastest is not None and isinstance(floor, Floor):
        targets.append(
            (
                f"inner step ≤ {TARGET_FLOOR_RATIO:g}× the bare-quadrotor floor",
                f"{floor_ratio:.2f}× ({s1.per_step_us:.3f} µs vs {floor.ns_median / 1e3:.3f} µs, "
                f"medians; fastest run against fastest run {floor_ratio_fastest:.2f}×"
                + (
                    f"; CPU time per step against CPU time per step {floor_ratio_cpu:.2f}×"
                    if floor_ratio_cpu is not None
                    else ""
                )
                + ")",
                _status(floor_ratio <= TARGET_FLOOR_RATIO),
            )
        )
    else:
        targets.append(
            (f"inner step ≤ {TARGET_FLOOR_RATIO:g}× the bare-quadrotor floor", str(floor), "")
        )
    targets.append(
        (
            f"campaign of {camp.n:,} samples ≥ {TARGET_CAMPAIGN_SPEEDUP:g}× faster than "
            f"{camp.n:,} single runs",
            f"{camp.speedup:.2f}× ({_fmt_s(statistics.median(camp.batch[2]))} on 2 workers vs "
            f"{_fmt_s(camp_single)}); CPU-seconds: the batch does {camp.work_ratio:.2f}× less "
            "work",
            _status(camp.speedup >= TARGET_CAMPAIGN_SPEEDUP),
        )
    )
    targets.append(
        (
            f"one paper scenario ≤ {TARGET_SCENARIO_MS:g} ms single-threaded",
            f"{s1.seconds * 1e3:.2f} ms (paper-attitude-s1; "
            + ", ".join(f"{n} {f.seconds * 1e3:.2f} ms" for n, f in sims.items() if f is not s1)
            + ")",
            _status(max(f.seconds for f in sims.values()) * 1e3 <= TARGET_SCENARIO_MS),
        )
    )
    targets.append(
        (
            f"≤ {TARGET_STEP_US:g} µs per inner step (arm, both controller loops, logging)",
            f"{s1.per_step_us:.3f} µs",
            _status(s1.per_step_us <= TARGET_STEP_US),
        )
    )
    targets.append(
        (
            f"≥ {TARGET_NUMPY_RATIO:g}× the per-step throughput of the NumPy implementation",
            f"{np_ratio:,.0f}×",
            _status(np_ratio >= TARGET_NUMPY_RATIO),
        )
    )
    if isinstance(fmu, list):
        for r in fmu:
            ratio = r.ratio
            name = (
                f"FMU step under fmpy at 1 kHz ≤ {TARGET_FMU_RATIO:g}× trivial FMU, FMI {r.version}"
            )
            if ratio is None or r.trivial_us is None:
                targets.append(
                    (
                        name,
                        f"plant FMU {_fmt_us(r.plant_us)}/step; trivial FMU skipped: "
                        f"{r.trivial_skip}",
                        _status(None),
                    )
                )
            else:
                targets.append(
                    (
                        name,
                        f"{ratio:.2f}× ({_fmt_us(r.plant_us)} vs {_fmt_us(r.trivial_us)})",
                        _status(ratio <= TARGET_FMU_RATIO),
                    )
                )
    else:
        for v in (2, 3):
            targets.append(
                (
                    f"FMU step under fmpy at 1 kHz ≤ {TARGET_FMU_RATIO:g}× trivial FMU, FMI {v}",
                    f"skipped: {fmu}",
                    _status(None),
                )
            )
    name = (
        f"actuated inner step (physics, both loops, arm controller, log) ≤ "
        f"{TARGET_MUJOCO_RATIO:g}× MuJoCo's physics-only RK4 step"
    )
    if isinstance(act, str):
        targets.append((name, f"skipped: {act}", _status(None)))
    else:
        targets.append(
            (
                name,
                f"{act.ratio:.3f}× ({_fmt_us(act.uamkit_us)} vs {_fmt_us(act.mujoco_rollout_us)})",
                _status(act.ratio <= TARGET_MUJOCO_RATIO),
            )
        )
    targets.append(
        (
            f"run_batch with 2 workers ≥ {TARGET_BATCH_SPEEDUP:g}× faster than 1 worker",
            f"{speedup:.2f}×",
            _status(speedup >= TARGET_BATCH_SPEEDUP),
        )
    )

    # --- print
    w0 = max(len(row[0]) for row in rows)
    print()
    print(f"{'benchmark':<{w0}}  {'time':>10}  {'per step':>11}  notes")
    for row in rows:
        print(f"{row[0]:<{w0}}  {row[1]:>10}  {row[2]:>11}  {row[3]}")
    print()
    for t in targets:
        print(f"[{t[2]}] {t[0]}: {t[1]}")
    busy = _busy_warning()
    if busy:
        print(f"\nwarning: {busy}")

    if args.no_write:
        return 0
    md: list[str] = []
    md.append("# uamkit benchmarks\n")
    elapsed = (dt.datetime.now(dt.timezone.utc) - started).total_seconds()
    others, frac = _interference()
    info["CPU used by other processes during the run"] = (
        f"{others:.1f} CPU-s ({frac:.0%} of one core)"
    )
    md.append(
        f"Generated by `{command}` (from the repository root) on "
        f"{started:%Y-%m-%d %H:%M} UTC; the whole run took {elapsed:.0f} s.\n"
    )
    md.append("Every ratio compares figures measured in this same run on this machine.\n")
    busy = _busy_warning()
    if busy:
        md.append(f"> **Warning:** {busy}\n")
    md.append("## Machine\n")
    md.append("| | |\n|---|---|")
    md.extend(f"| {k} | {v} |" for k, v in info.items())
    md.append("")
    md.append("## Results\n")
    md.append("| benchmark | time (median) | per inner step | notes |\n|---|---|---|---|")
    md.extend(f"| {row[0]} | {row[1]} | {row[2]} | {row[3]} |" for row in rows)
    md.append("")
    md.append(
        "Agreement of the NumPy reference with `uamkit.simulate` (1 s of paper-attitude-s1, "
        f"all 101 rows, tolerance {AGREEMENT_TOL:g}): "
        + ", ".join(f"`{c}` {d:.2e}" for c, d in diffs.items())
        + f". SciPy `solve_ivp` run vs uamkit: max |x difference| {ivp_diff:.2e} m."
    )
    if isinstance(fmu, list):
        md.append(
            "FMU closed loop vs `uamkit.simulate`: max |x difference| "
            + ", ".join(f"FMI {r.version} {r.x_diff:.2e} m" for r in fmu)
            + " (same NumPy controller in the loop, 100 Hz rows)."
        )
        for r in fmu:
            if r.trivial_skip:
                md.append(
                    f"\nFMU benchmark (trivial FMU, FMI {r.version}) skipped: {r.trivial_skip}."
                )
    else:
        md.append(f"\nFMU benchmark skipped: {fmu}.")
    if isinstance(act, str):
        md.append(f"\nActuated-arm benchmark skipped: {act}.")
    else:
        md.append(
            f"MuJoCo's model against `uamkit.Plant.derivative` ({act.scenario}, "
            f"{act.agreement_samples} random states, joint torques and inputs): largest "
            f"relative difference of the accelerations {act.agreement:.1e} (MuJoCo's "
            f"{act.tiny_inertia:g} kg·m² on each point mass)."
        )
    md.append("")
    md.append("## Targets (from the issue)\n")
    md.append("| target | measured | status |\n|---|---|---|")
    md.extend(f"| {t[0]} | {t[1]} | **{t[2]}** |" for t in targets)
    md.append("")
    md.append("## Anchors quoted from the issue (not measured here)\n")
    md.extend(f"- {a}" for a in ANCHORS)
    md.append("")
    md.append("## What each figure measures\n")
    md.append(
        "- *uamkit.simulate*: the whole scenario through the Python API (TOML scenario "
        "already parsed; building the plant, 5 001 outer and 50 000 inner steps, the log, "
        "metrics and conversion to NumPy arrays). Per step = time / 50 000. Median of "
        f"{reps} runs after one warm-up run.\n"
        "- *NumPy reference*: `benchmarks/numpy_uam.py`, the same SPEC model (paper arm, "
        "ThroughCog plant, RK4, Proposed controller, SPEC §6 loop, paper-attitude-s1 loads), "
        "written independently with preallocated arrays, the point masses as `(n, 3)` "
        "arrays, and the time-only arm terms cached per time point. Ratios divide its "
        "per-step time by uamkit's paper-attitude-s1 per-step time.\n"
        "- *SciPy solve_ivp*: the same NumPy plant and controller, each 1 ms step "
        "integrated by `solve_ivp(method='RK45')` with the control held.\n"
        "- *FMU*: only the time inside `set` (4 inputs: `f`, `tau[1..3]`), `doStep` (1 ms) "
        "and `get` (12 outputs: `X`, `V`, `euler`, `omega`) is counted; the plant FMU is "
        "driven by the NumPy Proposed controller in closed loop (paper-attitude-s1 loads "
        "as held inputs), the trivial FMU (`uamkit.fmu.build_fmu(v, 'trivial', ...)`) "
        "through the same calls with the controller still running between them, untimed. "
        "Plant and trivial runs of 1 000 steps alternate (9 each); the per-step cost is "
        "the median of 50-step means, which ignores the VM's occasional stalls. The "
        "`set`/`doStep`/"
        "`get` split is timed separately in open loop (hover input).\n"
        "- *run_batch*: 200 copies of paper-attitude-s1 shortened to 5 s (5 000 inner "
        "steps each), `workers=1` vs `workers=2` alternating run by run, results "
        "converted to NumPy; per step = time / (200 × 5 000). The 200 copies share the "
        "arm table (`sim::batch`), as do the campaign's samples.\n"
        "- *floor*: `benchmarks/floor/quadrotor.rs` (std only, nothing of uamkit): state "
        "`[x, v, ZYX Euler angles, body rates]`, Newton–Euler with `Φ̇ = W(Φ) ω`, a PD "
        "position loop with small-angle attitude references and a PD attitude loop, "
        "classical RK4, 5 000 steps at 0.01 s per run; compiled by this script with "
        "`rustc -C opt-level=3 -C codegen-units=1` and run as a subprocess, median "
        "ns per step over its runs. The ratio divides uamkit's paper-attitude-s1 "
        "per-step time (row (a), through the Python API) by it; the *CPU-time* ratio "
        "divides the CPU time of the thread that ran `uamkit.simulate` "
        "(`time.thread_time`) by the floor's own thread CPU time "
        "(`/proc/thread-self/schedstat` over all its runs), which time slices taken by "
        "other processes do not inflate.\n"
        f"- *campaign*: {camp.n:,} samples of paper-attitude-s1 shortened to "
        f"{camp.duration:g} s, payload mass uniform in [0.5, 1.5] kg, `F_ext` components in "
        "[-1, 1] N, `tau_ext` components in [-0.3, 0.3] N·m (seed 14; the arm is not "
        "varied); *single runs*: a Python loop of `uamkit.simulate` over the same "
        "scenario objects; *campaign*: one `uamkit.run_batch(scenarios, workers=w)`; "
        "both return full results as NumPy arrays. Single runs and batches alternate, "
        "median of the repeats. *CPU-seconds*: `time.process_time` (all threads of this "
        "process) of the single runs over that of the 2-worker batch — the work the "
        "shared arm table saves, independent of the machine's load.\n"
        "- *Python controller hook*: `hover` for 2 s with a Python object whose `outer` "
        "returns the hover thrust and a level attitude and whose `inner` returns zeros, "
        "against the same run with the native Proposed controller; the difference per "
        "inner step is what the hook costs (one `inner` call per step, one `outer` per "
        "ten).\n"
        "- *log memory*: the bytes of every NumPy column of a 10 s paper-attitude-s1 result "
        "divided by 10 s.\n"
        "- *actuated arm*: `uamkit.simulate` of the actuated scenario (its arm controller, "
        "both flight loops, the `13 + 2n` RK4 plant, the log), median of the repeats "
        "after a warm-up, per inner step; against `benchmarks/mujoco_uam.py`, the same "
        "UAM built for MuJoCo from the scenario's data (free joint at O, one hinge per "
        "actuated DH row, the link point masses at the segment midpoints with the link "
        "inertias, the payload, armature and viscous damping; MuJoCo needs a positive "
        "inertia on moving bodies, so each point mass gets `TINY_INERTIA`; contacts and "
        'constraints off; no torque limit or Coulomb friction), `integrator="RK4"` at '
        "1 ms, hover thrust held, stepped by `mujoco.rollout.rollout` (MuJoCo's own C loop, "
        "the state written out each step), median of the repeats after a warm-up. MuJoCo "
        "does physics only; uamkit's figure is the whole closed-loop step."
    )
    analysis = HERE / "ANALYSIS.md"
    if analysis.exists():
        md.append("")
        md.append(analysis.read_text().rstrip())
    args.output.write_text("\n".join(md) + "\n")
    print(f"\nwrote {args.output}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
