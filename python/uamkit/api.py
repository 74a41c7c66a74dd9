"""The Python face of the core: the native controller classes, the shipped scenarios and
controllers, :func:`load_scenario`, :func:`simulate` and :func:`run_batch` (re-exported
by ``uamkit``). Overrides go through the one rule (:func:`uamkit.runs.overrides.with_overrides`),
batches through the engine layer (:func:`uamkit.runs.batch.logs`)."""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any, NamedTuple, Protocol

import numpy as np
from numpy.typing import NDArray

from uamkit import _core
from uamkit._core import NativeController, RefPoint, Scenario
from uamkit.errors import DivergenceError, UamkitError
from uamkit.result import FloatArray, Result
from uamkit.runs.batch import logs
from uamkit.runs.overrides import with_overrides

__all__ = [
    "ArmControllerProtocol",
    "Baseline",
    "BatchController",
    "BatchItem",
    "ControllerProtocol",
    "Pid",
    "Proposed",
    "ScenarioLike",
    "Se3",
    "controllers",
    "load_scenario",
    "run_batch",
    "scenario_schema",
    "scenarios",
    "simulate",
]


class ControllerProtocol(Protocol):
    """What a Python controller must provide to run inside the Rust loop.

    ``outer`` runs at the outer rate (100 Hz) and returns ``(thrust N, attitude
    reference [phi, theta, psi] rad)`` or ``(thrust, attitude, attitude_rate rad/s)``;
    ``inner`` runs at the inner rate (1 kHz) and returns body torques (N·m). ``state``
    is the 13-vector ``[X, V, q(w,x,y,z), Omega]``. Optional: ``reset()`` and
    ``estimates() -> (moment (3,), internal (3,))`` for logging.
    """

    def outer(self, t: float, state: FloatArray, ref: RefPoint, dt: float) -> Any: ...

    def inner(self, t: float, state: FloatArray, dt: float) -> Any: ...


class ArmControllerProtocol(Protocol):
    """What a Python arm controller must provide to run inside the Rust loop (SPEC §11,
    a torque-actuated arm: ``arm.actuation = "torque"``).

    ``update`` runs at the inner rate (1 kHz) and returns the ``n`` commanded joint
    torques ``τ_cmd`` (N·m; the drives clamp them to ``±τ_max``). ``measured``: dict
    ``theta`` (rad), ``theta_dot`` (rad/s), the encoders; ``reference``: dict ``theta``,
    ``theta_dot``, ``theta_ddot`` (rad, rad/s, rad/s², from ``arm.joints``); ``model``: the
    nominal model terms at the measured state, ``gravity`` (``ĝ``, N·m), ``inertia``
    (``M̂_aa``, kg·m², ``(n, n)``) and ``velocity`` (``n̂``, N·m); ``dt``: the period, s.
    Optional: ``reset()``, and ``model_terms``: ``"none"``, ``"gravity"`` or ``"full"``
    (default), the terms ``model`` holds (the caller computes no more).
    """

    def update(
        self,
        measured: dict[str, FloatArray],
        reference: dict[str, FloatArray],
        model: dict[str, FloatArray],
        dt: float,
    ) -> Any: ...


class Proposed(NativeController):
    """The paper's proposed controller (SPEC §5a), native Rust.

    ``Proposed(scenario=None, **gains)``: nominal mass and inertia from the scenario
    (default ``paper-attitude-s1``); gains by name (``beta=2.0``, ``k_rate=[6, 6, 6]``,
    ``dob=False``, ...). Methods ``outer(t, state, ref, dt=0.01)``, ``inner(t, state,
    dt=0.001)``, ``reset()``, ``estimates()``.
    """

    def __new__(cls, scenario: Scenario | None = None, **gains: Any) -> Proposed:
        return super().__new__(cls, "proposed", scenario, **gains)


class Baseline(NativeController):
    """The baseline "[23]" — our reconstruction (SPEC §5b), native Rust."""

    def __new__(cls, scenario: Scenario | None = None, **gains: Any) -> Baseline:
        return super().__new__(cls, "baseline", scenario, **gains)


