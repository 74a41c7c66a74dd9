"""Animations (``uamkit.animate``, ``Result.animate``, ``uamkit animate``) and the rerun log.

The files are decoded with standard decoders (Pillow for GIF, imageio-ffmpeg's ffmpeg
reader for MP4): frame count from duration, fps and speed; frame size as requested. The
drawn arm tip is checked against the core's forward kinematics moved by the logged pose
through scipy's rotation (an independent quaternion path).

``uamkit.animate`` in detail: option and output checks (every message, at and one step
beyond each limit), frame timing, run folders, and the drawn geometry checked against
independent computations (scipy's quaternion rotation, the core's arm kinematics, the
logged columns), the legend, labels and panels, the GIF palette and the writers.
"""

from __future__ import annotations

import json
import math
import shutil
import sys
import warnings
from pathlib import Path
from typing import Any

import imageio_ffmpeg
import numpy as np
import pytest
from matplotlib.colors import to_rgb
from PIL import Image
from scipy.spatial.transform import Rotation

import uamkit
from tests.helpers import ARM_LENGTH
from uamkit import animate, geometry
from uamkit.animate import (
    AnimationError,
    FlightAnimation,
    Options,
    check_output,
    frame_rows,
    frame_times,
    load_run,
    n_frames,
    render,
    render_run,
)
from uamkit.cli import main

GRASP_DURATION = 6.0  # waypoints-grasp: the arm moves from 0 s, the payload is grasped at 5 s
T_GRASP = 5.0


@pytest.fixture(scope="module")
def grasp() -> uamkit.Result:
    return uamkit.simulate("waypoints-grasp", duration=GRASP_DURATION)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A run folder written by ``uamkit run … --out DIR``."""
    out = tmp_path_factory.mktemp("run") / "grasp"
    code = main(
        ["run", "waypoints-grasp", "--set", f"duration={GRASP_DURATION}", "--out", str(out)]
    )
    assert code == 0
    return out


@pytest.fixture
def no_simulation(monkeypatch: pytest.MonkeyPatch) -> None:
    """Any simulation fails the test (frames come from the log; bad input is caught first)."""

    def boom(*args: Any, **kwargs: Any) -> Any:
        raise AssertionError("a simulation ran")

    monkeypatch.setattr(uamkit, "simulate", boom)
    monkeypatch.setattr(uamkit._core, "simulate", boom)
    monkeypatch.setattr(uamkit, "run_batch", boom)


def world(result: uamkit.Result, k: int, p_body: np.ndarray) -> np.ndarray:
    """``x + R(q) p`` with scipy's rotation (quaternion order x, y, z, w)."""
    q = np.asarray(result.q[k])
    rot = Rotation.from_quat([q[1], q[2], q[3], q[0]])
    return np.asarray(result.x[k] + rot.apply(p_body))


def gif_frames(path: Path) -> tuple[tuple[int, int], list[int]]:
    """(size, per-frame durations in ms) of a GIF, decoded by Pillow."""
    with Image.open(path) as im:
        assert im.format == "GIF"
        durations = []
        for i in range(im.n_frames):
            im.seek(i)
            durations.append(int(im.info["duration"]))
        return im.size, durations


def mp4_frames(path: Path) -> tuple[dict[str, Any], list[np.ndarray]]:
    """(metadata, RGB frames) of an MP4, decoded by imageio-ffmpeg's ffmpeg reader."""
    reader = imageio_ffmpeg.read_frames(str(path))
    meta = dict(next(reader))
    w, h = meta["size"]
    frames = [np.frombuffer(f, dtype=np.uint8).reshape(h, w, 3) for f in reader]
    return meta, frames


def one_line_error(err: str) -> str:
    lines = err.strip("\n").splitlines()
    assert len(lines) == 1, err
    return lines[0]


# --- timing -------------------------------------------------------------------------


def test_frame_count_and_rows() -> None:
    assert n_frames(50.0, 10, 1.0) == 501
    assert n_frames(50.0, 5, 5.0) == 51
    assert n_frames(6.0, 4, 3.0) == 9
    assert n_frames(0.29, 100, 1.0) == 30  # 0.29 * 100 = 28.999999999999996
    assert n_frames(0.0, 10, 1.0) == 1
    t = np.round(np.arange(0, 101) * 0.01, 12)
    rows = frame_rows(t, np.array([0.0, 0.004, 0.006, 0.333, 1.0]))
    assert rows.tolist() == [0, 0, 1, 33, 100]


# --- GIF and MP4, decoded -------------------------------------------------------------


def test_gif_decodes_with_the_expected_frames(grasp: uamkit.Result, tmp_path: Path) -> None:
    path = grasp.animate(tmp_path / "flight.gif", fps=5, speed=2.0, size=(240, 160))
    size, durations = gif_frames(path)
    assert size == (240, 160)
    assert len(durations) == n_frames(GRASP_DURATION, 5, 2.0) == 16
    assert set(durations) == {200}
    with Image.open(path) as im:  # the content is the rendered frame (palette-quantised)
        im.seek(7)
        decoded = np.asarray(im.convert("RGB"), dtype=np.float64)
    anim = FlightAnimation(grasp, Options(fps=5, speed=2.0, size=(240, 160)))
    assert np.mean(np.abs(decoded - anim.frame_rgb(7))) < 3.0


def test_mp4_decodes_with_the_expected_frames(grasp: uamkit.Result, tmp_path: Path) -> None:
    opts = Options(fps=4, speed=3.0, size=(256, 144), camera="fixed")
    path = render(grasp, tmp_path / "flight.mp4", opts)
    meta, frames = mp4_frames(path)
    assert tuple(meta["size"]) == (256, 144)
    assert meta["fps"] == pytest.approx(4.0)
    assert len(frames) == n_frames(GRASP_DURATION, 4, 3.0) == 9
    anim = FlightAnimation(grasp, opts)
    for i in (0, 8):  # lossy H.264: close to the rendered frame, far from another one
        assert np.mean(np.abs(frames[i] - anim.frame_rgb(i).astype(np.float64))) < 6.0
    assert np.mean(np.abs(frames[0] - frames[8].astype(np.float64))) > 1.0


def test_time_window(grasp: uamkit.Result, tmp_path: Path) -> None:
    path = render(grasp, tmp_path / "w.gif", Options(fps=10, start=1.0, end=2.0, size=(120, 90)))
    assert len(gif_frames(path)[1]) == 11
    with pytest.raises(AnimationError, match=r"time window \[2, 9\] s must lie within"):
        FlightAnimation(grasp, Options(start=2.0, end=9.0))


# --- what is drawn ------------------------------------------------------------------


def test_arm_tip_and_payload_match_the_core_kinematics(grasp: uamkit.Result) -> None:
    anim = FlightAnimation(grasp, Options(fps=2, speed=1.0, size=(200, 150)))
    assert len(anim) == 13
    moved = []
    for i in range(len(anim)):
        anim.draw_frame(i)
        k = int(anim.rows[i])
        t = float(grasp.t[k])
        assert abs(t - anim.times[i]) < 1e-9  # frames at 0.5 s fall on 100 Hz log rows
        core = np.asarray(uamkit.arm_points(grasp.scenario, t))
        drawn = np.asarray(anim.arm_line.get_data_3d()).T + anim.origin
        assert drawn.shape == core.shape
        np.testing.assert_allclose(drawn, world(grasp, k, core), atol=1e-12)
        payload = np.asarray(anim.payload_marker.get_data_3d()).T + anim.origin
        if t >= T_GRASP:
            np.testing.assert_allclose(payload, drawn[-1:], atol=0)
        else:
            assert payload.size == 0
        moved.append(core[-1])
    # the arm moves relative to the body over the window (the tip is not a constant)
    assert np.ptp(np.asarray(moved), axis=0).max() > 0.02


