"""``uamkit.viewer`` in detail: what :func:`log_run` sends to rerun (entity paths, static
flags, times, values), checked through a stand-in for the ``rerun`` module that records
every call, against values computed here from the Result's columns and the core's arm
kinematics; the destination checks, the viewer probe, decimation and the frame geometry.
``test_animate`` writes and reads back a real ``.rrd`` file."""

from __future__ import annotations

import math
import socket
import sys
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

import uamkit
from tests.helpers import ARM_LENGTH
from uamkit import geometry, viewer
from uamkit.animate import AnimationError


class Arche:
    """A recorded rerun archetype (or component column batch)."""

    def __init__(self, kind: str, *args: Any, **kwargs: Any) -> None:
        self.kind, self.args, self.kwargs = kind, args, kwargs


def _archetype(kind: str) -> Any:
    class Kind(Arche):
        def __init__(self, *args: Any, **kwargs: Any) -> None:
            super().__init__(kind, *args, **kwargs)

        @classmethod
        def columns(cls, **kwargs: Any) -> Arche:
            return Arche(f"{kind}.columns", **kwargs)

    return Kind


class Stream:
    """A recording stream that keeps what was sent, in order, with the current time."""

    def __init__(self, application_id: str) -> None:
        self.events: list[tuple[Any, ...]] = [("init", application_id)]
        self.time: float | None = None
        STREAMS.append(self)

    def save(self, path: str) -> None:
        assert Path(path).parent.is_dir()
        self.events.append(("save", path))

    def connect_grpc(self, url: str) -> None:
        self.events.append(("connect", url))

    def set_time(self, timeline: str, *, duration: float) -> None:
        assert timeline == "t"
        self.time = duration

    def log(self, path: str, obj: Any, static: bool = False) -> None:
        self.events.append(("log", path, obj, static, None if static else self.time))

    def send_columns(self, path: str, *, indexes: list[Arche], columns: Arche) -> None:
        self.events.append(("columns", path, indexes, columns))

    def flush(self) -> None:
        self.events.append(("flush",))

    def disconnect(self) -> None:
        self.events.append(("disconnect",))


STREAMS: list[Stream] = []

FAKE_RR = SimpleNamespace(
    RecordingStream=Stream,
    TimeColumn=_archetype("TimeColumn"),
    TextDocument=_archetype("TextDocument"),
    ViewCoordinates=SimpleNamespace(RIGHT_HAND_Z_UP="RIGHT_HAND_Z_UP"),
    LineStrips3D=_archetype("LineStrips3D"),
    Transform3D=_archetype("Transform3D"),
    Arrows3D=_archetype("Arrows3D"),
    Points3D=_archetype("Points3D"),
    Scalars=_archetype("Scalars"),
)


@pytest.fixture
def fake_rr(monkeypatch: pytest.MonkeyPatch) -> list[Stream]:
    STREAMS.clear()
    monkeypatch.setattr(viewer, "_import_rerun", lambda: FAKE_RR)
    return STREAMS


@pytest.fixture(scope="module")
def rich() -> uamkit.Result:
    """1 s at 100 Hz: a moving arm, a grasp at 0.4 s, a force and a torque, rotors."""
    sc = uamkit.load_scenario("waypoints-grasp").with_overrides(
        "proposed",
        [
            ("payload.t_grasp", "0.4"),
            ("disturbance.torque", '{type = "constant", value = [0.25, 0.25, 0.1]}'),
            ("plant.actuators", f'{{type = "rotors", arm_length = {ARM_LENGTH}}}'),
            ("duration", "1.0"),
        ],
    )
    return uamkit.simulate(sc)


def wrap(a: np.ndarray) -> np.ndarray:
    return np.asarray(
        np.arctan2(np.sin(a), np.cos(a)), dtype=np.float64
    )  # (-π, π]; -π never occurs here


