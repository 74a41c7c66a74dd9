"""``uamkit.tune`` in detail: every input message (space, ranges, objective, tune's own
arguments, folders, sample sets), the objective recomputed by hand, the trial loop on an
in-memory study, the report files, and :func:`uamkit.tune.tune`'s plumbing with a
stand-in for the trial evaluation whose scores are known in closed form (so the best
trial, the header line, ``result.json``, ``trials.csv`` and the options reaching the
evaluation are checked against numbers computed here). ``test_tune`` runs real studies."""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import signal
import sys
import threading
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import tomllib

import uamkit
from uamkit import _core, tune
from uamkit.runs.metrics import all_columns, known_metrics
from uamkit.tune import folder as tfolder
from uamkit.tune import report as treport
from uamkit.tune import search as tsearch
from uamkit.tune import space as tspace
from uamkit.tune.evaluate import evaluate
from uamkit.tune.objective import Objective, Score, parse_objective
from uamkit.tune.samples import SampleSet, base_campaign, rows_equal, sample_set

optuna = pytest.importorskip("optuna")
tune_module: Any = sys.modules["uamkit.tune"]

CAMPAIGN: dict[str, Any] = {
    "name": "tiny",
    "scenario": "hover",
    "controllers": ["se3"],
    "samples": 1,
    "set": {"duration": 0.2},
    "vary": {"payload.mass": {"distribution": "uniform", "low": 0.0, "high": 0.8}},
}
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


def test_ranges_markdown_rows() -> None:
    text = tspace.ranges_markdown()
    assert text.startswith(
        "**proposed**\n\n| gain | unit | kind | default range | scale | tuned by default |\n"
        "|---|---|---|---|---|---|\n"
    )
    assert "\n**se3**\n\n" in text and text.endswith("\n")
    lines = text.splitlines()
    assert "| `k_x` | N/m | float | 2 – 200 | log | yes |" in lines
    assert "| `derivative_form` | — | choice | `output-first` / `advance-first` | — | no |" in lines
    assert "| `rate_feedforward` | — | switch | false / true | — | no |" in lines
    assert "| `k_r` | N·m/rad | vector3 | 2 – 300 | log | yes |" in lines


# --- objective ------------------------------------------------------------------------


def _cols(rmse: Any, **extra: Any) -> dict[str, Any]:
    n = len(rmse)
    cols: dict[str, Any] = {"error_type": extra.pop("error_type", [None] * n)}
    cols["position_rmse_x"] = np.asarray(rmse, dtype=float)
    cols["position_rmse_y"] = np.zeros(n)
    cols["position_rmse_z"] = np.zeros(n)
    torque = np.asarray(extra.pop("torque", np.zeros(n)), dtype=float)
    for ax in "xyz":
        cols[f"torque_rms_{ax}"] = torque if ax == "y" else np.zeros(n)
    cols["thrust_rms"] = np.asarray(extra.pop("thrust", np.full(n, 20.0)), dtype=float)
    cols.update(extra)
    return cols


def test_objective_terms_one_at_a_time() -> None:
    cols = _cols([0.1, 0.2, 0.4], torque=[0.5, 2.0, 3.0], thrust=[10.0, 20.0, 30.0])
    rmse = np.array([0.1, 0.2, 0.4])
    torque = np.array([0.5, 2.0, 3.0])
    thrust = np.array([10.0, 20.0, 30.0])
    for obj, expected in (
        (Objective(), rmse),
        (Objective(effort=0.5), rmse + 0.5 * torque),
        (Objective(effort_thrust=0.01), rmse + 0.01 * thrust),
        (Objective(saturation=3.0), rmse + 3.0 * np.maximum(0, torque - 1.0)),
        (Objective(saturation=3.0, torque_limit=2.5), rmse + 3.0 * np.array([0, 0, 0.5])),
    ):
        scores, failed = obj.scores(cols)
        np.testing.assert_allclose(scores, expected, rtol=1e-12)
        assert failed == 0
    s = np.array([3.0, 1.0, 2.0, 10.0])
    assert Objective(statistic="mean").statistic_of(s) == 4.0
    assert Objective(statistic="median").statistic_of(s) == 2.5
    assert Objective(statistic="max").statistic_of(s) == 10.0
    assert Objective(statistic="p95").statistic_of(s) == pytest.approx(10.0 - 0.15 * 7.0)


