"""``uamkit.study.ablation``: one campaign per configuration of its ``[ablation]`` table
on the same samples, resumable, and the component that drives the metric computed from
the numbers."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from uamkit import study
from uamkit.output import OutputFolderError, read_manifest
from uamkit.study.ablation import configurations, drivers, drivers_sentence, run_ablation

#: 1 s sensed runs of one controller, three configurations: an ablation in about a second.
TINY: dict[str, Any] = {
    "name": "tiny-ablation",
    "scenario": "paper-attitude-s1-mocap",
    "controllers": ["proposed"],
    "samples": 2,
    "seed": 3,
    "set": {"duration": 1.0, "metrics": {"from": 0.5}},
    "vary": {"sensors.seed": {"distribution": "choice", "values": [1, 2]}},
    "report": {"primary": "torque_variation", "bootstrap": 200},
    "ablation": {
        "none": {"sensors.profile": "ideal"},
        "noise": {"sensors": {"profile": "ideal", "gyro": {"noise_density": 4.9e-5}}},
        "all": {},
    },
}


def test_an_ablation_runs_every_configuration_on_the_same_samples(tmp_path: Path) -> None:
    out = tmp_path / "abl"
    r = run_ablation(TINY, out)
    assert r.chunks_run == 3 and r.chunks_skipped == 0
    doc = read_manifest(out)
    assert doc is not None and doc["kind"] == "study-ablation" and doc["status"] == "complete"
    rows = {n: study.read_rows(out / n)[1] for n in ("none", "noise", "all")}
    for n in ("noise", "all"):  # paired: the same sampled values in every configuration
        assert rows[n]["sensors.seed"].tolist() == rows["none"]["sensors.seed"].tolist()
    stored = json.loads((out / "report.json").read_text(encoding="utf-8"))
    for n, cols in rows.items():
        tv = np.vstack([cols[f"torque_variation_{a}"] for a in "xyz"]).max(axis=0)
        assert stored["table"][n]["proposed"]["mean"] == pytest.approx(float(tv.mean()))
    # ideal sensing has no chatter to speak of; the gyro noise alone makes some
    table = stored["table"]
    assert table["none"]["proposed"]["mean"] < table["noise"]["proposed"]["mean"]
    assert stored["configurations"]["noise"]["sensors.gyro.noise_density"] == "4.9e-5"
    assert stored["drivers"]["drives_alone"] == "noise"
    text = r.report.read_text(encoding="utf-8")
    assert drivers_sentence(stored["drivers"], "torque_variation", "N·m/s", "proposed") in text

    again = run_ablation(TINY, out, resume=True)  # nothing run again
    assert (again.chunks_run, again.chunks_skipped) == (0, 3)
    with pytest.raises(OutputFolderError) as e:
        run_ablation(TINY, out)
    assert str(e.value) == (
        f"output folder '{out}' holds a sensor ablation (complete); pass --resume to continue "
        "it, or choose a new folder"
    )
    with pytest.raises(OutputFolderError) as e:
        run_ablation(TINY, out, samples=1, resume=True)
    assert str(e.value) == (
        f"cannot resume the ablation in '{out}': it holds another campaign or other "
        "configurations; choose a new folder"
    )


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"ablation": {}}, "campaign 'tiny-ablation' has no `ablation` table (expected a table "
         "of configurations, each a table of `set` overrides)"),
        ({"ablation": {"Noise!": {}}}, "invalid configuration name `ablation.Noise!` (expected "
         "lower-case letters, digits and '-')"),
        ({"ablation": {"x": 3}}, "invalid value for `ablation.x`: 3 (expected a table of `set` "
         "overrides)"),
        ({"ablation": {"x": {"sensors.seed": 4}}}, "configuration `ablation.x`: field "
         "`sensors.seed` is both in `vary` and in `set`; a field is varied or fixed"),
        ({"ablation": 5}, "invalid value for `ablation`: 5 (expected a table)"),
    ],
)  # fmt: skip
def test_bad_configurations(change: dict[str, Any], message: str) -> None:
    with pytest.raises(study.CampaignError) as e:
        configurations({**TINY, **change})
    assert str(e.value) == message


def test_the_shipped_ablation_campaign() -> None:
    spec, configs = configurations("sensor-ablation")
    assert spec.primary == "torque_variation" and spec.reference == "proposed"
    names = [n for n, _ in configs]
    assert names == ["none", "noise", "latency", "rate", "estimator", "all", "without-noise",
                     "without-latency", "without-rate", "without-estimator"]  # fmt: skip
    settings = {n: dict(c.settings) for n, c in configs}
    assert settings["all"] == {"metrics.from": "5.0"}
    assert settings["estimator"]["sensors.attitude.mode"] == '"estimated"'
    assert settings["without-estimator"]["sensors.attitude.mode"] == '"truth+noise"'
    # `all` is the campaign as `uamkit study run` runs it
    assert dict(configs)["all"].settings == study.load("sensor-ablation").settings


def test_drivers_follow_the_numbers() -> None:
    means = {"none": 0.1, "noise": 300.0, "latency": 0.2, "all": 1000.0,
             "without-noise": 700.0, "without-latency": 250.0}  # fmt: skip
    d = drivers(means)
    assert (d["drives_alone"], d["drives_without"]) == ("noise", "latency")
    text = drivers_sentence(d, "torque_variation", "N·m/s", "proposed")
    assert "Alone, **noise** gives the most: 300 (30 % of all together)" in text
    assert "Left out of all together, **latency** lowers it most: to 250" in text
    assert text.endswith("it comes from their combination, not from one component.")
    flipped = drivers({**means, "noise": 0.2, "latency": 300.0, "without-latency": 700.0,
                       "without-noise": 250.0})  # fmt: skip
    assert (flipped["drives_alone"], flipped["drives_without"]) == ("latency", "noise")
    same = drivers({**means, "without-noise": 100.0})
    assert drivers_sentence(same, "m", "m", "p").endswith("So noise drives it.")
    assert drivers({"none": 1.0})["drives_alone"] is None
