"""``importance``: preferential surveillance by learned importance (Ramasamy and Ghose).

Sources: M. Ramasamy and D. Ghose, "Learning-based preferential surveillance algorithm
for persistent surveillance by unmanned aerial vehicles", Proceedings of the 2016
International Conference on Unmanned Aircraft Systems (ICUAS), pp. 1032-1040,
doi:10.1109/ICUAS.2016.7502678 (reference [8] of the active-inference paper), and its
journal follow-up, M. Ramasamy and D. Ghose, "A heuristic learning algorithm for
preferential area surveillance by unmanned aerial vehicles", Journal of Intelligent &
Robotic Systems (2017), doi:10.1007/s10846-017-0498-5.

**This is a reconstruction.** Neither paper's full text was available to us. What is
published about them, and what we built on: the seed paper's account of the first (the
area is a grid of points; a point where the UAV detected a target gets an "importance"
that grows with the number of detections made there, which raises the chance that the
UAV comes back to it) and the journal paper's abstract (priorities as the share of the
visits, or of the time, each region gets; the neighbourhood of a detected target is
suspected to hold targets too, and the UAV plans its path to verify the suspicion; a
risk map, learned as in geometric reinforcement learning, makes it visit risky regions
less). Every rule below is our choice within that description:

- **grid points**: the centres of equal tiles at most ``spacing_factor`` sensor radii
  across (:func:`uavsim.planner.patrol.tile_centres`, the patrols' lattice); a point on a
  building's footprint moves to the nearest free cell of its tile, or is left out when
  its tile is all buildings. Neighbours: the 8 surrounding tiles.
- **visit**: a point is visited at a tick when some agent observes its cell (the cell is
  inside a footprint and visible), detects a target in its tile, or comes within one
  waypoint step of it as its goal. Consecutive ticks of visiting are one visit.
- **importance update** (learning): a visit in which a target is detected in the
  point's tile adds one to its count ``n_g`` (once per visit, however long the target
  stays in view, so that watching a parked target does not inflate it); the importance
  is ``w_g = 1 + detection_gain n_g + suspicion_gain s_g``, ``1`` the uniform base
  priority (our scenarios give no regional priorities).
- **neighbourhood**: a detection in tile ``g`` makes every neighbour of ``g`` that is
  not being visited at that tick *suspected* (``s = 1``); a visit without a detection
  clears the suspicion (it was verified).
- **next point**: when an agent has no goal, or comes within one step of its goal, the
  next goal is drawn among the neighbours of that goal (of the agent's nearest point at
  first) with probability proportional to ``w_g (t - t_g + dt)``, importance times the
  time since the last visit (plus one planner period, so that a point just visited
  keeps a small chance); neighbours that are a team-mate's goal are left out while
  others remain. The draw uses the mission's seeded generator.
- **risk map**: left out; our scenarios hold no threats.

The constants are ours (the papers' were not available to us), tuned on the families'
tuning missions (seeds 1001-1010 of ``tuning.toml``) from a first guess of spacing 1.6
(the patrols' lattice), both gains 1: a spacing of 2.2 idled 1.3-1.8 s less on
``paper-random`` and ``patrol-wide`` but 1.3 s more on ``urban``, 1.0 about the same but
1.1 s more on ``urban`` (kept 1.6); a detection gain of 4 holds targets longer on all three
families (+0.005 to +0.02 of the time, paired) at the same idleness, 8 holds a little
longer still but idles up to 1.8 s more; a suspicion gain of 0, 1 or 4 (at detection
gain 4) changed little, 4 idled more on ``patrol-wide``: 1 keeps the neighbourhood rule
at no cost.

Adaptations: fixed altitude (the spacing is in sensor radii of the lowest agent at the
first tick); waypoints at the planner's rate, one ``agent.step_m`` toward the goal
(turned off buildings, :class:`uavsim.planner.ground.Ground`), so the agent flies on at
cruise speed as it passes its goal; the map's bounds: the tiles cover the map; any team
size (one shared importance map, goals not shared), map size and cell size.

Pure numpy; no PyBullet.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uavsim.models.grid import Grid
from uavsim.models.options import check_bounds
from uavsim.planner.ground import Ground, GroundPlanner
from uavsim.planner.patrol import tile_centres
from uavsim.planner.protocol import PlannerView
from uavsim.planner.sightings import sightings

__all__ = ["ImportanceMap", "ImportanceOptions", "ImportancePlanner"]


@dataclass(frozen=True)
class ImportanceOptions:
    """Options of the ``importance`` planner."""

    #: Largest tile edge of the grid points in sensor radii [-], ``> 0``.
    spacing_factor: float = 1.6
    #: Importance added by each visit with a detection [-], ``>= 0``.
    detection_gain: float = 4.0
    #: Importance added while a point is suspected [-], ``>= 0``.
    suspicion_gain: float = 1.0

    def __post_init__(self) -> None:
        check_bounds(
            self,
            spacing_factor="finite > 0",
            detection_gain="finite >= 0",
            suspicion_gain="finite >= 0",
        )


class ImportanceMap:
    """Grid points, their visits, detection counts and suspicion (module docstring).

    Parameters
    ----------
    ground : Ground
        The map and its buildings.
    spacing_m : float
        Largest tile edge [m], ``> 0``.

    Attributes
    ----------
    xy : ndarray, shape (ny, nx, 2)
        Each grid point [m].
    active : ndarray of bool, shape (ny, nx)
        Points that exist (their tile is not all buildings).
    last_visit_s, count, suspected
        Per point: time of the last visit [s] (0 before any), visits with a detection,
        whether it is suspected.
    """

    def __init__(self, ground: Ground, spacing_m: float) -> None:
        grid = ground.grid
        xs = tile_centres(0.0, grid.width_m, spacing_m)
        ys = tile_centres(0.0, grid.height_m, spacing_m)
        self.tile_m = (grid.width_m / xs.size, grid.height_m / ys.size)
        self.grid = grid
        shape = (ys.size, xs.size)
        self.xy = np.zeros((*shape, 2))
        self.active = np.ones(shape, dtype=bool)
        for iy, y in enumerate(ys):
            for ix, x in enumerate(xs):
                p = ground.nearest_free(np.array([x, y]))
                if self.tile_of(p) == (iy, ix) and ground.free(p):
                    self.xy[iy, ix] = p
                else:
                    self.active[iy, ix] = False
                    self.xy[iy, ix] = (x, y)
        self.last_visit_s = np.zeros(shape)
        self.count = np.zeros(shape, dtype=np.int64)
        self.suspected = np.zeros(shape, dtype=bool)
        self._visiting = np.zeros(shape, dtype=bool)
        self._credited = np.zeros(shape, dtype=bool)

    @property
    def shape(self) -> tuple[int, int]:
        """``(ny, nx)``."""
        return self.active.shape

    def tile_of(self, xy: np.ndarray) -> tuple[int, int]:
        """The ``(iy, ix)`` of the tile holding ``xy`` (clipped to the map)."""
        ny, nx = self.shape
        ix = min(max(math.floor(float(xy[0]) / self.tile_m[0]), 0), nx - 1)
        iy = min(max(math.floor(float(xy[1]) / self.tile_m[1]), 0), ny - 1)
        return (iy, ix)

    def neighbours(self, tile: tuple[int, int]) -> list[tuple[int, int]]:
        """The active tiles among the 8 around ``tile``, in row order."""
        ny, nx = self.shape
        iy, ix = tile
        return [
            (a, b)
            for a in range(iy - 1, iy + 2)
            for b in range(ix - 1, ix + 2)
            if (a, b) != tile and 0 <= a < ny and 0 <= b < nx and self.active[a, b]
        ]

    def importance(self, detection_gain: float, suspicion_gain: float) -> np.ndarray:
        """``w = 1 + detection_gain n + suspicion_gain s`` per point [-]."""
        return 1.0 + detection_gain * self.count + suspicion_gain * self.suspected

    def observed_points(self, view: PlannerView) -> np.ndarray:
        """Points whose cell some agent observed at this tick, bool (ny, nx)."""
        seen = np.zeros(self.shape, dtype=bool)
        cells = [self.grid.cell_of(p) for p in self.xy.reshape(-1, 2)]
        for agent in view.agents:
            sw = agent.scores
            win = sw.window
            if win.is_empty:
                continue
            for n, (i, j) in enumerate(cells):
                if (
                    win.i0 <= i < win.i1
                    and win.j0 <= j < win.j1
                    and sw.observed[i - win.i0, j - win.j0]
                ):
                    seen.flat[n] = True
        return seen

    def update(self, time_s: float, visited: np.ndarray, detected: np.ndarray) -> None:
        """Account for one tick (module docstring: visits, counts, suspicion).

        Parameters
        ----------
        time_s : float
            Tick time [s].
        visited : ndarray of bool, shape (ny, nx)
            Points visited at this tick (a detected tile counts as visited).
        detected : ndarray of bool, shape (ny, nx)
            Tiles in which a target was detected at this tick.
        """
        visited = visited | detected
        self._credited &= self._visiting  # a new visit starts uncredited
        credit = detected & ~self._credited
        self.count += credit
        self._credited |= credit
        self.suspected &= ~visited  # verified (or detected: counted instead)
        ny, nx = self.shape
        for iy, ix in zip(*np.nonzero(detected), strict=True):
            for a in range(max(0, iy - 1), min(ny, iy + 2)):
                for b in range(max(0, ix - 1), min(nx, ix + 2)):
                    if not visited[a, b]:
                        self.suspected[a, b] = True
        self.last_visit_s[visited] = time_s
        self._visiting = visited


class ImportancePlanner(GroundPlanner[ImportanceOptions]):
    """Toward a neighbouring grid point drawn by importance times idle time (module doc);
    built as :class:`~uavsim.planner.ground.GroundPlanner` says."""

    Options = ImportanceOptions

    def _start_state(self) -> None:
        self.points: ImportanceMap | None = None
        self._goals: list[tuple[int, int] | None] = []
        self._rng = np.random.default_rng(0)

    def reset(self, grid: Grid, n_agents: int, rng: np.random.Generator) -> None:
        """Forget the grid points and goals; draw from ``rng``."""
        self.points = None
        self._goals = [None] * n_agents
        self._rng = rng

    def goal_of(self, agent: int) -> tuple[int, int] | None:
        """The agent's goal tile ``(iy, ix)``, or ``None``."""
        return self._goals[agent]

    def draw_probabilities(
        self, candidates: list[tuple[int, int]], time_s: float, dt_s: float
    ) -> np.ndarray:
        """Probability of each candidate tile: ``w (t - t_g + dt)``, normalised."""
        assert self.points is not None
        o = self.options
        w = self.points.importance(o.detection_gain, o.suspicion_gain)
        idx = tuple(np.array(candidates).T)
        score = w[idx] * (time_s - self.points.last_visit_s[idx] + dt_s)
        return score / score.sum()

    def _next_goal(
        self, from_tile: tuple[int, int], agent: int, view: PlannerView
    ) -> tuple[int, int] | None:
        points = self.points
        assert points is not None
        candidates = points.neighbours(from_tile)
        if not candidates:
            active = list(zip(*np.nonzero(points.active), strict=True))
            candidates = [t for t in active if t != from_tile]
            if not candidates:
                return None
        taken = {g for k, g in enumerate(self._goals) if k != agent and g is not None}
        free = [c for c in candidates if c not in taken]
        candidates = free or candidates
        p = self.draw_probabilities(candidates, view.time_s, view.dt_s)
        return candidates[int(self._rng.choice(len(candidates), p=p))]

    def plan(self, view: PlannerView) -> np.ndarray:
        """Update the importance map; one step toward each planned agent's goal."""
        ground = self._ground.get(view.grid, view.occluders)
        waypoints = view.positions()
        if self.points is None or self.points.grid != view.grid:
            radii = [a.radius_m for a in view.agents if a.radius_m > 0]
            if not radii:
                return waypoints
            self.points = ImportanceMap(ground, self.options.spacing_factor * min(radii))
        points = self.points
        visited = points.observed_points(view)
        detected = np.zeros(points.shape, dtype=bool)
        for agent in view.agents:
            for xy in sightings(agent.scores, view.grid):
                detected[points.tile_of(xy)] = True
        reached: list[int] = []
        for agent in view.agents:
            goal = self._goals[agent.index]
            if (
                agent.planned
                and goal is not None
                and float(np.hypot(*(points.xy[goal] - agent.position_xy))) <= agent.step_m
            ):
                visited[goal] = True
                reached.append(agent.index)
        points.update(view.time_s, visited, detected)
        for agent in view.agents:
            k = agent.index
            if not agent.planned:
                continue
            goal = self._goals[k]
            if goal is None or k in reached:
                start = goal if goal is not None else self._nearest(agent.position_xy)
                goal = self._next_goal(start, k, view)
                self._goals[k] = goal
            if goal is None:
                continue
            heading = points.xy[goal] - agent.position_xy
            dist = float(np.hypot(*heading))
            if dist > 0:
                waypoints[k] = ground.step(agent.position_xy, heading, min(agent.step_m, dist))
        return ground.settle(waypoints, view.min_separation_m)

    def _nearest(self, xy: np.ndarray) -> tuple[int, int]:
        points = self.points
        assert points is not None
        d = np.hypot(*(points.xy - xy).transpose(2, 0, 1))
        d = np.where(points.active, d, np.inf)
        iy, ix = divmod(int(np.argmin(d)), d.shape[1])
        return (iy, ix)
