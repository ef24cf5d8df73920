"""Fig. 8, ``fig8_progress``: coverage, mean idleness and the targets detected so far,
against time (a :class:`ProgressSeries`, e.g. from the mission's metrics tracker).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.ticker import MaxNLocator
from numpy.typing import NDArray

from uavsim.output.figures.canvas import new_figure
from uavsim.output.figures.layout import lay_out_stack, title_at_top
from uavsim.output.figures.save import save_figure, styled
from uavsim.output.figures.style import DEFAULT_STYLE, FigureStyle

__all__ = ["ProgressSeries", "plot_progress"]


@dataclass(frozen=True)
class ProgressSeries:
    """Mission progress against time, for ``fig8_progress``.

    Raises
    ------
    ValueError
        Not 1-D, different lengths, empty, non-finite, or out of range; the message
        names the argument.
    """

    #: Simulated times, strictly increasing [s]; an array, shape ``(n,)``.
    t_s: NDArray[np.float64]
    #: Fraction of the map's cells observed at least once up to ``t_s``, in [0, 1]; an array, shape
    #: ``(n,)``.
    coverage: NDArray[np.float64]
    #: Mean over the cells of the time since each was last observed [s], >= 0; an array, shape
    #: ``(n,)``.
    mean_idleness_s: NDArray[np.float64]
    #: Number of targets detected at least once up to ``t_s`` (the mission's ``targets_detected``),
    #: non-decreasing, >= 0; an array, shape ``(n,)``.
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
        fig = new_figure(style, 0.72 * style.width_in + 4 * style.line_height_in)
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
        title_at_top(axes[0], "Mission progress")
        lay_out_stack(fig, axes)
        return save_figure(fig, path, style)

    return styled(style, draw)
