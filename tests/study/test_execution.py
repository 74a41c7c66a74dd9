"""Running a campaign: overrides, the re-run command, chunks, one chunk's rows, the Dask
client and scheduling (with stand-ins for distributed), and every option of
``study.run`` reaching the run (found by mutation testing)."""

from __future__ import annotations

import contextlib
import math
import pickle
from collections.abc import Iterator
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

import uamkit
from uamkit import progress, study
from uamkit.output import OutputFolderError, read_manifest
from uamkit.runs import backends, batch, overrides
from uamkit.runs.metrics import all_columns, summary_row
from uamkit.runs.sampling import draw
from uamkit.study import execution as ex
from uamkit.study.spec import CampaignError, ControllerSpec, parse

SOFT = ControllerSpec("soft", "se3", (("k_x", 4.0), ("k_v", [1.0, 2.0, 3.0])))


def doc(**changes: Any) -> dict[str, Any]:
    d: dict[str, Any] = {
        "name": "ex",
        "scenario": "hover",
        "controllers": ["proposed", {"type": "se3", "label": "soft", "gains": {"k_x": 4.0}}],
        "samples": 5,
        "chunk_size": 2,
        "seed": 4,
        "set": {"duration": 0.2},
        "vary": {
            "payload.mass": {"distribution": "uniform", "low": 0.0, "high": 0.5},
            "plant.thrust_line": {"distribution": "choice", "values": ["through-cog"]},
        },
    }
    d.update(changes)
    return d


def test_overrides_in_order_as_toml_literals() -> None:
    assert overrides.sample_items(
        ["a", "b", "c", "d", "e"],
        [np.float64(0.1), np.int64(3), np.bool_(True), "x", 1.5],
    ) == [("a", "0.1"), ("b", "3"), ("c", "true"), ("d", '"x"'), ("e", "1.5")]
    assert (
        overrides.plain(np.float64(0.5)) == 0.5 and type(overrides.plain(np.float64(0.5))) is float
    )
    assert type(overrides.plain(np.int64(2))) is int and overrides.plain("s") == "s"
    with pytest.raises(ValueError):
        overrides.sample_items(["a"], [1.0, 2.0])
    assert ex.override_items(SOFT, [("duration", "1.0")], ["payload.mass"], [0.25]) == [
        ("duration", "1.0"),
        ("controller.k_x", "4.0"),
        ("controller.k_v", "[1.0, 2.0, 3.0]"),
        ("payload.mass", "0.25"),
    ]
    base = uamkit.load_scenario("hover")
    sc = ex.sample_scenario(
        base,
        ControllerSpec("soft", "se3", (("k_x", 4.0),)),
        [("duration", "1.5")],
        ["payload.mass"],
        [0.25],
    ).to_dict()
    assert sc["controller"]["type"] == "se3" and sc["controller"]["k_x"] == 4.0
    assert sc["duration"] == 1.5 and sc["payload"]["mass"] == 0.25


def test_the_rerun_command() -> None:
    c = parse(doc())
    argv = ex.rerun_command(c, c.controllers[1], [0.125, "through-cog"])
    assert argv == [
        "uamkit",
        "run",
        "hover",
        "--controller",
        "se3",
        "--set",
        "duration=0.2",
        "--set",
        "controller.k_x=4.0",
        "--set",
        "payload.mass=0.125",
        "--set",
        'plant.thrust_line="through-cog"',
    ]
    assert ex.shell_command(["a b", "c", 'd="e"']) == "'a b' c 'd=\"e\"'"


def test_error_texts() -> None:
    assert batch._error_text(ValueError("scenario #3: simulation  diverged\n  at t")) == (
        "simulation diverged at t"
    )
    assert batch._error_text(ValueError("scenario #3 without colon")) == "scenario #3 without colon"
    assert batch._error_text(ValueError("other: scenario #1: x")) == "other: scenario #1: x"
    assert batch._error_text(ValueError("scenario #1: a: b")) == "a: b"


def test_study_run_error_pickles_with_its_usage() -> None:
    e = backends.StudyRunError("boom")
    assert e.usage is False and str(e) == "boom" and isinstance(e, uamkit.UamkitError)
    u = pickle.loads(pickle.dumps(backends.StudyRunError("bad address", usage=True)))
    assert type(u) is backends.StudyRunError and str(u) == "bad address" and u.usage is True
    assert backends.BACKENDS == ("local", "dask")


