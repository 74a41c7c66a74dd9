"""Running campaigns: paired rows, divergences as rows, the re-run command, resume after
SIGKILL, local == Dask bit for bit, a dead Dask worker's chunk retried, CLI errors."""

from __future__ import annotations

import json
import os
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import uamkit
from uamkit import study
from uamkit.cli import main
from uamkit.output import read_manifest


def s1(**changes: Any) -> dict[str, Any]:
    doc: dict[str, Any] = {
        "name": "s1-small",
        "scenario": "paper-attitude-s1",
        "controllers": [
            "proposed",
            "baseline",
            {"type": "se3", "label": "se3-soft", "gains": {"k_x": 4.0}},
        ],
        "samples": 6,
        "chunk_size": 2,
        "seed": 3,
        "set": {"duration": 1.0},
        "vary": {
            "payload.mass": {"distribution": "uniform", "low": 0.0, "high": 1.5},
            "disturbance.torque.value[0]": {"distribution": "uniform", "low": 0.0, "high": 0.4},
        },
        "success": [{"metric": "attitude_rmse_phi", "max": 0.003}],
    }
    doc.update(changes)
    return doc


def chunk_digests(folder: Path) -> dict[str, str]:
    doc = read_manifest(folder)
    assert doc is not None
    return {k: v["sha256"] for k, v in doc["chunks"].items()}


def cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_every_controller_sees_the_same_parameter_rows(tmp_path: Path) -> None:
    summary = study.run(s1(), tmp_path / "c")
    assert (summary.rows, summary.chunks_run, summary.status) == (18, 3, "complete")
    _, cols = study.read_rows(tmp_path / "c")
    assert cols["sample"].tolist() == [i for i in range(6) for _ in range(3)]
    assert cols["controller"].tolist() == ["proposed", "baseline", "se3-soft"] * 6
    for key in ("payload.mass", "disturbance.torque.value[0]"):
        table = cols[key].reshape(6, 3)
        assert (table == table[:, :1]).all()  # identical across the controllers
        assert len(set(table[:, 0])) == 6
    # every row equals a direct simulation of its sample (gains included)
    for i in (0, 5):
        r = uamkit.simulate(
            "paper-attitude-s1",
            "se3",
            duration=1.0,
            controller__k_x=4.0,
            payload__mass=float(cols["payload.mass"][3 * i]),
            disturbance__torque__value=[
                float(cols["disturbance.torque.value[0]"][3 * i]),
                0.25,
                0.1,
            ],
        )
        assert cols["attitude_rmse_phi"][3 * i + 2] == r.summary()["attitude_rmse"][0]


def test_a_diverging_sample_is_a_row_with_its_error(tmp_path: Path) -> None:
    doc = {
        "name": "div",
        "scenario": "hover",
        "controllers": ["proposed"],
        "samples": 6,
        "method": "random",
        "seed": 1,
        "set": {"duration": 2.0},
        "vary": {"controller.epsilon": {"distribution": "choice", "values": [0.1, 1e-5]}},
    }
    summary = study.run(doc, tmp_path / "d")
    _, cols = study.read_rows(tmp_path / "d")
    bad = cols["controller.epsilon"] == 1e-5
    assert summary.status == "complete" and 0 < bad.sum() < 6 and summary.failed == bad.sum()
    assert (cols["error_type"][bad] == "DivergenceError").all()
    assert all(
        "diverged" in str(e) and not str(e).startswith("scenario #") for e in cols["error"][bad]
    )
    assert all(e is None for e in cols["error"][~bad])
    assert np.isnan(cols["position_rmse_x"][bad]).all()
    assert np.isfinite(cols["position_rmse_x"][~bad]).all()
    study.write_report(tmp_path / "d")
    res = json.loads((tmp_path / "d" / "report" / "report.json").read_text())
    c = res["controllers"]["proposed"]
    assert c["failed"] == bad.sum() and c["successes"] == 6 - bad.sum()
    assert res["worst"][0]["error"] is not None  # failures rank first


