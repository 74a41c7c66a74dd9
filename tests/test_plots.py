"""``uamkit.plots``: what each curve holds, its label and the figure's texts (found by
mutation testing, TESTING.md). Curves are read back with ``get_xydata()`` and compared
with the columns of the run they should show."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

import uamkit
from uamkit import plots

PROPOSED = "Proposed"
BASELINE = "Baseline [23] (our reconstruction)"
BLUE, ORANGE = "tab:blue", "tab:orange"


@pytest.fixture(scope="module")
def s1() -> list[uamkit.Result]:
    """Both controllers on the first attitude scenario, 5 s (501 rows)."""
    return uamkit.run_batch(
        [("paper-attitude-s1", c, {"duration": 5.0}) for c in ("proposed", "baseline")]
    )


@pytest.fixture(scope="module")
def pos() -> list[uamkit.Result]:
    return uamkit.run_batch(
        [("paper-position", c, {"duration": 3.0}) for c in ("proposed", "baseline")]
    )


def with_summary(r: uamkit.Result, **metrics: Any) -> uamkit.Result:
    """A copy of ``r`` whose summary has ``metrics`` replaced."""
    data: dict[str, Any] = {
        name: getattr(r, name)
        for name in (*uamkit.Result.COLUMNS, "inner_t", "inner_input", "inner_saturated")
    }
    data["summary"] = {**r.summary(), **metrics}
    return uamkit.Result(data, r.scenario, r.controller)


def xy(ax: Axes, k: int) -> np.ndarray:
    return np.asarray(ax.lines[k].get_xydata())


def curve(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    return np.column_stack([t, y])


def labels(ax: Axes) -> list[str]:
    return [str(ln.get_label()) for ln in ax.lines]


def suptitle(fig: Figure) -> str:
    return fig.get_suptitle()


def footnote(fig: Figure) -> str | None:
    sup = fig._supxlabel  # type: ignore[attr-defined]
    return None if sup is None else str(sup.get_text())


def legend_texts(ax: Axes) -> list[str]:
    leg = ax.get_legend()
    assert leg is not None
    return [t.get_text() for t in leg.get_texts()]


def test_controller_labels_and_colours() -> None:
    assert plots.controller_label("proposed") == PROPOSED
    assert plots.controller_label("baseline") == BASELINE
    assert plots.controller_label("se3") == "se3"
    assert plots._colour("proposed", 3) == BLUE and plots._colour("baseline", 0) == ORANGE
    assert [plots._colour("x", i) for i in (0, 1, 4, 5, 6)] == [
        "tab:green",
        "tab:red",
        "tab:pink",
        "tab:green",
        "tab:red",
    ]


def test_figures_without_results_are_refused() -> None:
    for fn, name in (
        (plots.position_figure, "position_figure"),
        (plots.attitude_figure, "attitude_figure"),
        (plots.path3d_figure, "path3d_figure"),
    ):
        with pytest.raises(ValueError) as e:
            fn([])
        assert str(e.value) == f"{name} needs at least one result"
    with pytest.raises(ValueError) as e:
        plots.estimate_figure({})
    assert str(e.value) == "estimate_figure needs at least one panel"


def test_panels_share_the_time_axis_on_an_agg_canvas(pos: list[uamkit.Result]) -> None:
    fig, axes = plots._new_figure(3)
    assert isinstance(fig.canvas, FigureCanvasAgg) and len(axes) == 3
    assert all(a.get_shared_x_axes().joined(axes[0], a) for a in axes[1:])
    one, (ax,) = plots._new_figure(1)  # one panel: still a list of axes
    assert isinstance(ax, Axes)
    assert fig.get_layout_engine() is not None
    assert isinstance(plots._agg_figure((2.0, 1.0)).canvas, FigureCanvasAgg)


def test_position_figure_curves_labels_and_texts(pos: list[uamkit.Result]) -> None:
    p, b = pos
    fig = plots.position_figure(pos)
    assert len(fig.axes) == 3
    for i, (ax, name) in enumerate(zip(fig.axes, "xyz", strict=True)):
        assert labels(ax) == ["reference X_d", PROPOSED, BASELINE]
        assert np.array_equal(xy(ax, 0), curve(p.t, p.x_ref[:, i]))
        assert np.array_equal(xy(ax, 1), curve(p.t, p.x[:, i]))
        assert np.array_equal(xy(ax, 2), curve(b.t, b.x[:, i]))
        assert [ln.get_color() for ln in ax.lines] == ["k", BLUE, ORANGE]
        assert ax.lines[0].get_linestyle() == "--"
        assert ax.get_ylabel() == f"{name} (m)"
        assert ax.get_title(loc="left") == f"({'abc'[i]}) position tracking on the {name} axis"
    assert [a.get_xlabel() for a in fig.axes] == ["", "", "t (s)"]
    assert suptitle(fig) == "Position tracking — paper-position"
    assert footnote(fig) == plots.BASELINE_NOTE
    # one legend under the last panel, the first panel's entries
    assert [a.get_legend() is not None for a in fig.axes] == [False, False, True]
    assert legend_texts(fig.axes[2]) == ["reference X_d", PROPOSED, BASELINE]
    assert fig.axes[2].get_legend()._ncols == 2  # type: ignore[union-attr]
    # a title given; the proposed controller alone: no footnote about the baseline
    fig = plots.position_figure([p], title="My title")
    assert suptitle(fig) == "My title" and footnote(fig) is None
    assert labels(fig.axes[1]) == ["reference X_d", PROPOSED]


def test_position_figure_overlays_what_the_controllers_saw(pos: list[uamkit.Result]) -> None:
    p, b = pos
    fig = plots.position_figure(pos, measured=True)
    for i, ax in enumerate(fig.axes):
        assert labels(ax) == [
            "reference X_d",
            PROPOSED,
            f"{PROPOSED}: sensed",
            BASELINE,
            f"{BASELINE}: sensed",
        ]
        assert np.array_equal(xy(ax, 2), curve(p.t, p.x_m[:, i]))
        assert np.array_equal(xy(ax, 4), curve(b.t, b.x_m[:, i]))
        assert [ln.get_color() for ln in ax.lines][1:] == [BLUE, BLUE, ORANGE, ORANGE]


def test_attitude_figure_draws_each_controller_against_its_own_reference(
    s1: list[uamkit.Result],
) -> None:
    p, b = s1
    fig = plots.attitude_figure(s1)
    want = [
        f"{PROPOSED}: reference Φ_r",
        f"{PROPOSED}: true attitude",
        f"{BASELINE}: reference Φ_0",
        f"{BASELINE}: true attitude",
    ]
    for i, (ax, name) in enumerate(zip(fig.axes, "φθψ", strict=True)):
        assert labels(ax) == want
        assert np.array_equal(xy(ax, 0), curve(p.t, p.euler_ref[:, i]))
        assert np.array_equal(xy(ax, 1), curve(p.t, p.euler[:, i]))
        assert np.array_equal(xy(ax, 2), curve(b.t, b.euler_ref[:, i]))
        assert np.array_equal(xy(ax, 3), curve(b.t, b.euler[:, i]))
        assert [ln.get_color() for ln in ax.lines] == [BLUE, BLUE, ORANGE, ORANGE]
        assert ax.get_ylabel() == f"{name} (rad)"
        assert ax.get_title(loc="left") == f"({'abc'[i]}) tracking of the angle {name}"
    # the two references differ (Φ_r uses the disturbance, Φ_0 does not)
    assert not np.array_equal(p.euler_ref, b.euler_ref)
    assert suptitle(fig) == "Attitude tracking — paper-attitude-s1"
    assert footnote(fig) == plots.BASELINE_NOTE
    assert legend_texts(fig.axes[2]) == want
    assert [a.get_xlabel() for a in fig.axes] == ["", "", "t (s)"]
    fig = plots.attitude_figure(s1, title="T", measured=True)
    assert suptitle(fig) == "T"
    assert labels(fig.axes[0])[2] == f"{PROPOSED}: sensed"
    assert np.array_equal(xy(fig.axes[1], 2), curve(p.t, p.euler_m[:, 1]))
    # another controller: its reference has no paper symbol
    se3 = uamkit.simulate("paper-attitude-s1", "se3", duration=1.0)
    fig = plots.attitude_figure([se3])
    assert labels(fig.axes[0]) == ["se3: reference", "se3: true attitude"]
    assert [ln.get_color() for ln in fig.axes[0].lines] == ["tab:green"] * 2
    assert footnote(fig) is None


def test_estimate_figure_panels(s1: list[uamkit.Result]) -> None:
    p = with_summary(s1[0], estimate_settling=2.345)
    b = s1[1]
    fig = plots.estimate_figure({"(a) one": [p, b], "(b) other": [b]})
    assert len(fig.axes) == 2
    ax = fig.axes[0]
    assert labels(ax) == [
        "true τ_ext,1",
        f"{PROPOSED}: estimate of f_da,1",
        f"{PROPOSED}: total compensation f̂_1 − m Δ̂_1",
        f"{PROPOSED}: settled at 2.35 s",
        f"{BASELINE}: estimate of f_da,1",
    ]
    assert np.array_equal(xy(ax, 0), curve(p.t, p.tau_ext[:, 0]))
    assert np.array_equal(xy(ax, 1), curve(p.t, p.f_hat[:, 0]))
    total = p.f_hat[:, 0] - p.mass * p.delta_hat[:, 0]
    assert np.allclose(xy(ax, 2), curve(p.t, total), rtol=0, atol=1e-15)
    assert not np.allclose(total, p.f_hat[:, 0])
    assert np.array_equal(xy(ax, 3)[:, 0], [2.345, 2.345])
    assert np.array_equal(xy(ax, 4), curve(b.t, b.f_hat[:, 0]))
    assert [ln.get_color() for ln in ax.lines] == ["k", BLUE, BLUE, BLUE, ORANGE]
    assert labels(fig.axes[1]) == ["true τ_ext,1", f"{BASELINE}: estimate of f_da,1"]
    assert [a.get_ylabel() for a in fig.axes] == ["f_da,1 (N·m)"] * 2
    assert [a.get_title(loc="left") for a in fig.axes] == ["(a) one", "(b) other"]
    assert [a.get_xlabel() for a in fig.axes] == ["", "t (s)"]
    # a legend per panel
    assert legend_texts(fig.axes[0]) == labels(fig.axes[0])
    assert legend_texts(fig.axes[1]) == labels(fig.axes[1])
    assert suptitle(fig) == "Estimate of f_da,1 (body frame)"
    assert footnote(fig) == plots.BASELINE_NOTE


@pytest.mark.filterwarnings("ignore:No artists with labels")
def test_estimate_figure_of_another_axis_and_an_empty_panel(s1: list[uamkit.Result]) -> None:
    p = s1[0]
    fig = plots.estimate_figure({"only": [p], "none": []}, axis=2, title="F5")
    ax = fig.axes[0]
    assert labels(ax) == [
        "true τ_ext,3",
        f"{PROPOSED}: estimate of f_da,3",
        f"{PROPOSED}: total compensation f̂_3 − m Δ̂_3",
    ]
    assert np.array_equal(xy(ax, 0), curve(p.t, p.tau_ext[:, 2]))
    assert np.array_equal(xy(ax, 1), curve(p.t, p.f_hat[:, 2]))
    total = p.f_hat[:, 2] - p.mass * p.delta_hat[:, 2]
    assert np.allclose(xy(ax, 2), curve(p.t, total), rtol=0, atol=1e-15)
    assert len(fig.axes[1].lines) == 0
    assert ax.get_ylabel() == "f_da,3 (N·m)"
    assert suptitle(fig) == "F5" and footnote(fig) is None
    assert plots.estimate_figure({"x": [p]}, axis=1).get_suptitle() == (
        "Estimate of f_da,2 (body frame)"
    )


def test_settling_line_only_when_it_settled(s1: list[uamkit.Result]) -> None:
    fig = Figure()
    ax = fig.add_subplot()
    plots._settling_line(ax, with_summary(s1[1], estimate_settling=None), "c")
    assert len(ax.lines) == 0
    plots._settling_line(ax, with_summary(s1[1], estimate_settling=7), "tab:olive")
    (line,) = ax.lines
    assert line.get_label() == f"{BASELINE}: settled at 7.00 s"
    assert np.array_equal(np.asarray(line.get_xdata()), [7.0, 7.0])
    assert line.get_color() == "tab:olive"


def test_estimate_axes_figure(s1: list[uamkit.Result]) -> None:
    for r, label, colour in ((s1[0], PROPOSED, BLUE), (s1[1], BASELINE, ORANGE)):
        fig = plots.estimate_axes_figure(r)
        for i, ax in enumerate(fig.axes):
            assert labels(ax) == ["true τ_ext", f"{label}: estimate f̂ of f_da"]
            assert np.array_equal(xy(ax, 0), curve(r.t, r.tau_ext[:, i]))
            assert np.array_equal(xy(ax, 1), curve(r.t, r.f_hat[:, i]))
            assert [ln.get_color() for ln in ax.lines] == ["k", colour]
            assert ax.get_ylabel() == f"f_da,{i + 1} (N·m)"
        assert suptitle(fig) == "Moment estimate — paper-attitude-s1"
        assert legend_texts(fig.axes[2]) == ["true τ_ext", f"{label}: estimate f̂ of f_da"]
        assert footnote(fig) == (plots.BASELINE_NOTE if r.controller == "baseline" else None)
    assert plots.estimate_axes_figure(s1[0], title="E").get_suptitle() == "E"


def _rodrigues(axis: np.ndarray, angle: float) -> np.ndarray:
    n = axis / np.linalg.norm(axis)
    k = np.array([[0.0, -n[2], n[1]], [n[2], 0.0, -n[0]], [-n[1], n[0], 0.0]])
    return np.eye(3) + math.sin(angle) * k + (1.0 - math.cos(angle)) * (k @ k)


def test_quat_to_rot_against_axis_angle() -> None:
    rng = np.random.default_rng(5)
    qs, rots = [], []
    for _ in range(6):
        axis = rng.normal(size=3)
        angle = float(rng.uniform(-3.0, 3.0))
        n = axis / np.linalg.norm(axis)
        qs.append(np.r_[math.cos(angle / 2), math.sin(angle / 2) * n] * 2.5)  # not unit
        rots.append(_rodrigues(axis, angle))
    got = plots.quat_to_rot(np.array(qs))
    assert got.shape == (6, 3, 3)
    assert np.allclose(got, np.array(rots), atol=1e-12)
    one = plots.quat_to_rot(qs[0])
    assert one.shape == (3, 3) and np.allclose(one, rots[0], atol=1e-12)
    assert np.allclose(plots.quat_to_rot(np.array([1.0, 0, 0, 0])), np.eye(3))
    # a quarter turn about z takes the body x axis to the world y axis
    q = np.array([math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4)])
    assert np.allclose(plots.quat_to_rot(q) @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    # single-precision input is computed in double precision, from the values given
    q32 = np.array(qs, dtype=np.float32)
    got32 = plots.quat_to_rot(q32)
    assert got32.dtype == np.float64
    assert np.array_equal(got32, plots.quat_to_rot(q32.astype(np.float64)))


def test_an_actuated_arm_is_drawn_at_its_logged_angles() -> None:
    r = uamkit.simulate("hover-reach")  # the reach saturates the servos: the arm lags
    k = int(np.argmax(np.abs(r.theta - r.theta_ref).max(axis=1)))  # the largest lag
    assert np.abs(r.theta[k] - r.theta_ref[k]).max() > 1e-3
    rot = _rodrigues_from_q(r.q[k])
    logged = np.asarray(uamkit.arm_points(r.scenario, float(r.t[k]), r.theta[k]))
    prescribed = np.asarray(uamkit.arm_points(r.scenario, float(r.t[k])))
    assert np.allclose(plots._arm_world(r, k), r.x[k] + (rot @ logged.T).T, atol=1e-12)
    assert not np.allclose(plots._arm_world(r, k), r.x[k] + (rot @ prescribed.T).T, atol=1e-6)


def test_arm_and_body_in_the_world_frame(s1: list[uamkit.Result]) -> None:
    r = s1[1]
    k = 321
    rot = _rodrigues_from_q(r.q[k])
    p_body = np.asarray(uamkit.arm_points(r.scenario, float(r.t[k])))
    assert p_body.shape == (5, 3)
    want = r.x[k] + (rot @ p_body.T).T
    assert np.allclose(plots._arm_world(r, k), want, atol=1e-12)
    segs = plots._rotor_cross(r, k, 0.3)
    d = 0.3 / math.sqrt(2.0)
    corners = [((d, d, 0), (-d, -d, 0)), ((d, -d, 0), (-d, d, 0))]
    assert len(segs) == 2
    for seg, (a, b) in zip(segs, corners, strict=True):
        assert np.allclose(seg[0], r.x[k] + rot @ a, atol=1e-12)
        assert np.allclose(seg[1], r.x[k] + rot @ b, atol=1e-12)
        assert np.linalg.norm(seg[0] - seg[1]) == pytest.approx(0.6)


def _rodrigues_from_q(q: np.ndarray) -> np.ndarray:
    """R(q) from the axis and angle of the unit quaternion ``q = [w, x, y, z]``."""
    q = q / np.linalg.norm(q)
    angle = 2.0 * math.atan2(float(np.linalg.norm(q[1:])), float(q[0]))
    if angle == 0.0:
        return np.eye(3)
    return _rodrigues(q[1:], angle)


def test_path3d_figure(s1: list[uamkit.Result]) -> None:
    p, b = s1
    fig = plots.path3d_figure(s1, n_arm=3, arm_length=0.4)
    (ax,) = fig.axes
    lines = ax.lines
    ref, fp, fb = (np.array(ln.get_data_3d()).T for ln in lines[:3])
    assert np.array_equal(ref, p.x_ref) and np.array_equal(fp, p.x) and np.array_equal(fb, b.x)
    assert [ln.get_label() for ln in lines[:3]] == [
        "reference X_d",
        f"flown path ({PROPOSED})",
        f"flown path ({BASELINE})",
    ]
    assert [ln.get_color() for ln in lines[:3]] == ["k", BLUE, ORANGE]
    # three instants (rows 0, 250, 500): the arm and the two bars of the body, each
    rows = [0, 250, 500]
    assert len(lines) == 3 + 3 * len(rows)
    for n, k in enumerate(rows):
        arm, bar1, bar2 = lines[3 + 3 * n : 6 + 3 * n]
        assert np.allclose(np.array(arm.get_data_3d()).T, plots._arm_world(p, k))
        segs = plots._rotor_cross(p, k, 0.4)
        assert np.allclose(np.array(bar1.get_data_3d()).T, segs[0])
        assert np.allclose(np.array(bar2.get_data_3d()).T, segs[1])
        want = ("arm o0–o4", "body (X-frame)") if n == 0 else (None, None)
        got = tuple(
            None if str(x.get_label()).startswith("_") else x.get_label() for x in (arm, bar1)
        )
        assert got == want
        assert str(bar2.get_label()).startswith("_")
    assert [t.get_text() for t in ax.texts] == ["0 s", "2 s", "5 s"]
    for text, k in zip(ax.texts, rows, strict=True):
        o0 = plots._arm_world(p, k)[0]
        assert np.allclose(text.get_position_3d(), o0 + [0.0, 0.0, 0.15])
    # the end effector (o4) at each instant
    assert len(ax.collections) == 3
    for coll, k in zip(ax.collections, rows, strict=True):
        pts = np.array(coll._offsets3d).ravel()  # type: ignore[attr-defined]
        assert np.allclose(pts, plots._arm_world(p, k)[-1])
    marks = [str(c.get_label()) for c in ax.collections]
    assert marks[0] == "end effector / payload"
    assert all(m.startswith("_") for m in marks[1:]), marks  # one legend entry
    assert (ax.get_xlabel(), ax.get_ylabel(), ax.get_zlabel()) == ("x (m)", "y (m)", "z (m)")
    assert legend_texts(ax) == [
        "reference X_d",
        f"flown path ({PROPOSED})",
        f"flown path ({BASELINE})",
        "arm o0–o4",
        "end effector / payload",
        "body (X-frame)",
    ]
    assert ax.get_legend()._ncols == 3  # type: ignore[union-attr]
    # equal scale on the three axes: the box is the span of the paths (at least 0.5 m)
    pts = np.vstack([p.x_ref, p.x, b.x])
    span = np.maximum(np.ptp(pts, axis=0), 0.5)
    aspect = np.asarray(ax.get_box_aspect())
    assert np.allclose(aspect / aspect[0], span / span[0])
    # hovering in place: x and y do not move, their box sides are the 0.5 m floor
    hover = uamkit.simulate("hover", duration=1.0)
    assert np.ptp(hover.x[:, :2]) < 1e-6
    box = np.asarray(plots.path3d_figure([hover]).axes[0].get_box_aspect())
    span = np.maximum(np.ptp(np.vstack([hover.x_ref, hover.x]), axis=0), 0.5)
    assert span[0] == span[1] == 0.5
    assert np.allclose(box / box[0], span / span[0])
    assert suptitle(fig) == "3-D path and arm — paper-attitude-s1"
    assert footnote(fig) == plots.BASELINE_NOTE


def test_path3d_figure_defaults(s1: list[uamkit.Result]) -> None:
    p = s1[0]
    fig = plots.path3d_figure([p], title="P")
    ax = fig.axes[0]
    assert len(ax.lines) == 2 + 3 * 6 and len(ax.texts) == 6  # n_arm = 6 instants
    segs = plots._rotor_cross(p, 0, 0.225)
    assert np.allclose(np.array(ax.lines[3].get_data_3d()).T, segs[0])
    assert suptitle(fig) == "P" and footnote(fig) is None
    assert legend_texts(ax)[:2] == ["reference X_d", f"flown path ({PROPOSED})"]
    one = plots.path3d_figure([p], n_arm=0)  # at least one instant: the start
    assert [t.get_text() for t in one.axes[0].texts] == ["0 s"]


def test_save_writes_a_png_at_the_resolution(tmp_path: Path) -> None:
    from PIL import Image

    fig = plots._agg_figure((2.0, 1.0))
    out = plots.save(fig, tmp_path / "a" / "b.png")
    assert out == tmp_path / "a" / "b.png"
    with Image.open(out) as im:
        assert im.format == "PNG" and im.size == (300, 150)  # DPI = 150
    out = plots.save(fig, str(tmp_path / "c.png"), dpi=50)
    assert isinstance(out, Path)
    with Image.open(out) as im:
        assert im.size == (100, 50)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a", "c.png"]  # no temporary left
    deep = plots.save(fig, tmp_path / "d" / "e" / "f.png")  # every missing parent is made
    assert deep.is_file() and deep.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_run_figures_writes_the_four_figures_of_one_run(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, s1: list[uamkit.Result]
) -> None:
    saved: list[tuple[str, Path]] = []

    def fake_save(fig: Figure, path: Path) -> Path:
        saved.append((fig.get_suptitle(), path))
        return path

    monkeypatch.setattr(plots, "save", fake_save)
    got = plots.run_figures(s1[1], str(tmp_path))
    names = ["position.png", "attitude.png", "estimate.png", "path3d.png"]
    assert got == [tmp_path / n for n in names]
    assert saved == [
        ("Position tracking — paper-attitude-s1", tmp_path / "position.png"),
        ("Attitude tracking — paper-attitude-s1", tmp_path / "attitude.png"),
        ("Moment estimate — paper-attitude-s1", tmp_path / "estimate.png"),
        ("3-D path and arm — paper-attitude-s1", tmp_path / "path3d.png"),
    ]


def test_unique_legend_entries_keep_the_first_of_each_label() -> None:
    fig = Figure()
    a1, a2 = fig.subplots(2)
    h1 = a1.plot([0, 1], label="one")[0]
    a1.plot([0, 1], label="two")
    a2.plot([0, 1], label="one")
    h3 = a2.plot([0, 1], label="three")[0]
    handles, labs = plots._unique_legend_entries([a1, a2])
    assert labs == ["one", "two", "three"]
    assert handles[0] is h1 and handles[2] is h3
    plots._legend_below(a2, handles, labs, ncols=2)
    leg = a2.get_legend()
    assert leg is not None and [t.get_text() for t in leg.get_texts()] == labs
    assert leg._ncols == 2  # type: ignore[attr-defined]
    plots._legend_below(a1, handles[:1], labs[:1], ncols=3)
    assert a1.get_legend()._ncols == 1  # type: ignore[union-attr]


def test_joint_torque_figure_command_applied_and_band() -> None:
    r = uamkit.simulate("hover-reach", "proposed")
    fig = plots.joint_torque_figure(r, [4.1, 3.0, 2.0])
    assert len(fig.axes) == 3
    for j, (ax, band) in enumerate(zip(fig.axes, (4.1, 3.0, 2.0), strict=True)):
        assert labels(ax) == ["±τ_max", "±τ_max", "command τ_cmd", "applied τ"]
        assert np.array_equal(xy(ax, 0), curve(r.t, np.full_like(r.t, band)))
        assert np.array_equal(xy(ax, 1), curve(r.t, np.full_like(r.t, -band)))
        assert np.array_equal(xy(ax, 2), curve(r.t, r.tau_joint_cmd[:, j]))
        assert np.array_equal(xy(ax, 3), curve(r.t, r.tau_joint[:, j]))
        assert ax.lines[3].get_color() == BLUE
        assert ax.get_ylabel() == f"τ_{j + 1} (N·m)"
        assert ax.get_title(loc="left") == f"({'abc'[j]}) joint {j + 1}"
    assert suptitle(fig) == "Joint torques — hover-reach" and footnote(fig) is None
    assert legend_texts(fig.axes[2]) == ["±τ_max", "command τ_cmd", "applied τ"]
    with pytest.raises(ValueError, match="torque_max has 2 values, the run has 3 joints"):
        plots.joint_torque_figure(r, [1.0, 2.0])
    prescribed = uamkit.simulate("hover", "proposed")
    with pytest.raises(ValueError, match="needs a torque-actuated run"):
        plots.joint_torque_figure(prescribed, [])
