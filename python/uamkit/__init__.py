"""uamkit — simulation and control of an unmanned aerial manipulator (UAM).

A quadrotor carrying a 3-joint arm (Craig DH chain) and a grasped payload, with the
paper's proposed robust controller, its baseline "[23]" (our reconstruction, SPEC §5b:
the paper gives no equations for it), SE(3) and cascaded PID controllers. The physics
and the closed loop run in Rust (``uamkit._core``); this package is the Python face.

Conventions (SPEC §1): SI units; world frame ENU with z up; body frame x forward,
y left, z up, origin at the rotor-plane centre; quaternions ``[w, x, y, z]`` body to
world; Euler angles ZYX ``[phi, theta, psi]``. A plant state is the 13-vector
``[X (3), V (3), q (4), Omega (3)]``.

>>> import uamkit
>>> r = uamkit.simulate("hover", duration=1.0)
>>> r.x.shape
(101, 3)
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from uamkit import _core
from uamkit._core import (
    NativeController,
    Plant,
    RefPoint,
    Scenario,
    Sensors,
    arm_points,
    euler_from_quat,
    quat_from_euler,
    reference,
)
from uamkit.errors import (
    ControllerError,
    DivergenceError,
    NumericalError,
    ScenarioError,
    UamkitError,
)
from uamkit.output import atomic_path

__version__: str = _core.__version__

__all__ = [
    "Baseline",
    "ControllerError",
    "ControllerProtocol",
    "DivergenceError",
    "NativeController",
    "NumericalError",
    "Pid",
    "Plant",
    "Proposed",
    "RefPoint",
    "Result",
    "Scenario",
    "ScenarioError",
    "Se3",
    "Sensors",
    "UamkitError",
    "arm_points",
    "columns",
    "component_names",
    "controllers",
    "euler_from_quat",
    "load_scenario",
    "quat_from_euler",
    "reference",
    "run_batch",
    "scenario_schema",
    "scenarios",
    "simulate",
]

FloatArray = NDArray[np.float64]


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


def _with_overrides(
    sc: Scenario,
    overrides: Mapping[str, Any],
    controller: str | NativeController | None = None,
) -> Scenario:
    """The one override rule (``Scenario.with_overrides`` in the Rust core): the controller
    type first (``controller`` or a ``controller__type`` override; a native controller
    brings its gains), then every override (``__`` for ``.``, Python values converted
    straight to scenario values, no TOML text), then one validation — so the order of
    ``overrides`` never matters."""
    items = [(key.replace("__", "."), v) for key, v in overrides.items()]
    return sc.with_override_values(controller, items)


def columns() -> list[dict[str, Any]]:
    """The logged columns, from the core's one table (``uamkit_core::sim::COLUMNS``): a
    dict per column with ``name``, ``width``, ``unit`` (SI), ``frame`` (``W``, ``B``,
    ``B→W`` or ``-``), ``doc`` and ``components`` (see :func:`component_names`)."""
    return [dict(c) for c in _core.columns()]


_COMPONENTS: dict[str, list[str]] = {c["name"]: list(c["components"]) for c in _core.columns()}


def component_names(column: str) -> list[str]:
    """The one naming of a column's components, in CSV and Parquet files, sweep tables and
    the CLI: the name itself for a scalar (``t``), else ``{column}_{axis}``: ``x_x, x_y,
    x_z`` for vectors, ``q_w, q_x, q_y, q_z`` for the quaternion (scalar first, body to
    world) and ``euler_phi, euler_theta, euler_psi`` for ZYX Euler angles."""
    try:
        return list(_COMPONENTS[column])
    except KeyError:
        raise ValueError(f"unknown column {column!r} (known: {', '.join(_COMPONENTS)})") from None


class Result:
    """The log of one run: numpy columns at the log rate (100 Hz by default).

    Columns (row-major, one row per sample): ``t`` (s); ``x``, ``x_ref`` (m, world);
    ``v``, ``v_ref`` (m/s, world); ``q`` (n, 4) ``[w, x, y, z]``; ``euler``,
    ``euler_ref`` (rad, ZYX; the reference is the controller's own ``Phi_r``);
    ``omega`` (rad/s, body); ``thrust`` (N); ``torque`` (N·m, body; applied over the
    next inner step); ``f_ext`` (N, world); ``tau_ext`` (N·m, body); ``f_hat`` (the
    controller's external-moment estimate, N·m); ``delta_hat`` (internal estimate);
    ``cog`` (m, body); ``mass`` (kg); what the controllers saw (SPEC §10; equal to the
    truth without ``[sensors]``): ``x_m`` (m, world), ``v_m`` (m/s, world), ``q_m``,
    ``euler_m`` (rad), ``omega_m`` (rad/s, body) and the accelerometer's specific force
    ``acc_m`` (m/s², body). With ``record_inputs=True`` also ``inner_t`` and
    ``inner_input`` (m, 4) ``[f, tau_x, tau_y, tau_z]`` at the inner rate.
    """

    COLUMNS = (
        "t",
        "x",
        "x_ref",
        "v",
        "v_ref",
        "q",
        "euler",
        "euler_ref",
        "omega",
        "thrust",
        "torque",
        "f_ext",
        "tau_ext",
        "f_hat",
        "delta_hat",
        "cog",
        "mass",
        "x_m",
        "v_m",
        "q_m",
        "euler_m",
        "omega_m",
        "acc_m",
    )

    t: FloatArray
    x: FloatArray
    x_ref: FloatArray
    v: FloatArray
    v_ref: FloatArray
    q: FloatArray
    euler: FloatArray
    euler_ref: FloatArray
    omega: FloatArray
    thrust: FloatArray
    torque: FloatArray
    f_ext: FloatArray
    tau_ext: FloatArray
    f_hat: FloatArray
    delta_hat: FloatArray
    cog: FloatArray
    mass: FloatArray
    x_m: FloatArray
    v_m: FloatArray
    q_m: FloatArray
    euler_m: FloatArray
    omega_m: FloatArray
    acc_m: FloatArray
    inner_t: FloatArray
    inner_input: FloatArray
    inner_saturated: FloatArray

    def __init__(self, data: Mapping[str, Any], scenario: Scenario, controller: str) -> None:
        self._summary: dict[str, Any] = dict(data["summary"])
        for name in (*self.COLUMNS, "inner_t", "inner_input", "inner_saturated"):
            setattr(self, name, data[name])
        self.scenario = scenario
        self.controller = controller

    def __len__(self) -> int:
        return int(self.t.shape[0])

    def __repr__(self) -> str:
        return (
            f"Result(scenario={self.scenario.name!r}, controller={self.controller!r}, "
            f"rows={len(self)})"
        )

    def rmse(self) -> dict[str, FloatArray]:
        """RMSE per axis: ``position`` of ``x - x_ref`` (m), ``attitude`` of
        ``euler - euler_ref`` (rad), over all rows (computed in Rust)."""
        return {
            "position": np.asarray(self._summary["position_rmse"], dtype=np.float64),
            "attitude": np.asarray(self._summary["attitude_rmse"], dtype=np.float64),
        }

    def summary(self) -> dict[str, Any]:
        """Every metric of the run (see ``uamkit_core::metrics::Summary``)."""
        return dict(self._summary)

    def _table(self) -> tuple[list[str], FloatArray]:
        """Component names (:func:`component_names`) and the rows × components matrix."""
        header: list[str] = []
        cols: list[FloatArray] = []
        for name in self.COLUMNS:
            col = np.asarray(getattr(self, name), dtype=np.float64)
            header.extend(component_names(name))
            cols.append(col[:, None] if col.ndim == 1 else col)
        return header, np.hstack(cols)

    def to_csv(self, path: str | os.PathLike[str]) -> Path:
        """Writes the log as CSV, one column per component (:func:`component_names`:
        ``t, x_x, x_y, x_z, …, q_w, q_x, q_y, q_z, euler_phi, …``); the same header as the
        core's ``Log::to_csv``."""
        header, table = self._table()
        out = Path(path)
        with atomic_path(out) as tmp:  # a full disk never leaves a truncated CSV
            np.savetxt(tmp, table, delimiter=",", header=",".join(header), comments="", fmt="%.17g")
        return out

    def units(self) -> dict[str, dict[str, str]]:
        """Per component column: ``unit``, ``frame``, ``doc`` and ``column`` (its log
        column), from the core's column table."""
        out: dict[str, dict[str, str]] = {}
        for c in _core.columns():
            for comp in c["components"]:
                out[comp] = {
                    "unit": c["unit"],
                    "frame": c["frame"],
                    "doc": c["doc"],
                    "column": c["name"],
                }
        return out

    def to_pandas(self) -> Any:
        """The log as a ``pandas.DataFrame``, one column per component (the CSV's names);
        ``df.attrs["units"]`` maps each column to its SI unit, ``df.attrs["columns"]`` to
        its unit, frame and meaning; ``df.attrs["scenario"]`` is the scenario TOML.
        Needs ``pip install 'uamkit[parquet]'``."""
        try:
            import pandas as pd
        except ImportError as exc:  # pragma: no cover - depends on the environment
            raise ImportError("to_pandas needs pandas: pip install 'uamkit[parquet]'") from exc
        header, table = self._table()
        df = pd.DataFrame(table, columns=header)
        meta = self.units()
        df.attrs["units"] = {k: v["unit"] for k, v in meta.items()}
        df.attrs["columns"] = meta
        df.attrs["scenario"] = self.scenario.to_toml()
        df.attrs["controller"] = self.controller
        return df

    def to_parquet(self, path: str | os.PathLike[str]) -> Path:
        """Writes the log as Parquet, one float64 column per component (the CSV's names);
        each field's metadata holds ``unit``, ``frame``, ``doc`` and ``column``, the file's
        metadata the scenario TOML (``uamkit.scenario``) and ``uamkit.controller``. Needs
        ``pip install 'uamkit[parquet]'``."""
        try:
            import pyarrow as pa
            import pyarrow.parquet as pq
        except ImportError as exc:  # pragma: no cover - depends on the environment
            raise ImportError("to_parquet needs pyarrow: pip install 'uamkit[parquet]'") from exc
        header, table = self._table()
        meta = self.units()
        fields = [
            pa.field(name, pa.float64(), metadata={k: v for k, v in meta[name].items()})
            for name in header
        ]
        schema = pa.schema(
            fields,
            metadata={
                "uamkit.scenario": self.scenario.to_toml(),
                "uamkit.controller": self.controller,
                "uamkit.quaternion": "q_w, q_x, q_y, q_z: scalar first, body to world",
            },
        )
        arrays = [pa.array(np.ascontiguousarray(table[:, i])) for i in range(len(header))]
        out = Path(path)
        with atomic_path(out) as tmp:
            pq.write_table(pa.Table.from_arrays(arrays, schema=schema), tmp)
        return out

    def animate(
        self, out: str | os.PathLike[str], *, progress: bool = False, **options: Any
    ) -> Path:
        """Renders this run as a 3-D animation into ``out`` (``.gif`` or ``.mp4``), drawn
        from the logged columns only; ``options`` as :class:`uamkit.animate.Options`
        (``fps=10``, ``speed=1.0``, ``size=(800, 450)`` px, ``camera="fixed"`` or
        ``"follow"``, ...). mp4 needs ``pip install 'uamkit[animation]'``."""
        from uamkit import animate  # the animation code is loaded only when asked

        return animate.render(self, out, animate.Options(**options), progress=progress)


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

    Python callbacks run on the calling thread: Ctrl-C (or a SIGTERM handler) stops the run
    at once while a callback sleeps or spins in Python code, otherwise within one callback
    return; ``KeyboardInterrupt`` and ``SystemExit`` always propagate as themselves.

    Raises :class:`ScenarioError`, :class:`DivergenceError` (naming time and state) or
    :class:`ControllerError`.
    """
    obj: Any = None
    if isinstance(controller, str | NativeController):
        sc = _with_overrides(load_scenario(scenario), overrides, controller)
    else:
        sc = _with_overrides(load_scenario(scenario), overrides)
        obj = controller
    name = sc.controller if obj is None else _controller_name(obj)
    try:
        data = _core.simulate(sc, obj, record_inputs, reference, disturbance)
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
)


def _batch_item(item: Any) -> tuple[Scenario, Any]:
    """One batch item → (scenario with the rule applied, Python controller object or None)."""
    if not isinstance(item, tuple):
        return load_scenario(item), None
    if len(item) not in (2, 3):
        raise TypeError(
            "expected a scenario, (scenario, controller) or (scenario, controller, overrides), "
            f"got a tuple of {len(item)}"
        )
    controller = item[1]
    overrides: Mapping[str, Any] = item[2] if len(item) == 3 else {}
    if not isinstance(overrides, Mapping):
        raise TypeError(f"overrides must be a mapping, got {type(overrides).__name__}")
    if controller is None or isinstance(controller, str | NativeController):
        return _with_overrides(load_scenario(item[0]), overrides, controller), None
    for method in ("outer", "inner"):
        if not callable(getattr(controller, method, None)):
            raise TypeError(
                f"controller {controller!r} is neither a name, a NativeController nor an "
                f"object with outer/inner methods (no `{method}`)"
            )
    return _with_overrides(load_scenario(item[0]), overrides), controller


def run_batch(configs: Iterable[BatchItem], workers: int | None = None) -> list[Result]:
    """Runs many scenarios in parallel in Rust (rayon, GIL released).

    Each item is a scenario (object, name or path), ``(scenario, controller)`` or
    ``(scenario, controller, overrides)``: ``controller`` a name, a native controller
    object with its gains (``Se3(k_x=5.0)``), a Python controller object (these items run
    one after another, holding the GIL) or ``None``; ``overrides`` a mapping as the
    keyword arguments of :func:`simulate` (``{"controller.k_x": 5.0}`` or
    ``{"controller__k_x": 5.0}``), applied by the same rule. ``workers``: number of threads,
    1 to 1024 (default ``None``: all cores). Results come in input order and equal sequential
    :func:`simulate` results exactly. A bad item's error names its index
    (``scenario #3: ...``).
    """
    if isinstance(configs, str | bytes | os.PathLike | Mapping | Scenario):
        raise TypeError(
            "run_batch takes an iterable of scenarios (e.g. a list), got a single "
            f"{type(configs).__name__} {configs!r:.60}; write run_batch([...])"
        )
    prepared: list[tuple[Scenario, Any]] = []
    for i, item in enumerate(configs):
        try:
            prepared.append(_batch_item(item))
        except (UamkitError, TypeError, ValueError) as exc:
            exc.args = (f"scenario #{i}: {exc}",)
            raise
    native = [i for i, (_, obj) in enumerate(prepared) if obj is None]
    datas: list[Any] = [None] * len(prepared)
    outs = _core.run_batch([prepared[i][0] for i in native], workers, False, False, native)
    for i, d in zip(native, outs, strict=True):
        datas[i] = d
    for i, (sc, obj) in enumerate(prepared):
        if obj is not None:
            try:
                datas[i] = _core.simulate(sc, obj)
            except UamkitError as exc:
                exc.args = (f"scenario #{i}: {exc}",)
                raise
    return [
        Result(d, sc, sc.controller if obj is None else _controller_name(obj))
        for d, (sc, obj) in zip(datas, prepared, strict=True)
    ]
