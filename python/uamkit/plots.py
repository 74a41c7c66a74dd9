"""Figures of uamkit runs: the paper's Figs. 2–5, a 3-D path with the arm, one run's set.

Every function takes :class:`uamkit.Result` objects and returns a
:class:`matplotlib.figure.Figure` built directly (no ``pyplot``, so no global figure
state leaks and no GUI backend is needed); :func:`save` writes it as PNG with the Agg
renderer.

Frames and units follow SPEC §1: positions ``x`` in the world frame W (ENU, z up), m;
Euler angles ZYX (φ, θ, ψ), rad; moments ``f_hat`` and ``tau_ext`` in the body frame B,
N·m; time in s.

The baseline "[23]" is our reconstruction (SPEC §5b): the paper publishes no equations
for it. Every figure that shows it says so in a footnote.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from numpy.typing import NDArray

import uamkit
from uamkit import style

if TYPE_CHECKING:
    from mpl_toolkits.mplot3d.axes3d import Axes3D  # type: ignore[import-untyped,unused-ignore]

    from uamkit import Result

__all__ = [
    "BASELINE_NOTE",
    "DPI",
    "attitude_figure",
    "controller_label",
    "estimate_axes_figure",
    "estimate_figure",
    "joint_torque_figure",
    "path3d_figure",
    "position_figure",
    "quat_to_rot",
    "run_figures",
    "save",
]

#: Resolution of saved PNGs, dots per inch.
DPI = 150

#: Footnote on every figure that shows the baseline.
BASELINE_NOTE = (
    'Baseline "[23]" is our reconstruction (SPEC §5b): the paper gives no equations for it.'
)

_COLOURS = {"proposed": "tab:blue", "baseline": "tab:orange"}
_FALLBACK = ("tab:green", "tab:red", "tab:purple", "tab:brown", "tab:pink")
_POS_AXES = ("x", "y", "z")
_ATT_AXES = ("φ", "θ", "ψ")
_ATT_REF = {"proposed": "Φ_r", "baseline": "Φ_0"}

FloatArray = NDArray[np.float64]


def controller_label(name: str) -> str:
    """Legend label of a controller type name (``"proposed"``, ``"baseline"``, …)."""
    if name == "proposed":
        return "Proposed"
    if name == "baseline":
        return "Baseline [23] (our reconstruction)"
    return name


def _colour(name: str, index: int) -> str:
    return _COLOURS.get(name, _FALLBACK[index % len(_FALLBACK)])


def _agg_figure(size: tuple[float, float]) -> Figure:
    """A constrained-layout figure of ``size`` inches on its own Agg canvas (no pyplot)."""
    fig = Figure(figsize=size, **style.FIGURE_LAYOUT)
    FigureCanvasAgg(fig)
    return fig


def _reference_line(ax: Axes, t: np.ndarray, y: np.ndarray, label: str) -> None:
    """A reference or true-value trace: black, dashed, in the reference style."""
    ax.plot(t, y, "k--", **style.REFERENCE, label=label)


def _new_figure(
    n_rows: int,
    *,
    width: float = style.PANELS_WIDTH,
    row_height: float = style.PANEL_HEIGHT,
) -> tuple[Figure, list[Axes]]:
    """A figure with ``n_rows`` stacked panels sharing the time axis (sizes in inches)."""
    fig = _agg_figure((width, row_height * n_rows + style.PANELS_EXTRA_HEIGHT))
    axes = fig.subplots(n_rows, 1, sharex=True, squeeze=False)[:, 0]
    return fig, list(axes)


def _shows_baseline(results: Sequence[Result]) -> bool:
    return any(r.controller == "baseline" for r in results)


def _footnote(fig: Figure) -> None:
    """The baseline note under the panels (laid out by the constrained-layout engine)."""
    fig.supxlabel(BASELINE_NOTE, **style.FOOTNOTE)


def _unique_legend_entries(axes: Sequence[Axes]) -> tuple[list[Any], list[str]]:
    """Handles and labels of all ``axes``, first occurrence of each label kept."""
    entries: dict[str, Any] = {}
    for ax in axes:
        handles, labels = ax.get_legend_handles_labels()
        for h, lab in zip(handles, labels, strict=True):
            entries.setdefault(lab, h)
    return list(entries.values()), list(entries.keys())


def _legend_below(
    ax: Axes,
    handles: Sequence[Any],
    labels: Sequence[str],
    *,
    ncols: int,
    place: style.Style = style.LEGEND_BELOW_PANELS,
) -> None:
    """A legend centred under ``ax`` (the constrained layout makes room for it), placed
    and styled by ``place``."""
    ax.legend(handles, labels, ncols=min(len(labels), ncols), **place)


def _finish(
    fig: Figure,
    axes: Sequence[Axes],
    title: str,
    results: Sequence[Result],
    *,
    shared_legend: bool = True,
) -> Figure:
    """Time label, grids, legend (one for the figure, or one per panel), title, note."""
    axes[-1].set_xlabel("t (s)")
    for ax in axes:
        ax.grid(**style.GRID)
        if not shared_legend:
            ax.legend(**style.PANEL_LEGEND)
    if shared_legend:
        handles, labels = _unique_legend_entries(axes[:1])
        _legend_below(axes[-1], handles, labels, ncols=2)
    fig.suptitle(title)
    if _shows_baseline(results):
        _footnote(fig)
    return fig


def _label_panel(ax: Axes, ylabel: str, title: str) -> None:
    """A time panel's y-axis label and its title, at the left in the panel-title style."""
    ax.set_ylabel(ylabel)
    ax.set_title(title, **style.PANEL_TITLE, loc="left")


