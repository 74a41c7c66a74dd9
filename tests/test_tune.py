"""uamkit.tune: gain metadata, search space and objective errors, determinism, divergence
scored, the TOML fragment, a Python controller class, interruption and resume."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import tomllib

import uamkit
from uamkit import _core, tune
from uamkit.tune.evaluate import evaluate
from uamkit.tune.objective import Objective
from uamkit.tune.samples import base_campaign, sample_set

optuna = pytest.importorskip("optuna")

CAMPAIGN: dict[str, Any] = {
    "name": "tiny",
    "scenario": "hover",
    "controllers": ["se3"],
    "samples": 1,
    "set": {"duration": 0.4},
    "vary": {"payload.mass": {"distribution": "uniform", "low": 0.0, "high": 0.8}},
}


@pytest.mark.parametrize("controller", ["proposed", "baseline", "se3", "pid"])
def test_metadata_lists_exactly_the_gains_of_the_scenario_table(controller: str) -> None:
    table = tomllib.loads(uamkit.NativeController(controller).config_toml())["controller"]
    names = [d["name"] for d in _core.gain_metadata(controller)]
    assert sorted(names) == sorted(k for k in table if k != "type")
    for d in _core.gain_metadata(controller):
        if d["kind"] == "choice":
            assert table[d["name"]] in d["choices"] and not d["tuned"]
            continue
        values = np.atleast_1d(np.asarray(table[d["name"]], dtype=float))
        assert d["kind"] == {1: "float", 3: "vector3"}.get(len(values), "?") or (
            d["kind"] == "switch" and isinstance(table[d["name"]], bool)
        )
        assert np.all((d["low"] <= values) & (values <= d["high"])), d["name"]


def test_unknown_controller_and_gain_are_named() -> None:
    with pytest.raises(ValueError, match=r"^unknown controller 'lqr' \(known: proposed, "):
        _core.gain_metadata("lqr")
    with pytest.raises(tune.TuneError) as e:
        tune.search_space("se3", ["k_x", "k_q"])
    assert str(e.value) == (
        "unknown gain `k_q` of controller se3 (known: k_x, k_v, k_r, k_omega, tau_d, "
        "derivative_form, rate_feedforward)"
    )
    space = tune.search_space("se3", ["k_x", "derivative_form"])
    assert space[1].choices == ("output-first", "advance-first")


@pytest.mark.parametrize(
    ("ranges", "message"),
    [
        ({"k_x": (5.0, 1.0)}, "invalid range for gain `k_x`: 5.0:1.0:log (expected finite "
         "numbers, low < high)"),
        ({"k_x": (0.0, 10.0)}, "invalid range for gain `k_x`: 0.0:10.0:log (expected 0 < "
         "low < high for a log scale)"),
        ({"k_x": (1.0, 10.0, "cubic")}, "invalid range for gain `k_x`: 1.0:10.0:cubic "
         "(expected scale log or linear)"),
        ({"rate_feedforward": (0, 1)}, "invalid range for gain `rate_feedforward`: (0, 1) "
         "(a switch is searched over false/true; give no range)"),
    ],
)  # fmt: skip
def test_bad_ranges_are_refused_exactly(ranges: dict[str, Any], message: str) -> None:
    with pytest.raises(tune.TuneError) as e:
        tune.search_space("se3", ranges=ranges)
    assert str(e.value) == message


def test_space_per_axis_and_overrides() -> None:
    space = tune.search_space("se3", ["k_r"], {"k_x": (1.0, 50.0, "linear")})
    assert [(p.name, p.low, p.high, p.scale) for p in space] == [
        ("k_x", 1.0, 50.0, "linear"),
        ("k_r[0]", 2.0, 300.0, "log"),
        ("k_r[1]", 2.0, 300.0, "log"),
        ("k_r[2]", 2.0, 300.0, "log"),
    ]
    assert tune.parse_range("k_x=1:50:log") == ("k_x", (1.0, 50.0, "log"))


@pytest.mark.parametrize(
    ("doc", "message"),
    [
        ({"weight": 1}, "unknown field `tune.weight` (known: metric, statistic, divergence, "
         "effort, effort_thrust, saturation, torque_limit)"),
        ({"statistic": "p99"}, "invalid value for `tune.statistic`: 'p99' (expected one of "
         "mean, median, p95, max)"),
        ({"effort": -1.0}, "invalid value for `tune.effort`: -1.0 (expected a finite number "
         ">= 0)"),
    ],
)  # fmt: skip
def test_bad_objective_fields_are_refused_exactly(doc: dict[str, Any], message: str) -> None:
    with pytest.raises(tune.TuneError) as e:
        tune.parse_objective(doc)
    assert str(e.value) == message


def test_objective_scores_failures_penalties_and_statistics() -> None:
    cols: dict[str, Any] = {"error_type": [None, None, "DivergenceError", None]}
    rmse = np.array([[0.1, 0.2, 0.3], [0.4, 0.1, 0.0], [np.nan] * 3, [0.05, 0.5, 0.2]])
    torque = np.array([[1.0, 3.0, 0.0], [0.5, 0.5, 0.5], [np.nan] * 3, [2.0, 0.0, 0.0]])
    for i, ax in enumerate("xyz"):
        cols[f"position_rmse_{ax}"] = rmse[:, i]
    for i, ax in enumerate(("x", "y", "z")):
        cols[f"torque_rms_{ax}"] = torque[:, i]
    cols["thrust_rms"] = np.array([30.0, 29.0, np.nan, 31.0])
    obj = Objective(divergence=7.0, effort=0.1, saturation=2.0, torque_limit=1.5)
    scores, failed = obj.scores(cols)
    expected = [0.3 + 0.3 + 2.0 * 1.5, 0.4 + 0.05, 7.0, 0.5 + 0.2 + 2.0 * 0.5]
    assert failed == 1
    np.testing.assert_allclose(scores, expected, rtol=1e-12)
    p95 = Objective(statistic="p95")
    assert p95.statistic_of(np.asarray(expected)) == pytest.approx(np.percentile(expected, 95))


@pytest.mark.filterwarnings("ignore:Fixed parameter k_x:UserWarning")  # defaults outside
def test_a_diverging_trial_is_scored_not_fatal(tmp_path: Path) -> None:
    base = base_campaign(CAMPAIGN, None)
    samples = sample_set(base, 2, 0, "se3")
    # a position gain far beyond what the 100 Hz outer loop can integrate: it diverges
    bad = {"k_x": 1e5, "k_v": 1e4}
    cols = evaluate(samples, "se3", [{}, bad])
    obj = Objective(divergence=9.0)
    good, diverged = obj.evaluate(cols[0]), obj.evaluate(cols[1])
    assert good.failed == 0 and good.value == pytest.approx(good.metric_mean) and good.value < 9
    assert diverged.failed == 2 and diverged.value == 9.0
    assert set(cols[1]["error_type"]) == {"DivergenceError"}
    # inside a study: every trial but the defaults diverges, all are scored
    r = tune.tune(
        "se3", campaign=CAMPAIGN, out=tmp_path / "d", trials=3, samples=2, validate=2,
        ranges={"k_x": (1e5, 1e6)}, gains=[], objective={"divergence": 9.0},
    )  # fmt: skip
    values = [v for v, _ in _trials(tmp_path / "d")]
    assert values[1:] == [9.0, 9.0] and values[0] == r.defaults.value < 9.0
    assert r.best == r.defaults


def _tiny(out: Path, **kw: Any) -> tune.TuneResult:
    args: dict[str, Any] = {"trials": 5, "samples": 2, "validate": 3, "gains": ["k_x", "k_v"]}
    args.update(kw)
    return tune.tune("se3", campaign=CAMPAIGN, out=out, **args)


def _trials(folder: Path) -> list[tuple[float, dict[str, Any]]]:
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend

    storage = JournalStorage(JournalFileBackend(str(folder / "journal.log")))
    study = optuna.load_study(study_name="uamkit-tune", storage=storage)
    return [(t.value, t.params) for t in study.trials if t.state.name == "COMPLETE"]


def test_same_seed_same_trials_and_best_never_worse_than_defaults(tmp_path: Path) -> None:
    a = _tiny(tmp_path / "a", seed=3)
    b = _tiny(tmp_path / "b", seed=3)
    _tiny(tmp_path / "c", seed=4)
    assert _trials(tmp_path / "a") == _trials(tmp_path / "b")
    assert a.best_gains == b.best_gains and a.best == b.best
    assert _trials(tmp_path / "a") != _trials(tmp_path / "c")
    assert a.trials == 5 and a.best.value <= a.defaults.value
    # trial 0 is the defaults: the scenario's own se3 gains
    defaults = tomllib.loads(uamkit.NativeController("se3").config_toml())["controller"]
    assert _trials(tmp_path / "a")[0][1] == {"k_x": defaults["k_x"], "k_v": defaults["k_v"]}
    # the validation runs other samples than the tuning: the defaults score differently
    assert a.validation_defaults.value != a.defaults.value
    report = a.report
    for name in ("best.toml", "convergence.png", "importance.csv", "report.md", "result.json"):
        assert (report / name).is_file()
    doc = json.loads((report / "result.json").read_text())
    assert doc["tuning"]["best"]["value"] == a.best.value
    assert doc["validation"]["best"]["value"] == a.validation_best.value


def test_best_toml_is_a_scenario_controller_table_that_reproduces_the_best(
    tmp_path: Path,
) -> None:
    r = _tiny(tmp_path / "t", seed=1)
    fragment = tomllib.loads((r.report / "best.toml").read_text())["controller"]
    assert fragment == {"type": "se3", **r.best_gains}
    # the fragment applied by the override rule gives the best trial's tuning objective
    base = base_campaign(CAMPAIGN, None)
    samples = sample_set(base, 2, 1, "se3")
    items = [(f"controller.{k}", _core.to_toml_literal(v)) for k, v in fragment.items()]
    scenarios = [
        uamkit.load_scenario("hover").with_overrides(
            "se3",
            [("duration", "0.4"), *items,
             ("payload.mass", _core.to_toml_literal(float(m)))],
        )
        for m in samples.params["payload.mass"]
    ]  # fmt: skip
    rmse = [max(res.summary()["position_rmse"]) for res in uamkit.run_batch(scenarios)]
    assert float(np.mean(rmse)) == r.best.value


class WrappedSe3:
    """A Python controller (runs in the Python path): SE(3) with a tunable k_x."""

    tunable = {"k_x": (5.0, 60.0, "log")}

    def __init__(self, scenario: uamkit.Scenario, k_x: float = 26.1) -> None:
        self._c = uamkit.Se3(scenario, k_x=k_x)

    def outer(self, t: float, state: Any, ref: Any, dt: float) -> Any:
        return self._c.outer(t, state, ref, dt)

    def inner(self, t: float, state: Any, dt: float) -> Any:
        return self._c.inner(t, state, dt)


def test_a_python_class_is_tuned_and_agrees_with_the_native_path(tmp_path: Path) -> None:
    campaign = {**CAMPAIGN, "scenario": "hover"}
    base = base_campaign(campaign, None)
    samples = sample_set(base, 2, 0, "se3")
    native = evaluate(samples, "se3", [{"k_x": 12.0}])[0]
    python = evaluate(samples, WrappedSe3, [{"k_x": 12.0}])[0]
    np.testing.assert_allclose(
        native["position_rmse_z"], python["position_rmse_z"], rtol=1e-9, atol=1e-12
    )
    r = tune.tune(WrappedSe3, campaign=campaign, out=tmp_path / "py", trials=3, samples=2)
    assert r.trials == 3 and r.best.value <= r.defaults.value
    assert "[gains]" in (r.report / "best.toml").read_text()
    with pytest.raises(tune.TuneError, match=r"^unknown gain `k_v` of controller WrappedSe3"):
        tune.search_space(WrappedSe3, ["k_v"])


def test_a_folder_holding_a_study_needs_resume(tmp_path: Path) -> None:
    _tiny(tmp_path / "t", trials=2)
    with pytest.raises(tune.TuneError, match=r"already holds a tuning study \(continue it"):
        _tiny(tmp_path / "t", trials=3)
    with pytest.raises(tune.TuneError, match=r"its `seed` differs"):
        _tiny(tmp_path / "t", trials=3, seed=9, resume=True)
    r = _tiny(tmp_path / "t", trials=3, resume=True)
    assert (r.trials, r.ran) == (3, 1)


def _finished_in_journal(path: Path) -> int:
    """Finished trials, counted in the journal's text (no optuna lock taken while the
    tuner writes it)."""
    if not path.exists():
        return 0
    n = 0
    for line in path.read_text().splitlines():
        with contextlib.suppress(json.JSONDecodeError):
            n += json.loads(line).get("state") == optuna.trial.TrialState.COMPLETE.value
    return n


def test_sigint_keeps_finished_trials_and_resume_adds_up(tmp_path: Path) -> None:
    campaign = tmp_path / "c.toml"
    campaign.write_text(
        'name = "tiny"\nscenario = "hover"\ncontrollers = ["se3"]\nsamples = 1\n'
        '[set]\nduration = 0.6\n[vary."payload.mass"]\ndistribution = "uniform"\n'
        'low = 0.0\nhigh = 0.8\n[tune]\nstatistic = "p95"\n'
    )
    out = tmp_path / "out"
    argv = [sys.executable, "-m", "uamkit.cli", "tune", "se3", "--campaign", str(campaign),
            "--trials", "500", "--samples", "2", "--validate", "2", "--gains", "k_x,k_v",
            "--out", str(out)]  # fmt: skip
    proc = subprocess.Popen(argv, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if _finished_in_journal(out / "journal.log") >= 3:
            break
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    kept = len(_trials(out))
    assert kept >= 3
    assert not (out / "report").exists()
    env = dict(os.environ)
    res = subprocess.run(
        [*argv[:8], str(kept + 2), *argv[9:], "--resume"],
        capture_output=True, text=True, env=env, timeout=120,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert f"{kept + 2} trials (2 now)" in res.stdout
    assert len(_trials(out)) == kept + 2
    assert json.loads((out / "report" / "result.json").read_text())["objective"]["statistic"] == (
        "p95"
    )


def test_the_ranges_table_of_the_docs_is_the_metadata() -> None:
    from uamkit.tune.space import ranges_markdown

    text = (Path(__file__).parents[1] / "docs" / "tuning.md").read_text(encoding="utf-8")
    begin = "<!-- ranges:begin (generated by uamkit.tune.space.ranges_markdown) -->\n"
    inside = text[text.index(begin) + len(begin) : text.index("<!-- ranges:end -->")]
    assert inside == ranges_markdown(), "regenerate the ranges section of docs/tuning.md"


def test_reproduce_tuned_section_tunes_both_with_the_same_budget(tmp_path: Path) -> None:
    from uamkit.cli import main
    from uamkit.reproduce import EXPERIMENTS, tuned_section

    (tmp_path / "report.md").write_text("# report\n")
    doc = tuned_section(tmp_path, trials=2, samples=2, validate=2)
    assert set(doc["controllers"]) == {"proposed", "baseline"}
    for c, v in doc["controllers"].items():
        assert v["tuning"]["best"] <= v["tuning"]["defaults"]
        study = json.loads((tmp_path / f"tuned-{c}" / "tune.json").read_text())
        assert (study["samples"], study["seed"]) == (2, 0)  # the same budget for both
    # the re-run tables are the tuned gains' own runs (an independent run per scenario)
    fragment = tomllib.loads(doc["controllers"]["baseline"]["best_toml"])["controller"]
    items = {f"controller.{k}": v for k, v in fragment.items() if k != "type"}
    exp = EXPERIMENTS[1]
    res = uamkit.simulate(
        exp.scenario, "baseline", **{k.replace(".", "__"): v for k, v in items.items()}
    )
    table = next(t for t in doc["tables"] if t["scenario"] == exp.scenario)
    assert table["tuned"]["baseline"] == [float(x) for x in res.rmse()[exp.metric]]
    text = (tmp_path / "report.md").read_text()
    assert text.startswith("# report\n") and "## Tuned comparison" in text
    assert main(["reproduce", "--tuned", "--tuned-trials", "0", "--out", str(tmp_path)]) == 2


def test_the_docstring_example_runs() -> None:
    import doctest

    import uamkit.tune

    result = doctest.testmod(uamkit.tune, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.attempted >= 3 and result.failed == 0


def test_cli_errors_exit_2_with_one_line_and_the_module_is_callable(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from uamkit.cli import main

    argv = ["tune", "se3", "--scenario", "hover", "--trials", "2", "--out", str(tmp_path / "o")]
    assert main([*argv, "--gains", "k_x,k_q"]) == 2
    err = capsys.readouterr().err
    assert err == (
        "uamkit: error: unknown gain `k_q` of controller se3 (known: k_x, k_v, k_r, k_omega, "
        "tau_d, derivative_form, rate_feedforward)\n"
    )
    assert main([*argv, "--range", "k_x=1:2:cubic"]) == 2
    assert "expected scale log or linear" in capsys.readouterr().err
    assert main([*argv, "--samples", "3"]) == 2
    assert "a scenario without varied fields is one sample" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()  # nothing written for bad input
    r = uamkit.tune(  # type: ignore[operator]
        "se3", scenario="hover", out=tmp_path / "ok", trials=2, gains=["k_x"]
    )
    assert r.trials == 2


def test_cmaes_is_seeded_too(tmp_path: Path) -> None:
    a = _tiny(tmp_path / "a", sampler="cmaes", trials=4)
    b = _tiny(tmp_path / "b", sampler="cmaes", trials=4)
    assert _trials(tmp_path / "a") == _trials(tmp_path / "b")
    assert a.best_gains == b.best_gains and a.best.value <= a.defaults.value
    with pytest.raises(tune.TuneError, match=r"^invalid value for `sampler`: 'grid' \(expected"):
        _tiny(tmp_path / "c", sampler="grid")


def test_a_result_folder_with_a_listed_subfolder_is_replaceable(tmp_path: Path) -> None:
    """reproduce --tuned keeps its studies in subfolders of the result folder."""
    from uamkit.output import OutputFolderError, staged_folder

    out = tmp_path / "r"
    for _ in range(2):  # the second write replaces the first, subfolder and all
        with staged_folder(out, kind="reproduce") as tmp:
            (tmp / "tuned-se3" / "report").mkdir(parents=True)
            (tmp / "tuned-se3" / "report" / "best.toml").write_text("[controller]\n")
    (out / "tuned-se3" / "mine.txt").write_text("not uamkit's")
    with pytest.raises(OutputFolderError, match=r"holds files uamkit did not write \(tuned-se3\)"):
        with staged_folder(out, kind="reproduce"):
            pass
    assert (out / "tuned-se3" / "mine.txt").exists()
