"""Exact CLI text the other tests only sample (found by mutation testing, TESTING.md).

The CLI's helpers, ``run``, the parser and ``main``'s exit handling, in-process
(mutation testing, TESTING.md): exact messages, exit statuses, result lines and files.

Every CLI subcommand in-process (mutation testing, TESTING.md): that each option
reaches the function doing the work (the fakes record what they are called with), the
exact result lines, the files written and every refusal with its exit status.

Reliability (issue 11) of the ``uamkit`` command in a child process: SIGINT and SIGTERM
during ``run``, ``sweep`` and ``reproduce`` (exit status, time to exit, the output
folder), a full disk for every command that writes, exit statuses and one-line errors.

The full disk is a file-size limit in the child (``RLIMIT_FSIZE`` with ``SIGXFSZ``
ignored): writes past it fail with ``EFBIG`` as writes on a full disk fail with
``ENOSPC``, through the same code paths.
"""

from __future__ import annotations

import errno
import json
import signal
from pathlib import Path
from typing import Any

import pytest

import uamkit
from tests.cli.helpers import Recorder, _interrupt, raiser
from tests.helpers import _names, run_cli_cli_commands
from uamkit.cli import common
from uamkit.cli import reproduce as cli_reproduce
from uamkit.cli.reproduce import _claims_text
from uamkit.output import OutputFolderError


def test_claims_text_is_one_exact_line_per_claim() -> None:
    doc: dict[str, Any] = {
        "tables": [
            {
                "table": 3,
                "scenario": "paper-attitude-s1",
                "claim": "proposed < baseline",
                "claim_ours": {"holds": True, "failing_axes": []},
            },
            {
                "table": 4,
                "scenario": "paper-attitude-s2",
                "claim": "proposed < baseline",
                "claim_ours": {"holds": False, "failing_axes": ["φ", "ψ"]},
            },
        ],
        "robustness": {
            "tables": [
                {
                    "table": 3,
                    "holds_in": 1,
                    "of": 3,
                    "variants": [
                        {"label": "spec", "holds": True},
                        {"label": "a", "holds": False},
                        {"label": "b", "holds": False},
                    ],
                },
                {"table": 4, "holds_in": 1, "of": 1, "variants": [{"label": "x", "holds": True}]},
            ]
        },
        "estimate_claims": {
            "paper-attitude-s1": {"holds": None, "proposed": None, "baseline": 2.5},
            "paper-attitude-s2": {"holds": True, "proposed": 1.23456, "baseline": 10.0},
        },
    }
    assert _claims_text(doc).split("\n") == [
        "Table 3 (paper-attitude-s1): proposed < baseline: holds",
        "Table 4 (paper-attitude-s2): proposed < baseline: does NOT hold (fails on φ, ψ)",
        "Table 3 under variations: holds in 1 of 3 (fails: a; b)",
        "Table 4 under variations: holds in 1 of 1",
        "Fig. 5 (paper-attitude-s1): proposed estimate settles first: undecided "
        "(settling: proposed never, baseline 2.5 s)",
        "Fig. 5 (paper-attitude-s2): proposed estimate settles first: holds "
        "(settling: proposed 1.235 s, baseline 10 s)",
        'The baseline "[23]" is our reconstruction (SPEC §5b).',
    ]


def test_jsonable_is_the_reproduce_one() -> None:
    import numpy as np

    assert common.jsonable({"a": np.array([1.0, 2.0]), "b": (1, None)}) == {
        "a": [1.0, 2.0],
        "b": [1, None],
    }


# --- reproduce ----------------------------------------------------------------------------
RESULTS = {
    "tables": [
        {
            "table": 2,
            "scenario": "paper-position",
            "claim": "proposed < baseline",
            "claim_ours": {"holds": True, "failing_axes": []},
        }
    ],
    "estimate_claims": {},
}
TUNED = {
    "controllers": {
        "proposed": {
            "tuning": {"best": 0.123456, "defaults": 0.5},
            "validation": {"best": 0.25, "defaults": 1.5},
        },
        "baseline": {
            "tuning": {"best": 2.0, "defaults": 3.0},
            "validation": {"best": 4.0, "defaults": 5.0},
        },
    }
}


def fake_reproduce(monkeypatch: pytest.MonkeyPatch) -> Recorder:
    import uamkit.reproduce

    def write(out: Path, **kwargs: Any) -> Path:
        folder = Path(out)
        folder.mkdir(parents=True, exist_ok=True)
        (folder / "results.json").write_text(json.dumps(RESULTS), encoding="utf-8")
        (folder / "tuned.json").write_text(json.dumps(TUNED), encoding="utf-8")
        return folder

    rec = Recorder(write)
    monkeypatch.setattr(uamkit.reproduce, "reproduce", rec)
    return rec