def test_objective_failures_and_score() -> None:
    cols = _cols(
        [0.1, math.nan, 0.3, 0.2],
        error_type=[None, None, "ControllerError", None],
        torque=[0.0, 0.0, 0.0, math.nan],
    )
    obj = Objective(divergence=5.0, effort=1.0)
    scores, failed = obj.scores(cols)
    # NaN metric and an error count as failed; a NaN penalty only scores the divergence
    np.testing.assert_array_equal(scores, [0.1, 5.0, 5.0, 5.0])
    assert failed == 2
    s = obj.evaluate(cols)
    assert s == Score(value=float(np.mean([0.1, 5.0, 5.0, 5.0])), failed=2, samples=4,
                      metric_mean=float(np.mean([0.1, 0.3, 0.2])))  # fmt: skip
    none = Objective(divergence=2.0).evaluate(_cols([math.nan, math.nan]))
    assert none.value == 2.0 and none.failed == 2 and none.samples == 2
    assert math.isnan(none.metric_mean)
    scalar = Objective(metric="thrust_rms").evaluate(_cols([0.1, 0.2], thrust=[10.0, 14.0]))
    assert scalar == Score(12.0, 0, 2, 12.0)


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
    for field in ("divergence", "effort", "effort_thrust", "saturation", "torque_limit"):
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
    for campaign, scenario in ((None, None), (CAMPAIGN, "hover")):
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
    c = base_campaign(CAMPAIGN, None)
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
    c = base_campaign(CAMPAIGN, None)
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
    samples = sample_set(base_campaign(CAMPAIGN, None), 2, 0, "se3")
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
    samples = sample_set(base_campaign(CAMPAIGN, None), 2, 0, "se3")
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


# --- search ---------------------------------------------------------------------------


SPACE = [
    tune.Param("k_x", "k_x", 1.0, 100.0, "log"),
    tune.Param("k_r[1]", "k_r", 0.5, 2.0, "linear"),
    tune.Param("rate_feedforward", "rate_feedforward", 0.0, 1.0, "linear", True),
    tune.Param("mode", "mode", 0.0, 1.0, "linear", False, ("a", "b", "c")),
]
DEFAULTS = {"k_x": 10.0, "k_r[1]": 1.0, "rate_feedforward": False, "mode": "b"}


def _study(seed: int = 0) -> Any:
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    return optuna.create_study(sampler=optuna.samplers.TPESampler(seed=seed))


def _value(g: Mapping[str, Any]) -> float:
    return float(math.log(g["k_x"]) ** 2 + g["k_r[1]"] + (g["mode"] == "a"))


def test_run_trials_batches_defaults_and_attributes() -> None:
    study = _study()
    batches: list[int] = []
    progress: list[int] = []

    def ev(gain_sets: Sequence[Mapping[str, Any]]) -> list[tuple[float, dict[str, Any]]]:
        batches.append(len(gain_sets))
        out = []
        for g in gain_sets:
            v = math.nan if g["k_x"] > 90.0 else _value(g)
            out.append((v, {"failed": 0, "tag": g["mode"]}))
        return out

    assert tsearch.run_trials(study, SPACE, DEFAULTS, 5, 2, ev, progress.append) == 5
    assert batches == progress == [2, 2, 1]
    done = tsearch.complete_trials(study)
    assert [t.number for t in done] == [0, 1, 2, 3, 4]
    assert done[0].params == DEFAULTS and done[0].user_attrs["defaults"] is True
    assert done[0].value == _value(DEFAULTS)
    assert [t.user_attrs["defaults"] for t in done[1:]] == [False] * 4
    for t in done:
        p = t.params
        assert 1.0 <= p["k_x"] <= 100.0 and 0.5 <= p["k_r[1]"] <= 2.0
        assert isinstance(p["rate_feedforward"], bool) and p["mode"] in ("a", "b", "c")
        assert t.user_attrs["tag"] == p["mode"] and t.user_attrs["failed"] == 0
        assert t.value == (math.inf if p["k_x"] > 90.0 else _value(p))
        dist: Any = t.distributions
        assert dist["k_x"].log and not dist["k_r[1]"].log
    assert tsearch.gains_of(done[0].params, SPACE[:2]) == {"k_x": 10.0, "k_r[1]": 1.0}
    # enough trials: nothing runs; more: no second defaults trial
    assert tsearch.run_trials(study, SPACE, DEFAULTS, 5, 2, ev, progress.append) == 0
    assert tsearch.run_trials(study, SPACE, DEFAULTS, 7, 5, ev) == 2
    assert batches[-1] == 2 and progress == [2, 2, 1]
    assert sum(t.user_attrs["defaults"] for t in tsearch.complete_trials(study)) == 1