def test_disturbance_arrows_errors_and_camera() -> None:
    r = uamkit.simulate("paper-attitude-s1", duration=6.0)  # the reference leaves the view
    anim = FlightAnimation(r, Options(fps=10, size=(200, 150), camera="follow", span=0.8))
    anim.draw_frame(7)
    k = int(anim.rows[7])
    x = np.asarray(r.x[k])
    for name, vec in (
        ("force", np.asarray(r.f_ext[k])),
        ("torque", world(r, k, np.asarray(r.tau_ext[k])) - x),
    ):
        segs = anim.arrow_segments[name]  # (shaft, barb, barb), world frame
        shaft = np.asarray(segs[0])
        np.testing.assert_allclose(shaft[0], x, atol=1e-12)
        d = shaft[1] - shaft[0]
        np.testing.assert_allclose(d / np.linalg.norm(d), vec / np.linalg.norm(vec), atol=1e-12)
        assert np.linalg.norm(d) == pytest.approx(0.45 * 0.8)  # constant disturbance = max
    t, ex = anim.pos_lines[0].get_data()
    assert np.asarray(t)[-1] == r.t[k]
    assert np.asarray(ex)[-1] == pytest.approx(r.x[k, 0] - r.x_ref[k, 0])
    # the following camera: body-centred scene, fixed ±span axes, the body at the centre
    np.testing.assert_array_equal(anim.origin, x)
    for lim in (anim.ax3d.get_xlim(), anim.ax3d.get_ylim(), anim.ax3d.get_zlim()):
        assert lim == pytest.approx((-0.8, 0.8))
    arm = np.asarray(anim.arm_line.get_data_3d()).T
    core = np.asarray(uamkit.arm_points(r.scenario, float(r.t[k])))
    np.testing.assert_allclose(arm + x, world(r, k, core), atol=1e-12)
    # the reference, clipped to the cube: exactly the logged points inside it, in order
    ref = np.asarray(anim.ref_line.get_data_3d()).T
    shown = ref[~np.isnan(ref[:, 0])] + x
    rel = np.asarray(r.x_ref) - x
    inside = np.all(np.abs(rel) <= 0.8, axis=1)
    assert 0 < inside.sum() < len(inside)
    np.testing.assert_allclose(shown, np.asarray(r.x_ref)[inside], atol=1e-12)


# --- run folders: from the log only -------------------------------------------------


def test_run_folder_round_trip_and_no_simulation(
    run_dir: Path, grasp: uamkit.Result, tmp_path: Path, no_simulation: None
) -> None:
    loaded = load_run(run_dir)
    for name in ("t", "x", "q", "x_ref", "euler", "euler_ref", "f_ext", "tau_ext", "mass"):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(grasp, name))
    assert loaded.controller == "proposed"
    path = render_run(run_dir, tmp_path / "run.gif", Options(fps=2, size=(100, 80)))
    assert len(gif_frames(path)[1]) == 13


def test_options_errors() -> None:
    cases = {
        Options(fps=0): "fps must be an integer in [1, 60] frames per second, got 0",
        Options(speed=0.0): "speed must be in (0, 1000] (1 = real time), got 0",
        Options(
            size=(10, 500)
        ): "size must be WIDTHxHEIGHT with each in [64, 4096] pixels, got 10x500",
        Options(camera="orbit"): "camera must be 'follow' or 'fixed', got 'orbit'",
    }
    for opts, message in cases.items():
        with pytest.raises(AnimationError) as info:
            opts.check()
        assert str(info.value) == message


# --- CLI ------------------------------------------------------------------------------


def test_cli_animates_a_run_folder(
    run_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], no_simulation: None
) -> None:
    out = tmp_path / "cli.gif"
    args = ["animate", str(run_dir), "--out", str(out), "--fps", "4", "--speed", "3"]
    code = main([*args, "--size", "160x120", "--camera", "fixed"])
    assert code == 0, capsys.readouterr().err
    assert f"wrote {out}" in capsys.readouterr().out
    size, durations = gif_frames(out)
    assert size == (160, 120) and len(durations) == 9


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (
            ["hover", "--out", "f.gif", "--fps", "0"],
            "--fps must be an integer in [1, 60] frames per second, got 0",
        ),
        (
            ["hover", "--out", "f.gif", "--speed", "-2"],
            "--speed must be in (0, 1000] (1 = real time), got -2",
        ),
        (
            ["hover", "--out", "f.gif", "--size", "big"],
            "--size must be WIDTHxHEIGHT with each in [64, 4096] pixels, got 'big'",
        ),
        (
            ["hover", "--out", "flight.avi"],
            "--out flight.avi: unsupported format '.avi' (accepted: .gif, .mp4)",
        ),
        (
            ["hover", "--out", "f.mp4", "--size", "641x480"],
            "--size 641x480: mp4 needs an even width and height (pixels)",
        ),
        (
            ["hover", "--out", "f.gif", "--fps", "60"],
            "--fps 60: a GIF plays at most 50 frames per second (its frame delays are whole "
            "centiseconds); write an .mp4",
        ),
        (["hover"], "animate needs --out FILE.gif|FILE.mp4 and/or --rerun FILE.rrd|viewer"),
        (
            ["hover", "--rerun", "out.txt"],
            "--rerun out.txt: expected a .rrd file, 'viewer' or a URL starting with "
            "rerun://, rerun+http://, rerun+https://",
        ),
        (
            ["no-such-scenario", "--out", "f.gif"],
            "unknown scenario 'no-such-scenario' (known: ",
        ),
    ],
)
def test_cli_bad_input_is_one_line_before_any_simulation(
    argv: list[str],
    message: str,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
    no_simulation: None,
) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["animate", *argv]) == 2
    line = one_line_error(capsys.readouterr().err)
    assert line.startswith(f"uamkit: error: {message}"), line
    assert not list(tmp_path.iterdir())


def test_cli_run_folder_errors(
    run_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], no_simulation: None
) -> None:
    missing = tmp_path / "runs" / "nope"
    assert main(["animate", str(missing), "--out", str(tmp_path / "f.gif")]) == 2
    assert one_line_error(capsys.readouterr().err) == (
        f"uamkit: error: run folder '{missing}' not found"
    )
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["animate", str(empty), "--out", str(tmp_path / "f.gif")]) == 2
    assert one_line_error(capsys.readouterr().err) == (
        f"uamkit: error: run folder '{empty}' has no log.csv "
        f"(write one with 'uamkit run SCENARIO --out {empty}')"
    )
    argv = ["animate", str(run_dir), "--controller", "pid", "--out", str(tmp_path / "f.gif")]
    assert main(argv) == 2
    assert one_line_error(capsys.readouterr().err) == (
        "uamkit: error: --controller and --set apply to a SCENARIO, not to the run "
        f"folder '{run_dir}'"
    )