class Se3(NativeController):
    """Geometric SE(3) tracking control (Lee, Leok, McClamroch 2010), native Rust."""

    def __new__(cls, scenario: Scenario | None = None, **gains: Any) -> Se3:
        return super().__new__(cls, "se3", scenario, **gains)


class Pid(NativeController):
    """PX4-style cascaded P/PID controller, native Rust."""

    def __new__(cls, scenario: Scenario | None = None, **gains: Any) -> Pid:
        return super().__new__(cls, "pid", scenario, **gains)


def scenarios() -> list[str]:
    """Names of the shipped scenarios."""
    return list(_core.builtin_scenarios())


def controllers() -> list[str]:
    """Names of the native controllers."""
    return list(_core.controller_names())


ScenarioLike = Scenario | str | os.PathLike[str] | Mapping[str, Any]


def load_scenario(name_or_path: ScenarioLike) -> Scenario:
    """A shipped scenario by name, a scenario TOML file by path, or a scenario as data: a
    mapping with the tables and keys of the TOML file (``Scenario.from_dict``).

    Raises :class:`ScenarioError` naming the field, value and accepted range.
    """
    if isinstance(name_or_path, Scenario):
        return name_or_path
    if isinstance(name_or_path, Mapping):
        return Scenario.from_dict(dict(name_or_path))
    text = os.fspath(name_or_path) if isinstance(name_or_path, str | os.PathLike) else None
    if not isinstance(text, str):
        raise TypeError(
            "scenario must be a Scenario, a shipped name, a TOML path (str or os.PathLike "
            f"of str) or a dict, got {type(name_or_path).__name__} {name_or_path!r:.60}"
        )
    if text in _core.builtin_scenarios():
        return Scenario.builtin(text)
    if text.endswith(".toml") or os.sep in text or Path(text).exists():
        return Scenario.from_path(Path(text))
    return Scenario.builtin(text)  # raises, listing the known names


