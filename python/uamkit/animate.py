"""Animations of a logged run: the body, the arm, the payload and the disturbances in 3-D.

:func:`render` turns one :class:`uamkit.Result` into a GIF (Pillow) or MP4 (the ffmpeg
binary shipped by ``imageio-ffmpeg``; no system ffmpeg needed). :func:`render_run` does
the same for a run folder written by ``uamkit run … --out DIR`` (``log.csv`` +
``scenario.toml``), and is the piece a report calls to show the flight of one logged run
(e.g. the worst sample of a campaign).

What a frame shows (SPEC §1 frames; positions in m):

* the 3-D scene in the world frame W (ENU, z up): the reference path ``x_ref`` (dashed),
  the flown trail ``x`` up to the frame's time, the body as an X-frame with four rotor
  discs (half-diagonal ``plant.actuators.arm_length``, 0.225 m for ideal actuators, which
  have no geometry), the arm links through the DH frame origins ``o0 … on``, and the
  payload at ``on`` while it is held;
* the external force ``f_ext`` (N, W) and torque ``tau_ext`` (N·m, body frame B, drawn
  rotated into W) as arrows from the body origin, scaled so that the run's largest value
  has a fixed length;
* a time overlay (simulated time and the speed-up) and two side panels with the position
  error ``x - x_ref`` (m) and the attitude error ``euler - euler_ref`` (rad, wrapped to
  ``[-π, π)``) up to the frame's time.

With a torque-actuated arm (SPEC §11, ``arm.actuation = "torque"``) a third panel shows
each joint's torque, applied ``tau_joint`` (solid) and commanded ``tau_joint_cmd``
(dashed, same colour; N·m): where they part, the drive saturates. The arm links are drawn
orange and thicker in every frame with a joint drive saturated (``joint_saturated``) in
a log row since the previous frame's. A prescribed arm's frames are as before (two panels).

Frames are drawn from logged data only: frame ``i`` shows log row ``k(i)``, the row
nearest to ``t_0 + i · speed / fps``. The arm points come from the core's forward
kinematics (:func:`uamkit.arm_points`, body frame) at the logged time ``t[k]`` — a
prescribed arm's joints are functions of time, a torque-actuated arm's are the logged
angles ``theta[k]``, so this is not a re-simulation — and are moved to W with the logged
pose: ``p_W = x[k] + R(q[k]) p_B``.

>>> n_frames(duration=50.0, fps=10, speed=1.0)
501
"""

from __future__ import annotations

import io
import json
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator
from numpy.typing import NDArray

import uamkit
from uamkit import limits, style
from uamkit.geometry import (
    arrow_segments,
    base_mass,
    frame_corners,
    rotor_arm_length,
    rotor_circle,
    wrap,
)
from uamkit.log_columns import is_per_joint
from uamkit.output import atomic_path
from uamkit.plots import controller_label, quat_to_rot
from uamkit.progress import progress_bar

if TYPE_CHECKING:
    from matplotlib.lines import Line2D
    from matplotlib.text import Text
    from mpl_toolkits.mplot3d.art3d import Line3D  # type: ignore[import-untyped,unused-ignore]
    from mpl_toolkits.mplot3d.axes3d import Axes3D  # type: ignore[import-untyped,unused-ignore]
    from PIL import Image as PILImage

__all__ = [
    "FORMATS",
    "FPS_RANGE",
    "GIF_MAX_FPS",
    "SIZE_RANGE",
    "SPEED_RANGE",
    "AnimationError",
    "FlightAnimation",
    "Options",
    "check_output",
    "frame_rows",
    "frame_times",
    "load_run",
    "n_frames",
    "render",
    "render_run",
]

FloatArray = NDArray[np.float64]

#: Output formats by file extension.
FORMATS: tuple[str, ...] = (".gif", ".mp4")
#: Accepted frame rates, frames per second (inclusive).
FPS_RANGE: tuple[int, int] = (1, 60)
#: Highest GIF frame rate (delays are whole centiseconds; players slow down shorter ones).
GIF_MAX_FPS = 50
#: Accepted speed-ups (simulated seconds per video second), exclusive lower bound.
SPEED_RANGE: tuple[float, float] = (0.0, 1000.0)
#: Accepted frame width and height, pixels (inclusive).
SIZE_RANGE: tuple[int, int] = (64, 4096)
#: Rendering resolution, dots per inch (the frame size is given in pixels).
_DPI = 100.0
#: Longest arrow, as a fraction of the camera's half-span.
_ARROW_FRACTION = 0.45

