"""efe's optional idleness budget: the priority spent on targets only while the map is as
fresh as a shadow of the cyclic patrol keeps it (:mod:`uavsim.planner.efe.budget`)."""

from __future__ import annotations

import numpy as np
import pytest
from test_efe import Setup

from uavsim.mission.loop import run_mission
from uavsim.models.grid import Grid
from uavsim.planner.efe import EfePlanner
from uavsim.planner.efe.budget import PATROL_SPACING, RAMP, IdlenessBudget
from uavsim.planner.efe.lookahead import Weights
from uavsim.planner.patrol import CyclicPatrolPlanner, lattice_tour
from uavsim.planner.protocol import PlannerView
from uavsim.scenario import load_scenario, with_settings

GRID = Grid(rows=60, cols=120, cell_m=1.0)
START = np.array([60.0, 30.0])


def _unseen_share_by_hand(radius_m: float) -> float:
    """The share of the shadow's lattice (every ``int(r / 8)``-th cell centre) farther than
    ``r`` from the tour's first vertex, where a patrol that has not moved stays."""
    stride = max(1, int(radius_m / 8.0))
    first = lattice_tour((0.0, 120.0, 0.0, 60.0), PATROL_SPACING * radius_m)[0]
    far = total = 0
    for y in np.arange(0.5, 60.0, stride):
        for x in np.arange(0.5, 120.0, stride):
            total += 1
            far += (x - first[0]) ** 2 + (y - first[1]) ** 2 > radius_m**2
    return far / total


def test_the_budget_compares_the_maps_idleness_with_the_shadow_patrols() -> None:
    """An agent that has not moved: the shadow stays at the tour's start, so at tick n its
    land is n old but for the disc it sees (I_ref = n f, f worked out above). The map's
    own land never seen is n old (I_t = n), so the share of the priority is
    ((beta + delta) n f - n) / (delta n f), here chosen to be 1/2: the weights are those
    of half the knob."""
    t = Setup(GRID, priority=0.8, budget=True, idleness_budget=1.0)
    view = t.view([START], 20.0, 5.0)
    f = _unseen_share_by_hand(view.agents[0].radius_m)
    beta = 1.0 / f - RAMP / 2.0
    t = Setup(GRID, priority=0.8, budget=True, idleness_budget=beta)
    for tick in (1, 2, 3):
        t.set_tick(tick)
        t.observe([START], 20.0, 5.0)
        budget = t.planner.budget
        assert budget.idleness_s == pytest.approx(tick)  # nothing seen: every cell n old
        assert budget.reference_s == pytest.approx(tick * f)
        assert budget.share == pytest.approx(0.5)
        w, half = t.planner.weights, Weights.of(0.4, t.planner.options.horizon_weight)
        assert (w.epistemic, w.pragmatic, w.horizon) == pytest.approx(
            (half.epistemic, half.pragmatic, half.horizon)
        )
    # every cell seen at this tick: the map is fresher than the patrol's, the whole knob
    t.last_seen[:] = 3
    t.observe([START], 20.0, 5.0)
    assert t.planner.budget.idleness_s == 0.0 and t.planner.budget.share == 1.0
    assert t.planner.weights == Weights.of(0.8, t.planner.options.horizon_weight)


def test_the_shadow_keeps_the_fastest_speed_the_team_has_shown() -> None:
    """The agent flies 2 m a tick, then hovers: the shadow goes on at 2 m/s (a hovering
    team must not make the patrol slower and so its own budget larger)."""
    t = Setup(GRID, budget=True, idleness_budget=1.0)
    for tick, x in enumerate([60.0, 62.0, 64.0, 64.0, 64.0], start=1):
        t.set_tick(tick)
        t.observe([np.array([x, 30.0])], 20.0, 5.0)
    assert t.planner.budget.speed_m_s == pytest.approx(2.0)