def test_chunk_tasks_cover_the_samples_in_order() -> None:
    c = parse(doc())
    params = {
        "payload.mass": np.array([0.0, 0.1, 0.2, 0.3, 0.4]),
        "plant.thrust_line": np.array(["through-cog"] * 5, dtype=object),
    }
    tasks = ex.chunk_tasks(c, params, 3)
    assert [(t.index, t.start, len(t.rows)) for t in tasks] == [(0, 0, 2), (1, 2, 2), (2, 4, 1)]
    assert tasks[1].rows == ((0.2, "through-cog"), (0.3, "through-cog"))
    assert type(tasks[1].rows[0][0]) is float
    for t in tasks:
        assert t.source == ("builtin", "hover") and t.settings == (("duration", "0.2"),)
        assert t.controllers == c.controllers and t.keys == ("payload.mass", "plant.thrust_line")
        assert t.threads == 3
    assert ex.chunk_tasks(parse(doc(samples=4)), params, None)[-1].rows[-1][0] == 0.3
    assert len(ex.chunk_tasks(parse(doc(samples=4)), params, None)) == 2
    assert ex.ChunkTask(0, 0, ("builtin", "hover"), (), (), (), ()).threads is None


def test_validate_samples_names_sample_controller_and_field() -> None:
    c = parse(doc(samples=3))
    params = {
        "payload.mass": np.array([0.1, 0.2, -1.0]),
        "plant.thrust_line": np.array(["through-cog"] * 3, dtype=object),
    }
    with pytest.raises(CampaignError) as e:
        ex.validate_samples(c, params)
    inner = uamkit.load_scenario("hover")
    with pytest.raises(uamkit.ScenarioError) as direct:
        inner.with_overrides("proposed", [("payload.mass", "-1.0")])
    assert str(e.value) == f"sample 2, controller proposed: {' '.join(str(direct.value).split())}"
    assert (e.value.field, e.value.value, e.value.expected) == (
        "payload.mass",
        "-1",
        "a finite mass >= 0 kg",
    )
    params["payload.mass"][2] = 0.3
    ex.validate_samples(c, params)
    # the second controller is checked too
    params["plant.thrust_line"][1] = "nowhere"
    c2 = parse(doc(samples=3, controllers=[{"type": "se3", "label": "soft", "gains": {"k_x": -1}}]))
    with pytest.raises(CampaignError, match=r"^sample 0, controller soft: "):
        ex.validate_samples(c2, params)


def test_a_chunk_is_every_sample_times_every_controller(tmp_path: Path) -> None:
    scenario = tmp_path / "s.toml"
    scenario.write_text(uamkit.load_scenario("hover").to_toml())
    wild = {"type": "proposed", "label": "wild", "gains": {"epsilon": 1e-5}}
    c = parse(doc(scenario=str(scenario), controllers=["proposed", wild]))
    task = ex.ChunkTask(
        3,
        7,
        c.scenario_source(),
        c.settings,
        c.controllers,
        ("payload.mass",),
        ((0.1,), (0.2,)),
        1,
    )
    cols = ex.run_chunk(task)
    assert list(cols) == ["sample", "controller", "payload.mass", "error_type", "error"] + (
        all_columns()
    )
    assert cols["sample"] == [7, 7, 8, 8]
    assert cols["controller"] == ["proposed", "wild", "proposed", "wild"]
    assert cols["payload.mass"] == [0.1, 0.1, 0.2, 0.2]
    # the wild gains diverge: a row with its error, not an exception
    assert cols["error_type"] == [None, "DivergenceError", None, "DivergenceError"]
    assert cols["error"][0] is None and cols["error"][2] is None
    for err in (cols["error"][1], cols["error"][3]):
        assert err.startswith("simulation diverged at t = ") and "scenario #" not in err
    for i in (0, 2):
        values = [cols["payload.mass"][i]]
        sc = ex.sample_scenario(
            uamkit.load_scenario("hover"), c.controllers[0], c.settings, task.keys, values
        )
        direct = summary_row(uamkit.simulate(sc).summary())
        assert {k: cols[k][i] for k in all_columns()} == pytest.approx(direct, nan_ok=True)
    assert cols["thrust_rms"][0] != cols["thrust_rms"][2]
    assert all(math.isnan(cols[k][i]) for k in all_columns() for i in (1, 3))
    hover = uamkit.load_scenario("hover").to_dict()
    assert ex._load_source(("toml", scenario.read_text())).to_dict() == hover
    assert ex._load_source(("builtin", "hover")).to_dict() == hover