def test_only_the_first_trial_with_the_defaults_gains_is_the_defaults_trial() -> None:
    study = _study()

    def ev(gain_sets: Sequence[Mapping[str, Any]]) -> list[tuple[float, dict[str, Any]]]:
        return [(_value(g), {}) for g in gain_sets]

    assert tsearch.run_trials(study, SPACE, DEFAULTS, 1, 1, ev) == 1
    study.enqueue_trial(DEFAULTS)  # the same gains asked again (a user's enqueue, a sampler)
    assert tsearch.run_trials(study, SPACE, DEFAULTS, 2, 1, ev) == 1
    done = tsearch.complete_trials(study)
    assert [t.params for t in done] == [DEFAULTS, DEFAULTS]
    assert [t.user_attrs["defaults"] for t in done] == [True, False]


def test_run_trials_fails_running_trials_and_keeps_a_waiting_defaults_trial() -> None:
    study = _study()
    study.enqueue_trial(DEFAULTS)
    seen: list[dict[str, Any]] = []

    def ev(gain_sets: Sequence[Mapping[str, Any]]) -> list[tuple[float, dict[str, Any]]]:
        seen.extend(dict(g) for g in gain_sets)
        return [(_value(g), {}) for g in gain_sets]

    assert tsearch.run_trials(study, SPACE, DEFAULTS, 2, 1, ev) == 2
    assert seen[0] == DEFAULTS and seen[1] != DEFAULTS
    states = [t.state for t in study.trials]
    assert states == [optuna.trial.TrialState.COMPLETE] * 2
    killed = study.ask()  # left running by an interruption
    assert tsearch.run_trials(study, SPACE, DEFAULTS, 3, 1, ev) == 1
    assert study.trials[killed.number].state == optuna.trial.TrialState.FAIL
    assert len(tsearch.complete_trials(study)) == 3
    # a study without a defaults trial gets one first (the trial with the defaults' gains)
    fresh = _study()
    fresh.enqueue_trial(DEFAULTS)
    fresh.optimize(lambda t: _value(tsearch._suggest(t, SPACE)), n_trials=1)
    seen.clear()
    tsearch.run_trials(fresh, SPACE, DEFAULTS, 2, 1, ev)
    assert seen == [DEFAULTS]  # enqueued again: no finished trial is marked as the defaults
    marked = [t.user_attrs.get("defaults") for t in tsearch.complete_trials(fresh)]
    assert marked == [None, True]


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


def test_storage_write_defers_ctrl_c() -> None:
    before = signal.getsignal(signal.SIGINT)
    reached = []
    with pytest.raises(KeyboardInterrupt):
        with tsearch._storage_write():
            signal.raise_signal(signal.SIGINT)
            reached.append(True)  # still running: the interrupt waits
    assert reached == [True]
    assert signal.getsignal(signal.SIGINT) is before
    with tsearch._storage_write():
        pass  # no signal: no interrupt
    errors: list[BaseException] = []

    def in_thread() -> None:
        try:
            with tsearch._storage_write():
                reached.append(False)
        except BaseException as exc:  # noqa: BLE001 - reported below
            errors.append(exc)

    th = threading.Thread(target=in_thread)
    th.start()
    th.join()
    assert errors == [] and reached == [True, False]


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


def _doc(**over: Any) -> dict[str, Any]:
    doc: dict[str, Any] = {
        "controller": "se3", "campaign": "tiny", "sampler": "tpe", "seed": 3, "trials": 4,
        "objective": Objective(effort=0.5).to_doc(), "best_trial": 2,
        "best_toml": "# h\n[controller]\ntype = \"se3\"\nk_x = 2.0\n",
        "tuning": {"samples": 2, "seed": 3, "defaults": {"value": 0.25, "failed": 0},
                   "best": {"value": 0.125, "failed": 1}},
        "validation": {"samples": 5, "seed": 4, "defaults": {"value": None, "failed": 5},
                       "best": {"value": 1.23456789, "failed": 0}},
        "importance": {"k_x": 0.75, "k_v": 0.25},
    }  # fmt: skip
    doc.update(over)
    return doc