def _logged(stream: Stream, path: str) -> list[tuple[Any, ...]]:
    return [e for e in stream.events if e[0] == "log" and e[1] == path]


def _columns(stream: Stream, path: str) -> tuple[list[Arche], Arche]:
    found = [e for e in stream.events if e[0] == "columns" and e[1] == path]
    assert len(found) == 1, path
    return found[0][2], found[0][3]


def _check_times(indexes: list[Arche], t: np.ndarray) -> None:
    assert len(indexes) == 1 and indexes[0].kind == "TimeColumn"
    assert indexes[0].args == ("t",)
    np.testing.assert_array_equal(indexes[0].kwargs["duration"], t)


def test_log_run_to_a_file_sends_every_entity(
    rich: uamkit.Result, tmp_path: Path, fake_rr: list[Stream]
) -> None:
    dest = tmp_path / "sub" / "dir" / "run.rrd"
    assert viewer.log_run(rich, dest) == str(dest)
    (stream,) = fake_rr
    ev = stream.events
    assert ev[0] == ("init", "uamkit") and ev[1] == ("save", str(dest))
    assert ev[-2:] == [("flush",), ("disconnect",)]
    t = np.asarray(rich.t)
    x = np.asarray(rich.x)
    # static entities
    (info,) = _logged(stream, "info")
    assert info[3] is True and info[2].kind == "TextDocument"
    assert info[2].args == (viewer._info_text(rich),)
    (coords,) = _logged(stream, "world")
    assert coords[2:4] == ("RIGHT_HAND_Z_UP", True)
    (ref,) = _logged(stream, "world/reference")
    assert ref[3] is True and ref[2].kind == "LineStrips3D"
    np.testing.assert_array_equal(ref[2].args[0][0], rich.x_ref)
    (frame,) = _logged(stream, "world/uam/frame")
    assert frame[3] is True
    strips = frame[2].args[0]
    assert len(strips) == 6
    np.testing.assert_allclose(np.linalg.norm(strips[0][0] - strips[0][1]), 2 * ARM_LENGTH)
    # the body pose per row: translation x, rotation q as (x, y, z, w)
    idx, cols = _columns(stream, "world/uam")
    _check_times(idx, t)
    assert cols.kind == "Transform3D.columns"
    np.testing.assert_array_equal(cols.kwargs["translation"], x)
    np.testing.assert_array_equal(cols.kwargs["quaternion"], np.asarray(rich.q)[:, [1, 2, 3, 0]])
    # arrows: the largest force (torque) is 0.5 m long
    f_ext, tau_ext = np.asarray(rich.f_ext), np.asarray(rich.tau_ext)
    idx, cols = _columns(stream, "world/f_ext")
    _check_times(idx, t)
    assert cols.kind == "Arrows3D.columns"
    np.testing.assert_array_equal(cols.kwargs["origins"], x)
    lengths = np.linalg.norm(cols.kwargs["vectors"], axis=1)
    assert float(lengths.max()) == pytest.approx(0.5, rel=1e-12)
    np.testing.assert_allclose(
        cols.kwargs["vectors"], f_ext * 0.5 / np.linalg.norm([0.5, 0.3, -0.2]), rtol=1e-12
    )
    idx, cols = _columns(stream, "world/uam/tau_ext")
    _check_times(idx, t)
    np.testing.assert_array_equal(cols.kwargs["origins"], np.zeros((len(t), 3)))
    np.testing.assert_allclose(
        cols.kwargs["vectors"], tau_ext * 0.5 / np.linalg.norm([0.25, 0.25, 0.1]), rtol=1e-12
    )
    # the arm at 20 Hz of the 100 Hz log, in B; the payload from the grasp on
    arm = _logged(stream, "world/uam/arm")
    payload = _logged(stream, "world/uam/payload")
    rows = list(range(0, 101, 5))
    assert [e[4] for e in arm] == [float(t[k]) for k in rows]
    assert [e[4] for e in payload] == [float(t[k]) for k in rows]
    for e, p, k in zip(arm, payload, rows, strict=True):
        assert e[3] is False and e[2].kind == "LineStrips3D"
        core = np.asarray(uamkit.arm_points(rich.scenario, float(t[k])))
        np.testing.assert_array_equal(e[2].args[0][0], core)
        tip = np.asarray(p[2].args[0], dtype=np.float64).reshape(-1, 3)
        assert p[2].kind == "Points3D"
        if float(t[k]) >= 0.4 - 1e-9:
            np.testing.assert_array_equal(tip, core[-1:])
        else:
            assert tip.shape == (0, 3)
    # the trail at 5 Hz: the flown path up to that row
    trail = _logged(stream, "world/trail")
    rows = list(range(0, 101, 20))
    assert [e[4] for e in trail] == [float(t[k]) for k in rows]
    for e, k in zip(trail, rows, strict=True):
        np.testing.assert_array_equal(e[2].args[0][0], x[: k + 1])
    # the time series
    series = {
        "errors/position": x - np.asarray(rich.x_ref),
        "errors/attitude": wrap(np.asarray(rich.euler) - np.asarray(rich.euler_ref)),
        "disturbance/f_ext": f_ext,
        "disturbance/tau_ext": tau_ext,
    }
    names = {"errors/attitude": ("phi", "theta", "psi")}
    for path, values in series.items():
        for j, axis in enumerate(names.get(path, ("x", "y", "z"))):
            idx, cols = _columns(stream, f"{path}/{axis}")
            _check_times(idx, t)
            assert cols.kind == "Scalars.columns"
            np.testing.assert_allclose(cols.kwargs["scalars"], values[:, j], atol=1e-15)
    idx, cols = _columns(stream, "inputs/thrust")
    _check_times(idx, t)
    np.testing.assert_array_equal(cols.kwargs["scalars"], rich.thrust)
    sent = {e[1] for e in ev if e[0] in ("log", "columns")}
    assert len(sent) == 7 + 3 * 4 + 1 + 3  # nothing else is sent


