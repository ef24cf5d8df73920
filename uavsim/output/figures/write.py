"""Every figure of a run at once: :func:`write_all_figures` and the file stems of
:data:`FIGURE_STEMS` (each figure is written as ``STEM.FORMAT``, once per format).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from functools import partial
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uavsim.output.figures.fields import FIELD_FIGURES, plot_field
from uavsim.output.figures.parallel import run_jobs
from uavsim.output.figures.progress import ProgressSeries, plot_progress
from uavsim.output.figures.style import DEFAULT_STYLE, FigureStyle
from uavsim.output.figures.surface import plot_belief_3d
from uavsim.output.figures.trajectory import Tracks, plot_trajectory

__all__ = ["FIELD_KEYS", "FIGURE_STEMS", "write_all_figures"]

#: Keys of the ``fields`` mapping that :func:`write_all_figures` reads: a field per
#: figure of :data:`~.fields.FIELD_FIGURES`, and the cells observed at the last tick.
FIELD_KEYS: tuple[str, ...] = (*FIELD_FIGURES, "observed")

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

# the figure key of each field (the belief has two figures: 2-D here, 3-D below)
_FIELD_FIGURE_KEY = {"m_t": "mt_2d"}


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
    fork: bool | None = None,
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
        Also draw the 3-D surface.
    style : FigureStyle
        Size, fonts, dpi and formats.
    progress : ProgressSeries, optional
        Coverage, idleness and detections over time; ``None`` skips ``fig8_progress``.
    fork : bool, optional
        Draw half of the figures in a forked child process
        (:func:`uavsim.output.figures.parallel.run_jobs`): ``None`` (default) where that
        is safe and two cores are free, ``False`` never.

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

    jobs: dict[str, Callable[[], tuple[Path, ...]]] = {}
    for field, figure in FIELD_FIGURES.items():
        if field not in fields:
            continue
        key = _FIELD_FIGURE_KEY.get(field, field)
        observed = _observed_mask(fields, field) if figure.observed_only else None
        jobs[key] = partial(
            plot_field,
            name(key),
            figure,
            fields[field],
            extent_m,
            observed=observed,
            targets_xy=None if figure.observed_only else targets_xy,
            argmin_xy=tracks.argmin_xy if figure.marks_argmin else None,
            time_s=time_s,
            style=style,
        )
        if field == "m_t" and surface:
            jobs["mt_3d"] = partial(
                plot_belief_3d, name("mt_3d"), fields["m_t"], extent_m, time_s=time_s, style=style
            )
    jobs["trajectory"] = partial(
        plot_trajectory, name("trajectory"), tracks, extent_m, time_s=time_s, style=style
    )
    if progress is not None:
        jobs["progress"] = partial(plot_progress, name("progress"), progress, style=style)
    return dict(zip(jobs, run_jobs(list(jobs.values()), fork=fork), strict=True))
