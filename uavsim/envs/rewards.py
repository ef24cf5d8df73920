"""Rewards of the learning environments, chosen by name (:data:`REWARDS`), per tick.

The reward of a step is what the agent's move brought: the move chosen at tick ``n``
(on the map fused at ``n``) is flown during tick ``n``, and what it brings is the
observation the agent makes from where it arrived, at tick ``n + 1``.

``"unmonitored"`` (default)
    The penalty of Chen, Baskaran, Zhang and Tokekar, "Multi-agent reinforcement
    learning for visibility-based persistent monitoring", IROS 2021,
    doi:10.1109/IROS51168.2021.9635898 (arXiv 2011.01129): a penalty accrues every step
    for every point of the area left unmonitored. The paper leaves the penalty's
    dynamics unknown to the learner; here a cell's penalty at tick ``n + 1`` is the time
    since it was last seen over ``metrics.stale_threshold_s``, capped at 1
    (:func:`uavsim.planner.policy_obs.staleness` of :attr:`EvidenceMap.last_seen`: 0
    for a cell in this look, 1 for one unseen that long, or never seen since the
    mission's start that long), and the reward is minus the mean over the monitorable
    cells (on the map, not under an occluder:
    :func:`uavsim.planner.policy_obs.monitorable_mask`), in ``[-1, 0]``: minus the share
    of the area left unmonitored, each cell counted by how long. A team reward. The
    mission's last move has no look after it: its step is charged the map one tick
    older. An agent lost at a step is charged ``-1`` for each tick left in the mission
    besides (the worst penalty), so that leaving the map never ends the penalties early.
    ``info["reward_terms"]``: ``unmonitored_share``.
``"efe"``
    The two terms of the ``efe`` planner's expected free energy (:mod:`uavsim.planner.efe`),
    evaluated for the footprint the agent actually reached: the information gain
    ``sum_c [H_b(p_c W_c) - p_c H_b(W_c)]`` over the cells of the disc of radius
    ``r(z)`` around its nadir (``r(z)`` at the camera's height, to the centimetre;
    ``p_c`` the pignistic probability of the cell's masses discounted by
    ``exp(-age / T)``; ``W_c`` the detection profile combined with the team-mates'
    footprints, so that only this agent's marginal contribution counts), plus the target
    preference ``c sum_c alpha_c m_t,c w_c``, both computed on the map the move was
    chosen on. This is the ``-G`` that the ``efe`` planner predicts for a
    footprint (:meth:`uavsim.planner.efe.EfePlanner.expected_free_energy` of hovering there),
    evaluated where the agent really is at the next look rather than at the waypoint it
    flies to (one tick moves a vehicle a few metres, a waypoint step is tens of metres).
    In nats **per footprint cell** (divided by ``pi r^2 / cell_m^2``, so that its scale
    does not depend on the altitude): about 0.3 over unexplored land, less the more
    recent negative evidence the footprint holds (hovering on ``quick`` it falls from
    0.31 to 0.16 in eight ticks), more over a believed target;
    ``info["reward_terms"]`` gives both terms in nats.
``"coverage"``
    The share of the map's cells first observed at tick ``n + 1`` (by any agent: a team
    reward). Its sum over an episode is the coverage reached after the first tick.
``"hold"``
    The share of the targets on the map that are *held* at tick ``n + 1`` (the fused
    ``m_t`` reaches ``metrics.hold_belief`` within ``metrics.hold_radius_m`` of the
    target: the definition of ``target_hold_fraction``); 0 with no target on the map.
    A team reward.

Every reward but ``"unmonitored"`` is ``>= 0``, so losing the agent (which ends its
episode) costs it all its future rewards; ``"unmonitored"`` charges the lost agent the
worst penalty of every remaining tick. The mission ends after the last tick's move
without observing from there: the last step's ``"coverage"`` and ``"hold"`` are 0.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from uavsim.models.registry import Registry
from uavsim.models.sensor import footprint_radius
from uavsim.planner.efe import EfeOptions, EfePlanner
from uavsim.planner.policy_obs import monitorable_mask, staleness, unmonitored_share
from uavsim.planner.protocol import PlannerView

if TYPE_CHECKING:
    from uavsim.mission.loop import Mission

__all__ = [
    "REWARDS",
    "CoverageReward",
    "EfeReward",
    "HoldReward",
    "Reward",
    "UnmonitoredReward",
    "held_targets",
]


class Reward(Protocol):
    """A per-tick reward (see the module docstring for when each hook runs)."""

    #: The learning agents' indices (set by the environment before the first reset).
    agents: Sequence[int]

    def reset(self, mission: Mission, view: PlannerView) -> None:
        """A new episode; ``view`` is its first tick's (the observation at reset)."""
        ...

    def moved(self, mission: Mission, before: PlannerView, positions: np.ndarray) -> None:
        """The tick's physics is done; ``before`` is the view the moves were chosen on
        (its map not yet fused with the next observation), ``positions`` (n, 3) [m]
        where the agents arrived."""
        ...

    def observed(self, mission: Mission, after: PlannerView | None) -> None:
        """The next tick is sensed and fused (``after``), or the mission ended (``None``)."""
        ...

    def value(self, agent: int) -> float:
        """This step's reward of ``agent``."""
        ...

    def terms(self, agent: int) -> dict[str, float]:
        """Its parts, for ``info["reward_terms"]``."""
        ...


