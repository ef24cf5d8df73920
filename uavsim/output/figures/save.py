"""Saving a figure: once per format of its style, each file written atomically.

Every figure is drawn on its own :class:`matplotlib.figure.Figure` with the Agg canvas
(no pyplot state, so this is safe in worker processes and never opens a window), inside
:func:`styled` (the style's matplotlib settings, for this figure only), and written by
:func:`save_figure` in every format the style asks for (PNG, PDF, SVG: one file per
format, same stem), each atomically (temporary file in the same folder, then
``os.replace``: :func:`uavsim.output.atomic.atomic_write_bytes`). The files carry no
date or software stamp, so the same input gives the same bytes.
"""

from __future__ import annotations

import io
from collections.abc import Callable
from pathlib import Path
from typing import Any, cast

import matplotlib
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from PIL import Image

from uavsim.output.atomic import atomic_write_bytes
from uavsim.output.figures.style import FORMATS, FigureStyle

__all__ = ["PNG_COMPRESS_LEVEL", "figure_stem", "save_figure", "styled"]

#: zlib level of the PNG files: half the encoding time of Pillow's default (6) for files
#: about a tenth larger; the pixels are the same.
PNG_COMPRESS_LEVEL = 3

# no creation date or software version in the files (same input, same bytes); PNGs are
# written by _write_png, which adds neither
_SAVE_OPTIONS: dict[str, dict[str, Any]] = {
    "pdf": {"metadata": {"CreationDate": None}},
    "svg": {"metadata": {"Date": None}},
}


def figure_stem(path: str | Path) -> Path:
    """``path`` without a known figure suffix (``t0010.0s_fig2`` keeps its dot)."""
    p = Path(path)
    if p.suffix.lower().lstrip(".") in FORMATS:
        return p.with_suffix("")
    return p


def save_figure(fig: Figure, path: str | Path, style: FigureStyle) -> tuple[Path, ...]:
    """Write ``fig`` once per format of ``style``, each atomically.

    Parameters
    ----------
    fig : Figure
        The drawn figure.
    path : str or Path
        File stem (a ``.png``/``.pdf``/``.svg`` suffix is replaced by each format's).
    style : FigureStyle
        Formats and resolution.

    Returns
    -------
    tuple of Path
        The files written, in the order of ``style.formats``.
    """
    stem = figure_stem(path)
    stem.parent.mkdir(parents=True, exist_ok=True)
    written = []
    for fmt in style.formats:
        buffer = io.BytesIO()
        if fmt == "png":
            _write_png(fig, buffer, style.dpi)
        else:
            fig.savefig(buffer, format=fmt, dpi=style.dpi, **_SAVE_OPTIONS[fmt])
        final = stem.with_name(f"{stem.name}.{fmt}")
        written.append(atomic_write_bytes(final, buffer.getvalue()))
    return tuple(written)


def _write_png(fig: Figure, buffer: io.BytesIO, dpi: float) -> None:
    """``fig`` drawn at ``dpi`` as a PNG into ``buffer``: as ``savefig`` writes it, but in
    RGB when every pixel is opaque (as the figures' white background makes them): the
    same pixels, and a quarter less to encode."""
    fig.set_dpi(dpi)
    canvas = cast(FigureCanvasAgg, fig.canvas)  # every figure is on an Agg canvas
    canvas.draw()
    rgba = np.asarray(canvas.buffer_rgba())
    pixels = rgba[..., :3] if rgba[..., 3].min() == 255 else rgba
    Image.fromarray(pixels).save(
        buffer, format="png", dpi=(dpi, dpi), compress_level=PNG_COMPRESS_LEVEL
    )


def styled(style: FigureStyle, draw: Callable[[], tuple[Path, ...]]) -> tuple[Path, ...]:
    """``draw()`` under the matplotlib settings of ``style`` (:meth:`FigureStyle.rc`)."""
    with matplotlib.rc_context(style.rc()):
        return draw()
