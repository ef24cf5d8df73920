"""Planners by name: every planner shares the evidence-map update and the interface of
:class:`planner.aif.ActiveInferencePlanner` (``tick(observations) -> TickResult``) and
differs only in :meth:`select_waypoint`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from models.grid import Grid
from planner.aif import ActiveInferencePlanner, PlannerParams

#: name -> planner class (constructor ``(grid, n_agents, params, preprogrammed, rng)``)
PLANNERS: dict[str, type[ActiveInferencePlanner]] = {
    "aif": ActiveInferencePlanner,
}


def make_planner(
    name: str,
    grid: Grid,
    n_agents: int,
    params: PlannerParams | None = None,
    preprogrammed: Sequence[Sequence[Sequence[float]]] | None = None,
    rng: np.random.Generator | None = None,
) -> ActiveInferencePlanner:
    """Build the planner registered under ``name``.

    Raises
    ------
    ValueError
        For an unknown name (the message lists the known ones).
    """
    try:
        cls = PLANNERS[name]
    except KeyError:
        raise ValueError(
            f"planner: unknown planner {name!r}; known: {', '.join(sorted(PLANNERS))}"
        ) from None
    return cls(grid, n_agents, params, preprogrammed=preprogrammed, rng=rng)
