r"""The habit: an optional prior over policies that follows a patrol tour.

In active inference the posterior over policies is ``q(pi) = sigma(ln E(pi) - G(pi))``,
``E`` the prior over policies, the agent's habits (Friston, FitzGerald, Rigoli,
Schwartenbeck, Pezzulo, "Active inference: a process theory", Neural Computation 29(1),
1-49 (2017), doi:10.1162/NECO_a_00912). ``efe``'s habit is such a prior, the habit of
flying a patrol:

.. math::

    -\ln E(u) = \eta \, \lVert x_u - c \rVert / s,

``x_u`` the first move's nadir, ``c`` the next waypoint of the agent's patrol tour (the
``partition`` or the ``cyclic`` patrol of :mod:`uavsim.planner.patrol`, as that patrol
would fly this agent), ``s`` the waypoint step and ``eta`` (``habit``, nats per step) the
habit's strength. The agent chooses the least ``G(u) - ln E(u)``: with no target in reach
it follows the tour (a patrol's lattice tour leaves less land unseen for long than the
information gain's nearest-first choice), and it leaves the tour where the expected free
energy beats the habit by more than ``eta`` per step of distance.

Adaptations: ``E`` is fixed, not learned from the agent's past policies as in the paper;
it is taken on the first move only (inside a plan of several moves it is added to the
first move's ``G`` and weighted as that move is, ``a_1``); the tour keeps the agent's
place on it, so an agent that left it to stay with a target is drawn back to where it
left (staying a tick longer costs ``eta`` more than a step back). ``habit = 0`` (the
default) is no habit: the planner is exactly the one without this module.
"""

from __future__ import annotations

import numpy as np

from uavsim.models.grid import Grid
from uavsim.planner.patrol import CyclicPatrolPlanner, PartitionPatrolPlanner
from uavsim.planner.protocol import PlannerView

__all__ = ["TOURS", "PatrolHabit"]

#: The patrols whose tour a habit can follow, by the name ``habit_tour`` takes.
TOURS = {"partition": PartitionPatrolPlanner, "cyclic": CyclicPatrolPlanner}


class PatrolHabit:
    """``-ln E`` of the first moves: the distance from a patrol tour's next waypoint.

    Parameters
    ----------
    strength : float
        ``eta`` [nats per waypoint step], ``> 0``.
    tour : str
        The patrol whose tour the habit follows, a key of :data:`TOURS`.
    """

    def __init__(self, strength: float, tour: str) -> None:
        self.strength = float(strength)
        self._patrol = TOURS[tour]()
        self._waypoints = np.zeros((0, 2))

    def reset(self, grid: Grid, n_agents: int, rng: np.random.Generator) -> None:
        """Forget the tours (laid out at the first view)."""
        self._patrol.reset(grid, n_agents, rng)
        self._waypoints = np.full((n_agents, 2), np.nan)

    def observe(self, view: PlannerView) -> None:
        """Every agent's next tour waypoint at this view (the patrol's, which also moves
        each agent's place along its tour)."""
        self._waypoints = self._patrol.plan(view)

    def waypoint(self, agent: int) -> np.ndarray:
        """The agent's next tour waypoint at the last view [m], shape (2,)."""
        return self._waypoints[agent].copy()

    def cost(self, agent: int, nadirs: np.ndarray, step_m: float) -> np.ndarray:
        """``-ln E`` of first moves with nadirs ``nadirs`` (shape (P, 2) [m]) and waypoint
        step ``step_m`` [m]: ``eta`` times each nadir's distance from the tour waypoint,
        in steps [nats], shape (P,); zeros for a step of 0."""
        if not step_m > 0:
            return np.zeros(len(nadirs))
        off = np.hypot(*(nadirs - self._waypoints[agent]).T)
        return self.strength * off / step_m
