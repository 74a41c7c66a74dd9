"""Monte Carlo sweeps: seeded, exact per sample, failures recorded, clear errors.

Sweeps: every --vary parsing rule and message, the samples (the campaigns' sampling),
a result's columns, statistics and CSV computed independently, errors numbered by sample
across run_batch chunks (found by mutation testing).
"""

from __future__ import annotations

import csv
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import uamkit
from uamkit import progress
from uamkit import sweep as sw
from uamkit.cli import main
from uamkit.runs.metrics import SCALAR_METRICS, VECTOR_METRICS, all_columns
from uamkit.runs.sampling import Distribution, draw
from uamkit.sweep import parse_vary, sweep

VARY = {"payload.mass": (0.0, 1.5), "plant.thrust_line": ["through-cog", "at-body-origin"]}


def test_same_seed_same_samples_and_results() -> None:
    a = sweep("paper-attitude-s1", VARY, samples=6, seed=5, duration=2.0)
    b = sweep("paper-attitude-s1", VARY, samples=6, seed=5, duration=2.0, workers=1)
    c = sweep("paper-attitude-s1", VARY, samples=6, seed=6, duration=2.0)
    assert np.array_equal(a.params["payload.mass"], b.params["payload.mass"])
    assert a.summaries == b.summaries
    assert not np.array_equal(a.params["payload.mass"], c.params["payload.mass"])
    masses = a.params["payload.mass"]
    assert masses.min() >= 0.0 and masses.max() <= 1.5 and len(set(masses)) == 6


def test_each_sample_equals_a_direct_simulation() -> None:
    s = sweep("paper-attitude-s1", VARY, samples=4, seed=2, controller="baseline", duration=2.0)
    assert s.controller == "baseline" and s.failed == 0
    for i in range(len(s)):
        r = uamkit.simulate(
            "paper-attitude-s1",
            "baseline",
            duration=2.0,
            payload__mass=float(s.params["payload.mass"][i]),
            plant__thrust_line=str(s.params["plant.thrust_line"][i]),
        )
        summary = s.summaries[i]
        assert summary is not None
        assert summary["attitude_rmse"] == r.summary()["attitude_rmse"]
        assert s.metric("position_rmse", 0)[i] == r.rmse()["position"][0]


def test_failed_samples_are_recorded_not_raised() -> None:
    s = sweep("hover", {"controller.epsilon": [0.1, 1e-5]}, samples=8, seed=3, duration=2.0)
    bad = [i for i, e in enumerate(s.errors) if e is not None]
    assert bad and len(bad) < 8 and s.failed == len(bad)
    for i in bad:
        assert s.params["controller.epsilon"][i] == 1e-5
        assert "DivergenceError" in str(s.errors[i]) and f"sample {i}:" in str(s.errors[i])
        assert np.isnan(s.metric("attitude_rmse", 0)[i])
    assert np.isfinite(s.stats()["attitude_rmse_phi"]["mean"])


def test_bad_inputs_name_the_field() -> None:
    with pytest.raises(uamkit.ScenarioError, match=r"sample 0: .*payload\.mass") as bad:
        sweep("hover", {"payload.mass": (-1.0, -0.5)}, samples=3)
    # The sample's error keeps the field, the value and the range as attributes.
    assert bad.value.field == "payload.mass"
    assert bad.value.value is not None and float(bad.value.value) < 0.0
    assert bad.value.expected == "a finite mass >= 0 kg"
    with pytest.raises(uamkit.ScenarioError, match="plant.bogus"):
        sweep("hover", {"plant.bogus": (0.0, 1.0)}, samples=2)
    with pytest.raises(ValueError, match="samples"):
        sweep("hover", {"payload.mass": (0.0, 1.0)}, samples=0)
    with pytest.raises(ValueError, match="metric"):
        sweep("hover", {"payload.mass": (0.0, 1.0)}, samples=1, duration=0.5).metric("nope")
    assert parse_vary("payload.mass=0:1.5") == ("payload.mass", (0.0, 1.5))
    assert parse_vary("plant.ideal_attitude=true,false") == (
        "plant.ideal_attitude",
        [True, False],
    )
    for bad in ["payload.mass", "payload.mass=", "payload.mass=2:1", "x=a:b"]:
        with pytest.raises(ValueError, match="--vary"):
            parse_vary(bad)


