"""Figures like the paper's Figs. 2-7, plus mission progress, from plain numpy arrays.

Every figure is drawn on its own :class:`matplotlib.figure.Figure` with the Agg canvas
(no pyplot state, so this is safe in worker processes and never opens a window), in the
style of a :class:`FigureStyle` (size for one or two columns of a paper, font sizes
legible at that size, a colour-blind-safe colour cycle), and saved in every format the
style asks for (PNG, PDF, SVG: one file per format, same stem), each atomically
(temporary file in the same folder, then ``os.replace``).

Grid arrays have shape ``(rows, cols)`` indexed ``[i, j]``, row ``i`` along y (north);
they are drawn with the origin at the lower left over ``[0, width] x [0, height]`` metres.

Figures (stems of :func:`write_all_figures`, see :data:`FIGURE_STEMS`):

- ``fig2_mt_2d``, ``fig2_mt_3d``: fused belief ``m_t`` after diffusion and fusion, in
  2-D on a log colour scale (the map spans many decades; floor six decades below the
  maximum) and as a 3-D surface (block maxima, at most ~120 points a side).
- ``fig3_posterior``: posterior ``p(T | phi)``, log colour scale from its maximum down to
  the 5th percentile of the cells (it spans hundreds of decades once land is re-observed).
- ``fig4_kl``, ``fig5_surprisal``, ``fig6_free_energy``: the KL term, the surprisal
  ``-ln p(phi)`` and ``F`` of eq. (27), defined only in the cells observed at the last
  tick; the other cells are drawn in :data:`UNOBSERVED_COLOR` with the legend entry
  "not observed this tick". Their limits come from the observed cells only and are
  robust, so a thin rim of extreme cells at the footprint's edge does not set them:
  KL (17 decades in a real run, mostly ~0) on a log scale from its 99th percentile
  down six decades; surprisal linear and ``F`` (two decades) log, both between the
  1st and 99th percentile.

Targets on the maps are an open-centred '+' (:data:`TARGET_MARKER`), so the cell under
a target stays visible.
- ``fig7_trajectory``: each agent's track in its own colour, thinned waypoints, the
  agent now (above the argmin of ``F``), its last footprint, occluders, the targets'
  tracks, where they are and where they left the map; the legend outside the axes.
- ``fig8_progress``: coverage, mean idleness and detections against time
  (:class:`ProgressSeries`).

Every colour bar says which scale it uses (log with its floor, or the robust limits).
"""

from __future__ import annotations

import io
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import matplotlib
import matplotlib.colors as mcolors
import numpy as np
from cycler import cycler
from matplotlib import patheffects
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import LogNorm, Normalize
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch, Rectangle
from matplotlib.path import Path as MarkerPath
from matplotlib.ticker import MaxNLocator, NullFormatter
from numpy.typing import ArrayLike, NDArray

from uavsim.output.atomic import atomic_write_bytes

#: Keys of the ``fields`` mapping that :func:`write_all_figures` reads.
FIELD_KEYS: tuple[str, ...] = (
    "m_t",
    "posterior",
    "kl",
    "surprisal",
    "free_energy",
    "observed",
)

#: File formats a figure can be written in.
FORMATS: tuple[str, ...] = ("png", "pdf", "svg")

#: Width of one column / of the full text of a two-column paper [in] (IEEE-like).
SINGLE_COLUMN_IN = 3.5
DOUBLE_COLUMN_IN = 7.16

#: Largest number of surface points along either axis of the 3-D plot.
SURFACE_MAX_POINTS = 120

#: Colour of cells outside the observed footprint (KL, surprisal, F): light grey,
#: RGB (217, 217, 217); none of the colour maps used for those fields contains it.
UNOBSERVED_COLOR = "#d9d9d9"
UNOBSERVED_LABEL = "not observed this tick"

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

#: Robust colour limits of the footprint fields: these percentiles of the observed cells.
ROBUST_PERCENTILES: tuple[float, float] = (1.0, 99.0)

#: Decades shown below the maximum on the log colour scales of ``m_t`` and the posterior.
LOG_DECADES = 6.0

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
# A thin white outline keeps black marks readable on dark colour maps.
_HALO = [patheffects.withStroke(linewidth=2.0, foreground="white")]
_TARGET_COLOR = "black"
#: Fill colour of occluders.
OCCLUDER_COLOR = "#8c8c8c"


# ---------------------------------------------------------------------------------------
# Style
# ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class FigureStyle:
    """How figures look and which files they become.

    Attributes
    ----------
    dpi : float
        Resolution of the PNG files (and of images embedded in PDF/SVG) [dots per inch],
        in ``[50, 1200]``.
    formats : tuple of str
        Any non-empty, duplicate-free selection of :data:`FORMATS` (``"png"``, ``"pdf"``,
        ``"svg"``); one file per format, same stem.
    columns : int
        1: figures as wide as one column of a two-column paper (3.5 in); 2: as wide as
        the text (7.16 in).
    font_size_pt : float
        Base font size [pt], in ``[5, 14]``; tick labels and legends are 1 pt smaller.
        8 pt at one column is about the size of a paper's caption text.
    colors : tuple of str
        Colour cycle (one colour per agent, in order); matplotlib colour strings.
    max_waypoints : int
        At most this many waypoint markers per agent in the trajectory figure (evenly
        thinned); 0 draws none.

    Raises
    ------
    ValueError
        A field is out of range; the message names it.
    """

    dpi: float = 300.0
    formats: tuple[str, ...] = ("png",)
    columns: int = 1
    font_size_pt: float = 8.0
    colors: tuple[str, ...] = AGENT_COLORS
    max_waypoints: int = MAX_WAYPOINT_MARKERS

    def __post_init__(self) -> None:
        dpi = self.dpi
        if isinstance(dpi, bool) or not isinstance(dpi, int | float) or not 50 <= dpi <= 1200:
            raise ValueError(f"dpi: must be a number in [50, 1200], got {dpi!r}")
        formats = self.formats
        if isinstance(formats, str) or not isinstance(formats, Sequence):
            raise ValueError(
                f"formats: expected a sequence such as ('png', 'pdf'), got {formats!r}"
            )
        normal = tuple(str(f).lower().lstrip(".") for f in formats)
        if not normal:
            raise ValueError("formats: need at least one of png, pdf, svg")
        bad = [f for f in normal if f not in FORMATS]
        if bad:
            raise ValueError(f"formats: unknown format(s) {bad}; expected some of {list(FORMATS)}")
        if len(set(normal)) != len(normal):
            raise ValueError(f"formats: duplicates in {list(formats)}")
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

    def rc(self) -> dict[str, Any]:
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
            candidates.append(mcolors.to_hex(mcolors.hsv_to_rgb((hue, 0.75, value))))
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