def _overlay(ax: Axes, r: Result, column: str, i: int, colour: str) -> None:
    """The measured stream ``column`` (SPEC §10: what the controller saw) as thin dots."""
    ax.plot(
        r.t,
        getattr(r, column)[:, i],
        color=colour,
        **style.SENSED,
        label=f"{controller_label(r.controller)}: sensed",
    )


def position_figure(
    results: Sequence[Result], *, title: str | None = None, measured: bool = False
) -> Figure:
    """Position tracking per axis (paper Fig. 2): x, y, z (W, m) against ``X_d``.

    The reference is drawn once, from the first result (all paper runs share ``X_d``).
    With ``measured=True`` the position the controllers saw (``x_m``, SPEC §10) is
    overlaid, dotted, on each true trace.
    """
    if not results:
        raise ValueError("position_figure needs at least one result")
    fig, axes = _new_figure(3)
    ref = results[0]
    for i, ax in enumerate(axes):
        _reference_line(ax, ref.t, ref.x_ref[:, i], "reference X_d")
        for j, r in enumerate(results):
            ax.plot(
                r.t,
                r.x[:, i],
                color=_colour(r.controller, j),
                **style.TRACE,
                label=controller_label(r.controller),
            )
            if measured:
                _overlay(ax, r, "x_m", i, _colour(r.controller, j))
        _label_panel(
            ax, f"{_POS_AXES[i]} (m)", f"({'abc'[i]}) position tracking on the {_POS_AXES[i]} axis"
        )
    return _finish(fig, axes, title or f"Position tracking — {ref.scenario.name}", results)


