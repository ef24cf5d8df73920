"""Fig. 7, ``fig7_trajectory``: everything that moved over the map.

Each agent's track in its own colour (:func:`~.style.agent_colors`), its waypoints
(thinned: :func:`thin_waypoints`, :func:`waypoint_cap`), the agent now (above the
argmin of ``F``), its last footprint, the occluders, the targets' tracks, where they are
and where they left the map; the legend outside the axes. The input is a :class:`Tracks`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.lines import Line2D
from matplotlib.patches import Circle
from numpy.typing import ArrayLike, NDArray

from uavsim.output.figures.layout import lay_out_map, title_at_top
from uavsim.output.figures.maps import (
    draw_occluders,
    map_extent,
    mark_argmin,
    mark_targets,
    new_map_figure,
    occluder_handle,
    set_map_axes,
    time_title,
)
from uavsim.output.figures.save import save_figure, styled
from uavsim.output.figures.style import (
    DEFAULT_STYLE,
    TARGET_COLOR,
    FigureStyle,
    agent_colors,
    argmin_mark,
    target_mark,
)

__all__ = ["Tracks", "plot_trajectory", "thin_waypoints", "waypoint_cap"]


@dataclass(frozen=True)
class Tracks:
    """Everything that moves over the map (and the occluders), for the trajectory figure.

    Raises
    ------
    ValueError
        ``occluders`` or ``footprints`` malformed; the message names the field.
    """

    #: Each agent's recorded positions [m], by name, in scenario order (z is ignored); each an
    #: array, shape ``(n, 2) or (n, 3)``.
    agents: Mapping[str, NDArray[np.float64]] = field(default_factory=dict)
    #: Each target's true positions [m]; NaN rows after it left the map; each an array, shape
    #: ``(n, 2)``.
    targets: Sequence[NDArray[np.float64]] = ()
    #: Waypoints each agent has been given [m] (optional; e.g. one row per tick, repeats are
    #: dropped before thinning); each an array, shape ``(k, 2)``.
    waypoints: Mapping[str, NDArray[np.float64]] = field(default_factory=dict)
    #: Current argmin of ``F`` per agent [m] (NaN rows are skipped); an array, shape ``(a, 2)``, or
    #: None.
    argmin_xy: NDArray[np.float64] | None = None
    #: Occluders as ``(center_x, center_y, size_x, size_y)`` [m] (e.g. from the scenario's
    #: ``center_xy`` and the first two of ``size_xyz``); sizes > 0.
    occluders: ArrayLike = ()
    #: Each agent's last sensor footprint as ``(x, y, radius_m)`` [m], by agent name.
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


def _xy(track: ArrayLike) -> NDArray[np.float64]:
    """The ``(x, y)`` columns ``(n, 2)`` of positions ``(n, 2)`` or ``(n, 3)`` [m]."""
    pts = np.asarray(track, dtype=float)
    return pts.reshape(-1, pts.shape[-1] if pts.ndim > 1 else 2)[:, :2]


def _last_finite(track: NDArray[np.float64]) -> NDArray[np.float64] | None:
    """The last row of ``track`` whose x and y are finite, its ``(x, y)``; else None."""
    if track.size == 0:
        return None
    track = track.reshape(-1, track.shape[-1])
    ok = np.all(np.isfinite(track[:, :2]), axis=1)
    if not ok.any():
        return None
    return track[np.flatnonzero(ok)[-1], :2]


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


# The signature of every plot_* function (file, data, extent, then time and style by
# keyword): one convention for different figures, nothing to share.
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
    extent = map_extent(extent_m)
    names = list(tracks.agents)
    colors = agent_colors(names, style)
    fs = style.font_size_pt
    wp_cap = waypoint_cap(style.max_waypoints, len(names))
    ncols = 3 if style.columns == 1 else 5

    def draw() -> tuple[Path, ...]:
        fig, ax = new_map_figure(style)
        # the look of each mark, once: on the map and in the legend
        # (matplotlib's line properties, of several types)
        now: dict[str, Any] = dict(
            marker="o", markeredgecolor="black", markersize=0.62 * fs, markeredgewidth=0.7
        )
        dashed: dict[str, Any] = dict(linestyle=(0, (3, 2)), linewidth=0.8)
        target_track: dict[str, Any] = dict(color="0.35", linewidth=0.7)
        left: dict[str, Any] = dict(
            marker="s",
            markerfacecolor="white",
            markeredgecolor=TARGET_COLOR,
            markersize=0.55 * fs,
            markeredgewidth=0.9,
            linestyle="none",
        )
        handles: list[Any] = []  # agents by name, then the symbols drawn
        labels: list[str] = []

        occluders = draw_occluders(ax, tracks.occluder_array())
        drew_target_track = False
        for track in tracks.targets:
            pts = np.asarray(track, dtype=float).reshape(-1, 2)
            if len(pts):
                ax.plot(pts[:, 0], pts[:, 1], "-", **target_track, zorder=2)
                drew_target_track = True
        drew_wps = drew_fp = drew_agent = False
        for name in names:
            color = colors[name]
            pts = _xy(tracks.agents[name])
            if len(pts):
                ax.plot(pts[:, 0], pts[:, 1], "-", color=color, linewidth=1.0, zorder=3)
            handles.append(Line2D([], [], color=color, linewidth=1.4))
            labels.append(name)
            wps = tracks.waypoints.get(name)
            w = thin_waypoints(wps, wp_cap) if wps is not None and wp_cap > 0 else np.empty((0, 2))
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
                ring = Circle(fp[:2], fp[2], fill=False, edgecolor=color, **dashed, zorder=4)
                ax.add_patch(ring)
                drew_fp = True
        n_targets = mark_targets(ax, tracks.live_target_positions(), style, halo=False)
        exits = tracks.exit_positions()
        if len(exits):
            # exits lie on the map's edge: the whole square is drawn
            ax.plot(exits[:, 0], exits[:, 1], **left, zorder=5, clip_on=False)
        n_argmin = mark_argmin(ax, tracks.argmin_xy, style)
        for name in names:
            last = _last_finite(_xy(tracks.agents[name]))
            if last is not None:  # above the argmin mark
                ax.plot(*last, markerfacecolor=colors[name], **now, zorder=7)
                drew_agent = True
        grey = "0.4"
        # in the legend, waypoints are larger and more opaque than on the map
        waypoint: dict[str, Any] = dict(
            marker="o", markerfacecolor=grey, markeredgewidth=0, alpha=0.6
        )
        symbols = [
            (drew_agent, Line2D([], [], color="none", markerfacecolor=grey, **now), "agent now"),
            (
                drew_wps,
                Line2D([], [], color="none", markersize=0.45 * fs, **waypoint),
                "waypoints",
            ),
            (drew_fp, Line2D([], [], color=grey, **dashed), "last footprint"),
            (n_argmin > 0, Line2D([], [], **argmin_mark(style)), "argmin $F$"),
            (n_targets > 0, Line2D([], [], **target_mark(style)), "targets"),
            (drew_target_track, Line2D([], [], **target_track), "target tracks"),
            (len(exits) > 0, Line2D([], [], color="none", **left), "target left map"),
            (len(occluders) > 0, occluder_handle(), "occluders"),
        ]
        for drawn, handle, label in symbols:
            if drawn:
                handles.append(handle)
                labels.append(label)
        set_map_axes(ax, extent)
        title_at_top(ax, time_title("Trajectories", time_s))
        legend = None
        if handles:
            legend = fig.legend(handles, labels, loc="outside lower center", ncols=ncols)
        lay_out_map(fig, ax, extent, legend=legend)
        return save_figure(fig, path, style)

    return styled(style, draw)