_POS_AXES = ("x", "y", "z")
_ATT_AXES = ("φ", "θ", "ψ")
_AXIS_COLOURS = ("tab:red", "tab:green", "tab:blue")
_C_TRAIL = "tab:blue"
_C_ARM = "tab:red"
_C_PAYLOAD = "tab:purple"
_C_BODY = "0.2"
_C_ROTOR = "tab:gray"
_C_FORCE = "tab:orange"
_C_TORQUE = "tab:green"
#: The arm links while a joint drive saturates (a colour of the GIF palette already).
_C_SATURATED = "tab:orange"
#: One colour per joint in the joint torque panel (cycled beyond six joints).
_JOINT_COLOURS = (*_AXIS_COLOURS, _C_PAYLOAD, _C_ROTOR, _C_SATURATED)


class AnimationError(ValueError):
    """Bad input to an animation: the message names the field, the value and the range."""


@dataclass(frozen=True)
class Options:
    """How to render: ``fps`` (frames per video second), ``speed`` (simulated seconds per
    video second; 1 = real time), ``size`` (width, height) in pixels, ``camera``
    (``"fixed"``, the default: a cube around the whole flight; ``"follow"``: a cube of
    half-span ``span`` m centred on the body, axes in body-centred coordinates),
    ``start``/``end`` (simulated time window, s; default the whole log)."""

    fps: int = 10
    speed: float = 1.0
    size: tuple[int, int] = (800, 450)
    camera: str = "fixed"
    span: float = 0.75
    start: float | None = None
    end: float | None = None

    def check(self, prefix: str = "") -> None:
        """Raises :class:`AnimationError` for a value out of its range; the message names
        the field as ``prefix + name`` (the CLI passes ``"--"``)."""
        lo, hi = FPS_RANGE
        if isinstance(self.fps, bool) or not isinstance(self.fps, int) or not lo <= self.fps <= hi:
            raise AnimationError(
                f"{prefix}fps must be an integer in [{lo}, {hi}] frames per second, got {self.fps}"
            )
        slo, shi = SPEED_RANGE
        if not (math.isfinite(self.speed) and slo < self.speed <= shi):
            raise AnimationError(
                f"{prefix}speed must be in ({slo:g}, {shi:g}] (1 = real time), got {self.speed:g}"
            )
        zlo, zhi = SIZE_RANGE
        w, h = self.size
        if not (zlo <= w <= zhi and zlo <= h <= zhi):
            raise AnimationError(
                f"{prefix}size must be WIDTHxHEIGHT with each in [{zlo}, {zhi}] pixels, got {w}x{h}"
            )
        if self.camera not in ("follow", "fixed"):
            raise AnimationError(f"{prefix}camera must be 'follow' or 'fixed', got '{self.camera}'")
        if not (math.isfinite(self.span) and self.span > 0.0):
            raise AnimationError(f"{prefix}span must be > 0 m, got {self.span:g}")


def n_frames(duration: float, fps: int, speed: float) -> int:
    """Frames of an animation of ``duration`` simulated seconds: one at ``t_0`` and one
    every ``speed / fps`` s up to and including the end (to 1e-9 of a frame)."""
    return int(math.floor(duration * fps / speed + 1e-9)) + 1


def frame_times(t0: float, duration: float, fps: int, speed: float) -> FloatArray:
    """Simulated time (s) of every frame: ``t0 + i · speed / fps``."""
    i = np.arange(n_frames(duration, fps, speed), dtype=np.float64)
    times: FloatArray = t0 + i * (speed / fps)
    return times


def frame_rows(t_log: FloatArray, times: FloatArray) -> NDArray[np.intp]:
    """Index of the log row nearest to each frame time (ties go to the earlier row)."""
    t = np.asarray(t_log, dtype=np.float64)
    j = np.clip(np.searchsorted(t, times), 1, len(t) - 1)
    earlier = (times - t[j - 1]) <= (t[j] - times)
    return cast(NDArray[np.intp], np.where(earlier, j - 1, j))


def check_output(
    path: str | os.PathLike[str],
    size: tuple[int, int] | None = None,
    *,
    fps: int | None = None,
    field: str = "output",
    size_field: str = "size",
    fps_field: str = "fps",
) -> str:
    """The format (``".gif"`` or ``".mp4"``) of output ``path``; raises
    :class:`AnimationError` for another extension, an odd mp4 ``size`` (H.264 with
    4:2:0 chroma needs even dimensions) or a GIF ``fps`` above 50 (GIF frame delays are
    whole centiseconds). ``field``/``size_field``/``fps_field`` name the inputs in the
    message."""
    ext = Path(path).suffix.lower()
    if ext not in FORMATS:
        shown = ext or "(none)"
        raise AnimationError(
            f"{field} {os.fspath(path)}: unsupported format '{shown}' "
            f"(accepted: {', '.join(FORMATS)})"
        )
    if ext == ".mp4" and size is not None and (size[0] % 2 or size[1] % 2):
        raise AnimationError(
            f"{size_field} {size[0]}x{size[1]}: mp4 needs an even width and height (pixels)"
        )
    if ext == ".gif" and fps is not None and fps > GIF_MAX_FPS:
        raise AnimationError(
            f"{fps_field} {fps}: a GIF plays at most {GIF_MAX_FPS} frames per second "
            "(its frame delays are whole centiseconds); write an .mp4"
        )
    return ext


