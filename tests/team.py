"""A team on an evidence map without physics, for the planner tests.

``Team(grid, planner, n_agents).tick([(position_xy, scores), ...])`` does what one
mission tick does between sensing and control: the map update, then
:func:`plan_team` (routes, the planner, clipping, deconfliction).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from uavsim.models.grid import Grid
from uavsim.models.sensor import ScoreWindow
from uavsim.planner import EvidenceMap, Likelihood, PreprogrammedRoutes
from uavsim.planner.protocol import Planner
from uavsim.planner.routing import TeamRules, team_view, team_waypoints


def plan_team(planner: Planner, *view_args: Any, **view_kwargs: Any) -> np.ndarray:
    """:func:`~uavsim.planner.routing.team_view` (its arguments) then
    :func:`~uavsim.planner.routing.team_waypoints`: one tick's waypoints [m], (n, 2)."""
    view, route = team_view(*view_args, **view_kwargs)
    return team_waypoints(planner, view, route)


@dataclass
class TickOut:
    waypoints: np.ndarray
    argmin_xy: np.ndarray
    argmin_f: np.ndarray
    planned: np.ndarray


class Team:
    def __init__(
        self,
        grid: Grid,
        planner: object,
        n_agents: int = 1,
        *,
        likelihood: Likelihood | str = Likelihood.PIGNISTIC,
        topology: str = "square",
        assumed_targets: float = 1.0,
        step_m: float | None = None,
        min_separation_m: float = 0.0,
        arrival_radius_m: float = 5.0,
        routes: Sequence[Sequence[Sequence[float]]] | None = None,
        threads: int = 1,
        seed: int = 0,
    ) -> None:
        like = getattr(planner, "map_likelihood", None) or likelihood
        self.map = EvidenceMap(
            grid,
            topology=topology,
            likelihood=like,
            assumed_targets=assumed_targets,
            threads=threads,
        )
        self.planner = planner
        planner.reset(grid, n_agents, np.random.default_rng(seed))  # type: ignore[attr-defined]
        self.routes = PreprogrammedRoutes(
            grid, routes if routes is not None else [[] for _ in range(n_agents)], arrival_radius_m
        )
        self.step_m = step_m
        self.min_separation_m = min_separation_m
        self.arrival_radius_m = arrival_radius_m

    def tick(self, observations: Sequence[tuple[np.ndarray, ScoreWindow]]) -> TickOut:
        positions = np.array([np.asarray(p, dtype=float)[:2] for p, _ in observations])
        scores = [s for _, s in observations]
        self.map.update(scores)
        rules = TeamRules(
            dt_s=0.2,
            rate_hz=5.0,
            step_m=self.step_m,
            min_separation_m=self.min_separation_m,
            arrival_radius_m=self.arrival_radius_m,
        )
        waypoints = plan_team(
            self.planner,  # type: ignore[arg-type]
            self.map,
            scores,
            positions,
            self.routes,
            rules,
            time_s=0.2 * (self.map.tick - 1),
        )
        planned = np.array([self.routes.remaining(k) == 0 for k in range(len(scores))])
        return TickOut(waypoints, self.map.argmin_xy.copy(), self.map.argmin_f.copy(), planned)