def attitude_figure(
    results: Sequence[Result], *, title: str | None = None, measured: bool = False
) -> Figure:
    """Attitude tracking per axis (paper Figs. 3–4): φ, θ, ψ (rad, ZYX Euler).

    Each controller is drawn against its *own* attitude reference (``Φ_r`` for the
    proposed controller, ``Φ_0`` for the baseline), as in the RMSE of Tables 3–4.
    With ``measured=True`` the attitude the controllers saw (``euler_m``: sensed or
    estimated, SPEC §10) is overlaid, dotted.
    """
    if not results:
        raise ValueError("attitude_figure needs at least one result")
    fig, axes = _new_figure(3)
    for i, ax in enumerate(axes):
        for j, r in enumerate(results):
            c = _colour(r.controller, j)
            ref_name = _ATT_REF.get(r.controller)
            ref_label = f"reference {ref_name}" if ref_name else "reference"
            ax.plot(
                r.t,
                r.euler_ref[:, i],
                color=c,
                **style.ATTITUDE_REFERENCE,
                label=f"{controller_label(r.controller)}: {ref_label}",
            )
            ax.plot(
                r.t,
                r.euler[:, i],
                color=c,
                **style.TRACE,
                label=f"{controller_label(r.controller)}: true attitude",
            )
            if measured:
                _overlay(ax, r, "euler_m", i, c)
        _label_panel(
            ax, f"{_ATT_AXES[i]} (rad)", f"({'abc'[i]}) tracking of the angle {_ATT_AXES[i]}"
        )
    return _finish(fig, axes, title or f"Attitude tracking — {results[0].scenario.name}", results)


def joint_torque_figure(
    result: Result, torque_max: Sequence[float], *, title: str | None = None
) -> Figure:
    """Joint torques of a torque-actuated arm (SPEC §11), one panel per joint: the arm
    controller's command ``tau_joint_cmd`` and the torque the drive applied
    ``tau_joint`` (N·m), with the drive's band ``±torque_max[j]`` (N·m, one per joint).

    Where the command leaves the band the drive saturates and the applied torque stays
    on its edge.
    """
    n = int(result.tau_joint.shape[1])
    if n == 0:
        raise ValueError("joint_torque_figure needs a torque-actuated run (no joint columns)")
    if len(torque_max) != n:
        raise ValueError(f"torque_max has {len(torque_max)} values, the run has {n} joints")
    fig, axes = _new_figure(n)
    colour = _colour(result.controller, 0)
    for j, ax in enumerate(axes):
        band = float(torque_max[j])
        for sign in (1.0, -1.0):
            _reference_line(ax, result.t, np.full_like(result.t, sign * band), "±τ_max")
        ax.plot(
            result.t,
            result.tau_joint_cmd[:, j],
            color="tab:red",
            **style.ATTITUDE_REFERENCE,
            label="command τ_cmd",
        )
        ax.plot(result.t, result.tau_joint[:, j], color=colour, **style.TRACE, label="applied τ")
        _label_panel(ax, f"τ_{j + 1} (N·m)", f"({'abcdefgh'[j]}) joint {j + 1}")
    name = result.scenario.name
    return _finish(fig, axes, title or f"Joint torques — {name}", [result])


def _settling_line(ax: Axes, r: Result, colour: str) -> None:
    """Marks the run's ``estimate_settling`` time (s) with a dotted vertical line."""
    ts = r.summary().get("estimate_settling")
    if ts is not None:
        ax.axvline(
            float(ts),
            color=colour,
            **style.SETTLING,
            label=f"{controller_label(r.controller)}: settled at {float(ts):.2f} s",
        )


