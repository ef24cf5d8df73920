"""efe's optional idleness budget: the priority spent on targets only while the map is as
fresh as a shadow of the cyclic patrol keeps it (:mod:`uavsim.planner.efe.budget`)."""

from __future__ import annotations

import numpy as np
import pytest
from test_efe import Setup

from uavsim.mission.loop import run_mission
from uavsim.models.grid import Grid
from uavsim.planner.efe import EfePlanner
from uavsim.planner.efe.budget import PATROL_SPACING, RAMP
from uavsim.planner.efe.lookahead import Weights
from uavsim.planner.patrol import lattice_tour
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


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf"), True, "1"])
def test_bad_budgets_are_refused_and_false_is_none(bad) -> None:
    assert EfePlanner().budget is not None  # the default spends the knob within 1.05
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
    assert coverage != plain  # the knob matters on this mission, so the two say something
