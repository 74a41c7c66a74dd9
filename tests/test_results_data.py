"""Results as data (issue 9, item 5): one component naming from the core's column table
across CSV, Parquet, pandas, sweep tables and the CLI; units in the column metadata."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import uamkit
from uamkit import cli
from uamkit.cli import run as cli_run
from uamkit.sweep import metric_columns, sweep

pd = pytest.importorskip("pandas")
pq = pytest.importorskip("pyarrow.parquet")


@pytest.fixture(scope="module")
def result() -> uamkit.Result:
    return uamkit.simulate("paper-attitude-s1", duration=0.5)


def expected_header(joints: int = 0) -> list[str]:
    header: list[str] = []
    for c in uamkit.columns():
        header.extend(c["components"][:joints] if c["per_joint"] else c["components"])
    return header


def test_csv_header_and_values(result: uamkit.Result, tmp_path: Path) -> None:
    path = result.to_csv(tmp_path / "log.csv")
    with path.open(encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == expected_header()
    assert len(rows) == len(result) + 1
    k = rows[0].index("q_w")
    np.testing.assert_array_equal([float(r[k]) for r in rows[1:]], result.q[:, 0])
    k = rows[0].index("euler_psi")
    np.testing.assert_array_equal([float(r[k]) for r in rows[1:]], result.euler[:, 2])


def test_cli_log_csv_has_the_same_header(tmp_path: Path) -> None:
    out = tmp_path / "run"
    code = cli.main(["run", "hover", "--set", "duration=0.2", "--out", str(out)])
    assert code == 0
    header = (out / "log.csv").read_text(encoding="utf-8").splitlines()[0].split(",")
    assert header == expected_header()


def test_pandas_frame_has_units(result: uamkit.Result) -> None:
    df = result.to_pandas()
    assert list(df.columns) == expected_header()
    assert df.shape == (len(result), len(expected_header()))
    np.testing.assert_array_equal(df["x_z"].to_numpy(), result.x[:, 2])
    np.testing.assert_array_equal(df["mass"].to_numpy(), result.mass)
    assert df.attrs["units"]["x_z"] == "m"
    assert df.attrs["units"]["torque_y"] == "N·m"
    assert df.attrs["units"]["t"] == "s"
    assert df.attrs["columns"]["omega_x"] == {
        "unit": "rad/s",
        "frame": "B",
        "doc": "body rates Ω",
        "column": "omega",
    }
    assert uamkit.Scenario.from_toml(df.attrs["scenario"]) == result.scenario


def test_parquet_round_trip_with_field_metadata(result: uamkit.Result, tmp_path: Path) -> None:
    path = result.to_parquet(tmp_path / "log.parquet")
    table = pq.read_table(path)
    assert table.column_names == expected_header()
    assert table.num_rows == len(result)
    units = {c["name"]: c["unit"] for c in uamkit.columns()}
    for field in table.schema:
        meta = {k.decode(): v.decode() for k, v in field.metadata.items()}
        assert meta["unit"] == units[meta["column"]], field.name
        assert field.name in uamkit.component_names(meta["column"])
    meta = table.schema.metadata
    assert uamkit.Scenario.from_toml(meta[b"uamkit.scenario"].decode()) == result.scenario
    assert meta[b"uamkit.controller"].decode() == "proposed"
    assert b"scalar first" in meta[b"uamkit.quaternion"]
    # pandas reads the same numbers back, bit for bit.
    df = pd.read_parquet(path)
    np.testing.assert_array_equal(df.to_numpy(), result.to_pandas().to_numpy())
    np.testing.assert_array_equal(df[["q_w", "q_x", "q_y", "q_z"]].to_numpy(), result.q)


def test_sweep_and_cli_name_axes_the_same_way(tmp_path: Path) -> None:
    assert metric_columns("position_rmse") == [
        "position_rmse_x",
        "position_rmse_y",
        "position_rmse_z",
    ]
    assert metric_columns("attitude_max") == [
        "attitude_max_phi",
        "attitude_max_theta",
        "attitude_max_psi",
    ]
    assert metric_columns("thrust_rms") == ["thrust_rms"]
    s = sweep("hover", {"duration": [0.3, 0.5]}, samples=2)
    cols = s.columns()
    for name in ("position_rmse_x", "attitude_rmse_psi", "torque_rms_z", "estimate_rmse_y"):
        assert name in cols
    np.testing.assert_array_equal(cols["attitude_rmse_theta"], s.metric("attitude_rmse", 1))
    r = uamkit.simulate("hover", duration=0.3)
    text = cli_run.format_summary(r.summary())
    names = [line.split()[0] for line in text.splitlines()[1:]]
    assert "position_rmse_x" in names and "attitude_rmse_phi" in names
    assert "position_settling" in names
    line = next(x for x in text.splitlines() if x.startswith("position_rmse_y"))
    assert float(line.split()[-1]) == pytest.approx(r.rmse()["position"][1], rel=1e-5)


@pytest.mark.subprocess
def test_run_summary_json_is_unchanged_and_cli_prints_named_axes(tmp_path: Path) -> None:
    exe = [sys.executable, "-m", "uamkit.cli"]
    out = subprocess.run(
        [*exe, "run", "hover", "--set", "duration=0.2", "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
        check=True,
    )
    assert "position_rmse_z (m)" in out.stdout and "axis 1" not in out.stdout
    doc = json.loads((tmp_path / "o" / "summary.json").read_text(encoding="utf-8"))
    assert len(doc["summary"]["position_rmse"]) == 3


#: The plant FMU's variable (docs/fmu.md) for each log column it has; component i
#: (0-based) of a column is the FMU's element [i + 1].
FMU_NAMES = {
    "t": "time",
    "x": "X",
    "v": "V",
    "q": "q",
    "euler": "euler",
    "omega": "omega",
    "thrust": "f",
    "torque": "tau",
    "f_ext": "F_ext",
    "tau_ext": "tau_ext",
    "cog": "cog",
    "mass": "mass",
}


def results_table() -> str:
    """The column table of docs/results.md, from the core's table."""
    lines = [
        "| column | components | unit | frame | plant FMU | meaning |",
        "|---|---|---|---|---|---|",
    ]
    for c in uamkit.columns():
        if c["per_joint"]:
            comps = f"`{c['name']}_1`…`{c['name']}_n` (n joints; none when prescribed)"
        else:
            comps = ", ".join(f"`{n}`" for n in c["components"])
        fmu = FMU_NAMES.get(c["name"])
        if fmu is None:
            fmu_cell = "—"
        elif c["width"] == 1:
            fmu_cell = f"`{fmu}`"
        else:
            fmu_cell = f"`{fmu}[1]`…`{fmu}[{c['width']}]`"
        lines.append(
            f"| `{c['name']}` | {comps} | {c['unit']} | {c['frame']} | {fmu_cell} | {c['doc']} |"
        )
    return "\n".join(lines) + "\n"