def estimate_figure(
    panels: Mapping[str, Sequence[Result]], *, axis: int = 0, title: str | None = None
) -> Figure:
    """Disturbance-moment estimate against the truth (paper Fig. 5).

    One panel per entry of ``panels`` (panel title → results, e.g. both controllers in
    one scenario). Each panel shows the controller's estimate ``f_hat[:, axis]`` of
    ``f_da`` and the true external moment ``tau_ext[:, axis]`` (B, N·m), and a dotted
    line at each run's ``estimate_settling`` time.
    """
    if not panels:
        raise ValueError("estimate_figure needs at least one panel")
    everything = [r for rs in panels.values() for r in rs]
    fig, axes = _new_figure(len(panels), row_height=style.ESTIMATE_PANEL_HEIGHT)
    k = axis + 1
    for ax, (panel_title, results) in zip(axes, panels.items(), strict=True):
        if results:
            first = results[0]
            _reference_line(ax, first.t, first.tau_ext[:, axis], f"true τ_ext,{k}")
        for j, r in enumerate(results):
            c = _colour(r.controller, j)
            ax.plot(
                r.t,
                r.f_hat[:, axis],
                color=c,
                **style.TRACE,
                label=f"{controller_label(r.controller)}: estimate of f_da,{k}",
            )
            if r.controller == "proposed":
                # Its torque holds + m Δ̂ − f̂: the moment it compensates in all.
                total = r.f_hat[:, axis] - r.mass * r.delta_hat[:, axis]
                ax.plot(
                    r.t,
                    total,
                    color=c,
                    **style.COMPENSATION,
                    label=f"{controller_label(r.controller)}: total compensation f̂_{k} − m Δ̂_{k}",
                )
            _settling_line(ax, r, c)
        _label_panel(ax, f"f_da,{k} (N·m)", panel_title)
    return _finish(
        fig, axes, title or f"Estimate of f_da,{k} (body frame)", everything, shared_legend=False
    )


def estimate_axes_figure(result: Result, *, title: str | None = None) -> Figure:
    """All three axes of one run's moment estimate ``f_hat`` against ``tau_ext`` (B, N·m)."""
    fig, axes = _new_figure(3)
    label = controller_label(result.controller)
    for i, ax in enumerate(axes):
        _reference_line(ax, result.t, result.tau_ext[:, i], "true τ_ext")
        ax.plot(
            result.t,
            result.f_hat[:, i],
            color=_colour(result.controller, 0),
            **style.TRACE,
            label=f"{label}: estimate f̂ of f_da",
        )
        ax.set_ylabel(f"f_da,{i + 1} (N·m)")
    return _finish(fig, axes, title or f"Moment estimate — {result.scenario.name}", [result])


def quat_to_rot(q: FloatArray) -> FloatArray:
    """Rotation matrices (body → world) of unit quaternions ``q = [w, x, y, z]``.

    ``q`` has shape ``(4,)`` or ``(n, 4)``; the result ``(3, 3)`` or ``(n, 3, 3)``.
    The quaternion is normalised first.
    """
    qa = np.asarray(q, dtype=np.float64)
    qn = qa / np.linalg.norm(qa, axis=-1, keepdims=True)
    w, x, y, z = (qn[..., i] for i in range(4))
    rows = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ]
    return np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)


def _arm_world(result: Result, k: int) -> FloatArray:
    """World positions (m, W) of the arm's frame origins o0..o4 at log row ``k`` (at the
    logged joint angles ``theta[k]`` for a torque-actuated arm, else the prescribed ones)."""
    theta = result.theta[k] if result.joints else None
    p_body = np.asarray(
        uamkit.arm_points(result.scenario, float(result.t[k]), theta), dtype=np.float64
    )
    rot = quat_to_rot(result.q[k])
    return cast(FloatArray, result.x[k] + p_body @ rot.T)


def _rotor_cross(result: Result, k: int, arm_length: float) -> list[FloatArray]:
    """Two world-frame segments (m) of the X-frame of the body at log row ``k``."""
    rot = quat_to_rot(result.q[k])
    d = arm_length / np.sqrt(2.0)
    segs = []
    for a, b in (((d, d, 0.0), (-d, -d, 0.0)), ((d, -d, 0.0), (-d, d, 0.0))):
        pts = np.array([a, b]) @ rot.T + result.x[k]
        segs.append(cast(FloatArray, pts))
    return segs