def _radii(mission: Mission, positions: np.ndarray) -> np.ndarray:
    """Footprint radius [m] of each agent's camera at its height (0 off the map/ground),
    rounded to the centimetre: a vehicle's height wavers by micrometres from tick to
    tick, and the ``efe`` planner keeps one footprint lattice per radius."""
    grid = mission.scenario.grid
    params = mission.scenario.sensor.params
    radii = np.zeros(len(positions))
    for k, (x, y, z) in enumerate(positions):
        if z > 0 and grid.contains((x, y)):
            radii[k] = round(footprint_radius(float(z), params), 2)
    return radii


class EfeReward:
    """``"efe"``: information gain plus target preference of the footprint reached.

    Parameters
    ----------
    efe_options : EfeOptions
        ``target_preference``, ``lattice_fraction``, ``memory_s`` and ``forgetting``
        are used (the moves are not: the footprint is where the agent is).
    """

    def __init__(self, efe_options: EfeOptions) -> None:
        self._planner = EfePlanner(
            target_preference=efe_options.target_preference,
            lattice_fraction=efe_options.lattice_fraction,
            memory_s=efe_options.memory_s,
            forgetting=efe_options.forgetting,
            step_fractions=(0.0,),  # one policy: observe from where the agent is
        )
        self._values: dict[int, float] = {}
        self._terms: dict[int, dict[str, float]] = {}
        self.agents: Sequence[int] = ()

    def reset(self, mission: Mission, view: PlannerView) -> None:
        self._planner.reset(mission.scenario.grid, view.n_agents, np.random.default_rng(0))
        self._values, self._terms = {}, {}

    def moved(self, mission: Mission, before: PlannerView, positions: np.ndarray) -> None:
        planner = self._planner
        planner.observe(before)
        radii = _radii(mission, positions)
        cell_area = mission.scenario.grid.cell_m**2
        self._values, self._terms = {}, {}
        for k in self.agents:
            radius = float(radii[k])
            if radius <= 0.0:
                self._values[k] = 0.0
                self._terms[k] = {"epistemic_nats": 0.0, "pragmatic_nats": 0.0}
                continue
            mates = np.delete(positions[:, :2], k, axis=0)[np.delete(radii, k) > 0]
            _, epistemic, pragmatic = planner.expected_free_energy(
                positions[k, :2], radius, 0.0, mates
            )
            cells = math.pi * radius * radius / cell_area
            self._values[k] = float(epistemic[0] + pragmatic[0]) / cells
            self._terms[k] = {
                "epistemic_nats": float(epistemic[0]),
                "pragmatic_nats": float(pragmatic[0]),
            }

    def observed(self, mission: Mission, after: PlannerView | None) -> None:
        return None

    def value(self, agent: int) -> float:
        return self._values.get(agent, 0.0)

    def terms(self, agent: int) -> dict[str, float]:
        return dict(self._terms.get(agent, {}))


class CoverageReward:
    """``"coverage"``: the share of the map first observed at the next tick (team)."""

    def __init__(self, efe_options: EfeOptions | None = None) -> None:
        self._ever: np.ndarray = np.zeros((0, 0), dtype=bool)
        self._value = 0.0
        self._new = 0
        self.agents: Sequence[int] = ()

    def _mark(self, view: PlannerView) -> int:
        new = 0
        for agent in view.agents:
            sw = agent.scores
            if sw.window.is_empty:
                continue
            ever = self._ever[sw.window.slices]
            fresh = sw.observed & ~ever
            new += int(np.count_nonzero(fresh))
            ever |= sw.observed
        return new

    def reset(self, mission: Mission, view: PlannerView) -> None:
        self._ever = np.zeros(mission.scenario.grid.shape, dtype=bool)
        self._mark(view)
        self._value, self._new = 0.0, 0

    def moved(self, mission: Mission, before: PlannerView, positions: np.ndarray) -> None:
        return None

    def observed(self, mission: Mission, after: PlannerView | None) -> None:
        self._new = 0 if after is None else self._mark(after)
        self._value = self._new / self._ever.size

    def value(self, agent: int) -> float:
        return self._value

    def terms(self, agent: int) -> dict[str, float]:
        return {"new_cells": float(self._new)}


