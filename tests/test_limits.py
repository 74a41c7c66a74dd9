"""The bounds of every count a user gives (uamkit.limits), checked by every front end
before anything is allocated or created: the CLI, campaign files, the Python API."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

import uamkit
from tests.helpers import run_cli
from uamkit import claims, limits, study
from uamkit.study.spec import CampaignError, parse
from uamkit.sweep import sweep

CAMPAIGN: dict[str, Any] = {
    "name": "c",
    "scenario": "hover",
    "controllers": ["se3"],
    "samples": 2,
    "set": {"duration": 0.2},
    "vary": {"payload.mass": {"distribution": "uniform", "low": 0.0, "high": 0.5}},
}
WORKERS_HI = "an integer <= 1024, the most threads uamkit starts"
SAMPLES_HI = "an integer <= 10000000, the most samples of one run"


# --- the check itself -----------------------------------------------------------------
@pytest.mark.parametrize(
    ("value", "shown", "expected"),
    [
        (0, "0", "an integer >= 1"),
        (-3, "-3", "an integer >= 1"),
        (1025, "1025", WORKERS_HI),
        (2**62, str(2**62), WORKERS_HI),
        (True, "true", "an integer >= 1"),
        (2.0, "2.0", "an integer >= 1"),
        ("8", "'8'", "an integer >= 1"),
        (None, "None", "an integer >= 1"),
    ],
)
def test_check_names_the_field_the_value_and_the_range(
    value: Any, shown: str, expected: str
) -> None:
    with pytest.raises(limits.LimitError) as e:
        limits.check("workers", value, limits.WORKERS)
    assert str(e.value) == f"invalid value for `workers`: {shown} (expected {expected})"
    assert (e.value.field, e.value.value, e.value.expected) == ("workers", shown, expected)
    assert isinstance(e.value, uamkit.ScenarioError)  # bad input: the CLI exits 2


@pytest.mark.parametrize(
    ("bound", "lo", "hi"),
    [
        (limits.WORKERS, 1, 1024),
        (limits.THREADS, 1, 1024),
        (limits.SAMPLES, 1, 10_000_000),
        (limits.CHUNK_SIZE, 1, 10_000_000),
        (limits.TRIALS, 1, 100_000),
        (limits.PARALLEL, 1, 1024),
        (limits.FRAMES, 1, 100_000),
        (limits.BOOTSTRAP, 100, 1_000_000),
        (limits.WORST, 0, 1000),
    ],
)
def test_bounds_accept_their_ends_and_refuse_beyond(bound: limits.Bound, lo: int, hi: int) -> None:
    assert limits.check("n", lo, bound) == lo
    assert limits.check("n", hi, bound) == hi
    assert bound.expected(lo) is None and bound.expected(hi) is None
    assert bound.expected(lo - 1) == f"an integer >= {lo}"
    assert bound.expected(hi + 1) == f"an integer <= {hi}, {bound.meaning}"


# --- the Python API -------------------------------------------------------------------


def test_sweep_bounds_samples_and_workers() -> None:
    with pytest.raises(limits.LimitError) as e:
        sweep("hover", {"payload.mass": (0.0, 1.0)}, samples=10**9)
    assert str(e.value) == f"invalid value for `samples`: 1000000000 (expected {SAMPLES_HI})"
    with pytest.raises(limits.LimitError) as e:
        sweep("hover", {"payload.mass": (0.0, 1.0)}, samples=2, workers=20000)
    assert str(e.value) == f"invalid value for `workers`: 20000 (expected {WORKERS_HI})"


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"workers": 20000}, f"invalid value for `workers`: 20000 (expected {WORKERS_HI})"),
        ({"threads": 2**40}, f"invalid value for `threads`: {2**40} (expected {WORKERS_HI})"),
        ({"samples": 10**9}, f"invalid value for `samples`: 1000000000 (expected {SAMPLES_HI})"),
        (
            {"chunk_size": 10**8},
            f"invalid value for `chunk_size`: 100000000 (expected {SAMPLES_HI})",
        ),
    ],
)
def test_study_run_bounds_its_counts(tmp_path: Path, kwargs: dict[str, Any], message: str) -> None:
    with pytest.raises(CampaignError) as e:
        study.run(CAMPAIGN, tmp_path / "o", **kwargs)
    assert str(e.value) == message
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("samples", [10**9, 2**62])
def test_a_campaign_bounds_samples_and_chunk_size(samples: int) -> None:
    with pytest.raises(CampaignError) as e:
        parse({**CAMPAIGN, "samples": samples})
    assert str(e.value) == f"invalid value for `samples`: {samples} (expected {SAMPLES_HI})"
    assert (e.value.field, e.value.value) == ("samples", str(samples))
    with pytest.raises(CampaignError) as e:
        parse({**CAMPAIGN, "chunk_size": samples})
    assert str(e.value) == f"invalid value for `chunk_size`: {samples} (expected {SAMPLES_HI})"
    assert parse({**CAMPAIGN, "samples": 10_000_000}).samples == 10_000_000


@pytest.mark.parametrize(
    ("field", "value", "expected"),
    [
        ("bootstrap", 10**9, "an integer <= 1000000, the most resamples of one report"),
        ("bootstrap", 99, "an integer >= 100"),
        ("worst", 10**6, "an integer <= 1000, the most samples one report lists"),
        ("worst", -1, "an integer >= 0"),
    ],
)
def test_a_campaign_bounds_its_report_counts(field: str, value: int, expected: str) -> None:
    with pytest.raises(CampaignError) as e:
        parse({**CAMPAIGN, "report": {field: value}})
    assert str(e.value) == f"invalid value for `report.{field}`: {value} (expected {expected})"
    assert e.value.field == f"report.{field}"
    ok = 1_000_000 if field == "bootstrap" else 1000
    assert getattr(parse({**CAMPAIGN, "report": {field: ok}}), field) == ok


def test_claims_bound_workers() -> None:
    with pytest.raises(limits.LimitError) as e:
        claims.run_variants([("hover", "position")], ["proposed"], workers=2**40)
    assert str(e.value) == f"invalid value for `workers`: {2**40} (expected {WORKERS_HI})"


def test_tune_bounds_its_counts_before_the_folder(tmp_path: Path) -> None:
    from uamkit import tune

    cases = [
        ({"samples": 10**9}, f"invalid value for `samples`: 1000000000 (expected {SAMPLES_HI})"),
        ({"validate": 10**9}, f"invalid value for `validate`: 1000000000 (expected {SAMPLES_HI})"),
        ({"workers": 0}, "invalid value for `workers`: 0 (expected an integer >= 1)"),
        ({"workers": 20000}, f"invalid value for `workers`: 20000 (expected {WORKERS_HI})"),
        (
            {"trials": 10**6},
            "invalid value for `trials`: 1000000 (expected an integer <= 100000, the most "
            "trials of one study)",
        ),
        (
            {"parallel": 5000},
            "invalid value for `parallel`: 5000 (expected an integer <= 1024, the most trials "
            "of one batch)",
        ),
    ]
    for kwargs, message in cases:
        args: dict[str, Any] = {"campaign": CAMPAIGN, "out": tmp_path / "o", "trials": 2}
        with pytest.raises(tune.TuneError) as e:
            tune.tune("se3", **{**args, **kwargs})
        assert str(e.value) == message
        assert not (tmp_path / "o").exists()


# --- the command line -----------------------------------------------------------------


def test_cli_sweep_workers_and_samples(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run_cli(capsys, "sweep", "hover", "--vary", "payload.mass=0:1",
                             "--workers", "20000")  # fmt: skip
    assert (code, out) == (2, "")
    assert err == (
        f"uamkit: error: argument --workers: expected {WORKERS_HI}, got 20000 "
        "(see 'uamkit sweep --help')\n"
    )
    code, _, err = run_cli(capsys, "sweep", "hover", "--vary", "payload.mass=0:1",
                           "--samples", "1000000000")  # fmt: skip
    assert code == 2
    assert err == (
        f"uamkit: error: argument --samples: expected {SAMPLES_HI}, got 1000000000 "
        "(see 'uamkit sweep --help')\n"
    )


@pytest.mark.parametrize(
    ("flag", "value", "expected"),
    [
        ("--workers", "20000", WORKERS_HI),
        ("--threads", "5000", WORKERS_HI),
        ("--samples", "1000000000", SAMPLES_HI),
        ("--chunk-size", "100000000", SAMPLES_HI),
    ],
)
def test_cli_study_run_counts(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], flag: str, value: str, expected: str
) -> None:
    code, out, err = run_cli(capsys, "study", "run", "paper-s1-payload", "--out",
                             str(tmp_path / "o"), flag, value)  # fmt: skip
    assert (code, out) == (2, "")
    assert err == f"uamkit: error: {flag} must be {expected}, got {value}\n"
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("samples", ["1000000000", str(2**62)])
def test_cli_study_run_refuses_a_campaign_with_too_many_samples(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], samples: str
) -> None:
    path = tmp_path / "c.toml"
    path.write_text(
        f'name = "c"\nscenario = "hover"\ncontrollers = ["se3"]\nsamples = {samples}\n'
        '[vary."payload.mass"]\ndistribution = "uniform"\nlow = 0.0\nhigh = 0.5\n',
        encoding="utf-8",
    )
    code, _, err = run_cli(capsys, "study", "run", str(path), "--out", str(tmp_path / "o"))
    assert code == 2
    assert err == f"uamkit: error: invalid value for `samples`: {samples} (expected {SAMPLES_HI})\n"
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    ("flag", "value", "expected"),
    [
        ("--workers", "0", "an integer >= 1"),
        ("--workers", "20000", WORKERS_HI),
        ("--samples", "1000000000", SAMPLES_HI),
        ("--validate", "1000000000", SAMPLES_HI),
        ("--trials", "0", "an integer >= 1"),
        ("--parallel", "0", "an integer >= 1"),
    ],
)
def test_cli_tune_counts_before_any_folder(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], flag: str, value: str, expected: str
) -> None:
    argv = ["tune", "se3", "--scenario", "hover", "--trials", "2", "--out", str(tmp_path / "t")]
    code, out, err = run_cli(capsys, *argv, flag, value)
    assert (code, out) == (2, "")
    assert err == f"uamkit: error: {flag} must be {expected}, got {value}\n"
    assert not (tmp_path / "t").exists()  # nothing left that would refuse a re-run


def test_cli_reproduce_workers(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    code, _, err = run_cli(capsys, "reproduce", "--out", str(tmp_path / "r"), "--workers", "2000")
    assert code == 2
    assert err == (
        f"uamkit: error: argument --workers: expected {WORKERS_HI}, got 2000 "
        "(see 'uamkit reproduce --help')\n"
    )
    code, _, err = run_cli(capsys, "reproduce", "--out", str(tmp_path / "r"), "--tuned",
                           "--tuned-samples", "1000000000")  # fmt: skip
    assert code == 2
    assert err == f"uamkit: error: --tuned-samples must be {SAMPLES_HI}, got 1000000000\n"
    assert not (tmp_path / "r").exists()


def test_docstring_examples() -> None:
    import doctest

    result = doctest.testmod(limits, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.attempted >= 2 and result.failed == 0


def test_outside_names_the_first_count_outside_its_bound() -> None:
    assert limits.outside({}) is None
    assert limits.outside({"samples": None, "workers": 1024, "trials": 100_000}) is None
    assert limits.outside({"workers": 1025, "trials": 0}) == (
        "workers",
        1025,
        "an integer <= 1024, the most threads uamkit starts",
    )
    assert limits.outside({"chunk_size": None, "validate": 2.5, "parallel": 0}) == (
        "validate",
        2.5,
        "an integer >= 1",
    )
    assert limits.outside({"campaign_samples": True}) == (
        "campaign_samples",
        True,
        "an integer >= 1",
    )
    with pytest.raises(KeyError):
        limits.outside({"frames": 3})


def test_counts_are_the_bounds_of_each_count_argument() -> None:
    assert dict(limits.COUNTS) == {
        "workers": limits.WORKERS, "threads": limits.THREADS, "chunk_size": limits.CHUNK_SIZE,
        "samples": limits.SAMPLES, "validate": limits.SAMPLES,
        "campaign_samples": limits.SAMPLES, "tuned_samples": limits.SAMPLES,
        "trials": limits.TRIALS, "tuned_trials": limits.TRIALS, "parallel": limits.PARALLEL,
    }  # fmt: skip
