"""efe's optional habit: a prior over policies, ``-ln E(u) = eta |x_u - c| / s``, that
draws each agent along a patrol tour (:mod:`uavsim.planner.efe.habit`)."""

from __future__ import annotations

import numpy as np
import pytest
from test_efe import Setup

from uavsim.models.grid import Grid
from uavsim.planner.efe import EfePlanner
from uavsim.planner.efe.habit import PatrolHabit
from uavsim.planner.patrol import CyclicPatrolPlanner, PartitionPatrolPlanner

GRID = Grid(rows=60, cols=120, cell_m=1.0)
START = np.array([60.0, 30.0])


def _explored(t: Setup) -> None:
    """Every cell seen at the current tick and believed empty alike: no move is worth more
    information than another."""
    t.m_f[:] = 0.9
    t.set_tick(50)
    t.last_seen[:] = 50


@pytest.mark.parametrize(
    ("tour", "patrol"), [("partition", PartitionPatrolPlanner), ("cyclic", CyclicPatrolPlanner)]
)
def test_the_habit_waypoint_is_the_patrols_and_its_cost_is_eta_per_step(tour, patrol) -> None:
    """The habit's waypoint is the one the patrol itself would fly at that view; the cost
    of nadirs 0, 1 and 2 steps from it is 0, eta and 2 eta (worked by hand), 0 for a
    step of 0."""
    t = Setup(GRID, priority=0.7)
    view = t.view([START], 20.0, 5.0)
    habit = PatrolHabit(7.0, tour)
    habit.reset(GRID, 1, np.random.default_rng(0))
    habit.observe(view)
    reference = patrol()
    reference.reset(GRID, 1, np.random.default_rng(0))
    c = habit.waypoint(0)
    np.testing.assert_array_equal(c, reference.plan(view)[0])
    nadirs = c + np.array([[0.0, 0.0], [5.0, 0.0], [0.0, -10.0], [3.0, 4.0]])
    np.testing.assert_allclose(habit.cost(0, nadirs, 5.0), [0.0, 7.0, 14.0, 7.0], rtol=1e-15)
    np.testing.assert_array_equal(habit.cost(0, nadirs, 0.0), np.zeros(4))


def test_a_strong_habit_flies_the_move_nearest_the_tour() -> None:
    """On a map where every move is worth the same, a strong habit chooses the first move
    whose nadir is nearest the tour's waypoint, tick after tick."""
    t = Setup(GRID, depth=3, habit=1e3)
    _explored(t)
    position = START.copy()
    for _ in range(5):
        view = t.observe([position], 20.0, 5.0)
        c = t.planner.habit.waypoint(0)
        nadirs = GRID.clip_xy(position + t.planner.policies(5.0))
        nearest = nadirs[np.argmin(np.hypot(*(nadirs - c).T))]
        waypoint = t.planner.choose(view.agents[0])
        np.testing.assert_allclose(waypoint, nearest, atol=1e-9)
        position = waypoint


def test_a_target_beats_a_weak_habit_and_loses_to_a_strong_one() -> None:
    """A believed target one step west of the agent: with a weak habit the agent goes to
    it; with one far stronger than the target's value it follows the tour instead."""
    picks = {}
    for eta in (1e-3, 1e6):
        t = Setup(GRID, depth=1, priority=1.0, habit=eta)
        _explored(t)
        t.m_t[28:33, 38:43] = 0.6
        t.m_f[28:33, 38:43] = 0.0
        view = t.observe([START], 20.0, 20.0)
        picks[eta] = (t.planner.choose(view.agents[0]), t.planner.habit.waypoint(0))
    np.testing.assert_allclose(picks[1e-3][0], [40.0, 30.0], atol=1e-9)  # on the target
    waypoint, c = picks[1e6]
    assert np.hypot(*(waypoint - c)) < np.hypot(*(np.array([40.0, 30.0]) - c))


def test_no_habit_by_default_and_bad_habits_are_refused() -> None:
    assert EfePlanner().habit is None
    with pytest.raises(ValueError, match=r"^habit: must be >= 0"):
        EfePlanner(habit=-1.0)
    refused = r"^habit_tour: must be one of partition, cyclic, got 'spiral'$"
    with pytest.raises(ValueError, match=refused):
        EfePlanner(habit=1.0, habit_tour="spiral")
