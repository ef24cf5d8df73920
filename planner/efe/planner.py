"""The ``efe`` planner: each agent flies the candidate move of least expected free energy.

:class:`EfePlanner` implements :class:`uavsim.planner.protocol.Planner`; the equations are
in the docstring of :mod:`uavsim.planner.efe`. Per tick it takes in the view
(:meth:`EfePlanner.observe`: the map, the team, the learned visibility), then lets the
planned agents choose in agent order (:meth:`EfePlanner.choose`), each seeing where the
earlier ones chose to go.
"""

from __future__ import annotations

import math
from typing import Any, TypeVar

import numpy as np

from uavsim.models.grid import Grid
from uavsim.models.options import take_options
from uavsim.planner._headings import Headings
from uavsim.planner.efe.budget import IdlenessBudget
from uavsim.planner.efe.compiled import load_kernels
from uavsim.planner.efe.context import TickContext
from uavsim.planner.efe.footprint import FootprintLattice, one_step
from uavsim.planner.efe.habit import PatrolHabit
from uavsim.planner.efe.horizon import future_value
from uavsim.planner.efe.lookahead import Branches, Weights, extend, horizon_ahead, team_looks
from uavsim.planner.efe.options import EfeOptions
from uavsim.planner.efe.visibility import Visibility
from uavsim.planner.protocol import AgentView, PlannerView

__all__ = ["EfePlanner"]


_T = TypeVar("_T")


def _after_reset(value: _T | None) -> _T:
    """``value``, which :meth:`EfePlanner.reset` sets: an error if it has not run."""
    if value is None:
        raise RuntimeError("EfePlanner: call reset() before planning")
    return value


