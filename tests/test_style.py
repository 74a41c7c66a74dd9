"""The style tables of :mod:`uamkit.style` reach the figures and frames they describe:
figure sizes, layout, font sizes that scale with an animation's frame height, grids and
tick counts (what would silently change if a drawing call dropped its style entry)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from matplotlib.figure import Figure
from matplotlib.layout_engine import ConstrainedLayoutEngine

import uamkit
from uamkit import animate, plots, style
from uamkit.study import report as study_report
from uamkit.study.spec import parse


@pytest.fixture(scope="module")
def hover() -> uamkit.Result:
    return uamkit.simulate("hover", duration=0.5)


def _size(fig: Figure) -> tuple[float, float]:
    w, h = fig.get_size_inches()
    return float(w), float(h)


def test_paper_figures_take_their_size_layout_and_grid_from_the_table(
    hover: uamkit.Result,
) -> None:
    three = plots.position_figure([hover])
    assert _size(three) == pytest.approx(
        (style.PANELS_WIDTH, 3 * style.PANEL_HEIGHT + style.PANELS_EXTRA_HEIGHT)
    )
    assert isinstance(three.get_layout_engine(), ConstrainedLayoutEngine)
    for ax in three.axes:
        grid = ax.xaxis.get_gridlines()[0]
        assert grid.get_visible() and grid.get_alpha() == style.GRID["alpha"]
    two = plots.estimate_figure({"a": [hover], "b": [hover]})
    assert _size(two) == pytest.approx(
        (style.PANELS_WIDTH, 2 * style.ESTIMATE_PANEL_HEIGHT + style.PANELS_EXTRA_HEIGHT)
    )
    assert _size(plots.path3d_figure([hover])) == pytest.approx(style.PATH3D_SIZE)
    assert (8.0, 8.4) == pytest.approx(_size(three))  # the paper figures' size, in


@pytest.mark.parametrize(("height", "base"), [(450, 9.0), (200, 5.0), (1000, 10.0)])
def test_animation_fonts_scale_with_the_frame_height(
    hover: uamkit.Result, height: int, base: float
) -> None:
    anim = animate.FlightAnimation(hover, animate.Options(size=(800, height)))
    scale = style.ANIM_FONT_SCALE
    ax = anim.ax3d
    assert anim.time_text.get_fontsize() == base
    assert [t.get_fontsize() for t in ax.texts] == [base, base]  # title and time
    assert ax.xaxis.label.get_fontsize() == base == ax.zaxis.label.get_fontsize()
    assert ax.yaxis.label.get_fontsize() == base
    tick = ax.xaxis.get_major_ticks()[0].label1
    assert tick.get_fontsize() == base * scale["ticks"]
    (legend,) = anim.figure.legends
    assert {t.get_fontsize() for t in legend.get_texts()} == {base * scale["legend"]}
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        assert axis.get_major_locator()._nbins == style.ANIM_MAX_TICKS
    panels = [a for a in anim.figure.axes if a is not ax]
    assert len(panels) == 2
    for panel in panels:
        assert panel.title.get_fontsize() == base
        assert panel.xaxis.label.get_fontsize() == base * scale["panel_xlabel"]
        ptick = panel.xaxis.get_major_ticks()[0].label1
        assert ptick.get_fontsize() == base * scale["panel_ticks"]
        plegend = panel.get_legend()
        assert plegend is not None
        assert {t.get_fontsize() for t in plegend.get_texts()} == {base * scale["panel_legend"]}
        grid = panel.xaxis.get_gridlines()[0]
        assert grid.get_visible() and grid.get_linewidth() == style.ANIM_PANEL_GRID["lw"]


def test_campaign_figures_are_one_panel_width_per_metric(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import uamkit.plots

    saved: dict[str, Any] = {}
    monkeypatch.setattr(uamkit.plots, "save", lambda fig, path: saved.__setitem__(path.name, fig))
    campaign = parse(
        {
            "name": "sizes",
            "scenario": "hover",
            "controllers": ["proposed", "pid"],
            "samples": 3,
            "vary": {"payload.mass": {"distribution": "uniform", "low": 0.0, "high": 1.0}},
            "report": {"metrics": ["thrust_rms", "position_settling"]},
        }
    )
    cols = {
        "controller": np.array(["proposed"] * 3 + ["pid"] * 3),
        "thrust_rms": np.array([0.5, 0.6, 0.7, 0.8, 0.9, 1.0]),
        "position_settling": np.array([1.0, 2.0, 3.0, 1.5, 2.5, 3.5]),
    }
    study_report._figures(campaign, cols, tmp_path)
    assert list(saved) == ["metrics-box.png", "metrics-ecdf.png"]
    for fig in saved.values():
        assert _size(fig) == pytest.approx((2 * style.CAMPAIGN_PANEL_WIDTH, style.CAMPAIGN_HEIGHT))
        assert isinstance(fig.get_layout_engine(), ConstrainedLayoutEngine)
