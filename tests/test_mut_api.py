"""The public API (``uamkit``) and the output rules (``uamkit.output``): exact errors,
column names, the results of each entry point (found by mutation testing, TESTING.md)."""

from __future__ import annotations

import json
import os
import pickle
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import uamkit
from uamkit import _core, api, output
from uamkit.output import OutputFolderError
from uamkit.runs.overrides import with_overrides

# --- discovery, scenarios ---------------------------------------------------------


def test_names_of_scenarios_and_controllers() -> None:
    assert uamkit.controllers() == ["proposed", "baseline", "se3", "pid"]
    names = uamkit.scenarios()
    assert names == list(_core.builtin_scenarios()) and isinstance(names, list)
    assert names[:3] == ["paper-position", "paper-attitude-s1", "paper-attitude-s2"]
    assert {"hover", "paper-attitude-s1-gnss"} <= set(names)


def test_native_controller_classes_carry_their_type_and_gains() -> None:
    for cls, name in (
        (uamkit.Proposed, "proposed"),
        (uamkit.Baseline, "baseline"),
        (uamkit.Se3, "se3"),
        (uamkit.Pid, "pid"),
    ):
        c = cls()
        assert isinstance(c, uamkit.NativeController) and isinstance(c, cls)
        assert c.name == name
    hover = uamkit.load_scenario("hover")
    r = uamkit.simulate(hover, uamkit.Se3(hover, k_x=9.0), duration=1.0)
    assert r.scenario.to_dict()["controller"]["k_x"] == 9.0
    assert r.controller == "se3"
    with pytest.raises(uamkit.ScenarioError, match=r"controller\.k_x"):
        uamkit.Se3(k_x=-1.0)


def test_load_scenario_from_every_kind_of_source(tmp_path: Path) -> None:
    sc = uamkit.load_scenario("hover")
    assert uamkit.load_scenario(sc) is sc
    assert uamkit.load_scenario(sc.to_dict()) == sc
    text = sc.to_toml().replace('name = "hover"', 'name = "mine"')
    path = tmp_path / "mine.toml"
    path.write_text(text)
    for given in (path, str(path)):
        assert uamkit.load_scenario(given).name == "mine"
    # a path without the suffix: found because it exists
    bare = tmp_path / "noext"
    bare.write_text(text)
    assert uamkit.load_scenario(str(bare)).name == "mine"
    # a relative path with a separator that does not exist: a file error, not a name error
    with pytest.raises(uamkit.ScenarioError) as e:
        uamkit.load_scenario(os.path.join("nowhere", "x"))
    assert e.value.value is not None and "nowhere" in e.value.value
    assert e.value.field is None
    with pytest.raises(uamkit.ScenarioError) as e:
        uamkit.load_scenario(str(tmp_path / "missing.toml"))
    assert e.value.field is None and "missing.toml" in str(e.value)
    # a file named like a shipped scenario in the current folder: the name wins
    with pytest.raises(uamkit.ScenarioError) as e:
        uamkit.load_scenario("no-such")
    assert str(e.value) == (f"unknown scenario `no-such` (known: {', '.join(uamkit.scenarios())})")
    assert (e.value.field, e.value.value) == ("scenario", "no-such")


def test_a_shipped_name_wins_over_a_file_of_that_name(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "hover").write_text("not toml at all [")
    assert uamkit.load_scenario("hover").name == "hover"


def test_scenario_schema_is_the_cores() -> None:
    schema = uamkit.scenario_schema()
    assert schema == json.loads(_core.scenario_schema())
    assert schema["type"] == "object" and "plant" in schema["properties"]


def test_overrides_rule_double_underscore_and_python_values() -> None:
    sc = uamkit.load_scenario("paper-attitude-s1")
    got = with_overrides(
        sc,
        {"plant__body_mass": 2.0, "controller.tau_d": 0.07, "initial__position": [1, 2, 3]},
        "proposed",
    ).to_dict()
    assert got["plant"]["body_mass"] == 2.0
    assert got["controller"]["tau_d"] == 0.07 and got["controller"]["type"] == "proposed"
    assert got["initial"]["position"] == [1.0, 2.0, 3.0]
    same = with_overrides(sc, {"duration": 3.0}).to_dict()
    assert same["duration"] == 3.0 and same["controller"]["type"] == sc.controller
    # the controller type first, then the overrides: a gain of the new type is accepted
    se3 = with_overrides(sc, {"controller__k_x": 4.0}, "se3").to_dict()
    assert (se3["controller"]["type"], se3["controller"]["k_x"]) == ("se3", 4.0)