# --- run folders ------------------------------------------------------------------


def load_run(run_dir: str | os.PathLike[str]) -> uamkit.Result:
    """The :class:`uamkit.Result` logged in ``run_dir`` by ``uamkit run … --out DIR``.

    Reads ``log.csv`` (the columns of :meth:`uamkit.Result.to_csv`), ``scenario.toml``
    and, if present, ``summary.json`` (metrics and controller name). Nothing is
    simulated. Raises :class:`AnimationError` for a missing folder or file or a log
    without the columns an animation needs.
    """
    folder = Path(run_dir)
    if not folder.is_dir():
        raise AnimationError(f"run folder '{folder}' not found")
    log, toml = folder / "log.csv", folder / "scenario.toml"
    for needed in (log, toml):
        if not needed.is_file():
            raise AnimationError(
                f"run folder '{folder}' has no {needed.name} "
                f"(write one with 'uamkit run SCENARIO --out {folder}')"
            )
    try:
        text = log.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise AnimationError(f"'{log}': not a uamkit log (not UTF-8 text)") from None
    except OSError as exc:
        raise AnimationError(f"'{log}': cannot be read ({exc.strerror or exc})") from None
    first, _, body = text.partition("\n")
    header = first.strip().split(",")
    if not body.strip():
        raise AnimationError(f"'{log}': expected rows of {len(header)} numbers, got none")
    try:
        table = np.loadtxt(io.StringIO(body), delimiter=",", ndmin=2, dtype=np.float64)
    except ValueError as exc:
        raise AnimationError(f"'{log}': not a uamkit log ({' '.join(str(exc).split())})") from exc
    if table.shape[1] != len(header):
        raise AnimationError(
            f"'{log}': expected rows of {len(header)} numbers, got {table.shape[1]}"
        )
    bad = np.argwhere(~np.isfinite(table))
    if bad.size:
        row, col = (int(i) for i in bad[0])
        raise AnimationError(
            f"'{log}': line {row + 2}, column '{header[col]}' is {float(table[row, col])!r} "
            "(expected finite numbers, as uamkit run writes)"
        )
    index = {name: i for i, name in enumerate(header)}
    data: dict[str, Any] = {}
    # The joint count of a torque-actuated arm: the theta_j columns present (0: prescribed).
    joints = sum(n in index for n in uamkit.component_names("theta"))
    for name in uamkit.Result.COLUMNS:
        # the CSV's header: t, x_x, …, q_w, …, theta_1, …
        names = uamkit.component_names(name, joints)
        missing = [n for n in names if n not in index]
        if missing:
            raise AnimationError(f"'{log}': column '{missing[0]}' missing")
        cols = [index[n] for n in names]
        if is_per_joint(name):
            data[name] = np.ascontiguousarray(table[:, cols].reshape(len(table), joints))
        else:
            data[name] = np.ascontiguousarray(
                table[:, cols[0]] if len(cols) == 1 else table[:, cols]
            )
    summary_path = folder / "summary.json"
    doc: dict[str, Any] = {}
    if summary_path.is_file():
        doc = dict(json.loads(summary_path.read_text(encoding="utf-8")))
    data["summary"] = dict(doc.get("summary", {}))
    data["inner_t"] = np.zeros(0)
    data["inner_input"] = np.zeros((0, 4))
    data["inner_saturated"] = np.zeros(0)
    try:
        scenario = uamkit.Scenario.from_path(toml)
    except uamkit.UamkitError as exc:
        raise AnimationError(f"'{toml}': {' '.join(str(exc).split())}") from exc
    controller = str(doc.get("controller") or scenario.controller)
    return uamkit.Result(data, scenario, controller)


# --- the animation ----------------------------------------------------------------