# ---------------------------------------------------------------------------------------
# Inputs
# ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Tracks:
    """Everything that moves over the map (and the occluders), for the trajectory figure.

    Attributes
    ----------
    agents : mapping of str to ndarray, shape (n, 2) or (n, 3)
        Each agent's recorded positions [m], by name, in scenario order (z is ignored).
    targets : sequence of ndarray, shape (n, 2)
        Each target's true positions [m]; NaN rows after it left the map.
    waypoints : mapping of str to ndarray, shape (k, 2)
        Waypoints each agent has been given [m] (optional; e.g. one row per tick,
        repeats are dropped before thinning).
    argmin_xy : ndarray, shape (a, 2) or None
        Current argmin of ``F`` per agent [m] (NaN rows are skipped).
    occluders : array_like, shape (o, 4)
        Occluders as ``(center_x, center_y, size_x, size_y)`` [m] (e.g. from the
        scenario's ``center_xy`` and the first two of ``size_xyz``); sizes > 0.
    footprints : mapping of str to (float, float, float)
        Each agent's last sensor footprint as ``(x, y, radius_m)`` [m], by agent name.

    Raises
    ------
    ValueError
        ``occluders`` or ``footprints`` malformed; the message names the field.
    """

    agents: Mapping[str, NDArray[np.float64]] = field(default_factory=dict)
    targets: Sequence[NDArray[np.float64]] = ()
    waypoints: Mapping[str, NDArray[np.float64]] = field(default_factory=dict)
    argmin_xy: NDArray[np.float64] | None = None
    occluders: ArrayLike = ()
    footprints: Mapping[str, tuple[float, float, float]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        occ = np.asarray(self.occluders, dtype=float)
        if occ.size == 0:
            occ = np.zeros((0, 4))
        if occ.ndim != 2 or occ.shape[1] != 4:
            raise ValueError(
                f"occluders: expected rows (center_x, center_y, size_x, size_y), "
                f"got shape {occ.shape}"
            )
        if not np.all(np.isfinite(occ)) or np.any(occ[:, 2:] <= 0):
            raise ValueError("occluders: values must be finite and sizes > 0")
        object.__setattr__(self, "occluders", occ)
        for name, fp in self.footprints.items():
            arr = np.asarray(fp, dtype=float)
            if arr.shape != (3,) or not np.all(np.isfinite(arr)) or arr[2] < 0:
                raise ValueError(
                    f"footprints[{name!r}]: expected finite (x, y, radius_m >= 0), got {fp!r}"
                )

    def occluder_array(self) -> NDArray[np.float64]:
        """Occluders ``(o, 4)``: ``center_x, center_y, size_x, size_y`` [m]."""
        return np.asarray(self.occluders, dtype=float).reshape(-1, 4)

    def target_positions(self) -> NDArray[np.float64]:
        """Last finite position of every target ``(k, 2)`` [m]: where it is, or where it
        left the map (targets without any finite position are skipped)."""
        last = [_last_finite(np.asarray(t, dtype=float)) for t in self.targets]
        pts = [p for p in last if p is not None]
        return np.array(pts, dtype=float).reshape(len(pts), 2)

    def live_target_positions(self) -> NDArray[np.float64]:
        """Positions ``(k, 2)`` [m] of the targets whose last track row is finite."""
        pts = []
        for track in self.targets:
            arr = np.asarray(track, dtype=float).reshape(-1, 2)
            if len(arr) and np.all(np.isfinite(arr[-1])):
                pts.append(arr[-1])
        return np.array(pts, dtype=float).reshape(len(pts), 2)

    def exit_positions(self) -> NDArray[np.float64]:
        """Where targets left the map ``(k, 2)`` [m]: the last finite position of each
        target whose last track row is NaN."""
        pts = []
        for track in self.targets:
            arr = np.asarray(track, dtype=float).reshape(-1, 2)
            if len(arr) and not np.all(np.isfinite(arr[-1])):
                last = _last_finite(arr)
                if last is not None:
                    pts.append(last)
        return np.array(pts, dtype=float).reshape(len(pts), 2)


def _last_finite(track: NDArray[np.float64]) -> NDArray[np.float64] | None:
    if track.size == 0:
        return None
    track = track.reshape(-1, track.shape[-1])
    ok = np.all(np.isfinite(track[:, :2]), axis=1)
    if not ok.any():
        return None
    return track[np.flatnonzero(ok)[-1], :2]


@dataclass(frozen=True)
class ProgressSeries:
    """Mission progress against time, for ``fig8_progress``.

    Attributes
    ----------
    t_s : ndarray, shape (n,)
        Simulated times, strictly increasing [s].
    coverage : ndarray, shape (n,)
        Fraction of the map's cells observed at least once up to ``t_s``, in [0, 1].
    mean_idleness_s : ndarray, shape (n,)
        Mean over the cells of the time since each was last observed [s], >= 0.
    detections : ndarray, shape (n,)
        Number of targets detected at least once up to ``t_s`` (the mission's
        ``targets_detected``), non-decreasing, >= 0.

    Raises
    ------
    ValueError
        Not 1-D, different lengths, empty, non-finite, or out of range; the message
        names the argument.
    """

    t_s: NDArray[np.float64]
    coverage: NDArray[np.float64]
    mean_idleness_s: NDArray[np.float64]
    detections: NDArray[np.float64]

    def __post_init__(self) -> None:
        arrays = {}
        for name in ("t_s", "coverage", "mean_idleness_s", "detections"):
            arr = np.asarray(getattr(self, name), dtype=float)
            if arr.ndim != 1:
                raise ValueError(f"{name}: expected a 1-D array, got shape {arr.shape}")
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"{name}: values must be finite")
            arrays[name] = arr
            object.__setattr__(self, name, arr)
        n = len(arrays["t_s"])
        if n == 0:
            raise ValueError("t_s: need at least one sample")
        for name, arr in arrays.items():
            if len(arr) != n:
                raise ValueError(f"{name}: length {len(arr)} differs from t_s's {n}")
        if np.any(np.diff(arrays["t_s"]) <= 0):
            raise ValueError("t_s: must be strictly increasing")
        cov = arrays["coverage"]
        if np.any((cov < 0) | (cov > 1)):
            raise ValueError("coverage: fractions must lie in [0, 1]")
        if np.any(arrays["mean_idleness_s"] < 0):
            raise ValueError("mean_idleness_s: must be >= 0")
        det = arrays["detections"]
        if np.any(det < 0) or np.any(np.diff(det) < 0):
            raise ValueError("detections: must be cumulative counts (>= 0, non-decreasing)")


# ---------------------------------------------------------------------------------------
# Colour scales
# ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ColorScale:
    """A colour normalisation and the words that state it on the colour bar.

    Attributes
    ----------
    norm : Normalize
        Linear or log normalisation with its limits.
    note : str
        How the limits were chosen, printed under the colour bar's quantity.
    extend : str
        Colour-bar ``extend`` ("neither", "min", "max", "both"): triangles for values
        outside the limits.
    """

    norm: Normalize
    note: str
    extend: str


def robust_limits(
    values: ArrayLike,
    mask: ArrayLike | None = None,
    percentiles: tuple[float, float] = ROBUST_PERCENTILES,
) -> tuple[float, float]:
    """Colour limits from percentiles of the finite (and masked-in) cells.

    Parameters
    ----------
    values : array_like, shape (rows, cols)
        The field.
    mask : array_like of bool, shape (rows, cols), optional
        Cells to use (e.g. the observed ones); default: every finite cell.
    percentiles : (float, float)
        Lower and upper percentile in ``[0, 100]``, lower < upper.

    Returns
    -------
    (float, float)
        ``(vmin, vmax)`` with ``vmin < vmax`` (a constant field gets a small band around
        its value); ``(0, 1)`` when no cell qualifies.

    Raises
    ------
    ValueError
        Bad ``percentiles`` or a ``mask`` of another shape.
    """
    lo_pct, hi_pct = (float(p) for p in percentiles)
    if not 0.0 <= lo_pct < hi_pct <= 100.0:
        raise ValueError(f"percentiles: need 0 <= low < high <= 100, got {percentiles!r}")
    cells = _finite_cells(values, mask)
    if cells.size == 0:
        return 0.0, 1.0
    lo, hi = (float(v) for v in np.percentile(cells, [lo_pct, hi_pct]))
    return _widen(lo, hi)