def test_the_rerun_command_reproduces_the_row(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from uamkit.cli import build_parser
    from uamkit.cli.scenario_args import scenario_from_args
    from uamkit.study.report import analyse

    study.run(s1(samples=2), tmp_path / "c")
    doc, cols = study.read_rows(tmp_path / "c")
    res = analyse(study.parse(doc["campaign"]), cols)
    assert len(res["worst"]) == 5
    for n, w in enumerate(res["worst"]):
        argv = shlex.split(w["command"])
        assert argv[:2] == ["uamkit", "run"]
        row = int(
            np.flatnonzero(
                (cols["sample"] == w["sample"]) & (cols["controller"] == w["controller"])
            )[0]
        )
        if n == 0:  # the whole command, as a user runs it
            out = tmp_path / "rerun"
            code, _, err = cli(capsys, *argv[1:], "--out", str(out))
            assert code == 0, err
            summary = json.loads((out / "summary.json").read_text())["summary"]
        else:  # the command's own parsing (uamkit run's scenario_from_args), then a run
            args = build_parser().parse_args(argv[1:])
            summary = uamkit.simulate(scenario_from_args(args)).summary()
        for axis, name in enumerate(["phi", "theta", "psi"]):
            assert summary["attitude_rmse"][axis] == cols[f"attitude_rmse_{name}"][row]
        assert summary["position_max"][2] == cols["position_max_z"][row]
        assert summary["thrust_rms"] == cols["thrust_rms"][row]


def test_resume_after_sigkill_finishes_without_duplicates(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    camp = tmp_path / "camp.toml"
    camp.write_text(
        "\n".join(
            [
                'name = "kill"',
                'scenario = "paper-attitude-s1"',
                'controllers = ["proposed", "pid"]',
                "samples = 24",
                "chunk_size = 2",
                "seed = 9",
                "[set]",
                "duration = 4.0",
                '[vary."payload.mass"]',
                'distribution = "uniform"',
                "low = 0.0",
                "high = 1.5",
            ]
        )
        + "\n"
    )
    out = tmp_path / "killed"
    proc = subprocess.Popen(
        [sys.executable, "-m", "uamkit.cli", "study", "run", str(camp), "--out", str(out)]
        + ["--workers", "1"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    deadline = time.monotonic() + 60
    done_at_kill = 0
    while time.monotonic() < deadline:
        doc = read_manifest(out)
        if doc is not None and len(doc["chunks"]) >= 2:
            os.kill(proc.pid, signal.SIGKILL)
            done_at_kill = len(doc["chunks"])
            break
        time.sleep(0.01)
    proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL, proc.stderr.read() if proc.stderr else ""
    doc = read_manifest(out)
    assert doc is not None and doc["status"] == "incomplete" and len(doc["chunks"]) < 12
    assert len(doc["chunks"]) >= done_at_kill
    # the report of an incomplete campaign covers its finished chunks and says so
    study.write_report(out)
    assert "**The campaign is incomplete" in (out / "report" / "report.md").read_text()
    # without --resume the folder is refused, naming what is in it
    code, _, err = cli(capsys, "study", "run", str(camp), "--out", str(out))
    assert code == 2 and "pass --resume" in err and err.count("\n") == 1
    code, stdout, err = cli(capsys, "study", "run", str(camp), "--out", str(out), "--resume")
    assert code == 0, err
    assert f"{len(doc['chunks'])} finished before" in stdout
    final = read_manifest(out)
    assert final is not None and final["status"] == "complete" and len(final["chunks"]) == 12
    _, cols = study.read_rows(out)
    pairs = list(zip(cols["sample"].tolist(), cols["controller"].tolist(), strict=True))
    assert len(pairs) == 48 and len(set(pairs)) == 48
    assert sorted(p.name for p in (out / "data").iterdir()) == [
        f"chunk-{i:05d}.parquet" for i in range(12)
    ]
    # the same bytes as an uninterrupted run
    study.run(camp, tmp_path / "whole")
    assert chunk_digests(out) == chunk_digests(tmp_path / "whole")
    # resuming a complete campaign runs nothing; new success criteria are recorded
    edited = study.load(camp).to_doc()
    edited["success"] = [{"metric": "thrust_rms", "max": 0.0}]
    again = study.run(edited, out, resume=True)
    assert (again.chunks_run, again.chunks_skipped) == (0, 12)
    assert chunk_digests(out) == chunk_digests(tmp_path / "whole")
    study.write_report(out)
    res = json.loads((out / "report" / "report.json").read_text())
    assert res["criteria"] == [{"metric": "thrust_rms", "max": 0.0}]
    assert res["controllers"]["pid"]["successes"] == 0
    # a different campaign is refused
    with pytest.raises(uamkit.UamkitError, match="holds a different campaign"):
        study.run(camp, out, resume=True, samples=25)


def test_local_and_dask_are_bit_identical(tmp_path: Path) -> None:
    from distributed import Client, LocalCluster

    doc = s1()
    study.run(doc, tmp_path / "local")
    with (
        LocalCluster(
            n_workers=2, threads_per_worker=1, processes=False, dashboard_address=":0"
        ) as cluster,
        Client(cluster) as client,
    ):
        s = study.run(doc, tmp_path / "dask", backend="dask", client=client)
    assert s.status == "complete"
    assert chunk_digests(tmp_path / "local") == chunk_digests(tmp_path / "dask")
    _, a = study.read_rows(tmp_path / "local")
    _, b = study.read_rows(tmp_path / "dask")
    for key in a:
        assert np.array_equal(a[key], b[key], equal_nan=a[key].dtype.kind == "f"), key


class KillOnce:
    """A worker plugin that kills its worker process when a chunk starts executing, once
    (the marker file is removed by the first worker that sees it)."""

    def __init__(self, marker: str) -> None:
        self.marker = marker

    def setup(self, worker: Any) -> None:
        pass

    def teardown(self, worker: Any) -> None:
        pass

    def transition(self, key: Any, start: str, finish: str, **kwargs: Any) -> None:
        if finish == "executing" and "-chunk-" in str(key):
            try:
                os.unlink(self.marker)
            except FileNotFoundError:
                return
            os._exit(1)


def test_a_dead_workers_chunk_is_retried(tmp_path: Path) -> None:
    from distributed import Client, LocalCluster, WorkerPlugin

    class Plugin(KillOnce, WorkerPlugin):
        pass

    doc = s1(samples=4)
    study.run(doc, tmp_path / "local")
    marker = tmp_path / "kill-me"
    marker.write_text("")
    with (
        LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0"
        ) as cluster,
        Client(cluster) as client,
    ):
        client.register_plugin(Plugin(str(marker)))
        s = study.run(doc, tmp_path / "dask", backend="dask", client=client)
    assert not marker.exists()  # a worker died mid-chunk
    assert s.status == "complete" and s.chunks_run == 2
    assert chunk_digests(tmp_path / "local") == chunk_digests(tmp_path / "dask")


@pytest.mark.parametrize(
    "argv, message",
    [
        (["study", "run", "nope", "--out", "X"], "unknown campaign 'nope' (shipped: gusty-wind"),
        (
            ["study", "run", "gusty-wind", "--out", "X", "--scheduler", "tcp://h:1"],
            "--scheduler needs --backend dask",
        ),
        (
            ["study", "run", "gusty-wind", "--out", "X", "--chunk-size", "0"],
            "--chunk-size must be an integer >= 1, got 0",
        ),
        (
            ["study", "run", "gusty-wind", "--out", "X", "--backend", "spark"],
            "invalid choice: 'spark'",
        ),
        (["study", "report", "missing-folder"], "campaign folder 'missing-folder' not found"),
    ],
)
def test_cli_bad_input_is_one_line_exit_2(
    argv: list[str],
    message: str,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.chdir(tmp_path)
    code, _, err = cli(capsys, *argv)
    assert code == 2 and err.startswith("uamkit: error: ") and message in err, err
    assert err.count("\n") == 1
    assert not (tmp_path / "X").exists()


def test_cli_bad_campaign_file_and_unreachable_scheduler(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text(
        'name = "b"\nscenario = "hover"\ncontrollers = ["proposed"]\nsamples = 2\n'
        '[vary."payload.mass"]\ndistribution = "normal"\nmean = 0.5\nstd = -1.0\n'
    )
    code, _, err = cli(capsys, "study", "run", str(bad), "--out", str(tmp_path / "o"))
    assert code == 2 and err == (
        "uamkit: error: invalid value for `vary.payload.mass.std`: -1.0 "
        "(expected a standard deviation >= 0)\n"
    )
    code, _, err = cli(
        capsys,
        "study",
        "run",
        "gusty-wind",
        "--out",
        str(tmp_path / "o"),
        "--backend",
        "dask",
        "--scheduler",
        "tcp://127.0.0.1:9",
        "--connect-timeout",
        "1",
        "--samples",
        "2",
    )
    assert (
        code == 2
        and err.startswith("uamkit: error: cannot reach the Dask scheduler at 'tcp://127.0.0.1:9'")
        and err.count("\n") == 1
    )
    assert not (tmp_path / "o").exists()  # nothing written
    (tmp_path / "foreign").mkdir()
    (tmp_path / "foreign" / "notes.txt").write_text("mine")
    code, _, err = cli(capsys, "study", "run", "gusty-wind", "--out", str(tmp_path / "foreign"))
    assert code == 2 and "holds files uamkit did not write (notes.txt)" in err
    assert (tmp_path / "foreign" / "notes.txt").read_text() == "mine"


def test_cli_run_report_and_list(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, stdout, _ = cli(capsys, "study", "list")
    assert code == 0 and stdout.startswith("gusty-wind") and "paper-s1-payload" in stdout
    out = tmp_path / "p"
    run = ["study", "run", "paper-s1-payload", "--out", str(out), "--samples", "4"]
    code, stdout, err = cli(capsys, *run, "--chunk-size", "2")
    assert code == 0, err
    assert "2 chunks run; 16 rows" in stdout and "status complete" in stdout
    code, stdout, err = cli(capsys, "study", "report", str(out), "--animate-worst")
    assert code == 0, err
    assert "proposed: success" in stdout and "pid: success" in stdout
    report = out / "report"
    assert {
        "report.md",
        "report.json",
        "metrics-box.png",
        "metrics-ecdf.png",
        "worst.gif",
        "manifest.json",
    } <= {p.name for p in report.iterdir()}
    assert "![worst.gif](worst.gif)" in (report / "report.md").read_text()
    # a second report replaces the first, and the campaign can still be resumed
    assert cli(capsys, "study", "report", str(out))[0] == 0
    assert not (report / "worst.gif").exists()
    assert cli(capsys, *run, "--chunk-size", "2", "--resume")[0] == 0


def test_readme_campaign_commands_parse() -> None:
    """The README's campaign commands (run by hand, too slow for CI) are valid CLI calls."""
    import re

    from uamkit.cli import build_parser

    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8")
    section = readme.split("## Campaigns", 1)[1].split("\n## ", 1)[0]
    block = re.findall(r"```bash\n(.*?)```", section, flags=re.S)[0]
    commands = []
    for line in block.splitlines():
        line = line.split("#", 1)[0].strip()
        if "uamkit study" in line and not line.startswith("diff"):
            argv = shlex.split(line[line.index("uamkit study") :])
            commands.append(build_parser().parse_args(argv[1:]))
    assert [c.study_command for c in commands] == ["run", "run", "run", "report"]
    assert commands[1].resume and commands[2].backend == "dask"
    assert {c.campaign for c in commands[:3]} == {"paper-s1-payload"}


def test_a_full_disk_keeps_the_finished_chunks(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import errno

    from uamkit.study import storage

    real = storage.write_atomic
    written: list[str] = []

    def full_after_two(path: str | Path, data: str | bytes) -> Path:
        if str(path).endswith(".parquet"):
            written.append(str(path))
            if len(written) == 2:
                raise OSError(errno.ENOSPC, "No space left on device", str(path))
        return real(path, data)

    camp = tmp_path / "c.toml"
    camp.write_text(
        'name = "disk"\nscenario = "hover"\ncontrollers = ["proposed"]\nsamples = 6\n'
        'chunk_size = 2\n[set]\nduration = 0.5\n[vary."payload.mass"]\n'
        'distribution = "uniform"\nlow = 0.0\nhigh = 1.0\n'
    )
    out = tmp_path / "o"
    monkeypatch.setattr(storage, "write_atomic", full_after_two)
    code, _, err = cli(capsys, "study", "run", str(camp), "--out", str(out))
    assert code == 1 and err == (
        "uamkit: error: writing the campaign failed: No space left on device; the finished "
        "chunks are kept (continue with --resume)\n"
    )
    doc = read_manifest(out)
    assert doc is not None and list(doc["chunks"]) == ["0"] and doc["status"] == "incomplete"
    assert sorted(p.name for p in (out / "data").iterdir()) == ["chunk-00000.parquet"]
    monkeypatch.setattr(storage, "write_atomic", real)
    code, stdout, err = cli(capsys, "study", "run", str(camp), "--out", str(out), "--resume")
    assert code == 0 and "2 chunks run, 1 finished before" in stdout, err
    study.run(camp, tmp_path / "whole")
    assert chunk_digests(out) == chunk_digests(tmp_path / "whole")
