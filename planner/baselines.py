"""Baseline planners: lawnmower, random waypoints, greedy uncertainty (issue 5).

Each is a subclass of :class:`planner.aif.ActiveInferencePlanner` that overrides only
:meth:`~planner.aif.ActiveInferencePlanner.select_waypoint`, so the evidence map, the
generative process, pre-programmed waypoints, clipping to the map and deconfliction are
exactly those of the active-inference planner. Every waypoint is a "carrot" at most one
step (``step_for``: ``params.step_m`` or half the sensor radius) ahead of the agent along
the way to the planner's goal, as in the active-inference rule, so all planners ask the
controller for the same speeds.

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
    ``params.reach_radius_m`` of its goal; drawn from the planner's seeded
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
from collections.abc import Sequence

import numpy as np

from models.grid import Grid
from planner.aif import (
    ActiveInferencePlanner,
    AgentObservation,
    PlannerParams,
    TickResult,
    WaypointSource,
)

__all__ = [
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


class LawnmowerPlanner(ActiveInferencePlanner):
    """Boustrophedon coverage, one tile per agent (see the module docstring)."""

    def __init__(
        self,
        grid: Grid,
        n_agents: int,
        params: PlannerParams | None = None,
        preprogrammed: Sequence[np.ndarray | Sequence[Sequence[float]]] | None = None,
        rng: np.random.Generator | None = None,
    ) -> None:
        super().__init__(grid, n_agents, params, preprogrammed=preprogrammed, rng=rng)
        self._tiles: list[tuple[float, float, float, float]] | None = None
        self._routes: list[np.ndarray | None] = [None] * self.n_agents
        self._next: list[int] = [0] * self.n_agents

    def tick(self, observations: Sequence[AgentObservation]) -> TickResult:
        """As the base class; the first call also gives each agent its tile."""
        if self._tiles is None and len(observations) == self.n_agents:
            tiles = tile_map(self.grid.width_m, self.grid.height_m, self.n_agents)
            centres = np.array([[(t[0] + t[1]) / 2, (t[2] + t[3]) / 2] for t in tiles])
            xy = np.array([np.asarray(o.position_xy, dtype=float)[:2] for o in observations])
            self._tiles = [tiles[t] for t in _assign(xy, centres)]
        return super().tick(observations)

    def route_of(self, agent: int) -> np.ndarray | None:
        """The agent's route vertices [m], shape (k, 2), once it has started mowing."""
        return self._routes[agent]

    def select_waypoint(
        self,
        agent: int,
        observation: AgentObservation,
        position_xy: np.ndarray,
        argmin_xy: np.ndarray,
        argmin_f: float,
    ) -> tuple[np.ndarray, WaypointSource]:
        """One step along the agent's boustrophedon route."""
        if self._tiles is None:  # select_waypoint called without tick(): whole map
            self._tiles = tile_map(self.grid.width_m, self.grid.height_m, self.n_agents)
        route = self._routes[agent]
        if route is None and not observation.scores.radius_m > 0:
            return position_xy.copy(), WaypointSource.HOLD  # blind before it started
        if route is None:
            raw = boustrophedon(self._tiles[agent], observation.scores.radius_m, position_xy)
            route = self.grid.clip_xy(raw)
            self._routes[agent] = route
            self._next[agent] = 0
        reach = self.params.reach_radius_m
        k = self._next[agent]
        guard = 0
        while float(np.hypot(*(route[k] - position_xy))) <= reach and guard < len(route):
            k += 1
            guard += 1
            if k == len(route):  # fly the route back the other way
                route = route[::-1].copy()
                self._routes[agent] = route
                k = 1 if len(route) > 1 else 0
        self._next[agent] = k
        goal = route[k]
        self.head_toward(agent, position_xy, goal)
        step = self.step_for(observation.scores)
        return carrot(position_xy, goal, step), WaypointSource.FREE_ENERGY


