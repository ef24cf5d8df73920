"""Placing a figure's axes once, without a layout engine.

Matplotlib's constrained layout measures every decoration (tick labels, axis labels,
titles, colour bars, legends) twice per run and runs again at every draw; a map that
must fill the width also needs a second run at the height found by the first. Here the
decorations are measured once with :func:`reach_in`, at the final widths, and the axes
are placed by the rules of :func:`lay_out_map` (a map, its colour bar and its legend)
and :func:`lay_out_stack` (panels above one another), with the same paddings as the
constrained layout the figures used before (:data:`PAD_IN` around each axes' content,
:data:`COLORBAR_GAP` of the map's height above the colour bar). The figure then draws
without any layout step, and without recomputing its ticks: once placed, each axis's
ticks and labels are fixed where its locator and formatter put them
(:func:`freeze_ticks`; the figure looks the same, but a draw, which asks an axis for its
ticks several times to place its label and the title, no longer runs the locator and
the formatter each time).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import cast

from matplotlib.axes import Axes
from matplotlib.backend_bases import RendererBase
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.cm import ScalarMappable
from matplotlib.colorbar import Colorbar
from matplotlib.figure import Figure
from matplotlib.legend import Legend
from matplotlib.ticker import FixedFormatter, FixedLocator

from uavsim.output.figures.maps import Extent

__all__ = [
    "COLORBAR_ASPECT",
    "COLORBAR_GAP",
    "MAX_HEIGHT_RATIO",
    "PAD_IN",
    "add_colorbar",
    "freeze_ticks",
    "lay_out_map",
    "lay_out_stack",
    "reach_in",
    "title_at_top",
]

#: Space between the figure's edge and its content, and above and below the legend [in].
PAD_IN = 0.02
#: Gap between the map's decorations and its colour bar, a fraction of the map's height.
COLORBAR_GAP = 0.01
#: Length over thickness of the colour bar.
COLORBAR_ASPECT = 35.0
#: Tallest map figure, in figure widths (a taller map is narrowed and centred).
MAX_HEIGHT_RATIO = 1.4


def add_colorbar(fig: Figure, mappable: ScalarMappable, extend: str = "neither") -> Colorbar:
    """A horizontal colour bar on axes of its own, which :func:`lay_out_map` places
    under the map, as wide as the map and :data:`COLORBAR_ASPECT` times thinner."""
    cax = fig.add_axes((0.15, 0.1, 0.8, 0.8 / COLORBAR_ASPECT))
    return fig.colorbar(mappable, cax=cax, orientation="horizontal", extend=extend)


def reach_in(ax: Axes, renderer: RendererBase) -> tuple[float, float, float, float]:
    """How far ``ax``'s decorations reach beyond the box it was placed in [in]: left,
    bottom, right, top.

    The extent is the one a layout uses (``for_layout_only``: a long title or axis label
    does not count along its length; artists with ``set_in_layout(False)`` do not count).
    """
    # matplotlib types an axes' figure as Figure | SubFigure; these are never on a SubFigure
    fig = cast(Figure, ax.figure)
    width, height = fig.get_size_inches()
    pos = ax.get_position(original=True)
    tight = ax.get_tightbbox(renderer, for_layout_only=True)
    if tight is None:  # nothing drawn around the box
        return (0.0, 0.0, 0.0, 0.0)
    dpi = fig.dpi
    return (
        pos.x0 * width - tight.x0 / dpi,
        pos.y0 * height - tight.y0 / dpi,
        tight.x1 / dpi - pos.x1 * width,
        tight.y1 / dpi - pos.y1 * height,
    )


def title_at_top(ax: Axes, text: str) -> None:
    """``ax``'s title, at the top of the axes: where matplotlib puts it when nothing is
    drawn above the axes (no ticks or labels on top, as on every figure here), but
    without its search for such decorations at every draw."""
    ax.set_title(text, y=1.0)


def freeze_ticks(ax: Axes) -> None:
    """Fix ``ax``'s major and minor ticks and their labels where its locators and
    formatters put them now (for axes whose limits and size no longer change; an axis
    whose labels carry an offset, such as ``1e3`` at its end, is left as it is)."""
    for axis in (ax.xaxis, ax.yaxis):
        majors, minors = axis.get_majorticklocs().tolist(), axis.get_minorticklocs().tolist()
        major_labels = axis.get_major_formatter().format_ticks(majors)
        minor_labels = axis.get_minor_formatter().format_ticks(minors)
        if axis.get_major_formatter().get_offset():
            continue  # labels relative to an offset shown apart: left to the formatter
        axis.set_major_locator(FixedLocator(majors))
        axis.set_major_formatter(FixedFormatter(major_labels))
        axis.set_minor_locator(FixedLocator(minors))
        axis.set_minor_formatter(FixedFormatter(minor_labels))


def _place(ax: Axes, x0: float, y0: float, w: float, h: float) -> None:
    """Put ``ax``'s box at ``(x0, y0)`` [in from the figure's lower left], ``w x h`` [in]."""
    width, height = cast(Figure, ax.figure).get_size_inches()  # never a SubFigure
    ax.set_position((x0 / width, y0 / height, w / width, h / height))


# (Its signature has the shape of other functions' with keyword options, e.g.
# scenario.read's: nothing shared.)
def lay_out_map(
    fig: Figure,
    ax: Axes,
    extent: Extent,
    *,
    colorbar: Colorbar | None = None,
    legend: Legend | None = None,
    height_in: float | None = None,
) -> float:
    """Size the figure and place the map, its colour bar and its legend, once.

    From the top: :data:`PAD_IN`, the map's decorations above it (title), the map at
    its extent's aspect, its decorations below (tick labels, x label), a gap of
    :data:`COLORBAR_GAP` times the map's height, the colour bar (as wide as the map,
    :data:`COLORBAR_ASPECT` times thinner) with its labels, :data:`PAD_IN`, and the
    figure legend (at the lower centre) with :data:`PAD_IN` above and below; at the
    sides :data:`PAD_IN` beyond the farthest decoration of the map or of the colour
    bar. The map fills the width left between the side decorations and the figure
    height follows from it; a map that would make the figure taller than
    :data:`MAX_HEIGHT_RATIO` times its width (or than ``height_in``) is narrowed and
    centred instead, and a figure taller than its content (``height_in``) keeps the
    extra height above the title. The decorations are measured at the final widths, so
    no layout engine has to run when the figure is drawn.

    Parameters
    ----------
    fig : Figure
        The figure (its width is kept).
    ax : Axes
        The map, with its limits, labels and title set.
    extent : (float, float, float, float)
        The map's ``(x_min, x_max, y_min, y_max)`` [m]; cells are drawn square.
    colorbar : Colorbar, optional
        Made by :func:`add_colorbar`.
    legend : Legend, optional
        A figure legend at the lower centre.
    height_in : float, optional
        The figure's height [in]; default: the height at which the map fills the width.

    Returns
    -------
    float
        The figure height [in].
    """
    aspect = (extent[3] - extent[2]) / (extent[1] - extent[0])
    width = float(fig.get_size_inches()[0])
    # every figure is on an Agg canvas (canvas.new_figure); matplotlib types the base class
    renderer = cast(FigureCanvasAgg, fig.canvas).get_renderer()
    ax.set_aspect("auto")  # measured and placed as a box of the right shape
    left, below, right, above = reach_in(ax, renderer)
    legend_in = 0.0
    if legend is not None:
        box = legend.get_tightbbox(renderer)
        assert box is not None  # a legend always has a box
        legend_in = box.height / fig.dpi + 2.0 * PAD_IN
    gap = COLORBAR_GAP if colorbar is not None else 0.0
    top_in = MAX_HEIGHT_RATIO * width if height_in is None else float(height_in)

    def solve(
        bar_reach: tuple[float, float, float, float], bar_in: float
    ) -> tuple[float, float, float, float]:
        """Map width and height, its left edge, and the height under its decorations
        taken by the colour bar and the pad below it [in]."""
        side_l = PAD_IN + max(left, bar_reach[0])
        side_r = PAD_IN + max(right, bar_reach[2])
        slot_w = width - side_l - side_r
        under = PAD_IN + (bar_reach[1] + bar_in + bar_reach[3] if colorbar is not None else 0.0)
        room = top_in - (PAD_IN + above + below + under + legend_in)
        map_h = min(slot_w * aspect, room / (1.0 + gap))
        map_w = map_h / aspect
        return map_w, map_h, side_l + 0.5 * (slot_w - map_w), under

    bar_reach, bar_in = (0.0, 0.0, 0.0, 0.0), 0.0
    map_w, map_h, x0, under = solve(bar_reach, bar_in)
    if colorbar is not None:
        # the bar's tick labels depend on its length, and may widen the side margins,
        # which set its length: a round or two settles it
        for _ in range(3):
            bar_in = map_w / COLORBAR_ASPECT
            _place(colorbar.ax, x0, 0.0, map_w, bar_in)
            bar_reach = reach_in(colorbar.ax, renderer)
            previous = map_w
            map_w, map_h, x0, under = solve(bar_reach, bar_in)
            if abs(map_w - previous) < 1e-6:
                break
        bar_in = map_w / COLORBAR_ASPECT
    height = PAD_IN + above + map_h + below + gap * map_h + under + legend_in
    if height_in is not None:
        height = float(height_in)
    fig.set_size_inches(width, height)
    map_y0 = legend_in + under + gap * map_h + below  # any extra height stays on top
    _place(ax, x0, map_y0, map_w, map_h)
    if colorbar is not None:
        bar_top = map_y0 - below - gap * map_h - bar_reach[3]
        _place(colorbar.ax, x0, bar_top - bar_in, map_w, bar_in)
        freeze_ticks(colorbar.ax)
    ax.set_aspect("equal", adjustable="box")
    freeze_ticks(ax)
    return height


def lay_out_stack(fig: Figure, axes: Sequence[Axes]) -> None:
    """Place panels of equal height above one another, filling the figure.

    Their boxes share the left and right edges, :data:`PAD_IN` beyond the farthest side
    decoration of any panel; between two panels lie the lower one's decorations above
    it, the upper one's below it, and :data:`PAD_IN` for each; the first panel's
    decorations above and the last one's below, each with :data:`PAD_IN`, end the figure.

    Parameters
    ----------
    fig : Figure
        The figure (its size is kept).
    axes : sequence of Axes
        The panels, top first.
    """
    width, height = (float(v) for v in fig.get_size_inches())
    renderer = cast(FigureCanvasAgg, fig.canvas).get_renderer()  # an Agg canvas, as above
    reach = [reach_in(ax, renderer) for ax in axes]
    left = PAD_IN + max(r[0] for r in reach)
    right = PAD_IN + max(r[2] for r in reach)
    around = sum(r[1] + r[3] + 2.0 * PAD_IN for r in reach)
    panel_h = (height - around) / len(axes)
    top = height
    for ax, (_, below, _, above) in zip(axes, reach, strict=True):
        top -= PAD_IN + above
        _place(ax, left, top - panel_h, width - left - right, panel_h)
        top -= panel_h + below + PAD_IN
        freeze_ticks(ax)
