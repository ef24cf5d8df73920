"""Baseline planners: lawnmower, random waypoints, greedy uncertainty.

Each implements the planner protocol (:mod:`uavsim.planner.protocol`) and flies through the
same mission stack as the active-inference planners: the evidence map, the generative
process, pre-programmed waypoints, clipping to the map and deconfliction are the
mission's and identical for every planner. Every waypoint is a "carrot" at most one
step (:attr:`~uavsim.planner.protocol.AgentView.step_m`: the scenario's ``planner.step_m`` or
half the sensor radius) ahead of the agent along the way to the planner's goal, as in
the active-inference rule, so all planners ask the controller for the same speeds.

``lawnmower``
    The map is cut into one rectangular tile per agent (``cols x rows = n_agents``, the
    factorisation whose tiles are closest to square); each agent is given a tile (the
    globally closest agent-tile pairs first) and mows it boustrophedon: lanes parallel
    to the tile's longer side, from edge to edge, spaced evenly and at most one
    footprint (``2 r``, ``r`` the sensor radius) apart, so the swept bands cover the
    tile. The route starts at the tile corner nearest the agent and is flown forth and
    back for ever.
``random``
    Uniform random goal points on the map, a new one whenever the agent is within
    ``arrival_radius_m`` of its goal; drawn from the planner's seeded
    :class:`numpy.random.Generator` (``rng``), so a seed gives the same run.
``greedy``
    One step toward the cell of highest Dempster-Shafer uncertainty
    ``1 - m_t - m_f`` within ``reach_factor`` sensor radii of the agent, searched on a
    lattice of about a tenth of the radius. Ties (common: unexplored land is all at
    uncertainty 1) go to the cell best aligned with the current heading, then to the
    nearest one.

Pure numpy; no PyBullet.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from uavsim.models.grid import Grid
from uavsim.models.options import NoOptions, check_bounds, take_options
from uavsim.planner._headings import Headings
from uavsim.planner.evidence_map import MapView
from uavsim.planner.protocol import AgentView, PlannerView

__all__ = [
    "GreedyOptions",
    "GreedyPlanner",
    "LawnmowerPlanner",
    "RandomPlanner",
    "boustrophedon",
    "carrot",
    "tile_map",
]


def carrot(position_xy: np.ndarray, goal_xy: np.ndarray, step_m: float) -> np.ndarray:
    """The point at most ``step_m`` from ``position_xy`` on the way to ``goal_xy`` [m].

    Parameters
    ----------
    position_xy, goal_xy : ndarray, shape (2,)
        Agent position and goal [m].
    step_m : float
        Largest step [m].

    Returns
    -------
    ndarray, shape (2,)
        ``goal_xy`` when it is within one step, else the point one step toward it.
    """
    vec = np.asarray(goal_xy, dtype=float) - position_xy
    dist = float(np.hypot(*vec))
    if dist <= step_m:
        return np.array(goal_xy, dtype=float)
    return position_xy + vec * (step_m / dist)


def tile_map(width_m: float, height_m: float, n: int) -> list[tuple[float, float, float, float]]:
    """Cut ``[0, width) x [0, height)`` into ``n`` equal tiles as close to square as can be.

    Parameters
    ----------
    width_m, height_m : float
        Map extent [m].
    n : int
        Number of tiles, ``>= 1``.

    Returns
    -------
    list of (x0, x1, y0, y1)
        Tile bounds [m], row by row from the south-west.
    """
    if n < 1:
        raise ValueError(f"n: must be >= 1, got {n!r}")
    best: tuple[float, int, int] | None = None
    for cols in range(1, n + 1):
        if n % cols:
            continue
        rows = n // cols
        badness = abs(math.log((width_m / cols) / (height_m / rows)))
        if best is None or badness < best[0] - 1e-12:
            best = (badness, cols, rows)
    assert best is not None
    _, cols, rows = best
    tw, th = width_m / cols, height_m / rows
    return [(c * tw, (c + 1) * tw, r * th, (r + 1) * th) for r in range(rows) for c in range(cols)]


def boustrophedon(
    tile: tuple[float, float, float, float], radius_m: float, start_xy: np.ndarray
) -> np.ndarray:
    """Vertices of a boustrophedon route over a tile, lanes at most ``2 radius_m`` apart.

    Lanes run parallel to the tile's longer side from edge to edge; ``k = ceil(short /
    (2 r))`` lanes sit at the centres of ``k`` equal bands across the shorter side, so a
    disc footprint of radius ``r`` flown along them sweeps the whole tile.

    Parameters
    ----------
    tile : (x0, x1, y0, y1)
        Tile bounds [m].
    radius_m : float
        Footprint radius [m], ``> 0``.
    start_xy : ndarray, shape (2,)
        The route starts at the lane end nearest this point [m].

    Returns
    -------
    ndarray, shape (2 k, 2)
        Route vertices [m] (not yet clipped to the map's cell centres).
    """
    if not radius_m > 0:
        raise ValueError(f"radius_m: must be > 0, got {radius_m!r}")
    x0, x1, y0, y1 = tile
    along_x = (x1 - x0) >= (y1 - y0)
    lo, hi = (y0, y1) if along_x else (x0, x1)
    a0, a1 = (x0, x1) if along_x else (y0, y1)
    k = max(1, math.ceil((hi - lo) / (2.0 * radius_m) - 1e-9))
    offsets = lo + (hi - lo) * (2 * np.arange(k) + 1) / (2 * k)
    best: np.ndarray | None = None
    best_d = math.inf
    for order in (offsets, offsets[::-1]):
        for first in (a0, a1):
            pts = []
            start = first
            for c in order:
                end = a1 if start == a0 else a0
                pts.extend([(start, c), (end, c)])
                start = end
            route = np.array(pts, dtype=float)
            if not along_x:
                route = route[:, ::-1]
            d = float(np.hypot(*(route[0] - start_xy)))
            if d < best_d - 1e-9:
                best, best_d = route, d
    assert best is not None
    return best


def _assign(agents_xy: np.ndarray, centres: np.ndarray) -> list[int]:
    """Agent -> tile index, taking the globally closest free pairs first."""
    n = len(agents_xy)
    dist = np.hypot(*(agents_xy[:, None, :] - centres[None, :, :]).transpose(2, 0, 1))
    order = np.argsort(dist, axis=None, kind="stable")
    owner = [-1] * n
    taken = np.zeros(len(centres), dtype=bool)
    for flat in order:
        a, t = divmod(int(flat), len(centres))
        if owner[a] < 0 and not taken[t]:
            owner[a] = t
            taken[t] = True
    return owner


class LawnmowerPlanner:
    """Boustrophedon coverage, one tile per agent (see the module docstring)."""

    def __init__(self, options: NoOptions | None = None) -> None:
        self._tiles: list[tuple[float, float, float, float]] | None = None
        self._routes: list[np.ndarray | None] = []
        self._next: list[int] = []

    def reset(self, grid: Grid, n_agents: int, rng: np.random.Generator) -> None:
        """Forget the tiles and routes (tiles are given at the first tick)."""
        self._tiles = None
        self._routes = [None] * n_agents
        self._next = [0] * n_agents

    def plan(self, view: PlannerView) -> np.ndarray:
        """One step along each agent's boustrophedon route."""
        grid = view.grid
        if self._tiles is None:
            tiles = tile_map(grid.width_m, grid.height_m, view.n_agents)
            centres = np.array([[(t[0] + t[1]) / 2, (t[2] + t[3]) / 2] for t in tiles])
            self._tiles = [tiles[t] for t in _assign(view.positions(), centres)]
        waypoints = view.positions()
        for agent in view.agents:
            if agent.planned:
                waypoints[agent.index] = self._step(agent, grid, view.arrival_radius_m)
        return waypoints

    def _step(self, agent: AgentView, grid: Grid, reach: float) -> np.ndarray:
        k_agent = agent.index
        position_xy = agent.position_xy
        route = self._routes[k_agent]
        if route is None and not agent.radius_m > 0:
            return position_xy.copy()  # blind before it started
        if route is None:
            assert self._tiles is not None
            raw = boustrophedon(self._tiles[k_agent], agent.radius_m, position_xy)
            route = grid.clip_xy(raw)
            self._routes[k_agent] = route
            self._next[k_agent] = 0
        k = self._next[k_agent]
        guard = 0
        while float(np.hypot(*(route[k] - position_xy))) <= reach and guard < len(route):
            k += 1
            guard += 1
            if k == len(route):  # fly the route back the other way
                route = route[::-1].copy()
                self._routes[k_agent] = route
                k = 1 if len(route) > 1 else 0
        self._next[k_agent] = k
        return carrot(position_xy, route[k], agent.step_m)


class RandomPlanner:
    """Uniform random goal points, drawn from the mission's seeded ``rng``."""

    def __init__(self, options: NoOptions | None = None) -> None:
        self._goals: list[np.ndarray | None] = []
        self._rng = np.random.default_rng(0)

    def reset(self, grid: Grid, n_agents: int, rng: np.random.Generator) -> None:
        """Forget the goals; draw new ones from ``rng``."""
        self._goals = [None] * n_agents
        self._rng = rng

    def goal_of(self, agent: int) -> np.ndarray | None:
        """The agent's current random goal [m], shape (2,), or ``None`` before the first."""
        return self._goals[agent]

    def plan(self, view: PlannerView) -> np.ndarray:
        """One step toward each agent's random goal, drawing a new one on arrival."""
        grid = view.grid
        waypoints = view.positions()
        for agent in view.planned_agents():
            k = agent.index
            goal = self._goals[k]
            near = goal is not None and float(np.hypot(*(goal - agent.position_xy))) <= (
                view.arrival_radius_m
            )
            if goal is None or near:
                point = self._rng.uniform(0.0, 1.0, size=2) * (grid.width_m, grid.height_m)
                goal = grid.clip_xy(point)
                self._goals[k] = goal
            waypoints[k] = carrot(agent.position_xy, goal, agent.step_m)
        return waypoints


@dataclass(frozen=True)
class GreedyOptions:
    """Options of the ``greedy`` planner."""

    #: Search radius in sensor radii [-], ``> 0``.
    reach_factor: float = 2.0
    #: Search lattice spacing in sensor radii [-] (at least one cell), ``> 0``.
    lattice_fraction: float = 0.1

    def __post_init__(self) -> None:
        check_bounds(self, reach_factor="> 0", lattice_fraction="> 0")


class GreedyPlanner:
    """One step toward the highest uncertainty within reach (see the module docstring).

    Parameters
    ----------
    options : GreedyOptions, optional
        The validated options, or give their fields as keywords.
    """

    def __init__(self, options: GreedyOptions | None = None, **fields: Any) -> None:
        self.options = take_options(GreedyOptions, options, fields)
        self._headings = Headings()

    def reset(self, grid: Grid, n_agents: int, rng: np.random.Generator) -> None:
        """Forget every heading."""
        self._headings.reset(n_agents)

    def most_uncertain(
        self,
        evidence: MapView,
        position_xy: np.ndarray,
        radius_m: float,
        heading: np.ndarray | None,
    ) -> np.ndarray | None:
        """Centre [m] of the lattice cell of highest uncertainty within reach, or ``None``.

        Parameters
        ----------
        evidence : MapView
            The evidence map.
        position_xy : ndarray, shape (2,)
            Agent position [m].
        radius_m : float
            Sensor radius [m] (sets the reach and the lattice).
        heading : ndarray, shape (2,) or None
            Current unit heading, for the tie-break.
        """
        grid = evidence.grid
        reach = self.options.reach_factor * radius_m
        win = grid.window(position_xy, reach)
        if win.is_empty:
            return None
        stride = max(1, int(self.options.lattice_fraction * radius_m / grid.cell_m))
        rows = np.arange(win.i0, win.i1, stride)
        cols = np.arange(win.j0, win.j1, stride)
        sub = np.ix_(rows, cols)
        u = 1.0 - evidence.m_t[sub] - evidence.m_f[sub]
        dx = (cols + 0.5) * grid.cell_m - position_xy[0]
        dy = (rows + 0.5) * grid.cell_m - position_xy[1]
        d = np.hypot(dy[:, None], dx[None, :])
        u = np.where(d <= reach, u, -np.inf)
        best = float(u.max())
        if not np.isfinite(best):
            return None
        ties = u >= best - 1e-9
        ii, jj = np.nonzero(ties)
        tdx, tdy, td = dx[jj], dy[ii], d[ii, jj]
        if heading is not None:
            align = np.where(
                td > 0, (tdx * heading[0] + tdy * heading[1]) / np.maximum(td, 1e-12), -1
            )
        else:
            align = np.zeros(td.shape)
        # best alignment first (to 1e-6), then nearest
        key = np.lexsort((td, -np.round(align, 6)))
        k = int(key[0])
        return np.array(grid.center_of(int(rows[ii[k]]), int(cols[jj[k]])))

    def plan(self, view: PlannerView) -> np.ndarray:
        """One step toward :meth:`most_uncertain`; keep the heading when it is too close."""
        return self._headings.fly(
            view,
            lambda agent, heading: self.most_uncertain(
                view.map, agent.position_xy, agent.radius_m, heading
            ),
        )