@pytest.mark.parametrize(
    ("dest", "url"),
    [
        ("viewer", viewer.DEFAULT_URL),
        ("rerun+http://10.1.2.3:9000/proxy", "rerun+http://10.1.2.3:9000/proxy"),
        ("rerun://host:1/proxy", "rerun://host:1/proxy"),
    ],
)
def test_log_run_to_a_viewer_probes_and_connects(
    rich: uamkit.Result, fake_rr: list[Stream], monkeypatch: pytest.MonkeyPatch, dest: str, url: str
) -> None:
    probed: list[str] = []
    monkeypatch.setattr(viewer, "_probe", probed.append)
    assert viewer.log_run(rich, dest, name="my-app") == url
    assert probed == [url]
    (stream,) = fake_rr
    assert stream.events[:2] == [("init", "my-app"), ("connect", url)]
    assert not any(e[0] == "save" for e in stream.events)


def test_a_viewer_not_running_connects_nothing(
    rich: uamkit.Result, fake_rr: list[Stream], monkeypatch: pytest.MonkeyPatch
) -> None:
    def refuse(url: str) -> None:
        raise ConnectionError(f"no rerun viewer ({url})")

    monkeypatch.setattr(viewer, "_probe", refuse)
    with pytest.raises(
        ConnectionError, match=r"no rerun viewer \(rerun\+http://127.0.0.1:9876/proxy\)"
    ):
        viewer.log_run(rich, "viewer")
    assert fake_rr == []
    with pytest.raises(AnimationError, match=r"^destination out.txt: expected a .rrd file"):
        viewer.log_run(rich, "out.txt")