# --- columns ------------------------------------------------------------------------


def test_columns_are_fresh_copies_of_the_core_table() -> None:
    cols = uamkit.columns()
    assert cols == [dict(c) for c in _core.columns()]
    assert [c["name"] for c in cols] == list(uamkit.Result.COLUMNS)
    assert set(cols[0]) == {"name", "width", "unit", "frame", "doc", "components"}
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


# --- Result -------------------------------------------------------------------------


@pytest.fixture(scope="module")
def run() -> uamkit.Result:
    return uamkit.simulate("paper-attitude-s1", "baseline", duration=0.2)


def test_result_len_repr_rmse_summary(run: uamkit.Result) -> None:
    assert len(run) == 21 and isinstance(len(run), int)
    assert repr(run) == "Result(scenario='paper-attitude-s1', controller='baseline', rows=21)"
    rmse = run.rmse()
    s = run.summary()
    assert list(rmse) == ["position", "attitude"]
    assert rmse["position"].dtype == np.float64 and rmse["attitude"].dtype == np.float64
    assert rmse["position"].tolist() == list(s["position_rmse"])
    assert rmse["attitude"].tolist() == list(s["attitude_rmse"])
    # the RMSE of the logged errors, over all rows
    want = np.sqrt(np.mean((run.euler - run.euler_ref) ** 2, axis=0))
    assert np.allclose(rmse["attitude"], want, rtol=1e-9)
    s["position_rmse"] = None
    assert run.summary()["position_rmse"] is not None  # a copy


def test_result_table_csv_and_units(run: uamkit.Result, tmp_path: Path) -> None:
    header, table = run._table()
    want = [n for c in uamkit.Result.COLUMNS for n in uamkit.component_names(c)]
    assert header == want
    assert table.shape == (21, len(want)) and table.dtype == np.float64
    assert np.array_equal(table[:, header.index("t")], run.t)
    assert np.array_equal(table[:, header.index("q_y")], run.q[:, 2])
    assert np.array_equal(table[:, header.index("mass")], run.mass)
    out = run.to_csv(str(tmp_path / "log.csv"))
    assert out == tmp_path / "log.csv"
    lines = out.read_text().splitlines()
    assert lines[0] == ",".join(want)  # no comment marker before the header
    back = np.loadtxt(out, delimiter=",", skiprows=1)
    assert np.array_equal(back, table)  # 17 digits: exact
    units = run.units()
    assert list(units) == want
    assert units["omega_y"] == {
        "unit": "rad/s",
        "frame": "B",
        "doc": next(c["doc"] for c in uamkit.columns() if c["name"] == "omega"),
        "column": "omega",
    }
    assert units["t"]["unit"] == "s" and units["x_m_z"]["column"] == "x_m"


def test_result_to_pandas_and_parquet(run: uamkit.Result, tmp_path: Path) -> None:
    pd = pytest.importorskip("pandas")
    pq = pytest.importorskip("pyarrow.parquet")
    df = run.to_pandas()
    assert isinstance(df, pd.DataFrame)
    header, table = run._table()
    assert list(df.columns) == header and np.array_equal(df.to_numpy(), table)
    assert df.attrs["units"]["v_x"] == "m/s" and df.attrs["columns"] == run.units()
    assert df.attrs["scenario"] == run.scenario.to_toml()
    assert df.attrs["controller"] == "baseline"
    path = run.to_parquet(str(tmp_path / "log.parquet"))
    assert path == tmp_path / "log.parquet"
    t = pq.read_table(path)
    assert t.column_names == header
    assert np.array_equal(t.column("euler_psi").to_numpy(), run.euler[:, 2])
    meta = {k.decode(): v.decode() for k, v in t.schema.metadata.items()}
    assert meta["uamkit.scenario"] == run.scenario.to_toml()
    assert meta["uamkit.controller"] == "baseline"
    assert meta["uamkit.quaternion"] == "q_w, q_x, q_y, q_z: scalar first, body to world"
    field = {k.decode(): v.decode() for k, v in t.schema.field("tau_ext_z").metadata.items()}
    assert field == run.units()["tau_ext_z"]
    assert str(t.schema.field("t").type) == "double"