def test_run_local_runs_every_chunk_in_order() -> None:
    seen: list[int] = []
    tasks = [ex.ChunkTask(k, 0, ("builtin", "hover"), (), (), (), ()) for k in (2, 0, 1)]
    ex.run_chunks(tasks, lambda t, cols: seen.append(t.index))
    assert seen == [2, 0, 1]


# --- Dask, with stand-ins for distributed ---------------------------------------------


class FakeFuture:
    def __init__(self, fn: Any, task: Any, key: str, fail: BaseException | None) -> None:
        self.key, self.fn, self.task, self.fail = key, fn, task, fail
        self.released = False

    def result(self) -> Any:
        if self.fail is not None:
            raise self.fail
        return {"index": self.task.index}

    def release(self) -> None:
        self.released = True


class FakeClient:
    def __init__(self, nthreads: dict[str, int], fail_on: int | None = None) -> None:
        self._nthreads = nthreads
        self.fail_on = fail_on
        self.submitted: list[tuple[str, dict[str, Any]]] = []
        self.futures: list[FakeFuture] = []
        self.in_flight = 0
        self.most_in_flight = 0

    def nthreads(self) -> dict[str, int]:
        return self._nthreads

    def submit(self, fn: Any, task: Any, *, key: str, **kw: Any) -> FakeFuture:
        from distributed.scheduler import KilledWorker

        self.submitted.append((key, kw))
        worker = SimpleNamespace(address="tcp://w:1")
        fail = KilledWorker(key, worker, 3) if task.index == self.fail_on else None
        fut = FakeFuture(fn, task, key, fail)
        self.futures.append(fut)
        self.in_flight += 1
        self.most_in_flight = max(self.most_in_flight, self.in_flight)
        return fut


class FakeAsCompleted:
    """Completes the futures first in, first out."""

    def __init__(self, client: FakeClient, futures: list[FakeFuture]) -> None:
        self.client, self.queue = client, list(futures)

    def add(self, fut: FakeFuture) -> None:
        self.queue.append(fut)

    def __iter__(self) -> Iterator[FakeFuture]:
        while self.queue:
            fut = self.queue.pop(0)
            self.client.in_flight -= 1
            yield fut


def tasks(n: int) -> list[ex.ChunkTask]:
    return [ex.ChunkTask(k, 2 * k, ("builtin", "hover"), (), (), (), ()) for k in range(n)]


@pytest.mark.parametrize("nthreads, window", [({"a": 2, "b": 1}, 6), ({}, 2), ({"a": 1}, 2)])
def test_dask_keeps_two_chunks_per_thread_in_flight(
    monkeypatch: pytest.MonkeyPatch, nthreads: dict[str, int], window: int
) -> None:
    import distributed

    client = FakeClient(nthreads)
    monkeypatch.setattr(distributed, "as_completed", lambda futs: FakeAsCompleted(client, futs))
    done: list[tuple[int, Any]] = []
    ex.run_chunks(tasks(9), lambda t, rows: done.append((t.index, rows)), client=client, tag="T")
    assert done == [(k, {"index": k}) for k in range(9)]
    assert client.most_in_flight == window
    assert [k for k, _ in client.submitted] == [f"uamkit-study-T-chunk-{k}" for k in range(9)]
    assert all(kw == {"pure": False, "retries": 2} for _, kw in client.submitted)
    assert all(f.fn is ex.run_chunk and f.released for f in client.futures)


