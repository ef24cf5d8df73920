"""Axes placed without a layout engine (uavsim/output/figures/layout.py, canvas.py)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from uavsim.output.figures import FigureStyle, add_colorbar, lay_out_map, lay_out_stack
from uavsim.output.figures.canvas import SharedMathCanvas, new_figure
from uavsim.output.figures.layout import (
    COLORBAR_ASPECT,
    COLORBAR_GAP,
    MAX_HEIGHT_RATIO,
    PAD_IN,
    freeze_ticks,
    title_at_top,
)
from uavsim.output.figures.maps import new_map_figure, set_map_axes

STYLE = FigureStyle(dpi=100)
TOL_IN = 1.5 / STYLE.dpi  # a pixel and a half


def _map_figure(extent_m: tuple[float, float], *, legend: bool = True, height_in=None):
    """A map with a log colour bar, a title and a figure legend, laid out; its parts."""
    fig, ax = new_map_figure(STYLE)
    extent = (0.0, extent_m[0], 0.0, extent_m[1])
    data = np.logspace(-6, 0, 600).reshape(20, 30)
    image = ax.imshow(data, origin="lower", extent=extent, norm=LogNorm(1e-6, 1.0))
    cbar = add_colorbar(fig, image, "min")
    cbar.set_label("$m_t(T)$ [-]\nlog scale")
    set_map_axes(ax, extent)
    ax.set_title("Fused belief $m_t(T)$, t = 40 s")
    leg = None
    if legend:
        leg = fig.legend([Patch(color="0.8")], ["not observed"], loc="outside lower center")
    height = lay_out_map(fig, ax, extent, colorbar=cbar, legend=leg, height_in=height_in)
    fig.canvas.draw()
    return fig, ax, cbar.ax, leg, height


def _inches(fig: Figure, artist, tight: bool = True):
    """``(x0, y0, x1, y1)`` [in] of an artist's extent as a layout counts it (an axis
    label not along its length), or with ``tight=False`` of the box it was placed in."""
    if not tight:
        box = artist.get_position(original=True)
        width, height = fig.get_size_inches()
        return np.array([box.x0 * width, box.y0 * height, box.x1 * width, box.y1 * height])
    renderer = fig.canvas.get_renderer()
    if hasattr(artist, "get_xaxis"):
        box = artist.get_tightbbox(renderer, for_layout_only=True)
    else:
        box = artist.get_tightbbox(renderer)
    return np.array([box.x0, box.y0, box.x1, box.y1]) / fig.dpi


@pytest.mark.parametrize("extent_m", [(120.0, 80.0), (580.0, 380.0), (240.0, 160.0)])
def test_a_map_fills_the_width_and_its_parts_stack_below_it(extent_m) -> None:
    fig, ax, cax, leg, height = _map_figure(extent_m)
    width = STYLE.width_in
    assert tuple(fig.get_size_inches()) == pytest.approx((width, height))
    box = _inches(fig, ax, tight=False)
    tight, bar, bar_tight, legend = (
        _inches(fig, ax),
        _inches(fig, cax, tight=False),
        _inches(fig, cax),
        _inches(fig, leg),
    )
    map_w, map_h = box[2] - box[0], box[3] - box[1]
    # square cells: the box has the map's aspect, and nothing was shrunk to get it
    assert map_h / map_w == pytest.approx(extent_m[1] / extent_m[0], rel=1e-6)
    # the widest decoration on each side is PAD_IN from the figure's edge
    assert min(tight[0], bar_tight[0]) == pytest.approx(PAD_IN, abs=TOL_IN)
    assert width - max(tight[2], bar_tight[2]) == pytest.approx(PAD_IN, abs=TOL_IN)
    assert height - tight[3] == pytest.approx(PAD_IN, abs=TOL_IN)  # the title at the top
    # the colour bar: as wide as the map, 35 times thinner, a gap below the x label
    assert (bar[0], bar[2]) == pytest.approx((box[0], box[2]), abs=1e-6)
    assert bar[3] - bar[1] == pytest.approx(map_w / COLORBAR_ASPECT, abs=1e-6)
    assert tight[1] - bar_tight[3] == pytest.approx(COLORBAR_GAP * map_h, abs=TOL_IN)
    # below it the legend's height and PAD_IN twice (as a constrained layout reserves
    # it), the legend in the figure, its entries below the colour bar's labels
    assert bar_tight[1] == pytest.approx(legend[3] - legend[1] + 3 * PAD_IN, abs=TOL_IN)
    assert legend[1] >= 0.0
    entries = [_inches(fig, t) for t in leg.get_texts()]
    assert max(e[3] for e in entries) < bar_tight[1]


def test_a_tall_map_is_narrowed_and_centred_at_the_tallest_figure() -> None:
    fig, ax, cax, _, height = _map_figure((50.0, 400.0), legend=False)
    width = STYLE.width_in
    assert height == pytest.approx(MAX_HEIGHT_RATIO * width)
    box, tight, bar = _inches(fig, ax, tight=False), _inches(fig, ax), _inches(fig, cax)
    assert (box[3] - box[1]) / (box[2] - box[0]) == pytest.approx(8.0, rel=1e-6)
    assert height - tight[3] == pytest.approx(PAD_IN, abs=TOL_IN)
    assert bar[1] == pytest.approx(PAD_IN, abs=TOL_IN)  # no legend: the bar ends it
    # the slot between the side decorations is wider than the map: the map is centred
    # in it, so there is room to spare on both sides
    reach_l = box[0] - min(tight[0], bar[0])
    reach_r = max(tight[2], bar[2]) - box[2]
    spare_l = box[0] - reach_l - PAD_IN
    spare_r = width - PAD_IN - reach_r - box[2]
    assert spare_l > 0.5 and spare_l == pytest.approx(spare_r, abs=TOL_IN)


def test_a_fixed_height_keeps_the_extra_above_and_a_shorter_one_narrows_the_map() -> None:
    fig, ax, _, _, fitted = _map_figure((120.0, 80.0))
    fitted_box = _inches(fig, ax, tight=False)
    fig, ax, _, _, height = _map_figure((120.0, 80.0), height_in=fitted + 0.4)
    assert height == pytest.approx(fitted + 0.4)
    assert height - _inches(fig, ax)[3] == pytest.approx(PAD_IN + 0.4, abs=TOL_IN)
    assert _inches(fig, ax, tight=False) == pytest.approx(fitted_box, abs=1e-9)
    fig, ax, _, _, height = _map_figure((120.0, 80.0), height_in=fitted - 0.3)
    box = _inches(fig, ax, tight=False)
    assert height - _inches(fig, ax)[3] == pytest.approx(PAD_IN, abs=TOL_IN)
    # shorter: the map narrowed, centred, of the same aspect
    assert box[3] - box[1] < fitted_box[3] - fitted_box[1] - 0.25
    assert (box[3] - box[1]) / (box[2] - box[0]) == pytest.approx(80.0 / 120.0)
    assert (box[0] + box[2]) / 2 == pytest.approx((fitted_box[0] + fitted_box[2]) / 2)


def test_stacked_panels_share_their_edges_and_do_not_overlap() -> None:
    fig = new_figure(STYLE, 3.0)
    axes = fig.subplots(3, 1, sharex=True)
    for k, ax in enumerate(axes):
        ax.plot([0, 20], [0, 10**k])
        ax.set_ylabel(["coverage [%]", "mean\nidleness [s]", "targets\ndetected"][k])
    axes[2].set_xlabel("time [s]")
    axes[0].set_title("Mission progress")
    fig.align_ylabels(axes)
    lay_out_stack(fig, axes)
    fig.canvas.draw()
    boxes = [_inches(fig, ax, tight=False) for ax in axes]
    tights = [_inches(fig, ax) for ax in axes]
    heights = [b[3] - b[1] for b in boxes]
    assert heights == pytest.approx([heights[0]] * 3, abs=1e-9)
    assert [b[0] for b in boxes] == pytest.approx([boxes[0][0]] * 3, abs=1e-9)
    assert [b[2] for b in boxes] == pytest.approx([boxes[0][2]] * 3, abs=1e-9)
    assert min(t[0] for t in tights) == pytest.approx(PAD_IN, abs=TOL_IN)
    assert 3.0 - tights[0][3] == pytest.approx(PAD_IN, abs=TOL_IN)
    assert tights[2][1] == pytest.approx(PAD_IN, abs=TOL_IN)
    for upper, lower in itertools.pairwise(tights):
        assert upper[1] - lower[3] == pytest.approx(2 * PAD_IN, abs=TOL_IN)


def _render(canvas_class: type, text: str) -> bytes:
    fig = Figure(figsize=(2.0, 1.0), dpi=100)
    canvas_class(fig)
    fig.text(0.1, 0.5, text)
    canvas = fig.canvas
    canvas.draw()
    return bytes(canvas.buffer_rgba())


def test_the_shared_mathtext_parser_changes_no_pixel() -> None:
    text = r"$D_{KL}[p^* \,\|\, p(\vartheta \mid \varphi)]$, $10^{-4}$"
    assert _render(SharedMathCanvas, text) == _render(FigureCanvasAgg, text)
    # one parser for the renderers of every figure and size
    a, b = new_figure(STYLE, 1.0), new_figure(STYLE, 2.0)
    assert a.canvas.get_renderer().mathtext_parser is b.canvas.get_renderer().mathtext_parser


def _pixels(fig: Figure) -> np.ndarray:
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba()).copy()


def test_fixed_ticks_keep_every_tick_and_label_and_draw_the_same_pixels() -> None:
    def drawn(freeze: bool) -> tuple[np.ndarray, list[str], np.ndarray]:
        fig, ax = new_map_figure(STYLE)
        ax.plot([0.0, 730.0], [0.0, 410.0])
        set_map_axes(ax, (0.0, 730.0, 0.0, 410.0))
        title_at_top(ax, "a map")
        lay_out_map(fig, ax, (0.0, 730.0, 0.0, 410.0))  # fixes the ticks itself
        if not freeze:  # the locators and formatters of set_map_axes again
            set_map_axes(ax, (0.0, 730.0, 0.0, 410.0))
        pixels = _pixels(fig)
        labels = [t.get_text() for t in ax.xaxis.get_ticklabels()]
        return ax.get_xticks(), labels, pixels

    ticks, labels, pixels = drawn(freeze=True)
    ticks_free, labels_free, pixels_free = drawn(freeze=False)
    np.testing.assert_array_equal(ticks, ticks_free)
    assert labels == labels_free and labels[:2] == ["0", "200"]  # 6 steps at most over 730 m
    np.testing.assert_array_equal(pixels, pixels_free)


def test_fixed_ticks_are_fixed_tickers_but_an_offset_axis_is_left_alone() -> None:
    from matplotlib.ticker import FixedFormatter, FixedLocator, ScalarFormatter

    fig = new_figure(STYLE, 2.0)
    ax = fig.add_axes((0.2, 0.2, 0.7, 0.7))
    ax.set_xlim(0.0, 10.0)
    ax.set_ylim(1000.0, 1000.001)  # labelled relative to an offset
    fig.canvas.draw()
    freeze_ticks(ax)
    assert isinstance(ax.xaxis.get_major_locator(), FixedLocator)
    assert isinstance(ax.xaxis.get_major_formatter(), FixedFormatter)
    assert isinstance(ax.yaxis.get_major_formatter(), ScalarFormatter)  # its offset kept
    assert ax.yaxis.get_major_formatter().get_offset() != ""


def test_an_opaque_png_is_written_in_rgb_with_the_pixels_of_savefig(tmp_path) -> None:
    import io

    from PIL import Image

    from uavsim.output.figures.save import save_figure

    fig = new_figure(STYLE, 2.0)
    ax = fig.add_axes((0.2, 0.2, 0.7, 0.7))
    ax.plot([0, 1], [0, 1])
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=STYLE.dpi)
    expected = np.asarray(Image.open(buffer))
    (path,) = save_figure(fig, tmp_path / "line", STYLE)
    written = Image.open(path)
    assert written.mode == "RGB" and expected.shape[2] == 4 and (expected[..., 3] == 255).all()
    np.testing.assert_array_equal(np.asarray(written), expected[..., :3])
    assert written.info["dpi"] == pytest.approx((STYLE.dpi, STYLE.dpi), abs=0.01)