def held_targets(mission: Mission, m_t: np.ndarray) -> tuple[int, int]:
    """Targets on the map and how many of them are held on ``m_t`` (the definition of
    :class:`uavsim.mission.metrics.MetricsTracker`'s target hold).

    Returns
    -------
    held, on_map : int
    """
    grid = mission.scenario.grid
    params = mission.scenario.metrics
    targets = mission.targets
    held = on_map = 0
    for xy, alive in zip(targets.positions, targets.alive, strict=True):
        if not alive or not np.all(np.isfinite(xy)):
            continue
        on_map += 1
        win = grid.window(xy, params.hold_radius_m)
        if win.is_empty:
            continue
        disc = grid.disc_mask(xy, params.hold_radius_m, win)
        if np.max(np.where(disc, m_t[win.slices], -1.0)) >= params.hold_belief:
            held += 1
    return held, on_map


class HoldReward:
    """``"hold"``: the share of the targets on the map held at the next tick (team)."""

    def __init__(self, efe_options: EfeOptions | None = None) -> None:
        self._value = 0.0
        self._held = self._on_map = 0
        self.agents: Sequence[int] = ()

    def reset(self, mission: Mission, view: PlannerView) -> None:
        self._value, self._held, self._on_map = 0.0, 0, 0

    def moved(self, mission: Mission, before: PlannerView, positions: np.ndarray) -> None:
        return None

    def observed(self, mission: Mission, after: PlannerView | None) -> None:
        if after is None:
            self._value, self._held, self._on_map = 0.0, 0, 0
            return
        self._held, self._on_map = held_targets(mission, after.map.m_t)
        self._value = self._held / self._on_map if self._on_map else 0.0

    def value(self, agent: int) -> float:
        return self._value

    def terms(self, agent: int) -> dict[str, float]:
        return {"targets_held": float(self._held), "targets_on_map": float(self._on_map)}


class UnmonitoredReward:
    """``"unmonitored"``: minus the mean staleness of the monitorable cells (team; Chen
    et al.'s penalty, see the module docstring)."""

    def __init__(self, efe_options: EfeOptions | None = None) -> None:
        self._share = 0.0
        self._mask: np.ndarray = np.zeros((0, 0), dtype=bool)
        self._stale_s = 1.0
        self._dt_s = 1.0
        self.agents: Sequence[int] = ()

    def _penalty(self, mission: Mission, ticks_ahead: int) -> float:
        evidence = mission.map
        stale = staleness(evidence.last_seen, evidence.tick + ticks_ahead, self._dt_s,
                          self._stale_s)  # fmt: skip
        return unmonitored_share(stale, self._mask)

    def reset(self, mission: Mission, view: PlannerView) -> None:
        scenario = mission.scenario
        self._mask = monitorable_mask(scenario.grid, scenario.occluders)
        self._stale_s = scenario.metrics.stale_threshold_s
        self._dt_s = scenario.timing.planner_dt_s
        self._share = self._penalty(mission, 0)

    def moved(self, mission: Mission, before: PlannerView, positions: np.ndarray) -> None:
        return None

    def observed(self, mission: Mission, after: PlannerView | None) -> None:
        # no look after the mission's last move: the map one tick older
        self._share = self._penalty(mission, 0 if after is not None else 1)

    def value(self, agent: int) -> float:
        return -self._share

    def lost(self, agent: int, ticks_left: int) -> float:
        """What an agent lost at this step is charged besides: ``-ticks_left``."""
        return -float(ticks_left)

    def terms(self, agent: int) -> dict[str, float]:
        return {"unmonitored_share": self._share}


#: Rewards by name; each is built as ``cls(efe_options)``. The first is the default.
REWARDS: Registry[Any] = Registry("reward")
for _name, _cls, _summary in (
    (
        "unmonitored",
        UnmonitoredReward,
        "minus the share of the area left unmonitored, by staleness (team; Chen et al.)",
    ),
    (
        "efe",
        EfeReward,
        "information gain + target preference of the footprint reached [nats/cell]",
    ),
    ("coverage", CoverageReward, "share of the map first observed (team)"),
    ("hold", HoldReward, "share of the targets on the map held (team)"),
):
    REWARDS.register(_name, _cls, summary=_summary, source="built-in")