def test_cli_sweep_writes_csv_and_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "sw"
    code = main(
        [
            "sweep",
            "hover",
            "--vary",
            "payload.mass=0:0.5",
            "--samples",
            "5",
            "--set",
            "duration=1",
            "--out",
            str(out),
        ]
    )
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert "5 samples" in captured.out and "position_rmse_z" in captured.out
    rows = list(csv.DictReader((out / "sweep.csv").open(encoding="utf-8")))
    assert len(rows) == 5 and all(r["failed"] == "false" for r in rows)
    doc = json.loads((out / "sweep.json").read_text(encoding="utf-8"))
    assert doc["samples"] == 5 and doc["failed"] == 0
    direct = uamkit.simulate("hover", duration=1.0, payload__mass=float(rows[0]["payload.mass"]))
    assert float(rows[0]["position_rmse_z"]) == direct.rmse()["position"][2]


@pytest.mark.parametrize(
    "argv, message",
    [
        (["sweep", "hover"], "at least one --vary"),
        (["sweep", "hover", "--vary", "payload.mass"], "--vary"),
        (["sweep", "hover", "--vary", "payload.mass=1:0"], "LOW <= HIGH"),
        (["sweep", "hover", "--vary", "plant.nope=0:1", "--samples", "2"], "plant.nope"),
        (["sweep", "hover", "--vary", "payload.mass=0:1", "--samples", "0"], "--samples"),
    ],
)
def test_cli_sweep_bad_input_exits_2(
    argv: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("uamkit: error:") and message in err and err.count("\n") == 1


def test_vector_components_can_be_varied() -> None:
    key = "disturbance.torque.value[0]"
    s = sweep("paper-attitude-s1", {key: (0.0, 0.4)}, samples=3, seed=1, duration=1.0)
    assert s.failed == 0
    base = uamkit.load_scenario("paper-attitude-s1").with_override("duration", "1.0")
    for i, v in enumerate(s.params[key]):
        direct = uamkit.simulate(base.with_override(key, repr(float(v))))
        assert np.allclose(direct.tau_ext[:, 0], v) and np.allclose(direct.tau_ext[:, 1], 0.25)
        summary = s.summaries[i]
        assert summary is not None and summary["attitude_rmse"] == direct.summary()["attitude_rmse"]


@pytest.mark.parametrize(
    "text, message",
    [
        ("payload.mass", "--vary 'payload.mass': expected KEY=LOW:HIGH or KEY=A,B,C"),
        ("=0:1", "--vary '=0:1': expected KEY=LOW:HIGH or KEY=A,B,C"),
        ("k= ", "--vary 'k= ': expected KEY=LOW:HIGH or KEY=A,B,C"),
        ("k=a:1", "--vary k: range bounds must be numbers, got 'a:1'"),
        ("k=0:", "--vary k: range bounds must be numbers, got '0:'"),
        ("k=2:1", "--vary k: need finite LOW <= HIGH, got '2:1'"),
        ("k=0:inf", "--vary k: need finite LOW <= HIGH, got '0:inf'"),
        ("k=nan:1", "--vary k: need finite LOW <= HIGH, got 'nan:1'"),
        ("k=,", "--vary k: no values in ','"),
        ("k= , ,", "--vary k: no values in ', ,'"),
    ],
)
def test_parse_vary_messages(text: str, message: str) -> None:
    with pytest.raises(ValueError) as e:
        sw.parse_vary(text)
    assert str(e.value) == message


def test_parse_vary_ranges_and_values() -> None:
    assert sw.parse_vary(" payload.mass = 0.5 : 1.5 ") == ("payload.mass", (0.5, 1.5))
    assert sw.parse_vary("k=1:1") == ("k", (1.0, 1.0))
    key, values = sw.parse_vary("k=1, 2.5,true,false,word,1e3,True, ")
    assert key == "k" and values == [1, 2.5, True, False, "word", 1000.0, "True"]
    assert [type(v) for v in values] == [int, float, bool, bool, str, float, str]
    assert sw.parse_vary("k=a=b") == ("k", ["a=b"])


def test_samples_are_the_campaigns_draws() -> None:
    vary: dict[str, Any] = {
        "a": (0, 2),
        "b": ["x", "y"],
        "c": (True, False),
        "d": [0.0, 1.0],
        "e": (1, 2, 3),
    }
    got = sw._samples(vary, 7, 5)
    ref = draw(
        [
            Distribution("a", "uniform", low=0.0, high=2.0),
            Distribution("b", "choice", values=("x", "y")),
            Distribution("c", "choice", values=(True, False)),
            Distribution("d", "choice", values=(0.0, 1.0)),
            Distribution("e", "choice", values=(1, 2, 3)),
        ],
        7,
        seed=5,
        method="random",
    )
    assert list(got) == list(ref)
    for k in ref:
        assert got[k].tolist() == ref[k].tolist() and got[k].dtype == ref[k].dtype, k
    assert set(got["d"].tolist()) <= {0.0, 1.0}  # a list of two numbers is a choice
    assert sw._samples({"a": (1.5, 1.5)}, 2, 0)["a"].tolist() == [1.5, 1.5]


@pytest.mark.parametrize(
    "spec, message",
    [
        ((2.0, 1.0), "vary['k']: need finite low <= high, got (2.0, 1.0)"),
        ((0.0, math.inf), "vary['k']: need finite low <= high, got (0.0, inf)"),
        ((-math.inf, 0.0), "vary['k']: need finite low <= high, got (-inf, 0.0)"),
        ([], "vary['k']: no values"),
        ((), "vary['k']: no values"),
    ],
)
def test_samples_refuse_bad_specs(spec: Any, message: str) -> None:
    with pytest.raises(ValueError) as e:
        sw._samples({"k": spec}, 3, 0)
    assert str(e.value) == message


def summary(scale: float, settled: float | None = 1.0) -> dict[str, Any]:
    s: dict[str, Any] = {
        name: [scale * (i + 1) + j for j in range(3)] for i, name in enumerate(VECTOR_METRICS)
    }
    s.update({"position_settling": settled, "thrust_rms": 10 * scale, "estimate_settling": 2.0})
    s.update({"saturation_fraction": 0.25 * scale, "saturation_longest": 0.5 * scale})
    s.update({"joint_rmse": 0.01 * scale, "joint_torque_peak": scale})
    s.update({"joint_saturation_fraction": 0.1 * scale})
    return s


def result() -> sw.SweepResult:
    return sw.SweepResult(
        scenario=uamkit.load_scenario("hover"),
        controller="proposed",
        seed=4,
        params={
            "payload.mass": np.array([0.1, 0.25, 0.5]),
            "plant.thrust_line": np.array(["a", "b", "a"], dtype=object),
            "n": np.array([1, 2, 3]),
        },
        summaries=[summary(1.0), None, summary(2.0, None)],
        errors=[None, "sample 1: DivergenceError: diverged", None],
    )


def test_metric_columns_of_a_result() -> None:
    r = result()
    assert len(r) == 3 and r.failed == 1
    assert r.metric("thrust_rms").tolist()[::2] == [10.0, 20.0]
    assert math.isnan(r.metric("thrust_rms")[1])
    assert r.metric("thrust_rms", axis=1)[0] == 10.0  # a scalar ignores the axis
    s = r.metric("position_settling")
    assert s[0] == 1.0 and math.isnan(s[1]) and math.isnan(s[2])
    assert r.metric("attitude_rmse", 2)[2] == 2.0 * 3 + 2
    assert r.metric("position_rmse", 0)[0] == 1.0
    known = ", ".join(VECTOR_METRICS + SCALAR_METRICS)
    with pytest.raises(ValueError) as e:
        r.metric("speed")
    assert str(e.value) == f"unknown metric 'speed' (known: {known})"
    for axis in (None, 3, -1):
        with pytest.raises(ValueError) as e:
            r.metric("position_rmse", axis)
        assert str(e.value) == "metric 'position_rmse' has three axes: give axis=0, 1 or 2"
    cols = r.columns()
    assert list(cols) == ["sample", "payload.mass", "plant.thrust_line", "n", "failed"] + (
        all_columns()
    )
    assert cols["sample"].tolist() == [0, 1, 2]
    assert cols["failed"].tolist() == [False, True, False]
    assert cols["torque_rms_z"][0] == 5.0 + 2 and cols["estimate_rmse_y"][2] == 12.0 + 1
    stats = r.stats()
    assert list(stats) == all_columns()
    for name in all_columns():
        v = [x for x in cols[name].tolist() if not math.isnan(x)]
        expect = {"mean": sum(v) / len(v), "p95": v[0] + 0.95 * (v[-1] - v[0]), "max": max(v)}
        if len(v) == 1:
            expect = {"mean": v[0], "p95": v[0], "max": v[0]}
        assert stats[name] == pytest.approx(expect), name
    only_failed = sw.SweepResult(r.scenario, "pid", 0, {"k": np.array([1.0])}, [None], ["e"])
    assert all(math.isnan(x) for x in only_failed.stats()["thrust_rms"].values())


def test_csv_rows(tmp_path: Path) -> None:
    r = result()
    path = r.to_csv(tmp_path / "s.csv")
    assert path == tmp_path / "s.csv"
    text = path.read_text(encoding="utf-8")
    rows = list(csv.reader(text.splitlines()))
    cols = r.columns()
    assert rows[0] == [*cols, "error"]
    assert len(rows) == 4 and path.read_bytes().count(b"\r\n") == 4
    assert rows[1][:5] == ["0", "0.1", "a", "1", "false"]
    assert rows[2][:5] == ["1", "0.25", "b", "2", "true"]
    assert rows[2][5:-1] == ["nan"] * len(all_columns())
    assert rows[1][-1] == "" and rows[2][-1] == "sample 1: DivergenceError: diverged"
    for i, name in enumerate(all_columns()):
        assert rows[3][5 + i] == repr(float(cols[name][2])), name
    assert rows[3][rows[0].index("position_settling")] == "nan"
    assert sw._cell(np.bool_(True)) == "true" and sw._cell(False) == "false"
    assert sw._cell(np.float64(0.1)) == "0.1" and sw._cell(2.0) == "2.0"
    assert sw._cell(np.int64(3)) == 3 and type(sw._cell(np.int64(3))) is int
    assert sw._cell("x") == "x" and sw._cell(5) == 5


def test_sweep_refusals() -> None:
    with pytest.raises(ValueError) as e:
        sw.sweep("hover", {"payload.mass": (0.0, 1.0)}, samples=0)
    assert str(e.value) == "samples must be >= 1, got 0"
    with pytest.raises(ValueError) as e:
        sw.sweep("hover", {}, samples=1)
    assert str(e.value) == "vary must name at least one field"
    # the first invalid sample is named (samples 0, 1 are valid masses)
    masses = sw._samples({"payload.mass": (-0.2, 1.0)}, 4, 0)["payload.mass"]
    first = int(np.flatnonzero(masses < 0)[0])
    assert first == 2
    with pytest.raises(uamkit.ScenarioError) as e:
        sw.sweep("hover", {"payload.mass": (-0.2, 1.0)}, samples=4, seed=0)
    base = uamkit.load_scenario("hover")
    with pytest.raises(uamkit.ScenarioError) as direct:
        base.with_overrides(None, [("payload.mass", repr(float(masses[first])))])
    assert str(e.value) == f"sample 2: {direct.value}"
    assert (e.value.field, e.value.value, e.value.expected) == (
        direct.value.field,
        direct.value.value,
        "a finite mass >= 0 kg",
    )


def test_sweep_errors_are_numbered_by_sample_across_chunks(
    capsys: pytest.CaptureFixture[str],
) -> None:
    # one worker: run_batch chunks of 4 samples; samples 2, 3 and 8 diverge
    s = sw.sweep(
        "hover",
        {"controller.epsilon": [0.1, 1e-5]},
        samples=9,
        seed=3,
        controller="proposed",
        workers=1,
        duration=0.3,
        progress=True,
    )
    assert s.params["controller.epsilon"].tolist() == [0.1, 0.1, 1e-5, 1e-5] + [0.1] * 4 + [1e-5]
    bad = [i for i, e in enumerate(s.errors) if e is not None]
    assert bad == [2, 3, 8] and s.failed == 3
    for i in bad:
        err = s.errors[i]
        assert err is not None
        assert err.startswith(f"sample {i}: DivergenceError: simulation diverged at t = ")
        assert "scenario #" not in err
        assert s.summaries[i] is None
    ok = uamkit.simulate("hover", "proposed", duration=0.3).summary()
    assert s.summaries[0] == ok and s.summaries[7] == ok
    assert (s.controller, s.seed) == ("proposed", 3)
    assert s.scenario.to_dict()["duration"] == 0.3
    err = capsys.readouterr().err
    assert err.startswith("\rsweep:   0%|") and "| 0/9 [" in err and "run/s]" in err
    # a native controller object with its gains
    native = uamkit.Se3(k_x=9.0)
    t = sw.sweep("hover", {"payload.mass": (0.0, 0.2)}, samples=2, controller=native, duration=0.3)
    assert t.controller == "se3" and t.failed == 0
    assert t.scenario.to_dict()["controller"]["k_x"] == 9.0


class Bar:
    """Stands in for tqdm, recording how the bar is made and advanced."""

    made: list[dict[str, Any]] = []
    updates: list[int] = []

    def __init__(self, **kw: Any) -> None:
        Bar.made.append(kw)

    def __enter__(self) -> Bar:
        return self

    def __exit__(self, *exc: Any) -> None:
        pass

    def update(self, n: int = 1) -> None:
        Bar.updates.append(n)


def test_the_progress_bar_counts_runs(monkeypatch: pytest.MonkeyPatch) -> None:
    Bar.made, Bar.updates = [], []
    monkeypatch.setattr(progress, "tqdm", Bar)
    sw.sweep("hover", {"payload.mass": (0.0, 0.2)}, samples=6, workers=1, duration=0.2)
    assert Bar.made == [
        {
            "total": 6,
            "initial": 0,
            "desc": "sweep",
            "unit": "run",
            "file": sys.stderr,
            "disable": True,
            "leave": False,
        }
    ]
    assert Bar.updates == [4, 2]  # chunks of 4 runs per worker
    sw.sweep("hover", {"payload.mass": (0.0, 0.2)}, samples=1, duration=0.2, progress=True)
    assert Bar.made[-1]["disable"] is False and Bar.updates[-1] == 1