def test_render_markdown_states_the_results() -> None:
    text = treport.render_markdown(_doc())
    assert text.endswith("\n\n![convergence](convergence.png)\n")
    lines = text.splitlines()
    assert lines[0] == "# Tuning se3"
    blank = [i for i, line in enumerate(lines) if not line]
    assert blank == [1, 3, 8, 10, 17, 19, 24]
    assert lines[2] == (
        "4 trials (tpe, seed 3) on 2 samples of `tiny`; objective: mean of `position_rmse` "
        "(failed run scores 1.0; effort 0.5·torque_rms + 0.0·thrust_rms; saturation "
        "0.0·max(0, torque_rms − 1.0))."
    )
    assert lines[4] == (
        "| gains | tuning objective (2 samples, seed 3) | failed | validation objective "
        "(5 fresh samples, seed 4) | failed |"
    )
    assert lines[6:8] == ["| defaults | 0.25 | 0 | — | 5 |", "| best | 0.125 | 1 | 1.23457 | 0 |"]
    assert lines[9] == "Best trial: #2. Gains (`best.toml`):"
    i = lines.index("```toml")
    assert lines[i + 1 : i + 6] == ["# h", "[controller]", 'type = "se3"', "k_x = 2.0", "```"]
    j = lines.index("## Parameter importance (fANOVA)")
    assert lines[j + 2 : j + 6] == [
        "| parameter | importance |", "|---|---|", "| `k_x` | 0.750 |", "| `k_v` | 0.250 |",
    ]  # fmt: skip
    assert lines[-1] == "![convergence](convergence.png)"
    text = treport.render_markdown(_doc(importance="needs at least 2 finished trials"))
    assert "\nNot available: needs at least 2 finished trials.\n" in text
    assert treport._fmt(None) == "—" and treport._fmt(math.inf) == "—"
    assert treport._fmt(math.nan) == "—" and treport._fmt(1.0 / 3.0) == "0.333333"