def log_limits(
    values: ArrayLike,
    decades: float = LOG_DECADES,
    mask: ArrayLike | None = None,
    upper_percentile: float = 100.0,
) -> tuple[float, float]:
    """Limits of a log colour scale: a top value and a floor ``decades`` below it.

    Parameters
    ----------
    values : array_like
        The field (non-positive and non-finite cells are ignored).
    decades : float
        Orders of magnitude shown, > 0.
    mask : array_like of bool, optional
        Cells to use; default every cell.
    upper_percentile : float
        The top is this percentile of the used cells (100: the maximum; 99 keeps a thin
        rim of extreme cells from setting it), in ``(0, 100]``.

    Returns
    -------
    (float, float)
        ``(floor, vmax)``, ``0 < floor < vmax``; ``(10**-decades, 1)`` without any positive
        value.

    Raises
    ------
    ValueError
        ``decades`` not > 0, ``upper_percentile`` outside ``(0, 100]``, or a ``mask`` of
        another shape.
    """
    if not decades > 0:
        raise ValueError(f"decades: must be > 0, got {decades!r}")
    if not 0.0 < upper_percentile <= 100.0:
        raise ValueError(f"upper_percentile: must lie in (0, 100], got {upper_percentile!r}")
    cells = _finite_cells(values, mask)
    if cells.size == 0 or not np.any(cells > 0):
        return 10.0**-decades, 1.0
    vmax = float(np.percentile(cells, upper_percentile))
    if not vmax > 0:  # most cells are <= 0: fall back to the largest positive value
        vmax = float(cells.max())
    return vmax * 10.0**-decades, vmax


def _finite_cells(values: ArrayLike, mask: ArrayLike | None) -> np.ndarray:
    """The finite cells of a field, those of ``mask`` only when given, 1-D float64.

    Raises
    ------
    ValueError
        A ``mask`` of another shape than the field.
    """
    data = np.asarray(values, dtype=np.float64)
    ok = np.isfinite(data)
    if mask is not None:
        m = np.asarray(mask, dtype=bool)
        if m.shape != data.shape:
            raise ValueError(f"mask: shape {m.shape} differs from the field's {data.shape}")
        ok &= m
    return data[ok]


def _widen(lo: float, hi: float) -> tuple[float, float]:
    if hi > lo:
        return lo, hi
    pad = max(abs(lo) * 0.05, 1e-12)
    return lo - pad, hi + pad


def _fmt_sci(value: float) -> str:
    """``1e-06`` as ``$10^{-6}$``, ``2.3e-09`` as ``$2.3{\\times}10^{-9}$``."""
    if value == 0 or not math.isfinite(value):
        return f"{value:g}"
    exp = math.floor(math.log10(abs(value)))
    mant = value / 10.0**exp
    if abs(mant - round(mant)) < 0.05 and round(mant) == 1:
        return f"$10^{{{exp}}}$"
    return f"${mant:.1f}{{\\times}}10^{{{exp}}}$"


def log_scale(
    values: ArrayLike,
    mask: ArrayLike | None = None,
    *,
    decades: float = LOG_DECADES,
    upper_percentile: float = 100.0,
) -> ColorScale:
    """Log colour scale from :func:`log_limits`; values outside get the end colours."""
    floor, vmax = log_limits(values, decades, mask, upper_percentile)
    data = np.asarray(values, dtype=np.float64)
    ok = np.isfinite(data) if mask is None else np.isfinite(data) & np.asarray(mask, bool)
    extend = _extend(bool(np.any(data[ok] < floor)), bool(np.any(data[ok] > vmax)))
    if upper_percentile >= 100.0:
        note = f"log scale, floor {_fmt_sci(floor)} = max/$10^{{{decades:g}}}$"
    else:
        note = (
            f"log scale, top: {upper_percentile:g}th percentile of observed cells, "
            f"floor: top/$10^{{{decades:g}}}$"
        )
    return ColorScale(LogNorm(vmin=floor, vmax=vmax), note, extend)


#: Percentile of the positive cells that sets the floor of a "log_wide" scale.
WIDE_FLOOR_PERCENTILE = 5.0


def wide_decades(values: ArrayLike, mask: ArrayLike | None = None) -> float:
    """Decades from the maximum down to the 5th percentile of the positive cells (at
    least :data:`LOG_DECADES`): for fields such as the posterior, which repeated
    negative observations drive down by hundreds of decades, so that a fixed six decades
    would paint most of the map in the floor's colour."""
    cells = _finite_cells(values, mask)
    positive = cells[cells > 0]
    if positive.size == 0:
        return LOG_DECADES
    top = float(positive.max())
    low = float(np.percentile(positive, WIDE_FLOOR_PERCENTILE))
    return max(LOG_DECADES, float(np.ceil(np.log10(top / low))))


def _extend(below: bool, above: bool) -> str:
    return {(False, False): "neither", (True, False): "min", (False, True): "max"}.get(
        (below, above), "both"
    )


def robust_scale(
    values: ArrayLike, mask: ArrayLike | None = None, *, log: bool = False
) -> ColorScale:
    """Colour scale between :func:`robust_limits` of the masked-in cells.

    Parameters
    ----------
    values : array_like
        The field.
    mask : array_like of bool, optional
        Cells that count (e.g. the observed ones); default the finite cells.
    log : bool
        Log instead of linear between the same limits (when the lower limit is > 0;
        otherwise linear).

    Returns
    -------
    ColorScale
    """
    lo, hi = robust_limits(values, mask)
    data = np.asarray(values, dtype=np.float64)
    ok = np.isfinite(data) if mask is None else np.isfinite(data) & np.asarray(mask, bool)
    extend = _extend(bool(np.any(data[ok] < lo)), bool(np.any(data[ok] > hi)))
    p_lo, p_hi = ROBUST_PERCENTILES
    limits = f"{p_lo:g}st-{p_hi:g}th percentile of observed cells"
    if log and lo > 0:
        return ColorScale(LogNorm(vmin=lo, vmax=hi), f"log scale, limits: {limits}", extend)
    return ColorScale(Normalize(vmin=lo, vmax=hi), f"linear, limits: {limits}", extend)


# ---------------------------------------------------------------------------------------
# Helpers
# ---------------------------------------------------------------------------------------


def _stem(path: str | Path) -> Path:
    """``path`` without a known figure suffix (``t0010.0s_fig2`` keeps its dot)."""
    p = Path(path)
    if p.suffix.lower().lstrip(".") in FORMATS:
        return p.with_suffix("")
    return p


def _save(fig: Figure, path: str | Path, style: FigureStyle) -> tuple[Path, ...]:
    """Write ``fig`` once per format of ``style`` (atomically), then close it."""
    stem = _stem(path)
    stem.parent.mkdir(parents=True, exist_ok=True)
    written = []
    metadata = {"png": {"Software": None}, "pdf": {"CreationDate": None}, "svg": {"Date": None}}
    try:
        for fmt in style.formats:
            buffer = io.BytesIO()
            fig.savefig(buffer, format=fmt, dpi=style.dpi, metadata=metadata[fmt])
            final = stem.with_name(f"{stem.name}.{fmt}")
            written.append(atomic_write_bytes(final, buffer.getvalue()))
    finally:
        fig.clear()
    return tuple(written)


