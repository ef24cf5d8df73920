"""Where a waypoint may lie: on the map and off the buildings.

The mission clips every waypoint to the map; the planners of the literature
(:mod:`uavsim.planner.decay_coverage`, :mod:`uavsim.planner.ergodic`,
:mod:`uavsim.planner.importance`) also keep their waypoints off the footprints of the
buildings the scene declares (:attr:`uavsim.planner.protocol.PlannerView.occluders`;
:func:`uavsim.models.scene.building_mask`): a building is not ground a target can be on,
so none of these methods has a reason to fly to it. Tree canopy is ground (targets drive
and park under it). The agents fly above every building either way (the families keep
buildings at least 10 m below the flight altitude); this only decides where the waypoints
go.

Pure numpy; no PyBullet.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, Generic, TypeVar

import numpy as np

from uavsim.models.grid import Grid
from uavsim.models.options import take_options
from uavsim.models.scene import OccluderSpec, building_mask

__all__ = ["Ground", "GroundCache", "GroundPlanner"]

#: Headings tried on each side of a blocked step before giving up, 15 degrees apart.
_TURNS = 12

#: Rounds of deconfliction and moving off buildings in :meth:`Ground.settle`.
_SETTLE_ROUNDS = 8


class Ground:
    """The map's cells that a waypoint may lie on.

    Parameters
    ----------
    grid : Grid
        The map.
    occluders : sequence of OccluderSpec
        The scene's occluders; the buildings among them (``base_z == 0``) are off limits.

    Attributes
    ----------
    built : ndarray of bool, shape (rows, cols)
        Cells under a building (read-only).
    """

    def __init__(self, grid: Grid, occluders: Sequence[OccluderSpec] = ()) -> None:
        self.grid = grid
        self.occluders = tuple(occluders)
        built = building_mask(grid, self.occluders)
        built.setflags(write=False)
        self.built = built
        #: (x0, x1, y0, y1) of each building's footprint [m]
        self._boxes = np.array(
            [o.bounds_xy for o in self.occluders if o.is_building], dtype=float
        ).reshape(-1, 4)

    def free(self, xy: np.ndarray) -> bool:
        """Whether the point ``xy`` [m] lies on the map and outside every building's
        footprint (its closed rectangle)."""
        if not self.grid.contains(xy):
            return False
        x, y = float(xy[0]), float(xy[1])
        b = self._boxes
        inside = (b[:, 0] <= x) & (x <= b[:, 1]) & (b[:, 2] <= y) & (y <= b[:, 3])
        return not bool(inside.any())

    def nearest_free(self, xy: np.ndarray) -> np.ndarray:
        """The point ``xy`` [m] clipped to the map, or the nearest centre of a cell not
        under a building if that lies on one, shape (2,) (such a centre lies outside
        every building's footprint: :func:`uavsim.models.scene.building_mask`)."""
        point = self.grid.clip_xy(np.asarray(xy, dtype=float).reshape(2))
        if self.free(point):
            return point
        grid = self.grid
        reach = grid.cell_m
        limit = math.hypot(grid.width_m, grid.height_m)
        while True:
            win = grid.window(point, reach)
            dx, dy = grid.window_offsets(point, win)
            d2 = dy[:, None] ** 2 + dx[None, :] ** 2
            ok = ~self.built[win.slices] & (d2 <= reach * reach)
            if ok.any():
                # every cell nearer than `reach` is in the window, so this is the nearest
                flat = int(np.argmin(np.where(ok, d2, np.inf)))
                i, j = divmod(flat, win.shape[1])
                return np.array(grid.center_of(win.i0 + i, win.j0 + j))
            if reach > limit:
                return point  # the whole map is built on: nothing better exists
            reach *= 2.0

    def step(self, position_xy: np.ndarray, heading: np.ndarray, step_m: float) -> np.ndarray:
        """The waypoint ``step_m`` from ``position_xy`` along ``heading``, turned off the
        buildings.

        Parameters
        ----------
        position_xy : ndarray, shape (2,)
            Agent position [m].
        heading : ndarray, shape (2,)
            Desired direction (any length > 0).
        step_m : float
            Step [m].

        Returns
        -------
        ndarray, shape (2,)
            The step clipped to the map when that is free; otherwise the step along the
            nearest heading (15 degrees apart, the left turn first) that ends free; when
            none does, the free cell nearest the first step.
        """
        h = np.asarray(heading, dtype=float)
        norm = float(np.hypot(*h))
        if not norm > 0:
            return self.nearest_free(position_xy)
        h = h / norm
        first = self.grid.clip_xy(position_xy + step_m * h)
        if self.free(first):
            return first
        for turn in range(1, _TURNS + 1):
            for sign in (1.0, -1.0):
                a = sign * math.pi * turn / _TURNS
                c, s = math.cos(a), math.sin(a)
                d = np.array([c * h[0] - s * h[1], s * h[0] + c * h[1]])
                point = self.grid.clip_xy(position_xy + step_m * d)
                if self.free(point):
                    return point
        return self.nearest_free(first)

    def settle(self, waypoints: np.ndarray, min_separation_m: float) -> np.ndarray:
        """The team's waypoints kept apart and off the buildings, shape (n, 2).

        The mission pushes waypoints apart with :func:`uavsim.planner.routing.deconflict`
        after the planner, which could push one onto a building; done here first (the
        same passes), alternately with moving any waypoint over a building to the
        nearest free cell, the mission's deconfliction then finds nothing to move.

        Parameters
        ----------
        waypoints : ndarray, shape (n, 2)
            Waypoints on the map [m].
        min_separation_m : float
            The mission's separation [m] (0: none).
        """
        from uavsim.planner.routing import deconflict  # routing imports the evidence map

        pts = self.grid.clip_xy(np.asarray(waypoints, dtype=float).reshape(-1, 2))
        for _ in range(_SETTLE_ROUNDS):
            if min_separation_m > 0 and len(pts) > 1:
                pts = deconflict(pts, min_separation_m, self.grid)
            blocked = [k for k in range(len(pts)) if not self.free(pts[k])]
            if not blocked:
                break
            for k in blocked:
                pts[k] = self.nearest_free(pts[k])
        return pts


class GroundCache:
    """One :class:`Ground` per set of declared occluders, rebuilt only when they change."""

    def __init__(self) -> None:
        self._ground: Ground | None = None

    def get(self, grid: Grid, occluders: Sequence[OccluderSpec]) -> Ground:
        """The :class:`Ground` of ``grid`` and ``occluders``."""
        occ = tuple(occluders)
        g = self._ground
        if g is None or g.grid != grid or g.occluders != occ:
            g = Ground(grid, occ)
            self._ground = g
        return g


OptionsT = TypeVar("OptionsT")


class GroundPlanner(Generic[OptionsT]):
    """Base of the planners of the literature: built from their options dataclass (the
    class attribute ``Options``), they read the ground through one :class:`GroundCache`.

    Parameters
    ----------
    options : the class's ``Options``, optional
        The validated options (as the registry hands them over), or their fields as
        keywords.
    """

    Options: type[Any]

    def __init__(self, options: OptionsT | None = None, **fields: Any) -> None:
        self.options: OptionsT = take_options(self.Options, options, fields)
        self._ground = GroundCache()
        self._start_state()

    def _start_state(self) -> None:
        """Set the planner's own state before its first :meth:`reset` (subclasses)."""