class FlightAnimation:
    """The figure of a flight animation and its per-frame update.

    ``FlightAnimation(result, options)`` builds the figure (Agg canvas, no pyplot);
    :meth:`draw_frame` sets every artist to frame ``i``. The artists are attributes, so
    their data can be checked (in scene coordinates, world minus ``origin``, see
    :meth:`draw_frame`): ``arm_line`` (o0 … on), ``ref_line``, ``payload_marker``,
    ``trail``, ``body_lines``, ``rotor_lines``, ``arrows`` (and the world-frame segments
    last drawn, ``arrow_segments``: shaft from the body origin, then two barbs),
    ``time_text``, ``pos_lines``, ``att_lines``; with a torque-actuated arm
    ``joint_lines`` (applied torque per joint) and ``joint_cmd_lines`` (commanded), both
    empty for a prescribed arm, and ``frame_saturated`` (per frame: a joint drive
    saturated in a log row since the previous frame's; all false when prescribed).
    """

    def __init__(self, result: uamkit.Result, options: Options | None = None) -> None:
        opts = options or Options()
        opts.check()
        self.result, self.options = result, opts
        t = np.asarray(result.t, dtype=np.float64)
        if t.shape[0] < 1:
            raise AnimationError("the run has no log rows")
        t0 = float(t[0]) if opts.start is None else float(opts.start)
        t1 = float(t[-1]) if opts.end is None else float(opts.end)
        if not (float(t[0]) <= t0 < t1 <= float(t[-1]) + 1e-9) and not (t0 == t1 == float(t[0])):
            raise AnimationError(
                f"time window [{t0:g}, {t1:g}] s must lie within the log "
                f"[{float(t[0]):g}, {float(t[-1]):g}] s with start < end"
            )
        frames = n_frames(t1 - t0, opts.fps, opts.speed)
        if limits.FRAMES.expected(frames) is not None:  # before any frame is allocated
            raise AnimationError(
                f"speed {opts.speed:g} at {opts.fps} fps over {t1 - t0:g} s gives {frames} "
                f"frames (expected at most {limits.FRAMES.hi}, {limits.FRAMES.meaning}: "
                "a larger speed, a lower fps or a shorter window)"
            )
        self.times = frame_times(t0, t1 - t0, opts.fps, opts.speed)
        self.rows = frame_rows(t, self.times)
        step = opts.speed / opts.fps
        self._decimals = max(1, math.ceil(-math.log10(step) - 1e-9)) if step < 1 else 1
        self._x = np.asarray(result.x, dtype=np.float64)
        self._rot = quat_to_rot(np.asarray(result.q, dtype=np.float64))
        self._arm_length = rotor_arm_length(result.scenario)
        mass = np.asarray(result.mass, dtype=np.float64)
        self._held = mass > base_mass(result.scenario) + 1e-9
        self._t = t
        # A torque-actuated arm: its logged angles (rad) and the rows with a drive saturated.
        self._joints = result.joints
        self._theta = np.asarray(result.theta, dtype=np.float64)
        saturated = np.asarray(result.joint_saturated, dtype=np.float64)
        rows_saturated = (
            np.any(saturated > 0.0, axis=1) if self._joints else np.zeros(len(t), dtype=bool)
        )
        # Frame i is saturated if any log row since the previous frame's is: a short
        # saturation between two frames still shows.
        since = np.concatenate([self.rows[:1], self.rows[:-1] + 1])
        since = np.minimum(since, self.rows)
        counts = np.concatenate([[0], np.cumsum(rows_saturated)])
        self.frame_saturated = counts[self.rows + 1] - counts[since] > 0
        self._build_figure()

    def __len__(self) -> int:
        return int(self.times.shape[0])

    # figure ------------------------------------------------------------------

    def _build_figure(self) -> None:
        r, opts = self.result, self.options
        w, h = opts.size
        # +0.25 px: the canvas and the writers truncate inches × dpi to whole pixels.
        fig = Figure(figsize=((w + 0.25) / _DPI, (h + 0.25) / _DPI), dpi=_DPI)
        FigureCanvasAgg(fig)
        self.figure = fig
        fs = float(np.clip(h / style.ANIM_FONT_PX_PER_POINT, *style.ANIM_FONT_RANGE))
        self._fs = fs
        # font sizes, pt, by use
        self._font = {use: fs * scale for use, scale in style.ANIM_FONT_SCALE.items()}
        ax = cast("Axes3D", fig.add_axes(style.ANIM_SCENE_RECT, projection="3d"))
        self.ax3d = ax
        x_ref = np.asarray(r.x_ref, dtype=np.float64)
        self._x_ref = x_ref
        (self.ref_line,) = ax.plot(
            *x_ref.T,
            **style.ANIM_REFERENCE,
            label="reference",
        )
        (self.trail,) = ax.plot(
            [],
            [],
            [],
            color=_C_TRAIL,
            **style.ANIM_TRAIL,
            label="flown",
        )
        self.body_lines: list[Line3D] = [
            ax.plot(
                [],
                [],
                [],
                color=_C_BODY,
                **style.ANIM_BODY,
            )[0]
            for _ in range(2)
        ]
        self.rotor_lines: list[Line3D] = [
            ax.plot(
                [],
                [],
                [],
                color=_C_ROTOR,
                **style.ANIM_ROTOR,
            )[0]
            for _ in range(4)
        ]
        (self.arm_line,) = ax.plot(
            [],
            [],
            [],
            color=_C_ARM,
            **style.ANIM_ARM,
            label="arm",
        )
        if self._joints:  # the legend entry of the saturated links
            ax.plot(
                [],
                [],
                [],
                color=_C_SATURATED,
                **{**style.ANIM_ARM, **style.ANIM_ARM_SATURATED},
                label="servo saturated",
            )
        (self.payload_marker,) = ax.plot(
            [],
            [],
            [],
            color=_C_PAYLOAD,
            ls="",
            **style.ANIM_PAYLOAD,
            label="payload",
        )
        from mpl_toolkits.mplot3d.art3d import Line3DCollection  # type: ignore[import-untyped,unused-ignore]

        # One degenerate segment each: add_collection3d needs points (limits are set below).
        empty = [np.zeros((2, 3))]
        self.arrows = {
            "force": Line3DCollection(
                empty,
                colors=_C_FORCE,
                **style.ANIM_ARROW,
                label="f_ext",
            ),
            "torque": Line3DCollection(
                empty,
                colors=_C_TORQUE,
                **style.ANIM_ARROW,
                label="τ_ext",
            ),
        }
        for coll in self.arrows.values():
            ax.add_collection3d(coll)
        self._setup_limits(x_ref)
        f_max = float(np.max(np.linalg.norm(r.f_ext, axis=1), initial=0.0))
        tau_max = float(np.max(np.linalg.norm(r.tau_ext, axis=1), initial=0.0))
        reach = _ARROW_FRACTION * self._half
        self._f_scale = reach / f_max if f_max > 0 else 0.0
        self._tau_scale = reach / tau_max if tau_max > 0 else 0.0
        self.arrows["force"].set_label(f"f_ext ≤ {f_max:.3g} N" if f_max > 0 else "_f_ext")
        self.arrows["torque"].set_label(f"τ_ext ≤ {tau_max:.3g} N·m" if tau_max > 0 else "_tau_ext")
        rel = " − body" if opts.camera == "follow" else ""
        ax.set_xlabel(f"x{rel} (m)", fontsize=fs, **style.ANIM_AXIS_LABEL)
        ax.set_ylabel(f"y{rel} (m)", fontsize=fs, **style.ANIM_AXIS_LABEL)
        ax.set_zlabel(f"z{rel} (m)", fontsize=fs, **style.ANIM_AXIS_LABEL)
        ax.tick_params(labelsize=self._font["ticks"], **style.ANIM_TICKS)
        for axis in (ax.xaxis, ax.yaxis, ax.zaxis):  # few tick labels: text is costly
            axis.set_major_locator(MaxNLocator(style.ANIM_MAX_TICKS))
        handles, labels = ax.get_legend_handles_labels()
        fig.legend(
            handles,
            labels,
            ncols=len(labels),
            fontsize=self._font["legend"],
            **style.ANIM_LEGEND,
        )
        title = f"{r.scenario.name} — {controller_label(r.controller)}"
        ax.text2D(
            *style.ANIM_TITLE_XY,
            title,
            transform=ax.transAxes,
            fontsize=fs,
            **style.ANIM_TITLE_TEXT,
        )
        self.time_text: Text = ax.text2D(
            *style.ANIM_TIME_XY,
            "",
            transform=ax.transAxes,
            fontsize=fs,
            **style.ANIM_TIME_TEXT,
        )
        rects = (
            style.ANIM_ACTUATED_PANELS
            if self._joints
            else (style.ANIM_POSITION_PANEL, style.ANIM_ATTITUDE_PANEL)
        )
        self.pos_lines = self._panel(
            rects[0],
            np.asarray(r.x - r.x_ref, dtype=np.float64),
            _POS_AXES,
            "position error (m)",
        )
        self._att_err = wrap(np.asarray(r.euler - r.euler_ref, dtype=np.float64))
        self.att_lines = self._panel(
            rects[1],
            self._att_err,
            _ATT_AXES,
            "attitude error (rad)",
        )
        self._pos_err = np.asarray(r.x - r.x_ref, dtype=np.float64)
        self.joint_lines: list[Line2D] = []
        self.joint_cmd_lines: list[Line2D] = []
        if self._joints:
            self._joint_panel(style.ANIM_ACTUATED_PANELS[2])

    def _joint_panel(self, rect: tuple[float, float, float, float]) -> None:
        """The joint torque panel: applied (solid, labelled ``τ1 … τn``) and commanded
        (dashed) torque of every joint, N·m, its limits those of both over the window."""
        r = self.result
        self._tau = np.asarray(r.tau_joint, dtype=np.float64)
        self._tau_cmd = np.asarray(r.tau_joint_cmd, dtype=np.float64)
        ax = self._panel_axes(
            rect, np.hstack([self._tau, self._tau_cmd]), "joint torque (N·m; -- commanded)"
        )
        for j in range(self._joints):
            colour = _JOINT_COLOURS[j % len(_JOINT_COLOURS)]
            trace = ax.plot([], [], color=colour, **style.ANIM_PANEL_TRACE, label=f"τ{j + 1}")
            self.joint_lines.append(trace[0])
            cmd = ax.plot([], [], color=colour, **style.ANIM_JOINT_COMMAND, label="_cmd")
            self.joint_cmd_lines.append(cmd[0])
        ax.legend(fontsize=self._font["panel_legend"], **style.ANIM_PANEL_LEGEND)

    def _panel(
        self,
        rect: tuple[float, float, float, float],
        err: FloatArray,
        names: Sequence[str],
        title: str,
    ) -> list[Line2D]:
        ax = self._panel_axes(rect, err, title)
        lines = [
            ax.plot([], [], color=c, **style.ANIM_PANEL_TRACE, label=n)[0]
            for c, n in zip(_AXIS_COLOURS, names, strict=True)
        ]
        ax.legend(fontsize=self._font["panel_legend"], **style.ANIM_PANEL_LEGEND)
        return lines

    def _panel_axes(
        self, rect: tuple[float, float, float, float], err: FloatArray, title: str
    ) -> Any:
        """A time panel's axes: the frames' time span, a symmetric range 10 % above the
        largest ``|err|`` over the window's rows (±1e-3 when all zero), title and grid."""
        fig, fs, font = self.figure, self._fs, self._font
        ax = fig.add_axes(rect)
        lo = float(self.times[0])
        hi = float(self.times[-1]) if len(self.times) > 1 else lo + 1.0
        ax.set_xlim(lo, hi)
        rows = slice(int(self.rows[0]), int(self.rows[-1]) + 1)
        m = float(np.max(np.abs(err[rows]), initial=0.0))
        m = m * 1.1 if m > 0 else 1e-3
        ax.set_ylim(-m, m)
        ax.set_title(title, fontsize=fs)
        ax.set_xlabel("t (s)", fontsize=font["panel_xlabel"], **style.ANIM_PANEL_XLABEL)
        ax.tick_params(labelsize=font["panel_ticks"])
        ax.grid(**style.ANIM_PANEL_GRID)
        return ax

    def _setup_limits(self, x_ref: FloatArray) -> None:
        opts = self.options
        if opts.camera == "follow":
            self._half = float(opts.span)
            self._set_limits(np.zeros(3))
        else:
            rows = slice(int(self.rows[0]), int(self.rows[-1]) + 1)
            pts = np.vstack([x_ref[rows], self._x[rows]])
            lo, hi = pts.min(axis=0), pts.max(axis=0)
            self._centre = 0.5 * (lo + hi)
            self._half = float(max(0.5 * np.max(hi - lo), 0.0) + 0.6)
            self._set_limits(self._centre)
        self.ax3d.set_box_aspect((1.0, 1.0, 1.0))

    def _set_limits(self, centre: FloatArray) -> None:
        h = self._half
        self.ax3d.set_xlim(centre[0] - h, centre[0] + h)
        self.ax3d.set_ylim(centre[1] - h, centre[1] + h)
        self.ax3d.set_zlim(centre[2] - h, centre[2] + h)

    # frames ------------------------------------------------------------------

    def arm_world(self, k: int) -> FloatArray:
        """World positions (m) of the mount o0 and the DH frame origins o1 … on at log
        row ``k``: the core's :func:`uamkit.arm_points` at ``t[k]`` (at the logged angles
        ``theta[k]`` for a torque-actuated arm), moved by the pose."""
        theta = self._theta[k] if self._joints else None
        p_body = np.asarray(uamkit.arm_points(self.result.scenario, float(self._t[k]), theta))
        return cast(FloatArray, self._x[k] + p_body @ self._rot[k].T)

    def draw_frame(self, i: int) -> None:
        """Sets every artist to frame ``i`` (log row ``rows[i]``).

        Artists hold scene coordinates ``p_W - origin`` (m): ``origin`` is zero with the
        fixed camera and the body position ``x[k]`` with the following one (the axes then
        stay put, in body-centred coordinates, and the world moves past them).
        """
        k = int(self.rows[i])
        x, rot = self._x[k], self._rot[k]
        follow = self.options.camera == "follow"
        self.origin = x.copy() if follow else np.zeros(3)
        o = self.origin
        trail = self._x[int(self.rows[0]) : k + 1] - o
        if follow:
            self.ref_line.set_data_3d(*self._inside(self._x_ref - o).T)
            trail = self._inside(trail)
        self.trail.set_data_3d(*trail.T)
        corners = frame_corners(self._arm_length)
        body = x - o + corners @ rot.T
        self.body_lines[0].set_data_3d(*body[0:2].T)
        self.body_lines[1].set_data_3d(*body[2:4].T)
        circle = rotor_circle(self._arm_length, 17)
        for line, c in zip(self.rotor_lines, corners, strict=True):
            line.set_data_3d(*(x - o + (c + circle) @ rot.T).T)
        arm = self.arm_world(k) - o
        self.arm_line.set_data_3d(*arm.T)
        if self._joints:
            saturated = bool(self.frame_saturated[i])
            self.arm_line.set_color(_C_SATURATED if saturated else _C_ARM)
            look = style.ANIM_ARM_SATURATED if saturated else style.ANIM_ARM
            self.arm_line.set_linewidth(look["lw"])
        if self._held[k]:
            self.payload_marker.set_data_3d([arm[-1, 0]], [arm[-1, 1]], [arm[-1, 2]])
        else:
            self.payload_marker.set_data_3d([], [], [])
        f = np.asarray(self.result.f_ext[k], dtype=np.float64) * self._f_scale
        tau = rot @ np.asarray(self.result.tau_ext[k], dtype=np.float64) * self._tau_scale
        self.arrow_segments = {
            "force": arrow_segments(x, f),
            "torque": arrow_segments(x, tau),
        }
        for name, segs in self.arrow_segments.items():
            self.arrows[name].set_segments([seg - o for seg in segs])
        speed = self.options.speed
        rate = "real time" if speed == 1.0 else f"×{speed:g}"
        text = f"t = {self.times[i]:.{self._decimals}f} s  ({rate})"
        if follow:
            text += f"\nbody at ({x[0]:.2f}, {x[1]:.2f}, {x[2]:.2f}) m"
        self.time_text.set_text(text)
        rows = slice(int(self.rows[0]), k + 1)
        for j, line in enumerate(self.pos_lines):
            line.set_data(self._t[rows], self._pos_err[rows, j])
        for j, line in enumerate(self.att_lines):
            line.set_data(self._t[rows], self._att_err[rows, j])
        for j, (applied, cmd) in enumerate(
            zip(self.joint_lines, self.joint_cmd_lines, strict=True)
        ):
            applied.set_data(self._t[rows], self._tau[rows, j])
            cmd.set_data(self._t[rows], self._tau_cmd[rows, j])

    def _inside(self, pts: FloatArray) -> FloatArray:
        """The points of the polyline ``pts`` inside the view cube, a NaN row (a break in
        the line) wherever points outside were left out."""
        idx = np.flatnonzero(np.all(np.abs(pts) <= self._half, axis=1))
        if idx.size == 0:
            return np.zeros((0, 3))
        breaks = np.flatnonzero(np.diff(idx) > 1) + 1
        out: FloatArray = np.insert(pts[idx], breaks, np.nan, axis=0)
        return out

    def _dynamic(self) -> tuple[list[Any], list[Any]]:
        """The artists that change per frame: (3-D scene, 2-D overlay and panels)."""
        scene: list[Any] = [self.ref_line] if self.options.camera == "follow" else []
        scene += [
            self.trail,
            *self.body_lines,
            *self.rotor_lines,
            self.arm_line,
            self.payload_marker,
            *self.arrows.values(),
        ]
        joints = [*self.joint_lines, *self.joint_cmd_lines]
        return scene, [self.time_text, *self.pos_lines, *self.att_lines, *joints]

    def _prepare(self) -> None:
        """Draws the static background once (blitting): the panels' axes, ticks and
        legends, the figure legend, the 3-D axes (fixed limits with either camera) and,
        with the fixed camera, the reference path."""
        scene, overlay = self._dynamic()
        for a in (*scene, *overlay):
            a.set_animated(True)
        canvas: Any = self.figure.canvas  # FigureCanvasAgg (its blitting API is untyped)
        canvas.draw()
        self._background = canvas.copy_from_bbox(self.figure.bbox)

    def frame_rgb(self, i: int) -> NDArray[np.uint8]:
        """Frame ``i`` rendered, as an ``(height, width, 3)`` RGB array (uint8)."""
        if getattr(self, "_background", None) is None:
            self._prepare()
        self.draw_frame(i)
        canvas: Any = self.figure.canvas  # FigureCanvasAgg (its blitting API is untyped)
        canvas.restore_region(self._background)
        scene, overlay = self._dynamic()
        for a in scene:
            if hasattr(a, "do_3d_projection"):
                a.do_3d_projection()
            self.ax3d.draw_artist(a)
        for a in overlay:
            cast(Any, a.axes).draw_artist(a)
        rgb: NDArray[np.uint8] = np.asarray(canvas.buffer_rgba())[..., :3].copy()
        return rgb


