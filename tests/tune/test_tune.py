"""uamkit.tune: gain metadata, search space and objective errors, determinism, divergence
scored, the TOML fragment, a Python controller class, interruption and resume.

``uamkit.tune`` in detail: every input message (space, ranges, objective, tune's own
arguments, folders, sample sets), the objective recomputed by hand, the trial loop on an
in-memory study, the report files, and :func:`uamkit.tune.tune`'s plumbing with a
stand-in for the trial evaluation whose scores are known in closed form (so the best
trial, the header line, ``result.json``, ``trials.csv`` and the options reaching the
evaluation are checked against numbers computed here). ``test_tune`` runs real studies.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import tomllib

import uamkit
from tests.tune.helpers import CAMPAIGN, CAMPAIGN_TUNE, _cols, _tiny, optuna, tune_module
from uamkit import _core, tune
from uamkit.runs.metrics import all_columns, known_metrics
from uamkit.tune import folder as tfolder
from uamkit.tune import report as treport
from uamkit.tune import search as tsearch
from uamkit.tune.evaluate import evaluate
from uamkit.tune.objective import Objective, Score, parse_objective
from uamkit.tune.samples import SampleSet, base_campaign, rows_equal, sample_set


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
         "effort, effort_thrust, saturation, chatter, torque_limit)"),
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


@pytest.mark.subprocess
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

    text = (Path(__file__).parents[2] / "docs" / "tuning.md").read_text(encoding="utf-8")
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


_SE3 = tomllib.loads(uamkit.NativeController("se3").config_toml())["controller"]
SE3_DEFAULTS = {"k_x": _SE3["k_x"], "k_v": _SE3["k_v"]}


def err(exc: pytest.ExceptionInfo[BaseException]) -> str:
    return str(exc.value)


# --- space ----------------------------------------------------------------------------


class Tunable:
    tunable = {"kp": (0.1, 10.0, "log"), "kd": (0.0, 2.0)}

    def __init__(self, kp: float = 2.0, kd: float = 0.5) -> None:
        self.kp, self.kd = kp, kd


def test_gain_info_native_and_python() -> None:
    with pytest.raises(tune.TuneError) as e:
        tune.gain_info("lqr")
    assert err(e) == (
        "unknown controller 'lqr' (known: proposed, baseline, se3, pid, or a Python class "
        "with `tunable`)"
    )
    infos = tune.gain_info("se3")
    assert [i.name for i in infos] == [d["name"] for d in _core.gain_metadata("se3")]
    choice = next(i for i in infos if i.kind == "choice")
    assert choice.choices == ("output-first", "advance-first") and not choice.tuned
    assert tune.gain_info(Tunable) == [
        tune.GainInfo("kp", "", "float", 0.1, 10.0, "log", True),
        tune.GainInfo("kd", "", "float", 0.0, 2.0, "linear", True),
    ]
    attrs: list[Any] = [None, {}, [("kp", (1.0, 2.0))]]
    for attr in attrs:
        cls = type("NoGains", (), {} if attr is None else {"tunable": attr})
        with pytest.raises(tune.TuneError) as e:
            tune.gain_info(cls)
        assert err(e) == (
            "controller class NoGains declares no `tunable` parameters (expected a class "
            'attribute such as tunable = {"kp": (0.1, 10.0, "log")})'
        )
    for spec in ("0.1:1", (1.0,), (1.0, 2.0, "log", 4), 3.0):
        cls = type("Bad", (), {"tunable": {"kp": spec}})
        with pytest.raises(tune.TuneError) as e:
            tune.gain_info(cls)
        assert err(e) == (
            f"invalid range for gain `kp` in Bad.tunable: {spec!r} "
            "(expected (low, high) or (low, high, 'log'|'linear'))"
        )


@pytest.mark.parametrize(
    ("low", "high", "scale", "message"),
    [
        (1.0, 1.0, "log", "1.0:1.0:log (expected finite numbers, low < high)"),
        (True, 2.0, "linear", "True:2.0:linear (expected finite numbers, low < high)"),
        (1.0, "2", "linear", "1.0:2:linear (expected finite numbers, low < high)"),
        (-math.inf, 2.0, "linear", "-inf:2.0:linear (expected finite numbers, low < high)"),
        (1.0, math.nan, "linear", "1.0:nan:linear (expected finite numbers, low < high)"),
        (-1.0, 2.0, "log", "-1.0:2.0:log (expected 0 < low < high for a log scale)"),
        (0, 2, "log", "0:2:log (expected 0 < low < high for a log scale)"),
        (1.0, 2.0, "Log", "1.0:2.0:Log (expected scale log or linear)"),
    ],
)
def test_range_messages(low: Any, high: Any, scale: str, message: str) -> None:
    with pytest.raises(tune.TuneError) as e:
        tune.search_space("se3", ranges={"k_x": (low, high, scale)})
    assert err(e) == f"invalid range for gain `k_x`: {message}"


def test_search_space_defaults_order_and_kinds() -> None:
    space = tune.search_space("se3")
    expected: list[str] = []
    for d in _core.gain_metadata("se3"):
        if d["tuned"]:
            expected += (
                [f"{d['name']}[{k}]" for k in range(3)] if d["kind"] == "vector3" else [d["name"]]
            )
    assert [p.name for p in space] == expected
    assert space[2] == tune.Param("k_r[0]", "k_r", 2.0, 300.0, "log")
    # the struct's order whatever the order given; a gain given a range is tuned
    space = tune.search_space(
        "se3",
        ["rate_feedforward", "k_v", "derivative_form"],
        {"k_x": (3.0, 30.0), "tau_d": [0.02, 0.2, "linear"]},
    )
    assert space == [
        tune.Param("k_x", "k_x", 3.0, 30.0, "log"),  # (low, high): the default scale
        tune.Param("k_v", "k_v", 1.5, 150.0, "log"),
        tune.Param("tau_d", "tau_d", 0.02, 0.2, "linear"),
        tune.Param("derivative_form", "derivative_form", 0.0, 1.0, "linear", False,
                   ("output-first", "advance-first")),
        tune.Param("rate_feedforward", "rate_feedforward", 0.0, 1.0, "linear", True),
    ]  # fmt: skip
    assert [p.to_doc() for p in space[2:]] == [
        {"name": "tau_d", "low": 0.02, "high": 0.2, "scale": "linear"},
        {"name": "derivative_form", "choices": ["output-first", "advance-first"]},
        {"name": "rate_feedforward", "low": 0.0, "high": 1.0, "scale": "switch"},
    ]
    assert tune.search_space(Tunable) == [
        tune.Param("kp", "kp", 0.1, 10.0, "log"),
        tune.Param("kd", "kd", 0.0, 2.0, "linear"),
    ]
    assert tune.search_space(Tunable, [], {"kd": (0.5, 1.0, "log")}) == [
        tune.Param("kd", "kd", 0.5, 1.0, "log")
    ]


def test_search_space_messages() -> None:
    cases: list[tuple[Any, Any, Any, str]] = [
        ("se3", [], None, "no gain to tune (expected at least one gain name)"),
        ("se3", ["k_x"], {"lam": (1.0, 2.0)}, "unknown gain `lam` of controller se3 (known: "
         "k_x, k_v, k_r, k_omega, tau_d, derivative_form, rate_feedforward)"),
        (Tunable, ["ki"], None, "unknown gain `ki` of controller Tunable (known: kp, kd)"),
        ("se3", None, {"derivative_form": ("a", "b")}, "invalid range for gain "
         "`derivative_form`: ('a', 'b') (a choice is searched over "
         "output-first/advance-first; give no range)"),
        ("se3", None, {"k_x": "1:2"}, "invalid range for gain `k_x` in ranges: '1:2' "
         "(expected (low, high) or (low, high, 'log'|'linear'))"),
        ("se3", None, {"k_x": (1.0, 2.0, "log", 1)}, "invalid range for gain `k_x` in ranges: "
         "(1.0, 2.0, 'log', 1) (expected (low, high) or (low, high, 'log'|'linear'))"),
    ]  # fmt: skip
    for controller, gains, ranges, message in cases:
        with pytest.raises(tune.TuneError) as e:
            tune.search_space(controller, gains, ranges)
        assert err(e) == message


def test_parse_range() -> None:
    assert tune.parse_range("k_x=1:50") == ("k_x", (1.0, 50.0))
    assert tune.parse_range("k_r=0.5:2e2:linear") == ("k_r", (0.5, 200.0, "linear"))
    for text in ("k_x", "=1:2", "k_x=1", "k_x=1:2:log:3", "k_x:1:2"):
        with pytest.raises(tune.TuneError) as e:
            tune.parse_range(text)
        assert err(e) == (f"invalid --range {text!r} (expected NAME=LOW:HIGH or NAME=LOW:HIGH:log)")
    for text, rest in (("k_x=a:2", "a:2"), ("k_x=1:b:log", "1:b:log")):
        with pytest.raises(tune.TuneError) as e:
            tune.parse_range(text)
        assert err(e) == (
            f"invalid range for gain `k_x`: {rest} (expected finite numbers, low < high)"
        )


def test_parse_objective() -> None:
    assert parse_objective(None) == Objective()
    custom = Objective("attitude_rmse", "max", 3.0, 0.1, 0.2, 0.3, 0.4)
    assert parse_objective(custom) == custom
    assert parse_objective(custom.to_doc()) == custom
    assert custom.to_doc() == {
        "metric": "attitude_rmse", "statistic": "max", "divergence": 3.0, "effort": 0.1,
        "effort_thrust": 0.2, "saturation": 0.3, "torque_limit": 0.4,
    }  # fmt: skip
    parsed = parse_objective({"divergence": 2, "torque_limit": 0})
    assert parsed == Objective(divergence=2.0, torque_limit=0.0)
    assert isinstance(parsed.divergence, float)
    with pytest.raises(tune.TuneError) as e:
        parse_objective({"metric": "rmse"})
    assert err(e) == (
        f"invalid value for `tune.metric`: 'rmse' (expected a metric: {', '.join(known_metrics())})"
    )
    fields = ("divergence", "effort", "effort_thrust", "saturation", "torque_limit", "chatter")
    for field in fields:
        for bad in (-0.5, math.inf, math.nan, True, "1"):
            with pytest.raises(tune.TuneError) as e:
                parse_objective({field: bad})
            assert err(e) == (
                f"invalid value for `tune.{field}`: {bad!r} (expected a finite number >= 0)"
            )
    with pytest.raises(tune.TuneError) as e:
        parse_objective({"statistic": "Mean"})
    assert err(e) == (
        "invalid value for `tune.statistic`: 'Mean' (expected one of mean, median, p95, max)"
    )


# --- samples and evaluation -------------------------------------------------------------


def test_base_campaign_and_sample_sets(tmp_path: Path) -> None:
    for campaign, scenario in ((None, None), (CAMPAIGN_TUNE, "hover")):
        with pytest.raises(tune.TuneError) as e:
            base_campaign(campaign, scenario)
        assert err(e) == "give exactly one of a campaign and a scenario to tune on"
    with pytest.raises(tune.TuneError) as e:
        base_campaign(None, "nowhere.toml")
    assert err(e) == (
        f"unknown scenario 'nowhere.toml' (expected a shipped scenario: "
        f"{', '.join(uamkit.scenarios())}, or a .toml file)"
    )
    b = base_campaign(None, "hover")
    assert (b.name, b.scenario, b.controllers, b.vary, b.samples) == ("hover", "hover", (), (), 1)
    path = tmp_path / "my-hover.toml"
    path.write_text(uamkit.load_scenario("hover").to_toml(), encoding="utf-8")
    b = base_campaign(None, path)
    assert (b.name, b.scenario) == ("my-hover", str(path.resolve()))
    bad = tmp_path / "bad.toml"
    bad.write_text("duration = -1.0\n", encoding="utf-8")
    with pytest.raises(uamkit.UamkitError):
        base_campaign(None, bad)
    with pytest.raises(tune.TuneError) as e:
        sample_set(base_campaign(None, "hover"), 2, 0, "se3")
    assert err(e) == (
        "invalid value for `samples`: 2 (a scenario without varied fields is one sample; "
        "give a campaign to tune on several)"
    )
    one = sample_set(base_campaign(None, "hover"), 1, 0, "se3")
    assert one.params == {} and one.samples == 1 and one.seed == 0
    c = base_campaign(CAMPAIGN_TUNE, None)
    a, a2, other = (
        sample_set(c, 4, 3, "se3"),
        sample_set(c, 4, 3, "se3"),
        sample_set(c, 4, 4, "se3"),
    )
    assert list(a.params) == ["payload.mass"] and len(a.params["payload.mass"]) == 4
    assert np.all((0.0 <= a.params["payload.mass"]) & (a.params["payload.mass"] <= 0.8))
    assert rows_equal(a, a2) and not rows_equal(a, other)
    assert not rows_equal(a, SampleSet(c, 4, 3, {}))
    assert (a.campaign, a.samples, a.seed) == (c, 4, 3)


def test_evaluate_native_rows_in_sample_order_over_chunks() -> None:
    c = base_campaign(CAMPAIGN_TUNE, None)
    samples = sample_set(c, 3, 0, "se3")
    cols = evaluate(samples, "se3", [{"k_x": 5.0}, {"k_x": 50.0, "rate_feedforward": True}],
                    chunk_size=1, workers=1)  # fmt: skip
    assert len(cols) == 2
    for i, col in enumerate(cols):
        assert col["sample"] == [0, 1, 2]
        assert col["controller"] == [f"trial-{i}"] * 3
        assert col["error_type"] == [None] * 3
    masses = samples.params["payload.mass"]
    for j, m in enumerate(masses):  # the same rows as direct runs
        sc = uamkit.load_scenario("hover").with_overrides(
            "se3", [("duration", "0.2"), ("controller.k_x", "5.0"),
                    ("payload.mass", _core.to_toml_literal(float(m)))],
        )  # fmt: skip
        direct = uamkit.simulate(sc).summary()
        assert cols[0]["position_rmse_z"][j] == direct["position_rmse"][2]
    assert cols[0]["position_rmse_z"] != cols[1]["position_rmse_z"]


class Failing:
    tunable = {"gain": (0.1, 2.0)}

    def __init__(self, gain: float = 1.0) -> None:
        self.gain = gain

    def outer(self, t: float, state: Any, ref: Any, dt: float) -> Any:
        raise uamkit.ControllerError("bad\n   outer")

    def inner(self, t: float, state: Any, dt: float) -> Any:
        raise uamkit.ControllerError("bad inner")


class Hovering:
    """No ``scenario`` argument: built from the gains only."""

    tunable = {"gain": (0.1, 2.0)}

    def __init__(self, gain: float = 1.0) -> None:
        self.gain = gain
        self._c: Any = None

    def outer(self, t: float, state: Any, ref: Any, dt: float) -> Any:
        if self._c is None:
            self._c = uamkit.Se3(uamkit.load_scenario("hover"), k_x=10.0 * self.gain)
        return self._c.outer(t, state, ref, dt)

    def inner(self, t: float, state: Any, dt: float) -> Any:
        return self._c.inner(t, state, dt)


def test_evaluate_options_reach_the_chunks(monkeypatch: pytest.MonkeyPatch) -> None:
    tevaluate: Any = sys.modules["uamkit.tune.evaluate"]  # the package's `evaluate` is the function
    seen: dict[str, Any] = {}
    chunk_tasks, run_chunks = tevaluate.chunk_tasks, tevaluate.run_chunks

    def tasks(spec: Any, params: Any, workers: Any) -> Any:
        seen["spec"], seen["workers"] = spec, workers
        return chunk_tasks(spec, params, workers)

    def run(tasks: Any, done: Any, *, client: Any, tag: str) -> Any:
        seen["client"], seen["tag"], seen["tasks"] = client, tag, len(tasks)
        return run_chunks(tasks, done, client=client, tag=tag)

    monkeypatch.setattr(tevaluate, "chunk_tasks", tasks)
    monkeypatch.setattr(tevaluate, "run_chunks", run)
    samples = sample_set(base_campaign(CAMPAIGN_TUNE, None), 2, 0, "se3")
    evaluate(samples, "se3", [{"k_x": 5.0, "rate_feedforward": True}], workers=1, tag="abc")
    assert (seen["workers"], seen["client"], seen["tag"], seen["tasks"]) == (1, None, "abc", 1)
    spec = seen["spec"]
    assert spec.samples == 2 and spec.chunk_size == 2  # default: one chunk of every sample
    assert [(c.label, c.type, c.gains) for c in spec.controllers] == [
        ("trial-0", "se3", (("k_x", 5.0), ("rate_feedforward", True)))
    ]
    evaluate(samples, "se3", [{}], chunk_size=1)
    assert seen["spec"].chunk_size == 1 and seen["tasks"] == 2 and seen["tag"] == "tune"
    assert seen["workers"] is None


def test_evaluate_python_class_rows() -> None:
    samples = sample_set(base_campaign(CAMPAIGN_TUNE, None), 2, 0, "se3")
    (cols,) = evaluate(samples, Failing, [{"gain": 0.5}])
    assert list(cols) == ["sample", "error_type", "error", *all_columns()]
    assert cols["sample"] == [0, 1] and cols["error_type"] == ["ControllerError"] * 2
    assert cols["error"][0] is not None and "bad outer" in cols["error"][0]
    assert "\n" not in cols["error"][0]
    assert all(math.isnan(v) for v in cols["position_rmse_x"])
    a, b = evaluate(samples, Hovering, [{"gain": 1.0}, {"gain": 2.0}])
    assert a["error_type"] == [None, None] and a["error"] == [None, None]
    assert a["position_rmse_z"] != b["position_rmse_z"]
    assert all(math.isfinite(v) for v in a["position_rmse_z"])


# --- folder ---------------------------------------------------------------------------


def test_open_folder_rules(tmp_path: Path) -> None:
    config = {"kind": "tune", "seed": 1, "space": [{"name": "k_x"}]}
    a_file = tmp_path / "f"
    a_file.write_text("x")
    with pytest.raises(tune.TuneError) as e:
        tfolder.open_folder(a_file, config, False)
    assert err(e) == f"output folder '{a_file}' is a file (expected a folder)"
    out = tmp_path / "a" / "b"
    assert tfolder.open_folder(out, config, False) == out
    text = (out / "tune.json").read_text(encoding="utf-8")
    assert text == json.dumps(config, indent=2, sort_keys=True) + "\n"
    with pytest.raises(tune.TuneError) as e:
        tfolder.open_folder(out, config, False)
    assert err(e) == (
        f"output folder '{out}' already holds a tuning study (continue it with --resume, "
        "or choose another folder)"
    )
    (out / "journal.log").write_text("")
    (out / "journal.log.lock").write_text("")
    (out / "report").mkdir()
    (out / ".hidden").write_text("")
    assert tfolder.open_folder(out, config, True) == out
    with pytest.raises(tune.TuneError) as e:
        tfolder.open_folder(out, {**config, "space": [{"name": "k_v"}]}, True)
    assert err(e) == (
        f"cannot resume the study in '{out}': its `space` differs "
        '(stored [{"name": "k_x"}], now [{"name": "k_v"}])'
    )
    with pytest.raises(tune.TuneError) as e:
        tfolder.open_folder(out, {**config, "new": 1}, True)
    assert err(e) == f"cannot resume the study in '{out}': its `new` differs (stored null, now 1)"
    (out / "notes.txt").write_text("")
    (out / "zz").mkdir()
    with pytest.raises(tune.TuneError) as e:
        tfolder.open_folder(out, config, True)
    assert err(e) == (
        f"output folder '{out}' holds files uamkit did not write: notes.txt, zz (expected an "
        "empty folder or a tuning folder)"
    )
    orphan = tmp_path / "orphan"
    orphan.mkdir()
    (orphan / "journal.log").write_text("")
    with pytest.raises(tune.TuneError) as e:
        tfolder.open_folder(orphan, config, True)
    assert err(e) == f"output folder '{orphan}' holds a journal without tune.json"
    assert not (orphan / "tune.json").exists()


def test_samplers_and_study_storage(tmp_path: Path) -> None:
    assert isinstance(tsearch._sampler("tpe", 1), optuna.samplers.TPESampler)
    assert isinstance(tsearch._sampler("cmaes", 1), optuna.samplers.CmaEsSampler)
    with pytest.raises(tune.TuneError) as e:
        tsearch._sampler("random", 1)
    assert err(e) == "invalid value for `sampler`: 'random' (expected one of tpe, cmaes)"
    study = tsearch.open_study(tmp_path, "tpe", 0)
    assert study.study_name == "uamkit-tune"
    assert study.direction == optuna.study.StudyDirection.MINIMIZE
    study.optimize(lambda t: t.suggest_float("a", 0.0, 1.0), n_trials=2)
    assert (tmp_path / "journal.log").is_file()
    assert isinstance(study.sampler, optuna.samplers.TPESampler)
    again = tsearch.open_study(tmp_path, "cmaes", 0)
    assert len(again.trials) == 2 and isinstance(again.sampler, optuna.samplers.CmaEsSampler)
    # the seed reaches the sampler: two studies with one seed suggest the same
    suggested = []
    for name in ("s1", "s2"):
        (tmp_path / name).mkdir()
        s = tsearch.open_study(tmp_path / name, "tpe", 11)
        s.optimize(lambda t: t.suggest_float("a", 0.0, 1.0), n_trials=12)
        suggested.append([t.params["a"] for t in s.trials])
    assert suggested[0] == suggested[1]
    # seeded: the same first suggestions
    a = tsearch._sampler("tpe", 5)
    b = tsearch._sampler("tpe", 5)
    sa = optuna.create_study(sampler=a)
    sb = optuna.create_study(sampler=b)
    for s in (sa, sb):
        s.optimize(lambda t: t.suggest_float("a", 0.0, 1.0), n_trials=3)
    assert [t.params for t in sa.trials] == [t.params for t in sb.trials]


# --- report ---------------------------------------------------------------------------
def test_grouped_and_best_toml() -> None:
    space = tune.search_space("se3", ["k_x", "k_r", "rate_feedforward"])
    gains = {"k_x": 12.5, "k_r[0]": 1.0, "k_r[1]": 2.0, "k_r[2]": 3.5, "rate_feedforward": True}
    assert treport.grouped(gains, space) == {
        "k_x": 12.5, "k_r": [1.0, 2.0, 3.5], "rate_feedforward": True,
    }  # fmt: skip
    assert treport.best_toml("se3", gains, space, "line one\nline two") == (
        '# line one\n# line two\n[controller]\ntype = "se3"\nk_x = 12.5\n'
        "k_r = [1.0, 2.0, 3.5]\nrate_feedforward = true\n"
    )
    py = tune.search_space(Tunable)
    assert treport.best_toml(Tunable, {"kp": 1.0, "kd": 0.25}, py, "h") == (
        "# h\n[gains]\nkp = 1.0\nkd = 0.25\n"
    )


# --- tune(): argument checks --------------------------------------------------------------
@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"trials": 0}, "invalid value for `trials`: 0 (expected an integer >= 1)"),
        ({"trials": True}, "invalid value for `trials`: True (expected an integer >= 1)"),
        ({"trials": 2.0}, "invalid value for `trials`: 2.0 (expected an integer >= 1)"),
        ({"parallel": 0}, "invalid value for `parallel`: 0 (expected an integer >= 1)"),
        ({"samples": -1}, "invalid value for `samples`: -1 (expected an integer >= 1)"),
        ({"validate": 0}, "invalid value for `validate`: 0 (expected an integer >= 1)"),
        ({"seed": -1}, "invalid value for `seed`: -1 (expected an integer >= 0)"),
        ({"seed": True}, "invalid value for `seed`: True (expected an integer >= 0)"),
        ({"seed": 1.0}, "invalid value for `seed`: 1.0 (expected an integer >= 0)"),
        ({"sampler": "grid"}, "invalid value for `sampler`: 'grid' (expected one of tpe, cmaes)"),
        ({"backend": "ray"}, "invalid value for `backend`: 'ray' (expected local or dask)"),
        ({"scheduler": "tcp://h:1"}, "a scheduler or a client needs backend 'dask'"),
        ({"client": object()}, "a scheduler or a client needs backend 'dask'"),
        ({"campaign": {**CAMPAIGN_TUNE, "tune": 3}}, "invalid value for `tune`: 3 (expected a table)"),  # noqa: E501
        ({"campaign": {**CAMPAIGN_TUNE, "tune": {"metric": "x"}}}, "invalid value for `tune.metric`: "  # noqa: E501
         "'x' (expected a metric: " + ", ".join(known_metrics()) + ")"),
        ({"campaign": None}, "give exactly one of a campaign and a scenario to tune on"),
    ],
)  # fmt: skip
def test_tune_argument_messages(tmp_path: Path, kwargs: dict[str, Any], message: str) -> None:
    args: dict[str, Any] = {"campaign": CAMPAIGN_TUNE, "out": tmp_path / "o", "trials": 2}
    args.update(kwargs)
    with pytest.raises(tune.TuneError) as e:
        tune.tune("se3", **args)
    assert err(e) == message
    assert not (tmp_path / "o").exists()


def test_default_gains() -> None:
    base = base_campaign({**CAMPAIGN_TUNE, "set": {"duration": 0.2, "controller.k_x": 7.5}}, None)
    space = tune.search_space("se3", ["k_x", "k_r", "tau_d"])
    se3 = _SE3
    assert tune.default_gains("se3", base, space) == {
        "k_x": 7.5,  # the campaign's set field
        "k_r[0]": se3["k_r"][0], "k_r[1]": se3["k_r"][1], "k_r[2]": se3["k_r"][2],
        "tau_d": se3["tau_d"],
    }  # fmt: skip

    class NoDefaults:
        tunable = {"a": (1.0, 100.0, "log"), "b": (1.0, 3.0), "c": (0.5, 1.0)}

        def __init__(self, a: float, b: float, c: int = 1) -> None:
            pass

    gains = tune.default_gains(NoDefaults, base, tune.search_space(NoDefaults))
    assert gains == {"a": pytest.approx(10.0), "b": 2.0, "c": 1.0}
    assert type(gains["c"]) is float
    assert tune.default_gains(Tunable, base, tune.search_space(Tunable)) == {"kp": 2.0, "kd": 0.5}
    assert tune_module._controller_id("se3") == "se3"
    assert tune_module._controller_id(Tunable) == f"{__name__}.Tunable"
    assert tune_module.base_scenario_type(base_campaign(None, "paper-position")) == "proposed"


# --- tune(): the plumbing, with scores known in closed form --------------------------------


def _closed_form(sset: SampleSet, gains: Mapping[str, Any]) -> np.ndarray:
    """A sample's metric: a bowl in log k_x around 20 plus a row- and seed-dependent part."""
    bowl = (
        0.01 * math.log(gains["k_x"] / 20.0) ** 2
        + 0.001 * math.log(gains.get("k_v", 8.0) / 8.0) ** 2
    )
    rows = np.arange(sset.samples, dtype=float)
    return bowl + 0.01 * (rows + 1) + 0.1 * sset.seed


