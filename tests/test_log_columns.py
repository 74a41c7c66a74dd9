"""The logged columns and the naming of their components (``uamkit.log_columns``): one
table from the core, one naming for CSV, Parquet, sweep tables and the CLI."""

from __future__ import annotations

import pytest

import uamkit
from uamkit import _core
from uamkit.log_columns import is_per_joint


def test_component_names_follow_the_column_table() -> None:
    cols = {c["name"]: c for c in uamkit.columns()}
    assert [c["name"] for c in uamkit.columns()] == list(uamkit.Result.COLUMNS)
    assert uamkit.component_names("t") == ["t"]
    assert uamkit.component_names("x") == ["x_x", "x_y", "x_z"]
    assert uamkit.component_names("q") == ["q_w", "q_x", "q_y", "q_z"]  # scalar first
    assert uamkit.component_names("euler_ref") == [
        "euler_ref_phi",
        "euler_ref_theta",
        "euler_ref_psi",
    ]
    for name, c in cols.items():
        if c["per_joint"]:  # one component per joint, up to 8; width 0
            assert c["width"] == 0, name
            assert c["components"] == [f"{name}_{j}" for j in range(1, 9)], name
        else:
            assert len(c["components"]) == c["width"], name
    assert uamkit.component_names("tau_joint", 3) == ["tau_joint_1", "tau_joint_2", "tau_joint_3"]
    assert uamkit.component_names("theta", 0) == []
    assert uamkit.component_names("x", 3) == ["x_x", "x_y", "x_z"]  # not per joint
    with pytest.raises(ValueError, match=r"^joints: 9 \(expected 0 to 8\)$"):
        uamkit.component_names("theta", 9)
    assert (cols["omega"]["unit"], cols["omega"]["frame"]) == ("rad/s", "B")
    assert "[w, x, y, z]" in cols["q"]["doc"]
    with pytest.raises(ValueError, match="unknown column 'nope'.*euler"):
        uamkit.component_names("nope")


def test_columns_are_fresh_copies_of_the_core_table() -> None:
    cols = uamkit.columns()
    assert cols == [dict(c) for c in _core.columns()]
    assert [c["name"] for c in cols] == list(uamkit.Result.COLUMNS)
    assert set(cols[0]) == {"name", "width", "unit", "frame", "doc", "components", "per_joint"}
    cols[0]["name"] = "changed"
    assert uamkit.columns()[0]["name"] == "t"
    names = uamkit.component_names("x")
    names.append("zz")
    assert uamkit.component_names("x") == ["x_x", "x_y", "x_z"]


def test_unknown_column_message_lists_every_column() -> None:
    with pytest.raises(ValueError) as e:
        uamkit.component_names("nope")
    assert str(e.value) == f"unknown column 'nope' (known: {', '.join(uamkit.Result.COLUMNS)})"
    assert e.value.__cause__ is None and e.value.__suppress_context__


def test_per_joint_is_the_tables_flag() -> None:
    flags = {c["name"]: c["per_joint"] for c in uamkit.columns()}
    assert {n for n, f in flags.items() if f} >= {"theta", "theta_dot", "tau_joint"}
    for name, flag in flags.items():
        assert is_per_joint(name) is flag, name
    assert not is_per_joint("nope")
