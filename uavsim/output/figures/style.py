"""How the figures look: :class:`FigureStyle` (size, fonts, formats, colours) and the
marks every map shares.

A style sizes a figure for one or two columns of a paper (3.5 or 7.16 in wide), sets font
sizes legible at that size and a colour-blind-safe colour cycle (:data:`AGENT_COLORS`,
one colour per agent: :func:`agent_colors`), and names the formats each figure is saved
in (:data:`FORMATS`: PNG, PDF, SVG; see :mod:`.save`). Its :meth:`FigureStyle.rc` is
applied with ``matplotlib.rc_context`` while a figure is drawn, so no global matplotlib
state changes.

Targets on the maps are an open-centred '+' (:data:`TARGET_MARKER`), so the cell under
a target stays visible; occluders are filled in :data:`OCCLUDER_COLOR`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, cast

import matplotlib.colors as mcolors
import numpy as np
from cycler import cycler
from matplotlib import patheffects
from matplotlib.path import Path as MarkerPath

if TYPE_CHECKING:
    from matplotlib.typing import RcKeyType

__all__ = [
    "AGENT_COLORS",
    "DEFAULT_STYLE",
    "DOUBLE_COLUMN_IN",
    "FORMATS",
    "HALO",
    "MAX_WAYPOINT_MARKERS",
    "OCCLUDER_COLOR",
    "SINGLE_COLUMN_IN",
    "TARGET_COLOR",
    "TARGET_MARKER",
    "FigureStyle",
    "agent_colors",
    "argmin_mark",
    "check_formats",
    "target_mark",
]

#: File formats a figure can be written in.
FORMATS: tuple[str, ...] = ("png", "pdf", "svg")

#: Width of one column / of the full text of a two-column paper [in] (IEEE-like).
SINGLE_COLUMN_IN = 3.5
DOUBLE_COLUMN_IN = 7.16

#: Agent colours: Okabe-Ito without yellow and black (black marks the targets), then
#: four darker colours far from them (CIELAB distance > 25 between any two).
AGENT_COLORS: tuple[str, ...] = (
    "#0072B2",  # blue
    "#D55E00",  # vermillion
    "#009E73",  # bluish green
    "#CC79A7",  # reddish purple
    "#E69F00",  # orange
    "#56B4E9",  # sky blue
    "#882255",  # wine
    "#999933",  # olive
    "#332288",  # indigo
    "#8C510A",  # brown
)

#: Default cap on waypoint markers per agent in the trajectory figure.
MAX_WAYPOINT_MARKERS = 50

#: Target marker: a '+' with an open centre, so the cell under a target stays visible.
TARGET_MARKER = MarkerPath(
    [
        (-1.0, 0.0),
        (-0.3, 0.0),
        (0.3, 0.0),
        (1.0, 0.0),
        (0.0, -1.0),
        (0.0, -0.3),
        (0.0, 0.3),
        (0.0, 1.0),
    ],
    [MarkerPath.MOVETO, MarkerPath.LINETO] * 4,
)
#: A thin white outline: black marks stay readable on dark colour maps.
HALO = [patheffects.withStroke(linewidth=2.0, foreground="white")]
#: Colour of the target marks.
TARGET_COLOR = "black"
#: Fill colour of occluders.
OCCLUDER_COLOR = "#8c8c8c"


def check_formats(formats: Sequence[str], known: Sequence[str]) -> tuple[str, ...]:
    """``formats`` in lower case without a leading dot, each one of ``known``.

    Raises
    ------
    ValueError
        Not a sequence of names (a lone string is refused), empty, or an unknown name.
    """
    if isinstance(formats, str) or not isinstance(formats, Sequence):
        example = tuple(known[:2])
        raise ValueError(f"formats: expected a sequence such as {example!r}, got {formats!r}")
    normal = tuple(str(f).lower().lstrip(".") for f in formats)
    if not normal:
        raise ValueError(f"formats: need at least one of {', '.join(known)}")
    bad = [f for f in normal if f not in known]
    if bad:
        raise ValueError(f"formats: unknown format(s) {bad}; expected some of {', '.join(known)}")
    return normal


# Its docstring's attribute list has the shape of every small frozen dataclass's (e.g.
# models.sensor.ScoreWindow, the planners' option sets, experiments.sweep's specs): a
# documentation convention, no logic to share.
@dataclass(frozen=True)
class FigureStyle:
    """How figures look and which files they become.

    Raises
    ------
    ValueError
        A field is out of range; the message names it.
    """

    #: Resolution of the PNG files (and of images embedded in PDF/SVG) [dots per inch], in
    #: ``[50, 1200]``.
    dpi: float = 300.0
    #: Any non-empty, duplicate-free selection of :data:`FORMATS` (``"png"``, ``"pdf"``,
    #: ``"svg"``); one file per format, same stem.
    formats: tuple[str, ...] = ("png",)
    #: 1: figures as wide as one column of a two-column paper (3.5 in); 2: as wide as the text
    #: (7.16 in).
    columns: int = 1
    #: Base font size [pt], in ``[5, 14]``; tick labels and legends are 1 pt smaller. 8 pt at one
    #: column is about the size of a paper's caption text.
    font_size_pt: float = 8.0
    #: Colour cycle (one colour per agent, in order); matplotlib colour strings.
    colors: tuple[str, ...] = AGENT_COLORS
    #: At most this many waypoint markers per agent in the trajectory figure (evenly thinned); 0
    #: draws none.
    max_waypoints: int = MAX_WAYPOINT_MARKERS

    def __post_init__(self) -> None:
        dpi = self.dpi
        if isinstance(dpi, bool) or not isinstance(dpi, int | float) or not 50 <= dpi <= 1200:
            raise ValueError(f"dpi: must be a number in [50, 1200], got {dpi!r}")
        normal = check_formats(self.formats, FORMATS)
        if len(set(normal)) != len(normal):
            raise ValueError(f"formats: duplicates in {list(self.formats)}")
        object.__setattr__(self, "formats", normal)
        if self.columns not in (1, 2) or isinstance(self.columns, bool):
            raise ValueError(f"columns: must be 1 or 2, got {self.columns!r}")
        size = self.font_size_pt
        if isinstance(size, bool) or not isinstance(size, int | float) or not 5 <= size <= 14:
            raise ValueError(f"font_size_pt: must be a number in [5, 14], got {size!r}")
        colors = self.colors
        if isinstance(colors, str) or not isinstance(colors, Sequence) or not colors:
            raise ValueError(f"colors: expected a non-empty sequence of colours, got {colors!r}")
        bad_colors = [c for c in colors if not mcolors.is_color_like(c)]
        if bad_colors:
            raise ValueError(f"colors: not colours: {bad_colors}")
        object.__setattr__(self, "colors", tuple(colors))
        wp = self.max_waypoints
        if isinstance(wp, bool) or not isinstance(wp, int) or wp < 0:
            raise ValueError(f"max_waypoints: must be an integer >= 0, got {wp!r}")

    @property
    def width_in(self) -> float:
        """Figure width [in]: one column or the full text width."""
        return SINGLE_COLUMN_IN if self.columns == 1 else DOUBLE_COLUMN_IN

    @property
    def line_height_in(self) -> float:
        """Height of one line of text [in]."""
        return 1.45 * self.font_size_pt / 72.0

    def rc(self) -> dict[RcKeyType, Any]:
        """Matplotlib settings of this style (applied with ``matplotlib.rc_context``)."""
        fs = float(self.font_size_pt)
        small = fs - 1.0
        return {
            "font.size": fs,
            "axes.titlesize": fs,
            "axes.labelsize": fs,
            "xtick.labelsize": small,
            "ytick.labelsize": small,
            "legend.fontsize": small,
            "legend.frameon": False,
            "legend.handlelength": 1.6,
            "legend.columnspacing": 1.0,
            "legend.borderaxespad": 0.2,
            "axes.linewidth": 0.6,
            "axes.titlepad": 3.0,
            "axes.labelpad": 2.0,
            "xtick.major.width": 0.6,
            "ytick.major.width": 0.6,
            "xtick.major.size": 2.5,
            "ytick.major.size": 2.5,
            "xtick.major.pad": 1.5,
            "ytick.major.pad": 1.5,
            "lines.linewidth": 1.0,
            "lines.markersize": 4.0,
            "patch.linewidth": 0.6,
            "axes.prop_cycle": cycler(color=list(self.colors)),
            "figure.dpi": float(self.dpi),
            "savefig.dpi": float(self.dpi),
            "figure.constrained_layout.h_pad": 0.02,
            "figure.constrained_layout.w_pad": 0.02,
            "image.interpolation": "nearest",
            # TrueType fonts (not Type 3) in PDF, as publishers ask; text as paths in SVG
            "pdf.fonttype": 42,
            "svg.fonttype": "path",
            "svg.hashsalt": "uavsim",  # stable element ids: same input, same SVG
        }


DEFAULT_STYLE = FigureStyle()


def _point_mark(style: FigureStyle, marker: Any, color: str, edge_pt: float) -> dict[str, Any]:
    """Line properties of a mark of points (no line), 0.9 font sizes across."""
    mark = {"marker": marker, "color": color, "markeredgewidth": edge_pt}
    return {**mark, "markersize": 0.9 * style.font_size_pt, "linestyle": "none"}


def target_mark(style: FigureStyle) -> dict[str, Any]:
    """Line properties of the target mark: a black open-centred '+'."""
    return _point_mark(style, TARGET_MARKER, TARGET_COLOR, 1.2)


def argmin_mark(style: FigureStyle) -> dict[str, Any]:
    """Line properties of the mark of the argmin of ``F``: a black 'x'."""
    return _point_mark(style, "x", "black", 1.4)


def agent_colors(names: Sequence[str], style: FigureStyle = DEFAULT_STYLE) -> dict[str, str]:
    """One distinct colour per agent, in order.

    The first agents take the style's colour cycle; beyond it (more agents than colours)
    colours are added from evenly spaced hues, each far from those already taken, so
    every agent still has its own colour (no longer all colour-blind-safe).

    Parameters
    ----------
    names : sequence of str
        Agent names, in scenario order.
    style : FigureStyle
        Supplies the colour cycle.

    Returns
    -------
    dict of str to str
        Name to a ``#rrggbb`` colour; all values distinct.
    """
    chosen: list[str] = []
    for c in style.colors:
        hex_c = mcolors.to_hex(c)
        if hex_c not in chosen:
            chosen.append(hex_c)
    n = len(names)
    if n > len(chosen):
        # candidates: hues x two lightness levels, kept when far enough from every taken
        candidates = []
        for k in range(48):
            hue = (k * 0.618033988749895) % 1.0
            value = 0.55 if k % 2 else 0.85
            rgb = mcolors.hsv_to_rgb((hue, 0.75, value))
            # to_hex takes any RGB sequence; matplotlib's stub lists tuples only
            candidates.append(mcolors.to_hex(cast("tuple[float, float, float]", rgb)))
        threshold = 0.25
        while len(chosen) < n:
            added = False
            for cand in candidates:
                rgb = np.array(mcolors.to_rgb(cand))
                if cand in chosen:
                    continue
                dist = min(np.linalg.norm(rgb - np.array(mcolors.to_rgb(c))) for c in chosen)
                if dist >= threshold:
                    chosen.append(cand)
                    added = True
                    if len(chosen) == n:
                        break
            if not added:
                threshold /= 2.0
                if threshold < 1e-3:  # pragma: no cover - far beyond any real fleet
                    raise ValueError(f"names: cannot give {n} agents distinct colours")
    return {name: chosen[k] for k, name in enumerate(names)}