def _styled(style: FigureStyle, draw: Callable[[], tuple[Path, ...]]) -> tuple[Path, ...]:
    with matplotlib.rc_context(style.rc()):
        return draw()


def _new_figure(style: FigureStyle, height_in: float) -> tuple[Figure, Axes]:
    fig = Figure(figsize=(style.width_in, height_in), dpi=style.dpi, layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    return fig, ax


def _extent(extent_m: Sequence[float]) -> tuple[float, float, float, float]:
    width, height = float(extent_m[0]), float(extent_m[1])
    if not (width > 0 and height > 0):
        raise ValueError(f"extent_m: expected (width, height) > 0, got {tuple(extent_m)!r}")
    return (0.0, width, 0.0, height)


def _line_in(style: FigureStyle) -> float:
    """Height of one line of text [in]."""
    return 1.45 * style.font_size_pt / 72.0


def _map_height(
    style: FigureStyle, extent: tuple[float, float, float, float], lines: float
) -> float:
    """Figure height [in] that holds a map of the extent's aspect plus ``lines`` of text."""
    aspect = (extent[3] - extent[2]) / (extent[1] - extent[0])
    axes_w = style.width_in - 5.5 * _line_in(style)  # y tick labels and y label
    return min(axes_w * aspect, 1.25 * style.width_in) + lines * _line_in(style)


def fit_map_height(fig: Figure, ax: Axes, extent: tuple[float, float, float, float]) -> None:
    """Set the figure height so the equal-aspect map fills the width (no side margins).

    For a figure with a constrained layout whose only map is ``ax``.

    The map is first laid out without its aspect constraint (it then gets all the width
    the layout leaves it); the figure height is changed by the difference between the
    height the map needs at that width and the height it got. Tall maps are capped at
    1.4 times the figure width (they then keep side margins).
    """
    aspect = (extent[3] - extent[2]) / (extent[1] - extent[0])
    width, height = fig.get_size_inches()
    ax.set_aspect("auto")
    # one pass leaves about a thousandth of an inch (the colour bar's share of the
    # height changes a little with it); the equal aspect below absorbs that
    fig.draw_without_rendering()
    box = ax.get_position()
    axes_w, axes_h = box.width * width, box.height * height
    height = float(np.clip(height + axes_w * aspect - axes_h, 0.5, 1.4 * width))
    fig.set_size_inches(width, height)
    ax.set_aspect("equal", adjustable="box")


def _title(text: str, time_s: float | None) -> str:
    return text if time_s is None else f"{text}, t = {time_s:.0f} s"


def _map_axes(ax: Axes, extent: tuple[float, float, float, float]) -> None:
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])
    ax.set_xlabel("x east [m]")
    ax.set_ylabel("y north [m]")
    ax.xaxis.set_major_locator(MaxNLocator(6, steps=[1, 2, 2.5, 5, 10]))
    ax.yaxis.set_major_locator(MaxNLocator(5, steps=[1, 2, 2.5, 5, 10]))


def _observed_mask(fields: Mapping[str, ArrayLike], key: str) -> NDArray[np.bool_] | None:
    """The ``"observed"`` mask of ``fields`` checked against field ``key``'s shape."""
    if "observed" not in fields:
        return None
    mask = np.asarray(fields["observed"])
    shape = np.shape(fields[key])
    if mask.shape != shape:
        raise ValueError(f"fields['observed']: shape {mask.shape} differs from {key}'s {shape}")
    if mask.dtype != bool:
        raise ValueError(f"fields['observed']: expected a boolean mask, got dtype {mask.dtype}")
    return mask


def _mark_targets(ax: Axes, targets_xy: ArrayLike | None, style: FigureStyle) -> None:
    if targets_xy is None:
        return
    pts = np.asarray(targets_xy, dtype=float).reshape(-1, 2)
    if len(pts):
        ax.plot(
            pts[:, 0],
            pts[:, 1],
            marker=TARGET_MARKER,
            color=_TARGET_COLOR,
            markersize=style.font_size_pt * 0.9,
            markeredgewidth=1.2,
            linestyle="none",
            label="targets",
            path_effects=_HALO,
            zorder=5,
        )


def _mark_argmin(ax: Axes, argmin_xy: ArrayLike | None, style: FigureStyle) -> None:
    if argmin_xy is None:
        return
    pts = np.asarray(argmin_xy, dtype=float).reshape(-1, 2)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if len(pts):
        ax.plot(
            pts[:, 0],
            pts[:, 1],
            "x",
            color="black",
            markersize=style.font_size_pt * 0.9,
            markeredgewidth=1.4,
            linestyle="none",
            label="argmin $F$",
            path_effects=_HALO,
            zorder=6,
        )


def _label_short_log_axis(cbar: Any, norm: Normalize) -> None:
    """Label 1-2-5 ticks on a log colour bar that spans fewer than three decades (the
    default labels only the powers of ten, which may be one or two there)."""
    if not isinstance(norm, LogNorm) or not (norm.vmin and norm.vmax):
        return
    lo, hi = float(norm.vmin), float(norm.vmax)
    if math.log10(hi / lo) >= 3.0:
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


def _field_image(
    path: str | Path,
    values: ArrayLike,
    extent_m: Sequence[float],
    *,
    style: FigureStyle,
    title: str,
    quantity: str,
    cmap: str,
    scale: str,
    observed: ArrayLike | None = None,
    footprint_field: bool = False,
    targets_xy: ArrayLike | None = None,
    argmin_xy: ArrayLike | None = None,
) -> tuple[Path, ...]:
    extent = _extent(extent_m)
    data = np.asarray(values, dtype=np.float64)
    if data.ndim != 2:
        raise ValueError(f"{quantity}: expected a 2-D field, got shape {data.shape}")
    shown = np.isfinite(data)
    if observed is not None:
        obs = np.asarray(observed, dtype=bool)
        if obs.shape != data.shape:
            raise ValueError(f"observed: shape {obs.shape} differs from the field's {data.shape}")
        shown &= obs
    if scale in ("log", "log_robust", "log_wide"):
        upper = ROBUST_PERCENTILES[1] if scale == "log_robust" else 100.0
        decades = LOG_DECADES
        if scale == "log_wide":
            decades = wide_decades(data, shown)
        color_scale = log_scale(data, shown, upper_percentile=upper, decades=decades)
        floor = color_scale.norm.vmin
        # below the floor (zeros included) is drawn in the floor's colour, not as "bad"
        image = np.ma.masked_array(np.maximum(np.where(shown, data, floor), floor), ~shown)
    else:
        color_scale = robust_scale(data, shown, log=scale == "robust_log")
        image = np.ma.masked_array(np.where(shown, data, color_scale.norm.vmin), ~shown)
    colormap = matplotlib.colormaps[cmap].with_extremes(bad=UNOBSERVED_COLOR)
    lines = 7.0 if footprint_field or targets_xy is not None or argmin_xy is not None else 6.0

    def draw() -> tuple[Path, ...]:
        fig, ax = _new_figure(style, _map_height(style, extent, lines))
        artist = ax.imshow(
            image,
            origin="lower",
            extent=extent,
            cmap=colormap,
            norm=color_scale.norm,
            interpolation="nearest",
        )
        note = color_scale.note
        if not shown.any():
            note = "no observed cells" if footprint_field else "no data"
        cbar = fig.colorbar(
            artist,
            ax=ax,
            orientation="horizontal",
            location="bottom",
            fraction=0.06,
            aspect=35,
            pad=0.01,
            extend=color_scale.extend,
        )
        cbar.set_label(f"{quantity}\n{note}", linespacing=1.15, fontsize=style.font_size_pt - 1)
        cbar.ax.tick_params(labelsize=style.font_size_pt - 1, pad=1.0)
        _label_short_log_axis(cbar, color_scale.norm)
        cbar.outline.set_linewidth(0.5)
        _mark_targets(ax, targets_xy, style)
        _mark_argmin(ax, argmin_xy, style)
        _map_axes(ax, extent)
        ax.set_title(title)
        handles, labels = ax.get_legend_handles_labels()
        if footprint_field:
            handles.append(Patch(facecolor=UNOBSERVED_COLOR, edgecolor="0.5", linewidth=0.4))
            labels.append(UNOBSERVED_LABEL)
        if handles:
            fig.legend(handles, labels, loc="outside lower center", ncols=len(handles))
        fit_map_height(fig, ax, extent)
        return _save(fig, path, style)

    return _styled(style, draw)


