"""Per-agent headings, for the waypoint rules that keep flying a course.

Several built-in planners keep each agent's last heading (a unit vector) and change it
only when their goal is far enough away; they also take over the heading an agent flew
on its pre-programmed route. This small helper holds that state; it is composed into the
planners, not inherited.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from uavsim.planner.protocol import AgentView, PlannerView

#: ``goal(agent, heading) -> goal_xy or None`` of a heading-keeping rule
GoalRule = Callable[[AgentView, "np.ndarray | None"], "np.ndarray | None"]


class Headings:
    """Last heading of every agent (``None`` before it has one)."""

    def __init__(self, n_agents: int = 0) -> None:
        self._values: list[np.ndarray | None] = [None] * n_agents

    def reset(self, n_agents: int) -> None:
        """Forget every heading."""
        self._values = [None] * n_agents

    def __getitem__(self, agent: int) -> np.ndarray | None:
        return self._values[agent]

    def __setitem__(self, agent: int, heading: np.ndarray | None) -> None:
        self._values[agent] = heading

    def toward(
        self, agent: int, position_xy: np.ndarray, goal_xy: np.ndarray, min_distance_m: float = 0.0
    ) -> np.ndarray | None:
        """Turn toward ``goal_xy`` unless it is closer than ``min_distance_m`` (or at the
        agent); return the heading now held."""
        vec = np.asarray(goal_xy, dtype=float) - position_xy
        norm = float(np.hypot(*vec))
        if norm > 0.0 and norm >= min_distance_m:
            self._values[agent] = vec / norm
        return self._values[agent]

    def follow_routes(self, view: PlannerView) -> None:
        """Take over the heading of every agent flying its pre-programmed route."""
        for agent in view.agents:
            if not agent.planned and agent.route_heading is not None:
                self._values[agent.index] = agent.route_heading

    def fly(
        self,
        view: PlannerView,
        goal: GoalRule,
        first: Callable[[AgentView], np.ndarray] | None = None,
    ) -> np.ndarray:
        """Waypoints of the rule "one step along the heading, turned toward the goal".

        For every planned agent (after taking over the route headings): the goal
        ``goal(agent, heading)``, if any, turns the heading toward it unless it lies
        within half a cell; an agent that still has no heading although it had a goal
        turns toward ``first(agent)`` (if given); the waypoint is one ``step_m`` along
        the heading; an agent with no heading holds its position.

        Returns
        -------
        ndarray, shape (n_agents, 2)
        """
        half_cell = 0.5 * view.grid.cell_m
        self.follow_routes(view)
        waypoints = view.positions()
        for agent in view.planned_agents():
            k = agent.index
            heading = self._values[k]
            target = goal(agent, heading)
            if target is not None:
                heading = self.toward(k, agent.position_xy, target, half_cell)
                if heading is None and first is not None:
                    heading = self.toward(k, agent.position_xy, first(agent), half_cell)
            if heading is not None:
                waypoints[k] = agent.position_xy + agent.step_m * heading
        return waypoints
