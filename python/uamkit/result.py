"""The log of one run (:class:`Result`): numpy columns named by the core's column table
(``uamkit_core::sim::COLUMNS``; the naming of their components is
:mod:`uamkit.log_columns`). Units SI; frames ``W`` (world, ENU) and ``B`` (body)."""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from uamkit import _core
from uamkit._core import Scenario
from uamkit.log_columns import component_names
from uamkit.output import atomic_path

__all__ = ["FloatArray", "Result"]

FloatArray = NDArray[np.float64]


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
    ``inner_input`` (m, 4) ``[f, tau_x, tau_y, tau_z]`` at the inner rate. With a
    torque-actuated arm (SPEC §11) the per-joint columns (rows, ``n``): ``theta``,
    ``theta_dot``, ``theta_ref`` (rad, rad/s), what the arm controller saw ``theta_m``,
    ``theta_dot_m``, the torques ``tau_joint_cmd`` and ``tau_joint`` (N·m), and the flags
    ``joint_saturated`` and ``joint_limit`` (1 or 0); with a prescribed arm they have no
    component (``n = 0``, :attr:`joints`).
    """

    #: Every logged column, in log order (the core's one table).
    COLUMNS: tuple[str, ...] = tuple(c["name"] for c in _core.columns())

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
    theta: FloatArray
    theta_dot: FloatArray
    theta_ref: FloatArray
    theta_m: FloatArray
    theta_dot_m: FloatArray
    tau_joint_cmd: FloatArray
    tau_joint: FloatArray
    joint_saturated: FloatArray
    joint_limit: FloatArray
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

    @property
    def joints(self) -> int:
        """Number of actuated joints in the per-joint columns (0 for a prescribed arm)."""
        return int(np.shape(self.theta)[1]) if np.ndim(self.theta) == 2 else 0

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
            header.extend(component_names(name, self.joints))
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
            for comp in component_names(c["name"], self.joints):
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
