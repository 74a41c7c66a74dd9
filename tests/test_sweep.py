"""Monte Carlo sweeps: seeded, exact per sample, failures recorded, clear errors."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

import uamkit
from uamkit.cli import main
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
