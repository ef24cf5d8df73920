"""Options of the ``efe`` planner: the ``[planner.options]`` table of a scenario."""

from __future__ import annotations

import math
from dataclasses import dataclass

from uavsim.models.options import check_bounds, check_choice
from uavsim.planner.efe.habit import TOURS

__all__ = ["EfeOptions"]


@dataclass(frozen=True)
class EfeOptions:
    """Options of the ``efe`` planner (a scenario's ``[planner.options]`` table)."""

    #: Number of candidate headings ``K`` [-], ``>= 2``.
    n_headings: int = 16
    #: ``c``, the preference for a detection over none [nats], ``>= 0``.
    target_preference: float = 45.0
    #: Epistemic lattice spacing in sensor radii [-] (at least one cell), ``> 0``.
    lattice_fraction: float = 0.1
    #: Step lengths of the policies as fractions of the waypoint step [-], distinct, each in
    #: ``[0, 1]``; 0 is the hover policy (one policy), any other fraction gives ``K`` (one per
    #: heading). The first ``K`` policies are those of the first fraction.
    step_fractions: tuple[float, ...] = (1.0, 0.5, 0.25, 0.0)
    #: ``T``, the time constant of the state-transition model [s], ``> 0``; ``None``: the observing
    #: agent's sensor radius in cells, in ticks (20 s in the built-in scenarios).
    memory_s: float | None = None
    #: ``False`` keeps evidence for ever (``T`` infinite); ``memory_s`` must then be unset.
    forgetting: bool = True
    #: ``True``: the predicted footprint sees a cell only as far as it is visible (the declared
    #: occluders' footprints never; other cells by the visibility learned from the observations,
    #: see the module docstring). ``False``: every cell of the disc is predicted visible.
    occlusion: bool = True
    #: ``lambda``, weight of the discounted value beyond the next footprint (the horizon term, see
    #: the module docstring) [-], ``>= 0``; 0 is the one-step rule.
    horizon_weight: float = 0.5
    #: ``L``, the distance over which that value is discounted by ``1/e``, in sensor radii [-],
    #: ``> 0``.
    horizon_fraction: float = 2.0
    #: ``T_h``, the time constant of the staleness in the horizon term [s], ``> 0``.
    horizon_memory_s: float = 60.0
    #: ``True``: a far footprint is worth the mean staleness of the map's land it would see times
    #: a whole footprint's area, so a footprint over the map's edge or corner is worth as much as
    #: one inside over land as stale (the default); ``False``: the staleness summed over that
    #: land.
    horizon_density: bool = True
    # chosen with the idleness budget on the tuning missions (seeds 1001-1004 of the seven
    # families, depth 3): 0.9 within a budget of 1.05 met the goal's means on four families
    # (patrol-wide, town-low, high-coarse, wide-team), 0.85 on three and 1 on two (at a
    # budget of 1: 0.9 two, 1 three), the previous default (0.7, no budget) three; with the
    # shadow that cuts the tour's corners as the patrol does, 0.9 within 1.05 five (within
    # 1.1 four); docs/explanation/efe.md, "The idleness budget", "The shadow's corners"
    #: ``rho``, the one knob between coverage and targets [-], in ``[0, 1]``: the weight
    #: ``2 (1 - rho)`` on the information gain and the horizon term, ``2 rho`` on the target
    #: preference's term (:mod:`uavsim.planner.efe.lookahead`), each tick times the share the
    #: idleness budget leaves (``idleness_budget``). 0: coverage alone (the agents never linger on
    #: a target); 1: targets alone while the budget allows (with no target believed, every move
    #: is worth the same and the agent keeps its heading); ``1/2``: the unweighted sum; the
    #: default 0.9 leans to the targets, as far as the budget lets it.
    priority: float = 0.9
    #: ``eta``, the strength of the habit of following a patrol tour [nats per waypoint step],
    #: ``>= 0``: a first move's ``G`` grows by ``eta`` times its nadir's distance from the tour's
    #: next waypoint, in steps (:mod:`uavsim.planner.efe.habit`); 0 (the default): no habit.
    habit: float = 0.0
    #: The tour of the habit: ``"partition"`` (a tile per agent) or ``"cyclic"`` (one tour; the
    #: names of :data:`uavsim.planner.efe.habit.TOURS`).
    habit_tour: str = "partition"
    #: ``False``: no idleness budget, the priority at every tick (with ``priority`` 0.7 and
    #: ``horizon_density`` false, the default before the budget).
    budget: bool = True
    # 1.075 with horizon_density, chosen on all ten tuning missions (seeds 1001-1010, paired
    # intervals): it meets the goal on the same four families as 1.05 with the sum and is
    # as near or nearer it on the other three; 1.05 and 1.1 with density met three;
    # docs/explanation/efe.md, "Density within the budget"
    #: ``beta``, the idleness budget [-], ``> 0``: the priority is spent on targets only while
    #: the map's mean idleness is within ``beta`` times that of a shadow of the cyclic patrol
    #: at that time, and falls to 0 (coverage) by ``beta + 0.1``
    #: (:mod:`uavsim.planner.efe.budget`).
    idleness_budget: float = 1.075
    #: ``H``, the moves of a plan [-], ``>= 1``; 1 is the one-step rule.
    depth: int = 3
    #: Branches kept at each depth of the search [-], ``>= 1``.
    beam: int = 6
    #: ``K'``, the headings of the later moves (full steps) [-], ``>= 2``.
    lookahead_headings: int = 8
    #: ``gamma``, a plan's step ``d`` weighs ``gamma^(d-1)`` (normalised) [-], in ``(0, 1]``.
    discount: float = 1.0

    def __post_init__(self) -> None:
        n = self.n_headings
        if isinstance(n, bool) or not isinstance(n, int | float) or int(n) != n or n < 2:
            raise ValueError(f"n_headings: must be an integer >= 2, got {n!r}")
        object.__setattr__(self, "n_headings", int(n))
        check_bounds(self, target_preference=">= 0", lattice_fraction="> 0")
        try:
            fractions = tuple(float(f) for f in self.step_fractions)
        except (TypeError, ValueError):
            fractions = ()
        if not fractions or not all(0.0 <= f <= 1.0 for f in fractions):
            raise ValueError(
                "step_fractions: must be a non-empty list of values in [0, 1], "
                f"got {self.step_fractions!r}"
            )
        if len(set(fractions)) != len(fractions):
            raise ValueError(f"step_fractions: must be distinct, got {self.step_fractions!r}")
        object.__setattr__(self, "step_fractions", fractions)
        if self.memory_s is not None and not self.memory_s > 0:
            raise ValueError(f"memory_s: must be > 0 or unset, got {self.memory_s!r}")
        if not self.forgetting and self.memory_s is not None:
            raise ValueError("memory_s: has no effect with forgetting = false; remove one of them")
        check_bounds(
            self,
            horizon_weight=">= 0",
            horizon_fraction="> 0",
            horizon_memory_s="> 0",
            habit=">= 0",
        )
        check_choice(self, "habit_tour", tuple(TOURS))
        budget = self.idleness_budget
        if (
            isinstance(budget, bool)
            or not isinstance(budget, int | float)
            or not math.isfinite(budget)
            or not budget > 0
        ):
            raise ValueError(f"idleness_budget: must be a finite number > 0, got {budget!r}")
        if not isinstance(self.budget, bool):
            raise ValueError(f"budget: must be true or false, got {self.budget!r}")
        if not 0.0 < self.discount <= 1.0:
            raise ValueError(f"discount: must be in (0, 1], got {self.discount!r}")
        if not 0.0 <= self.priority <= 1.0:
            raise ValueError(f"priority: must be in [0, 1], got {self.priority!r}")
        for name, least in (("depth", 1), ("beam", 1), ("lookahead_headings", 2)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < least:
                raise ValueError(f"{name}: must be an integer >= {least}, got {value!r}")

    def memory_ticks(self, rate_hz: float) -> float | None:
        """``T`` in ticks at a planner rate [Hz]: ``inf`` without forgetting, ``None``
        for the sensor-radius default."""
        if not self.forgetting:
            return math.inf
        return None if self.memory_s is None else self.memory_s * rate_hz
