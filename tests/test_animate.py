"""Animations (``uamkit.animate``, ``Result.animate``, ``uamkit animate``) and the rerun log.

The files are decoded with standard decoders (Pillow for GIF, imageio-ffmpeg's ffmpeg
reader for MP4): frame count from duration, fps and speed; frame size as requested. The
drawn arm tip is checked against the core's forward kinematics moved by the logged pose
through scipy's rotation (an independent quaternion path).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import imageio_ffmpeg
import numpy as np
import pytest
from PIL import Image
from scipy.spatial.transform import Rotation

import uamkit
from uamkit.animate import (
    AnimationError,
    FlightAnimation,
    Options,
    frame_rows,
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