def test_dask_default_tag_and_dead_workers(monkeypatch: pytest.MonkeyPatch) -> None:
    import distributed

    client = FakeClient({"a": 1}, fail_on=1)
    monkeypatch.setattr(distributed, "as_completed", lambda futs: FakeAsCompleted(client, futs))
    done: list[int] = []
    with pytest.raises(backends.StudyRunError) as e:
        ex.run_chunks(tasks(3), lambda t, rows: done.append(t.index), client=client)
    assert done == [0]
    killed = client.futures[1].fail
    assert str(e.value) == (
        f"chunk 1: its workers kept dying ({killed}); the finished chunks are kept, continue "
        "with --resume"
    )
    assert e.value.__cause__ is killed and "tcp://w:1" in str(killed)
    assert e.value.usage is False
    assert client.submitted[0][0] == "uamkit-study-campaign-chunk-0"


class Recorder:
    """Stands in for distributed.Client and LocalCluster, recording how they are made."""

    made: list[tuple[str, tuple[Any, ...], dict[str, Any]]] = []
    closed: list[str] = []
    fail: BaseException | None = None

    def __init__(self, kind: str, *args: Any, **kw: Any) -> None:
        if kind == "Client" and Recorder.fail is not None:
            raise Recorder.fail
        self.kind = kind
        Recorder.made.append((kind, args, kw))

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, *exc: Any) -> None:
        Recorder.closed.append(self.kind)


@pytest.fixture
def fake_distributed(monkeypatch: pytest.MonkeyPatch) -> type[Recorder]:
    import distributed

    Recorder.made, Recorder.closed, Recorder.fail = [], [], None
    monkeypatch.setattr(distributed, "Client", lambda *a, **k: Recorder("Client", *a, **k))
    monkeypatch.setattr(
        distributed, "LocalCluster", lambda *a, **k: Recorder("LocalCluster", *a, **k)
    )
    return Recorder


def test_dask_client_of_a_local_cluster(fake_distributed: type[Recorder]) -> None:
    with backends.dask_client() as c:
        assert c.kind == "Client"
    cluster_kw = {
        "n_workers": 2,
        "threads_per_worker": 1,
        "processes": True,
        "host": "127.0.0.1",
        "dashboard_address": ":0",
    }
    kind, args, kw = fake_distributed.made[0]
    assert (kind, args, kw) == ("LocalCluster", (), cluster_kw)
    kind, args, kw = fake_distributed.made[1]
    assert kind == "Client" and args[0].kind == "LocalCluster" and kw == {}
    assert sorted(fake_distributed.closed) == ["Client", "LocalCluster"]
    fake_distributed.made.clear()
    with backends.dask_client(workers=3, processes=False):
        pass
    assert fake_distributed.made[0][2] == {**cluster_kw, "n_workers": 3, "processes": False}


def test_dask_client_of_a_scheduler(fake_distributed: type[Recorder]) -> None:
    with backends.dask_client("tcp://h:1", timeout=2.5) as c:
        assert c.kind == "Client"
    assert fake_distributed.made == [("Client", ("tcp://h:1",), {"timeout": "2.5s"})]
    assert fake_distributed.closed == ["Client"]
    fake_distributed.made.clear()
    with backends.dask_client("tcp://h:1"):
        pass
    assert fake_distributed.made[0][2] == {"timeout": "10.0s"}
    for exc in (OSError("no\n  route"), TimeoutError("no route"), ValueError("x"), TypeError("y")):
        fake_distributed.fail = exc
        with pytest.raises(backends.StudyRunError) as e:
            with backends.dask_client("tcp://h:1"):
                pass
        assert e.value.usage is True
        assert (
            str(e.value)
            == f"cannot reach the Dask scheduler at 'tcp://h:1': {' '.join(str(exc).split())}"
        )
    # a client of your own is used as it is, whatever else is given
    mine = object()
    with backends.dask_client("tcp://h:1", mine, 5) as c:
        assert c is mine


def test_dask_client_without_distributed(monkeypatch: pytest.MonkeyPatch) -> None:
    import sys

    monkeypatch.setitem(sys.modules, "distributed", None)
    with pytest.raises(backends.StudyRunError) as e:
        with backends.dask_client():
            pass
    assert str(e.value) == "backend 'dask' needs dask.distributed: pip install 'uamkit[dask]'"
    assert e.value.usage is True
    mine = object()
    with backends.dask_client(client=mine) as c:  # no import needed
        assert c is mine


# --- study.run: every option reaches the run ------------------------------------------