@pytest.fixture(scope="module")
def actuated() -> uamkit.Result:
    return uamkit.simulate("hover-reach", duration=0.5)


def test_an_actuated_log_carries_one_column_per_joint(
    actuated: uamkit.Result, result: uamkit.Result, tmp_path: Path
) -> None:
    assert (actuated.joints, result.joints) == (3, 0)
    assert actuated.tau_joint.shape == (len(actuated), 3)
    assert result.theta.shape == (len(result), 0)
    path = actuated.to_csv(tmp_path / "log.csv")
    with path.open(encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == expected_header(3)
    assert rows[0][-3:] == ["joint_limit_1", "joint_limit_2", "joint_limit_3"]
    k = rows[0].index("tau_joint_2")
    np.testing.assert_array_equal([float(r[k]) for r in rows[1:]], actuated.tau_joint[:, 1])
    # The drive clamps the command: the applied torque never exceeds it in magnitude.
    assert np.all(np.abs(actuated.tau_joint) <= np.abs(actuated.tau_joint_cmd))
    units = actuated.units()
    assert (units["theta_dot_3"]["unit"], units["theta_dot_3"]["column"]) == ("rad/s", "theta_dot")
    assert "theta_1" not in result.units()
    table = pq.read_table(actuated.to_parquet(tmp_path / "log.parquet"))
    assert table.column_names == expected_header(3)
    np.testing.assert_array_equal(table.column("theta_ref_1").to_numpy(), actuated.theta_ref[:, 0])


def test_a_run_folder_of_an_actuated_run_loads_back(tmp_path: Path) -> None:
    from uamkit.animate import load_run

    code = cli.main(["run", "hover-reach", "--set", "duration=0.3", "--out", str(tmp_path / "r")])
    assert code == 0
    back = load_run(tmp_path / "r")
    again = uamkit.simulate("hover-reach", duration=0.3)
    assert back.joints == 3
    for name in ("theta", "tau_joint_cmd", "joint_saturated"):
        np.testing.assert_allclose(getattr(back, name), getattr(again, name), rtol=1e-12)


def test_docs_results_table_is_in_sync() -> None:
    doc = (Path(__file__).resolve().parents[1] / "docs" / "results.md").read_text("utf-8")
    begin, end = "<!-- columns: begin -->\n", "<!-- columns: end -->"
    assert begin in doc and end in doc
    table = doc.split(begin, 1)[1].split(end, 1)[0]
    assert table == results_table(), "regenerate docs/results.md from tests/test_results_data.py"