def test_cli_animates_a_scenario_with_controller(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "s.mp4"
    argv = ["animate", "hover", "--controller", "pid", "--set", "duration=1.0", "--out", str(out)]
    assert main([*argv, "--fps", "5", "--size", "128x96"]) == 0, capsys.readouterr().err
    meta, frames = mp4_frames(out)
    assert tuple(meta["size"]) == (128, 96) and len(frames) == 6


# --- rerun ------------------------------------------------------------------------------


def test_rerun_log_to_file_reads_back(grasp: uamkit.Result, tmp_path: Path) -> None:
    rr = pytest.importorskip("rerun")
    from uamkit.viewer import log_run

    path = tmp_path / "run.rrd"
    assert log_run(grasp, path) == str(path)
    data = path.read_bytes()
    assert data[:3] == b"RRF" and len(data) > 10_000
    reader = getattr(getattr(rr, "chunk", None), "RrdReader", None)
    if reader is None:
        return  # this rerun-sdk cannot read files back; the magic and size must do
    rows: dict[str, int] = {}
    translations = []
    for chunk in reader(path).stream().to_chunks():
        rows[chunk.entity_path] = rows.get(chunk.entity_path, 0) + chunk.num_rows
        if chunk.entity_path == "/world/uam":
            batch = chunk.to_record_batch()
            for name in batch.schema.names:
                if name.endswith("translation"):
                    translations += batch.column(name).to_pylist()
    assert rows["/world/uam"] == len(grasp.t)
    assert rows["/world/uam/arm"] == len(range(0, len(grasp.t), 5))  # 20 Hz of 100 Hz
    assert rows["/errors/position/x"] == len(grasp.t)
    np.testing.assert_allclose(np.asarray(translations).reshape(-1, 3), grasp.x, rtol=1e-6)


def test_cli_rerun_file(run_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("rerun")
    out = tmp_path / "cli.rrd"
    assert main(["animate", str(run_dir), "--rerun", str(out)]) == 0, capsys.readouterr().err
    assert f"logged the run to {out}" in capsys.readouterr().out
    assert out.stat().st_size > 10_000


def test_cli_rerun_viewer_not_running_is_one_line(
    grasp: uamkit.Result, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    pytest.importorskip("rerun")
    import socket

    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    monkeypatch.setattr(uamkit, "simulate", lambda *a, **k: grasp)
    url = f"rerun+http://127.0.0.1:{port}/proxy"
    assert main(["animate", "hover", "--rerun", url]) == 1
    line = one_line_error(capsys.readouterr().err)
    assert line.startswith(
        f"uamkit: error: --rerun {url}: no rerun viewer at 127.0.0.1:{port} (start one with "
        "'rerun')"
    ), line


def test_bad_log_is_a_clear_error(tmp_path: Path, run_dir: Path) -> None:
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "scenario.toml").write_bytes((run_dir / "scenario.toml").read_bytes())
    (bad / "log.csv").write_text("t,x_0\n0.0,abc\n", encoding="utf-8")
    with pytest.raises(AnimationError, match=r"log.csv': not a uamkit log"):
        load_run(bad)
    (bad / "log.csv").write_text("t,x_x,x_y,x_z\n0.0,1.0,2.0,3.0\n", encoding="utf-8")
    with pytest.raises(AnimationError, match=r"column 'x_ref_x' missing"):
        load_run(bad)


def test_body_frame_has_the_rotor_geometry() -> None:
    sc = uamkit.load_scenario("hover").with_override(
        "plant.actuators", '{type = "rotors", arm_length = 0.3}'
    )
    r = uamkit.simulate(sc, duration=0.5)
    anim = FlightAnimation(r, Options(fps=2, size=(100, 80)))
    anim.draw_frame(1)
    k = int(anim.rows[1])
    for line in anim.body_lines:  # the two diagonals, centred on the body origin
        p = np.asarray(line.get_data_3d()).T
        assert np.linalg.norm(p[0] - p[1]) == pytest.approx(0.6, abs=1e-12)
        np.testing.assert_allclose(0.5 * (p[0] + p[1]), r.x[k], atol=1e-12)
        # in the body's x-y plane: perpendicular to the body z axis
        z_b = world(r, k, np.array([0.0, 0.0, 1.0])) - r.x[k]
        assert abs(np.dot(p[0] - p[1], z_b)) < 1e-12


# --- issue 28: a damaged log and too many frames are one line, exit 2 ----------------


def _damaged(run_dir: Path, tmp_path: Path, log: bytes) -> Path:
    folder = tmp_path / "damaged"
    folder.mkdir()
    (folder / "scenario.toml").write_bytes((run_dir / "scenario.toml").read_bytes())
    (folder / "log.csv").write_bytes(log)
    return folder


def test_cli_a_binary_log_is_one_line(
    run_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], no_simulation: None
) -> None:
    folder = _damaged(run_dir, tmp_path, bytes(range(256)) * 8)
    assert main(["animate", str(folder), "--out", str(tmp_path / "f.gif")]) == 2
    assert capsys.readouterr().err == (
        f"uamkit: error: '{folder / 'log.csv'}': not a uamkit log (not UTF-8 text)\n"
    )
    assert not (tmp_path / "f.gif").exists()


@pytest.mark.parametrize("cell", ["nan", "inf", "-inf"])
def test_cli_a_non_finite_cell_is_one_line(
    run_dir: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    no_simulation: None,
    cell: str,
) -> None:
    lines = (run_dir / "log.csv").read_text(encoding="utf-8").splitlines()
    cells = lines[3].split(",")
    cells[2] = cell  # x_y of the third row
    lines[3] = ",".join(cells)
    folder = _damaged(run_dir, tmp_path, ("\n".join(lines) + "\n").encode())
    assert main(["animate", str(folder), "--out", str(tmp_path / "f.gif")]) == 2
    assert capsys.readouterr().err == (
        f"uamkit: error: '{folder / 'log.csv'}': line 4, column 'x_y' is {float(cell)!r} "
        "(expected finite numbers, as uamkit run writes)\n"
    )


def test_cli_an_empty_log_warns_nothing(
    run_dir: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    no_simulation: None,
    recwarn: pytest.WarningsRecorder,
) -> None:
    header = (run_dir / "log.csv").read_text(encoding="utf-8").splitlines()[0]
    folder = _damaged(run_dir, tmp_path, (header + "\n").encode())
    assert main(["animate", str(folder), "--out", str(tmp_path / "f.gif")]) == 2
    n = len(header.split(","))
    assert capsys.readouterr().err == (
        f"uamkit: error: '{folder / 'log.csv'}': expected rows of {n} numbers, got none\n"
    )
    assert not recwarn.list


def test_cli_frames_are_bounded_before_allocation(
    run_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], no_simulation: None
) -> None:
    argv = ["animate", str(run_dir), "--out", str(tmp_path / "f.gif"), "--speed", "1e-9"]
    assert main(argv) == 2
    frames = n_frames(GRASP_DURATION, 10, 1e-9)
    assert frames > 10**9
    assert capsys.readouterr().err == (
        f"uamkit: error: speed 1e-09 at 10 fps over 6 s gives {frames} frames (expected at "
        "most 100000, the most frames of one animation: a larger speed, a lower fps or a "
        "shorter window)\n"
    )
    assert not (tmp_path / "f.gif").exists()
    # the bound itself: 100000 frames are accepted (nothing is rendered here)
    speed = GRASP_DURATION * 10 / (100_000 - 1)
    assert n_frames(GRASP_DURATION, 10, speed) == 100_000


T_GRASP_ANIMATE = 0.4
F_EXT = np.array([0.5, 0.3, -0.2])  # waypoints-grasp's constant force, N (world)
TAU_EXT = np.array([0.25, 0.25, 0.1])  # the constant torque set below, N·m (body)


def _rich_scenario() -> uamkit.Scenario:
    """A short flight with everything drawn: a moving arm, a grasp at 0.4 s, a force and
    a torque, rotors of half-diagonal 0.3 m."""
    return uamkit.load_scenario("waypoints-grasp").with_overrides(
        "proposed",
        [
            ("payload.t_grasp", str(T_GRASP_ANIMATE)),
            ("disturbance.torque", '{type = "constant", value = [0.25, 0.25, 0.1]}'),
            ("plant.actuators", f'{{type = "rotors", arm_length = {ARM_LENGTH}}}'),
            ("duration", "1.0"),
        ],
    )


@pytest.fixture(scope="module")
def rich() -> uamkit.Result:
    return uamkit.simulate(_rich_scenario())