# --- writers ----------------------------------------------------------------------


def _palette_image() -> PILImage.Image:
    """A fixed 256-entry GIF palette: greys, and every drawing colour blended with white
    (anti-aliasing). One palette for all frames keeps colours steady and lets Pillow
    store only the changed part of each frame."""
    from matplotlib.colors import to_rgb
    from PIL import Image

    bases = [_C_TRAIL, _C_ARM, _C_PAYLOAD, _C_FORCE, _C_TORQUE, *_AXIS_COLOURS, _C_ROTOR]
    bases += [_C_SATURATED, *_JOINT_COLOURS]  # already among them: the palette is unchanged
    colours: list[tuple[int, int, int]] = []
    for g in np.linspace(0.0, 1.0, 40):
        v = round(255 * float(g))
        colours.append((v, v, v))
    for name in dict.fromkeys(bases):
        rgb = np.array(to_rgb(name))
        for a in np.linspace(1.0, 0.1, 18):
            c = a * rgb + (1.0 - a)
            colours.append((round(255 * c[0]), round(255 * c[1]), round(255 * c[2])))
    unique = list(dict.fromkeys(colours))[:256]
    flat = [v for c in unique for v in c]
    flat += [0] * (768 - len(flat))
    pal = Image.new("P", (1, 1))
    pal.putpalette(flat)
    return pal