def test_the_shadow_follows_the_tour_at_the_speed_shown() -> None:
    """The shadow starts at the tour's first vertex and, once the agent has flown 2 m a
    tick, moves 2 m a tick along the tour's first lane (toward its aim a waypoint step
    ahead, on the lane while the lane goes on)."""
    t = Setup(GRID, budget=True, idleness_budget=1.0)
    radius = t.view([START], 20.0, 5.0).agents[0].radius_m
    tour = lattice_tour((0.0, 120.0, 0.0, 60.0), PATROL_SPACING * radius)
    lane = (tour[1] - tour[0]) / np.hypot(*(tour[1] - tour[0]))
    for tick in range(1, 6):
        t.set_tick(tick)
        t.observe([START + np.array([2.0 * tick, 0.0])], 20.0, 5.0)
        moved = 2.0 * (tick - 1)  # no speed is shown before the second view
        assert t.planner.budget.shadow_xy[0] == pytest.approx(tour[0] + moved * lane)
    # at the first corner it cuts inside, as the patrol does: its aim is on the next lane
    # while it is within a step of the corner, so it leaves the tour there
    corner, after = tour[1], tour[2]
    turn = (after - corner) / np.hypot(*(after - corner))
    off = []
    for tick in range(6, int(np.hypot(*(corner - tour[0])) / 2.0) + 8):
        t.set_tick(tick)
        t.observe([START], 20.0, 5.0)
        rel = t.planner.budget.shadow_xy[0] - corner
        off.append(min(abs(rel @ turn), abs(rel @ lane)))  # distance from the two lanes
    assert max(off) > 1.0


class _WatchedPatrol(CyclicPatrolPlanner):
    """The cyclic patrol, with a budget watching its flight (the shadow beside the real)."""

    def reset(self, grid: Grid, n_agents: int, rng: np.random.Generator) -> None:
        super().reset(grid, n_agents, rng)
        self.watch = IdlenessBudget(1.0)
        self.flown: list[float] = []
        self.shadow: list[float] = []

    def plan(self, view: PlannerView) -> np.ndarray:
        self.watch.observe(view)
        self.flown.append(self.watch.idleness_s)
        self.shadow.append(self.watch.reference_s)
        return super().plan(view)


def test_the_shadows_idleness_is_the_cyclic_patrols_own() -> None:
    """The reference is the patrol: on the paper's mission flown by the cyclic patrol,
    the shadow's mean idleness is within 5 % of the one the patrol leaves (0.97 times)."""
    patrol = _WatchedPatrol()
    scenario = with_settings(load_scenario("paper"), {"output.figures": False})
    run_mission(scenario, planner=patrol)
    ratio = np.mean(patrol.shadow) / np.mean(patrol.flown)
    assert 0.95 <= ratio <= 1.05


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf"), True, "1"])
def test_bad_budgets_are_refused_and_false_is_none(bad) -> None:
    assert EfePlanner().budget is not None  # the default spends the knob within its budget
    assert EfePlanner(budget=False).budget is None
    with pytest.raises(ValueError, match=r"^idleness_budget: must be a finite number > 0"):
        EfePlanner(idleness_budget=bad)
    with pytest.raises(ValueError, match=r"^budget: must be true or false"):
        EfePlanner(budget=1)


def _fly(**options) -> dict:
    scenario = with_settings(
        load_scenario("quick"),
        {
            "planner.name": "efe",
            "output.figures": False,
            **{f"planner.options.{k}": v for k, v in options.items()},
        },
    )
    metrics = run_mission(scenario).metrics
    return {k: v for k, v in metrics.items() if k not in ("wall_time_s", "rtf")}


def test_a_budget_never_reached_or_always_exceeded_is_the_knob_or_coverage() -> None:
    """Seeded flights: a budget no idleness reaches flies as none (``budget = false``) at
    the same knob; one every idleness exceeds (from the first tick) as the knob at 0."""
    plain = _fly(priority=0.9, budget=False)
    assert _fly(priority=0.9, idleness_budget=1e9) == plain
    coverage = _fly(priority=0.0)
    assert _fly(priority=0.9, idleness_budget=1e-9) == coverage
    assert _fly(priority=0.0, budget=False) == coverage  # at 0 nothing to withhold
    assert coverage != plain  # the knob matters on this mission, so the two say something