def test_check_destination() -> None:
    assert viewer.check_destination("a/b.rrd") == "file"
    assert viewer.check_destination("B.RRD") == "file"
    assert viewer.check_destination("viewer") == "url"
    for url in ("rerun://h:1/proxy", "rerun+http://h/proxy", "rerun+https://h/proxy"):
        assert viewer.check_destination(url) == "url"
    for bad in ("Viewer", "http://h:1/proxy", "run.rrd.txt", ""):
        with pytest.raises(AnimationError) as info:
            viewer.check_destination(bad, field="--rerun")
        assert str(info.value) == (
            f"--rerun {bad}: expected a .rrd file, 'viewer' or a URL starting with "
            "rerun://, rerun+http://, rerun+https://"
        )
    with pytest.raises(AnimationError, match=r"^destination x: expected"):
        viewer.check_destination("x")


def test_rerun_not_installed(monkeypatch: pytest.MonkeyPatch, rich: uamkit.Result) -> None:
    monkeypatch.setitem(sys.modules, "rerun", None)
    with pytest.raises(RuntimeError) as err:
        viewer._import_rerun()
    assert str(err.value) == "rerun logging needs rerun-sdk: pip install 'uamkit[rerun]'"
    with pytest.raises(AnimationError) as info:
        viewer.check_destination("f.rrd", field="--rerun")
    assert str(info.value) == (
        "--rerun f.rrd: rerun logging needs rerun-sdk: pip install 'uamkit[rerun]'"
    )
    with pytest.raises(RuntimeError, match=r"^rerun logging needs rerun-sdk"):
        viewer.log_run(rich, "f.rrd")


def test_probe(monkeypatch: pytest.MonkeyPatch) -> None:
    with socket.socket() as server:  # something listens: no error
        server.bind(("127.0.0.1", 0))
        server.listen(1)
        port = server.getsockname()[1]
        viewer._probe(f"rerun+http://127.0.0.1:{port}/proxy")
    with socket.socket() as s:  # nobody listens
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with pytest.raises(ConnectionError) as info:
        viewer._probe(f"rerun+http://127.0.0.1:{port}/proxy")
    assert str(info.value) == (
        f"no rerun viewer at 127.0.0.1:{port} (start one with 'rerun'): Connection refused"
    )
    calls: list[tuple[Any, ...]] = []

    def connect(address: tuple[str, int], timeout: float) -> Any:
        calls.append((address, timeout))
        raise OSError("no route")

    monkeypatch.setattr(socket, "create_connection", connect)
    for url, address in (
        ("rerun+http:///proxy", ("127.0.0.1", 9876)),
        ("rerun+https://example.org/proxy", ("example.org", 9876)),
        ("rerun://example.org:1234/proxy", ("example.org", 1234)),
    ):
        with pytest.raises(ConnectionError) as info:
            viewer._probe(url)
        assert str(info.value) == (
            f"no rerun viewer at {address[0]}:{address[1]} (start one with 'rerun'): no route"
        )
        assert calls.pop() == (address, 2.0)
    with pytest.raises(ConnectionError):
        viewer._probe("rerun:///p", timeout=0.25)
    assert calls.pop() == (("127.0.0.1", 9876), 0.25)


def test_decimate_keeps_first_and_last() -> None:
    t = np.round(np.arange(101) * 0.01, 12)
    assert viewer._decimate(t, 20.0).tolist() == list(range(0, 101, 5))
    assert viewer._decimate(t, 5.0).tolist() == list(range(0, 101, 20))
    assert viewer._decimate(t[:98], 20.0).tolist() == [*range(0, 98, 5), 97]
    assert viewer._decimate(t[:12], 1000.0).tolist() == list(range(12))  # at most every row
    assert viewer._decimate(t[:12], 30.0).tolist() == [0, 3, 6, 9, 11]  # 1/(30·0.01) → 3
    uneven = np.array([0.0, 0.1, 0.2, 0.3, 0.35, 0.4, 0.5])  # median step 0.1
    assert viewer._decimate(uneven, 5.0).tolist() == [0, 2, 4, 6]
    assert viewer._decimate(np.array([0.0, 0.0, 0.0]), 20.0).tolist() == [0, 2]  # no step: ends