def test_reproduce_defaults_and_lines(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.chdir(tmp_path)
    rec = fake_reproduce(monkeypatch)
    code, out, err = run_cli_cli_commands(capsys, "reproduce")
    assert (code, err) == (0, "")
    dest = tmp_path / "out"
    assert rec.calls == [((dest,), {"progress": False, "workers": None, "tuned": None})]
    claims = cli_reproduce._claims_text(RESULTS)
    assert out == f"{claims}\nwrote figures, results.json and {dest / 'report.md'}\n"


def test_reproduce_options_reach_the_run(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    rec = fake_reproduce(monkeypatch)
    dest = tmp_path / "paper"
    argv = ["reproduce", "--out", str(dest), "--workers", "3", "--progress", "--tuned"]
    code, out, err = run_cli_cli_commands(
        capsys, *argv, "--tuned-trials", "1", "--tuned-samples", "2"
    )
    assert (code, err) == (0, "")
    tuned = {"trials": 1, "samples": 2, "validate": 2}
    assert rec.calls == [((dest,), {"progress": True, "workers": 3, "tuned": tuned})]
    claims = cli_reproduce._claims_text(RESULTS).split("\n")
    assert out.splitlines() == [
        *claims,
        "tuned proposed: objective 0.1235 (paper gains 0.5); validation 0.25 (paper gains 1.5)",
        "tuned baseline: objective 2 (paper gains 3); validation 4 (paper gains 5)",
        f"wrote figures, results.json and {dest / 'report.md'}",
    ]
    rec.calls.clear()
    assert (
        run_cli_cli_commands(capsys, "reproduce", "--out", str(tmp_path / "p2"), "--tuned")[0] == 0
    )
    assert rec.calls[0][1]["tuned"] == {"trials": 50, "samples": 16, "validate": 16}


@pytest.mark.parametrize("flag", ["--tuned-trials", "--tuned-samples"])
@pytest.mark.parametrize("value", ["0", "-3"])
def test_reproduce_tuned_budget_must_be_positive(
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    tmp_path: Path,
    flag: str,
    value: str,
) -> None:
    rec = fake_reproduce(monkeypatch)
    code, out, err = run_cli_cli_commands(
        capsys, "reproduce", "--out", str(tmp_path / "o"), flag, value
    )
    assert (code, out) == (2, "")
    assert err == f"uamkit: error: {flag} must be an integer >= 1, got {value}\n"
    assert rec.calls == [] and not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    ("exc", "status", "message"),
    [
        (uamkit.DivergenceError("blew\n up"), 1, "simulation failed: blew up"),
        (uamkit.ControllerError("bad"), 1, "simulation failed: bad"),
        (OutputFolderError("folder x holds files"), 2, "folder x holds files"),
    ],
)
def test_reproduce_failures(
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    tmp_path: Path,
    exc: Exception,
    status: int,
    message: str,
) -> None:
    import uamkit.reproduce

    monkeypatch.setattr(uamkit.reproduce, "reproduce", raiser(exc))
    code, out, err = run_cli_cli_commands(capsys, "reproduce", "--out", str(tmp_path / "o"))
    assert (code, out, err) == (status, "", f"uamkit: error: {message}\n")


def test_reproduce_full_disk(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    import uamkit.reproduce

    full = OSError(errno.ENOSPC, "No space left on device")
    monkeypatch.setattr(uamkit.reproduce, "reproduce", raiser(full))
    out_dir = tmp_path / "o"
    code, out, err = run_cli_cli_commands(capsys, "reproduce", "--out", str(out_dir))
    assert (code, out) == (1, "")
    assert err == (
        f"uamkit: error: writing '{out_dir}' failed: No space left on device; nothing was "
        "written and any previous result there is intact\n"
    )


def test_claims_text_without_robustness() -> None:
    doc = {
        "tables": [
            {
                "table": 2,
                "scenario": "s",
                "claim": "c",
                "claim_ours": {"holds": None, "failing_axes": ["x"]},
            }
        ],
        "estimate_claims": {"s": {"holds": False, "proposed": 3.0, "baseline": None}},
    }
    assert cli_reproduce._claims_text(doc).split("\n") == [
        "Table 2 (s): c: undecided (fails on x)",
        "Fig. 5 (s): proposed estimate settles first: does NOT hold "
        "(settling: proposed 3 s, baseline never)",
        'The baseline "[23]" is our reconstruction (SPEC §5b).',
    ]
    assert cli_reproduce._verdict(True) == "holds" and cli_reproduce._secs(0.0) == "0 s"
    claim = {"metric": "position_rmse", "samples": 12, "difference": 0.0063, "ci": [0.0038, 0.0084],
             "verdict": "reversed"}  # fmt: skip
    fair = {**doc, "fair": {"campaign": "sensed-fair", "claim": claim}}
    assert cli_reproduce._claims_text(fair).split("\n")[-2] == (
        "Fairly tuned, with sensing (sensed-fair, 12 samples): proposed better than baseline in "
        "position_rmse: reversed (proposed − baseline +0.0063 [+0.0038, +0.0084])"
    )


@pytest.mark.subprocess
@pytest.mark.parametrize(("sig", "status"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_during_reproduce_leaves_no_partial_folder(
    tmp_path: Path, sig: int, status: int
) -> None:
    out = tmp_path / "paper"
    code, err, took = _interrupt(["reproduce", "--out", str(out)], sig, after=1.0)
    assert code == status, err
    assert took < 3.0, f"took {took:.2f} s to exit"
    assert _names(tmp_path) == []  # neither the result nor a staging folder
