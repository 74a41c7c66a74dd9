"""Every CLI subcommand in-process (mutation testing, TESTING.md): that each option
reaches the function doing the work (the fakes record what they are called with), the
exact result lines, the files written and every refusal with its exit status."""

from __future__ import annotations

import errno
import json
import sys
import types
from pathlib import Path
from typing import Any

import pytest

import uamkit
from uamkit import cli
from uamkit.cli import animate as cli_animate
from uamkit.cli import common, main
from uamkit.cli import reproduce as cli_reproduce
from uamkit.cli.common import CliError
from uamkit.output import OutputFolderError, read_manifest
from uamkit.schema_docs import render as render_scenario_docs


def run_cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def raiser(exc: BaseException) -> Any:
    def fail(*args: Any, **kwargs: Any) -> Any:
        raise exc

    return fail


class Recorder:
    """A stand-in that records its calls and returns ``value`` (or calls ``value``)."""

    def __init__(self, value: Any = None) -> None:
        self.value = value
        self.calls: list[tuple[tuple[Any, ...], dict[str, Any]]] = []

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        self.calls.append((args, kwargs))
        return self.value(*args, **kwargs) if callable(self.value) else self.value


# --- scenarios, schema ------------------------------------------------------------------


def test_scenarios_exact_lines(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    code, out, err = run_cli(capsys, "scenarios")
    names = uamkit.scenarios()
    width = max(len(n) for n in names)
    expected = [f"{n:<{width}}  {uamkit.load_scenario(n).description}".rstrip() for n in names]
    assert (code, err) == (0, "")
    assert out.splitlines() == expected
    # a name that cannot be loaded has no description; the width follows the longest name
    monkeypatch.setattr(uamkit, "scenarios", lambda: ["hover", "not-a-real-scenario-name"])
    code, out, _ = run_cli(capsys, "scenarios")
    desc = uamkit.load_scenario("hover").description
    assert out == f"{'hover':<24}  {desc}\nnot-a-real-scenario-name\n"
    monkeypatch.setattr(uamkit, "scenarios", lambda: [])
    assert run_cli(capsys, "scenarios") == (0, "", "")


def test_schema_json_and_markdown(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run_cli(capsys, "schema")
    assert (code, err) == (0, "")
    assert out == uamkit._core.scenario_schema() + "\n"
    assert json.loads(out)["type"] == "object"
    code, out, err = run_cli(capsys, "schema", "--markdown")
    assert (code, err) == (0, "")
    assert out == render_scenario_docs()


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
    code, out, err = run_cli(capsys, "reproduce")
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
    code, out, err = run_cli(capsys, *argv, "--tuned-trials", "1", "--tuned-samples", "2")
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
    assert run_cli(capsys, "reproduce", "--out", str(tmp_path / "p2"), "--tuned")[0] == 0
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
    code, out, err = run_cli(capsys, "reproduce", "--out", str(tmp_path / "o"), flag, value)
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
    code, out, err = run_cli(capsys, "reproduce", "--out", str(tmp_path / "o"))
    assert (code, out, err) == (status, "", f"uamkit: error: {message}\n")


def test_reproduce_full_disk(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    import uamkit.reproduce

    full = OSError(errno.ENOSPC, "No space left on device")
    monkeypatch.setattr(uamkit.reproduce, "reproduce", raiser(full))
    out_dir = tmp_path / "o"
    code, out, err = run_cli(capsys, "reproduce", "--out", str(out_dir))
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


# --- sweep ---------------------------------------------------------------------------------


def test_sweep_options_reach_the_sweep_and_the_files(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    import uamkit.sweep

    rec = Recorder(uamkit.sweep.sweep)
    monkeypatch.setattr(uamkit.sweep, "sweep", rec)
    out_dir = tmp_path / "sw"
    argv = ["sweep", "hover", "--vary", "payload.mass=0:0.5", "--vary", "plant.body_mass=1.5,2"]
    argv += ["--samples", "3", "--seed", "7", "--workers", "1", "--controller", "se3"]
    argv += ["--set", "duration=0.1", "--progress", "--out", str(out_dir)]
    code, out, err = run_cli(capsys, *argv)
    assert code == 0, err
    [(args, kwargs)] = rec.calls
    scenario, vary, samples = args
    assert scenario.duration == 0.1 and scenario.to_dict()["controller"]["type"] == "se3"
    assert vary == {"payload.mass": (0.0, 0.5), "plant.body_mass": [1.5, 2.0]}
    assert samples == 3 and kwargs == {"seed": 7, "workers": 1, "progress": True}
    expected = uamkit.sweep.sweep(scenario, vary, 3, seed=7)
    stats = expected.stats()
    lines = out.splitlines()
    assert lines[0] == (
        "sweep of hover, controller se3: 3 samples (seed 7), 0 failed; "
        "varied: payload.mass, plant.body_mass"
    )
    assert lines[1] == f"{'metric':<26}{'mean':>14}{'p95':>14}{'max':>14}"
    assert lines[2:-1] == [
        f"{n:<26}{s['mean']:>14.6g}{s['p95']:>14.6g}{s['max']:>14.6g}" for n, s in stats.items()
    ]
    assert lines[-1] == f"wrote sweep.csv, sweep.json, scenario.toml into {out_dir}"
    text = (out_dir / "sweep.json").read_text(encoding="utf-8")
    doc = json.loads(text)
    assert text == json.dumps(doc, indent=2) + "\n"
    assert doc == {
        "scenario": "hover",
        "controller": "se3",
        "samples": 3,
        "seed": 7,
        "vary": {"payload.mass": [0.0, 0.5], "plant.body_mass": [1.5, 2.0]},
        "failed": 0,
        "stats": json.loads(json.dumps(common.jsonable(stats))),
        "settings": ["duration=0.1"],
    }
    rows = (out_dir / "sweep.csv").read_text(encoding="utf-8").splitlines()
    assert len(rows) == 4
    assert uamkit.load_scenario(str(out_dir / "scenario.toml")).to_toml() == scenario.to_toml()
    manifest = read_manifest(out_dir)
    assert manifest is not None
    assert (manifest["kind"], manifest["scenario"], manifest["samples"], manifest["failed"]) == (
        "sweep",
        "hover",
        3,
        0,
    )
    assert sorted(manifest["files"]) == ["scenario.toml", "sweep.csv", "sweep.json"]


def test_sweep_defaults(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import uamkit.sweep

    class Stop(Exception):
        pass

    rec = Recorder(raiser(Stop()))
    monkeypatch.setattr(uamkit.sweep, "sweep", rec)
    with pytest.raises(Stop):
        main(["sweep", "hover", "--vary", "payload.mass=0:1"])
    [(args, kwargs)] = rec.calls
    assert args[2] == 100 and kwargs == {"seed": 0, "workers": None, "progress": False}
    assert args[0].to_toml() == uamkit.load_scenario("hover").to_toml()


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["sweep", "hover"], "sweep needs at least one --vary KEY=LOW:HIGH (or KEY=A,B,C)"),
        (["sweep", "nope", "--vary", "a=0:1"], "unknown scenario 'nope'"),
    ],
)
def test_sweep_refusals(capsys: pytest.CaptureFixture[str], argv: list[str], message: str) -> None:
    code, out, err = run_cli(capsys, *argv)
    assert (code, out) == (2, "")
    assert err.startswith(f"uamkit: error: {message}") and err.count("\n") == 1


def test_sweep_bad_vary_messages(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    from uamkit.sweep import parse_vary

    with pytest.raises(ValueError) as info:
        parse_vary("payload.mass")
    code, out, err = run_cli(capsys, "sweep", "hover", "--vary", "payload.mass")
    assert (code, out, err) == (2, "", f"uamkit: error: {info.value}\n")
    import uamkit.sweep

    monkeypatch.setattr(uamkit.sweep, "sweep", raiser(uamkit.ScenarioError("no\n field")))
    code, out, err = run_cli(capsys, "sweep", "hover", "--vary", "payload.mass=0:1")
    assert (code, out, err) == (2, "", "uamkit: error: --vary: no field\n")


def test_sweep_checks_the_out_folder_first(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    import uamkit.sweep

    rec = Recorder()
    monkeypatch.setattr(uamkit.sweep, "sweep", rec)
    blocker = tmp_path / "f"
    blocker.write_text("x")
    code, out, err = run_cli(
        capsys, "sweep", "hover", "--vary", "payload.mass=0:1", "--out", str(blocker / "o")
    )
    assert (code, out) == (2, "") and str(blocker) in err and rec.calls == []


# --- study ---------------------------------------------------------------------------------


def study_summary(**changes: Any) -> Any:
    from uamkit.study import RunSummary

    fields: dict[str, Any] = {
        "folder": Path("x"),
        "chunks_run": 3,
        "chunks_skipped": 0,
        "rows": 18,
        "failed": 2,
        "status": "complete",
    }
    fields.update(changes)
    return RunSummary(**fields)


def test_study_run_options_reach_the_run(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    from uamkit import study

    rec = Recorder(study_summary(chunks_skipped=2, status="incomplete"))
    monkeypatch.setattr(study, "run", rec)
    dest = tmp_path / "c"
    argv = ["study", "run", "gusty-wind", "--out", str(dest), "--backend", "dask"]
    argv += ["--scheduler", "tcp://127.0.0.1:1", "--connect-timeout", "2.5", "--workers", "4"]
    argv += ["--threads", "5", "--chunk-size", "6", "--samples", "7", "--resume", "--progress"]
    code, out, err = run_cli(capsys, *argv)
    assert (code, err) == (0, "")
    assert rec.calls == [
        (
            ("gusty-wind", dest),
            {
                "backend": "dask",
                "scheduler": "tcp://127.0.0.1:1",
                "workers": 4,
                "threads": 5,
                "chunk_size": 6,
                "samples": 7,
                "resume": True,
                "timeout": 2.5,
                "progress": True,
            },
        )
    ]
    assert out == (
        "campaign gusty-wind: 3 chunks run, 2 finished before; 18 rows, 2 runs failed in "
        f"this call; status incomplete; dataset in {dest}\n"
    )


def test_study_run_defaults(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    from uamkit import study

    rec = Recorder(study_summary())
    monkeypatch.setattr(study, "run", rec)
    code, out, _ = run_cli(capsys, "study", "run", "c.toml", "--out", "o", "--workers", "1")
    assert code == 0
    assert rec.calls == [
        (
            ("c.toml", Path("o")),
            {
                "backend": "local",
                "scheduler": None,
                "workers": 1,
                "threads": None,
                "chunk_size": None,
                "samples": None,
                "resume": False,
                "timeout": 10.0,
                "progress": False,
            },
        )
    ]
    assert out == (
        "campaign c.toml: 3 chunks run; 18 rows, 2 runs failed in this call; "
        "status complete; dataset in o\n"
    )


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--scheduler", "tcp://h:1"], "--scheduler needs --backend dask"),
        (["--connect-timeout", "0"], "--connect-timeout must be > 0 s, got 0"),
        (["--connect-timeout", "-1.5"], "--connect-timeout must be > 0 s, got -1.5"),
        (["--connect-timeout", "nan"], "--connect-timeout must be > 0 s, got nan"),
        (["--workers", "0"], "--workers must be an integer >= 1, got 0"),
        (["--threads", "0"], "--threads must be an integer >= 1, got 0"),
        (["--chunk-size", "-2"], "--chunk-size must be an integer >= 1, got -2"),
        (["--samples", "0"], "--samples must be an integer >= 1, got 0"),
    ],
)
def test_study_run_refusals(
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    extra: list[str],
    message: str,
) -> None:
    from uamkit import study

    rec = Recorder(study_summary())
    monkeypatch.setattr(study, "run", rec)
    code, out, err = run_cli(capsys, "study", "run", "gusty-wind", "--out", "o", *extra)
    assert (code, out, err) == (2, "", f"uamkit: error: {message}\n")
    assert rec.calls == []


def test_study_run_accepts_one_of_each(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    from uamkit import study

    rec = Recorder(study_summary())
    monkeypatch.setattr(study, "run", rec)
    argv = ["study", "run", "g", "--out", "o", "--workers", "1", "--threads", "1"]
    argv += ["--chunk-size", "1", "--samples", "1", "--connect-timeout", "0.001"]
    assert run_cli(capsys, *argv)[0] == 0
    assert rec.calls[0][1]["timeout"] == 0.001


def _study_errors() -> list[tuple[BaseException, int, str]]:
    from uamkit.study import CampaignError, StudyRunError

    return [
        (StudyRunError("a scheduler or a client needs backend 'dask'", usage=True), 2, ""),
        (StudyRunError("worker\n died"), 1, "worker died"),
        (CampaignError("invalid value for `samples`: 0"), 2, ""),
        (OutputFolderError("folder 'o' holds files uamkit did not write"), 2, ""),
        (uamkit.ScenarioError("bad field"), 2, ""),
        (
            OSError(errno.ENOSPC, "No space left on device"),
            1,
            "writing the campaign failed: No space left on device; the finished chunks are "
            "kept (continue with --resume)",
        ),
        (
            OSError("quota"),
            1,
            "writing the campaign failed: quota; the finished chunks are kept "
            "(continue with --resume)",
        ),
    ]


@pytest.mark.parametrize("case", range(7))
def test_study_run_errors(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, case: int
) -> None:
    from uamkit import study

    exc, status, message = _study_errors()[case]
    monkeypatch.setattr(study, "run", raiser(exc))
    code, out, err = run_cli(capsys, "study", "run", "gusty-wind", "--out", "o")
    assert (code, out, err) == (status, "", f"uamkit: error: {message or exc}\n")


def test_study_error_of_anything_else_is_a_failure() -> None:
    exc = common._study_error(RuntimeError("odd\n thing"))
    assert (str(exc), exc.status) == ("odd thing", 1)


REPORT = {
    "controllers": {
        "proposed": {"success_ci": [0.5, 0.9876], "success_rate": 0.75, "successes": 3, "runs": 4},
        "pid": {"success_ci": [None, None], "success_rate": None, "successes": 0, "runs": 0},
    }
}


def test_study_report_lines_and_option(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    from uamkit import study

    def write_report(folder: str, *, animate_worst: bool) -> Path:
        report = Path(folder) / "report"
        report.mkdir()
        (report / "report.json").write_text(json.dumps(REPORT), encoding="utf-8")
        return report / "report.md"

    rec = Recorder(write_report)
    monkeypatch.setattr(study, "write_report", rec)
    for flags, worst in (([], False), (["--animate-worst"], True)):
        folder = tmp_path / f"c{worst}"
        folder.mkdir()
        code, out, err = run_cli(capsys, "study", "report", str(folder), *flags)
        assert (code, err) == (0, "")
        assert rec.calls[-1] == ((str(folder),), {"animate_worst": worst})
        assert out.splitlines() == [
            "proposed: success 3/4 = 0.750, 95 % CI [0.500, 0.988]",
            "pid: success 0/0 = —, 95 % CI —",
            f"wrote {folder / 'report' / 'report.md'} and its figures",
        ]


def test_study_report_refusals(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    from uamkit import study

    missing = tmp_path / "missing"
    code, out, err = run_cli(capsys, "study", "report", str(missing))
    assert (code, out, err) == (2, "", f"uamkit: error: campaign folder '{missing}' not found\n")
    afile = tmp_path / "f"
    afile.write_text("x")
    code, _, err = run_cli(capsys, "study", "report", str(afile))
    assert (code, err) == (2, f"uamkit: error: campaign folder '{afile}' not found\n")
    for exc, status, message in _study_errors()[2:4]:
        monkeypatch.setattr(study, "write_report", raiser(exc))
        code, out, err = run_cli(capsys, "study", "report", str(tmp_path))
        assert (code, out, err) == (status, "", f"uamkit: error: {message or exc}\n")
    # a failed write of the report never speaks of the campaign's chunks (issue 28)
    kept = "the campaign and any previous report are intact"
    for exc, status, reason in (
        (OSError(errno.ENOSPC, "No space left on device"), 1, "No space left on device"),
        (OSError("quota"), 1, "quota"),
        (OSError(errno.EROFS, "Read-only file system"), 2, "Read-only file system"),
        (PermissionError(errno.EACCES, "Permission denied"), 2, "Permission denied"),
    ):
        monkeypatch.setattr(study, "write_report", raiser(exc))
        code, out, err = run_cli(capsys, "study", "report", str(tmp_path))
        assert (code, out, err) == (
            status,
            "",
            f"uamkit: error: writing the report into '{tmp_path}' failed: {reason}; {kept}\n",
        )


def test_study_list_exact(capsys: pytest.CaptureFixture[str]) -> None:
    from uamkit import study

    code, out, err = run_cli(capsys, "study", "list")
    assert (code, err) == (0, "")
    names = study.builtin_campaigns()
    assert names and out.splitlines() == [
        f"{n}  {study.load(n).description}".rstrip() for n in names
    ]


# --- tune ----------------------------------------------------------------------------------


def tune_result(tmp_path: Path) -> Any:
    from uamkit.tune import TuneResult
    from uamkit.tune.objective import Score

    def score(v: float) -> Score:
        return Score(value=v, failed=0, samples=1, metric_mean=v)

    return TuneResult(
        folder=tmp_path,
        trials=5,
        ran=3,
        best_gains={},
        best=score(0.1234567),
        defaults=score(2.0),
        validation_best=score(0.5),
        validation_defaults=score(1e-7),
        report=tmp_path / "report.md",
    )


def test_tune_options_reach_the_tuner(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    import uamkit.tune

    rec = Recorder(tune_result(tmp_path))
    monkeypatch.setattr(uamkit.tune, "tune", rec)
    argv = ["tune", "se3", "--campaign", "gusty-wind", "--trials", "4", "--samples", "3"]
    argv += ["--validate", "2", "--out", str(tmp_path / "t"), "--resume", "--sampler", "cmaes"]
    argv += ["--seed", "9", "--gains", "k_x,,k_v", "--range", "k_x=1:2", "--range", "k_v=1:9:log"]
    argv += ["--parallel", "2", "--backend", "dask", "--scheduler", "tcp://h:1", "--workers", "6"]
    code, out, err = run_cli(capsys, *argv, "--progress")
    assert (code, err) == (0, "")
    assert rec.calls == [
        (
            ("se3",),
            {
                "out": tmp_path / "t",
                "campaign": "gusty-wind",
                "scenario": None,
                "trials": 4,
                "samples": 3,
                "validate": 2,
                "seed": 9,
                "sampler": "cmaes",
                "gains": ["k_x", "k_v"],
                "ranges": {"k_x": (1.0, 2.0), "k_v": (1.0, 9.0, "log")},
                "parallel": 2,
                "resume": True,
                "backend": "dask",
                "scheduler": "tcp://h:1",
                "workers": 6,
                "progress": True,
            },
        )
    ]
    assert out == (
        "tune se3: 5 trials (3 now); objective on the tuning samples: best 0.123457, "
        "defaults 2; on the validation samples: best 0.5, defaults 1e-07; "
        f"report in {tmp_path / 'report.md'}\n"
    )


def test_tune_defaults(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    import uamkit.tune

    rec = Recorder(tune_result(tmp_path))
    monkeypatch.setattr(uamkit.tune, "tune", rec)
    code, _, _ = run_cli(
        capsys, "tune", "pid", "--scenario", "hover", "--trials", "2", "--out", "t"
    )
    assert code == 0
    assert rec.calls == [
        (
            ("pid",),
            {
                "out": Path("t"),
                "campaign": None,
                "scenario": "hover",
                "trials": 2,
                "samples": None,
                "validate": None,
                "seed": 0,
                "sampler": "tpe",
                "gains": None,
                "ranges": {},
                "parallel": 1,
                "resume": False,
                "backend": "local",
                "scheduler": None,
                "workers": None,
                "progress": False,
            },
        )
    ]


def test_tune_scheduler_needs_dask(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    import uamkit.tune

    rec = Recorder(tune_result(tmp_path))
    monkeypatch.setattr(uamkit.tune, "tune", rec)
    argv = ["tune", "pid", "--scenario", "hover", "--out", "t", "--trials", "2"]
    argv += ["--scheduler", "tcp://h:1"]
    code, out, err = run_cli(capsys, *argv)
    assert (code, out, err) == (2, "", "uamkit: error: --scheduler needs --backend dask\n")
    assert rec.calls == []
    code, _, _ = run_cli(capsys, *argv, "--backend", "dask")
    assert code == 0 and rec.calls[0][1]["scheduler"] == "tcp://h:1"


def test_tune_controller_class(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    import uamkit.tune

    rec = Recorder(tune_result(tmp_path))
    monkeypatch.setattr(uamkit.tune, "tune", rec)
    mod = types.ModuleType("mut_cli_controllers")

    class Mine:
        pass

    mod.Mine = Mine  # type: ignore[attr-defined]
    mod.not_a_class = 3  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "mut_cli_controllers", mod)
    argv = ["--scenario", "hover", "--trials", "1", "--out", str(tmp_path / "t")]
    code, out, err = run_cli(capsys, "tune", "mut_cli_controllers:Mine", *argv)
    assert (code, err) == (0, "")
    assert rec.calls[0][0] == (Mine,)
    assert out.startswith("tune mut_cli_controllers:Mine: 5 trials")
    code, out, err = run_cli(capsys, "tune", "mut_cli_controllers:not_a_class", *argv)
    assert (code, out) == (2, "")
    assert err == "uamkit: error: 'mut_cli_controllers:not_a_class' is not a class\n"
    code, out, err = run_cli(capsys, "tune", "mut_cli_controllers:Gone", *argv)
    assert (code, out) == (2, "")
    assert err == (
        "uamkit: error: cannot load controller class 'mut_cli_controllers:Gone': module "
        "'mut_cli_controllers' has no attribute 'Gone'\n"
    )
    code, _, err = run_cli(capsys, "tune", "no_such_module_xyz:C", *argv)
    assert code == 2
    assert err == (
        "uamkit: error: cannot load controller class 'no_such_module_xyz:C': "
        "No module named 'no_such_module_xyz'\n"
    )


def test_tune_errors(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    import uamkit.tune
    from uamkit.study import StudyRunError
    from uamkit.tune import TuneError

    argv = ["tune", "se3", "--scenario", "hover", "--trials", "1", "--out", str(tmp_path)]
    cases: list[tuple[BaseException, int, str]] = [
        (TuneError("unknown gain `k_zz`\n (known: k_x)"), 2, "unknown gain `k_zz` (known: k_x)"),
        (OutputFolderError("folder holds another study"), 2, "folder holds another study"),
        (uamkit.ScenarioError("bad"), 2, "bad"),
        (StudyRunError("cannot reach\n it", usage=True), 2, "cannot reach it"),
        (StudyRunError("worker died"), 1, "worker died"),
    ]
    for exc, status, message in cases:
        monkeypatch.setattr(uamkit.tune, "tune", raiser(exc))
        code, out, err = run_cli(capsys, *argv)
        assert (code, out, err) == (status, "", f"uamkit: error: {message}\n")
    monkeypatch.setattr(uamkit.tune, "tune", raiser(ZeroDivisionError("bug")))
    with pytest.raises(ZeroDivisionError):
        main(argv)
    code, _, err = run_cli(capsys, *argv[:-2], "--out", str(tmp_path), "--range", "k_x")
    assert code == 2
    assert err == (
        "uamkit: error: invalid --range 'k_x' (expected NAME=LOW:HIGH or NAME=LOW:HIGH:log)\n"
    )


# --- fmu build, fmu system ------------------------------------------------------------------


def fake_module(monkeypatch: pytest.MonkeyPatch, name: str, **attrs: Any) -> None:
    mod = types.ModuleType(f"uamkit.{name}")
    for key, value in attrs.items():
        setattr(mod, key, value)
    monkeypatch.setitem(sys.modules, f"uamkit.{name}", mod)
    monkeypatch.setattr(uamkit, name, mod, raising=False)


def test_fmu_build_defaults_and_lines(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.chdir(tmp_path)
    rec = Recorder(None)
    fake_module(monkeypatch, "fmu", build_fmu=rec)
    assert run_cli(capsys, "fmu", "build") == (0, "wrote the FMU into .\n", "")
    assert rec.calls == [((2, "plant", Path(".")), {})]
    rec.value = Path("here/uamkit_reference.fmu")
    code, out, _ = run_cli(capsys, "fmu", "build", "--model", "reference", "--out", "sub/d")
    assert (code, out) == (0, "wrote here/uamkit_reference.fmu\n")
    assert rec.calls[-1] == ((2, "reference", Path("sub/d")), {})
    assert (tmp_path / "sub" / "d").is_dir()  # created before the build


@pytest.mark.parametrize(
    "exc", [uamkit.UamkitError("x\n y"), OSError("x y"), RuntimeError("x y"), ValueError("x y")]
)
def test_fmu_build_failures(
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    tmp_path: Path,
    exc: Exception,
) -> None:
    fake_module(monkeypatch, "fmu", build_fmu=raiser(exc))
    code, out, err = run_cli(capsys, "fmu", "build", "--out", str(tmp_path))
    assert (code, out, err) == (1, "", "uamkit: error: FMU build failed: x y\n")


def test_fmu_build_refusals(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    rec = Recorder(None)
    fake_module(monkeypatch, "fmu", build_fmu=rec)
    blocker = tmp_path / "f"
    blocker.write_text("x")
    code, out, err = run_cli(capsys, "fmu", "build", "--out", str(blocker))
    assert (code, out) == (2, "")
    assert err == f"uamkit: error: output folder '{blocker}' exists and is not a folder\n"
    assert rec.calls == []
    monkeypatch.setitem(sys.modules, "uamkit.fmu", None)
    monkeypatch.delattr(uamkit, "fmu", raising=False)
    code, out, err = run_cli(capsys, "fmu", "build", "--out", str(tmp_path))
    assert (code, out) == (1, "")
    assert err == (
        "uamkit: error: FMU support is not available: import of uamkit.fmu halted; "
        "None in sys.modules\n"
    )


class FakeRmse:
    def __init__(self, position: list[float], attitude: list[float]) -> None:
        self.values = {"position": position, "attitude": attitude}

    def rmse(self) -> dict[str, list[float]]:
        return self.values


def test_fmu_system_writes_and_compares(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    ssp_path = tmp_path / "paper-attitude-s1.ssp"
    write = Recorder(ssp_path)
    cosim = Recorder(FakeRmse([1.0, 2.0, 2.2], [0.1, 0.3, 0.3]))
    fake_module(monkeypatch, "ssp", write_system=write, simulate_system=cosim)
    native = Recorder(FakeRmse([1.0, 2.0, 2.0], [0.1, 0.2, 0.3]))
    monkeypatch.setattr(uamkit, "simulate", native)
    argv = ["fmu", "system", "paper-attitude-s1", "--controller", "pid", "--fmi", "3"]
    argv += ["--enumerations", "enumeration"]
    code, out, err = run_cli(capsys, *argv, "--out", str(tmp_path), "--run")
    assert (code, err) == (0, "")
    assert write.calls == [
        (
            ("paper-attitude-s1", tmp_path),
            {"controller": "pid", "fmi_version": 3, "enumerations": "enumeration"},
        )
    ]
    assert cosim.calls == [((ssp_path,), {})]
    assert native.calls == [(("paper-attitude-s1", "pid"), {})]
    assert out.splitlines() == [
        f"wrote {ssp_path}",
        "position RMSE, co-simulation: 1.000000e+00 2.000000e+00 2.200000e+00 m",
        "position RMSE, native:        1.000000e+00 2.000000e+00 2.000000e+00 m",
        "attitude RMSE, co-simulation: 1.000000e-01 3.000000e-01 3.000000e-01 rad",
        "attitude RMSE, native:        1.000000e-01 2.000000e-01 3.000000e-01 rad",
        "largest relative difference: 5.000e-01",
    ]
    # the largest difference in the position, the attitude equal
    cosim.value = FakeRmse([2.0, 1.0, 1.0], [-0.1, 0.2, 0.3])
    native.value = FakeRmse([1.0, 1.0, 1.0], [-0.1, 0.2, 0.3])
    code, out, _ = run_cli(capsys, *argv, "--out", str(tmp_path), "--run")
    assert out.splitlines()[-1] == "largest relative difference: 1.000e+00"
    native.value = FakeRmse([1.0, 1.0, 1.0], [-0.2, 0.2, 0.3])
    code, out, _ = run_cli(capsys, *argv, "--out", str(tmp_path), "--run")
    assert out.splitlines()[-1] == "largest relative difference: 1.000e+00"


def test_fmu_system_defaults_without_run(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.chdir(tmp_path)
    write = Recorder(Path("hover.ssp"))
    cosim = Recorder(raiser(AssertionError("no co-simulation without --run")))
    fake_module(monkeypatch, "ssp", write_system=write, simulate_system=cosim)
    assert run_cli(capsys, "fmu", "system", "hover") == (0, "wrote hover.ssp\n", "")
    assert write.calls == [
        (("hover", Path(".")), {"controller": None, "fmi_version": 2, "enumerations": "integer"})
    ]


def test_fmu_system_failures(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    for exc in (uamkit.UamkitError("a\nb"), OSError("a b"), RuntimeError("a b"), ValueError("a b")):
        fake_module(monkeypatch, "ssp", write_system=raiser(exc))
        code, out, err = run_cli(capsys, "fmu", "system", "hover", "--out", str(tmp_path))
        assert (code, out, err) == (1, "", "uamkit: error: SSP system failed: a b\n")
    fake_module(
        monkeypatch,
        "ssp",
        write_system=Recorder(tmp_path / "h.ssp"),
        simulate_system=raiser(Exception("fmpy\n said no")),
    )
    code, out, err = run_cli(capsys, "fmu", "system", "hover", "--out", str(tmp_path), "--run")
    assert code == 1 and out == f"wrote {tmp_path / 'h.ssp'}\n"
    assert err == "uamkit: error: co-simulation failed: fmpy said no\n"
    blocker = tmp_path / "f"
    blocker.write_text("x")
    code, _, err = run_cli(capsys, "fmu", "system", "hover", "--out", str(blocker))
    assert (code, err) == (
        2,
        f"uamkit: error: output folder '{blocker}' exists and is not a folder\n",
    )
    monkeypatch.setitem(sys.modules, "uamkit.ssp", None)
    monkeypatch.delattr(uamkit, "ssp", raising=False)
    code, out, err = run_cli(capsys, "fmu", "system", "hover", "--out", str(tmp_path))
    assert (code, out) == (1, "")
    assert err == (
        "uamkit: error: SSP support is not available: import of uamkit.ssp halted; "
        "None in sys.modules\n"
    )


# --- animate -------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("anim") / "run"
    result = uamkit.simulate("hover", duration=0.2)
    out.mkdir()
    result.to_csv(out / "log.csv")
    (out / "scenario.toml").write_text(result.scenario.to_toml(), encoding="utf-8")
    return out


def fake_render(monkeypatch: pytest.MonkeyPatch) -> Recorder:
    import uamkit.animate

    rec = Recorder(lambda result, out, opts, progress: Path(out))
    monkeypatch.setattr(uamkit.animate, "render", rec)
    return rec


def test_animate_options_reach_the_renderer(
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    tmp_path: Path,
    run_dir: Path,
) -> None:
    rec = fake_render(monkeypatch)
    gif = tmp_path / "new" / "a.gif"
    argv = ["animate", str(run_dir), "--out", str(gif), "--fps", "7", "--speed", "2.5"]
    argv += ["--size", " 320 X 200 ", "--camera", "follow", "--span", "1.25", "--progress"]
    code, out, err = run_cli(capsys, *argv)
    assert (code, err) == (0, "")
    [((result, path, opts), kwargs)] = rec.calls
    assert path == gif and kwargs == {"progress": True}
    assert (opts.fps, opts.speed, opts.size, opts.camera, opts.span) == (
        7,
        2.5,
        (320, 200),
        "follow",
        1.25,
    )
    assert len(result.t) == 21  # the logged run, nothing simulated
    assert (tmp_path / "new").is_dir()
    assert out == f"wrote {gif} ( 320 X 200 , 7 fps, speed x2.5)\n"


def test_animate_defaults_and_a_scenario_target(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    rec = fake_render(monkeypatch)
    gif = tmp_path / "a.gif"
    argv = ["animate", "hover", "--controller", "se3", "--set", "duration=0.1"]
    code, out, err = run_cli(capsys, *argv, "--out", str(gif))
    assert (code, err) == (0, "")
    [((result, _, opts), kwargs)] = rec.calls
    assert kwargs == {"progress": False}
    assert (opts.fps, opts.speed, opts.size, opts.camera, opts.span) == (
        10,
        1.0,
        (800, 450),
        "fixed",
        0.75,
    )
    assert result.controller == "se3" and len(result.t) == 11
    assert out == f"wrote {gif} (800x450, 10 fps, speed x1)\n"


def test_animate_rerun(
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    tmp_path: Path,
    run_dir: Path,
) -> None:
    import uamkit.viewer

    rec = Recorder("somewhere.rrd")
    monkeypatch.setattr(uamkit.viewer, "log_run", rec)
    rrd = str(tmp_path / "r.rrd")
    code, out, err = run_cli(capsys, "animate", str(run_dir), "--rerun", rrd)
    assert (code, out, err) == (0, "logged the run to somewhere.rrd\n", "")
    assert rec.calls[0][0][1] == rrd and len(rec.calls[0][0][0].t) == 21
    for exc in (OSError("a\nb"), RuntimeError("a b"), ConnectionError("a b")):
        monkeypatch.setattr(uamkit.viewer, "log_run", raiser(exc))
        code, out, err = run_cli(capsys, "animate", str(run_dir), "--rerun", rrd)
        assert (code, out, err) == (1, "", f"uamkit: error: --rerun {rrd}: a b\n")
    code, out, err = run_cli(capsys, "animate", str(run_dir), "--rerun", "x.txt")
    assert (code, out) == (2, "") and err.startswith("uamkit: error: --rerun") and "x.txt" in err


@pytest.mark.parametrize("size", ["800", "x450", "800x", "axb", "800x450x2", "-800x450"])
def test_animate_bad_size(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, size: str
) -> None:
    rec = fake_render(monkeypatch)
    code, out, err = run_cli(capsys, "animate", "hover", "--out", "a.gif", f"--size={size}")
    assert (code, out) == (2, "") and rec.calls == []
    assert err == (
        f"uamkit: error: --size must be WIDTHxHEIGHT with each in [64, 4096] pixels, got '{size}'\n"
    )


def test_animate_refusals(
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    tmp_path: Path,
    run_dir: Path,
) -> None:
    import uamkit.animate

    rec = fake_render(monkeypatch)
    gif = str(tmp_path / "a.gif")

    def refused(*argv: str) -> str:
        code, out, err = run_cli(capsys, "animate", *argv)
        assert (code, out) == (2, ""), err
        assert err.startswith("uamkit: error: ") and err.count("\n") == 1
        return err.removeprefix("uamkit: error: ").removesuffix("\n")

    assert refused("hover") == (
        "animate needs --out FILE.gif|FILE.mp4 and/or --rerun FILE.rrd|viewer"
    )
    assert refused(str(run_dir), "--out", gif, "--controller", "se3") == (
        f"--controller and --set apply to a SCENARIO, not to the run folder '{run_dir}'"
    )
    assert refused(str(run_dir), "--out", gif, "--set", "duration=1").startswith(
        "--controller and --set apply"
    )
    missing = str(tmp_path / "gone")
    assert refused(missing, "--out", gif) == f"run folder '{missing}' not found"
    assert refused("no-such", "--out", gif).startswith("unknown scenario 'no-such'")
    assert refused("gone.toml", "--out", gif) == "scenario file 'gone.toml' not found"
    empty = tmp_path / "empty"
    empty.mkdir()
    assert str(empty) in refused(str(empty), "--out", gif)
    lo, hi = uamkit.animate.FPS_RANGE
    assert refused("hover", "--out", gif, "--fps", "0") == (
        f"--fps must be an integer in [{lo}, {hi}] frames per second, got 0"
    )
    avi = str(tmp_path / "a.avi")
    assert refused("hover", "--out", avi) == (
        f"--out {avi}: unsupported format '.avi' (accepted: {', '.join(uamkit.animate.FORMATS)})"
    )
    mp4 = str(tmp_path / "a.mp4")
    assert refused("hover", "--out", mp4, "--size", "101x100") == (
        "--size 101x100: mp4 needs an even width and height (pixels)"
    )
    top = uamkit.animate.GIF_MAX_FPS + 1
    assert refused("hover", "--out", gif, "--fps", str(top)).startswith(
        f"--fps {top}: a GIF plays at most"
    )
    blocker = tmp_path / "blocker"
    blocker.write_text("x")
    assert refused("hover", "--out", str(blocker / "a.gif")) == (
        f"output folder '{blocker}' exists and is not a folder"
    )
    assert rec.calls == []
    monkeypatch.setattr(
        uamkit.animate, "render", raiser(uamkit.animate.AnimationError("no\n frames"))
    )
    assert refused(str(run_dir), "--out", gif) == "no frames"
    for exc in (OSError("disk\nfull"), RuntimeError("disk full")):
        monkeypatch.setattr(uamkit.animate, "render", raiser(exc))
        code, out, err = run_cli(capsys, "animate", str(run_dir), "--out", gif)
        assert (code, out, err) == (1, "", f"uamkit: error: rendering {gif} failed: disk full\n")


def test_animate_simulation_failure(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    fake_render(monkeypatch)
    monkeypatch.setattr(uamkit, "simulate", raiser(uamkit.DivergenceError("gone")))
    code, out, err = run_cli(capsys, "animate", "hover", "--out", str(tmp_path / "a.gif"))
    assert (code, out, err) == (1, "", "uamkit: error: simulation failed: gone\n")


def test_progress_defaults_to_whether_stderr_is_a_terminal(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    from uamkit import study

    rec = Recorder(study_summary())
    monkeypatch.setattr(study, "run", rec)
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)
    assert run_cli(capsys, "study", "run", "g", "--out", "o")[0] == 0
    assert run_cli(capsys, "study", "run", "g", "--out", "o", "--no-progress")[0] == 0
    assert [kwargs["progress"] for _, kwargs in rec.calls] == [True, False]


def test_parsed_command_names() -> None:
    parser = cli.build_parser()
    ns = parser.parse_args(["study", "list"])
    assert (ns.command, ns.study_command) == ("study", "list")
    ns = parser.parse_args(["fmu", "system", "hover"])
    assert (ns.command, ns.fmu_command, ns.scenario) == ("fmu", "system", "hover")
    ns = parser.parse_args(["run", "hover"])
    assert (ns.command, ns.scenario, ns.set, ns.controller, ns.out) == (
        "run",
        "hover",
        [],
        None,
        None,
    )


def test_parse_size() -> None:
    assert cli_animate._parse_size("64x4096") == (64, 4096)
    with pytest.raises(CliError):
        cli_animate._parse_size("1x")