def test_result_animate_hands_its_options_to_the_renderer(
    run: uamkit.Result, monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    from uamkit import animate

    seen: list[Any] = []

    def fake_render(result: Any, out: Any, opts: Any, *, progress: bool) -> Path:
        seen.append((result, out, opts, progress))
        return Path(out)

    monkeypatch.setattr(animate, "render", fake_render)
    got = run.animate(tmp_path / "a.gif", fps=7, speed=2.0)
    assert got == tmp_path / "a.gif"
    ((result, out, opts, progress),) = seen
    assert result is run and out == tmp_path / "a.gif" and progress is False
    assert opts == animate.Options(fps=7, speed=2.0)
    run.animate(tmp_path / "b.gif", progress=True)
    assert seen[1][2] == animate.Options() and seen[1][3] is True


# --- simulate, run_batch ------------------------------------------------------------


class Hold:
    """A Python controller: hover thrust, level attitude."""

    def outer(self, t: float, state: Any, ref: Any, dt: float) -> Any:
        return 1.9 * 9.81, [0.0, 0.0, 0.0]

    def inner(self, t: float, state: Any, dt: float) -> Any:
        return [0.0, 0.0, 0.0]


def test_controller_names() -> None:
    assert api._controller_name(None) == ""
    assert api._controller_name("pid") == "pid"
    assert api._controller_name(uamkit.Baseline()) == "baseline"
    assert api._controller_name(Hold()) == "Hold"


def test_simulate_with_every_kind_of_controller() -> None:
    own = uamkit.simulate("hover", duration=0.5)
    assert own.controller == uamkit.load_scenario("hover").controller
    by_name = uamkit.simulate("hover", "pid", duration=0.5)
    assert by_name.controller == "pid" and by_name.scenario.controller == "pid"
    assert by_name.scenario.duration == 0.5 and len(by_name) == 51
    native = uamkit.simulate("hover", uamkit.Pid(), duration=0.5)
    assert np.array_equal(native.x, by_name.x)
    py = uamkit.simulate("hover", Hold(), duration=0.5, plant__body_mass=1.8)
    assert py.controller == "Hold"
    assert py.scenario.to_dict()["plant"]["body_mass"] == 1.8
    assert py.scenario.duration == 0.5
    # the inputs at the inner rate only when asked
    rec = uamkit.simulate("hover", "pid", duration=0.5, record_inputs=True)
    assert rec.inner_input.shape == (500, 4) and len(by_name.inner_input) == 0


def test_divergence_carries_the_partial_result() -> None:
    class Spin(Hold):
        def inner(self, t: float, state: Any, dt: float) -> Any:
            return [50.0, 0.0, 0.0]

    with pytest.raises(uamkit.DivergenceError) as e:
        uamkit.simulate("hover", Spin(), duration=10.0)
    r = e.value.result
    assert isinstance(r, uamkit.Result) and r.controller == "Spin"
    assert r.scenario.name == "hover" and 0 < len(r) < 1001
    with pytest.raises(uamkit.DivergenceError) as e:
        uamkit.simulate("paper-attitude-s1-gnss", "proposed", duration=5.0)
    r = e.value.result
    assert isinstance(r, uamkit.Result) and r.controller == "proposed"
    assert r.scenario.name == "paper-attitude-s1-gnss" and 0 < len(r) < 501
    assert e.value.time is not None and r.t[-1] <= e.value.time


def test_batch_item_errors_are_exact() -> None:
    with pytest.raises(TypeError) as e:
        api._batch_item(("hover",))
    assert str(e.value) == (
        "expected a scenario, (scenario, controller) or (scenario, controller, overrides), "
        "got a tuple of 1"
    )
    with pytest.raises(TypeError) as e:
        api._batch_item(("hover", None, {}, 4))
    assert str(e.value).endswith("got a tuple of 4")
    with pytest.raises(TypeError) as e:
        api._batch_item(("hover", "pid", [("duration", 1.0)]))
    assert str(e.value) == "overrides must be a mapping, got list"

    class NoInner:
        def outer(self) -> None: ...

        def __repr__(self) -> str:
            return "<NoInner>"

    with pytest.raises(TypeError) as e:
        api._batch_item(("hover", NoInner()))
    assert str(e.value) == (
        "controller <NoInner> is neither a name, a NativeController nor an object with "
        "outer/inner methods (no `inner`)"
    )

    class NotCallable:
        outer = 3
        inner = 4

        def __repr__(self) -> str:
            return "<NC>"

    with pytest.raises(TypeError, match=r"\(no `outer`\)$"):
        api._batch_item(("hover", NotCallable()))


def test_batch_items_of_every_form() -> None:
    sc, obj = api._batch_item("hover")
    assert (sc.name, obj) == ("hover", None)
    sc, obj = api._batch_item(("hover", None))
    assert sc.controller == uamkit.load_scenario("hover").controller and obj is None
    sc, obj = api._batch_item(("hover", "se3", {"duration": 2.0}))
    assert (sc.controller, sc.duration, obj) == ("se3", 2.0, None)
    sc, obj = api._batch_item(("hover", uamkit.Pid()))
    assert sc.controller == "pid" and obj is None
    hold = Hold()
    sc, obj = api._batch_item(("hover", hold, {"duration": 1.5}))
    assert obj is hold and sc.duration == 1.5


def test_run_batch_refuses_a_single_scenario() -> None:
    for single, kind in (
        ("hover", "str"),
        (b"hover", "bytes"),
        (Path("hover.toml"), "PosixPath"),
        ({"name": "x"}, "dict"),
        (uamkit.load_scenario("hover"), "Scenario"),
        ({"name": "x" * 100}, "dict"),
    ):
        with pytest.raises(TypeError) as e:
            uamkit.run_batch(single)  # type: ignore[arg-type]
        shown = f"{single!r:.60}"
        assert str(e.value) == (
            f"run_batch takes an iterable of scenarios (e.g. a list), got a single {kind} "
            f"{shown}; write run_batch([...])"
        ), kind
    assert len(f"{ {'name': 'x' * 100}!r:.60}") == 60  # a long one is cut


def test_run_batch_mixes_native_and_python_items_in_order() -> None:
    items: list[Any] = [
        ("hover", Hold(), {"duration": 0.3}),
        ("hover", "pid", {"duration": 0.2}),
        uamkit.load_scenario("hover").with_override("duration", "0.1"),
    ]
    out = uamkit.run_batch(items, workers=1)
    assert [(r.controller, len(r)) for r in out] == [
        ("Hold", 31),
        ("pid", 21),
        (uamkit.load_scenario("hover").controller, 11),
    ]
    assert np.array_equal(out[0].x, uamkit.simulate("hover", Hold(), duration=0.3).x)
    assert np.array_equal(out[1].x, uamkit.simulate("hover", "pid", duration=0.2).x)
    assert uamkit.run_batch([]) == []


def test_run_batch_errors_name_the_item() -> None:
    with pytest.raises(TypeError) as e:
        uamkit.run_batch(["hover", ("hover",)])
    assert str(e.value).startswith("scenario #1: expected a scenario,")
    with pytest.raises(uamkit.ScenarioError) as e:
        uamkit.run_batch(["hover", "hover", "nope"])
    assert str(e.value).startswith("scenario #2: unknown scenario `nope`")
    assert e.value.value == "nope"
    with pytest.raises(uamkit.ScenarioError) as e:
        uamkit.run_batch([("hover", "pid", {"plant.body_mass": -1.0})])
    assert str(e.value).startswith("scenario #0: invalid value for `plant.body_mass`")

    class Boom(Hold):
        def inner(self, t: float, state: Any, dt: float) -> Any:
            raise RuntimeError("boom")

    with pytest.raises(uamkit.ControllerError) as ce:
        uamkit.run_batch([("hover", "pid", {"duration": 0.1}), ("hover", Boom())])
    assert str(ce.value).startswith("scenario #1: ")
    assert isinstance(ce.value.__cause__, RuntimeError)


# --- output: atomic files -----------------------------------------------------------


def _names(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def _dead_pid() -> int:
    out = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"],
        capture_output=True,
        text=True,
        check=True,
    )
    return int(out.stdout)


def test_temporary_names(tmp_path: Path) -> None:
    a = output._tmp_sibling(tmp_path / "res", ".tag-")
    b = output._tmp_sibling(tmp_path / "res", ".tag-")
    assert a.parent == tmp_path and a != b
    prefix = f".res.tag-{os.getpid()}-"
    assert a.name.startswith(prefix) and len(a.name) == len(prefix) + 8
    int(a.name[len(prefix) :], 16)
    with output.atomic_path(tmp_path / "f.csv") as tmp:
        assert tmp.name.startswith(f".f.csv.part-{os.getpid()}-") and tmp.name.endswith(".csv")
        assert len(tmp.name) == len(f".f.csv.part-{os.getpid()}-") + 8 + 4
        tmp.write_text("x")


def test_write_atomic_text_bytes_and_the_writer_that_writes_nothing(tmp_path: Path) -> None:
    target = tmp_path / "t.txt"
    assert output.write_atomic(str(target), "é") == target
    assert target.read_bytes() == "é".encode()
    output.write_atomic(target, b"\x00\x01")
    assert target.read_bytes() == b"\x00\x01"
    with pytest.raises(OSError) as e, output.atomic_path(target):
        pass
    assert str(e.value) == f"the writer of '{target}' wrote no file"
    assert _names(tmp_path) == ["t.txt"]
    # a folder where the file should be: not a file, refused the same way
    with pytest.raises(OSError, match="wrote no file"), output.atomic_path(target) as tmp:
        tmp.mkdir()
    assert target.read_bytes() == b"\x00\x01"


def test_read_manifest_only_of_a_json_object(tmp_path: Path) -> None:
    assert output.read_manifest(tmp_path) is None
    (tmp_path / "manifest.json").write_text("[1, 2]")
    assert output.read_manifest(str(tmp_path)) is None
    (tmp_path / "manifest.json").write_text('{"kind": "run"}')
    assert output.read_manifest(tmp_path) == {"kind": "run"}
    (tmp_path / "manifest.json").write_bytes(b"\xff\xfe")
    assert output.read_manifest(tmp_path) is None


def test_pid_alive_and_writer_gone(monkeypatch: pytest.MonkeyPatch) -> None:
    dead = _dead_pid()
    assert output._pid_alive(os.getpid()) is True
    assert output._pid_alive(dead) is False
    assert output._writer_gone(f".res.uamkit-staging-{dead}-ab12", ".res", ".uamkit-staging-")
    assert not output._writer_gone(
        f".res.uamkit-staging-{os.getpid()}-ab12", ".res", ".uamkit-staging-"
    )
    assert not output._writer_gone(f".other.uamkit-staging-{dead}-a", ".res", ".uamkit-staging-")
    assert not output._writer_gone(".res.uamkit-staging-x12-ab", ".res", ".uamkit-staging-")
    assert output._writer_gone(f".res.uamkit-old-{dead}", ".res", ".uamkit-old-")

    def denied(pid: int, sig: int) -> None:
        raise PermissionError

    monkeypatch.setattr(output.os, "kill", denied)
    assert output._pid_alive(dead) is True  # someone else's process: alive


def test_stale_siblings_of_dead_writers_are_removed(tmp_path: Path) -> None:
    dead = _dead_pid()
    names = [
        f".res.uamkit-staging-{dead}-aa",
        f".res.uamkit-old-{dead}-bb",
        f".res.uamkit-staging-{os.getpid()}-cc",  # a live writer
        f".other.uamkit-staging-{dead}-dd",  # another folder's
        "res2",
    ]
    for n in names:
        (tmp_path / n).mkdir()
        (tmp_path / n / "f").write_text("x")
    output._remove_stale(tmp_path / "res")
    assert _names(tmp_path) == sorted(names[2:])
    output._remove_stale(tmp_path / "nowhere" / "res")  # a missing parent: nothing to do


def test_remove_stale_parts_of_files(tmp_path: Path) -> None:
    dead = _dead_pid()
    keep = [
        f".a.csv.part-{os.getpid()}-11.csv",  # live writer
        f"a.csv.part-{dead}-11.csv",  # not hidden: not ours
        f".b.csv.tmp-{dead}-11.csv",  # not a part
        "plain.txt",
    ]
    gone = [f".a.csv.part-{dead}-22.csv", f".chunk-1.parquet.part-{dead}-33.parquet"]
    for n in keep + gone:
        (tmp_path / n).write_text("x")
    (tmp_path / f".dir.part-{dead}-44").mkdir()  # a folder is never removed
    output.remove_stale_parts(tmp_path, "chunk-")
    assert f".chunk-1.parquet.part-{dead}-33.parquet" not in _names(tmp_path)
    assert f".a.csv.part-{dead}-22.csv" in _names(tmp_path)
    output.remove_stale_parts(str(tmp_path))
    assert _names(tmp_path) == sorted([*keep, f".dir.part-{dead}-44"])
    output.remove_stale_parts(tmp_path / "missing")


# --- output: result folders ---------------------------------------------------------


def test_check_replaceable_messages(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    assert output.check_replaceable(tmp_path / "new", "run") == tmp_path / "new"
    (tmp_path / "empty").mkdir()
    assert output.check_replaceable(tmp_path / "empty", "run") == tmp_path / "empty"
    (tmp_path / "file").write_text("")
    with pytest.raises(OutputFolderError) as e:
        output.check_replaceable(tmp_path / "file", "run")
    assert str(e.value) == f"output folder '{tmp_path / 'file'}' exists and is not a folder"
    assert e.value.path == str(tmp_path / "file")
    monkeypatch.chdir(tmp_path / "empty")
    for given in (".", str(tmp_path)):
        with pytest.raises(OutputFolderError) as e:
            output.check_replaceable(given, "run")
        assert str(e.value) == (
            f"output folder '{given}' is the current folder or holds it; name a subfolder"
        )
        assert e.value.path == given
    monkeypatch.chdir(tmp_path)
    many = tmp_path / "many"
    many.mkdir()
    for i in range(7):
        (many / f"f{i}").write_text("")
    with pytest.raises(OutputFolderError) as e:
        output.check_replaceable("many", "run")
    assert str(e.value) == (
        f"output folder '{many}' holds files uamkit did not write (f0, f1, f2, f3, f4 and 2 "
        "more); choose a new or empty folder, or remove them"
    )
    assert e.value.path == str(many)
    for i in range(2, 7):
        (many / f"f{i}").unlink()
    with pytest.raises(OutputFolderError, match=r"did not write \(f0, f1\);"):
        output.check_replaceable(many, "run")


def test_check_replaceable_accepts_what_its_manifest_lists(tmp_path: Path) -> None:
    out = tmp_path / "res"
    (out / "sub" / "deep").mkdir(parents=True)
    (out / "sub" / "deep" / "a.txt").write_text("")
    (out / "log.csv").write_text("")
    manifest = {"kind": "run", "files": ["log.csv", "sub/deep/a.txt"]}
    (out / "manifest.json").write_text(json.dumps(manifest))
    assert output.check_replaceable(out, "run") == out
    (out / "sub" / "b.txt").write_text("")  # a file in the subfolder the manifest omits
    with pytest.raises(OutputFolderError, match=r"\(sub\)"):
        output.check_replaceable(out, "run")
    (out / "sub" / "b.txt").unlink()
    (out / "emptydir").mkdir()  # a folder with no files at all is not listed either
    with pytest.raises(OutputFolderError, match=r"\(emptydir\)"):
        output.check_replaceable(out, "run")
    (out / "emptydir").rmdir()
    (out / "manifest.json").write_text('{"kind": "run", "files": []}')  # lists nothing
    with pytest.raises(OutputFolderError, match=r"\(log.csv, sub\);"):
        output.check_replaceable(out, "run")
    (out / "manifest.json").write_text("{}")  # an empty object is no manifest
    with pytest.raises(OutputFolderError, match=r"\(log.csv, manifest.json, sub\);"):
        output.check_replaceable(out, "run")


def test_all_listed(tmp_path: Path) -> None:
    (tmp_path / "d").mkdir()
    (tmp_path / "d" / "x").write_text("")
    assert output._all_listed(tmp_path / "d", tmp_path, {"d/x"})
    assert not output._all_listed(tmp_path / "d", tmp_path, {"d/y"})
    assert not output._all_listed(tmp_path / "d" / "x", tmp_path, {"d/x"})  # not a folder
    (tmp_path / "link").symlink_to(tmp_path / "d")
    assert not output._all_listed(tmp_path / "link", tmp_path, {"link/x", "d/x"})


def test_staged_folder_manifest(tmp_path: Path) -> None:
    import datetime as dt

    out = tmp_path / "a" / "res"  # the parent is made
    before = dt.datetime.now(dt.timezone.utc).replace(microsecond=0)
    with output.staged_folder(str(out), kind="sweep", info={"status": "diverged", "n": 2}) as st:
        assert st.parent == out.parent and st.name.startswith(f".res.uamkit-staging-{os.getpid()}-")
        (st / "z.txt").write_text("")
        (st / "d").mkdir()
        (st / "d" / "a.txt").write_text("")
    text = (out / "manifest.json").read_text()
    assert text.endswith("}\n") and text.startswith('{\n  "uamkit_manifest": 1,')
    doc = json.loads(text)
    assert list(doc) == ["uamkit_manifest", "kind", "status", "written", "files", "n"]
    assert doc["uamkit_manifest"] == output.MANIFEST_VERSION == 1
    assert (doc["kind"], doc["status"], doc["n"]) == ("sweep", "diverged", 2)
    assert doc["files"] == ["d/a.txt", "z.txt"]  # files only, relative, sorted
    written = dt.datetime.fromisoformat(doc["written"])
    assert written.tzinfo is not None and written.microsecond == 0
    assert before <= written <= dt.datetime.now(dt.timezone.utc)
    assert _names(out.parent) == ["res"]
    with output.staged_folder(out, kind="sweep"):  # the same kind replaces it (issue 28)
        pass
    assert output.read_manifest(out)["status"] == "complete"  # type: ignore[index]
    assert output.read_manifest(out)["files"] == []  # type: ignore[index]


def test_swap_in_restores_the_old_folder_when_the_rename_fails(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "res"
    out.mkdir()
    (out / "old.txt").write_text("old")
    stage = tmp_path / "stage"
    stage.mkdir()
    real = os.replace
    calls: list[tuple[str, str]] = []

    def flaky(a: Any, b: Any) -> None:
        calls.append((Path(a).name, Path(b).name))
        if Path(a) == stage:
            raise OSError("rename failed")
        real(a, b)

    monkeypatch.setattr(output.os, "replace", flaky)
    with pytest.raises(OSError, match="rename failed"):
        output._swap_in(stage, out)
    assert (out / "old.txt").read_text() == "old"
    assert _names(tmp_path) == ["res", "stage"]
    assert calls[0][0] == "res" and calls[0][1].startswith(".res.uamkit-old-")
    monkeypatch.setattr(output.os, "replace", real)
    (stage / "new.txt").write_text("new")
    output._swap_in(stage, out)
    assert _names(tmp_path) == ["res"] and _names(out) == ["new.txt"]
    # no old folder: a plain rename
    stage.mkdir()
    output._swap_in(stage, tmp_path / "fresh")
    assert _names(tmp_path) == ["fresh", "res"]


def test_output_folder_error_pickles_with_its_path() -> None:
    e = OutputFolderError("msg", path="/x")
    back = pickle.loads(pickle.dumps(e))
    assert isinstance(back, OutputFolderError) and isinstance(back, uamkit.UamkitError)
    assert (str(back), back.path) == ("msg", "/x")
    assert OutputFolderError("m").path is None