def path3d_figure(
    results: Sequence[Result],
    *,
    n_arm: int = 6,
    arm_length: float = 0.225,
    title: str | None = None,
) -> Figure:
    """3-D reference and flown paths (W, m), with the body and arm at ``n_arm`` instants.

    Every result's flown path is drawn; the reference ``X_d``, the body and the arm are
    drawn for the first result. The arm's frame origins come from
    :func:`uamkit.arm_points` (B) and are moved to W with the logged attitude and
    position: ``p_W = x + R(q) p_B``. The body is drawn as an X-frame of half-diagonal
    ``arm_length`` (m), for scale only.
    """
    if not results:
        raise ValueError("path3d_figure needs at least one result")
    fig = _agg_figure(style.PATH3D_SIZE)
    ax = cast("Axes3D", fig.add_subplot(projection="3d"))
    first = results[0]
    ax.plot(
        first.x_ref[:, 0],
        first.x_ref[:, 1],
        first.x_ref[:, 2],
        "k--",
        **style.PATH_REFERENCE,
        label="reference X_d",
    )
    for j, r in enumerate(results):
        ax.plot(
            r.x[:, 0],
            r.x[:, 1],
            r.x[:, 2],
            color=_colour(r.controller, j),
            **style.PATH_FLOWN,
            label=f"flown path ({controller_label(r.controller)})",
        )
    _draw_arm_instants(ax, first, n_arm, arm_length)
    pts = np.vstack([first.x_ref, *(r.x for r in results)])
    span = np.maximum(np.ptp(pts, axis=0), 0.5)
    ax.set_box_aspect((float(span[0]), float(span[1]), float(span[2])))
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    handles, labels = _unique_legend_entries([ax])
    _legend_below(ax, handles, labels, ncols=3, place=style.LEGEND_BELOW_3D)
    fig.suptitle(title or f"3-D path and arm — {first.scenario.name}")
    if _shows_baseline(results):
        _footnote(fig)
    return fig


def _draw_arm_instants(ax: Axes3D, result: Result, n_arm: int, arm_length: float) -> None:
    """Draws body X-frame and arm o0..o4 (W, m) of ``result`` at ``n_arm`` even instants."""
    rows = np.unique(np.linspace(0, len(result.t) - 1, max(n_arm, 1)).round().astype(int))
    for n, k in enumerate(int(k) for k in rows):
        arm = _arm_world(result, k)
        ax.plot(
            arm[:, 0],
            arm[:, 1],
            arm[:, 2],
            **style.PATH_ARM,
            label="arm o0–o4" if n == 0 else None,
        )
        ax.scatter(
            [arm[-1, 0]],
            [arm[-1, 1]],
            [arm[-1, 2]],
            **style.PATH_END_EFFECTOR,
            label="end effector / payload" if n == 0 else None,
        )
        for m, seg in enumerate(_rotor_cross(result, k, arm_length)):
            ax.plot(
                seg[:, 0],
                seg[:, 1],
                seg[:, 2],
                **style.PATH_BODY,
                label="body (X-frame)" if n == 0 and m == 0 else None,
            )
        ax.text(
            arm[0, 0],
            arm[0, 1],
            arm[0, 2] + 0.15,
            f"{result.t[k]:.0f} s",
            **style.PATH_INSTANT_LABEL,
        )


def save(fig: Figure, path: str | Path, *, dpi: int = DPI) -> Path:
    """Writes ``fig`` as a PNG at ``dpi`` (creating the parent folder) and returns the path.

    The file is written atomically (:func:`uamkit.output.atomic_path`): a full disk or an
    interruption leaves the previous file, never a truncated PNG."""
    from uamkit.output import atomic_path

    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(out) as tmp:
        fig.savefig(tmp, dpi=dpi, format="png")
    return out


def run_figures(result: Result, out_dir: str | Path) -> list[Path]:
    """The figure set of one run, written into ``out_dir``; returns the paths.

    ``position.png``, ``attitude.png``, ``estimate.png`` (all three moment axes) and
    ``path3d.png``.
    """
    out = Path(out_dir)
    figures = {
        "position.png": position_figure([result]),
        "attitude.png": attitude_figure([result]),
        "estimate.png": estimate_axes_figure(result),
        "path3d.png": path3d_figure([result]),
    }
    return [save(fig, out / name) for name, fig in figures.items()]