def test_write_report_files(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import matplotlib.pyplot as plt

    figures: list[Any] = []
    close = plt.close

    def record(fig: Any) -> None:
        figures.append(fig)
        close(fig)

    monkeypatch.setattr(plt, "close", record)
    rows = [
        {"trial": 0, "value": repr(0.5), "failed": 0, "k_x": repr(10.0)},
        {"trial": 1, "value": repr(math.inf), "failed": 2, "k_x": repr(90.0)},
        {"trial": 2, "value": repr(0.25), "failed": 0, "k_x": repr(12.0)},
        {"trial": 3, "value": repr(0.375), "failed": 0, "k_x": repr(11.0)},
    ]
    out = treport.write_report(tmp_path, _doc(), rows)
    assert out == tmp_path / "report"
    names = {"best.toml", "convergence.png", "importance.csv", "report.md", "result.json",
             "trials.csv"}  # fmt: skip
    assert {p.name for p in out.iterdir()} >= names
    assert (out / "best.toml").read_text() == _doc()["best_toml"]
    assert json.loads((out / "result.json").read_text()) == _doc()
    assert (out / "report.md").read_text() == treport.render_markdown(_doc())
    assert (out / "importance.csv").read_text() == "parameter,importance\nk_x,0.75\nk_v,0.25\n"
    assert (out / "trials.csv").read_text() == (
        "trial,value,failed,k_x\n0,0.5,0,10.0\n1,inf,2,90.0\n2,0.25,0,12.0\n3,0.375,0,11.0\n"
    )
    with Image_open(out / "convergence.png") as im:
        assert im.size == (640, 360)
    (fig,) = figures
    (ax,) = fig.axes
    trial_line, best_line, default_line = ax.get_lines()
    np.testing.assert_array_equal(trial_line.get_xdata(), [0, 1, 2, 3])
    np.testing.assert_array_equal(trial_line.get_ydata(), [0.5, np.nan, 0.25, 0.375])
    np.testing.assert_array_equal(best_line.get_ydata(), [0.5, 0.5, 0.25, 0.25])
    assert best_line.get_drawstyle() == "steps-post"  # the best so far holds until beaten
    assert list(default_line.get_ydata()) == [0.25, 0.25]
    assert ax.get_xlabel() == "trial" and ax.get_ylabel() == "objective"
    assert ax.get_yscale() == "log"
    assert [t.get_text() for t in ax.get_legend().get_texts()] == [
        "trial", "best so far", "defaults (trial 0)",
    ]  # fmt: skip
    # a non-positive objective: linear axis; no defaults value: no line; no importance
    figures.clear()
    rows2 = [{"trial": 0, "value": repr(0.0), "failed": 0}]
    doc = _doc(importance="needs at least 2 finished trials")
    doc["tuning"]["defaults"]["value"] = None
    treport.write_report(tmp_path, doc, rows2)
    (fig,) = figures
    assert fig.axes[0].get_yscale() == "linear" and len(fig.axes[0].get_lines()) == 2
    assert (out / "importance.csv").read_text() == "parameter,importance\n"
    assert (out / "trials.csv").read_text() == "trial,value,failed\n0,0.0,0\n"
    figures.clear()
    treport.write_report(tmp_path, doc, [])
    assert (out / "trials.csv").read_text() == "trial\n"


def Image_open(path: Path) -> Any:  # noqa: N802 - PIL's name
    from PIL import Image

    return Image.open(path)


def test_importances() -> None:
    study = _study()
    assert treport.importances(study, 0) == "needs at least 2 finished trials"
    study.optimize(lambda t: t.suggest_float("a", 0.0, 1.0), n_trials=1)
    study.enqueue_trial({"a": 0.5})
    study.optimize(lambda t: math.inf if t.suggest_float("a", 0.0, 1.0) else 0.0, n_trials=1)
    assert treport.importances(study, 0) == "needs at least 2 finished trials"
    study = _study()
    study.optimize(
        lambda t: t.suggest_float("a", 0.0, 1.0) + 0.01 * t.suggest_float("b", 0.0, 1.0),
        n_trials=8,
    )
    imp = treport.importances(study, 0)
    assert isinstance(imp, dict) and set(imp) == {"a", "b"}
    assert sum(imp.values()) == pytest.approx(1.0) and imp["a"] > imp["b"]
    assert all(type(v) is float for v in imp.values())
    assert treport.importances(study, 0) == imp  # seeded
    # an objective of exactly 0 is a finished, finite trial (it was once taken for none)
    zero = _study()
    for a in (0.0, 1.0):
        zero.enqueue_trial({"a": a})
    zero.optimize(lambda t: t.suggest_float("a", 0.0, 1.0), n_trials=2)
    assert [t.value for t in zero.trials] == [0.0, 1.0]
    assert treport.importances(zero, 0) == {"a": 1.0}


def test_importances_failure_is_a_reason(monkeypatch: pytest.MonkeyPatch) -> None:
    import optuna.importance

    def boom(*args: Any, **kwargs: Any) -> Any:
        raise RuntimeError("no   forest\n here")

    monkeypatch.setattr(optuna.importance, "get_param_importances", boom)
    study = _study()
    study.optimize(lambda t: t.suggest_float("a", 0.0, 1.0), n_trials=2)
    assert treport.importances(study, 0) == "no forest here"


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
        ({"campaign": {**CAMPAIGN, "tune": 3}}, "invalid value for `tune`: 3 (expected a table)"),
        ({"campaign": {**CAMPAIGN, "tune": {"metric": "x"}}}, "invalid value for `tune.metric`: "
         "'x' (expected a metric: " + ", ".join(known_metrics()) + ")"),
        ({"campaign": None}, "give exactly one of a campaign and a scenario to tune on"),
    ],
)  # fmt: skip
def test_tune_argument_messages(tmp_path: Path, kwargs: dict[str, Any], message: str) -> None:
    args: dict[str, Any] = {"campaign": CAMPAIGN, "out": tmp_path / "o", "trials": 2}
    args.update(kwargs)
    with pytest.raises(tune.TuneError) as e:
        tune.tune("se3", **args)
    assert err(e) == message
    assert not (tmp_path / "o").exists()


