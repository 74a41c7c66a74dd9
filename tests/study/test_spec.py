"""A campaign file may hold the `[tune]` table of `uamkit tune` (docs/tuning.md): the
campaign parser accepts it (a table) and `uamkit study run` ignores it."""

from __future__ import annotations

from pathlib import Path

import pytest

from uamkit.cli import main
from uamkit.study.spec import CampaignError, load, parse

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
