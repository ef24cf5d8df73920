"""Planners by name: every planner shares the evidence-map update and the interface of
:class:`planner.aif.ActiveInferencePlanner` (``tick(observations) -> TickResult``) and
differs only in :meth:`select_waypoint`.

``aif``          the paper's method (variational free energy in the footprint, Section 8),
                 with the likelihood the scenario chooses (``planner.likelihood``);
``aif-literal``  the same with the paper's literal eq. (22) likelihood, whatever the
                 scenario says (so sweeps can compare both options by planner name);
``lawnmower``, ``random``, ``greedy``
                 baselines, :mod:`planner.baselines`;
``efe``          our expected-free-energy variant, :mod:`planner.efe`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from models.grid import Grid
from planner.aif import ActiveInferencePlanner, Likelihood, PlannerParams
from planner.baselines import GreedyPlanner, LawnmowerPlanner, RandomPlanner
from planner.efe import EfePlanner

__all__ = ["PLANNERS", "PlannerEntry", "make_planner"]


@dataclass(frozen=True)
class PlannerEntry:
    """A registered planner.

    Attributes
    ----------
    cls : type
        The planner class (constructor ``(grid, n_agents, params, preprogrammed=, rng=,
        **options)``).
    params : mapping
        :class:`PlannerParams` fields this name forces (e.g. the likelihood).
    summary : str
        One line for help texts.
    """

    cls: type[ActiveInferencePlanner]
    params: Mapping[str, Any] = field(default_factory=dict)
    summary: str = ""


#: name -> planner entry
PLANNERS: dict[str, PlannerEntry] = {
    "aif": PlannerEntry(ActiveInferencePlanner, summary="the paper: argmin F in the footprint"),
    "aif-literal": PlannerEntry(
        ActiveInferencePlanner,
        {"likelihood": Likelihood.LITERAL},
        summary="the paper with its literal eq. (22) likelihood",
    ),
    "lawnmower": PlannerEntry(LawnmowerPlanner, summary="boustrophedon, lanes 2r apart"),
    "random": PlannerEntry(RandomPlanner, summary="uniform random waypoints"),
    "greedy": PlannerEntry(GreedyPlanner, summary="toward the highest DS uncertainty"),
    "efe": PlannerEntry(EfePlanner, summary="expected free energy over candidate headings"),
}


def make_planner(
    name: str,
    grid: Grid,
    n_agents: int,
    params: PlannerParams | None = None,
    preprogrammed: Sequence[Sequence[Sequence[float]]] | None = None,
    rng: np.random.Generator | None = None,
    **options: Any,
) -> ActiveInferencePlanner:
    """Build the planner registered under ``name``.

    Parameters
    ----------
    name : str
        A key of :data:`PLANNERS`.
    grid, n_agents, params, preprogrammed, rng
        As :class:`~planner.aif.ActiveInferencePlanner`; the entry's forced params
        replace those fields of ``params``.
    **options
        Keyword options of the planner class (e.g. ``target_preference`` of ``efe``).

    Raises
    ------
    ValueError
        For an unknown name (the message lists the known ones).
    """
    try:
        entry = PLANNERS[name]
    except KeyError:
        raise ValueError(
            f"planner: unknown planner {name!r}; known: {', '.join(sorted(PLANNERS))}"
        ) from None
    base = params if params is not None else PlannerParams()
    if entry.params:
        base = dataclasses.replace(base, **entry.params)
    return entry.cls(grid, n_agents, base, preprogrammed=preprogrammed, rng=rng, **options)
