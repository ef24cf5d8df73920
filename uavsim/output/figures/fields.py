"""The map-field figures, Figs. 2-6: one field over the map, its colour scale stated on
the colour bar.

One function, :func:`plot_field`, draws each of them from its entry in
:data:`FIELD_FIGURES` (title, quantity, colour map, :class:`~.scales.Scale`):

- ``m_t`` (``fig2_mt_2d``): fused belief ``m_t`` after diffusion and fusion, on a log
  colour scale (the map spans many decades; floor six decades below the maximum); the
  3-D surface of the same field is :mod:`.surface`.
- ``posterior`` (``fig3_posterior``): posterior ``p(T | phi)``, log colour scale from its
  maximum down to the 5th percentile of the cells (it spans hundreds of decades once land
  is re-observed).
- ``kl``, ``surprisal``, ``free_energy`` (``fig4_kl``, ``fig5_surprisal``,
  ``fig6_free_energy``): the KL term, the surprisal ``-ln p(phi)`` and ``F`` of eq. (27),
  defined only in the cells observed at the last tick; the other cells are drawn in
  :data:`UNOBSERVED_COLOR` with the legend entry "not observed this tick". Their limits
  come from the observed cells only and are robust, so a thin rim of extreme cells at the
  footprint's edge does not set them: KL (17 decades in a real run, mostly ~0) on a log
  scale from its 99th percentile down six decades; surprisal linear and ``F`` (two
  decades) log, both between the 1st and 99th percentile. ``F`` also marks its argmin.

Targets on the maps of ``m_t`` and the posterior are an open-centred '+'
(:data:`~.style.TARGET_MARKER`), so the cell under a target stays visible. Every colour
bar says which scale it uses (log with its floor, or the robust limits).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
from matplotlib.colors import LogNorm, Normalize
from matplotlib.patches import Patch
from matplotlib.ticker import NullFormatter, NullLocator
from numpy.typing import ArrayLike, NDArray

from uavsim.output.figures.layout import add_colorbar, lay_out_map, title_at_top
from uavsim.output.figures.maps import (
    map_extent,
    mark_argmin,
    mark_targets,
    new_map_figure,
    set_map_axes,
    time_title,
)
from uavsim.output.figures.save import save_figure, styled
from uavsim.output.figures.scales import Scale, color_scale, finite_within
from uavsim.output.figures.style import DEFAULT_STYLE, FigureStyle

__all__ = [
    "FIELD_FIGURES",
    "UNOBSERVED_COLOR",
    "UNOBSERVED_LABEL",
    "FieldFigure",
    "field_argmin_xy",
    "plot_field",
]

#: Colour of cells outside the observed footprint (KL, surprisal, F): light grey,
#: RGB (217, 217, 217); none of the colour maps used for those fields contains it.
UNOBSERVED_COLOR = "#d9d9d9"
UNOBSERVED_LABEL = "not observed this tick"


# Its docstring's attribute list has the shape of every small frozen dataclass's (e.g.
# scales.ColorScale): a documentation convention, no logic to share.
@dataclass(frozen=True)
class FieldFigure:
    """What sets one map-field figure apart from the others."""

    #: Title (the simulated time is appended when known).
    title: str
    #: The colour bar's quantity and unit.
    quantity: str
    #: Name of a matplotlib colour map.
    cmap: str
    #: The rule of its colour limits.
    scale: Scale
    #: Defined only in the cells observed at the last tick: the others are drawn in
    #: :data:`UNOBSERVED_COLOR`, with a legend entry.
    observed_only: bool = False
    #: Mark the argmin of ``F`` (by default the field's own argmin over the observed cells).
    marks_argmin: bool = False


#: Field key (of :func:`~.write.write_all_figures`' ``fields``) to its figure.
FIELD_FIGURES: dict[str, FieldFigure] = {
    "m_t": FieldFigure("Fused belief $m_t(T)$", "$m_t(T)$ [-]", "viridis", Scale.LOG_MAX),
    "posterior": FieldFigure(
        r"Posterior $p(\vartheta = T \mid \varphi)$", "probability [-]", "magma", Scale.LOG_WIDE
    ),
    "kl": FieldFigure(
        r"KL divergence $D_{KL}[p^* \,\|\, p(\vartheta \mid \varphi)]$",
        "KL [nats]",
        "plasma",
        Scale.LOG_P99,
        observed_only=True,
    ),
    "surprisal": FieldFigure(
        r"Surprisal $-\ln p(\varphi)$",
        "surprisal [nats]",
        "viridis",
        Scale.PERCENTILE_LINEAR,
        observed_only=True,
    ),
    "free_energy": FieldFigure(
        "Free energy $F$",
        "$F$ [nats]",
        "inferno",
        Scale.PERCENTILE_LOG,
        observed_only=True,
        marks_argmin=True,
    ),
}


def field_argmin_xy(
    values: NDArray[np.float64], shown: NDArray[np.bool_], extent_m: Sequence[float]
) -> NDArray[np.float64] | None:
    """Centre ``(1, 2)`` [m] of the cell where ``values`` is least among the ``shown``
    cells; ``None`` when no cell is shown."""
    if not shown.any():
        return None
    i, j = np.unravel_index(np.where(shown, values, np.inf).argmin(), values.shape)
    rows, cols = values.shape
    return np.array([[(j + 0.5) * extent_m[0] / cols, (i + 0.5) * extent_m[1] / rows]])


def _label_short_log_axis(cbar: Any, norm: Normalize) -> None:
    """Label 1-2-5 ticks on a log colour bar that spans fewer than three decades (the
    default labels only the powers of ten, which may be one or two there); a longer one
    keeps its labelled powers of ten and loses the unlabelled marks at 2..9 of every
    decade (up to 17 decades here: clutter, and a tenth of the figures' drawing time)."""
    if not isinstance(norm, LogNorm) or not (norm.vmin and norm.vmax):
        return
    lo, hi = float(norm.vmin), float(norm.vmax)
    if math.log10(hi / lo) >= 3.0:
        cbar.ax.xaxis.set_minor_locator(NullLocator())
        return
    ticks = [
        m * 10.0**e
        for e in range(math.floor(math.log10(lo)), math.ceil(math.log10(hi)) + 1)
        for m in (1.0, 2.0, 5.0)
        if lo <= m * 10.0**e <= hi
    ]
    if len(ticks) >= 2:
        cbar.set_ticks(ticks, labels=[f"{t:g}" for t in ticks])
        cbar.ax.xaxis.set_minor_formatter(NullFormatter())


def plot_field(
    path: str | Path,
    field: str | FieldFigure,
    values: ArrayLike,
    extent_m: Sequence[float],
    *,
    observed: ArrayLike | None = None,
    targets_xy: ArrayLike | None = None,
    argmin_xy: ArrayLike | None = None,
    time_s: float | None = None,
    style: FigureStyle = DEFAULT_STYLE,
) -> tuple[Path, ...]:
    """One of Figs. 2-6: a field over the map with its colour bar (module docstring).

    Parameters
    ----------
    path : str or Path
        File stem to write (a ``.png``/``.pdf``/``.svg`` suffix is replaced by each of
        the style's formats).
    field : str or FieldFigure
        A key of :data:`FIELD_FIGURES` (``"m_t"``, ``"posterior"``, ``"kl"``,
        ``"surprisal"``, ``"free_energy"``) or a figure of one's own.
    values : array_like, shape (rows, cols)
        The field: ``m_t`` and the posterior [-]; KL, surprisal and ``F`` [nats], NaN or
        inf outside the footprints.
    extent_m : (float, float)
        Map ``(width, height)`` [m].
    observed : array_like of bool, shape (rows, cols), optional
        Cells observed at the last tick; default: the finite cells. Only the shown cells
        set the colour limits; the others are drawn in :data:`UNOBSERVED_COLOR`.
    targets_xy : array_like, shape (k, 2), optional
        Target positions [m], drawn as black '+'.
    argmin_xy : array_like, shape (a, 2), optional
        Argmin of ``F`` per agent [m], drawn as black 'x'; for a figure that
        ``marks_argmin``, default :func:`field_argmin_xy`.
    time_s : float, optional
        Simulated time for the title [s].
    style : FigureStyle
        Size, fonts, formats.

    Returns
    -------
    tuple of Path
        The files written, one per format.

    Raises
    ------
    ValueError
        An unknown ``field``, a field that is not 2-D, or an ``observed`` mask of another
        shape.
    """
    figure = FIELD_FIGURES.get(field) if isinstance(field, str) else field
    if not isinstance(figure, FieldFigure):
        raise ValueError(f"field: unknown {field!r}; expected one of {list(FIELD_FIGURES)}")
    extent = map_extent(extent_m)
    data = np.asarray(values, dtype=np.float64)
    if data.ndim != 2:
        raise ValueError(f"{figure.quantity}: expected a 2-D field, got shape {data.shape}")
    shown = finite_within(data, observed, "observed")
    if argmin_xy is None and figure.marks_argmin:
        argmin_xy = field_argmin_xy(data, shown, extent_m)
    scale = color_scale(data, shown, figure.scale)
    low = scale.norm.vmin
    assert low is not None  # color_scale sets both limits
    # below the lower limit (zeros on a log scale included) is drawn in its colour, not
    # as "bad"; the cells not shown are the bad ones
    image = np.ma.masked_array(np.maximum(np.where(shown, data, low), low), ~shown)
    colormap = matplotlib.colormaps[figure.cmap].with_extremes(bad=UNOBSERVED_COLOR)

    def draw() -> tuple[Path, ...]:
        fig, ax = new_map_figure(style)
        artist = ax.imshow(
            image,
            origin="lower",
            extent=extent,
            cmap=colormap,
            norm=scale.norm,
            interpolation="nearest",
        )
        note = scale.note
        if not shown.any():
            note = "no observed cells" if figure.observed_only else "no data"
        cbar = add_colorbar(fig, artist, scale.extend)
        cbar.set_label(
            f"{figure.quantity}\n{note}", linespacing=1.15, fontsize=style.font_size_pt - 1
        )
        cbar.ax.tick_params(labelsize=style.font_size_pt - 1, pad=1.0)
        _label_short_log_axis(cbar, scale.norm)
        cbar.outline.set_linewidth(0.5)
        mark_targets(ax, targets_xy, style)
        mark_argmin(ax, argmin_xy, style)
        set_map_axes(ax, extent)
        title_at_top(ax, time_title(figure.title, time_s))
        handles, labels = ax.get_legend_handles_labels()
        if figure.observed_only:
            handles.append(Patch(facecolor=UNOBSERVED_COLOR, edgecolor="0.5", linewidth=0.4))
            labels.append(UNOBSERVED_LABEL)
        legend = None
        if handles:
            legend = fig.legend(handles, labels, loc="outside lower center", ncols=len(handles))
        lay_out_map(fig, ax, extent, colorbar=cbar, legend=legend)
        return save_figure(fig, path, style)

    return styled(style, draw)