@pytest.mark.parametrize("name", ["chunk_size", "samples", "workers", "threads"])
def test_run_refuses_counts_below_one(name: str, tmp_path: Path) -> None:
    with pytest.raises(CampaignError) as e:
        study.run(doc(), tmp_path / "o", **{name: 0})
    assert str(e.value) == f"invalid value for `{name}`: 0 (expected an integer >= 1)"
    assert (e.value.field, e.value.value, e.value.expected) == (name, "0", "an integer >= 1")
    assert not (tmp_path / "o").exists()


def test_run_refuses_backends(tmp_path: Path) -> None:
    with pytest.raises(backends.StudyRunError) as e:
        study.run(doc(), tmp_path / "o", backend="spark")
    assert str(e.value) == "invalid value for `backend`: 'spark' (expected local or dask)"
    assert e.value.usage
    for kw in ({"scheduler": "tcp://h:1"}, {"client": object()}):
        with pytest.raises(backends.StudyRunError) as e:
            study.run(doc(), tmp_path / "o", **kw)
        assert str(e.value) == "a scheduler or a client needs backend 'dask'" and e.value.usage
    assert not (tmp_path / "o").exists()


@pytest.fixture
def recorded(monkeypatch: pytest.MonkeyPatch) -> dict[str, Any]:
    """study.run's chunks, run here (locally), with what they were given."""
    seen: dict[str, Any] = {}
    real = ex.run_chunks

    def run_chunks(todo: Any, done: Any, *, client: Any = None, tag: str = "campaign") -> None:
        seen.update(tasks=list(todo), client=client, tag=tag)
        real(todo, done)

    monkeypatch.setattr(study, "run_chunks", run_chunks)
    return seen


def test_run_local_options_reach_the_chunks(
    tmp_path: Path, recorded: dict[str, Any], capsys: pytest.CaptureFixture[str]
) -> None:
    s = study.run(doc(samples=9), tmp_path / "o", samples=3, chunk_size=1, workers=2, threads=5)
    assert s == study.RunSummary(tmp_path / "o", 3, 0, 6, 0, "complete")
    assert [t.threads for t in recorded["tasks"]] == [2, 2, 2]  # rayon threads: workers
    assert recorded["client"] is None
    assert recorded["tag"] == parse(doc(samples=3, chunk_size=1)).identity()[:12]
    m = read_manifest(tmp_path / "o")
    assert m is not None and (m["campaign"]["samples"], m["campaign"]["chunk_size"]) == (3, 1)
    assert m["n_chunks"] == 3 and m["status"] == "complete"
    # the rows hold the campaign's seeded draws
    spec = parse(doc(samples=3, chunk_size=1))
    params = draw(spec.vary, 3, seed=4, method="lhs")
    _, cols = study.read_rows(tmp_path / "o")
    assert cols["payload.mass"].tolist() == np.repeat(params["payload.mass"], 2).tolist()
    assert capsys.readouterr().err == ""  # no progress bar unless asked
    # resume: only the missing chunk runs; failed rows are counted
    m["chunks"].pop("1")
    m["status"] = "incomplete"
    (tmp_path / "o" / "manifest.json").write_text(__import__("json").dumps(m))
    s = study.run(
        doc(samples=9), tmp_path / "o", samples=3, chunk_size=1, resume=True, progress=True
    )
    assert [t.index for t in recorded["tasks"]] == [1]
    assert recorded["tasks"][0].threads is None  # local, all cores
    assert s == study.RunSummary(tmp_path / "o", 1, 2, 6, 0, "complete")
    err = capsys.readouterr().err
    assert "\rcampaign ex:  67%|" in err and "| 2/3 [" in err and "chunk/s]" in err
    assert not err.endswith("\n")  # the bar is removed when done


def test_run_counts_failed_rows(tmp_path: Path) -> None:
    d = doc(
        controllers=["proposed"],
        samples=4,
        method="random",
        set={"duration": 0.5},
        vary={"controller.epsilon": {"distribution": "choice", "values": [0.1, 1e-5]}},
    )
    d["seed"] = 1  # epsilon 1e-5 (diverges) on samples 0, 1 and 3: both chunks have failures
    s = study.run(d, tmp_path / "o", chunk_size=3)
    _, cols = study.read_rows(tmp_path / "o")
    assert cols["controller.epsilon"].tolist() == [1e-5, 1e-5, 0.1, 1e-5]
    assert [e is not None for e in cols["error_type"]] == [True, True, False, True]
    assert s.failed == 3 and (s.rows, s.chunks_run) == (4, 2)
    # a second run into the same folder needs resume
    with pytest.raises(OutputFolderError, match="pass --resume to continue it"):
        study.run(d, tmp_path / "o", chunk_size=3)


