"""Colour scales of the map fields: limits that show the data, and the words that state
them on the colour bar.

Every scale is a :class:`ColorScale`: a normalisation, a note printed under the colour
bar's quantity (log with its floor, or the robust limits) and the colour bar's
``extend``. :func:`color_scale` chooses one by a :class:`Scale` rule:

- :attr:`Scale.LOG_MAX`: log, from the maximum down :data:`LOG_DECADES` decades (``m_t``:
  the map spans many decades);
- :attr:`Scale.LOG_WIDE`: log, from the maximum down to the 5th percentile of the positive
  cells (:func:`wide_decades`; the posterior spans hundreds of decades once land is
  re-observed);
- :attr:`Scale.LOG_P99`: log, from the 99th percentile of the cells down
  :data:`LOG_DECADES` decades (KL: 17 decades in a real run, mostly ~0, with a thin rim
  of extreme cells at the footprint's edge);
- :attr:`Scale.PERCENTILE_LINEAR`, :attr:`Scale.PERCENTILE_LOG`: linear or log between
  the 1st and 99th percentile of the cells (:func:`robust_limits`; surprisal and ``F``).

Limits come from the finite cells of a mask (the cells observed at the last tick), so
cells outside it never set them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np
from matplotlib.colors import LogNorm, Normalize
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "LOG_DECADES",
    "ROBUST_PERCENTILES",
    "WIDE_FLOOR_PERCENTILE",
    "ColorScale",
    "Scale",
    "color_scale",
    "finite_within",
    "log_limits",
    "log_scale",
    "robust_limits",
    "robust_scale",
    "wide_decades",
]

#: Robust colour limits of the footprint fields: these percentiles of the observed cells.
ROBUST_PERCENTILES: tuple[float, float] = (1.0, 99.0)

#: Decades shown below the maximum on the log colour scales of ``m_t`` and the posterior.
LOG_DECADES = 6.0

#: Percentile of the positive cells that sets the floor of a :attr:`Scale.LOG_WIDE` scale.
WIDE_FLOOR_PERCENTILE = 5.0


class Scale(Enum):
    """The rule that chooses a field's colour limits (see the module docstring)."""

    LOG_MAX = "log_max"
    LOG_WIDE = "log_wide"
    LOG_P99 = "log_p99"
    PERCENTILE_LINEAR = "percentile_linear"
    PERCENTILE_LOG = "percentile_log"


# Its docstring's attribute list has the shape of every small frozen dataclass's (e.g.
# scenario.reference.KeyDoc, models.sensor.ScoreWindow, fields.FieldFigure): a
# documentation convention, no logic to share.
@dataclass(frozen=True)
class ColorScale:
    """A colour normalisation and the words that state it on the colour bar."""

    #: Linear or log normalisation with its limits.
    norm: Normalize
    #: How the limits were chosen, printed under the colour bar's quantity.
    note: str
    #: Colour-bar ``extend`` ("neither", "min", "max", "both"): triangles for values outside the
    #: limits.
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


def finite_within(
    data: NDArray[np.float64], mask: ArrayLike | None, name: str = "mask"
) -> NDArray[np.bool_]:
    """Where ``data`` is finite and, when given, ``mask`` (named ``name``) is true.

    Raises
    ------
    ValueError
        A ``mask`` of another shape than ``data``.
    """
    ok = np.isfinite(data)
    if mask is not None:
        m = np.asarray(mask, dtype=bool)
        if m.shape != data.shape:
            raise ValueError(f"{name}: shape {m.shape} differs from the field's {data.shape}")
        ok &= m
    return ok


def _finite_cells(values: ArrayLike, mask: ArrayLike | None) -> NDArray[np.float64]:
    """The finite cells of a field, those of ``mask`` only when given, 1-D float64
    (:func:`finite_within`)."""
    data = np.asarray(values, dtype=np.float64)
    return data[finite_within(data, mask)]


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
    extend = _extend(_finite_cells(values, mask), floor, vmax)
    if upper_percentile >= 100.0:
        note = f"log scale, floor {_fmt_sci(floor)} = max/$10^{{{decades:g}}}$"
    else:
        note = (
            f"log scale, top: {upper_percentile:g}th percentile of observed cells, "
            f"floor: top/$10^{{{decades:g}}}$"
        )
    return ColorScale(LogNorm(vmin=floor, vmax=vmax), note, extend)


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


def _extend(cells: NDArray[np.float64], lo: float, hi: float) -> str:
    """Colour-bar ``extend`` for the cells below ``lo`` and above ``hi``."""
    below, above = bool(np.any(cells < lo)), bool(np.any(cells > hi))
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
    extend = _extend(_finite_cells(values, mask), lo, hi)
    p_lo, p_hi = ROBUST_PERCENTILES
    limits = f"{p_lo:g}st-{p_hi:g}th percentile of observed cells"
    if log and lo > 0:
        return ColorScale(LogNorm(vmin=lo, vmax=hi), f"log scale, limits: {limits}", extend)
    return ColorScale(Normalize(vmin=lo, vmax=hi), f"linear, limits: {limits}", extend)


def color_scale(values: ArrayLike, mask: ArrayLike | None, scale: Scale | str) -> ColorScale:
    """The colour scale of a field by the rule ``scale``.

    Parameters
    ----------
    values : array_like, shape (rows, cols)
        The field.
    mask : array_like of bool, shape (rows, cols), optional
        Cells whose finite values set the limits; default every finite cell.
    scale : Scale or str
        The rule, or its value (``"log_max"``, ...).

    Returns
    -------
    ColorScale

    Raises
    ------
    ValueError
        ``scale`` names no rule.
    """
    try:
        rule = Scale(scale)
    except ValueError:
        known = ", ".join(s.value for s in Scale)
        raise ValueError(f"scale: unknown {scale!r}; expected one of {known}") from None
    if rule is Scale.LOG_MAX:
        return log_scale(values, mask)
    if rule is Scale.LOG_WIDE:
        return log_scale(values, mask, decades=wide_decades(values, mask))
    if rule is Scale.LOG_P99:
        return log_scale(values, mask, upper_percentile=ROBUST_PERCENTILES[1])
    return robust_scale(values, mask, log=rule is Scale.PERCENTILE_LOG)