class _GifSink:
    """GIF encoding with Pillow: every frame quantised to one fixed palette (1 byte per
    pixel kept until the file is written)."""

    def __init__(self, path: Path, fps: int) -> None:
        self.path, self.fps = path, fps
        self._palette = _palette_image()
        self._frames: list[PILImage.Image] = []

    def add(self, rgb: NDArray[np.uint8]) -> None:
        from PIL import Image

        img = Image.fromarray(rgb)
        self._frames.append(img.quantize(palette=self._palette, dither=Image.Dither.NONE))

    def abort(self) -> None:
        self._frames.clear()

    def close(self) -> None:
        first, *rest = self._frames
        first.save(
            self.path,
            format="GIF",
            save_all=True,
            append_images=rest,
            duration=1000.0 / self.fps,
            loop=0,
            optimize=False,
        )


class _Mp4Sink:
    """H.264 MP4 encoding by the ffmpeg binary of imageio-ffmpeg (frames piped as RGB)."""

    def __init__(self, path: Path, fps: int, size: tuple[int, int]) -> None:
        import imageio_ffmpeg

        self._gen = imageio_ffmpeg.write_frames(
            str(path),
            size,
            fps=fps,
            codec="libx264",
            pix_fmt_in="rgb24",
            pix_fmt_out="yuv420p",
            quality=style.MP4_QUALITY,
            macro_block_size=2,
        )
        self._gen.send(None)

    def add(self, rgb: NDArray[np.uint8]) -> None:
        self._gen.send(np.ascontiguousarray(rgb))

    def close(self) -> None:
        self._gen.close()

    def abort(self) -> None:
        self._gen.close()


