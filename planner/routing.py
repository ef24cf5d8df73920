"""Mission steps around whatever planner flies: pre-programmed routes and deconfliction.

Each planner tick the mission (``uavsim.mission``) does, around the planner:

1. :meth:`PreprogrammedRoutes.update`: an agent with pre-programmed waypoints left flies
   to the first of them (each counts as visited once the agent is within
   ``arrival_radius_m`` of it); such agents are not ``planned`` this tick;
2. the planner's :meth:`~uavsim.planner.protocol.Planner.plan` for everybody (the waypoints of
   agents on their route are replaced by the route's);
3. every waypoint clipped to the map's cell centres (:meth:`uavsim.models.grid.Grid.clip_xy`),
   then :func:`deconflict` pushes them apart to ``min_separation_m`` (the
   ``N_agents^2`` term of eq. 28).

numpy, and numba for :func:`deconflict`; no PyBullet.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from uavsim.models.grid import Grid
from uavsim.models.scene import OccluderSpec
from uavsim.models.sensor import ScoreWindow
from uavsim.planner.evidence_map import EvidenceMap
from uavsim.planner.protocol import AgentView, Planner, PlannerView

__all__ = [
    "PlanShapeError",
    "PreprogrammedRoutes",
    "RouteStep",
    "TeamRules",
    "deconflict",
    "team_view",
    "team_waypoints",
    "waypoint_step",
]


class PlanShapeError(ValueError):
    """A planner's ``plan()`` returned something that is not ``(n_agents, 2)`` numbers."""


class RouteStep:
    """What :meth:`PreprogrammedRoutes.update` decided for the agents at one tick.

    Attributes
    ----------
    active : ndarray of bool, shape (n_agents,)
        Agents still flying their pre-programmed route.
    waypoints : ndarray, shape (n_agents, 2)
        The route waypoint of each active agent [m] (NaN rows for the others).
    headings : list of (ndarray of shape (2,) or None)
        Unit vector from each active agent toward its route waypoint (``None`` when it
        is exactly there, or for agents not on a route).
    """

    __slots__ = ("active", "headings", "waypoints")

    def __init__(
        self, active: np.ndarray, waypoints: np.ndarray, headings: list[np.ndarray | None]
    ) -> None:
        self.active = active
        self.waypoints = waypoints
        self.headings = headings


class PreprogrammedRoutes:
    """Per agent, waypoints to visit in order before the planner takes over.

    Parameters
    ----------
    grid : Grid
        The map; waypoints are clipped to its cell centres.
    routes : sequence of array_like
        Per agent, a ``(k, 2)`` list of waypoints [m] (``k`` may be 0).
    arrival_radius_m : float
        Distance at which a waypoint counts as visited [m], ``> 0``.

    Raises
    ------
    ValueError
        Non-finite waypoints or a non-positive radius (naming the argument).
    """

    def __init__(
        self,
        grid: Grid,
        routes: Sequence[np.ndarray | Sequence[Sequence[float]]],
        arrival_radius_m: float,
    ) -> None:
        if not arrival_radius_m > 0:
            raise ValueError(f"arrival_radius_m: must be > 0, got {arrival_radius_m!r}")
        self.arrival_radius_m = float(arrival_radius_m)
        self._queues: list[list[np.ndarray]] = []
        for k, points in enumerate(routes):
            arr = np.asarray(points, dtype=float).reshape(-1, 2) if len(points) else None
            queue: list[np.ndarray] = []
            if arr is not None:
                if not np.all(np.isfinite(arr)):
                    raise ValueError(f"routes[{k}]: waypoints must be finite")
                queue = [grid.clip_xy(p) for p in arr]
            self._queues.append(queue)

    @property
    def n_agents(self) -> int:
        """Number of agents."""
        return len(self._queues)

    def remaining(self, agent: int) -> int:
        """Route waypoints the agent has still to visit."""
        return len(self._queues[agent])

    def update(self, positions_xy: np.ndarray) -> RouteStep:
        """Drop the waypoints reached and tell who flies where this tick.

        Parameters
        ----------
        positions_xy : ndarray, shape (n_agents, 2)
            Agents' horizontal positions [m].
        """
        n = len(self._queues)
        active = np.zeros(n, dtype=bool)
        waypoints = np.full((n, 2), np.nan)
        headings: list[np.ndarray | None] = [None] * n
        for k, queue in enumerate(self._queues):
            pos = positions_xy[k]
            while queue and float(np.hypot(*(queue[0] - pos))) <= self.arrival_radius_m:
                queue.pop(0)
            if not queue:
                continue
            target = queue[0]
            active[k] = True
            waypoints[k] = target
            vec = target - pos
            norm = float(np.hypot(*vec))
            if norm > 0.0:
                headings[k] = vec / norm
        return RouteStep(active, waypoints, headings)