def test_campaign_tune_table_and_strip(tmp_path: Path) -> None:
    path = tmp_path / "c.toml"
    path.write_text(
        'name = "file"\nscenario = "hover"\ncontrollers = ["se3"]\nsamples = 1\n'
        '[vary."payload.mass"]\ndistribution = "uniform"\nlow = 0.0\nhigh = 0.5\n'
        '[tune]\nstatistic = "max"\n',
        encoding="utf-8",
    )
    assert tune_module._campaign_tune_table(path) == {"statistic": "max"}
    assert tune_module._campaign_tune_table(str(path)) == {"statistic": "max"}
    assert tune_module._campaign_tune_table({**CAMPAIGN, "tune": {"effort": 1}}) == {"effort": 1}
    assert tune_module._campaign_tune_table(CAMPAIGN) is None
    assert tune_module._campaign_tune_table("paper-attitude") is None
    stripped = tune_module._strip_tune(path)
    assert stripped.name == "file" and stripped.vary[0].key == "payload.mass"
    assert tune_module._strip_tune({**CAMPAIGN, "tune": {}}) == CAMPAIGN
    assert tune_module._strip_tune(CAMPAIGN) is CAMPAIGN
    # a relative scenario path is the campaign file's neighbour, wherever the cwd is
    sub = tmp_path / "sub"
    sub.mkdir()
    (sub / "s.toml").write_text(uamkit.load_scenario("hover").to_toml(), encoding="utf-8")
    text = path.read_text(encoding="utf-8").replace('scenario = "hover"', 'scenario = "s.toml"')
    (sub / "c.toml").write_text(text, encoding="utf-8")
    assert tune_module._strip_tune(sub / "c.toml").scenario == str((sub / "s.toml").resolve())
    (tmp_path / "plain.toml").write_text('name = "p"\n', encoding="utf-8")
    assert tune_module._strip_tune(tmp_path / "plain.toml") == tmp_path / "plain.toml"
    obj = Objective(statistic="median")
    assert tune_module._objective_doc({"statistic": "max"}, obj) == obj
    assert tune_module._objective_doc({"statistic": "max"}, None) == Objective(statistic="max")


def test_default_gains() -> None:
    base = base_campaign({**CAMPAIGN, "set": {"duration": 0.2, "controller.k_x": 7.5}}, None)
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
        "se3", campaign=CAMPAIGN, out=out, trials=6, samples=3, validate=2, seed=2,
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
        sset = SampleSet(base_campaign(CAMPAIGN, None), k, seed, {})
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
        "se3", campaign=CAMPAIGN, out=out, trials=7, samples=3, validate=2, seed=2,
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
        "se3", campaign=CAMPAIGN, out=tmp_path / "f", trials=3, samples=2, gains=[],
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

    a = campaign_hash("a", CAMPAIGN)
    renamed = {**CAMPAIGN, "name": "other", "description": "d", "samples": 9,
               "controllers": ["pid"], "chunk_size": 3}  # fmt: skip
    assert campaign_hash("b", renamed) == a
    assert campaign_hash("c", {**CAMPAIGN, "set": {"duration": 0.3}}) != a
    doc = base_campaign(CAMPAIGN, None).to_doc()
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
    tune.tune("se3", campaign=CAMPAIGN, out=tmp_path / "d", trials=1, samples=1, gains=["k_x"],
              backend="dask", scheduler="tcp://h:1", workers=3)  # fmt: skip
    assert opened == [("tcp://h:1", None, 3), ("closed",)]
    assert [(c["client"], c["workers"]) for c in fake_evaluate.calls] == [("CLIENT", 1)] * 2
    fake_evaluate.calls.clear()
    tune.tune("se3", campaign=CAMPAIGN, out=tmp_path / "l", trials=1, samples=1, gains=["k_x"],
              backend="dask", client="MINE", workers=2)  # fmt: skip
    assert opened[2:] == [(None, "MINE", 2), ("closed",)]
    assert [(c["client"], c["workers"]) for c in fake_evaluate.calls] == [("CLIENT", 1)] * 2


def test_the_module_is_callable(tmp_path: Path, fake_evaluate: FakeEvaluate) -> None:
    r = tune_module("se3", campaign=CAMPAIGN, out=tmp_path / "m", trials=1, gains=["k_x"])
    assert isinstance(r, tune.TuneResult) and r.trials == 1
    assert isinstance(tune_module, type(sys))
    # a campaign's default: 16 samples, validated on as many
    assert [(c["seed"], c["samples"]) for c in fake_evaluate.calls] == [(0, 16), (1, 16)]
    assert r.best.samples == 16 and r.validation_best.samples == 16
