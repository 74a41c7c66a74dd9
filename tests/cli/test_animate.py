"""Every CLI subcommand in-process (mutation testing, TESTING.md): that each option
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

from pathlib import Path

import pytest

import uamkit
from tests.cli.helpers import Recorder, _cli, _one_error_line, _small_files, raiser
from tests.helpers import _names, run_cli_cli_commands
from uamkit.cli import animate as cli_animate
from uamkit.cli.common import CliError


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
    code, out, err = run_cli_cli_commands(capsys, *argv)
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
    code, out, err = run_cli_cli_commands(capsys, *argv, "--out", str(gif))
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
    code, out, err = run_cli_cli_commands(capsys, "animate", str(run_dir), "--rerun", rrd)
    assert (code, out, err) == (0, "logged the run to somewhere.rrd\n", "")
    assert rec.calls[0][0][1] == rrd and len(rec.calls[0][0][0].t) == 21
    for exc in (OSError("a\nb"), RuntimeError("a b"), ConnectionError("a b")):
        monkeypatch.setattr(uamkit.viewer, "log_run", raiser(exc))
        code, out, err = run_cli_cli_commands(capsys, "animate", str(run_dir), "--rerun", rrd)
        assert (code, out, err) == (1, "", f"uamkit: error: --rerun {rrd}: a b\n")
    code, out, err = run_cli_cli_commands(capsys, "animate", str(run_dir), "--rerun", "x.txt")
    assert (code, out) == (2, "") and err.startswith("uamkit: error: --rerun") and "x.txt" in err


@pytest.mark.parametrize("size", ["800", "x450", "800x", "axb", "800x450x2", "-800x450"])
def test_animate_bad_size(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, size: str
) -> None:
    rec = fake_render(monkeypatch)
    code, out, err = run_cli_cli_commands(
        capsys, "animate", "hover", "--out", "a.gif", f"--size={size}"
    )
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
        code, out, err = run_cli_cli_commands(capsys, "animate", *argv)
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
        code, out, err = run_cli_cli_commands(capsys, "animate", str(run_dir), "--out", gif)
        assert (code, out, err) == (1, "", f"uamkit: error: rendering {gif} failed: disk full\n")


def test_animate_simulation_failure(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    fake_render(monkeypatch)
    monkeypatch.setattr(uamkit, "simulate", raiser(uamkit.DivergenceError("gone")))
    code, out, err = run_cli_cli_commands(
        capsys, "animate", "hover", "--out", str(tmp_path / "a.gif")
    )
    assert (code, out, err) == (1, "", "uamkit: error: simulation failed: gone\n")


def test_parse_size() -> None:
    assert cli_animate._parse_size("64x4096") == (64, 4096)
    with pytest.raises(CliError):
        cli_animate._parse_size("1x")


@pytest.mark.subprocess
def test_a_full_disk_during_animate_leaves_no_file(tmp_path: Path, old_run: Path) -> None:
    gif = tmp_path / "flight.gif"
    proc = _cli("animate", str(old_run), "--out", str(gif), "--fps", "5", preexec=_small_files())
    assert proc.returncode == 1, proc.stderr
    assert "File too large" in _one_error_line(proc.stderr)
    assert _names(tmp_path) == []