def test_run_dask_options_reach_the_client_and_chunks(
    tmp_path: Path, recorded: dict[str, Any], monkeypatch: pytest.MonkeyPatch
) -> None:
    calls: list[tuple[Any, ...]] = []
    sentinel = object()

    @contextlib.contextmanager
    def dask_client(*args: Any) -> Iterator[Any]:
        calls.append(args)
        assert not (tmp_path / "op"[len(calls) - 1]).exists()  # before the folder is touched
        yield sentinel

    monkeypatch.setattr(study, "dask_client", dask_client)
    s = study.run(
        doc(),
        tmp_path / "o",
        backend="dask",
        scheduler="tcp://h:1",
        workers=3,
        processes=False,
        timeout=2.5,
    )
    assert calls == [("tcp://h:1", None, 3, False, 2.5)]
    assert recorded["client"] is sentinel
    assert [t.threads for t in recorded["tasks"]] == [1, 1, 1]  # default: one per chunk
    assert s.status == "complete" and s.chunks_run == 3
    mine = object()
    study.run(doc(), tmp_path / "p", backend="dask", client=mine, threads=2)
    assert calls[-1] == (None, mine, None, True, 10.0)
    assert [t.threads for t in recorded["tasks"]] == [2, 2, 2]

    def unreachable(*args: Any) -> Iterator[Any]:
        raise backends.StudyRunError("cannot reach", usage=True)

    monkeypatch.setattr(study, "dask_client", unreachable)
    with pytest.raises(backends.StudyRunError):
        study.run(doc(), tmp_path / "q", backend="dask", scheduler="tcp://h:1")
    assert not (tmp_path / "q").exists()


