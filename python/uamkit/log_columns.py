"""The logged columns and the one naming of their components (CSV and Parquet headers,
sweep and campaign tables, the CLI), from the core's column table
(``uamkit_core::sim::COLUMNS``)."""

from __future__ import annotations

from typing import Any

from uamkit import _core

__all__ = ["columns", "component_names", "is_per_joint"]


def columns() -> list[dict[str, Any]]:
    """The logged columns, from the core's one table (``uamkit_core::sim::COLUMNS``): a
    dict per column with ``name``, ``width``, ``unit`` (SI), ``frame`` (``W``, ``B``,
    ``B→W`` or ``-``), ``doc``, ``components`` (see :func:`component_names`) and
    ``per_joint``: a column of the torque-actuated arm (SPEC §11) with one component per
    joint (``width`` 0; a log of ``n`` joints has the first ``n`` components, a
    prescribed arm none)."""
    return [dict(c) for c in _core.columns()]


_COMPONENTS: dict[str, list[str]] = {c["name"]: list(c["components"]) for c in _core.columns()}
_PER_JOINT: frozenset[str] = frozenset(c["name"] for c in _core.columns() if c["per_joint"])


def component_names(column: str, joints: int | None = None) -> list[str]:
    """The one naming of a column's components, in CSV and Parquet files, sweep tables and
    the CLI: the name itself for a scalar (``t``), else ``{column}_{axis}``: ``x_x, x_y,
    x_z`` for vectors, ``q_w, q_x, q_y, q_z`` for the quaternion (scalar first, body to
    world) and ``euler_phi, euler_theta, euler_psi`` for ZYX Euler angles; a per-joint
    column (``theta``, ``tau_joint``, …) ``{column}_{j}`` for joints ``j = 1 … joints``
    (every possible joint when ``joints`` is None; none for a prescribed arm)."""
    try:
        names = list(_COMPONENTS[column])
    except KeyError:
        raise ValueError(f"unknown column {column!r} (known: {', '.join(_COMPONENTS)})") from None
    if column in _PER_JOINT and joints is not None:
        if not 0 <= joints <= len(names):
            raise ValueError(f"joints: {joints} (expected 0 to {len(names)})")
        return names[:joints]
    return names


def is_per_joint(column: str) -> bool:
    """Whether ``column`` is a per-joint column of the torque-actuated arm (SPEC §11)."""
    return column in _PER_JOINT