@dataclass(frozen=True)
class TeamRules:
    """How a team's waypoints are made at every tick of a mission (constant over it)."""

    #: Planner period [s].
    dt_s: float
    #: Planner rate [Hz] (``1 / dt_s``, as the scenario gives it).
    rate_hz: float
    #: Waypoint step of every agent [m]; ``None``: each agent's :func:`waypoint_step` from its
    #: footprint radius.
    step_m: float | None = None
    #: Deconfliction distance [m] (0: none).
    min_separation_m: float = 0.0
    #: Distance at which a waypoint counts as reached [m].
    arrival_radius_m: float = 5.0
    #: The scene's static occluders, passed on in the view
    #: (:attr:`uavsim.planner.protocol.PlannerView.occluders`).
    occluders: tuple[OccluderSpec, ...] = ()


def waypoint_step(step_m: float | None, radius_m: float) -> float:
    """An agent's waypoint step [m]: ``step_m`` when set, else half its footprint radius.

    The paper's agent moves a fixed step toward ``argmin F`` (Section 8); half the sensor
    radius keeps the next footprint overlapping the present one.
    """
    return float(step_m) if step_m is not None else 0.5 * float(radius_m)


def team_view(
    evidence_map: EvidenceMap,
    scores: Sequence[ScoreWindow],
    positions_xy: np.ndarray,
    routes: PreprogrammedRoutes,
    rules: TeamRules,
    *,
    time_s: float,
    heights_m: Sequence[float] | None = None,
) -> tuple[PlannerView, RouteStep]:
    """What the planner is given at one tick, and the routes' decision for it.

    Called after ``evidence_map.update(scores)``: :meth:`PreprogrammedRoutes.update` on
    the positions, then one :class:`AgentView` per agent. Calling it again with the same
    positions gives the same view (the routes drop reached waypoints only once), so a
    caller may look at the view before the planner does (a learning policy).

    Parameters
    ----------
    evidence_map : EvidenceMap
        The map after this tick's fusion (the planner sees it read-only).
    scores : sequence of ScoreWindow
        Every agent's observation of this tick.
    positions_xy : ndarray, shape (n_agents, 2)
        Horizontal positions at the observation [m].
    routes : PreprogrammedRoutes
        The agents' pre-programmed waypoints (updated here).
    rules : TeamRules
        The mission's planning constants.
    time_s : float
        Tick time [s].
    heights_m : sequence of float, optional
        Heights above the ground of the agents [m] (NaN in the view when not given).

    Returns
    -------
    view : PlannerView
        The read-only view the planner gets.
    route : RouteStep
        Who flies a pre-programmed route this tick, and to where.
    """
    xy = np.asarray(positions_xy, dtype=float).reshape(-1, 2)
    n = len(xy)
    route = routes.update(xy)
    argmin_xy, argmin_f = evidence_map.argmin_xy, evidence_map.argmin_f
    agents = tuple(
        AgentView(
            index=k,
            position_xy=xy[k].copy(),
            altitude_m=float(heights_m[k]) if heights_m is not None else float("nan"),
            scores=scores[k],
            argmin_xy=argmin_xy[k].copy(),
            argmin_f=float(argmin_f[k]),
            step_m=waypoint_step(rules.step_m, scores[k].radius_m),
            planned=not bool(route.active[k]),
            route_heading=route.headings[k],
        )
        for k in range(n)
    )
    view = PlannerView(
        map=evidence_map.view(),
        agents=agents,
        tick=evidence_map.tick,
        time_s=time_s,
        dt_s=rules.dt_s,
        rate_hz=rules.rate_hz,
        min_separation_m=rules.min_separation_m,
        arrival_radius_m=rules.arrival_radius_m,
        occluders=rules.occluders,
    )
    return view, route