class RandomPlanner(ActiveInferencePlanner):
    """Uniform random goal points, seeded through ``rng`` (see the module docstring)."""

    def __init__(
        self,
        grid: Grid,
        n_agents: int,
        params: PlannerParams | None = None,
        preprogrammed: Sequence[np.ndarray | Sequence[Sequence[float]]] | None = None,
        rng: np.random.Generator | None = None,
    ) -> None:
        super().__init__(grid, n_agents, params, preprogrammed=preprogrammed, rng=rng)
        self._goals: list[np.ndarray | None] = [None] * self.n_agents

    def goal_of(self, agent: int) -> np.ndarray | None:
        """The agent's current random goal [m], shape (2,), or ``None`` before the first."""
        return self._goals[agent]

    def select_waypoint(
        self,
        agent: int,
        observation: AgentObservation,
        position_xy: np.ndarray,
        argmin_xy: np.ndarray,
        argmin_f: float,
    ) -> tuple[np.ndarray, WaypointSource]:
        """One step toward the agent's random goal, drawing a new one on arrival."""
        goal = self._goals[agent]
        if goal is None or float(np.hypot(*(goal - position_xy))) <= self.params.reach_radius_m:
            point = self.rng.uniform(0.0, 1.0, size=2) * (self.grid.width_m, self.grid.height_m)
            goal = self.grid.clip_xy(point)
            self._goals[agent] = goal
        self.head_toward(agent, position_xy, goal)
        return carrot(position_xy, goal, self.step_for(observation.scores)), (
            WaypointSource.FREE_ENERGY
        )


class GreedyPlanner(ActiveInferencePlanner):
    """One step toward the highest uncertainty within reach (see the module docstring).

    Parameters
    ----------
    grid, n_agents, params, preprogrammed, rng
        As :class:`~planner.aif.ActiveInferencePlanner`.
    reach_factor : float
        Search radius in sensor radii [-].
    lattice_fraction : float
        Search lattice spacing in sensor radii [-] (at least one cell).
    """

    def __init__(
        self,
        grid: Grid,
        n_agents: int,
        params: PlannerParams | None = None,
        preprogrammed: Sequence[np.ndarray | Sequence[Sequence[float]]] | None = None,
        rng: np.random.Generator | None = None,
        *,
        reach_factor: float = 2.0,
        lattice_fraction: float = 0.1,
    ) -> None:
        super().__init__(grid, n_agents, params, preprogrammed=preprogrammed, rng=rng)
        if not reach_factor > 0:
            raise ValueError(f"reach_factor: must be > 0, got {reach_factor!r}")
        if not lattice_fraction > 0:
            raise ValueError(f"lattice_fraction: must be > 0, got {lattice_fraction!r}")
        self.reach_factor = float(reach_factor)
        self.lattice_fraction = float(lattice_fraction)

    def most_uncertain(
        self, position_xy: np.ndarray, radius_m: float, heading: np.ndarray | None
    ) -> np.ndarray | None:
        """Centre [m] of the lattice cell of highest uncertainty within reach, or ``None``.

        Parameters
        ----------
        position_xy : ndarray, shape (2,)
            Agent position [m].
        radius_m : float
            Sensor radius [m] (sets the reach and the lattice).
        heading : ndarray, shape (2,) or None
            Current unit heading, for the tie-break.
        """
        grid = self.grid
        reach = self.reach_factor * radius_m
        win = grid.window(position_xy, reach)
        if win.is_empty:
            return None
        stride = max(1, int(self.lattice_fraction * radius_m / grid.cell_m))
        rows = np.arange(win.i0, win.i1, stride)
        cols = np.arange(win.j0, win.j1, stride)
        sub = np.ix_(rows, cols)
        u = 1.0 - self.m_t[sub] - self.m_f[sub]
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

    def select_waypoint(
        self,
        agent: int,
        observation: AgentObservation,
        position_xy: np.ndarray,
        argmin_xy: np.ndarray,
        argmin_f: float,
    ) -> tuple[np.ndarray, WaypointSource]:
        """One step toward :meth:`most_uncertain`; keep the heading when it is too close."""
        heading = self.heading_of(agent)
        goal = self.most_uncertain(position_xy, observation.scores.radius_m, heading)
        if goal is not None:
            heading = self.head_toward(agent, position_xy, goal, 0.5 * self.grid.cell_m)
        if heading is None:
            return position_xy.copy(), WaypointSource.HOLD
        return position_xy + self.step_for(observation.scores) * heading, (
            WaypointSource.FREE_ENERGY
        )