# ---------------------------------------------------------------------------------------
# One function per figure
# ---------------------------------------------------------------------------------------


def plot_belief_2d(
    path: str | Path,
    m_t: ArrayLike,
    extent_m: Sequence[float],
    *,
    targets_xy: ArrayLike | None = None,
    time_s: float | None = None,
    style: FigureStyle = DEFAULT_STYLE,
) -> tuple[Path, ...]:
    """Fig. 2 (top): the fused belief ``m_t`` over the map, log colour scale.

    Parameters
    ----------
    path : str or Path
        File stem to write (a ``.png``/``.pdf``/``.svg`` suffix is replaced by each of
        the style's formats).
    m_t : array_like, shape (rows, cols)
        Fused basic belief in a target per cell [-].
    extent_m : (float, float)
        Map ``(width, height)`` [m].
    targets_xy : array_like, shape (k, 2), optional
        Target positions [m], drawn as black '+'.
    time_s : float, optional
        Simulated time for the title [s].
    style : FigureStyle
        Size, fonts, formats.

    Returns
    -------
    tuple of Path
        The files written, one per format.
    """
    return _field_image(
        path,
        m_t,
        extent_m,
        style=style,
        title=_title("Fused belief $m_t(T)$", time_s),
        quantity="$m_t(T)$ [-]",
        cmap="viridis",
        scale="log",
        targets_xy=targets_xy,
    )


def plot_belief_3d(
    path: str | Path,
    m_t: ArrayLike,
    extent_m: Sequence[float],
    *,
    time_s: float | None = None,
    max_points: int = SURFACE_MAX_POINTS,
    style: FigureStyle = DEFAULT_STYLE,
) -> tuple[Path, ...]:
    """Fig. 2 (bottom): the fused belief ``m_t`` as a 3-D surface (linear height).

    The array is reduced to block maxima so at most ``max_points`` points lie along
    either axis, which keeps narrow peaks visible and the figure fast.

    Parameters
    ----------
    path : str or Path
        File stem to write.
    m_t : array_like, shape (rows, cols)
        Fused basic belief [-].
    extent_m : (float, float)
        Map ``(width, height)`` [m].
    time_s : float, optional
        Simulated time for the title [s].
    max_points : int
        Largest number of surface points along an axis.
    style : FigureStyle
        Size, fonts, formats.

    Returns
    -------
    tuple of Path
    """
    extent = _extent(extent_m)
    xx, yy, z = surface_grid(m_t, extent_m, max_points)
    # the power of ten goes into the label (an offset text would sit on the label)
    top = float(np.max(z)) if z.size else 0.0
    exponent = math.floor(math.log10(top)) if top > 0 and top < 0.01 else 0
    z_unit = 10.0**exponent
    z_label = "$m_t(T)$ [-]" if exponent == 0 else f"$m_t(T)$ [$10^{{{exponent}}}$]"

    def draw() -> tuple[Path, ...]:
        fig = Figure(figsize=(style.width_in, 0.68 * style.width_in), dpi=style.dpi)
        FigureCanvasAgg(fig)
        ax = fig.add_axes((-0.08, -0.08, 1.0, 1.1), projection="3d")
        ax.plot_surface(
            xx,
            yy,
            z / z_unit,
            cmap="viridis",
            linewidth=0,
            antialiased=False,
            rstride=1,
            cstride=1,
            rasterized=True,  # ~10^4 facets: one image in PDF/SVG, not 10^4 polygons
        )
        ax.set_xlim(extent[0], extent[1])
        ax.set_ylim(extent[2], extent[3])
        ax.set_box_aspect((extent[1], extent[3], 0.45 * max(extent[1], extent[3])), zoom=0.95)
        ax.view_init(elev=28, azim=-60)
        ax.set_xlabel("x east [m]", labelpad=-4)
        ax.set_ylabel("y north [m]", labelpad=-4)
        ax.zaxis.set_major_locator(MaxNLocator(4))
        ax.xaxis.set_major_locator(MaxNLocator(4))
        ax.yaxis.set_major_locator(MaxNLocator(3))
        ax.tick_params(axis="both", pad=-2, labelsize=style.font_size_pt - 1)
        ax.tick_params(axis="z", pad=1)
        # the label sits clear of the tick labels (they are pushed in by pad above)
        ax.set_zlabel(z_label, labelpad=2)
        for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
            axis.pane.set_facecolor((1, 1, 1, 0))
            axis._axinfo["grid"]["linewidth"] = 0.3
        fig.suptitle(_title("Fused belief $m_t(T)$", time_s), y=0.98, va="top")
        return _save(fig, path, style)

    return _styled(style, draw)


