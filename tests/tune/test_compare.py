"""``uamkit.tune.compare``: every controller tuned with the same budget and objective,
then the paired campaign with the tuned gains; resume after an interruption reuses the
finished tuning; the claim sentence follows the sign of the measured difference."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import tomllib

from uamkit import study, tune
from uamkit.output import OutputFolderError, read_manifest
from uamkit.study import parts
from uamkit.tune import compare
from uamkit.tune.compare import claim, claim_sentence, compare_tuned, verdict

#: Two controllers, 1 s sensed runs, a window from 0.5 s: a comparison in about 2 s.
TINY: dict[str, Any] = {
    "name": "tiny",
    "scenario": "paper-attitude-s1-mocap",
    "controllers": ["proposed", "baseline"],
    "samples": 3,
    "chunk_size": 2,
    "seed": 5,
    "set": {"duration": 1.0, "metrics": {"from": 0.5}},
    "vary": {
        "payload.mass": {"distribution": "uniform", "low": 0.5, "high": 1.5},
        "sensors.seed": {"distribution": "choice", "values": [1, 2, 3]},
    },
    "report": {"primary": "position_rmse", "bootstrap": 200},
}


def _journals(out: Path) -> dict[str, bytes]:
    return {p.parent.name: p.read_bytes() for p in sorted(out.glob("tune-*/journal.log"))}


def test_compare_tuned_end_to_end_and_resume_after_an_interruption(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "cmp"

    def interrupted(*args: Any, **kwargs: Any) -> Any:
        raise KeyboardInterrupt

    with monkeypatch.context() as m:  # killed between the tuning and the campaign
        m.setattr(study, "run", interrupted)
        with pytest.raises(KeyboardInterrupt):
            compare_tuned(TINY, out, trials=2, samples=2)
    doc = read_manifest(out)
    assert doc is not None and doc["kind"] == "compare-tuned" and doc["status"] == "campaign"
    assert list(doc["tuned"]) == ["proposed", "baseline"]
    journals = _journals(out)
    assert set(journals) == {"tune-proposed", "tune-baseline"}

    with monkeypatch.context() as m:  # resumed: a finished tuning is never run again
        m.setattr(tune, "tune", interrupted)
        with pytest.raises(OutputFolderError) as e:
            compare_tuned(TINY, out, trials=2, samples=2)
        assert str(e.value) == (
            f"output folder '{out}' holds a comparison (campaign); pass --resume to continue "
            "it, or choose a new folder"
        )
        r = compare_tuned(TINY, out, trials=2, samples=2, resume=True)
    assert r.tuned_now == () and r.tuned_before == ("proposed", "baseline")
    assert r.chunks_run == 2 and r.chunks_skipped == 0
    assert _journals(out) == journals
    final = read_manifest(out)
    assert final is not None and final["status"] == "complete"

    # the campaign ran with the tuned gains, as recorded
    rows_doc, cols = study.read_rows(out / "campaign")
    stored = {c["label"]: c["gains"] for c in rows_doc["campaign"]["controllers"]}
    assert stored == {k: v["gains"] for k, v in final["tuned"].items()}
    assert len(cols["sample"]) == 2 * TINY["samples"]
    for label in ("proposed", "baseline"):
        fragment = (out / "gains" / f"{label}.toml").read_text(encoding="utf-8")
        assert fragment.startswith("# made by: uamkit study compare-tuned CAMPAIGN.toml ")
        table = tomllib.loads(fragment)["controller"]
        assert table["type"] == label
    report = json.loads((out / "report.json").read_text(encoding="utf-8"))
    assert report["budget"] == {
        "trials": 2,
        "samples": 2,
        "validate": 2,
        "seed": 0,
        "sampler": "tpe",
    }
    assert report["objective"] == {**tune.Objective().to_doc(), "chatter": 1e-5}
    assert (out / "campaign" / "report" / "report.md").is_file()
    text = (out / "report.md").read_text(encoding="utf-8")
    assert claim_sentence(report["claim"]) in text
    assert "The baseline [23] is our reconstruction (SPEC §5b)." in text

    # a second resume of the finished comparison runs nothing again
    with monkeypatch.context() as m:
        m.setattr(tune, "tune", interrupted)
        again = compare_tuned(TINY, out, trials=2, samples=2, resume=True)
    assert again.chunks_run == 0 and again.chunks_skipped == 2
    assert again.doc["claim"] == report["claim"]


def test_a_resumed_comparison_must_ask_the_same(tmp_path: Path) -> None:
    out = tmp_path / "cmp"
    compare_tuned(TINY, out, trials=1, samples=1)
    with pytest.raises(OutputFolderError) as e:
        compare_tuned(TINY, out, trials=3, samples=1, resume=True)
    assert str(e.value) == (
        f"cannot resume the comparison in '{out}': its `trials` differs (stored 1, now 3); "
        "choose a new folder"
    )


@pytest.mark.parametrize(
    ("change", "kwargs", "message"),
    [
        ({"controllers": [{"type": "se3", "gains": {"k_x": 2.0}}]}, {},
         'invalid value for `controllers[0].gains`: {"k_x": 2.0} (expected no gains: compare-tuned '
         "tunes every controller from its defaults)"),
        ({"controllers": ["se3", {"type": "se3", "label": "b"}]}, {},
         'invalid value for `controllers[1].type`: "se3" (expected a type no other controller '
         "has: compare-tuned tunes each type once)"),
        ({}, {"trials": 0}, "invalid value for `trials`: 0 (expected an integer >= 1)"),
        ({}, {"samples": 0}, "invalid value for `samples`: 0 (expected an integer >= 1)"),
        ({}, {"campaign_samples": 0},
         "invalid value for `campaign_samples`: 0 (expected an integer >= 1)"),
        ({}, {"seed": -1}, "invalid value for `seed`: -1 (expected an integer >= 0)"),
        ({}, {"sampler": "grid"},
         'invalid value for `sampler`: "grid" (expected one of tpe, cmaes)'),
    ],
)  # fmt: skip
def test_bad_input_is_refused_before_anything_is_written(
    tmp_path: Path, change: dict[str, Any], kwargs: dict[str, Any], message: str
) -> None:
    args: dict[str, Any] = {"trials": 1, "samples": 1, **kwargs}
    with pytest.raises(study.CampaignError) as e:
        compare_tuned({**TINY, **change}, tmp_path / "cmp", **args)
    assert str(e.value) == message
    assert not (tmp_path / "cmp").exists()


def test_a_folder_of_another_kind_is_never_used(tmp_path: Path) -> None:
    out = tmp_path / "cmp"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    with pytest.raises(OutputFolderError) as e:
        compare_tuned(TINY, out, trials=1, samples=1, resume=True)
    assert "holds files uamkit did not write (notes.txt)" in str(e.value)
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"]


def _cols(proposed: list[float], baseline: list[float]) -> dict[str, Any]:
    n = len(proposed)
    values = np.array([*proposed, *baseline], dtype=np.float64)
    return {
        "controller": np.array(["proposed"] * n + ["baseline"] * n, dtype=object),
        "sample": np.array([*range(n), *range(n)]),
        "position_rmse_x": values,
        "position_rmse_y": np.zeros(2 * n),
        "position_rmse_z": np.zeros(2 * n),
    }


def test_the_claim_sentence_follows_the_measured_sign() -> None:
    lower = [0.010, 0.012, 0.011, 0.013, 0.009, 0.010]
    higher = [0.020, 0.021, 0.019, 0.022, 0.020, 0.018]
    holds = claim(_cols(lower, higher), "position_rmse", resamples=500)
    assert holds is not None and holds["verdict"] == "holds"
    assert holds["difference"] == pytest.approx(np.mean(lower) - np.mean(higher))
    lo, hi = holds["ci"]
    assert lo < holds["difference"] < hi < 0.0
    text = claim_sentence(holds)
    assert text.startswith("The paper's claim survives fair tuning under realistic sensing")
    assert f"by {abs(holds['difference']):.4g} m" in text

    flipped = claim(_cols(higher, lower), "position_rmse", resamples=500)
    assert flipped is not None and flipped["verdict"] == "reversed"
    assert flipped["difference"] == pytest.approx(-holds["difference"])
    assert claim_sentence(flipped).startswith("The paper's claim does not survive fair tuning")

    mixed = claim(_cols([0.01, 0.03, 0.02, 0.01], [0.02, 0.01, 0.02, 0.02]), "position_rmse")
    assert mixed is not None and mixed["verdict"] == "undecided"
    assert "contains 0" in claim_sentence(mixed)

    assert (
        claim({**_cols([0.1], [0.2]), "controller": np.array(["a", "b"])}, "position_rmse") is None
    )
    assert claim_sentence(None).endswith("the campaign does not compare both.")


def test_verdict_cases() -> None:
    assert verdict(-1.0, -2.0, -0.5) == "holds"
    assert verdict(1.0, 0.5, 2.0) == "reversed"
    assert verdict(0.1, -0.1, 0.3) == "undecided"
    assert verdict(-1.0, -2.0, 0.0) == "undecided"
    assert verdict(float("nan"), -1.0, 1.0) == "undecided"


def test_the_shipped_sensed_fair_campaigns() -> None:
    for name in ("sensed-fair", "sensed-fair-s2"):
        c = study.load(name)
        assert [x.type for x in c.controllers] == ["proposed", "baseline", "se3", "pid"]
        assert dict(c.settings)["metrics.from"] == "5.0" and c.primary == "position_rmse"
        assert c.scenario.endswith("-mocap") and "sensors.seed" in c.keys
        obj = compare._objective(name)  # the [tune] table of a shipped campaign is read
        assert obj.metric == "position_rmse" and obj.chatter == 1e-5


def test_the_dask_backend_runs_every_part_on_one_client(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import contextlib
    from collections.abc import Iterator

    made: list[tuple[Any, ...]] = []
    sentinel = object()

    @contextlib.contextmanager
    def dask_client(*args: Any) -> Iterator[Any]:
        made.append(args)
        assert not (tmp_path / "c").exists()  # reached before the folder is touched
        yield sentinel

    seen: list[tuple[str, Any, Any, Any]] = []
    real_tune, real_run = tune.tune, study.run

    def fake_tune(controller: str, **kw: Any) -> Any:  # the real part, run locally
        seen.append(("tune", kw.pop("backend"), kw.pop("client"), kw["workers"]))
        return real_tune(controller, **kw)

    def fake_run(campaign: Any, out: Any, **kw: Any) -> Any:
        seen.append(("run", kw.pop("backend"), kw.pop("client"), kw["workers"]))
        return real_run(campaign, out, **kw)

    monkeypatch.setattr(parts, "dask_client", dask_client)
    monkeypatch.setattr(tune, "tune", fake_tune)
    monkeypatch.setattr(study, "run", fake_run)
    r = compare_tuned(TINY, tmp_path / "c", trials=1, samples=1, backend="dask",
                      scheduler="tcp://h:1", workers=3, timeout=2.5)  # fmt: skip
    assert made == [("tcp://h:1", None, 3, True, 2.5)]
    assert seen == [("tune", "dask", sentinel, None)] * 2 + [("run", "dask", sentinel, None)]
    assert r.doc["claim"] is not None
    with pytest.raises(study.StudyRunError) as e:
        compare_tuned(TINY, tmp_path / "x", trials=1, samples=1, scheduler="tcp://h:1")
    assert str(e.value) == "a scheduler or a client needs backend 'dask'"
    assert not (tmp_path / "x").exists()