def test_run_progress_bar(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import sys

    made: list[dict[str, Any]] = []
    updates: list[int] = []

    class Bar:
        def __init__(self, **kw: Any) -> None:
            made.append(kw)

        def __enter__(self) -> Bar:
            return self

        def __exit__(self, *exc: Any) -> None:
            pass

        def update(self, n: int = 1) -> None:
            updates.append(n)

    monkeypatch.setattr(progress, "tqdm", Bar)
    study.run(doc(), tmp_path / "o", progress=True)
    assert made == [
        {
            "total": 3,
            "initial": 0,
            "desc": "campaign ex",
            "unit": "chunk",
            "file": sys.stderr,
            "disable": False,
            "leave": False,
        }
    ]
    assert updates == [1, 1, 1]
    m = read_manifest(tmp_path / "o")
    assert m is not None
    del m["chunks"]["2"]
    (tmp_path / "o" / "manifest.json").write_text(__import__("json").dumps(m))
    study.run(doc(), tmp_path / "o", resume=True)
    assert made[-1]["initial"] == 2 and made[-1]["total"] == 3 and made[-1]["disable"] is True
    assert updates == [1, 1, 1, 1]


def test_backend_problem_is_the_one_rule() -> None:
    assert backends.backend_problem("local", None, None) is None
    assert backends.backend_problem("dask", None, None) is None
    assert backends.backend_problem("dask", "tcp://h:1", object()) is None
    assert backends.backend_problem("Dask", None, None) == (
        "invalid value for `backend`: 'Dask' (expected local or dask)"
    )
    for scheduler, client in (("tcp://h:1", None), (None, object()), ("tcp://h:1", 1)):
        assert backends.backend_problem("local", scheduler, client) == (
            "a scheduler or a client needs backend 'dask'"
        )


def test_check_backend_raises_the_problem_as_a_usage_error() -> None:
    backends.check_backend("local", None, None)
    backends.check_backend("dask", "tcp://h:1", None)
    with pytest.raises(backends.StudyRunError) as info:
        backends.check_backend("local", None, object())
    assert (str(info.value), info.value.usage) == (
        "a scheduler or a client needs backend 'dask'",
        True,
    )
    with pytest.raises(backends.StudyRunError, match=r"^invalid value for `backend`: 'x' "):
        backends.check_backend("x", None, None)


def test_campaign_rows_in_memory_are_the_rows_of_a_campaign_folder(tmp_path: Path) -> None:
    doc = {
        "name": "mem", "scenario": "hover", "controllers": ["se3", "pid"], "samples": 3,
        "chunk_size": 2, "set": {"duration": 0.3},
        "vary": {"payload.mass": {"distribution": "uniform", "low": 0.0, "high": 0.5}},
    }  # fmt: skip
    spec = study.load(doc)
    got = ex.campaign_rows(spec)
    study.run(spec, tmp_path / "c")
    _, stored = study.read_rows(tmp_path / "c")
    assert set(got) == set(stored)
    for k in stored:  # bit for bit, NaN where the folder has NaN
        np.testing.assert_array_equal(got[k], stored[k], err_msg=k)


def test_an_actuated_campaign_varies_a_drive_field_and_an_arm_gain() -> None:
    # hover-reach leaves [arm.drive] and [arm.controller] at their defaults: varying a
    # drive field and a gain overrides them; each row's joint metrics are those of the
    # same run by hand, the applied joint torque never exceeds the sampled limit, and a
    # prescribed campaign's rows have NaN joint metrics.
    campaign = parse(
        {
            "name": "reach",
            "scenario": "hover-reach",
            "controllers": ["proposed"],
            "samples": 3,
            "seed": 5,
            "set": {"duration": 1.25},
            "vary": {
                "arm.drive.torque_max": {"distribution": "uniform", "low": 0.8, "high": 4.0},
                "arm.controller.k_p": {"distribution": "uniform", "low": 5.0, "high": 40.0},
            },
        }
    )
    rows = ex.campaign_rows(campaign, threads=1)
    assert list(rows["error_type"]) == [None] * 3
    limits_, gains = rows["arm.drive.torque_max"], rows["arm.controller.k_p"]
    assert len(set(gains.tolist())) == 3
    for i in range(3):
        by_hand = uamkit.simulate(
            "hover-reach",
            duration=1.25,
            arm__drive__torque_max=float(limits_[i]),
            arm__controller__k_p=float(gains[i]),
        ).summary()
        for name in ("joint_rmse", "joint_torque_peak", "joint_saturation_fraction"):
            assert rows[name][i] == by_hand[name], name
        assert 0.0 < rows["joint_torque_peak"][i] <= limits_[i] + 1e-12
    assert np.all(np.isfinite(rows["joint_rmse"]))
    # The weakest servo saturates during the reach, the strongest less (or not at all).
    weak, strong = int(np.argmin(limits_)), int(np.argmax(limits_))
    assert rows["joint_saturation_fraction"][weak] > rows["joint_saturation_fraction"][strong]
    prescribed = ex.campaign_rows(parse(doc(samples=2, controllers=["proposed"])), threads=1)
    assert np.all(np.isnan(prescribed["joint_rmse"]))
    assert np.all(np.isnan(prescribed["joint_saturation_fraction"]))


def test_an_arm_gain_of_a_controller_is_its_own_key() -> None:
    spec = ControllerSpec("stiff", "proposed", (("k_x", 2.0), ("arm.controller.k_p", 30.0)))
    items = ex.override_items(spec, [], [], [])
    assert items == [("controller.k_x", "2.0"), ("arm.controller.k_p", "30.0")]


def test_a_controller_entry_with_an_arm_gain_runs_with_it() -> None:
    c = parse(
        {
            "name": "stiff",
            "scenario": "hover-reach",
            "samples": 1,
            "controllers": [
                {"type": "proposed", "label": "stiff-arm", "gains": {"arm.controller.k_p": 30.0}}
            ],
            "vary": {"payload.mass": {"distribution": "uniform", "low": 0.5, "high": 1.0}},
        }
    )
    sc = ex.sample_scenario(uamkit.load_scenario("hover-reach"), c.controllers[0], [], [], [])
    table = sc.to_dict()["arm"]["controller"]
    assert (table["type"], table["k_p"]) == ("joint-pd", 30.0)