def _check_ffmpeg() -> None:
    try:
        import imageio_ffmpeg
    except ImportError as exc:
        raise AnimationError(
            "mp4 output needs imageio-ffmpeg: pip install 'uamkit[animation]' (or write a .gif)"
        ) from exc
    imageio_ffmpeg.get_ffmpeg_exe()


def render(
    result: uamkit.Result,
    out: str | os.PathLike[str],
    options: Options | None = None,
    *,
    progress: bool = False,
) -> Path:
    """Renders the flight of ``result`` into ``out`` (``.gif`` or ``.mp4``).

    ``options``: see :class:`Options` (fps, speed, size in pixels, camera, time window).
    ``progress`` shows a tqdm bar on stderr. Returns the path written. Raises
    :class:`AnimationError` for bad options or an unsupported extension (before any
    drawing).

    Frames are composed by blitting (the static background is drawn once) and piped to
    the encoder: Pillow for GIF, the ffmpeg binary of imageio-ffmpeg for MP4 (H.264,
    yuv420p). matplotlib's own movie writers re-render the whole figure per frame.
    """
    opts = options or Options()
    opts.check()
    ext = check_output(out, opts.size, fps=opts.fps)
    path = Path(out)
    if ext == ".mp4":
        _check_ffmpeg()
    anim = FlightAnimation(result, opts)
    path.parent.mkdir(parents=True, exist_ok=True)
    # Encoded into a hidden sibling and renamed over `path` at the end: an interruption
    # or a full disk leaves the previous file (or none), never a half-written one.
    with atomic_path(path) as tmp:
        sink: _GifSink | _Mp4Sink = (
            _GifSink(tmp, opts.fps) if ext == ".gif" else _Mp4Sink(tmp, opts.fps, opts.size)
        )
        with progress_bar(len(anim), f"render {path.name}", "frame", progress) as bar:
            try:
                for i in range(len(anim)):
                    sink.add(anim.frame_rgb(i))
                    bar.update()
            except BaseException:
                sink.abort()
                raise
            sink.close()
    return path


def render_run(
    run_dir: str | os.PathLike[str],
    out: str | os.PathLike[str],
    options: Options | None = None,
    *,
    progress: bool = False,
) -> Path:
    """Renders the run logged in ``run_dir`` (see :func:`load_run`) into ``out``: the
    flight of one logged run, for a report. Nothing is re-simulated."""
    opts = options or Options()
    opts.check()
    check_output(out, opts.size, fps=opts.fps)
    return render(load_run(run_dir), out, opts, progress=progress)