def test_frame_strips_geometry() -> None:
    strips = geometry.frame_strips(ARM_LENGTH)
    assert len(strips) == 6
    d = ARM_LENGTH / math.sqrt(2.0)
    corners = np.array([[d, d, 0.0], [-d, -d, 0.0], [d, -d, 0.0], [-d, d, 0.0]])
    np.testing.assert_allclose(strips[0], corners[0:2], atol=1e-15)
    np.testing.assert_allclose(strips[1], corners[2:4], atol=1e-15)
    for circle, c in zip(strips[2:], corners, strict=True):
        assert circle.shape == (25, 3)
        np.testing.assert_allclose(np.linalg.norm(circle - c, axis=1), 0.45 * ARM_LENGTH)
        np.testing.assert_allclose(circle[:, 2], 0.0, atol=0)
        np.testing.assert_allclose(circle[0], c + [0.45 * ARM_LENGTH, 0, 0], atol=1e-15)
        np.testing.assert_allclose(circle[6], c + [0, 0.45 * ARM_LENGTH, 0], atol=1e-15)
        np.testing.assert_allclose(circle[0], circle[-1], atol=1e-15)


def test_info_text_and_arrow_scales(rich: uamkit.Result) -> None:
    f = float(np.linalg.norm([0.5, 0.3, -0.2]))
    tau = float(np.linalg.norm([0.25, 0.25, 0.1]))
    assert viewer._info_text(rich) == (
        "scenario waypoints-grasp, controller proposed, 101 rows\n"
        f"arrow scales: f_ext {0.5 / f:.4g} m/N (W), tau_ext {0.5 / tau:.4g} m/(N·m) (B)"
    )
    assert f"{0.5 / f:.4g}" == "0.8111"
    hover = uamkit.simulate("hover", "pid", duration=0.2)
    assert viewer._info_text(hover) == (
        "scenario hover, controller pid, 21 rows\n"
        "arrow scales: f_ext 0 m/N (W), tau_ext 0 m/(N·m) (B)"
    )
    zero = np.zeros((3, 3))
    assert viewer._arrow_scales(zero, zero) == (0.0, 0.0)
    f3 = np.array([[0.0, 0, 0], [0, 2.0, 0], [3.0, 4.0, 0]])
    assert viewer._arrow_scales(f3, f3[:2]) == (0.1, 0.25)


def test_a_torque_actuated_arm_is_drawn_at_its_logged_angles_with_joint_series(
    tmp_path: Path, fake_rr: list[Stream]
) -> None:
    reach = uamkit.simulate("hover-reach", duration=1.2, arm__drive__torque_max=1.5)
    viewer.log_run(reach, tmp_path / "reach.rrd")
    (stream,) = fake_rr
    t = np.asarray(reach.t)
    arm = _logged(stream, "world/uam/arm")
    assert arm
    moved = False
    for e in arm:
        k = int(np.flatnonzero(t == e[4])[0])
        logged = np.asarray(uamkit.arm_points(reach.scenario, float(t[k]), reach.theta[k]))
        np.testing.assert_array_equal(e[2].args[0][0], logged)
        reference = np.asarray(uamkit.arm_points(reach.scenario, float(t[k])))
        moved |= bool(np.max(np.abs(logged - reference)) > 1e-3)
    assert moved  # during the reach the links lag their reference
    for path, values in (
        ("joints/tau", reach.tau_joint),
        ("joints/tau_cmd", reach.tau_joint_cmd),
        ("joints/saturated", reach.joint_saturated),
    ):
        for j in range(reach.joints):
            idx, cols = _columns(stream, f"{path}/{j + 1}")
            _check_times(idx, t)
            np.testing.assert_array_equal(cols.kwargs["scalars"], values[:, j])
    assert np.any(reach.joint_saturated > 0)