class EfePlanner:
    """Expected-free-energy policy selection (see :mod:`uavsim.planner.efe`).

    Parameters
    ----------
    options : EfeOptions, optional
        The validated options (as the registry hands them over).
    **fields
        Or the fields of :class:`~uavsim.planner.efe.options.EfeOptions` as keywords:
        ``n_headings``, ``target_preference``, ``lattice_fraction``, ``step_fractions``,
        ``memory_s``, ``forgetting``, ``occlusion``, ``horizon_weight``,
        ``horizon_fraction``, ``horizon_memory_s``.

    Attributes
    ----------
    options : EfeOptions
        The validated options.
    headings : ndarray, shape (K, 2)
        The candidate headings (unit vectors, east first, counter-clockwise).
    compiled : bool
        Score with the compiled kernels of :mod:`uavsim.planner.efe.kernels`
        (``False``: the numpy statement of the same equations, the kernels' oracle;
        the same results up to the last bits).

    Raises
    ------
    ValueError
        A bad option, named first in the message (``"n_headings: must be ..."``).
    """

    def __init__(self, options: EfeOptions | None = None, **fields: Any) -> None:
        self.options = take_options(EfeOptions, options, fields)
        angles = 2.0 * math.pi * np.arange(self.options.n_headings) / self.options.n_headings
        self.headings = np.column_stack([np.cos(angles), np.sin(angles)])
        units, scale = [], []
        for f in self.options.step_fractions:
            if f == 0.0:
                units.append(np.zeros((1, 2)))
                scale.append(np.zeros(1))
            else:
                units.append(self.headings)
                scale.append(np.full(len(self.headings), f))
        #: unit direction (zero for hover) and step fraction of every policy
        self._directions = np.concatenate(units)
        self._fractions = np.concatenate(scale)
        k2 = self.options.lookahead_headings
        later = 2.0 * math.pi * np.arange(k2) / k2
        #: the later moves of a plan, in waypoint steps: full steps along K' headings, and
        #: staying (a plan that holds a target is one of them)
        self._later = np.vstack([np.column_stack([np.cos(later), np.sin(later)]), [0.0, 0.0]])
        self.weights = Weights.of(self.options.priority, self.options.horizon_weight)
        # the steps' weights gamma^(d-1), normalised to sum to 1: a plan's value is on the
        # scale of the one-step rule's, against which the horizon term was set
        steps = self.options.discount ** np.arange(self.options.depth)
        self._step_weights = steps / steps.sum()
        self._heading = Headings()
        self._grid: Grid | None = None
        self._lattice: FootprintLattice | None = None
        self._coarse: FootprintLattice | None = None
        #: every agent's plan this tick (nadirs, first the next waypoint's; a team-mate
        #: not planned yet this tick hovers where it is)
        self._plans: list[np.ndarray | None] = []
        self._visibility: Visibility | None = None
        self._ctx: TickContext | None = None
        self._memory_ticks: float | None = None
        self._min_separation = 0.0
        self._positions = np.zeros((0, 2))
        self._next_nadir = np.zeros((0, 2))
        #: the habit of following a patrol tour (None: no habit, ``habit = 0``)
        self.habit = (
            PatrolHabit(self.options.habit, self.options.habit_tour)
            if self.options.habit > 0
            else None
        )
        #: the idleness budget (None: the priority at every tick, ``budget = false``)
        self.budget = IdlenessBudget(self.options.idleness_budget) if self.options.budget else None
        self.compiled = True

    def reset(self, grid: Grid, n_agents: int, rng: np.random.Generator) -> None:
        """Forget headings, team positions and the learned visibility."""
        self._grid = grid
        self._lattice = FootprintLattice(self.options.lattice_fraction, grid.cell_m)
        self._coarse = FootprintLattice(2.0 * self.options.lattice_fraction, grid.cell_m)
        self._plans = [None] * n_agents
        self._heading.reset(n_agents)
        self._positions = np.full((n_agents, 2), np.nan)
        self._next_nadir = np.full((n_agents, 2), np.nan)
        self._visibility = Visibility(grid)
        self._ctx = None
        if self.habit is not None:
            self.habit.reset(grid, n_agents, rng)
        if self.budget is not None:
            self.budget.reset()
            self.weights = Weights.of(self.options.priority, self.options.horizon_weight)

    # ----------------------------------------------------------------- read-outs
    @property
    def visibility(self) -> np.ndarray:
        """Predicted probability that each cell is visible from a footprint over it [-],
        shape (rows, cols), read-only (all ones with ``occlusion = false``)."""
        view = self._require_visibility().values.view()
        view.flags.writeable = False
        return view

    @property
    def visibility_model(self) -> Visibility:
        """The visibility counts and the learned visibility (:class:`Visibility`)."""
        return self._require_visibility()

    @property
    def lattice(self) -> FootprintLattice:
        """The footprint lattice (its geometry cache)."""
        return _after_reset(self._lattice)

    def _require_visibility(self) -> Visibility:
        return _after_reset(self._visibility)

    def _grid_of(self) -> Grid:
        return _after_reset(self._grid)

    def _context(self) -> TickContext:
        if self._ctx is None:
            raise RuntimeError("EfePlanner: no view yet (call plan() or observe())")
        self._ctx.compiled = self.compiled
        return self._ctx

    def plan_of(self, agent: int) -> np.ndarray | None:
        """An agent's plan of this tick, its nadirs [m], shape (H, 2) (``None``: blind)."""
        plan = self._plans[agent]
        return None if plan is None else plan.copy()

    def heading_of(self, agent: int) -> np.ndarray | None:
        """Unit vector of an agent's last heading, or ``None`` before it has one."""
        return self._heading[agent]

    def set_heading(self, agent: int, heading: np.ndarray) -> None:
        """Set an agent's current heading (unit vector), as if it had flown it."""
        self._heading[agent] = np.asarray(heading, dtype=float)

    def policies(self, step_m: float) -> np.ndarray:
        """Waypoint displacement of every policy [m], shape (P, 2)."""
        return self._directions * (self._fractions * step_m)[:, None]

    def memory_for(self, radius_m: float) -> float:
        """``T`` for an agent of sensor radius ``radius_m`` [ticks]."""
        if self._memory_ticks is not None:
            return self._memory_ticks
        return max(1.0, radius_m / self._grid_of().cell_m)

    @property
    def now(self) -> int:
        """The tick of the next observation (the map's tick + 1)."""
        return self._context().tick + 1

    # ----------------------------------------------------------------- scores
    @staticmethod
    def _others_known(xy: np.ndarray, agent: int) -> np.ndarray:
        """Which rows of ``xy`` (one per agent, NaN where unknown) are other agents'
        known points: a mask, shape (n,), that keeps the rows' order."""
        known = np.isfinite(xy).all(axis=1)
        known[agent] = False
        return known

    def clearance(self, agent: int, position_xy: np.ndarray, step_m: float) -> np.ndarray:
        """Per policy, the least distance from its step to another agent [m], shape (P,).

        ``+inf`` when the agent is alone (or the others' positions are unknown).
        """
        others = self._positions[self._others_known(self._positions, agent)]
        if others.size == 0:
            return np.full(len(self._directions), np.inf)
        if self.compiled:
            out = np.empty(len(self._directions))
            load_kernels().clearance(
                np.ascontiguousarray(others[:, 0]), np.ascontiguousarray(others[:, 1]),
                float(position_xy[0]), float(position_xy[1]), self._directions,
                self._fractions * step_m, out,
            )  # fmt: skip
            return out
        rel = others - position_xy  # (m, 2)
        lengths = self._fractions * step_m
        along = np.clip(rel @ self._directions.T, 0.0, lengths)  # (m, P) projection on step
        closest = along[..., None] * self._directions[None, :, :]  # (m, P, 2)
        dist = np.linalg.norm(rel[:, None, :] - closest, axis=-1)
        return dist.min(axis=0)

    def expected_free_energy(
        self,
        position_xy: np.ndarray,
        radius_m: float,
        step_m: float,
        others_xy: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``G`` of every candidate policy, with its two parts.

        Parameters
        ----------
        position_xy : ndarray, shape (2,)
            Agent position [m].
        radius_m : float
            Sensor radius ``r`` [m].
        step_m : float
            Waypoint step [m].
        others_xy : ndarray, shape (m, 2), optional
            Nadirs of the team-mates' next observations [m] (same radius assumed);
            ``G`` is then this agent's marginal contribution to the team's.

        Returns
        -------
        G : ndarray, shape (P,)
            Expected free energy of each policy's first move (order of
            :meth:`policies`), its terms weighted by the priority; with ``depth = 1`` the
            horizon term is added [nats].
        epistemic : ndarray, shape (P,)
            Expected information gain over the predicted footprint [nats].
        pragmatic : ndarray, shape (P,)
            ``c * sum alpha m_t w`` [nats].
        """
        position_xy = np.asarray(position_xy, dtype=float)
        nadirs = self._grid_of().clip_xy(position_xy + self.policies(step_m))
        return self._scored(position_xy, radius_m, step_m, others_xy, nadirs)

    def _scored(
        self,
        position_xy: np.ndarray,
        radius_m: float,
        step_m: float,
        others_xy: np.ndarray | None,
        nadirs: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`expected_free_energy` of the first moves' nadirs ``nadirs``, shape
        (P, 2) [m] (the clipped nadirs of :meth:`policies`, found by the caller)."""
        ctx = self._context()
        grid = ctx.evidence.grid
        reach = float(self._fractions.max()) * step_m
        win = grid.window(position_xy, reach + radius_m)
        if win.is_empty:
            epistemic = np.zeros(len(self._directions))
            pragmatic = np.zeros(len(self._directions))
            return -(epistemic + pragmatic), epistemic, pragmatic
        memory = self.memory_for(radius_m)
        now = ctx.tick + 1  # the tick of the policy's observation
        others = self._near_mates(others_xy, position_xy, radius_m, reach)
        epistemic, pragmatic = one_step(
            ctx, self.lattice, nadirs, win, radius_m, memory, now, others
        )
        w = self.weights
        g = -(w.epistemic * epistemic + w.pragmatic * pragmatic)
        if w.horizon > 0 and self.options.depth == 1:
            g = g - w.horizon * future_value(ctx, nadirs, radius_m, position_xy, now)
        return g, epistemic, pragmatic

    def future_value(
        self, nadirs: np.ndarray, radius_m: float, position_xy: np.ndarray, now: int
    ) -> np.ndarray:
        """The horizon term of every policy [nats], shape (P,)
        (:func:`uavsim.planner.efe.horizon.future_value`)."""
        return future_value(self._context(), nadirs, radius_m, position_xy, now)

    @staticmethod
    def _near_mates(
        others_xy: np.ndarray | None, position_xy: np.ndarray, radius_m: float, reach: float
    ) -> np.ndarray:
        """The team-mates' nadirs whose footprints can overlap this agent's, shape (m, 2)."""
        others = (
            np.zeros((0, 2)) if others_xy is None else np.asarray(others_xy, float).reshape(-1, 2)
        )
        near = np.hypot(*(others - position_xy).T) < 2.0 * radius_m + reach
        return others[near]

    # ----------------------------------------------------------------- a tick
    def observe(self, view: PlannerView) -> None:
        """Take in a tick's view without choosing (the map, the team's positions).

        :meth:`plan` calls it first; call it alone to score policies with
        :meth:`expected_free_energy` on a view.
        """
        visibility = self._require_visibility()
        self._memory_ticks = self.options.memory_ticks(view.rate_hz)
        self._min_separation = view.min_separation_m
        if self.options.occlusion:
            visibility.learn(view, self.compiled)
        for agent in view.agents:
            k = agent.index
            self._positions[k] = agent.position_xy
            self._next_nadir[k] = np.nan if not agent.radius_m > 0 else agent.position_xy
            self._plans[k] = None if not agent.radius_m > 0 else agent.position_xy[None].copy()
        # a new context: what was cached for the last view is stale (the map and the team
        # have moved since)
        self._ctx = TickContext(
            options=self.options,
            evidence=view.map,
            tick=view.tick,
            rate_hz=view.rate_hz,
            positions=self._positions,
            visibility=visibility,
            compiled=self.compiled,
        )
        self._heading.follow_routes(view)
        if self.habit is not None:
            self.habit.observe(view)
        if self.budget is not None:  # this tick's priority: the knob's, within the budget
            share = self.budget.observe(view)
            self.weights = Weights.of(share * self.options.priority, self.options.horizon_weight)

    def plan(self, view: PlannerView) -> np.ndarray:
        """The waypoint of each planned agent's policy of least expected free energy.

        Agents choose in agent order, each seeing where the earlier ones chose to go.
        """
        self.observe(view)
        waypoints = view.positions()
        for agent in view.agents:
            if agent.planned:
                waypoints[agent.index] = self.choose(agent)
        return waypoints

    def choose(self, agent: AgentView) -> np.ndarray:
        """The waypoint of one agent's plan of least expected free energy [m].

        The first move of the best plan of ``depth`` moves
        (:mod:`uavsim.planner.efe.lookahead`), given the plans the agents before it
        committed this tick; the plan is kept (:meth:`plan_of`) for the agents after it.
        With a habit (``habit > 0``) the first moves are ranked by ``G - ln E``
        (:mod:`uavsim.planner.efe.habit`).
        """
        position_xy = agent.position_xy
        step = agent.step_m
        if not agent.radius_m > 0:  # a blind sensor: nothing to expect
            return position_xy.copy()
        k_agent = agent.index
        others = self._next_nadir[self._others_known(self._next_nadir, k_agent)]
        nadirs = self._grid_of().clip_xy(position_xy + self.policies(step))
        g, _, _ = self._scored(position_xy, agent.radius_m, step, others, nadirs)
        g = self._rule_out(k_agent, position_xy, step, g, nadirs)
        if self.habit is not None:  # G - ln E (the habit's prior over policies)
            g = g + self.habit.cost(k_agent, nadirs, step)
        paths = nadirs[:, None, :]
        if self.options.depth > 1 and np.any(np.isfinite(g)):
            g, paths = self._search(agent, nadirs, g)
        k = self._tie_break(k_agent, g)
        if self._fractions[k] > 0:
            self._heading[k_agent] = self._directions[k].copy()
        waypoint = position_xy + self._fractions[k] * step * self._directions[k]
        self._next_nadir[k_agent] = self._grid_of().clip_xy(waypoint)
        self._plans[k_agent] = paths[k].copy()
        return waypoint

    def _rule_out(
        self,
        k_agent: int,
        position_xy: np.ndarray,
        step: float,
        g: np.ndarray,
        nadirs: np.ndarray,
    ) -> np.ndarray:
        """``G = +inf`` for first moves whose step passes within the minimum separation of
        another agent, or whose nadir (``nadirs``, shape (P, 2) [m]) lies within it of a
        team-mate's committed aim."""
        separation = self._min_separation
        if not (separation > 0 and len(self._positions) > 1):
            return g
        clear = self.clearance(k_agent, position_xy, step)
        if np.any(clear >= separation):
            g = np.where(clear >= separation, g, np.inf)
        else:  # boxed in: keep farthest from the others
            g = np.where(clear >= clear.max() - 1e-9, g, np.inf)
        aims = [p[0] for j, p in enumerate(self._plans[:k_agent]) if p is not None]
        if aims:
            gap = np.min(
                np.hypot(*(nadirs[:, None, :] - np.array(aims)[None, :, :]).transpose(2, 0, 1)),
                axis=1,
            )
            apart = np.where(gap >= separation, g, np.inf)
            if np.any(np.isfinite(apart)):  # else: nothing keeps apart; deconfliction will
                g = apart
        return g

    def _search(
        self, agent: AgentView, nadirs: np.ndarray, g: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Per first move, ``G`` of its best plan (``+inf`` for one pruned away) and that
        plan's nadirs, shape (P, H, 2) (:mod:`uavsim.planner.efe.lookahead`)."""
        ctx = self._context()
        opts = self.options
        radius = agent.radius_m
        memory = self.memory_for(radius)
        now = ctx.tick + 1
        assert self._coarse is not None
        steps = self._step_weights
        w = self.weights
        ahead = horizon_ahead(ctx, nadirs, radius, agent.position_xy, now, w.horizon)
        branches = Branches.start(
            nadirs, -g * steps[0], ahead, opts.beam, self._preference(agent.index)
        )
        moves = self._later * agent.step_m
        for depth in range(2, opts.depth + 1):
            team, team_now = team_looks(self._plans, agent.index, depth)
            branches = extend(
                ctx, self._coarse, branches, moves, radius, memory, now, team, team_now,
                w.scaled(steps[depth - 1]), opts.beam, agent.position_xy, w.horizon,
            )  # fmt: skip
        best = np.full(len(g), np.inf)
        paths = np.repeat(nadirs[:, None, :], opts.depth, axis=1)
        score = branches.score
        for b in np.argsort(-score, kind="stable"):
            first = int(branches.first[b])
            if not np.isfinite(best[first]):
                best[first] = -score[b]
                paths[first] = branches.nadirs[b]
        return best, paths

    def _preference(self, k_agent: int) -> np.ndarray:
        """Rank of every policy among equals: the longest step first, then the heading
        closest to the agent's current one (0 = most preferred)."""
        heading = self._heading[k_agent]
        n = len(self._directions)
        align = self._directions @ heading if heading is not None else np.zeros(n)
        rank = np.empty(n, dtype=np.int64)
        rank[np.lexsort((-align, -self._fractions))] = np.arange(n)
        return rank

    def _tie_break(self, k_agent: int, g: np.ndarray) -> int:
        """The policy of least ``G``; ties (to 1e-9 relative) go to the longest step, then
        to the heading closest to the current one."""
        heading = self._heading[k_agent]
        finite = g[np.isfinite(g)]
        scale = max(1.0, float(np.max(np.abs(finite)))) if finite.size else 1.0
        best = np.flatnonzero(g <= g.min() + 1e-9 * scale)
        align = self._directions[best] @ heading if heading is not None else np.zeros(best.size)
        return int(best[np.lexsort((-align, -self._fractions[best]))[0]])
