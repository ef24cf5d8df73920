"""Patrolling baselines: cyclic patrol, partition patrol, frontier greedy.

What the multi-agent patrolling literature uses as the bar for idleness (e.g.
Machado et al., "Multi-agent patrolling: an empirical analysis of alternative
architectures", MABS 2002; Chevaleyre, "Theoretical analysis of the multi-agent
patrolling problem", IAT 2004: a single cycle shared by all agents, evenly spaced, is
optimal or close to it for idleness on most graphs), on the same stack as every other
planner: same evidence map, same waypoint step (the "carrot" at most
:attr:`~uavsim.planner.protocol.AgentView.step_m` ahead, so all planners ask the controller
for the same speeds), same clipping and deconfliction by the mission.

``cyclic``
    One closed tour through the *footprint lattice* of the map: the centres of a grid
    of ``nx x ny`` tiles at most ``spacing_factor`` sensor radii across
    (:func:`lattice_tour`), joined row by row as a serpentine closed by a return
    column (a Hamiltonian cycle of the lattice when a side has an even count). The
    agents are spread evenly along it (slots ``L / n`` apart in arc length, the phase
    and the agent-slot pairing chosen to make the farthest agent's way to its slot
    shortest), fly to their slot, then follow the tour in the same direction, the
    waypoint ``step_m`` ahead of the agent's arc position (so they never stop at the
    tour's corners).
``partition``
    The map is cut into one tile per agent (as the lawnmower does,
    :func:`uavsim.planner.baselines.tile_map`, the globally closest agent-tile pairs first);
    each agent patrols a closed lattice tour of its own tile, as above.
``frontier``
    Information-gain greedy: each agent heads for the goal of most *value per
    distance*, ``V(g) / (1 + d(g) / r)``, among the points of a lattice of spacing
    ``r / 4`` over the map, where ``V(g)`` is the value of the cells a footprint at
    ``g`` would see: ``1`` for a cell never observed (the frontier and beyond) and
    ``1 - exp(-age / T)`` for one last observed ``age`` ticks ago (``T``:
    ``memory_s``). Agents choose in turn; the cells within ``r`` of a team-mate's goal
    are worth nothing to the later ones. A goal is kept until reached (or until
    another is worth ``switch_factor`` times more).

Pure numpy; no PyBullet.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from uavsim.models.grid import Grid
from uavsim.models.options import check_bounds, take_options
from uavsim.planner.baselines import _assign, carrot, tile_map
from uavsim.planner.protocol import AgentView, PlannerView
from uavsim.planner.stencil import disc_sum

__all__ = [
    "CyclicPatrolPlanner",
    "FrontierOptions",
    "FrontierPlanner",
    "PartitionPatrolPlanner",
    "PatrolOptions",
    "Tour",
    "follow_tour",
    "lattice_tour",
    "tile_centres",
]


def tile_centres(lo: float, hi: float, spacing_m: float) -> np.ndarray:
    """Centres of ``n = ceil((hi - lo) / spacing)`` equal tiles across ``[lo, hi]`` [m].

    Parameters
    ----------
    lo, hi : float
        The interval [m].
    spacing_m : float
        Largest tile edge [m], ``> 0``.

    Returns
    -------
    ndarray, shape (n,)
        ``lo + (hi - lo) (m + 1/2) / n``, ``m = 0 .. n-1`` (at least one tile).
    """
    if not spacing_m > 0:
        raise ValueError(f"spacing_m: must be > 0, got {spacing_m!r}")
    n = max(1, math.ceil((hi - lo) / spacing_m - 1e-9))
    return lo + (hi - lo) * (np.arange(n) + 0.5) / n


def lattice_tour(bounds: tuple[float, float, float, float], spacing_m: float) -> np.ndarray:
    """A closed tour through the centres of a lattice of tiles covering ``bounds``.

    Parameters
    ----------
    bounds : (x0, x1, y0, y1)
        The region [m].
    spacing_m : float
        Largest tile edge [m], ``> 0``: ``nx = ceil(width / spacing)`` tiles across,
        ``ny`` likewise, of equal size.

    Returns
    -------
    ndarray, shape (k, 2)
        Tour vertices [m], in order; the tour closes from the last back to the first.
        Rows (or columns, whichever count is even) are joined as a serpentine over all
        but the first column, which is flown back to close the loop; with both counts
        odd, the closing leg of the last row crosses its row once more.
    """
    if not spacing_m > 0:
        raise ValueError(f"spacing_m: must be > 0, got {spacing_m!r}")
    x0, x1, y0, y1 = bounds
    xs = tile_centres(x0, x1, spacing_m)
    ys = tile_centres(y0, y1, spacing_m)
    nx, ny = xs.size, ys.size
    transpose = ny % 2 == 1 and nx % 2 == 0
    if transpose:
        xs, ys, nx, ny = ys, xs, ny, nx
    if nx == 1 or ny == 1:
        line = [(x, y) for y in ys for x in xs]
        pts = np.array(line, dtype=float)
    else:
        pts_list: list[tuple[float, float]] = []
        for r, y in enumerate(ys):
            cols = xs[1:] if r % 2 == 0 else xs[1:][::-1]
            pts_list.extend((float(x), float(y)) for x in cols)
        pts_list.extend((float(xs[0]), float(y)) for y in ys[::-1])
        pts = np.array(pts_list, dtype=float)
    return pts[:, ::-1].copy() if transpose else pts


class Tour:
    """A closed polyline with arc-length positions.

    Parameters
    ----------
    vertices : ndarray, shape (k, 2)
        Vertices [m]; the tour closes from the last back to the first.
    """

    def __init__(self, vertices: np.ndarray) -> None:
        self.vertices = np.asarray(vertices, dtype=float).reshape(-1, 2)
        closed = np.vstack([self.vertices, self.vertices[:1]])
        seg = np.diff(closed, axis=0)
        self._starts = closed[:-1]
        self._seg = seg
        self._len = np.hypot(seg[:, 0], seg[:, 1])
        self._cum = np.concatenate([[0.0], np.cumsum(self._len)])

    @property
    def length_m(self) -> float:
        """Length of the closed tour [m] (0 for a single vertex)."""
        return float(self._cum[-1])

    def point_at(self, s_m: float) -> np.ndarray:
        """The point at arc length ``s_m`` [m] (taken modulo the length), shape (2,)."""
        if self.length_m <= 0:
            return self.vertices[0].copy()
        s = float(s_m) % self.length_m
        k = int(np.searchsorted(self._cum, s, side="right") - 1)
        k = min(max(k, 0), len(self._len) - 1)
        t = (s - self._cum[k]) / self._len[k] if self._len[k] > 0 else 0.0
        return self._starts[k] + t * self._seg[k]

    def project(self, xy: np.ndarray, s_from: float, ahead_m: float) -> float:
        """Arc length of the point nearest ``xy`` in ``[s_from, s_from + ahead_m]`` [m]
        (unwrapped: may exceed the tour's length)."""
        if self.length_m <= 0:
            return s_from
        samples = s_from + np.linspace(0.0, ahead_m, 33)
        pts = np.array([self.point_at(s) for s in samples])
        d = np.hypot(*(pts - np.asarray(xy, dtype=float)).T)
        return float(samples[int(np.argmin(d))])


@dataclass(frozen=True)
class PatrolOptions:
    """Options of the ``cyclic`` and ``partition`` patrols."""

    #: Largest lattice tile edge in sensor radii [-], ``> 0``; 2 puts the tour's lanes one
    #: footprint apart (the band between them is then seen only at the edge of the footprint), the
    #: default 1.6 overlaps neighbouring lanes a little.
    spacing_factor: float = 1.6

    def __post_init__(self) -> None:
        check_bounds(self, spacing_factor="> 0")


class _TourFollower:
    """Per agent: a tour, the slot it starts from and its arc position on the tour."""

    def __init__(self, n_agents: int) -> None:
        self.tours: list[Tour | None] = [None] * n_agents
        self.slots: list[float] = [0.0] * n_agents
        self.position: list[float | None] = [None] * n_agents

    def step(self, agent: AgentView, reach_m: float) -> np.ndarray:
        """One carrot along the agent's tour (to its slot first)."""
        k = agent.index
        tour = self.tours[k]
        assert tour is not None
        s = self.position[k]
        if s is None:
            slot = tour.point_at(self.slots[k])
            if float(np.hypot(*(slot - agent.position_xy))) > max(reach_m, 0.5 * agent.step_m):
                return carrot(agent.position_xy, slot, agent.step_m)
            s = self.slots[k]
        s, waypoint = follow_tour(tour, agent.position_xy, s, agent.step_m)
        self.position[k] = s
        return waypoint


def follow_tour(
    tour: Tour, position_xy: np.ndarray, s_m: float, step_m: float
) -> tuple[float, np.ndarray]:
    """The patrols' rule along a tour: the agent's place, its position projected on the
    tour within two steps ahead of its last place ``s_m`` [m], and the waypoint one step
    ``step_m`` [m] beyond it (so the agent cuts the tour's corners by up to a step).

    Returns
    -------
    s : float
        The new place on the tour (arc length, unwrapped) [m].
    waypoint : ndarray, shape (2,)
        The next waypoint [m].
    """
    s = tour.project(position_xy, s_m, 2.0 * step_m)
    return s, tour.point_at(s + step_m)


def _spread_on_tour(tour: Tour, positions_xy: np.ndarray, phases: int = 64) -> list[float]:
    """Arc lengths of ``n`` evenly spaced slots, one per agent (see the module docstring)."""
    n = len(positions_xy)
    length = tour.length_m
    best: tuple[float, list[float]] | None = None
    for p in range(phases):
        offsets = [(p / phases + k / n) * length for k in range(n)]
        points = np.array([tour.point_at(s) for s in offsets]).reshape(-1, 2)
        owner = _assign(positions_xy, points)
        worst = max(float(np.hypot(*(points[owner[a]] - positions_xy[a]))) for a in range(n))
        if best is None or worst < best[0] - 1e-9:
            best = (worst, [offsets[owner[a]] for a in range(n)])
    assert best is not None
    return best[1]


class _TourPatrol:
    """What both patrols share: their options, one tour per agent followed carrot by
    carrot, the tours laid out (:meth:`_lay_out`) at the first tick that knows a sensor
    radius, ``spacing_factor`` radii apart.

    Parameters
    ----------
    options : PatrolOptions, optional
        The validated options, or give their fields as keywords.
    """

    def __init__(self, options: PatrolOptions | None = None, **fields: Any) -> None:
        self.options = take_options(PatrolOptions, options, fields)
        self._follow = _TourFollower(0)
        self._ready = False

    def reset(self, grid: Grid, n_agents: int, rng: np.random.Generator) -> None:
        """Forget the tours (laid out at the first tick, from the sensor radius)."""
        self._follow = _TourFollower(n_agents)
        self._ready = False

    def tour_of(self, agent: int) -> Tour | None:
        """The agent's tour, once laid out."""
        return self._follow.tours[agent]

    def _lay_out(self, view: PlannerView, spacing: float) -> None:
        """Give every agent its tour and its starting slot, lanes ``spacing`` [m] apart."""
        raise NotImplementedError

    def plan(self, view: PlannerView) -> np.ndarray:
        """One carrot along each planned agent's tour."""
        waypoints = view.positions()
        if not self._ready:
            radii = [a.radius_m for a in view.agents if a.radius_m > 0]
            if not radii:
                return waypoints
            self._lay_out(view, self.options.spacing_factor * min(radii))
            self._ready = True
        for agent in view.agents:
            if agent.planned:
                waypoints[agent.index] = self._follow.step(agent, view.arrival_radius_m)
        return waypoints


class CyclicPatrolPlanner(_TourPatrol):
    """One closed lattice tour shared by the team, agents evenly spaced along it.

    Parameters
    ----------
    options : PatrolOptions, optional
        The validated options, or give their fields as keywords.
    """

    tour: Tour | None = None

    def reset(self, grid: Grid, n_agents: int, rng: np.random.Generator) -> None:
        """Forget the tour (it is laid out at the first tick, from the sensor radius)."""
        super().reset(grid, n_agents, rng)
        self.tour = None

    def _lay_out(self, view: PlannerView, spacing: float) -> None:
        grid = view.grid
        self.tour = Tour(lattice_tour((0.0, grid.width_m, 0.0, grid.height_m), spacing))
        slots = _spread_on_tour(self.tour, view.positions())
        for k in range(view.n_agents):
            self._follow.tours[k] = self.tour
            self._follow.slots[k] = slots[k]


class PartitionPatrolPlanner(_TourPatrol):
    """Each agent patrols a closed lattice tour of its own tile of the map.

    Parameters
    ----------
    options : PatrolOptions, optional
        The validated options, or give their fields as keywords.
    """

    def _lay_out(self, view: PlannerView, spacing: float) -> None:
        grid = view.grid
        tiles = tile_map(grid.width_m, grid.height_m, view.n_agents)
        centres = np.array([[(t[0] + t[1]) / 2, (t[2] + t[3]) / 2] for t in tiles])
        owner = _assign(view.positions(), centres)
        for k in range(view.n_agents):
            tour = Tour(lattice_tour(tiles[owner[k]], spacing))
            self._follow.tours[k] = tour
            self._follow.slots[k] = _spread_on_tour(tour, view.positions()[k : k + 1])[0]


@dataclass(frozen=True)
class FrontierOptions:
    """Options of the ``frontier`` planner."""

    #: ``T``, the time after which a cell seen once is worth ``1 - 1/e`` of a cell never seen [s],
    #: ``> 0``.
    memory_s: float = 60.0
    #: Spacing of the candidate goals and of the value samples in sensor radii [-], ``> 0``.
    lattice_fraction: float = 0.25
    #: A new goal replaces the current one when its score is this many times higher [-], ``>= 1``.
    switch_factor: float = 1.5

    def __post_init__(self) -> None:
        check_bounds(self, memory_s="> 0", lattice_fraction="> 0", switch_factor=">= 1")


class FrontierPlanner:
    """Toward the most valuable unseen or long-unseen land per distance (module doc).

    Parameters
    ----------
    memory_s, lattice_fraction, switch_factor : float
        As :class:`FrontierOptions`.
    """

    def __init__(self, options: FrontierOptions | None = None, **fields: Any) -> None:
        self.options = take_options(FrontierOptions, options, fields)
        self._goals: list[np.ndarray | None] = []

    def reset(self, grid: Grid, n_agents: int, rng: np.random.Generator) -> None:
        """Forget the goals."""
        self._goals = [None] * n_agents

    def goal_of(self, agent: int) -> np.ndarray | None:
        """The agent's current goal [m], or ``None``."""
        return self._goals[agent]

    def values(self, view: PlannerView, radius_m: float) -> tuple[np.ndarray, np.ndarray]:
        """Candidate goals ``(m, 2)`` [m] and the value ``V`` of each [cells]."""
        grid = view.grid
        stride = max(1, int(self.options.lattice_fraction * radius_m / grid.cell_m))
        rows = np.arange(stride // 2, grid.rows, stride)
        cols = np.arange(stride // 2, grid.cols, stride)
        last = view.map.last_seen[np.ix_(rows, cols)].astype(float)
        seen = last > 0  # last_seen is 0 for a cell never observed (ticks count from 1)
        age = view.tick - last
        memory_ticks = self.options.memory_s * view.rate_hz
        value = np.where(seen, 1.0 - np.exp(-age / memory_ticks), 1.0)
        # sum of the samples within the disc around each sample
        total = disc_sum(value, int(radius_m // (stride * grid.cell_m)))
        gx, gy = np.meshgrid((cols + 0.5) * grid.cell_m, (rows + 0.5) * grid.cell_m)
        goals = np.column_stack([gx.ravel(), gy.ravel()])
        return goals, (total * stride * stride).ravel()

    def plan(self, view: PlannerView) -> np.ndarray:
        """One carrot toward each planned agent's goal (chosen in agent order)."""
        waypoints = view.positions()
        radii = [a.radius_m for a in view.agents if a.radius_m > 0]
        if not radii:
            return waypoints
        radius = min(radii)
        goals, value = self.values(view, radius)
        claimed = np.zeros(len(goals), dtype=bool)
        for agent in view.agents:
            k = agent.index
            current = self._goals[k]
            if not agent.planned or not agent.radius_m > 0:
                continue
            if current is not None and (
                float(np.hypot(*(current - agent.position_xy))) <= view.arrival_radius_m
            ):
                current = None
            d = np.hypot(*(goals - agent.position_xy).T)
            worth = np.where(claimed, 0.0, value)
            score = worth / (1.0 + d / radius)
            best = int(np.argmax(score))
            if current is not None:
                dc = float(np.hypot(*(current - agent.position_xy)))
                near = np.hypot(*(goals - current).T) <= radius
                cur_worth = float(np.max(np.where(near & ~claimed, value, 0.0), initial=0.0))
                cur_score = cur_worth / (1.0 + dc / radius)
                if not score[best] > self.options.switch_factor * cur_score:
                    best = -1
            if best >= 0:
                current = goals[best].copy()
            self._goals[k] = current
            assert current is not None
            claimed |= np.hypot(*(goals - current).T) <= radius
            waypoints[k] = carrot(agent.position_xy, current, agent.step_m)
        return waypoints
