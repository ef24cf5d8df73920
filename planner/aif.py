"""The paper's waypoint rule (Section 8): one step toward ``argmin F`` in the footprint.

Each agent takes the cell of least variational free energy inside its own footprint
and its next waypoint lies ``step_m`` along the vector to it (half the sensor radius by
default). Where that vector is shorter than half a cell the previous heading is kept.
An agent leaving its pre-programmed route keeps the heading it flew there.

Two choices where the paper is silent, both for missions it did not fly:

- **Edge band.** The argmin is taken over the footprint's observed cells that lie at
  least ``edge_margin_fraction`` sensor radii inside the map (default 0.5), not over the
  whole footprint: when the evidence map's own
  :attr:`~uavsim.planner.protocol.AgentView.argmin_xy` lies in that band along the map's
  edges, the least ``F`` among the footprint's cells outside the band replaces it.
  Near an edge the footprint is cut by the map, the minimum then sits on the edge
  line (most often at the agent's own cell, since ``F`` is least at the nadir) and the
  waypoint, clipped to the map, pins the agent to the edge: it rode the edge up and down
  for ever. With the band, an agent within it always finds its minimum inside and turns
  back in; elsewhere the rule is the paper's. When no footprint cell lies inside the
  band (a map narrower than two margins), the whole footprint counts.
- **First heading.** An agent with no heading yet whose minimum is its own cell heads
  for the map's centre (the paper's agent always had one from its pre-programmed
  waypoints; without them it would hover on its start for the whole mission).

``aif-literal`` is the same rule on a map built with the paper's literal eq. (22)
likelihood (:attr:`AifPlanner.map_likelihood`).

Pure numpy; no PyBullet.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from uavsim.models.grid import Grid
from uavsim.models.options import check_bounds, take_options
from uavsim.planner._headings import Headings
from uavsim.planner.evidence_map import Likelihood
from uavsim.planner.protocol import AgentView, PlannerView

__all__ = ["AifOptions", "AifPlanner"]


@dataclass(frozen=True)
class AifOptions:
    """Options of the ``aif`` planners."""

    #: Width of the band along the map's edges left out of the argmin, in sensor radii [-],
    #: ``>= 0`` (0: the paper's argmin over the whole footprint).
    edge_margin_fraction: float = 0.5

    def __post_init__(self) -> None:
        check_bounds(self, edge_margin_fraction=">= 0")


class AifPlanner:
    """The active-inference waypoint rule of the paper (see the module docstring).

    Parameters
    ----------
    options : AifOptions, optional
        The validated options (as the registry hands them over); or give their fields
        as keywords (``edge_margin_fraction=...``).
    likelihood : Likelihood or str, optional
        If given, the evidence map is built with this likelihood whatever the scenario
        says (:attr:`map_likelihood`); ``None`` keeps the scenario's.
    """

    def __init__(
        self,
        options: AifOptions | None = None,
        *,
        likelihood: Likelihood | str | None = None,
        **fields: Any,
    ) -> None:
        self.map_likelihood = None if likelihood is None else Likelihood(likelihood)
        self.options = take_options(AifOptions, options, fields)
        self._grid: Grid | None = None
        self._headings = Headings()

    def reset(self, grid: Grid, n_agents: int, rng: np.random.Generator) -> None:
        """Forget every heading."""
        self._grid = grid
        self._headings.reset(n_agents)

    def heading_of(self, agent: int) -> np.ndarray | None:
        """Unit vector of an agent's last heading, or ``None`` before it has one."""
        return self._headings[agent]

    def argmin(
        self, view: PlannerView, agent: AgentView, free_energy: Callable[[], np.ndarray]
    ) -> np.ndarray | None:
        """Centre [m] of the agent's cell of least ``F`` outside the edge band, or
        ``None`` when its footprint observed nothing.

        Parameters
        ----------
        view : PlannerView
        agent : AgentView
        free_energy : callable
            Gives the free energy of the tick (``view.map.free_energy``), called only
            when the map's argmin lies in the band.
        """
        if not np.isfinite(agent.argmin_f):
            return None
        margin = self.options.edge_margin_fraction * agent.radius_m
        grid = view.grid
        ax, ay = agent.argmin_xy
        if margin <= 0 or (
            margin <= ax <= grid.width_m - margin and margin <= ay <= grid.height_m - margin
        ):
            return agent.argmin_xy  # the map's argmin is outside the band: the paper's rule
        sw = agent.scores
        win = sw.window
        x = (np.arange(win.j0, win.j1) + 0.5) * grid.cell_m
        y = (np.arange(win.i0, win.i1) + 0.5) * grid.cell_m
        inner_x = (x >= margin) & (x <= grid.width_m - margin)
        inner_y = (y >= margin) & (y <= grid.height_m - margin)
        mask = sw.footprint & sw.observed & inner_y[:, None] & inner_x[None, :]
        if not mask.any():
            return agent.argmin_xy
        masked = np.where(mask, free_energy()[win.slices], np.inf)
        i, j = divmod(int(np.argmin(masked)), win.shape[1])
        return np.array(grid.center_of(win.i0 + i, win.j0 + j))

    def plan(self, view: PlannerView) -> np.ndarray:
        """One step toward each agent's ``argmin F`` (see the module docstring)."""
        grid = view.grid
        centre = np.array([0.5 * grid.width_m, 0.5 * grid.height_m])
        field: list[np.ndarray] = []  # the tick's F, read once and only if the band needs it

        def free_energy() -> np.ndarray:
            if not field:
                field.append(view.map.free_energy)
            return field[0]

        return self._headings.fly(
            view,
            lambda agent, _: self.argmin(view, agent, free_energy),
            first=lambda agent: centre,
        )