class FakeEvaluate:
    def __init__(self) -> None:
        self.calls: list[dict[str, Any]] = []

    def __call__(
        self, sset: SampleSet, controller: Any, gain_sets: Sequence[Mapping[str, Any]], **kw: Any
    ) -> list[dict[str, Any]]:
        gains = [dict(g) for g in gain_sets]
        call = {"seed": sset.seed, "samples": sset.samples, "controller": controller}
        self.calls.append({**call, "n": len(gain_sets), "gains": gains, **kw})
        out = []
        for g in gain_sets:
            m = _closed_form(sset, g)
            bad = g["k_x"] > 150.0
            out.append(_cols(m, error_type=["DivergenceError" if bad else None] * len(m)))
        return out


@pytest.fixture
def fake_evaluate(monkeypatch: pytest.MonkeyPatch) -> FakeEvaluate:
    fake = FakeEvaluate()
    monkeypatch.setattr(tune_module, "evaluate", fake)
    return fake


def _stored(folder: Path) -> list[Any]:
    return tsearch.complete_trials(tsearch.open_study(folder, "tpe", 0))


def test_tune_plumbing(
    tmp_path: Path, fake_evaluate: FakeEvaluate, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "t"
    r = tune.tune(
        "se3", campaign=CAMPAIGN_TUNE, out=out, trials=6, samples=3, validate=2, seed=2,
        gains=["k_x", "k_v"], ranges={"k_x": (5.0, 200.0)}, parallel=2, workers=1,
        chunk_size=2, objective={"divergence": 4.0}, progress=True,
    )  # fmt: skip
    bar = capsys.readouterr().err
    assert "\rtune se3:   0%|" in bar and "| 0/6 [" in bar and "trial/s]" in bar
    assert bar.split("\r")[-2].strip() == ""  # cleared at the end
    config = json.loads((out / "tune.json").read_text())
    space = [
        {"name": "k_x", "low": 5.0, "high": 200.0, "scale": "log"},
        {"name": "k_v", "low": 1.5, "high": 150.0, "scale": "log"},
    ]
    assert config == {
        "kind": "tune", "controller": "se3", "campaign": config["campaign"],
        "objective": Objective(divergence=4.0).to_doc(), "space": space, "samples": 3,
        "validate": 2, "seed": 2, "sampler": "tpe", "parallel": 2, "finished": 6,
    }  # fmt: skip
    assert len(config["campaign"]) == 64
    # the evaluations: 3 batches of trials (2, 2, 2) on the tuning set, then validation
    calls = fake_evaluate.calls
    assert [(c["seed"], c["samples"], c["n"]) for c in calls] == [(2, 3, 2)] * 3 + [(3, 2, 2)]
    for c in calls:
        assert c["controller"] == "se3" and c["workers"] == 1 and c["chunk_size"] == 2
        assert c["client"] is None and c["tag"] == config["campaign"][:12]
    assert calls[0]["gains"][0] == SE3_DEFAULTS  # trial 0: the defaults
    trials = _stored(out)
    assert len(trials) == 6 and r.trials == 6 and r.ran == 6
    obj = Objective(divergence=4.0)

    def score(seed: int, k: int, gains: Mapping[str, Any]) -> Score:
        sset = SampleSet(base_campaign(CAMPAIGN_TUNE, None), k, seed, {})
        m = _closed_form(sset, gains)
        bad = gains["k_x"] > 150.0
        return obj.evaluate(_cols(m, error_type=["DivergenceError" if bad else None] * k))

    for t in trials:
        s = score(2, 3, t.params)
        assert t.value == s.value and t.user_attrs["failed"] == s.failed
        assert t.user_attrs["metric_mean"] == s.metric_mean or (
            math.isnan(s.metric_mean) and math.isnan(t.user_attrs["metric_mean"])
        )
    best = min(trials, key=lambda t: (t.value, t.number))
    assert r.best_gains == best.params
    assert r.best == Score(best.value, best.user_attrs["failed"], 3, best.user_attrs["metric_mean"])
    assert r.defaults == score(2, 3, SE3_DEFAULTS)
    assert calls[-1]["gains"] == [SE3_DEFAULTS, best.params]
    assert r.validation_defaults == score(3, 2, SE3_DEFAULTS)
    assert r.validation_best == score(3, 2, best.params)
    assert r.folder == out and r.report == out / "report"
    header = (
        f"uamkit tune se3: trial #{best.number} of 6, mean of position_rmse = "
        f"{best.value:.6g} on 3 samples (defaults {r.defaults.value:.6g}); validation on 2 "
        f"fresh samples: {r.validation_best.value:.6g} (defaults "
        f"{r.validation_defaults.value:.6g})"
    )
    fragment = (r.report / "best.toml").read_text()
    assert fragment == treport.best_toml("se3", best.params, tune.search_space(
        "se3", ["k_x", "k_v"], {"k_x": (5.0, 200.0)}), header)  # fmt: skip
    assert fragment.splitlines()[0] == f"# {header}"
    doc = json.loads((r.report / "result.json").read_text())

    def sdoc(s: Score) -> dict[str, Any]:
        return {"value": s.value, "failed": s.failed, "samples": s.samples,
                "metric_mean": s.metric_mean}  # fmt: skip

    assert doc == {
        "controller": "se3", "campaign": "tiny", "sampler": "tpe", "seed": 2, "trials": 6,
        "objective": obj.to_doc(), "space": space, "best_trial": best.number,
        "best_gains": best.params, "default_gains": SE3_DEFAULTS, "best_toml": fragment,
        "tuning": {"samples": 3, "seed": 2, "defaults": sdoc(r.defaults),
                   "best": sdoc(r.best)},
        "validation": {"samples": 2, "seed": 3, "defaults": sdoc(r.validation_defaults),
                       "best": sdoc(r.validation_best)},
        "importance": doc["importance"],
    }  # fmt: skip
    assert isinstance(doc["importance"], dict) and set(doc["importance"]) == {"k_x", "k_v"}
    csv = (r.report / "trials.csv").read_text().splitlines()
    assert csv[0] == "trial,value,failed,k_x,k_v"
    assert csv[1:] == [
        f"{t.number},{t.value!r},{t.user_attrs['failed']},{t.params['k_x']!r},{t.params['k_v']!r}"
        for t in trials
    ]
    # resume: more trials, the same study; the defaults are not run again
    calls.clear()
    r2 = tune.tune(
        "se3", campaign=CAMPAIGN_TUNE, out=out, trials=7, samples=3, validate=2, seed=2,
        gains=["k_x", "k_v"], ranges={"k_x": (5.0, 200.0)}, parallel=2, workers=1,
        chunk_size=2, objective={"divergence": 4.0}, resume=True, progress=True,
    )  # fmt: skip
    assert "| 6/7 [" in capsys.readouterr().err  # the bar starts at the trials kept
    assert (r2.trials, r2.ran) == (7, 1)
    assert [c["n"] for c in calls] == [1, 2] and calls[0]["gains"][0] != SE3_DEFAULTS


@pytest.mark.filterwarnings("ignore:Fixed parameter k_x:UserWarning")  # defaults outside
def test_tune_failed_trials_and_score_doc(tmp_path: Path, fake_evaluate: FakeEvaluate) -> None:
    # every trial but the defaults diverges (k_x > 150)
    r = tune.tune(
        "se3", campaign=CAMPAIGN_TUNE, out=tmp_path / "f", trials=3, samples=2, gains=[],
        ranges={"k_x": (160.0, 190.0)}, objective={"divergence": 7.0, "statistic": "max"},
        sampler="cmaes",
    )  # fmt: skip
    assert [c["seed"] for c in fake_evaluate.calls] == [0, 0, 0, 1]
    assert [c["samples"] for c in fake_evaluate.calls] == [2, 2, 2, 2]  # validate = samples
    assert [c["workers"] for c in fake_evaluate.calls] == [None] * 4
    trials = _stored(tmp_path / "f")
    assert [t.value for t in trials[1:]] == [7.0, 7.0]
    assert [t.user_attrs["failed"] for t in trials] == [0, 2, 2]
    assert r.best == r.defaults and r.best_gains == {"k_x": _SE3["k_x"]}
    doc = json.loads((r.report / "result.json").read_text())
    assert doc["sampler"] == "cmaes" and doc["objective"]["statistic"] == "max"
    assert doc["tuning"]["defaults"]["samples"] == 2
    assert tune_module._score_doc(Score(math.inf, 2, 2, math.nan)) == {
        "value": None,
        "failed": 2,
        "samples": 2,
        "metric_mean": None,
    }
    assert tune_module._score_doc(Score(0.5, 0, 3, 0.25)) == {
        "value": 0.5,
        "failed": 0,
        "samples": 3,
        "metric_mean": 0.25,
    }


def test_tune_campaign_identity(tmp_path: Path, fake_evaluate: FakeEvaluate) -> None:
    def campaign_hash(name: str, campaign: dict[str, Any]) -> str:
        tune.tune("se3", campaign=campaign, out=tmp_path / name, trials=1, samples=1,
                  gains=["k_x"])  # fmt: skip
        return str(json.loads((tmp_path / name / "tune.json").read_text())["campaign"])

    a = campaign_hash("a", CAMPAIGN_TUNE)
    renamed = {**CAMPAIGN_TUNE, "name": "other", "description": "d", "samples": 9,
               "controllers": ["pid"], "chunk_size": 3}  # fmt: skip
    assert campaign_hash("b", renamed) == a
    assert campaign_hash("c", {**CAMPAIGN_TUNE, "set": {"duration": 0.3}}) != a
    doc = base_campaign(CAMPAIGN_TUNE, None).to_doc()
    for key in ("controllers", "samples", "chunk_size", "name", "description", "success",
                "report"):  # fmt: skip
        doc.pop(key, None)
    assert a == hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()
    # a scenario: one sample, the scenario's name
    r = tune.tune("se3", scenario="hover", out=tmp_path / "s", trials=1, gains=["k_x"])
    assert json.loads((r.report / "result.json").read_text())["campaign"] == "hover"
    assert r.trials == 1 and r.best == r.defaults and r.defaults.samples == 1


def test_tune_dask_backend_reaches_the_evaluation(
    tmp_path: Path, fake_evaluate: FakeEvaluate, monkeypatch: pytest.MonkeyPatch
) -> None:
    opened: list[tuple[Any, ...]] = []

    @contextlib.contextmanager
    def dask_client(scheduler: Any, client: Any, workers: Any) -> Iterator[str]:
        opened.append((scheduler, client, workers))
        yield "CLIENT"
        opened.append(("closed",))

    monkeypatch.setattr(tune_module, "dask_client", dask_client)
    tune.tune("se3", campaign=CAMPAIGN_TUNE, out=tmp_path / "d", trials=1, samples=1, gains=["k_x"],
              backend="dask", scheduler="tcp://h:1", workers=3)  # fmt: skip
    assert opened == [("tcp://h:1", None, 3), ("closed",)]
    assert [(c["client"], c["workers"]) for c in fake_evaluate.calls] == [("CLIENT", 1)] * 2
    fake_evaluate.calls.clear()
    tune.tune("se3", campaign=CAMPAIGN_TUNE, out=tmp_path / "l", trials=1, samples=1, gains=["k_x"],
              backend="dask", client="MINE", workers=2)  # fmt: skip
    assert opened[2:] == [(None, "MINE", 2), ("closed",)]
    assert [(c["client"], c["workers"]) for c in fake_evaluate.calls] == [("CLIENT", 1)] * 2


def test_the_module_is_callable(tmp_path: Path, fake_evaluate: FakeEvaluate) -> None:
    r = tune_module("se3", campaign=CAMPAIGN_TUNE, out=tmp_path / "m", trials=1, gains=["k_x"])
    assert isinstance(r, tune.TuneResult) and r.trials == 1
    assert isinstance(tune_module, type(sys))
    # a campaign's default: 16 samples, validated on as many
    assert [(c["seed"], c["samples"]) for c in fake_evaluate.calls] == [(0, 16), (1, 16)]
    assert r.best.samples == 16 and r.validation_best.samples == 16


def test_arm_gains_in_the_best_toml_are_an_arm_controller_table() -> None:
    space = tune.search_space("proposed", ["lambda", "arm.controller.k_p"], None, "joint-pd")
    gains = {"lambda[0]": 1.0, "lambda[1]": 2.0, "lambda[2]": 3.0, "arm.controller.k_p": 25.0}
    assert treport.best_toml("proposed", gains, space, "h", "joint-pd") == (
        '# h\n[controller]\ntype = "proposed"\nlambda = [1.0, 2.0, 3.0]\n\n'
        '[arm.controller]\ntype = "joint-pd"\nk_p = 25.0\n'
    )
    arm_only = tune.search_space("proposed", ["arm.controller.k_p"], None, "joint-pd")
    fragment = treport.best_toml(
        "proposed", {"arm.controller.k_p": 25.0}, arm_only, "h", "joint-pd"
    )
    assert fragment == '# h\n[arm.controller]\ntype = "joint-pd"\nk_p = 25.0\n'


def test_a_tiny_arm_gain_tuning_on_hover_reach_runs_end_to_end(tmp_path: Path) -> None:
    # Two trials of the joint-PD gains on the servo arm's reach, on joint tracking: trial 0
    # is the defaults and its score is the plain run's joint RMSE; the best's score is the
    # run with its gains, and its best.toml applied to the scenario reproduces it.
    result = tune.tune(
        "proposed",
        scenario="hover-reach",
        trials=2,
        out=tmp_path / "t",
        gains=["arm.controller.k_p", "arm.controller.k_d"],
        ranges={"arm.controller.k_p": (5.0, 60.0)},
        objective={"metric": "joint_rmse"},
        workers=1,
    )
    assert result.trials == 2 and result.best.failed == 0
    plain = uamkit.simulate("hover-reach").summary()["joint_rmse"]
    assert result.defaults.value == plain
    assert set(result.best_gains) == {"arm.controller.k_p", "arm.controller.k_d"}
    assert 5.0 <= result.best_gains["arm.controller.k_p"] <= 60.0
    assert result.best.value <= result.defaults.value
    tuned = uamkit.simulate(
        "hover-reach", **{k.replace(".", "__"): v for k, v in result.best_gains.items()}
    ).summary()["joint_rmse"]
    assert result.best.value == tuned
    doc = json.loads((result.report / "result.json").read_text())
    meta = {d["name"]: d["default"] for d in _core.gain_metadata("joint-pd")}
    assert doc["default_gains"] == {
        "arm.controller.k_p": meta["k_p"],
        "arm.controller.k_d": meta["k_d"],
    }
    fragment = tomllib.loads((result.report / "best.toml").read_text())
    assert fragment["arm"]["controller"]["type"] == "joint-pd"
    scenario = uamkit.load_scenario("hover-reach").with_overrides(
        None,
        [(f"arm.controller.{k}", _core.to_toml_literal(v))
         for k, v in fragment["arm"]["controller"].items()],
    )  # fmt: skip
    assert uamkit.simulate(scenario).summary()["joint_rmse"] == tuned


def test_a_gain_the_campaign_varies_is_not_tuned(tmp_path: Path) -> None:
    campaign = {
        "name": "servo", "scenario": "hover-reach", "controllers": ["proposed"], "samples": 2,
        "vary": {"arm.controller.k_p": {"distribution": "uniform", "low": 5.0, "high": 50.0}},
    }  # fmt: skip
    with pytest.raises(tune.TuneError) as e:
        tune.tune("proposed", campaign=campaign, trials=2, out=tmp_path / "o",
                  gains=["arm.controller.k_p"])  # fmt: skip
    assert err(e) == (
        "gain `arm.controller.k_p` is varied by the campaign (vary.arm.controller.k_p): "
        "tune it or vary it, not both"
    )
    assert not (tmp_path / "o").exists()
    # The shipped servo-sizing campaign tunes the arm gains on joint tracking.
    assert tune_module._campaign_tune_table("servo-sizing") == {"metric": "joint_rmse"}
