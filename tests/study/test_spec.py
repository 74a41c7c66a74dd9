"""Campaign parsing (python/uamkit/study/spec.py): a campaign's name and labels are one
line; two campaigns are compared by meaning and the first field that differs is named
(issue 28, findings 11 and 13); a campaign file may hold the `[tune]` table of
`uamkit tune` (docs/tuning.md), which `uamkit study run` ignores."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from uamkit.cli import main
from uamkit.study.spec import CampaignError, difference, load, parse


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
