"""A live or recorded 3-D view of a run with `rerun <https://rerun.io>`_ (optional extra).

:func:`log_run` logs one :class:`uamkit.Result` — drawn from the logged data only, like
:mod:`uamkit.animate` — to a ``.rrd`` file (open it later with ``rerun FILE.rrd``) or to
a running rerun viewer. Install with ``pip install 'uamkit[rerun]'``.

Entities (timeline ``t``, simulated seconds; positions in m, SPEC §1 frames):

* ``world/reference``: the reference path ``x_ref`` (static line strip, W);
* ``world/uam``: the body pose, one transform per log row (translation ``x``, rotation
  ``q``: body B to world W); everything under it is in B;
* ``world/uam/frame``: the X-frame and four rotor discs (static, B);
* ``world/uam/arm``: the arm through the mount and the DH frame origins, from the core's
  :func:`uamkit.arm_points` at each logged time (B; at the logged angles ``theta`` for a
  torque-actuated arm, SPEC §11), and ``world/uam/payload`` at the last origin while the
  payload is held;
* ``world/uam/tau_ext``: the external torque (N·m, B) as an arrow; ``world/f_ext``:
  the external force (N, W) as an arrow from the body origin;
* ``world/trail``: the flown path up to ``t`` (W);
* time series ``errors/position/{x,y,z}`` (m), ``errors/attitude/{phi,theta,psi}``
  (rad), ``inputs/thrust`` (N), ``disturbance/f_ext/{x,y,z}`` (N),
  ``disturbance/tau_ext/{x,y,z}`` (N·m); with a torque-actuated arm also
  ``joints/tau/{1..n}`` (applied joint torque, N·m), ``joints/tau_cmd/{1..n}``
  (commanded, N·m) and ``joints/saturated/{1..n}`` (1 while the drive saturates).

Arrows are scaled so that the run's largest force (torque) is 0.5 m long; the scales
(m/N, m/(N·m)) are logged as text in ``info``.
"""

from __future__ import annotations

import os
import socket
from pathlib import Path
from typing import Any, cast
from urllib.parse import urlsplit

import numpy as np
from numpy.typing import NDArray

import uamkit
from uamkit import style
from uamkit.geometry import base_mass, frame_strips, rotor_arm_length, wrap

__all__ = ["DEFAULT_URL", "check_destination", "log_run"]

FloatArray = NDArray[np.float64]

#: Where ``--rerun viewer`` connects: a viewer started with ``rerun`` on this machine.
DEFAULT_URL = "rerun+http://127.0.0.1:9876/proxy"
_URL_SCHEMES = ("rerun://", "rerun+http://", "rerun+https://")
#: Arm points and the trail are logged at most this often, Hz (poses: every row).
_ARM_RATE = 20.0
_TRAIL_RATE = 5.0
_ARROW_LENGTH = 0.5


def _import_rerun() -> Any:
    try:
        import rerun
    except ImportError as exc:
        raise RuntimeError("rerun logging needs rerun-sdk: pip install 'uamkit[rerun]'") from exc
    return rerun


def check_destination(dest: str, *, field: str = "destination") -> str:
    """``"file"`` for a ``.rrd`` path, ``"url"`` for ``viewer`` or a rerun URL; raises
    :class:`uamkit.animate.AnimationError` for anything else or when rerun-sdk is not
    installed."""
    from uamkit.animate import AnimationError

    if dest.lower().endswith(".rrd"):
        kind = "file"
    elif dest == "viewer" or dest.startswith(_URL_SCHEMES):
        kind = "url"
    else:
        raise AnimationError(
            f"{field} {dest}: expected a .rrd file, 'viewer' or a URL starting with "
            f"{', '.join(_URL_SCHEMES)}"
        )
    try:
        _import_rerun()
    except RuntimeError as exc:
        raise AnimationError(f"{field} {dest}: {exc}") from exc
    return kind


def _probe(url: str, timeout: float = 2.0) -> None:
    """Raises :class:`ConnectionError` unless something listens at ``url``'s host and port
    (rerun's own client would retry for seconds and then log errors at shutdown)."""
    parts = urlsplit(url)
    host = parts.hostname or "127.0.0.1"
    port = parts.port or 9876
    try:
        with socket.create_connection((host, port), timeout=timeout):
            pass
    except OSError as exc:
        raise ConnectionError(
            f"no rerun viewer at {host}:{port} (start one with 'rerun'): {exc.strerror or exc}"
        ) from exc


def _decimate(t: FloatArray, rate: float) -> NDArray[np.intp]:
    """Rows at most ``rate`` Hz apart (always the first and the last)."""
    step = max(1, int(round(1.0 / (rate * max(float(np.median(np.diff(t))), 1e-12)))))
    rows = np.arange(0, len(t), step)
    if rows[-1] != len(t) - 1:
        rows = np.append(rows, len(t) - 1)
    return cast(NDArray[np.intp], rows)