def team_waypoints(
    planner: Planner,
    view: PlannerView,
    route: RouteStep,
    override: Mapping[int, Any] | None = None,
) -> np.ndarray:
    """The planning step of one tick: the planner, the routes, clipping, deconfliction.

    Parameters
    ----------
    planner : Planner
        The waypoint rule.
    view, route
        What :func:`team_view` returned for this tick.
    override : mapping of int to (x, y), optional
        Waypoints that replace the planner's for these agents (not for agents on
        their route).

    Returns
    -------
    ndarray, shape (n_agents, 2)
        Waypoints [m], on the map and ``view.min_separation_m`` apart.

    Raises
    ------
    PlanShapeError
        A planner that returns an array of the wrong shape.
    """
    n = view.n_agents
    returned = planner.plan(view)
    try:
        planned = np.asarray(returned, dtype=float)
    except (TypeError, ValueError):
        raise PlanShapeError(
            f"plan() must return ({n}, 2) numbers, got {type(returned).__name__}"
        ) from None
    if planned.shape != (n, 2):
        raise PlanShapeError(
            f"plan() must return an array of shape ({n}, 2) (one waypoint per agent), "
            f"got {planned.shape}"
        )
    waypoints = np.where(route.active[:, None], route.waypoints, planned)
    for k, value in (override or {}).items():
        if not route.active[k]:
            waypoints[k] = np.asarray(value, dtype=float).reshape(2)
    grid = view.grid
    waypoints = grid.clip_xy(waypoints)
    if view.min_separation_m > 0 and n > 1:
        waypoints = deconflict(waypoints, view.min_separation_m, grid)
    return waypoints


def deconflict(
    waypoints: np.ndarray, min_separation_m: float, grid: Grid, iterations: int = 100
) -> np.ndarray:
    """Push waypoints apart until every pair is ``min_separation_m`` apart (or give up).

    Each pass looks at every pair at once (the ``O(N_agents^2)`` term of eq. 28) and
    moves both points of every pair that is too close by half its shortfall (plus a
    micrometre, so that pairs settle in few passes) along the line joining them (east
    for coincident points), then clips to the map. Passes repeat until no pair is short
    by more than a micrometre or ``iterations`` run out (which can happen only when the
    map is too small for the team). Compiled (:func:`uavsim.planner.fast.deconflict_points`):
    a pass is a few hundred floating-point operations for a team of ten, where numpy
    calls cost microseconds each; the tests check it bit for bit against the same passes
    written with numpy's complex arrays.

    Parameters
    ----------
    waypoints : ndarray, shape (n, 2)
        Tentative waypoints [m].
    min_separation_m : float
        Required separation [m].
    grid : Grid
        Map, to clip to.
    iterations : int
        Maximum number of passes.

    Returns
    -------
    ndarray, shape (n, 2)
        Deconflicted waypoints.
    """
    pts = np.array(waypoints, dtype=float).reshape(-1, 2)
    from uavsim.planner.evidence_map import _load_kernels  # numba, imported on first use

    x = np.ascontiguousarray(pts[:, 0])
    y = np.ascontiguousarray(pts[:, 1])
    _load_kernels().deconflict_points(
        x,
        y,
        float(min_separation_m),
        0.5 * grid.cell_m,
        grid.width_m - 0.5 * grid.cell_m,
        0.5 * grid.cell_m,
        grid.height_m - 0.5 * grid.cell_m,
        int(iterations),
    )
    return np.column_stack([x, y])