def scenario_schema() -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of a scenario, generated from the Rust types: every
    field's type, default and description (with its unit). It describes both the TOML
    file and :meth:`Scenario.to_dict`; ``uamkit schema`` prints it."""
    schema: dict[str, Any] = json.loads(_core.scenario_schema())
    return schema


def _controller_name(controller: Any) -> str:
    if controller is None:
        return ""
    if isinstance(controller, str):
        return controller
    if isinstance(controller, NativeController):
        return str(controller.name)
    return type(controller).__name__


def simulate(
    scenario: ScenarioLike,
    controller: str | NativeController | ControllerProtocol | None = None,
    *,
    record_inputs: bool = False,
    reference: Callable[[float], RefPoint] | None = None,
    disturbance: Callable[[float, NDArray[np.float64]], tuple[Any, Any]] | None = None,
    arm_controller: ArmControllerProtocol | None = None,
    **overrides: Any,
) -> Result:
    """Runs a scenario in Rust and returns its :class:`Result`.

    ``scenario``: a :class:`Scenario`, a shipped name, a TOML path or a dict (the TOML
    file's tables and keys, see :meth:`Scenario.from_dict`). ``controller``:
    ``None`` (the scenario's own), a name (``"proposed"``, ``"baseline"``, ``"se3"``,
    ``"pid"``), a native controller object (runs natively with its gains), or any
    object with ``outer``/``inner`` methods (see :class:`ControllerProtocol`), which
    runs inside the Rust loop. ``overrides``: scenario fields as keyword arguments with
    ``__`` for ``.``, e.g. ``duration=10.0``, ``plant__thrust_line="at-body-origin"``.

    ``reference``: a callable ``t -> RefPoint`` replacing the scenario's trajectory;
    ``disturbance``: a callable ``(t, state) -> (f_ext, tau_ext)`` (N in W, N·m in B)
    replacing the scenario's disturbance, evaluated at the RK4 stage times (so it should
    be continuous in ``t``; the scenario's own profiles declare their jumps). An exception
    raised by either ends the run and propagates as itself.

    ``arm_controller``: with a torque-actuated arm (``arm.actuation = "torque"``), any
    object with an ``update`` method (see :class:`ArmControllerProtocol`) in place of the
    scenario's ``arm.controller``, run inside the Rust loop at the inner rate; its
    failures raise :class:`ControllerError` with the exception as the cause, as a Python
    flight controller's do.

    Python callbacks run on the calling thread: Ctrl-C (or a SIGTERM handler) stops the run
    at once while a callback sleeps or spins in Python code, otherwise within one callback
    return; ``KeyboardInterrupt`` and ``SystemExit`` always propagate as themselves.

    Raises :class:`ScenarioError`, :class:`DivergenceError` (naming time and state) or
    :class:`ControllerError`.
    """
    obj: Any = None
    if isinstance(controller, str | NativeController):
        sc = with_overrides(load_scenario(scenario), overrides, controller)
    else:
        sc = with_overrides(load_scenario(scenario), overrides)
        obj = controller
    name = sc.controller if obj is None else _controller_name(obj)
    try:
        data = _core.simulate(sc, obj, record_inputs, reference, disturbance, arm_controller)
    except DivergenceError as e:
        if isinstance(e.result, dict):
            e.result = Result(e.result, sc, name)
        raise
    return Result(data, sc, name)


BatchController = str | NativeController | ControllerProtocol | None
BatchItem = (
    ScenarioLike
    | tuple[ScenarioLike, BatchController]
    | tuple[ScenarioLike, BatchController, Mapping[str, Any]]
    | tuple[ScenarioLike, BatchController, Mapping[str, Any], ArmControllerProtocol | None]
)


class _Prepared(NamedTuple):
    """One batch item made ready: the scenario with the override rule applied, and the
    Python objects that run inside the Rust loop (``None``: the scenario's own)."""

    scenario: Scenario
    controller: Any
    arm_controller: Any

    @property
    def native(self) -> bool:
        """True when nothing of the run calls Python (it may run in parallel)."""
        return self.controller is None and self.arm_controller is None


def _batch_item(item: Any) -> _Prepared:
    """One batch item → :class:`_Prepared`."""
    if not isinstance(item, tuple):
        return _Prepared(load_scenario(item), None, None)
    if len(item) not in (2, 3, 4):
        raise TypeError(
            "expected a scenario, (scenario, controller), (scenario, controller, overrides) "
            f"or (scenario, controller, overrides, arm_controller), got a tuple of {len(item)}"
        )
    controller = item[1]
    overrides: Mapping[str, Any] = item[2] if len(item) >= 3 else {}
    arm = item[3] if len(item) == 4 else None
    if not isinstance(overrides, Mapping):
        raise TypeError(f"overrides must be a mapping, got {type(overrides).__name__}")
    if arm is not None and not callable(getattr(arm, "update", None)):
        raise TypeError(f"arm controller {arm!r} is not an object with an `update` method")
    if controller is None or isinstance(controller, str | NativeController):
        return _Prepared(with_overrides(load_scenario(item[0]), overrides, controller), None, arm)
    for method in ("outer", "inner"):
        if not callable(getattr(controller, method, None)):
            raise TypeError(
                f"controller {controller!r} is neither a name, a NativeController nor an "
                f"object with outer/inner methods (no `{method}`)"
            )
    return _Prepared(with_overrides(load_scenario(item[0]), overrides), controller, arm)


def run_batch(configs: Iterable[BatchItem], workers: int | None = None) -> list[Result]:
    """Runs many scenarios in parallel in Rust (rayon, GIL released).

    Each item is a scenario (object, name or path), ``(scenario, controller)`` or
    ``(scenario, controller, overrides)``: ``controller`` a name, a native controller
    object with its gains (``Se3(k_x=5.0)``), a Python controller object (these items run
    one after another, holding the GIL) or ``None``; ``overrides`` a mapping as the
    keyword arguments of :func:`simulate` (``{"controller.k_x": 5.0}`` or
    ``{"controller__k_x": 5.0}``), applied by the same rule; a fourth element, a Python
    arm controller (see ``arm_controller`` of :func:`simulate`), runs that item with it
    (one after another, holding the GIL). ``workers``: number of threads,
    1 to 1024 (default ``None``: all cores). Results come in input order and equal sequential
    :func:`simulate` results exactly. A bad item's error names its index
    (``scenario #3: ...``).
    """
    if isinstance(configs, str | bytes | os.PathLike | Mapping | Scenario):
        raise TypeError(
            "run_batch takes an iterable of scenarios (e.g. a list), got a single "
            f"{type(configs).__name__} {configs!r:.60}; write run_batch([...])"
        )
    prepared: list[_Prepared] = []
    for i, item in enumerate(configs):
        try:
            prepared.append(_batch_item(item))
        except (UamkitError, TypeError, ValueError) as exc:
            exc.args = (f"scenario #{i}: {exc}",)
            raise
    native = [i for i, p in enumerate(prepared) if p.native]
    datas: list[Any] = [None] * len(prepared)
    outs = logs([prepared[i].scenario for i in native], workers, native)
    for i, d in zip(native, outs, strict=True):
        datas[i] = d
    for i, p in enumerate(prepared):
        if not p.native:
            try:
                datas[i] = _core.simulate(
                    p.scenario, p.controller, False, None, None, p.arm_controller
                )
            except UamkitError as exc:
                exc.args = (f"scenario #{i}: {exc}",)
                raise
    return [
        Result(
            d,
            p.scenario,
            p.scenario.controller if p.controller is None else _controller_name(p.controller),
        )
        for d, p in zip(datas, prepared, strict=True)
    ]


class Replay(NamedTuple):
    """The states of an open-loop replay (:func:`replay`)."""

    #: The input times and the end time, s (``len(t) + 1``,).
    t: FloatArray
    #: ``[X, V, q(w,x,y,z), Ω]`` at each of those times (``len(t) + 1``, 13).
    state: FloatArray
    #: Right-hand-side evaluations of the adaptive integrator (0 for RK4).
    evaluations: int


def replay(
    scenario: ScenarioLike,
    t: Any,
    u: Any,
    *,
    t_end: float | None = None,
    method: str = "rk4",
    rtol: float = 1e-10,
    atol: float = 1e-12,
) -> Replay:
    """Drives the plant of ``scenario`` (with its disturbances, from its initial state)
    open loop by recorded plant inputs: ``u[k] = [f, τx, τy, τz]`` (N, N·m, after the
    actuators; e.g. :attr:`Result.inner_input` of a run with ``record_inputs=True``) held
    from ``t[k]`` (s, e.g. :attr:`Result.inner_t`) to ``t[k+1]``, the last to ``t_end``
    (default: the scenario's duration). ``method``: ``"rk4"``, one RK4 step per interval
    split at the events (the closed loop's own steps: replaying a run's inner inputs gives
    its states bit for bit), or ``"dopri5"``, the adaptive Dormand–Prince 5(4) integrator
    at ``rtol``/``atol`` (a reference flow, e.g. for a Model Exchange master's integrator).
    A prescribed arm and no ideal attitude only (their inputs are not in ``u``).

    Raises :class:`ScenarioError` naming the bad field (``t[k]``, ``t_end``, ``rtol``, ...).
    """
    if method not in ("rk4", "dopri5"):
        raise ValueError(f'method = {method!r}; expected "rk4" or "dopri5"')
    sc = load_scenario(scenario)
    times = np.ascontiguousarray(t, dtype=np.float64)
    inputs = np.ascontiguousarray(u, dtype=np.float64)
    if times.ndim != 1 or inputs.shape != (len(times), 4):
        raise ValueError(
            f"t and u have shapes {times.shape} and {inputs.shape}; expected (n,) and (n, 4)"
        )
    end = sc.duration if t_end is None else float(t_end)
    tol: tuple[float | None, float | None] = (rtol, atol) if method == "dopri5" else (None, None)
    states, evaluations = _core.replay(sc, times, inputs.reshape(-1), end, *tol)
    return Replay(np.append(times, end), states, evaluations)