def log_run(result: uamkit.Result, dest: str | os.PathLike[str], *, name: str = "uamkit") -> str:
    """Logs ``result`` to ``dest``: a ``.rrd`` file path, ``"viewer"`` (a viewer on this
    machine, :data:`DEFAULT_URL`) or a ``rerun+http://…/proxy`` URL. Returns where it
    went. Works offline for files (no viewer needed)."""
    rr = _import_rerun()
    text = os.fspath(dest)
    kind = check_destination(text)
    if kind == "url":
        _probe(DEFAULT_URL if text == "viewer" else text)
    rec = rr.RecordingStream(application_id=name)
    if kind == "file":
        Path(text).parent.mkdir(parents=True, exist_ok=True)
        rec.save(text)
    else:
        rec.connect_grpc(DEFAULT_URL if text == "viewer" else text)
    t = np.asarray(result.t, dtype=np.float64)
    x = np.asarray(result.x, dtype=np.float64)
    q = np.asarray(result.q, dtype=np.float64)
    sc = result.scenario
    times = [rr.TimeColumn("t", duration=t)]

    rec.log("info", rr.TextDocument(_info_text(result)), static=True)
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    rec.log(
        "world/reference",
        rr.LineStrips3D(
            [result.x_ref],
            **style.VIEWER_REFERENCE,
        ),
        static=True,
    )
    rec.log(
        "world/uam/frame",
        rr.LineStrips3D(
            frame_strips(rotor_arm_length(sc)),
            **style.VIEWER_FRAME,
        ),
        static=True,
    )
    rec.send_columns(
        "world/uam",
        indexes=times,
        columns=rr.Transform3D.columns(translation=x, quaternion=q[:, [1, 2, 3, 0]]),
    )

    f_ext = np.asarray(result.f_ext, dtype=np.float64)
    tau_ext = np.asarray(result.tau_ext, dtype=np.float64)
    f_scale, tau_scale = _arrow_scales(f_ext, tau_ext)
    rec.send_columns(
        "world/f_ext",
        indexes=times,
        columns=rr.Arrows3D.columns(origins=x, vectors=f_ext * f_scale),
    )
    rec.send_columns(
        "world/uam/tau_ext",
        indexes=times,
        columns=rr.Arrows3D.columns(origins=np.zeros_like(x), vectors=tau_ext * tau_scale),
    )

    held = np.asarray(result.mass, dtype=np.float64) > base_mass(sc) + 1e-9
    for k in _decimate(t, _ARM_RATE):
        rec.set_time("t", duration=float(t[k]))
        theta = np.asarray(result.theta[k], dtype=np.float64) if result.joints else None
        pts = np.asarray(uamkit.arm_points(sc, float(t[k]), theta), dtype=np.float64)
        rec.log(
            "world/uam/arm",
            rr.LineStrips3D(
                [pts],
                **style.VIEWER_ARM,
            ),
        )
        tip = [pts[-1]] if held[k] else np.zeros((0, 3))
        rec.log(
            "world/uam/payload",
            rr.Points3D(
                tip,
                **style.VIEWER_PAYLOAD,
            ),
        )
    for k in _decimate(t, _TRAIL_RATE):
        rec.set_time("t", duration=float(t[k]))
        rec.log(
            "world/trail",
            rr.LineStrips3D(
                [x[: k + 1]],
                **style.VIEWER_TRAIL,
            ),
        )

    series: dict[str, tuple[FloatArray, tuple[str, ...]]] = {
        "errors/position": (x - np.asarray(result.x_ref), ("x", "y", "z")),
        "errors/attitude": (
            wrap(np.asarray(result.euler - result.euler_ref, dtype=np.float64)),
            ("phi", "theta", "psi"),
        ),
        "disturbance/f_ext": (f_ext, ("x", "y", "z")),
        "disturbance/tau_ext": (tau_ext, ("x", "y", "z")),
    }
    if result.joints:  # a torque-actuated arm (SPEC §11)
        numbers = tuple(str(j + 1) for j in range(result.joints))
        series["joints/tau"] = (np.asarray(result.tau_joint, dtype=np.float64), numbers)
        series["joints/tau_cmd"] = (np.asarray(result.tau_joint_cmd, dtype=np.float64), numbers)
        series["joints/saturated"] = (
            np.asarray(result.joint_saturated, dtype=np.float64),
            numbers,
        )
    for path, (values, names) in series.items():
        for j, axis in enumerate(names):
            rec.send_columns(
                f"{path}/{axis}", indexes=times, columns=rr.Scalars.columns(scalars=values[:, j])
            )
    rec.send_columns(
        "inputs/thrust",
        indexes=times,
        columns=rr.Scalars.columns(scalars=np.asarray(result.thrust, dtype=np.float64)),
    )
    rec.flush()
    rec.disconnect()  # flushes and closes the file or the connection
    return text if kind == "file" else (DEFAULT_URL if text == "viewer" else text)


def _arrow_scales(f_ext: FloatArray, tau_ext: FloatArray) -> tuple[float, float]:
    f_max = float(np.max(np.linalg.norm(f_ext, axis=1), initial=0.0))
    tau_max = float(np.max(np.linalg.norm(tau_ext, axis=1), initial=0.0))
    return (
        _ARROW_LENGTH / f_max if f_max > 0 else 0.0,
        _ARROW_LENGTH / tau_max if tau_max > 0 else 0.0,
    )


def _info_text(result: uamkit.Result) -> str:
    f_scale, tau_scale = _arrow_scales(
        np.asarray(result.f_ext, dtype=np.float64), np.asarray(result.tau_ext, dtype=np.float64)
    )
    return (
        f"scenario {result.scenario.name}, controller {result.controller}, "
        f"{len(result.t)} rows\n"
        f"arrow scales: f_ext {f_scale:.4g} m/N (W), tau_ext {tau_scale:.4g} m/(N·m) (B)"
    )
