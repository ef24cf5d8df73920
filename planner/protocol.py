"""The planner protocol: what a planner is given each tick and what it returns.

A planner is any object with two methods::

    class MyPlanner:
        def reset(self, grid: Grid, n_agents: int, rng: np.random.Generator) -> None: ...
        def plan(self, view: PlannerView) -> np.ndarray: ...  # (n_agents, 2) waypoints [m]

``reset`` is called once before a mission's first tick (and again for every new
episode); ``plan`` once per planner tick, after the evidence map has fused that tick's
observations. The :class:`PlannerView` gives the map (read-only), each agent's pose,
footprint, ``argmin F`` and waypoint step, and the time. The returned waypoints are
horizontal positions [m]; the mission clips them to the map and deconflicts them
(:func:`uavsim.planner.routing.deconflict`), so a planner need not. Randomness must come from
the ``rng`` given to ``reset`` (seeded by the mission), so that a seed gives one run.

Agents with pre-programmed waypoints fly those first (a mission step around the
planner): while they do, :attr:`AgentView.planned` is ``False`` and the planner's
waypoint for them is not used; :attr:`AgentView.route_heading` then tells which way they
are flying, so that a planner that keeps headings can continue from it.

A planner may also carry an attribute ``map_likelihood`` (a
:class:`uavsim.planner.evidence_map.Likelihood`): the mission then builds the evidence map with
that likelihood, whatever the scenario says (``aif-literal`` does this).

Pure numpy; no PyBullet.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from uavsim.models.grid import Grid
from uavsim.models.scene import OccluderSpec
from uavsim.models.sensor import ScoreWindow
from uavsim.planner.evidence_map import MapView

__all__ = ["AgentView", "Planner", "PlannerView"]


@dataclass(frozen=True)
class AgentView:
    """One agent as a planner sees it at a tick."""

    #: Agent index (the order of the scenario's agents).
    index: int
    #: Horizontal position at the tick's observation [m]; an array, shape ``(2,)``.
    position_xy: np.ndarray
    #: Height above the ground at the tick's observation [m].
    altitude_m: float
    #: The agent's observation of this tick: its footprint (``window``, ``footprint`` mask,
    #: ``observed`` mask, ``nadir_xy``, ``radius_m``) and scores. An agent that sees nothing (off
    #: the map, crashed) has an empty window and ``radius_m = 0``.
    scores: ScoreWindow
    #: Centre of the cell of least free energy in its own footprint [m]; NaN when the footprint
    #: held no observed cell; an array, shape ``(2,)``.
    argmin_xy: np.ndarray
    #: ``F`` there [nats]; ``inf`` when there was none.
    argmin_f: float
    #: The waypoint step of this agent [m]: the scenario's ``planner.step_m``, or half its sensor
    #: radius.
    step_m: float
    #: ``False`` while the agent flies its pre-programmed waypoints (the planner's waypoint for it
    #: is ignored this tick).
    planned: bool = True
    #: While not ``planned``: the unit vector toward the pre-programmed waypoint it flies to
    #: (``None`` when it is exactly there, or when ``planned``); an array, shape ``(2,)``.
    route_heading: np.ndarray | None = None

    @property
    def radius_m(self) -> float:
        """Footprint radius of this tick's observation [m] (0 when blind)."""
        return self.scores.radius_m


@dataclass(frozen=True)
class PlannerView:
    """Everything a planner may read at one tick."""

    #: The evidence map after this tick's fusion (read-only).
    map: MapView
    #: Every agent, in agent order.
    agents: tuple[AgentView, ...]
    #: Planner ticks done so far, this one included (1 at the first call).
    tick: int
    #: Mission time of this tick's observation [s].
    time_s: float
    #: Planner period [s].
    dt_s: float
    #: Planner rate [Hz] (``1 / dt_s``, as the scenario gives it).
    rate_hz: float
    #: Distance the mission keeps between agents' waypoints [m] (0: none).
    min_separation_m: float = 0.0
    #: Distance at which a waypoint counts as reached [m].
    arrival_radius_m: float = 5.0
    #: The static occluders (buildings, canopy) the scene declares, for planners that reason about
    #: what can be seen; empty when none are declared (a planner must not assume that the scene has
    #: none: it may also learn visibility from the observations, :attr:`AgentView.scores`).
    occluders: tuple[OccluderSpec, ...] = ()

    @property
    def grid(self) -> Grid:
        """The map grid."""
        return self.map.grid

    @property
    def n_agents(self) -> int:
        """Number of agents."""
        return len(self.agents)

    def positions(self) -> np.ndarray:
        """Every agent's horizontal position [m], shape (n_agents, 2) (a new array)."""
        return np.array([a.position_xy for a in self.agents], dtype=float).reshape(-1, 2)

    def planned_agents(self) -> list[AgentView]:
        """The agents whose waypoint the planner chooses this tick (:attr:`AgentView.planned`),
        in agent order."""
        return [agent for agent in self.agents if agent.planned]


@runtime_checkable
class Planner(Protocol):
    """A waypoint rule for a team of agents (see the module docstring)."""

    def reset(self, grid: Grid, n_agents: int, rng: np.random.Generator) -> None:
        """Forget everything; a new mission of ``n_agents`` agents on ``grid`` begins."""
        ...

    def plan(self, view: PlannerView) -> np.ndarray:
        """The next waypoint of every agent [m], shape (n_agents, 2)."""
        ...