@pytest.fixture(scope="module")
def hover() -> uamkit.Result:
    """No disturbance, no payload, ideal actuators, a fixed arm: 0.5 s, 51 rows."""
    return uamkit.simulate("hover", duration=0.5)


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A run folder as ``uamkit run hover --out DIR`` writes it (the files an animation
    reads; ``test_animate`` checks the real command's folder)."""
    out = tmp_path_factory.mktemp("runs") / "hover"
    out.mkdir()
    r = uamkit.simulate("hover", duration=0.3)
    r.to_csv(out / "log.csv")
    (out / "scenario.toml").write_text(r.scenario.to_toml(), encoding="utf-8")
    doc = {"scenario": "hover", "controller": r.controller, "summary": _jsonable(r.summary())}
    (out / "summary.json").write_text(json.dumps(doc), encoding="utf-8")
    return out


def _jsonable(summary: dict[str, Any]) -> dict[str, Any]:
    def value(v: Any) -> Any:
        if isinstance(v, (list, tuple, np.ndarray)):
            return [value(x) for x in v]
        return None if isinstance(v, float) and not math.isfinite(v) else v

    return {k: value(v) for k, v in summary.items()}


FLOAT_FPS: Any = 2.0  # not an int


def rotation(result: uamkit.Result, k: int) -> Rotation:
    q = np.asarray(result.q[k])
    return Rotation.from_quat([q[1], q[2], q[3], q[0]])  # scipy: x, y, z, w


def world_animate(result: uamkit.Result, k: int, p_body: np.ndarray) -> np.ndarray:
    return np.asarray(result.x[k] + rotation(result, k).apply(p_body))


def data3d(line: Any) -> np.ndarray:
    out: np.ndarray = np.asarray(line.get_data_3d(), dtype=np.float64).T
    return out


def message(exc: pytest.ExceptionInfo[BaseException]) -> str:
    return str(exc.value)


# --- Options.check --------------------------------------------------------------------


SIZE = "size must be WIDTHxHEIGHT with each in [64, 4096] pixels, got "
GIF_FPS = (
    " a GIF plays at most 50 frames per second (its frame delays are whole centiseconds);"
    " write an .mp4"
)
EVEN = "mp4 needs an even width and height (pixels)"
FORMAT = "(accepted: .gif, .mp4)"


@pytest.mark.parametrize(
    ("opts", "expected"),
    [
        (Options(fps=61), "fps must be an integer in [1, 60] frames per second, got 61"),
        (Options(fps=0), "fps must be an integer in [1, 60] frames per second, got 0"),
        (Options(fps=True), "fps must be an integer in [1, 60] frames per second, got True"),
        (Options(fps=FLOAT_FPS), "fps must be an integer in [1, 60] frames per second, got 2.0"),
        (Options(speed=1000.5), "speed must be in (0, 1000] (1 = real time), got 1000.5"),
        (Options(speed=-0.5), "speed must be in (0, 1000] (1 = real time), got -0.5"),
        (Options(speed=math.inf), "speed must be in (0, 1000] (1 = real time), got inf"),
        (Options(speed=math.nan), "speed must be in (0, 1000] (1 = real time), got nan"),
        (Options(size=(63, 64)), SIZE + "63x64"),
        (Options(size=(64, 63)), SIZE + "64x63"),
        (Options(size=(4097, 64)), SIZE + "4097x64"),
        (Options(size=(64, 4097)), SIZE + "64x4097"),
        (Options(camera="Fixed"), "camera must be 'follow' or 'fixed', got 'Fixed'"),
        (Options(span=0.0), "span must be > 0 m, got 0"),
        (Options(span=-1.5), "span must be > 0 m, got -1.5"),
        (Options(span=math.inf), "span must be > 0 m, got inf"),
        (Options(span=math.nan), "span must be > 0 m, got nan"),
    ],
)  # fmt: skip
def test_options_messages(opts: Options, expected: str) -> None:
    with pytest.raises(AnimationError) as info:
        opts.check()
    assert message(info) == expected
    with pytest.raises(AnimationError) as info:
        opts.check("--")
    assert message(info) == f"--{expected}"


def test_options_limits_are_accepted() -> None:
    for opts in (
        Options(),
        Options(fps=1, speed=1000.0, size=(64, 4096)),
        Options(fps=60, speed=1e-6, size=(4096, 64), camera="follow", span=1e-6),
    ):
        opts.check()
    assert Options() == Options(10, 1.0, (800, 450), "fixed", 0.75, None, None)
    assert issubclass(AnimationError, ValueError)


# --- timing ---------------------------------------------------------------------------


def test_frame_count_times_and_nearest_rows() -> None:
    # duration · fps / speed within 1e-9 of a whole number counts that frame
    assert n_frames(2.9999999995, 1, 1.0) == 4
    assert n_frames(2.999999, 1, 1.0) == 3
    assert n_frames(1.0, 3, 0.5) == 7
    np.testing.assert_allclose(frame_times(2.0, 1.0, 4, 2.0), [2.0, 2.5, 3.0], rtol=0, atol=1e-15)
    np.testing.assert_allclose(
        frame_times(-1.0, 0.3, 10, 1.0), [-1.0, -0.9, -0.8, -0.7], atol=1e-15
    )
    assert frame_times(0.0, 0.0, 10, 1.0).tolist() == [0.0]
    t = np.array([0.0, 1.0, 2.0, 4.0])
    times = np.array([-1.0, 0.5, 0.5000001, 1.5, 2.9, 3.0, 3.1, 9.0, 4.0])
    assert frame_rows(t, times).tolist() == [0, 0, 1, 1, 2, 2, 3, 3, 3]


# --- check_output ---------------------------------------------------------------------


def test_check_output_formats_and_messages() -> None:
    assert check_output("a/flight.GIF") == ".gif"
    assert check_output(Path("b") / "x.Mp4", (640, 480), fps=60) == ".mp4"
    assert check_output("odd.gif", (641, 481), fps=50) == ".gif"
    assert check_output("odd.mp4", None, fps=None) == ".mp4"
    cases: list[tuple[Any, Any, str]] = [
        (("f.avi",), {}, f"output f.avi: unsupported format '.avi' {FORMAT}"),
        (("noext",), {}, f"output noext: unsupported format '(none)' {FORMAT}"),
        (("x.png",), {"field": "--out"}, f"--out x.png: unsupported format '.png' {FORMAT}"),
        (("f.mp4", (641, 480)), {}, f"size 641x480: {EVEN}"),
        (("f.mp4", (640, 481)), {"size_field": "--size"}, f"--size 640x481: {EVEN}"),
        (("f.gif",), {"fps": 51}, f"fps 51:{GIF_FPS}"),
        (("f.gif", (64, 64)), {"fps": 60, "fps_field": "--fps"}, f"--fps 60:{GIF_FPS}"),
    ]  # fmt: skip
    for args, kwargs, expected in cases:
        with pytest.raises(AnimationError) as info:
            check_output(*args, **kwargs)
        assert message(info) == expected


# --- run folders ----------------------------------------------------------------------


def test_load_run_reads_summary_and_controller(run_folder: Path, tmp_path: Path) -> None:
    doc = json.loads((run_folder / "summary.json").read_text(encoding="utf-8"))
    loaded = load_run(run_folder)
    assert loaded.summary() == doc["summary"] and loaded.summary()
    assert loaded.controller == doc["controller"] == "proposed"
    assert loaded.scenario.name == "hover" and len(loaded) == 31
    assert loaded.inner_t.shape == (0,) and loaded.inner_input.shape == (0, 4)
    assert loaded.inner_saturated.shape == (0,)
    assert loaded.t.flags["C_CONTIGUOUS"] and loaded.x.flags["C_CONTIGUOUS"]
    copy = tmp_path / "copy"
    shutil.copytree(run_folder, copy)
    doc["controller"] = "my-wrapper"
    (copy / "summary.json").write_text(json.dumps(doc), encoding="utf-8")
    assert load_run(copy).controller == "my-wrapper"
    (copy / "summary.json").write_text(json.dumps({"controller": None}), encoding="utf-8")
    assert load_run(copy).controller == "proposed" and load_run(copy).summary() == {}
    (copy / "summary.json").unlink()
    without = load_run(copy)
    assert without.summary() == {} and without.controller == "proposed"
    np.testing.assert_array_equal(without.q, loaded.q)


def test_load_run_messages(run_folder: Path, tmp_path: Path) -> None:
    f = tmp_path / "f"
    a_file = tmp_path / "file.txt"
    a_file.write_text("x")
    with pytest.raises(AnimationError) as info:
        load_run(a_file)
    assert message(info) == f"run folder '{a_file}' not found"
    f.mkdir()
    (f / "log.csv").write_bytes((run_folder / "log.csv").read_bytes())
    with pytest.raises(AnimationError) as info:
        load_run(f)
    assert message(info) == (
        f"run folder '{f}' has no scenario.toml (write one with 'uamkit run SCENARIO --out {f}')"
    )
    (f / "scenario.toml").write_text("duration = -1.0\n[rates\n", encoding="utf-8")
    with pytest.raises(AnimationError) as info:
        load_run(f)
    with pytest.raises(uamkit.UamkitError) as core:
        uamkit.Scenario.from_path(f / "scenario.toml")
    assert message(info) == f"'{f / 'scenario.toml'}': {' '.join(str(core.value).split())}"
    (f / "scenario.toml").write_bytes((run_folder / "scenario.toml").read_bytes())
    log = f / "log.csv"
    header = (run_folder / "log.csv").read_text(encoding="utf-8").splitlines()[0]
    n = len(header.split(","))
    log.write_text(header + "\n", encoding="utf-8")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # an empty log: no numpy warning, one error
        with pytest.raises(AnimationError) as info:
            load_run(f)
    assert message(info) == f"'{log}': expected rows of {n} numbers, got none"
    log.write_text("t,x_x,x_y\n0.0,1.0\n", encoding="utf-8")
    with pytest.raises(AnimationError) as info:
        load_run(f)
    assert message(info) == f"'{log}': expected rows of 3 numbers, got 2"
    log.write_text("t,x_x\n0.0,abc\n", encoding="utf-8")
    with pytest.raises(AnimationError) as info:
        load_run(f)
    text = message(info)
    assert text.startswith(f"'{log}': not a uamkit log (") and text.endswith(")"), text
    assert "\n" not in text and "abc" in text
    log.write_text("t,x_x,x_y,x_z,q_w\n0,1,2,3,1\n", encoding="utf-8")
    with pytest.raises(AnimationError) as info:
        load_run(f)
    assert message(info) == f"'{log}': column 'x_ref_x' missing"


# --- geometry helpers -----------------------------------------------------------------


def test_rotor_arm_length_and_base_mass(rich: uamkit.Result) -> None:
    assert geometry.rotor_arm_length(rich.scenario) == ARM_LENGTH
    hover = uamkit.load_scenario("hover")
    assert geometry.rotor_arm_length(hover) == 0.225  # ideal actuators
    no_length = hover.with_override("plant.actuators", '{type = "rotors"}')
    assert geometry.rotor_arm_length(no_length) == 0.225  # the rotor model's default
    # body 1.68 kg + links 0.05 + 0.08 + 0.09 kg, without the 0.5 kg payload
    assert geometry.base_mass(rich.scenario) == pytest.approx(1.9, abs=1e-12)
    assert float(rich.mass[0]) == pytest.approx(1.9) and float(rich.mass[-1]) == pytest.approx(2.4)


def test_wrap_to_minus_pi_pi() -> None:
    a = np.array([0.0, math.pi, -math.pi, 1.5 * math.pi, -1.5 * math.pi, 7.0, -0.25])
    expected = np.array(
        [0.0, -math.pi, -math.pi, -0.5 * math.pi, 0.5 * math.pi, 7.0 - 2 * math.pi, -0.25]
    )
    np.testing.assert_allclose(geometry.wrap(a), expected, atol=1e-12)


def test_arrow_segments_shaft_and_barbs() -> None:
    base = np.array([1.0, 2.0, 3.0])
    assert geometry.arrow_segments(base, np.zeros(3)) == []
    assert geometry.arrow_segments(base, np.array([1e-13, 0.0, 0.0])) == []
    for vec in (np.array([3.0, 0.0, 4.0]), np.array([0.0, 0.0, -2.0]), np.array([0.0, 1e-7, 2.0])):
        segs = geometry.arrow_segments(base, vec)
        assert len(segs) == 3
        n = float(np.linalg.norm(vec))
        u = vec / n
        tip = base + vec
        np.testing.assert_allclose(segs[0], [base, tip], atol=1e-12)
        barbs = [s[1] for s in segs[1:]]
        for s in segs[1:]:
            np.testing.assert_allclose(s[0], tip, atol=1e-12)
        for b in barbs:
            back = tip - b  # a quarter of the length back along u, an eighth to each side
            assert float(np.dot(back, u)) == pytest.approx(0.25 * n, abs=1e-12)
            side = back - np.dot(back, u) * u
            assert float(np.linalg.norm(side)) == pytest.approx(0.125 * n, abs=1e-12)
        np.testing.assert_allclose(barbs[0] + barbs[1], 2.0 * (tip - 0.25 * n * u), atol=1e-12)
    # a vertical arrow: the barbs spread along ±y (u × x̂)
    segs = geometry.arrow_segments(base, np.array([0.0, 0.0, 2.0]))
    np.testing.assert_allclose(segs[1][1], base + [0.0, 0.25, 1.5], atol=1e-12)
    np.testing.assert_allclose(segs[2][1], base + [0.0, -0.25, 1.5], atol=1e-12)
    # a horizontal one along x: along ∓y (u × ẑ = -ŷ)
    segs = geometry.arrow_segments(np.zeros(3), np.array([4.0, 0.0, 0.0]))
    np.testing.assert_allclose(segs[1][1], [3.0, -0.5, 0.0], atol=1e-12)
    np.testing.assert_allclose(segs[2][1], [3.0, 0.5, 0.0], atol=1e-12)


# --- the animation: window, timing, text ----------------------------------------------


def test_time_window_messages_and_limits(hover: uamkit.Result) -> None:
    for start, end in ((-0.1, None), (None, 0.6), (0.3, 0.3), (0.4, 0.2), (0.5, 0.5)):
        opts = Options(start=start, end=end, size=(64, 64))
        t0 = 0.0 if start is None else start
        t1 = 0.5 if end is None else end
        with pytest.raises(AnimationError) as info:
            FlightAnimation(hover, opts)
        assert message(info) == (
            f"time window [{t0:g}, {t1:g}] s must lie within the log [0, 0.5] s with start < end"
        )
    one = FlightAnimation(hover, Options(start=0.0, end=0.0, size=(64, 64)))
    assert len(one) == 1 and one.rows.tolist() == [0]
    edge = FlightAnimation(hover, Options(start=0.1, end=0.5 + 1e-10, size=(64, 64)))
    assert len(edge) == 5 and edge.rows.tolist() == [10, 20, 30, 40, 50]
    win = FlightAnimation(hover, Options(fps=10, speed=0.13, start=0.203, end=0.25, size=(64, 64)))
    np.testing.assert_allclose(win.times, [0.203, 0.216, 0.229, 0.242], atol=1e-12)
    assert win.rows.tolist() == [20, 22, 23, 24]  # the nearest log rows
    with pytest.raises(AnimationError, match="^fps must be"):
        FlightAnimation(hover, Options(fps=0))
    with pytest.raises(AnimationError) as info:
        FlightAnimation(hover.__class__({**_columns(hover), "t": np.zeros(0)}, hover.scenario, "x"))
    assert message(info) == "the run has no log rows"


def _columns(r: uamkit.Result) -> dict[str, Any]:
    names = (*uamkit.Result.COLUMNS, "inner_t", "inner_input", "inner_saturated")
    return {"summary": r.summary(), **{n: getattr(r, n) for n in names}}


@pytest.mark.parametrize(
    ("fps", "speed", "i", "text"),
    [
        (10, 1.0, 3, "t = 0.3 s  (real time)"),
        (20, 1.0, 3, "t = 0.15 s  (real time)"),
        (4, 0.1, 3, "t = 0.08 s  (×0.1)"),  # step 0.025 s: 2 decimals
        (50, 0.05, 7, "t = 0.007 s  (×0.05)"),
        (1, 2.0, 0, "t = 0.0 s  (×2)"),
        (2, 1.0, 1, "t = 0.5 s  (real time)"),
        (8, 1.0, 1, "t = 0.1 s  (real time)"),  # step 0.125 s: 1 decimal
        (1, 0.5, 1, "t = 0.5 s  (×0.5)"),
    ],
)
def test_time_text(hover: uamkit.Result, fps: int, speed: float, i: int, text: str) -> None:
    anim = FlightAnimation(hover, Options(fps=fps, speed=speed, size=(64, 64)))
    anim.draw_frame(i)
    assert anim.time_text.get_text() == text


def test_time_text_of_the_following_camera(rich: uamkit.Result) -> None:
    anim = FlightAnimation(rich, Options(fps=10, size=(64, 64), camera="follow"))
    anim.draw_frame(6)
    x = rich.x[60]
    assert anim.time_text.get_text() == (
        f"t = 0.6 s  (real time)\nbody at ({x[0]:.2f}, {x[1]:.2f}, {x[2]:.2f}) m"
    )


# --- the animation: geometry ----------------------------------------------------------


def test_fixed_camera_frames_the_whole_window(rich: uamkit.Result) -> None:
    anim = FlightAnimation(rich, Options(fps=10, start=0.2, end=0.8, size=(64, 64)))
    rows = slice(20, 81)
    pts = np.vstack([rich.x_ref[rows], rich.x[rows]])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    half = 0.5 * float(np.max(hi - lo)) + 0.6
    centre = 0.5 * (lo + hi)
    for lim, c in zip(
        (anim.ax3d.get_xlim(), anim.ax3d.get_ylim(), anim.ax3d.get_zlim()), centre, strict=True
    ):
        assert lim == pytest.approx((c - half, c + half), abs=1e-12)
    assert anim._half == pytest.approx(half, abs=1e-12)
    aspect = np.asarray(anim.ax3d.get_box_aspect())
    np.testing.assert_allclose(aspect / aspect[0], [1.0, 1.0, 1.0])  # a cube: not distorted
    anim.draw_frame(3)
    np.testing.assert_array_equal(anim.origin, np.zeros(3))
    np.testing.assert_array_equal(data3d(anim.trail), rich.x[20:51])
    np.testing.assert_array_equal(data3d(anim.ref_line), rich.x_ref)  # static, never clipped
    labels = (anim.ax3d.get_xlabel(), anim.ax3d.get_ylabel(), anim.ax3d.get_zlabel())
    assert labels == ("x (m)", "y (m)", "z (m)")


def test_following_camera_trail_and_labels(rich: uamkit.Result) -> None:
    span = 0.05  # smaller than the flight: the trail is cut to the cube
    anim = FlightAnimation(rich, Options(fps=10, size=(64, 64), camera="follow", span=span))
    labels = (anim.ax3d.get_xlabel(), anim.ax3d.get_ylabel(), anim.ax3d.get_zlabel())
    assert labels == ("x − body (m)", "y − body (m)", "z − body (m)")
    anim.draw_frame(10)
    x = rich.x[100]
    np.testing.assert_array_equal(anim.origin, x)
    trail = data3d(anim.trail)
    rel = rich.x[:101] - x
    inside = np.all(np.abs(rel) <= span, axis=1)
    assert 0 < inside.sum() < 101
    shown = trail[~np.isnan(trail[:, 0])]
    np.testing.assert_allclose(shown, rel[inside], atol=1e-15)
    for lim in (anim.ax3d.get_xlim(), anim.ax3d.get_ylim(), anim.ax3d.get_zlim()):
        assert lim == pytest.approx((-span, span))


def test_inside_breaks_the_polyline_where_points_are_left_out(hover: uamkit.Result) -> None:
    anim = FlightAnimation(hover, Options(size=(64, 64), camera="follow", span=1.0))
    pts = np.array(
        [[0.0, 0, 0], [2.0, 0, 0], [0.5, 0, 0], [1.0, 0, 0], [0, -1.5, 0], [0, 0, 3], [0, 0, -1.0]]
    )
    out = anim._inside(pts)
    expected = [[0.0, 0, 0], [np.nan] * 3, [0.5, 0, 0], [1.0, 0, 0], [np.nan] * 3, [0, 0, -1.0]]
    np.testing.assert_array_equal(out, np.array(expected))
    assert anim._inside(np.array([[2.0, 0, 0], [0, 3.0, 0]])).shape == (0, 3)
    np.testing.assert_array_equal(anim._inside(pts[2:4]), pts[2:4])


def test_body_rotors_and_arm_follow_the_logged_pose(rich: uamkit.Result) -> None:
    anim = FlightAnimation(rich, Options(fps=5, size=(64, 64)))
    assert len(anim) == 6
    d = ARM_LENGTH / math.sqrt(2.0)
    corners = np.array([[d, d, 0.0], [-d, -d, 0.0], [d, -d, 0.0], [-d, d, 0.0]])
    for i in (1, 4):
        anim.draw_frame(i)
        k = int(anim.rows[i])
        assert k == 20 * i
        w = np.array([world_animate(rich, k, c) for c in corners])
        np.testing.assert_allclose(data3d(anim.body_lines[0]), w[0:2], atol=1e-12)
        np.testing.assert_allclose(data3d(anim.body_lines[1]), w[2:4], atol=1e-12)
        z_b = rotation(rich, k).apply([0.0, 0.0, 1.0])
        for line, c in zip(anim.rotor_lines, w, strict=True):
            p = data3d(line)
            assert p.shape == (17, 3)
            np.testing.assert_allclose(p[0], p[-1], atol=1e-12)  # closed
            np.testing.assert_allclose(np.linalg.norm(p - c, axis=1), 0.45 * ARM_LENGTH, atol=1e-12)
            np.testing.assert_allclose((p - c) @ z_b, 0.0, atol=1e-12)  # in the rotor plane
            np.testing.assert_allclose(p[0], c + rotation(rich, k).apply([0.135, 0, 0]), atol=1e-12)
        core = np.asarray(uamkit.arm_points(rich.scenario, float(rich.t[k])))
        np.testing.assert_allclose(anim.arm_world(k), world_animate(rich, k, core), atol=1e-12)
        np.testing.assert_allclose(data3d(anim.arm_line), world_animate(rich, k, core), atol=1e-12)


def test_payload_is_drawn_from_the_grasp_on(rich: uamkit.Result) -> None:
    anim = FlightAnimation(rich, Options(fps=50, size=(64, 64)))
    assert anim._held.tolist() == [float(t) >= T_GRASP_ANIMATE - 1e-9 for t in rich.t]
    for i in (19, 20, 21):  # rows 38, 40, 42
        anim.draw_frame(i)
        k = int(anim.rows[i])
        payload = data3d(anim.payload_marker)
        if k >= 40:
            np.testing.assert_array_equal(payload, data3d(anim.arm_line)[-1:])
        else:
            assert payload.shape == (0, 3)
    hover = uamkit.simulate("hover", duration=0.1)
    assert not FlightAnimation(hover, Options(size=(64, 64)))._held.any()


@pytest.mark.parametrize("camera", ["fixed", "follow"])
def test_disturbance_arrows_are_scaled_to_the_largest(rich: uamkit.Result, camera: str) -> None:
    anim = FlightAnimation(rich, Options(fps=5, size=(64, 64), camera=camera, span=0.6))
    reach = 0.45 * anim._half
    f_max = float(np.max(np.linalg.norm(rich.f_ext, axis=1)))
    tau_max = float(np.max(np.linalg.norm(rich.tau_ext, axis=1)))
    assert f_max == pytest.approx(np.linalg.norm(F_EXT)) and tau_max == pytest.approx(
        np.linalg.norm(TAU_EXT)
    )
    anim.draw_frame(3)
    k = int(anim.rows[3])
    x = rich.x[k]
    tau_w = rotation(rich, k).apply(rich.tau_ext[k])
    for name, vec, top in (("force", rich.f_ext[k], f_max), ("torque", tau_w, tau_max)):
        segs = anim.arrow_segments[name]
        expected = geometry.arrow_segments(x, np.asarray(vec) * (reach / top))
        assert len(segs) == 3
        for s, e in zip(segs, expected, strict=True):
            np.testing.assert_allclose(s, e, atol=1e-12)
        np.testing.assert_allclose(segs[0][0], x, atol=1e-12)
        assert float(np.linalg.norm(segs[0][1] - segs[0][0])) == pytest.approx(
            reach * float(np.linalg.norm(vec)) / top, rel=1e-12
        )
        drawn = np.asarray(anim.arrows[name]._segments3d)  # scene coordinates
        np.testing.assert_allclose(drawn, np.asarray(segs) - anim.origin, atol=1e-12)


def test_no_disturbance_no_arrows_and_labels(hover: uamkit.Result) -> None:
    anim = FlightAnimation(hover, Options(size=(64, 64)))
    anim.draw_frame(2)
    assert anim.arrow_segments == {"force": [], "torque": []}
    assert anim._f_scale == 0.0 and anim._tau_scale == 0.0
    assert [t.get_text() for t in anim.figure.legends[0].texts] == [
        "reference",
        "flown",
        "arm",
        "payload",
    ]
    assert anim.ax3d.texts[0].get_text() == "hover — Proposed"


def test_legend_title_and_panels(rich: uamkit.Result) -> None:
    anim = FlightAnimation(rich, Options(fps=10, start=0.1, end=0.9, size=(64, 64)))
    f_max = float(np.linalg.norm(F_EXT))
    tau_max = float(np.linalg.norm(TAU_EXT))
    assert [t.get_text() for t in anim.figure.legends[0].texts] == [
        "reference",
        "flown",
        "arm",
        "payload",
        f"f_ext ≤ {f_max:.3g} N",
        f"τ_ext ≤ {tau_max:.3g} N·m",
    ]
    assert f"{f_max:.3g}" == "0.616"
    assert anim.ax3d.texts[0].get_text() == "waypoints-grasp — Proposed"
    pos_ax: Any = anim.pos_lines[0].axes
    att_ax: Any = anim.att_lines[0].axes
    assert pos_ax.get_title() == "position error (m)"
    assert att_ax.get_title() == "attitude error (rad)"
    rows = slice(10, 91)
    pos_err = rich.x - rich.x_ref
    att_err = (rich.euler - rich.euler_ref + math.pi) % (2 * math.pi) - math.pi
    for ax, err, names in ((pos_ax, pos_err, "xyz"), (att_ax, att_err, "φθψ")):
        assert ax.get_xlabel() == "t (s)"
        assert ax.get_xlim() == pytest.approx((0.1, 0.9))
        m = 1.1 * float(np.max(np.abs(err[rows])))
        assert ax.get_ylim() == pytest.approx((-m, m), rel=1e-12)
        assert [t.get_text() for t in ax.get_legend().get_texts()] == list(names)
    anim.draw_frame(4)  # row 50
    for lines, err in ((anim.pos_lines, pos_err), (anim.att_lines, att_err)):
        for j, line in enumerate(lines):
            t, e = (np.asarray(a) for a in line.get_data())
            np.testing.assert_array_equal(t, rich.t[10:51])
            np.testing.assert_allclose(e, err[10:51, j], atol=1e-15)


def test_zero_error_panel_and_single_frame_limits(hover: uamkit.Result) -> None:
    anim = FlightAnimation(hover, Options(start=0.0, end=0.0, size=(64, 64)))
    att_ax: Any = anim.att_lines[0].axes
    assert np.all(hover.euler == hover.euler_ref)
    assert att_ax.get_ylim() == pytest.approx((-1e-3, 1e-3))
    assert att_ax.get_xlim() == pytest.approx((0.0, 1.0))
    controller = uamkit.simulate("hover", "pid", duration=0.1)
    titled = FlightAnimation(controller, Options(size=(64, 64)))
    assert titled.ax3d.texts[0].get_text() == "hover — pid"


def test_frame_pixels_and_animated_artists(rich: uamkit.Result) -> None:
    fixed = FlightAnimation(rich, Options(fps=2, size=(123, 97)))
    a = fixed.frame_rgb(0)
    b = fixed.frame_rgb(2)
    assert a.shape == (97, 123, 3) and a.dtype == np.uint8
    assert np.any(a != b)
    assert not fixed.ref_line.get_animated()  # the fixed camera draws it in the background
    for artist in (fixed.trail, *fixed.body_lines, *fixed.rotor_lines, fixed.arm_line):
        assert artist.get_animated()
    assert fixed.payload_marker.get_animated() and fixed.time_text.get_animated()
    assert all(a.get_animated() for a in (*fixed.pos_lines, *fixed.att_lines))
    assert all(c.get_animated() for c in fixed.arrows.values())
    # a frame is the full drawing of the same frame (blitting = the background + artists)
    fresh = FlightAnimation(rich, Options(fps=2, size=(123, 97)))
    fresh.draw_frame(2)
    fresh.figure.canvas.draw()
    full = np.asarray(fresh.figure.canvas.buffer_rgba())[..., :3]  # type: ignore[attr-defined]
    assert np.mean(np.abs(full.astype(float) - b)) < 2.0
    follow = FlightAnimation(rich, Options(fps=2, size=(64, 64), camera="follow"))
    follow.frame_rgb(1)
    assert follow.ref_line.get_animated()


# --- writers --------------------------------------------------------------------------


def test_gif_palette() -> None:
    pal = animate._palette_image().getpalette()
    assert pal is not None and len(pal) == 768
    rgb = [tuple(pal[i : i + 3]) for i in range(0, 768, 3)]
    greys = [(round(255 * g), round(255 * g), round(255 * g)) for g in np.linspace(0, 1, 40)]
    assert rgb[:40] == greys
    # every drawing colour blended with white, from 100 % down to 10 % in 18 steps
    names = ("tab:blue", "tab:red", "tab:purple", "tab:orange", "tab:green", "tab:gray")
    blends = {
        tuple(round(255 * v) for v in a * np.array(to_rgb(name)) + (1 - a))
        for name in names
        for a in np.linspace(1.0, 0.1, 18)
    }
    n = len(set(greys) | blends)
    assert n > 140
    assert len(set(rgb[:n])) == n and set(rgb[:n]) == set(greys) | blends
    assert rgb[n:] == [(0, 0, 0)] * (256 - n)


def test_gif_file_uses_the_fixed_palette_and_loops(hover: uamkit.Result, tmp_path: Path) -> None:
    path = render(hover, tmp_path / "a" / "b" / "h.gif", Options(fps=4, size=(64, 64)))
    assert path == tmp_path / "a" / "b" / "h.gif"
    pal = animate._palette_image().getpalette()
    assert pal is not None
    with Image.open(path) as im:
        assert im.n_frames == 3 and im.info["loop"] == 0 and im.info["duration"] == 250
        used = set()
        for i in range(im.n_frames):
            im.seek(i)
            used |= {tuple(c) for c in np.asarray(im.convert("RGB")).reshape(-1, 3).tolist()}
    allowed = {tuple(pal[i : i + 3]) for i in range(0, 768, 3)}
    assert used <= allowed and len(used) > 2
    # no dithering: each pixel's colour depends on its own rendered colour only
    rendered = FlightAnimation(hover, Options(fps=4, size=(64, 64))).frame_rgb(1)
    with Image.open(path) as im:
        im.seek(1)
        decoded = np.asarray(im.convert("RGB"))
    mapping: dict[tuple[int, ...], set[tuple[int, ...]]] = {}
    for a, b in zip(rendered.reshape(-1, 3).tolist(), decoded.reshape(-1, 3).tolist(), strict=True):
        mapping.setdefault(tuple(a), set()).add(tuple(b))
    assert len(mapping) > 20 and all(len(v) == 1 for v in mapping.values())


def test_render_progress_errors_and_atomicity(
    hover: uamkit.Result,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    render(hover, tmp_path / "p.gif", Options(fps=2, size=(64, 64)), progress=True)
    progress = capsys.readouterr().err
    assert "render p.gif:" in progress and "/2 [" in progress and "frame/s" in progress
    assert progress.split("\r")[-2].strip() == ""  # the bar is cleared at the end
    render(hover, tmp_path / "q.gif", Options(fps=2, size=(64, 64)))
    assert capsys.readouterr().err == ""
    with pytest.raises(AnimationError, match=r"^fps must be an integer"):
        render(hover, tmp_path / "r.gif", Options(fps=0))
    with pytest.raises(AnimationError, match=r"^output .*r.avi: unsupported format '.avi'"):
        render(hover, tmp_path / "r.avi")
    with pytest.raises(AnimationError, match=r"^size 65x64: mp4 needs an even width"):
        render(hover, tmp_path / "r.mp4", Options(size=(65, 64)))
    with pytest.raises(AnimationError, match=r"^fps 60: a GIF plays at most 50"):
        render(hover, tmp_path / "r.gif", Options(fps=60))
    calls: list[int] = []

    def failing(self: FlightAnimation, i: int) -> np.ndarray:
        calls.append(i)
        if i == 1:
            raise KeyboardInterrupt
        return np.zeros((64, 64, 3), dtype=np.uint8)

    monkeypatch.setattr(FlightAnimation, "frame_rgb", failing)
    for name in ("s.gif", "s.mp4"):
        with pytest.raises(KeyboardInterrupt):
            render(hover, tmp_path / "new" / name, Options(fps=2, size=(64, 64)))
    assert calls == [0, 1, 0, 1]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["new", "p.gif", "q.gif"]
    assert list((tmp_path / "new").iterdir()) == []
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)  # not installed
    with pytest.raises(AnimationError) as info:
        render(hover, tmp_path / "f.mp4")
    assert message(info) == (
        "mp4 output needs imageio-ffmpeg: pip install 'uamkit[animation]' (or write a .gif)"
    )
    assert not (tmp_path / "f.mp4").exists()


def test_render_run_checks_before_loading(
    run_folder: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    missing = tmp_path / "nope"
    with pytest.raises(AnimationError, match=r"^fps must be an integer"):
        render_run(missing, tmp_path / "x.gif", Options(fps=0))
    with pytest.raises(AnimationError, match=r"^output .*x.avi: unsupported format"):
        render_run(missing, tmp_path / "x.avi")
    with pytest.raises(AnimationError, match=r"^size 65x64: mp4 needs"):
        render_run(missing, tmp_path / "x.mp4", Options(size=(65, 64)))
    with pytest.raises(AnimationError, match=r"^fps 51: a GIF"):
        render_run(missing, tmp_path / "x.gif", Options(fps=51))
    out = render_run(run_folder, tmp_path / "run.gif", Options(fps=5, size=(64, 64)), progress=True)
    assert out == tmp_path / "run.gif"
    assert "render run.gif" in capsys.readouterr().err
    with Image.open(out) as im:
        assert im.n_frames == 2 and im.size == (64, 64)


# --- a torque-actuated arm (SPEC §11) ---------------------------------------------------


@pytest.fixture(scope="module")
def reach() -> uamkit.Result:
    """hover-reach with weak servos: the reach (from 1 s) saturates a drive."""
    return uamkit.simulate("hover-reach", duration=1.3, arm__drive__torque_max=1.5)


def test_an_actuated_arm_shows_its_joint_torques_and_saturation(reach: uamkit.Result) -> None:
    from matplotlib.colors import same_color

    from uamkit import style

    anim = FlightAnimation(reach, Options(fps=20, size=(160, 90)))
    n = reach.joints
    assert n == 3 and len(anim.joint_lines) == len(anim.joint_cmd_lines) == n
    labels = [t.get_text() for t in anim.figure.legends[0].texts]
    assert labels[:4] == ["reference", "flown", "arm", "servo saturated"]
    torque_ax: Any = anim.joint_lines[0].axes
    assert torque_ax.get_title() == "joint torque (N·m; -- commanded)"
    assert [t.get_text() for t in torque_ax.get_legend().get_texts()] == ["τ1", "τ2", "τ3"]
    pos_ax: Any = anim.pos_lines[0].axes
    assert tuple(pos_ax.get_position().bounds) == pytest.approx(style.ANIM_ACTUATED_PANELS[0])
    m = 1.1 * float(np.max(np.abs(np.hstack([reach.tau_joint, reach.tau_joint_cmd]))))
    assert torque_ax.get_ylim() == pytest.approx((-m, m), rel=1e-12)
    # Saturated frames: a drive saturated in a log row since the previous frame's.
    sat = np.any(reach.joint_saturated > 0, axis=1)
    rows = anim.rows
    by_hand = [bool(sat[rows[0]])] + [
        bool(np.any(sat[rows[i - 1] + 1 : rows[i] + 1])) for i in range(1, len(rows))
    ]
    assert anim.frame_saturated.tolist() == by_hand
    assert any(by_hand) and not all(by_hand)
    for i in range(len(anim)):
        anim.draw_frame(i)
        k = int(rows[i])
        colour = "tab:orange" if by_hand[i] else "tab:red"
        assert same_color(anim.arm_line.get_color(), colour), i
        for j in range(n):
            t, applied = (np.asarray(a) for a in anim.joint_lines[j].get_data())
            _, cmd = (np.asarray(a) for a in anim.joint_cmd_lines[j].get_data())
            np.testing.assert_array_equal(t, reach.t[: k + 1])
            np.testing.assert_array_equal(applied, reach.tau_joint[: k + 1, j])
            np.testing.assert_array_equal(cmd, reach.tau_joint_cmd[: k + 1, j])
    # The links are the logged angles, not the reference: during the reach they differ.
    i = int(np.flatnonzero(anim.frame_saturated)[0])
    k = int(rows[i])
    rot = Rotation.from_quat(reach.q[k][[1, 2, 3, 0]]).as_matrix()
    logged = reach.x[k] + uamkit.arm_points(reach.scenario, reach.t[k], reach.theta[k]) @ rot.T
    reference = reach.x[k] + uamkit.arm_points(reach.scenario, reach.t[k]) @ rot.T
    np.testing.assert_allclose(anim.arm_world(k), logged, atol=1e-12)
    assert np.max(np.abs(logged - reference)) > 1e-3
    assert anim.frame_rgb(i).shape == (90, 160, 3)
    assert all(a.get_animated() for a in (*anim.joint_lines, *anim.joint_cmd_lines))


def test_a_prescribed_arm_has_no_joint_panel(hover: uamkit.Result) -> None:
    anim = FlightAnimation(hover, Options(size=(64, 64)))
    assert anim.joint_lines == [] and anim.joint_cmd_lines == []
    assert not anim.frame_saturated.any() and len(anim.figure.axes) == 3  # scene + 2 panels
    assert "servo saturated" not in [t.get_text() for t in anim.figure.legends[0].texts]


def test_arm_points_at_given_angles_and_their_errors() -> None:
    reach = uamkit.load_scenario("hover-reach")
    stowed = uamkit.arm_points(reach, 0.0)  # the trajectory at t = 0: [0, -1.4, 1.4]
    np.testing.assert_allclose(uamkit.arm_points(reach, 5.0, [0.0, -1.4, 1.4]), stowed)
    with pytest.raises(ValueError, match=r"^theta must have one angle per joint \(3\), got 2$"):
        uamkit.arm_points(reach, 0.0, [0.0, 1.0])
    with pytest.raises(ValueError, match=r"theta\[1\]"):
        uamkit.arm_points(reach, 0.0, [0.0, math.nan, 0.0])


@pytest.mark.subprocess
def test_an_actuated_run_folder_animates_with_its_joint_panel(
    reach: uamkit.Result, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "reach"
    argv = ["run", "hover-reach", "--set", "duration=1.3", "--set", "arm.drive.torque_max=1.5"]
    assert main([*argv, "--out", str(out)]) == 0
    capsys.readouterr()
    loaded = load_run(out)
    anim = FlightAnimation(loaded, Options(fps=20, size=(64, 64)))
    direct = FlightAnimation(reach, Options(fps=20, size=(64, 64)))
    assert loaded.joints == 3 and len(anim.joint_lines) == 3
    np.testing.assert_array_equal(anim.frame_saturated, direct.frame_saturated)
    assert main(["animate", str(out), "--out", str(tmp_path / "r.gif"), "--size", "64x64"]) == 0
    with Image.open(tmp_path / "r.gif") as gif:
        assert gif.n_frames == n_frames(1.3, 10, 1.0)