def surface_grid(
    m_t: ArrayLike, extent_m: Sequence[float], max_points: int = SURFACE_MAX_POINTS
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Block maxima of ``m_t`` for the 3-D surface, at most ``max_points`` a side.

    Parameters
    ----------
    m_t : array_like, shape (rows, cols)
        The field (NaN counts as 0).
    extent_m : (float, float)
        Map ``(width, height)`` [m].
    max_points : int
        Largest number of points along either axis, >= 2.

    Returns
    -------
    xx, yy, z : ndarray, shape (p, q)
        Block centres [m] and block maxima, ``p, q <= max_points``.
    """
    if max_points < 2:
        raise ValueError(f"max_points: must be >= 2, got {max_points!r}")
    data = np.nan_to_num(np.asarray(m_t, dtype=np.float64), nan=0.0)
    rows, cols = data.shape
    stride = max(1, math.ceil(max(rows, cols) / max_points))
    pr = (-rows) % stride
    pc = (-cols) % stride
    padded = np.pad(data, ((0, pr), (0, pc)), mode="edge")
    blocks = padded.reshape(padded.shape[0] // stride, stride, padded.shape[1] // stride, stride)
    z = blocks.max(axis=(1, 3))
    width, height = float(extent_m[0]), float(extent_m[1])
    x = (np.arange(z.shape[1]) * stride + 0.5 * stride) * width / cols
    y = (np.arange(z.shape[0]) * stride + 0.5 * stride) * height / rows
    xx, yy = np.meshgrid(np.minimum(x, width), np.minimum(y, height))
    return xx, yy, z


def plot_posterior(
    path: str | Path,
    posterior: ArrayLike,
    extent_m: Sequence[float],
    *,
    targets_xy: ArrayLike | None = None,
    time_s: float | None = None,
    style: FigureStyle = DEFAULT_STYLE,
) -> tuple[Path, ...]:
    """Fig. 3: the posterior ``p(T | phi)`` of the generative process, log colour scale
    from its maximum down to the 5th percentile of the cells (:func:`wide_decades`).

    Parameters
    ----------
    path : str or Path
        File stem to write.
    posterior : array_like, shape (rows, cols)
        Posterior probability of a target per cell [-].
    extent_m : (float, float)
        Map ``(width, height)`` [m].
    targets_xy : array_like, shape (k, 2), optional
        Target positions [m] ('+').
    time_s : float, optional
        Simulated time for the title [s].
    style : FigureStyle
        Size, fonts, formats.

    Returns
    -------
    tuple of Path
    """
    return _field_image(
        path,
        posterior,
        extent_m,
        style=style,
        title=_title(r"Posterior $p(\vartheta = T \mid \varphi)$", time_s),
        quantity="probability [-]",
        cmap="magma",
        scale="log_wide",
        targets_xy=targets_xy,
    )


def plot_kl(
    path: str | Path,
    kl: ArrayLike,
    extent_m: Sequence[float],
    *,
    observed: ArrayLike | None = None,
    time_s: float | None = None,
    style: FigureStyle = DEFAULT_STYLE,
) -> tuple[Path, ...]:
    """Fig. 4: the KL term of eq. (27) in the observed cells, robust linear scale.

    Parameters
    ----------
    path : str or Path
        File stem to write.
    kl : array_like, shape (rows, cols)
        ``sum_theta q ln(q / posterior)`` [nats]; NaN or inf outside the footprints.
    extent_m : (float, float)
        Map ``(width, height)`` [m].
    observed : array_like of bool, shape (rows, cols), optional
        Cells observed at the last tick; default: the finite cells of ``kl``. The other
        cells are drawn in :data:`UNOBSERVED_COLOR`.
    time_s : float, optional
        Simulated time for the title [s].
    style : FigureStyle
        Size, fonts, formats.

    Returns
    -------
    tuple of Path
    """
    return _field_image(
        path,
        kl,
        extent_m,
        style=style,
        title=_title(r"KL divergence $D_{KL}[p^* \,\|\, p(\vartheta \mid \varphi)]$", time_s),
        quantity="KL [nats]",
        cmap="plasma",
        scale="log_robust",
        observed=observed,
        footprint_field=True,
    )


def plot_surprisal(
    path: str | Path,
    surprisal: ArrayLike,
    extent_m: Sequence[float],
    *,
    observed: ArrayLike | None = None,
    time_s: float | None = None,
    style: FigureStyle = DEFAULT_STYLE,
) -> tuple[Path, ...]:
    """Fig. 5: the surprisal ``-ln p(phi)`` in the observed cells, robust linear scale.

    Parameters
    ----------
    path : str or Path
        File stem to write.
    surprisal : array_like, shape (rows, cols)
        ``-ln p(phi)`` [nats]; NaN or inf outside the footprints.
    extent_m : (float, float)
        Map ``(width, height)`` [m].
    observed : array_like of bool, shape (rows, cols), optional
        Cells observed at the last tick; default: the finite cells.
    time_s : float, optional
        Simulated time for the title [s].
    style : FigureStyle
        Size, fonts, formats.

    Returns
    -------
    tuple of Path
    """
    return _field_image(
        path,
        surprisal,
        extent_m,
        style=style,
        title=_title(r"Surprisal $-\ln p(\varphi)$", time_s),
        quantity="surprisal [nats]",
        cmap="viridis",
        scale="robust",
        observed=observed,
        footprint_field=True,
    )


def plot_free_energy(
    path: str | Path,
    free_energy: ArrayLike,
    extent_m: Sequence[float],
    *,
    observed: ArrayLike | None = None,
    argmin_xy: ArrayLike | None = None,
    time_s: float | None = None,
    style: FigureStyle = DEFAULT_STYLE,
) -> tuple[Path, ...]:
    """Fig. 6: the free energy ``F`` of eq. (27) in the observed cells, its argmin 'x'.

    Parameters
    ----------
    path : str or Path
        File stem to write.
    free_energy : array_like, shape (rows, cols)
        ``F`` [nats]; +inf or NaN outside the footprints.
    extent_m : (float, float)
        Map ``(width, height)`` [m].
    observed : array_like of bool, shape (rows, cols), optional
        Cells observed at the last tick; default: the finite cells.
    argmin_xy : array_like, shape (a, 2), optional
        Argmin of ``F`` per agent [m]. Default: the argmin of the array.
    time_s : float, optional
        Simulated time for the title [s].
    style : FigureStyle
        Size, fonts, formats.

    Returns
    -------
    tuple of Path
    """
    values = np.asarray(free_energy, dtype=np.float64)
    if argmin_xy is None:
        finite = np.isfinite(values)
        if observed is not None:
            finite &= np.asarray(observed, dtype=bool)
        if finite.any():
            flat = np.where(finite, values, np.inf).argmin()
            i, j = np.unravel_index(flat, values.shape)
            rows, cols = values.shape
            argmin_xy = np.array(
                [[(j + 0.5) * extent_m[0] / cols, (i + 0.5) * extent_m[1] / rows]]
            )
    return _field_image(
        path,
        values,
        extent_m,
        style=style,
        title=_title("Free energy $F$", time_s),
        quantity="$F$ [nats]",
        cmap="inferno",
        scale="robust_log",
        observed=observed,
        footprint_field=True,
        argmin_xy=argmin_xy,
    )


def thin_waypoints(waypoints: ArrayLike, max_markers: int) -> NDArray[np.float64]:
    """Waypoints to mark: repeats dropped, then at most ``max_markers`` evenly spaced.

    Parameters
    ----------
    waypoints : array_like, shape (k, 2)
        Waypoints in the order given [m] (NaN rows are dropped).
    max_markers : int
        Largest number of rows returned, >= 0.

    Returns
    -------
    ndarray, shape (<= max_markers, 2)
        The first and last distinct waypoints are kept when ``max_markers >= 2``.
    """
    if isinstance(max_markers, bool) or not isinstance(max_markers, int | np.integer):
        raise ValueError(f"max_markers: expected an integer >= 0, got {max_markers!r}")
    if max_markers < 0:
        raise ValueError(f"max_markers: must be >= 0, got {max_markers}")
    w = np.asarray(waypoints, dtype=float).reshape(-1, 2)
    w = w[np.all(np.isfinite(w), axis=1)]
    if len(w) > 1:
        keep = np.ones(len(w), dtype=bool)
        keep[1:] = np.any(w[1:] != w[:-1], axis=1)
        w = w[keep]
    if len(w) <= max_markers:
        return w
    if max_markers == 0:
        return w[:0]
    idx = np.unique(np.linspace(0, len(w) - 1, max_markers).round().astype(int))
    return w[idx]


def waypoint_cap(max_waypoints: int, n_agents: int) -> int:
    """Waypoint markers per agent: ``max_waypoints``, fewer beyond four agents.

    Beyond four agents the markers of all agents together stay at ``4 * max_waypoints``
    (but at least 10 per agent, and never more than ``max_waypoints``), so a swarm's
    figure is not buried in dots; 0 stays 0.

    Parameters
    ----------
    max_waypoints : int
        The style's cap per agent, >= 0.
    n_agents : int
        Number of agents, >= 0.

    Returns
    -------
    int
    """
    if max_waypoints <= 0:
        return 0
    if n_agents <= 4:
        return max_waypoints
    return min(max_waypoints, max(10, 4 * max_waypoints // n_agents))


def plot_trajectory(
    path: str | Path,
    tracks: Tracks,
    extent_m: Sequence[float],
    *,
    time_s: float | None = None,
    style: FigureStyle = DEFAULT_STYLE,
) -> tuple[Path, ...]:
    """Fig. 7: agents' and targets' tracks over the map.

    Each agent has its own colour (:func:`agent_colors`; legend by name, outside the
    axes): its track (line), its waypoints (small light dots, at most
    ``style.max_waypoints``), its last footprint (dashed circle) and where it is now
    (filled circle, drawn above the argmin of ``F``, a black 'x'); see
    :func:`waypoint_cap` for the number of waypoint markers. Occluders are grey
    rectangles; target tracks thin dark-grey lines, targets on the map black '+', and
    where targets left the map open black squares.

    Parameters
    ----------
    path : str or Path
        File stem to write.
    tracks : Tracks
        Everything drawn.
    extent_m : (float, float)
        Map ``(width, height)`` [m].
    time_s : float, optional
        Simulated time for the title [s].
    style : FigureStyle
        Size, fonts, formats, colours, waypoint cap.

    Returns
    -------
    tuple of Path
    """
    extent = _extent(extent_m)
    names = list(tracks.agents)
    colors = agent_colors(names, style)
    fs = style.font_size_pt
    n_legend = len(names) + 6
    wp_cap = waypoint_cap(style.max_waypoints, len(names))
    ncols = 3 if style.columns == 1 else 5
    legend_rows = math.ceil(n_legend / ncols)

    def draw() -> tuple[Path, ...]:
        fig, ax = _new_figure(style, _map_height(style, extent, 3.2 + legend_rows))
        handles: list[Any] = []
        labels: list[str] = []

        occ = tracks.occluder_array()
        for cx, cy, sx, sy in occ:
            ax.add_patch(
                Rectangle(
                    (cx - sx / 2, cy - sy / 2),
                    sx,
                    sy,
                    facecolor=OCCLUDER_COLOR,
                    edgecolor="0.3",
                    linewidth=0.5,
                    alpha=0.8,
                    zorder=1,
                )
            )
        drew_target_track = False
        for track in tracks.targets:
            pts = np.asarray(track, dtype=float).reshape(-1, 2)
            if len(pts) == 0:
                continue
            ax.plot(pts[:, 0], pts[:, 1], "-", color="0.35", linewidth=0.7, zorder=2)
            drew_target_track = True
        drew_wps = drew_fp = False
        for name in names:
            color = colors[name]
            pts = np.asarray(tracks.agents[name], dtype=float)
            pts = pts.reshape(-1, pts.shape[-1] if pts.ndim > 1 else 2)[:, :2]
            if len(pts):
                ax.plot(pts[:, 0], pts[:, 1], "-", color=color, linewidth=1.0, zorder=3)
            handles.append(Line2D([], [], color=color, linewidth=1.4))
            labels.append(name)
            wps = tracks.waypoints.get(name)
            if wps is not None and wp_cap > 0:
                w = thin_waypoints(wps, wp_cap)
                if len(w):
                    ax.plot(
                        w[:, 0],
                        w[:, 1],
                        "o",
                        color=color,
                        markersize=0.32 * fs,
                        markeredgewidth=0,
                        alpha=0.45,
                        linestyle="none",
                        zorder=3.5,
                    )
                    drew_wps = True
            fp = tracks.footprints.get(name)
            if fp is not None and fp[2] > 0:
                ax.add_patch(
                    Circle(
                        (fp[0], fp[1]),
                        fp[2],
                        fill=False,
                        edgecolor=color,
                        linestyle=(0, (3, 2)),
                        linewidth=0.8,
                        zorder=4,
                    )
                )
                drew_fp = True
        final = tracks.live_target_positions()
        if len(final):
            ax.plot(
                final[:, 0],
                final[:, 1],
                marker=TARGET_MARKER,
                color=_TARGET_COLOR,
                markersize=0.9 * fs,
                markeredgewidth=1.2,
                linestyle="none",
                zorder=5,
            )
        exits = tracks.exit_positions()
        if len(exits):
            ax.plot(
                exits[:, 0],
                exits[:, 1],
                "s",
                markerfacecolor="white",
                markeredgecolor=_TARGET_COLOR,
                markersize=0.55 * fs,
                markeredgewidth=0.9,
                linestyle="none",
                zorder=5,
                clip_on=False,  # exits lie on the map's edge: draw the whole square
            )
        argmin = None
        if tracks.argmin_xy is not None:
            argmin = np.asarray(tracks.argmin_xy, dtype=float).reshape(-1, 2)
            argmin = argmin[np.all(np.isfinite(argmin), axis=1)]
            if len(argmin):
                ax.plot(
                    argmin[:, 0],
                    argmin[:, 1],
                    "x",
                    color="black",
                    markersize=0.9 * fs,
                    markeredgewidth=1.3,
                    linestyle="none",
                    path_effects=_HALO,
                    zorder=6,
                )
        drew_agent = False
        for name in names:
            pts = np.asarray(tracks.agents[name], dtype=float)
            pts = pts.reshape(-1, pts.shape[-1] if pts.ndim > 1 else 2)[:, :2]
            last = _last_finite(pts)
            if last is not None:
                ax.plot(
                    last[0],
                    last[1],
                    "o",
                    markerfacecolor=colors[name],
                    markeredgecolor="black",
                    markersize=0.62 * fs,
                    markeredgewidth=0.7,
                    zorder=7,  # above the argmin mark
                )
                drew_agent = True

        # legend: agents by name, then the symbols shared by all
        def add(flag: bool, handle: Any, label: str) -> None:
            if flag:
                handles.append(handle)
                labels.append(label)

        grey = "0.4"
        add(
            drew_agent,
            Line2D(
                [],
                [],
                marker="o",
                color="none",
                markerfacecolor=grey,
                markeredgecolor="black",
                markersize=0.62 * fs,
                markeredgewidth=0.7,
            ),
            "agent now",
        )
        add(
            drew_wps,
            Line2D(
                [],
                [],
                marker="o",
                color="none",
                markerfacecolor=grey,
                alpha=0.6,
                markeredgewidth=0,
                markersize=0.45 * fs,
            ),
            "waypoints",
        )
        add(
            drew_fp,
            Line2D([], [], color=grey, linestyle=(0, (3, 2)), linewidth=0.8),
            "last footprint",
        )
        add(
            argmin is not None and len(argmin) > 0,
            Line2D(
                [],
                [],
                marker="x",
                color="black",
                linestyle="none",
                markersize=0.9 * fs,
                markeredgewidth=1.3,
            ),
            "argmin $F$",
        )
        add(
            len(final) > 0,
            Line2D(
                [],
                [],
                marker=TARGET_MARKER,
                color=_TARGET_COLOR,
                linestyle="none",
                markersize=0.9 * fs,
                markeredgewidth=1.2,
            ),
            "targets",
        )
        add(drew_target_track, Line2D([], [], color="0.35", linewidth=0.7), "target tracks")
        add(
            len(exits) > 0,
            Line2D(
                [],
                [],
                marker="s",
                color="none",
                markerfacecolor="white",
                markeredgecolor=_TARGET_COLOR,
                markersize=0.55 * fs,
                markeredgewidth=0.9,
            ),
            "target left map",
        )
        add(
            len(occ) > 0,
            Patch(facecolor=OCCLUDER_COLOR, edgecolor="0.3", linewidth=0.5, alpha=0.8),
            "occluders",
        )
        _map_axes(ax, extent)
        ax.set_title(_title("Trajectories", time_s))
        if handles:
            fig.legend(handles, labels, loc="outside lower center", ncols=ncols)
        fit_map_height(fig, ax, extent)
        return _save(fig, path, style)

    return _styled(style, draw)


def plot_progress(
    path: str | Path,
    progress: ProgressSeries,
    *,
    style: FigureStyle = DEFAULT_STYLE,
) -> tuple[Path, ...]:
    """Fig. 8: coverage, mean idleness and the targets detected so far, against time.

    Three stacked panels share the time axis.

    Parameters
    ----------
    path : str or Path
        File stem to write.
    progress : ProgressSeries
        The series.
    style : FigureStyle
        Size, fonts, formats.

    Returns
    -------
    tuple of Path
    """
    if not isinstance(progress, ProgressSeries):
        raise ValueError(f"progress: expected a ProgressSeries, got {type(progress).__name__}")
    t = progress.t_s
    color = style.colors[0]

    def draw() -> tuple[Path, ...]:
        height = 0.72 * style.width_in + 4 * _line_in(style)
        fig = Figure(figsize=(style.width_in, height), dpi=style.dpi, layout="constrained")
        FigureCanvasAgg(fig)
        axes = fig.subplots(3, 1, sharex=True)
        axes[0].plot(t, 100.0 * progress.coverage, color=color)
        axes[0].set_ylabel("coverage [%]")
        axes[0].set_ylim(0, 100)
        axes[1].plot(t, progress.mean_idleness_s, color=color)
        axes[1].set_ylabel("mean\nidleness [s]")
        axes[1].set_ylim(bottom=0)
        axes[2].step(t, progress.detections, where="post", color=color)
        axes[2].set_ylabel("targets\ndetected")
        axes[2].set_ylim(bottom=0)
        axes[2].set_xlabel("time [s]")
        axes[2].set_xlim(min(0.0, float(t[0])), float(t[-1]))
        for ax in axes:
            ax.grid(True, linewidth=0.3, color="0.85")
            ax.yaxis.set_major_locator(MaxNLocator(4))
            ax.spines[["top", "right"]].set_visible(False)
        axes[2].yaxis.set_major_locator(MaxNLocator(4, integer=True))  # a count of targets
        fig.align_ylabels(axes)
        axes[0].set_title("Mission progress")
        return _save(fig, path, style)

    return _styled(style, draw)


# ---------------------------------------------------------------------------------------
# All at once
# ---------------------------------------------------------------------------------------

#: Figure key to file stem; each figure is written as ``STEM.FORMAT`` per format.
FIGURE_STEMS: dict[str, str] = {
    "mt_2d": "fig2_mt_2d",
    "mt_3d": "fig2_mt_3d",
    "posterior": "fig3_posterior",
    "kl": "fig4_kl",
    "surprisal": "fig5_surprisal",
    "free_energy": "fig6_free_energy",
    "trajectory": "fig7_trajectory",
    "progress": "fig8_progress",
}


def write_all_figures(
    out_dir: str | Path,
    fields: Mapping[str, ArrayLike],
    tracks: Tracks,
    *,
    extent_m: Sequence[float],
    time_s: float | None = None,
    prefix: str = "",
    surface: bool = True,
    style: FigureStyle = DEFAULT_STYLE,
    progress: ProgressSeries | None = None,
) -> dict[str, tuple[Path, ...]]:
    """Write every figure that the given data allow, in every format of ``style``.

    Parameters
    ----------
    out_dir : str or Path
        Folder for the files (created if missing).
    fields : mapping of str to array_like, shape (rows, cols)
        Any of :data:`FIELD_KEYS`: ``"m_t"`` (fused belief), ``"posterior"``,
        ``"kl"``, ``"surprisal"``, ``"free_energy"`` (the last three NaN/inf outside
        the footprints) and ``"observed"`` (bool, the cells observed at the last tick;
        default: the finite cells of each of the last three). Missing keys skip their
        figure.
    tracks : Tracks
        Agent and target tracks, waypoints, current argmin of ``F``, occluders, last
        footprints.
    extent_m : (float, float)
        Map ``(width, height)`` [m].
    time_s : float, optional
        Simulated time, shown in the titles [s].
    prefix : str
        Prepended to every file name (e.g. ``"t0050s_"`` for snapshots).
    surface : bool
        Also draw the 3-D surface (the slowest figure).
    style : FigureStyle
        Size, fonts, dpi and formats.
    progress : ProgressSeries, optional
        Coverage, idleness and detections over time; ``None`` skips ``fig8_progress``.

    Returns
    -------
    dict of str to tuple of Path
        Figure key (see :data:`FIGURE_STEMS`) to the files written, one per format in
        the order of ``style.formats``.

    Raises
    ------
    ValueError
        Unknown field keys, an ``observed`` mask of the wrong shape or type, a bad
        ``style`` or ``progress``.
    """
    unknown = set(fields) - set(FIELD_KEYS)
    if unknown:
        raise ValueError(f"fields: unknown keys {sorted(unknown)}; expected some of {FIELD_KEYS}")
    if not isinstance(style, FigureStyle):
        raise ValueError(f"style: expected a FigureStyle, got {type(style).__name__}")
    if progress is not None and not isinstance(progress, ProgressSeries):
        raise ValueError(f"progress: expected a ProgressSeries, got {type(progress).__name__}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    # Figs. 2-3 mark the targets on the map now; Fig. 7 also marks where others left.
    targets_xy = tracks.live_target_positions()

    def name(key: str) -> Path:
        return out / f"{prefix}{FIGURE_STEMS[key]}"

    written: dict[str, tuple[Path, ...]] = {}
    if "m_t" in fields:
        written["mt_2d"] = plot_belief_2d(
            name("mt_2d"),
            fields["m_t"],
            extent_m,
            targets_xy=targets_xy,
            time_s=time_s,
            style=style,
        )
        if surface:
            written["mt_3d"] = plot_belief_3d(
                name("mt_3d"), fields["m_t"], extent_m, time_s=time_s, style=style
            )
    if "posterior" in fields:
        written["posterior"] = plot_posterior(
            name("posterior"),
            fields["posterior"],
            extent_m,
            targets_xy=targets_xy,
            time_s=time_s,
            style=style,
        )
    footprint_plots: dict[str, Callable[..., tuple[Path, ...]]] = {
        "kl": plot_kl,
        "surprisal": plot_surprisal,
        "free_energy": plot_free_energy,
    }
    for key, plot in footprint_plots.items():
        if key not in fields:
            continue
        extra: dict[str, Any] = {"argmin_xy": tracks.argmin_xy} if key == "free_energy" else {}
        written[key] = plot(
            name(key),
            fields[key],
            extent_m,
            observed=_observed_mask(fields, key),
            time_s=time_s,
            style=style,
            **extra,
        )
    written["trajectory"] = plot_trajectory(
        name("trajectory"), tracks, extent_m, time_s=time_s, style=style
    )
    if progress is not None:
        written["progress"] = plot_progress(name("progress"), progress, style=style)
    return written
