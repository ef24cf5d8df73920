"""What the ``efe`` planner's scores read at one tick, shared by its agents.

:class:`TickContext` is set by :meth:`uavsim.planner.efe.EfePlanner.observe` from the view
and holds the evidence map, the tick, the team's positions, the visibility and a cache of
what is computed once per view and shared by the agents (value fields, team splits,
retention tables, the cells above the ``m_t`` floor), emptied at every new view.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uavsim.planner.efe.compiled import load_kernels
from uavsim.planner.efe.options import EfeOptions
from uavsim.planner.efe.terms import retention
from uavsim.planner.efe.visibility import Visibility
from uavsim.planner.evidence_map import MapView

__all__ = ["MT_FLOOR", "TickContext"]

#: m_t below which a cell is left out of the pragmatic sum [-].
MT_FLOOR = 1e-4


@dataclass
class TickContext:
    """The state every agent's scores read at one tick."""

    #: The planner's options.
    options: EfeOptions
    #: The map after this tick's fusion.
    evidence: MapView
    #: Planner ticks done (the map's tick).
    tick: int
    #: Planner rate [Hz].
    rate_hz: float
    #: The team's positions [m] (NaN rows for unknown ones); an array, shape ``(n_agents, 2)``.
    positions: np.ndarray
    #: The cells' predicted visibility.
    visibility: Visibility
    #: Score with the compiled kernels (``False``: numpy, their oracle).
    compiled: bool = True
    #: What is computed once per view, by key.
    cache: dict[tuple[Any, ...], Any] = field(default_factory=dict)

    def grids(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The map's ``m_t``, ``m_f`` and ``last_seen`` (read-only views, taken once per
        map state: every read of the map makes a new view)."""
        evidence = self.evidence
        key = ("grids", evidence.tick)  # a map whose tick moved on is read again
        grids = self.cache.get(key)
        if grids is None:
            grids = self.cache[key] = (evidence.m_t, evidence.m_f, evidence.last_seen)
        return grids

    def cells_above_floor(self) -> np.ndarray:
        """Flat indices (row order) of the map's cells with ``m_t`` above the floor of the
        pragmatic sum, int64 (found once per map state and shared by the agents)."""
        key = ("floor", self.evidence.tick)
        cells = self.cache.get(key)
        if cells is None:
            m_t = self.grids()[0]
            cells = self.cache[key] = np.flatnonzero(m_t.ravel() > MT_FLOOR)
        return cells

    def alpha_table(self, now: int, memory: float) -> np.ndarray:
        """``retention(a, T)`` for every age ``a = 0..now`` [-] (cached per tick and T)."""
        key = ("alpha", now, memory)
        table = self.cache.get(key)
        if table is None:
            table = self.cache[key] = retention(np.arange(now + 1), memory)
        return table

    def predictive_table(self, now: int, memory: float) -> np.ndarray:
        """Every cell's predictive probability of a detection at tick ``now`` under the
        retention of ``memory`` ticks [-], the map's shape (read-only; cached per map
        state, tick and ``T``, see :func:`uavsim.planner.efe.kernels.predictive_table`)."""
        key = ("predictive", self.evidence.tick, now, memory)
        table = self.cache.get(key)
        if table is None:
            m_t, m_f, last_seen = self.grids()
            table = np.empty(m_t.shape)
            alpha = self.alpha_table(now, memory)
            load_kernels().predictive_table(m_t, m_f, last_seen, alpha, now, table)
            table.flags.writeable = False
            self.cache[key] = table
        return table

    def team(self) -> np.ndarray:
        """The positions of the team members whose positions are known [m], (n, 2)
        (found once per view: the positions are those of the view)."""
        team = self.cache.get(("team",))
        if team is None:
            team = self.cache[("team",)] = self.positions[
                np.all(np.isfinite(self.positions), axis=1)
            ]
        return team
