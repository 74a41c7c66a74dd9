"""Campaign parsing (python/uamkit/study/spec.py): a campaign's name and labels are one
line; two campaigns are compared by meaning and the first field that differs is named
(issue 28, findings 11 and 13); a campaign file may hold the `[tune]` table of
`uamkit tune` (docs/tuning.md), which `uamkit study run` ignores.

Campaign specs, field by field: every validation message (field, value, accepted range,
at and one step beyond each limit), the defaults, every section's parsing, the manifest
form and the identity, loading by name and path (found by mutation testing).
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

import pytest

import uamkit
from uamkit.cli import main
from uamkit.runs.metrics import known_metrics
from uamkit.runs.sampling import Distribution
from uamkit.study import spec
from uamkit.study.spec import (
    Campaign,
    CampaignError,
    ControllerSpec,
    Criterion,
    builtin_campaigns,
    difference,
    load,
    parse,
)


def doc(**changes: Any) -> dict[str, Any]:
    d: dict[str, Any] = {
        "name": "c",
        "scenario": "hover",
        "controllers": ["proposed", {"type": "pid", "label": "p", "gains": {"k": 2}}],
        "samples": 4,
        "set": {"duration": 50},
        "vary": {"payload.mass": {"distribution": "uniform", "low": 0, "high": 1}},
    }
    d.update(changes)
    return d


@pytest.mark.parametrize("name", ["two\nlines", "tab\there", "nul\x00", "cr\r"])
def test_a_name_or_label_with_a_control_character_is_refused(name: str) -> None:
    with pytest.raises(CampaignError) as info:
        parse(doc(name=name))
    shown = '"' + name.encode("unicode_escape").decode().replace("\\x00", "\\u0000") + '"'
    assert str(info.value) == (
        f"invalid value for `name`: {shown} (expected one line of text without control characters)"
    )
    assert info.value.field == "name" and "\n" not in str(info.value)
    with pytest.raises(CampaignError) as info:
        parse(doc(controllers=[{"type": "pid", "label": name}]))
    assert info.value.field == "controllers[0].label"
    assert parse(doc(name="ünïcode — fine")).name == "ünïcode — fine"


def test_numbers_compare_by_value() -> None:
    a = parse(doc())
    assert difference(a, parse(doc(set={"duration": 50.0}))) is None
    assert a.identity() != parse(doc(set={"duration": 50.0})).identity()  # why it is needed
    assert difference(a, parse(doc(name="renamed", success=[]))) is None


@pytest.mark.parametrize(
    ("changes", "named"),
    [
        ({"set": {"duration": 60}}, "`set.duration` (stored 50, now 60)"),
        (
            {"set": {"duration": 50, "rates.log_dt": 0.1}},
            "`set.rates.log_dt` (stored none, now 0.1)",
        ),
        ({"samples": 5}, "`samples` (stored 4, now 5)"),
        ({"seed": 1}, "`seed` (stored 0, now 1)"),
        ({"method": "sobol"}, '`method` (stored "lhs", now "sobol")'),
        ({"chunk_size": 2}, "`chunk_size` (stored 25, now 2)"),
        ({"scenario": "paper-attitude-s1"}, '`scenario` (stored "hover", now "paper-attitude-s1")'),
        ({"controllers": ["proposed"]}, "`controllers` (stored"),
        (
            {"controllers": ["proposed", {"type": "pid", "label": "p", "gains": {"k": True}}]},
            "`controllers[1].gains.k` (stored 2, now true)",
        ),
        (
            {"vary": {"payload.mass": {"distribution": "uniform", "low": 0, "high": 2}}},
            "`vary.payload.mass.high` (stored 1.0, now 2.0)",
        ),
    ],
)
def test_the_first_field_that_differs_is_named(changes: dict[str, Any], named: str) -> None:
    found = difference(parse(doc()), parse(doc(**changes)))
    assert found is not None and found.startswith(named), found


TEXT = (
    'name = "c"\nscenario = "hover"\ncontrollers = ["se3"]\nsamples = 2\nchunk_size = 2\n'
    "[set]\nduration = 0.2\n"
    '[vary."payload.mass"]\ndistribution = "uniform"\nlow = 0.0\nhigh = 0.5\n'
)


def test_a_tune_table_is_accepted_and_changes_nothing(tmp_path: Path) -> None:
    plain, with_tune = tmp_path / "a.toml", tmp_path / "b.toml"
    plain.write_text(TEXT, encoding="utf-8")
    with_tune.write_text(TEXT + '[tune]\nstatistic = "p95"\neffort = 0.1\n', encoding="utf-8")
    a, b = load(plain), load(with_tune)
    assert a == b and a.identity() == b.identity()


def test_a_tune_value_that_is_not_a_table_is_refused() -> None:
    doc = {
        "name": "c",
        "scenario": "hover",
        "controllers": ["se3"],
        "samples": 2,
        "vary": {"payload.mass": {"distribution": "uniform", "low": 0.0, "high": 0.5}},
    }
    assert parse({**doc, "tune": {"statistic": "max"}}) == parse(doc)
    with pytest.raises(CampaignError) as e:
        parse({**doc, "tune": 3})
    assert str(e.value) == "invalid value for `tune`: 3 (expected a table)"


def test_study_run_accepts_the_file_tuning_md_describes(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "c.toml"
    path.write_text(TEXT + '[tune]\nmetric = "position_rmse"\n', encoding="utf-8")
    assert main(["study", "run", str(path), "--out", str(tmp_path / "o")]) == 0
    out, err = capsys.readouterr()
    assert err == ""
    assert "1 chunks run; 2 rows, 0 runs failed" in out


UNIFORM = {"distribution": "uniform", "low": 0.0, "high": 0.5}
METRICS = ", ".join(known_metrics())


def doc_study_spec(**changes: Any) -> dict[str, Any]:
    d: dict[str, Any] = {
        "name": "t",
        "scenario": "hover",
        "controllers": ["proposed"],
        "samples": 3,
        "vary": {"payload.mass": dict(UNIFORM)},
    }
    d.update(changes)
    return d


def vary(**fields: Any) -> dict[str, Any]:
    return doc_study_spec(vary={"payload.mass": fields})


def error(d: Any, **kw: Any) -> CampaignError:
    with pytest.raises(CampaignError) as e:
        parse(d, **kw)
    return e.value


def check(e: CampaignError, message: str, field: str | None, value: Any, expected: Any) -> None:
    assert (str(e), e.field, e.value, e.expected) == (message, field, value, expected)


def invalid(field: str, shown: str, expected: str) -> tuple[str, str, str, str]:
    return (f"invalid value for `{field}`: {shown} (expected {expected})", field, shown, expected)


# (changes to the document, (message, field, value, expected))
CASES: list[tuple[dict[str, Any], tuple[str, str | None, str | None, str | None]]] = [
    ({"samples": 0}, invalid("samples", "0", "an integer >= 1")),
    ({"samples": 2.0}, invalid("samples", "2.0", "an integer >= 1")),
    ({"samples": True}, invalid("samples", "true", "an integer >= 1")),
    ({"samples": False}, invalid("samples", "false", "an integer >= 1")),
    ({"samples": "3"}, invalid("samples", '"3"', "an integer >= 1")),
    ({"samples": {"a": 1}}, invalid("samples", "a table", "an integer >= 1")),
    ({"samples": [3]}, invalid("samples", "[3]", "an integer >= 1")),
    ({"seed": -1}, invalid("seed", "-1", "an integer >= 0")),
    ({"seed": 1.5}, invalid("seed", "1.5", "an integer >= 0")),
    ({"chunk_size": 0}, invalid("chunk_size", "0", "an integer >= 1")),
    ({"chunk_size": None}, invalid("chunk_size", "None", "an integer >= 1")),
    ({"method": "halton"}, invalid("method", '"halton"', "one of random, lhs, sobol")),
    ({"method": 1}, invalid("method", "1", "one of random, lhs, sobol")),
    ({"name": ""}, invalid("name", '""', "a non-empty string")),
    ({"name": 3}, invalid("name", "3", "a non-empty string")),
    ({"description": 1}, invalid("description", "1", "a string")),
    ({"scenario": ""}, invalid("scenario", '""', "a non-empty string")),
    ({"set": 1}, invalid("set", "1", "a table")),
    ({"set": [1]}, invalid("set", "[1]", "a table")),
    ({"controllers": []}, invalid("controllers", "[]", "a non-empty list of names or tables")),
    (
        {"controllers": "proposed"},
        invalid("controllers", '"proposed"', "a non-empty list of names or tables"),
    ),
    (
        {"controllers": ["lqr"]},
        invalid("controllers[0].type", '"lqr"', "one of proposed, baseline, se3, pid"),
    ),
    (
        {"controllers": [{"label": "x"}]},
        invalid("controllers[0].type", "None", "one of proposed, baseline, se3, pid"),
    ),
    ({"controllers": [3]}, invalid("controllers[0]", "3", "a table")),
    (
        {"controllers": ["se3", {"type": "pid", "label": ""}]},
        invalid("controllers[1].label", '""', "a non-empty string"),
    ),
    (
        {"controllers": [{"type": "pid", "label": 7}]},
        invalid("controllers[0].label", "7", "a non-empty string"),
    ),
    (
        {"controllers": [{"type": "pid", "gains": 1.0}]},
        invalid("controllers[0].gains", "1.0", "a table"),
    ),
    (
        {"controllers": [{"type": "pid", "gains": {"k_x": {"a": 1}}}]},
        invalid("controllers[0].gains.k_x", "a table", "a number, a boolean, a string or a list"),
    ),
    (
        {"controllers": [{"type": "pid", "gains": {"k_x": float("nan")}}]},
        invalid("controllers[0].gains.k_x", "nan", "a number, a boolean, a string or a list"),
    ),
    (
        {"controllers": ["se3", "pid", {"type": "se3", "label": "pid"}]},
        invalid("controllers[2].label", '"pid"', "a label no other controller has"),
    ),
    ({"vary": {}}, invalid("vary", "a table", "at least one varied field")),
    ({"vary": [1]}, invalid("vary", "[1]", "a table")),
    ({"vary": {"payload.mass": 1.0}}, invalid("vary.payload.mass", "1.0", "a table")),
    (
        vary(low=0.0, high=1.0),
        invalid(
            "vary.payload.mass.distribution", "None", "one of uniform, normal, log-uniform, choice"
        ),
    ),
    (
        vary(distribution="Uniform", low=0.0, high=1.0),
        invalid(
            "vary.payload.mass.distribution",
            '"Uniform"',
            "one of uniform, normal, log-uniform, choice",
        ),
    ),
    (
        vary(distribution="uniform", low=1.0, high=0.5),
        invalid("vary.payload.mass.low", "1.0", "<= high = 0.5"),
    ),
    (
        vary(distribution="uniform", low=2, high=1),
        invalid("vary.payload.mass.low", "2", "<= high = 1"),
    ),
    (
        vary(distribution="uniform", low=0.0, high=float("inf")),
        invalid("vary.payload.mass.high", "inf", "a finite number"),
    ),
    (
        vary(distribution="uniform", low=float("nan"), high=1.0),
        invalid("vary.payload.mass.low", "nan", "a finite number"),
    ),
    (
        vary(distribution="uniform", low=True, high=1.0),
        invalid("vary.payload.mass.low", "true", "a finite number"),
    ),
    (
        vary(distribution="log-uniform", low=0.0, high=1.0),
        invalid("vary.payload.mass.low", "0.0", "> 0 for a log-uniform distribution"),
    ),
    (
        vary(distribution="log-uniform", low=-1.0, high=1.0),
        invalid("vary.payload.mass.low", "-1.0", "> 0 for a log-uniform distribution"),
    ),
    (
        vary(distribution="log-uniform", low=2.0, high=1.0),
        invalid("vary.payload.mass.low", "2.0", "<= high = 1.0"),
    ),
    (
        vary(distribution="normal", mean=0.0, std=-1e-9),
        invalid("vary.payload.mass.std", "-1e-09", "a standard deviation >= 0"),
    ),
    (
        vary(distribution="normal", mean="a", std=1.0),
        invalid("vary.payload.mass.mean", '"a"', "a finite number"),
    ),
    (
        vary(distribution="normal", mean=0.0, std=float("inf")),
        invalid("vary.payload.mass.std", "inf", "a finite number"),
    ),
    (
        vary(distribution="choice", values=[]),
        invalid("vary.payload.mass.values", "[]", "a non-empty list"),
    ),
    (
        vary(distribution="choice", values="ab"),
        invalid("vary.payload.mass.values", '"ab"', "a non-empty list"),
    ),
    (
        vary(distribution="choice", values=[1, True]),
        invalid(
            "vary.payload.mass.values", "[1, True]", "numbers, booleans or strings, all of one kind"
        ),
    ),
    (
        vary(distribution="choice", values=[[1]]),
        invalid(
            "vary.payload.mass.values", "[[1]]", "numbers, booleans or strings, all of one kind"
        ),
    ),
    (
        vary(distribution="choice", values=[1.0, float("inf")]),
        invalid(
            "vary.payload.mass.values",
            "[1.0, inf]",
            "numbers, booleans or strings, all of one kind",
        ),
    ),
    ({"success": {}}, invalid("success", "a table", "a list of {metric, max} tables")),
    ({"success": [1]}, invalid("success[0]", "1", "a table")),
    (
        {"success": [{"metric": "position_max", "max": 1.0}, {"metric": "speed", "max": 1.0}]},
        invalid("success[1].metric", '"speed"', f"one of {METRICS}"),
    ),
    (
        {"success": [{"max": 1.0}]},
        invalid("success[0].metric", "None", f"one of {METRICS}"),
    ),
    (
        {"success": [{"metric": "thrust_rms", "max": float("nan")}]},
        invalid("success[0].max", "nan", "a finite number"),
    ),
    ({"report": []}, invalid("report", "[]", "a table")),
    (
        {"report": {"metrics": []}},
        invalid("report.metrics", "[]", "a non-empty list of metric names"),
    ),
    (
        {"report": {"metrics": "thrust_rms"}},
        invalid("report.metrics", '"thrust_rms"', "a non-empty list of metric names"),
    ),
    (
        {"report": {"metrics": ["thrust_rms", "speed"]}},
        invalid("report.metrics[1]", '"speed"', f"one of {METRICS}"),
    ),
    (
        {"controllers": ["se3", "pid"], "report": {"reference": "proposed"}},
        invalid("report.reference", '"proposed"', "one of se3, pid"),
    ),
    ({"report": {"bootstrap": 99}}, invalid("report.bootstrap", "99", "an integer >= 100")),
    ({"report": {"worst": -1}}, invalid("report.worst", "-1", "an integer >= 0")),
]


@pytest.mark.parametrize("changes, expected", CASES)
def test_every_invalid_value_names_field_value_and_range(
    changes: dict[str, Any], expected: tuple[str, str | None, str | None, str | None]
) -> None:
    check(error(doc_study_spec(**changes)), *expected)


def test_a_campaign_that_is_not_a_table() -> None:
    check(error([1]), *invalid("campaign", "[1]", "a table"))  # type: ignore[arg-type]


@pytest.mark.parametrize("missing", ["name", "scenario", "controllers", "samples", "vary"])
def test_each_missing_required_field_is_named(missing: str) -> None:
    d = doc_study_spec()
    del d[missing]
    check(error(d), f"missing field `{missing}`", missing, None, None)


def test_the_first_missing_field_is_named_first() -> None:
    check(error({}), "missing field `name`", "name", None, None)
    check(error({"name": "x", "samples": 2}), "missing field `scenario`", "scenario", None, None)


TOP = (
    "name, description, scenario, set, controllers, samples, seed, method, chunk_size, vary, "
    "success, report, tune, ablation"
)


@pytest.mark.parametrize(
    "where, d, message, field, value, known",
    [
        (
            "top",
            doc_study_spec(nme=1),
            "unknown field `nme` (known: " + TOP + ")",
            "nme",
            "nme",
            TOP,
        ),
        (
            "uniform",
            vary(distribution="uniform", low=0.0, high=1.0, mean=0.0),
            "unknown field `vary.payload.mass.mean` (known: distribution, low, high)",
            "vary.payload.mass.mean",
            "mean",
            "distribution, low, high",
        ),
        (
            "normal",
            vary(distribution="normal", mean=0.0, std=1.0, low=0.0),
            "unknown field `vary.payload.mass.low` (known: distribution, mean, std)",
            "vary.payload.mass.low",
            "low",
            "distribution, mean, std",
        ),
        (
            "log-uniform",
            vary(distribution="log-uniform", low=1.0, high=2.0, values=[]),
            "unknown field `vary.payload.mass.values` (known: distribution, low, high)",
            "vary.payload.mass.values",
            "values",
            "distribution, low, high",
        ),
        (
            "choice",
            vary(distribution="choice", values=[1], low=0.0),
            "unknown field `vary.payload.mass.low` (known: distribution, values)",
            "vary.payload.mass.low",
            "low",
            "distribution, values",
        ),
        (
            "controller",
            doc_study_spec(controllers=["pid", {"type": "se3", "gain": {}}]),
            "unknown field `controllers[1].gain` (known: type, label, gains)",
            "controllers[1].gain",
            "gain",
            "type, label, gains",
        ),
        (
            "criterion",
            doc_study_spec(success=[{"metric": "thrust_rms", "max": 1.0, "min": 0.0}]),
            "unknown field `success[0].min` (known: metric, max)",
            "success[0].min",
            "min",
            "metric, max",
        ),
        (
            "report",
            doc_study_spec(report={"metric": ["thrust_rms"]}),
            "unknown field `report.metric` (known: metrics, primary, reference, bootstrap, worst)",
            "report.metric",
            "metric",
            "metrics, primary, reference, bootstrap, worst",
        ),
    ],
)
def test_unknown_fields_list_the_known_ones(
    where: str, d: dict[str, Any], message: str, field: str, value: str, known: str
) -> None:
    check(error(d), message, field, value, known)


def test_the_first_unknown_field_is_named() -> None:
    e = error(doc_study_spec(zeta=1, alpha=2))
    assert e.field == "zeta"


@pytest.mark.parametrize(
    "fields, missing, needs",
    [
        ({"distribution": "uniform", "high": 1.0}, "low", "low, high"),
        ({"distribution": "uniform", "low": 0.0}, "high", "low, high"),
        ({"distribution": "log-uniform", "low": 1.0}, "high", "low, high"),
        ({"distribution": "normal", "std": 1.0}, "mean", "mean, std"),
        ({"distribution": "normal", "mean": 1.0}, "std", "mean, std"),
        ({"distribution": "choice"}, "values", "values"),
    ],
)
def test_missing_distribution_fields_say_what_the_kind_needs(
    fields: dict[str, Any], missing: str, needs: str
) -> None:
    kind = fields["distribution"]
    check(
        error(vary(**fields)),
        f"missing field `vary.payload.mass.{missing}` (a {kind} distribution needs {needs})",
        f"vary.payload.mass.{missing}",
        None,
        needs,
    )


def test_a_criterion_without_max() -> None:
    d = doc_study_spec(success=[{"metric": "thrust_rms", "max": 1.0}, {"metric": "thrust_rms"}])
    check(error(d), "missing field `success[1].max`", "success[1].max", None, None)


def test_a_field_both_varied_and_fixed() -> None:
    d = doc_study_spec(
        set={"duration": 1.0, "payload": {"mass": 1.0}},
        vary={"payload.t_grasp": dict(UNIFORM), "payload.mass": dict(UNIFORM)},
    )
    check(
        error(d),
        "field `payload.mass` is both in `vary` and in `set`; a field is varied or fixed",
        "vary.payload.mass",
        None,
        "a field not also fixed in `set`",
    )


def test_an_unknown_scenario_lists_the_shipped_ones(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    known = ", ".join(uamkit.scenarios())
    expected = f"a shipped scenario ({known}) or a .toml file"
    check(error(doc_study_spec(scenario="nowhere")), *invalid("scenario", '"nowhere"', expected))
    # a relative path is resolved against base (the campaign file's folder), not the cwd
    (tmp_path / "s.toml").write_text(uamkit.load_scenario("hover").to_toml())
    check(
        error(doc_study_spec(scenario="s.toml")), *invalid("scenario", '"s.toml"', expected)
    )  # no base: the cwd
    c = parse(doc_study_spec(scenario="s.toml"), base=tmp_path)
    assert c.scenario == str((tmp_path / "s.toml").resolve())
    c = parse(doc_study_spec(scenario=str(tmp_path / "s.toml")), base="/nonexistent")
    assert c.scenario == str((tmp_path / "s.toml").resolve())
    # a relative path found from the cwd is recorded absolute
    monkeypatch.chdir(tmp_path)
    assert parse(doc_study_spec(scenario="s.toml")).scenario == str((tmp_path / "s.toml").resolve())
    # a folder is not a scenario file
    check(
        error(doc_study_spec(scenario=str(tmp_path))),
        *invalid("scenario", json.dumps(str(tmp_path)), expected),
    )


# --- limits: at each limit accepted, one step beyond refused (above) ----------------------


def test_limits_are_inclusive() -> None:
    c = parse(
        doc_study_spec(samples=1, seed=0, chunk_size=1, report={"bootstrap": 100, "worst": 0})
    )
    assert (c.samples, c.seed, c.chunk_size, c.bootstrap, c.worst) == (1, 0, 1, 100, 0)
    for f in (c.samples, c.seed, c.chunk_size, c.bootstrap, c.worst):
        assert type(f) is int
    u = parse(vary(distribution="uniform", low=0.5, high=0.5)).vary[0]
    assert (u.low, u.high) == (0.5, 0.5)
    lu = parse(vary(distribution="log-uniform", low=1e-300, high=1e-300)).vary[0]
    assert (lu.kind, lu.low, lu.high) == ("log-uniform", 1e-300, 1e-300)
    n = parse(vary(distribution="normal", mean=-2, std=0)).vary[0]
    assert (n.kind, n.mean, n.std) == ("normal", -2.0, 0.0)
    assert type(n.mean) is float and type(n.std) is float
    u = parse(vary(distribution="uniform", low=-1, high=3)).vary[0]
    assert (u.low, u.high) == (-1.0, 3.0) and type(u.low) is float and type(u.high) is float


def test_choice_values_of_every_kind() -> None:
    for values in ([1, 2.5], [True, False], ["a", "b"], [3]):
        d = parse(vary(distribution="choice", values=values)).vary[0]
        assert d == Distribution("payload.mass", "choice", values=tuple(values))


def test_the_defaults() -> None:
    c = parse(doc_study_spec(controllers=["se3", "pid"]))
    assert c == Campaign(
        name="t",
        scenario="hover",
        controllers=(ControllerSpec("se3", "se3"), ControllerSpec("pid", "pid")),
        vary=(Distribution("payload.mass", "uniform", low=0.0, high=0.5),),
        samples=3,
        metrics=("position_max",),
        primary="position_max",
        reference="se3",
    )
    assert (c.description, c.settings, c.seed, c.method, c.chunk_size) == ("", (), 0, "lhs", 25)
    assert (c.success, c.metrics, c.reference, c.bootstrap, c.worst) == (
        (),
        ("position_max",),
        "se3",
        2000,
        5,
    )
    # the report metrics default to the success criteria's, in order
    c = parse(
        doc_study_spec(
            success=[
                {"metric": "thrust_rms", "max": 2},
                {"metric": "attitude_max_phi", "max": 0.1},
            ]
        )
    )
    assert c.metrics == ("thrust_rms", "attitude_max_phi")
    assert c.success == (Criterion("thrust_rms", 2.0), Criterion("attitude_max_phi", 0.1))
    assert type(c.success[0].max) is float


def test_every_section_is_parsed() -> None:
    c = parse(
        doc_study_spec(
            description="what it is",
            set={"duration": 1.5, "plant": {"body_mass": 2}, "payload.t_grasp": 0.25},
            controllers=[
                "proposed",
                {"type": "se3", "label": "soft", "gains": {"k_x": 4, "k_v": [1.0, 2.0]}},
                {"type": "pid"},
            ],
            samples=7,
            seed=9,
            method="sobol",
            chunk_size=3,
            vary={
                "payload.mass": {"distribution": "log-uniform", "low": 0.1, "high": 1.0},
                "plant.thrust_line": {"distribution": "choice", "values": ["a", "b"]},
            },
            success=[{"metric": "position_max", "max": 0.5}],
            report={
                "metrics": ["thrust_rms", "position_max_z"],
                "reference": "soft",
                "bootstrap": 150,
                "worst": 2,
            },
        )
    )
    assert c.description == "what it is"
    assert c.settings == (
        ("duration", "1.5"),
        ("plant.body_mass", "2"),
        ("payload.t_grasp", "0.25"),
    )
    assert c.controllers == (
        ControllerSpec("proposed", "proposed"),
        ControllerSpec("soft", "se3", (("k_x", 4), ("k_v", [1.0, 2.0]))),
        ControllerSpec("pid", "pid"),
    )
    assert c.labels == ["proposed", "soft", "pid"]
    assert c.keys == ["payload.mass", "plant.thrust_line"]
    assert (c.samples, c.seed, c.method, c.chunk_size) == (7, 9, "sobol", 3)
    assert c.vary[0] == Distribution("payload.mass", "log-uniform", low=0.1, high=1.0)
    assert c.vary[1] == Distribution("plant.thrust_line", "choice", values=("a", "b"))
    assert c.success == (Criterion("position_max", 0.5),)
    assert c.metrics == ("thrust_rms", "position_max_z")
    assert (c.reference, c.bootstrap, c.worst) == ("soft", 150, 2)
    assert c.primary == "position_max"  # the criterion's metric
    # the manifest form, every key
    assert c.to_doc() == {
        "name": "t",
        "description": "what it is",
        "scenario": "hover",
        "set": {"duration": 1.5, "plant.body_mass": 2, "payload.t_grasp": 0.25},
        "controllers": [
            {"label": "proposed", "type": "proposed", "gains": {}},
            {"label": "soft", "type": "se3", "gains": {"k_x": 4, "k_v": [1.0, 2.0]}},
            {"label": "pid", "type": "pid", "gains": {}},
        ],
        "samples": 7,
        "seed": 9,
        "method": "sobol",
        "chunk_size": 3,
        "vary": {
            "payload.mass": {"distribution": "log-uniform", "low": 0.1, "high": 1.0},
            "plant.thrust_line": {"distribution": "choice", "values": ["a", "b"]},
        },
        "success": [{"metric": "position_max", "max": 0.5}],
        "report": {
            "metrics": ["thrust_rms", "position_max_z"],
            "primary": "position_max",
            "reference": "soft",
            "bootstrap": 150,
            "worst": 2,
        },
    }
    assert parse(c.to_doc()) == c


def test_distribution_forms() -> None:
    assert Distribution("k", "uniform", low=1.0, high=2.0).to_doc() == {
        "distribution": "uniform",
        "low": 1.0,
        "high": 2.0,
    }
    assert Distribution("k", "log-uniform", low=1.0, high=2.0).to_doc() == {
        "distribution": "log-uniform",
        "low": 1.0,
        "high": 2.0,
    }
    assert Distribution("k", "normal", mean=1.0, std=2.0).to_doc() == {
        "distribution": "normal",
        "mean": 1.0,
        "std": 2.0,
    }
    assert Distribution("k", "choice", values=(1, 2)).to_doc() == {
        "distribution": "choice",
        "values": [1, 2],
    }
    d = Distribution("k", "uniform")
    assert (d.low, d.high, d.mean, d.std, d.values) == (0.0, 0.0, 0.0, 0.0, ())


def _identity(d: dict[str, Any]) -> str:
    d = {k: v for k, v in d.items() if k not in ("name", "description", "success", "report")}
    return hashlib.sha256(
        json.dumps(d, sort_keys=True, separators=(",", ":")).encode("utf-8")
    ).hexdigest()


def test_identity_covers_the_rows_only(tmp_path: Path) -> None:
    c = parse(doc_study_spec(controllers=["se3", "pid"]))
    assert c.identity() == _identity(c.to_doc())
    same = parse(
        doc_study_spec(
            controllers=["se3", "pid"],
            name="other",
            description="d",
            success=[{"metric": "thrust_rms", "max": 1.0}],
            report={"worst": 1, "bootstrap": 200, "reference": "pid"},
        )
    )
    assert same.identity() == c.identity()
    for changes in (
        {"samples": 4},
        {"seed": 1},
        {"method": "random"},
        {"chunk_size": 2},
        {"set": {"duration": 1.0}},
        {"controllers": ["se3"]},
        {"vary": {"payload.mass": {"distribution": "uniform", "low": 0.0, "high": 0.6}}},
        {"scenario": "paper-attitude-s1"},
    ):
        assert (
            parse(doc_study_spec(**{"controllers": ["se3", "pid"], **changes})).identity()
            != c.identity()
        )
    # a scenario file is identified by its text, not by its path
    text = uamkit.load_scenario("hover").to_toml()
    (tmp_path / "a.toml").write_text(text)
    (tmp_path / "b.toml").write_text(text)
    a = parse(doc_study_spec(scenario=str(tmp_path / "a.toml")))
    b = parse(doc_study_spec(scenario=str(tmp_path / "b.toml")))
    assert a.scenario != b.scenario and a.identity() == b.identity()
    assert a.identity() == _identity({**a.to_doc(), "scenario": text})
    assert a.scenario_source() == ("toml", text)
    assert c.scenario_source() == ("builtin", "hover")
    (tmp_path / "b.toml").write_text(text + "\n# edited\n")
    assert b.identity() != a.identity()


def test_builtin_campaigns_and_load(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    assert builtin_campaigns() == [
        "gusty-wind", "paper-s1-payload", "sensed-fair", "sensed-fair-s2", "sensor-ablation",
        "servo-sizing",
    ]  # fmt: skip
    c = parse(doc_study_spec())
    assert load(c) is c
    assert load(doc_study_spec()) == c
    shipped = load("gusty-wind")
    assert shipped.name == "gusty-wind"
    assert load(spec._CAMPAIGNS / "gusty-wind.toml") == shipped
    # a file of the shipped name in the cwd wins over the shipped campaign
    monkeypatch.chdir(tmp_path)
    (tmp_path / "gusty-wind").write_text(
        'name = "mine"\nscenario = "s.toml"\ncontrollers = ["pid"]\nsamples = 2\n'
        '[vary."payload.mass"]\ndistribution = "uniform"\nlow = 0.0\nhigh = 1.0\n'
    )
    sub = tmp_path / "sub"
    sub.mkdir()
    (sub / "s.toml").write_text(uamkit.load_scenario("hover").to_toml())
    (sub / "c.toml").write_text((tmp_path / "gusty-wind").read_text())
    with pytest.raises(CampaignError, match="invalid value for `scenario`"):
        load("gusty-wind")  # s.toml is not next to it
    # a relative scenario is found next to the campaign file
    assert load(sub / "c.toml").scenario == str((sub / "s.toml").resolve())
    assert load(str(sub / "c.toml")).name == "mine"


def test_load_errors(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    known = (
        "gusty-wind, paper-s1-payload, sensed-fair, sensed-fair-s2, sensor-ablation, servo-sizing"
    )
    with pytest.raises(CampaignError) as e:
        load("nope")
    check(
        e.value,
        f"unknown campaign 'nope' (shipped: {known}; or a .toml path)",
        "campaign",
        "nope",
        known,
    )
    bad = tmp_path / "bad.toml"
    bad.write_text("name = \n")
    with pytest.raises(CampaignError) as e:
        load(bad)
    assert str(e.value).startswith(f"campaign file '{bad}': Invalid value (at line 1")
    assert (e.value.field, e.value.value, e.value.expected) == (None, str(bad), None)
    assert isinstance(e.value.__cause__, spec.tomllib.TOMLDecodeError)
    binary = tmp_path / "bin.toml"
    binary.write_bytes(b"\xff\xfe")
    with pytest.raises(CampaignError) as e:
        load(binary)
    # not UTF-8: one CampaignError (the CLI's exit 2), not a UnicodeDecodeError traceback
    assert str(e.value).startswith(f"cannot read campaign file '{binary}': 'utf-8' codec can't")
    assert (e.value.field, e.value.value, e.value.expected) == (None, str(binary), None)
    assert isinstance(e.value.__cause__, UnicodeDecodeError)

    def refuse(self: Path, encoding: str | None = None) -> str:
        raise PermissionError(13, "Permission denied", str(self))

    monkeypatch.setattr(Path, "read_text", refuse)
    with pytest.raises(CampaignError) as e:
        load(bad)
    assert (
        str(e.value) == f"cannot read campaign file '{bad}': [Errno 13] Permission denied: '{bad}'"
    )
    assert (e.value.field, e.value.value, e.value.expected) == (None, str(bad), None)


def test_the_servo_sizing_campaign_varies_the_actuated_arm() -> None:
    c = load("servo-sizing")
    assert uamkit.load_scenario(c.scenario).to_dict()["arm"]["actuation"] == "torque"
    assert c.keys == ["arm.drive.torque_max", "payload.mass"]
    assert [cr.metric for cr in c.success] == ["joint_rmse", "joint_saturation_fraction"]
    assert c.metrics[:3] == ("joint_rmse", "joint_saturation_fraction", "joint_torque_peak")
