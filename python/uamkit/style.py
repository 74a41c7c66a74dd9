"""How the figures, animations and the viewer look: every styling choice, as data.

Line widths, line styles, markers, alphas, font sizes, figure sizes and layout, legend
placement, tick counts, rerun colours and mp4 quality of :mod:`uamkit.plots`,
:mod:`uamkit.animate`, :mod:`uamkit.viewer`, :mod:`uamkit.study.report` and
:mod:`uamkit.tune.report` live here, one named entry each. An entry that is a
mapping holds matplotlib (or rerun) keyword arguments, passed as ``**style.NAME``;
the others are read as attributes. This is presentation, not
behaviour: mutation testing (TESTING.md, "Presentational lines") does not mutate
module-level data, so nothing here is marked line by line.

What a figure *says* stays with the code that draws it and is tested: labels, titles,
legend entries, units, file names, and the animation colours that make up its GIF
palette (:mod:`uamkit.animate`).

Sizes are in inches (figures), points (fonts, line widths, marker sizes, label pads),
pixels (animation frames) or fractions of the figure or axes (rectangles, anchors, text
positions), as matplotlib takes them.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType
from typing import Any, Final

#: One style entry: read-only keyword arguments of a drawing call.
Style = Mapping[str, Any]


# --- paper figures and run figures (uamkit.plots) -------------------------------------

#: Layout engine of every figure built by :mod:`uamkit.plots` and the campaign report.
FIGURE_LAYOUT: Final[Style] = MappingProxyType({"layout": "constrained"})
#: Width of a figure of stacked time panels, in.
PANELS_WIDTH: Final = 8.0
#: Height of one time panel, in.
PANEL_HEIGHT: Final = 2.4
#: Height of one panel of the moment-estimate figure (paper Fig. 5), in.
ESTIMATE_PANEL_HEIGHT: Final = 3.0
#: Height added to the panels for the title, the legend and the footnote, in.
PANELS_EXTRA_HEIGHT: Final = 1.2
#: Size of the 3-D path figure, in (width, height).
PATH3D_SIZE: Final = (7.5, 7.0)

#: The baseline footnote under the panels.
FOOTNOTE: Final[Style] = MappingProxyType({"fontsize": 8, "style": "italic"})
#: Background grid of every time panel.
GRID: Final[Style] = MappingProxyType({"visible": True, "alpha": 0.3})
#: Title of one panel (placed at its left edge by the figure code).
PANEL_TITLE: Final[Style] = MappingProxyType({"fontsize": 9})
#: A legend inside one panel (figures whose panels show different curves).
PANEL_LEGEND: Final[Style] = MappingProxyType({"loc": "best", "fontsize": 8})
#: The figure's shared legend, centred under the last time panel.
LEGEND_BELOW_PANELS: Final[Style] = MappingProxyType(
    {"loc": "upper center", "bbox_to_anchor": (0.5, -0.28), "fontsize": 8, "frameon": False}
)
#: The shared legend under the 3-D path.
LEGEND_BELOW_3D: Final[Style] = MappingProxyType(
    {"loc": "upper center", "bbox_to_anchor": (0.5, -0.02), "fontsize": 8, "frameon": False}
)

#: A reference trace (drawn black dashed).
REFERENCE: Final[Style] = MappingProxyType({"lw": 1.2})
#: A true trace of one controller.
TRACE: Final[Style] = MappingProxyType({"lw": 1.1})
#: The measured stream a controller saw, overlaid on its true trace.
SENSED: Final[Style] = MappingProxyType({"ls": ":", "lw": 0.8, "alpha": 0.8})
#: A controller's own attitude reference (Φ_r or Φ_0).
ATTITUDE_REFERENCE: Final[Style] = MappingProxyType({"ls": "--", "lw": 1.0, "alpha": 0.6})
#: The proposed controller's total compensation f̂ − m Δ̂ (paper Fig. 5).
COMPENSATION: Final[Style] = MappingProxyType({"ls": ":", "lw": 1.0})
#: The vertical line at a run's estimate settling time.
SETTLING: Final[Style] = MappingProxyType({"ls": ":", "lw": 1.0})

#: The reference path in 3-D (drawn black dashed).
PATH_REFERENCE: Final[Style] = MappingProxyType({"lw": 1.0})
#: A flown path in 3-D.
PATH_FLOWN: Final[Style] = MappingProxyType({"lw": 1.2})
#: The arm's frame origins o0..o4 at one instant of the 3-D path.
PATH_ARM: Final[Style] = MappingProxyType({"color": "tab:red", "lw": 2.0, "marker": "o", "ms": 2.5})
#: The end effector (payload) at one instant of the 3-D path.
PATH_END_EFFECTOR: Final[Style] = MappingProxyType({"color": "tab:purple", "s": 14})
#: The body's X-frame at one instant of the 3-D path.
PATH_BODY: Final[Style] = MappingProxyType({"color": "0.25", "lw": 1.5})
#: The time label of one instant of the 3-D path.
PATH_INSTANT_LABEL: Final[Style] = MappingProxyType({"fontsize": 7})

# --- animations (uamkit.animate) ---------------------------------------------------

#: The base font size of a frame is its height divided by this, pt per pixel of height…
ANIM_FONT_PX_PER_POINT: Final = 50.0
#: … clipped to this range, pt (min, max).
ANIM_FONT_RANGE: Final = (5.0, 10.0)
#: Font sizes of a frame as multiples of the base size.
ANIM_FONT_SCALE: Final[Mapping[str, float]] = MappingProxyType(
    {
        "ticks": 0.8,  # tick labels of the 3-D scene
        "legend": 0.8,  # the figure legend
        "panel_xlabel": 0.85,  # the time label of an error panel
        "panel_ticks": 0.75,  # tick labels of an error panel
        "panel_legend": 0.7,  # the axis legend of an error panel
    }
)
#: The 3-D scene's rectangle in the frame (left, bottom, width, height).
ANIM_SCENE_RECT: Final = (0.0, 0.09, 0.6, 0.91)
#: The position-error panel's rectangle in the frame.
ANIM_POSITION_PANEL: Final = (0.68, 0.64, 0.30, 0.28)
#: The attitude-error panel's rectangle in the frame.
ANIM_ATTITUDE_PANEL: Final = (0.68, 0.20, 0.30, 0.28)
#: With a torque-actuated arm (SPEC §11): the position-error, attitude-error and joint
#: torque panels' rectangles in the frame, top to bottom.
ANIM_ACTUATED_PANELS: Final = (
    (0.68, 0.76, 0.30, 0.16),
    (0.68, 0.47, 0.30, 0.16),
    (0.68, 0.18, 0.30, 0.16),
)
#: A joint's commanded torque in the joint torque panel (its applied torque is a
#: ``ANIM_PANEL_TRACE`` in the same colour).
ANIM_JOINT_COMMAND: Final[Style] = MappingProxyType({"lw": 0.8, "ls": "--"})
#: The arm links while a joint drive saturates (their colour: ``animate``'s).
ANIM_ARM_SATURATED: Final[Style] = MappingProxyType({"lw": 3.0})
#: The reference path.
ANIM_REFERENCE: Final[Style] = MappingProxyType({"color": "k", "ls": "--", "lw": 0.8})
#: The flown trail.
ANIM_TRAIL: Final[Style] = MappingProxyType({"lw": 1.2})
#: The two bars of the body's X-frame.
ANIM_BODY: Final[Style] = MappingProxyType({"lw": 1.8})
#: The four rotor discs.
ANIM_ROTOR: Final[Style] = MappingProxyType({"lw": 1.0})
#: The arm links through the frame origins.
ANIM_ARM: Final[Style] = MappingProxyType({"lw": 2.0, "marker": "o", "ms": 2.5})
#: The held payload.
ANIM_PAYLOAD: Final[Style] = MappingProxyType({"marker": "o", "ms": 6.0, "zorder": 5})
#: The force and torque arrows.
ANIM_ARROW: Final[Style] = MappingProxyType({"linewidths": 1.6})
#: The 3-D axis labels (their font size is the base size).
ANIM_AXIS_LABEL: Final[Style] = MappingProxyType({"labelpad": -4})
#: The 3-D tick labels (their size: ``ANIM_FONT_SCALE["ticks"]``).
ANIM_TICKS: Final[Style] = MappingProxyType({"pad": -2})
#: Most tick labels on each 3-D axis (text is costly to draw).
ANIM_MAX_TICKS: Final = 4
#: The figure legend under the scene.
ANIM_LEGEND: Final[Style] = MappingProxyType(
    {"loc": "lower center", "frameon": False, "handlelength": 1.5, "columnspacing": 1.0}
)
#: Where the title (scenario and controller) sits in the scene, axes fraction (x, y).
ANIM_TITLE_XY: Final = (0.02, 0.97)
#: Where the time overlay sits in the scene, axes fraction (x, y).
ANIM_TIME_XY: Final = (0.02, 0.90)
#: The title text.
ANIM_TITLE_TEXT: Final[Style] = MappingProxyType({"va": "top"})
#: The time overlay text.
ANIM_TIME_TEXT: Final[Style] = MappingProxyType({"family": "monospace", "va": "top"})
#: The time label of an error panel.
ANIM_PANEL_XLABEL: Final[Style] = MappingProxyType({"labelpad": 1})
#: The grid of an error panel.
ANIM_PANEL_GRID: Final[Style] = MappingProxyType({"visible": True, "lw": 0.4, "color": "0.85"})
#: One error trace of a panel.
ANIM_PANEL_TRACE: Final[Style] = MappingProxyType({"lw": 0.9})
#: The legend of an error panel.
ANIM_PANEL_LEGEND: Final[Style] = MappingProxyType(
    {"loc": "upper right", "ncols": 3, "frameon": False}
)
#: imageio-ffmpeg's quality of an mp4 (0-10; 10 is the best).
MP4_QUALITY: Final = 6

# --- the rerun viewer (uamkit.viewer) ----------------------------------------------

#: The reference path.
VIEWER_REFERENCE: Final[Style] = MappingProxyType({"colors": [(0, 0, 0)]})
#: The body's X-frame.
VIEWER_FRAME: Final[Style] = MappingProxyType({"colors": [(60, 60, 60)]})
#: The arm links.
VIEWER_ARM: Final[Style] = MappingProxyType({"colors": [(214, 39, 40)]})
#: The held payload, radius in m.
VIEWER_PAYLOAD: Final[Style] = MappingProxyType({"radii": 0.03, "colors": [(148, 103, 189)]})
#: The flown trail.
VIEWER_TRAIL: Final[Style] = MappingProxyType({"colors": [(31, 119, 180)]})

# --- campaign report (uamkit.study.report) -----------------------------------------

#: Width of one metric's panel in the box and ECDF figures, in.
CAMPAIGN_PANEL_WIDTH: Final = 4.0
#: Height of the box and ECDF figures, in.
CAMPAIGN_HEIGHT: Final = 3.6
#: The violins behind the boxes.
CAMPAIGN_VIOLIN: Final[Style] = MappingProxyType({"showextrema": False})
#: The controller names under the boxes.
CAMPAIGN_XTICKS: Final[Style] = MappingProxyType({"axis": "x", "labelrotation": 30})
#: A success bound in the ECDF figure.
CAMPAIGN_BOUND: Final[Style] = MappingProxyType({"color": "k", "ls": ":", "lw": 1})
#: The legend of an ECDF panel.
CAMPAIGN_LEGEND: Final[Style] = MappingProxyType({"fontsize": 7})

# --- tuning report (uamkit.tune.report) --------------------------------------------

#: One trial's objective.
TUNE_TRIAL: Final[Style] = MappingProxyType({"marker": "o", "ls": "None", "ms": 3, "alpha": 0.6})
#: The defaults' objective (trial 0).
TUNE_DEFAULTS: Final[Style] = MappingProxyType({"color": "grey", "ls": "--", "lw": 1})
