"""The efe planner's team horizon: plans of several moves, scored on the predicted belief,
given the plans the team-mates committed; and its one priority knob.

The hand-worked case: cells of 1 m and a sensor radius of half a cell, so that a footprint
is one lattice sample at its nadir with detection probability ``w = 1``; with evidence
kept for ever (``alpha = 1``) and no target belief (``m_t = 0``) a cell's information gain
is ``H_b(p)``, ``p = (1 - m_f) / 2``, and a look at a cell an earlier look resolved is worth
nothing. Four headings (east, north, west, south), full steps of one cell.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_efe import Setup

from uavsim.models.grid import Grid
from uavsim.planner.efe import EfePlanner
from uavsim.planner.efe.lookahead import Weights, branch_moves_compiled, branch_moves_numpy


def h_b(p: float) -> float:
    """Binary entropy [nats], written out."""
    return -p * math.log(p) - (1.0 - p) * math.log(1.0 - p)


#: m_f of the cells of row 1 (columns 0-4); every other cell 0.98
ROW = (0.98, 0.6, 0.98, 0.9, 0.0)
ALTITUDE = 0.5  # radius 0.5 m: one sample per footprint
OPTIONS = dict(
    n_headings=4,
    step_fractions=(1.0,),
    lookahead_headings=4,
    forgetting=False,
    horizon_weight=0.0,
    target_preference=0.0,
    lattice_fraction=1.0,
    beam=16,
    priority=0.5,  # the unweighted sum: the values below are worked at weight 1
)


def _setup(n_agents: int, depth: int) -> Setup:
    t = Setup(Grid(rows=3, cols=5, cell_m=1.0), n_agents=n_agents, depth=depth, **OPTIONS)
    t.m_f[:] = 0.98
    t.m_f[1, :] = ROW
    t.set_tick(10)
    t.last_seen[:] = 5
    return t


def _centre(i: int, j: int) -> np.ndarray:
    return np.array([j + 0.5, i + 0.5])


def test_the_hand_worked_values_of_the_cells() -> None:
    t = _setup(1, 1)
    t.observe([_centre(1, 2)], ALTITUDE, 1.0)
    _, epistemic, _ = t.planner.expected_free_energy(_centre(1, 2), ALTITUDE, 1.0)
    # east (1, 3), north (2, 2), west (1, 1), south (0, 2)
    expected = [h_b(0.05), h_b(0.01), h_b(0.2), h_b(0.01)]
    np.testing.assert_allclose(epistemic, expected, rtol=1e-9)


def test_the_best_two_step_plan_differs_from_the_best_one_step_plan() -> None:
    """One step: west (H_b(0.2) = 0.500) beats east (H_b(0.05) = 0.199). Two steps: east
    then east (0.199 + H_b(0.5) = 0.892) beats west then anything (0.500 + H_b(0.01)
    = 0.556: every cell around (1, 1) has p = 0.01, the agent's own cell included)."""
    one = _setup(1, 1)
    one.observe([_centre(1, 2)], ALTITUDE, 1.0)
    np.testing.assert_allclose(
        one.planner.choose(one.view([_centre(1, 2)], ALTITUDE, 1.0).agents[0]), _centre(1, 1)
    )
    two = _setup(1, 2)
    view = two.observe([_centre(1, 2)], ALTITUDE, 1.0)
    np.testing.assert_allclose(two.planner.choose(view.agents[0]), _centre(1, 3))
    plan = two.planner.plan_of(0)
    np.testing.assert_allclose(plan, [_centre(1, 3), _centre(1, 4)])
    # the plan's value, worked by hand: the mean of its two steps' (weights 1/2, 1/2)
    g, _, _ = two.planner.expected_free_energy(_centre(1, 2), ALTITUDE, 1.0)
    assert -g[0] == pytest.approx(h_b(0.05), rel=1e-9)  # the first step alone


def test_a_team_mates_committed_plan_takes_the_ground_it_will_see() -> None:
    """Agent 0 at (2, 4) plans first: south to (1, 4), the cell of p = 1/2. Agent 1 at
    (1, 2) then finds east-east worth H_b(0.05) + 0 (agent 0 will have looked at (1, 4))
    and goes west (H_b(0.2) + H_b(0.01))."""
    t = _setup(2, 2)
    view = t.observe([_centre(2, 4), _centre(1, 2)], ALTITUDE, 1.0)
    waypoints = t.planner.plan(view)
    np.testing.assert_allclose(waypoints[0], _centre(1, 4))
    np.testing.assert_allclose(waypoints[1], _centre(1, 1))
    alone = _setup(1, 2)
    view = alone.observe([_centre(1, 2)], ALTITUDE, 1.0)
    np.testing.assert_allclose(alone.planner.plan(view)[0], _centre(1, 3))


def test_team_mates_never_both_aim_within_the_minimum_separation() -> None:
    """Five agents 16 m apart on a vacuous map, with a 15 m separation and 10 m steps (each
    could aim where a team-mate aims): the nadirs they aim for (their plans' first steps)
    keep 15 m apart at every tick."""
    grid = Grid(rows=120, cols=120, cell_m=1.0)
    t = Setup(grid, n_agents=5, depth=3, n_headings=8)
    positions = np.array([[44.0, 60.0], [60.0, 60.0], [76.0, 60.0], [52.0, 74.0], [68.0, 74.0]])
    for tick in range(1, 15):
        t.set_tick(tick)
        view = t.observe(list(positions), 20.0, 10.0, min_separation_m=15.0)
        waypoints = t.planner.plan(view)
        aims = np.array([t.planner.plan_of(k)[0] for k in range(5)])
        gaps = np.hypot(*(aims[:, None, :] - aims[None, :, :]).transpose(2, 0, 1))
        assert gaps[np.triu_indices(5, 1)].min() >= 15.0 - 1e-9
        positions = positions + 0.3 * (waypoints - positions)


def test_the_priority_knob_weights_coverage_against_targets() -> None:
    assert Weights.of(0.5, 0.5) == Weights(1.0, 1.0, 0.5)  # the unweighted sum
    assert Weights.of(0.0, 0.5) == Weights(2.0, 0.0, 1.0)  # coverage alone
    assert Weights.of(1.0, 0.5) == Weights(0.0, 2.0, 0.0)  # targets alone
    with pytest.raises(ValueError, match=r"^priority: must be in \[0, 1\]"):
        EfePlanner(priority=1.5)


@pytest.mark.parametrize("depth", [1, 3])
def test_the_knob_at_0_and_1_behaves_as_documented(depth: int) -> None:
    """A believed target one step west, unexplored land one step east: at 0 (coverage
    alone) the agent goes east for the information, at 1 (targets alone) west to the
    target; a target alone at 1 with nothing believed: every move is worth the same and
    the agent keeps its heading."""
    grid = Grid(rows=60, cols=120, cell_m=1.0)
    picks = {}
    for priority in (0.0, 1.0):
        t = Setup(grid, depth=depth, n_headings=8, priority=priority, horizon_weight=0.0)
        t.m_f[:] = 0.9
        t.m_f[:, 75:] = 0.0  # unexplored east
        t.m_t[28:33, 38:43] = 0.6  # a believed target west
        t.m_f[28:33, 38:43] = 0.0
        t.set_tick(50)
        t.last_seen[:, :75] = 50
        view = t.observe([np.array([60.0, 30.0])], 20.0, 20.0)
        picks[priority] = t.planner.choose(view.agents[0])
    assert picks[0.0][0] > 60.0  # east
    np.testing.assert_allclose(picks[1.0], [40.0, 30.0], atol=1e-9)  # west, on the target
    t = Setup(grid, depth=depth, n_headings=8, priority=1.0)
    t.planner.set_heading(0, np.array([0.0, 1.0]))
    view = t.observe([np.array([60.0, 30.0])], 20.0, 5.0)
    np.testing.assert_allclose(t.planner.choose(view.agents[0]), [60.0, 35.0], atol=1e-9)


def test_depth_1_is_the_one_step_rule() -> None:
    """With depth 1 the plan is the first move: the waypoint of least one-step G."""
    t = _setup(1, 1)
    view = t.observe([_centre(1, 2)], ALTITUDE, 1.0)
    g, _, _ = t.planner.expected_free_energy(_centre(1, 2), ALTITUDE, 1.0)
    waypoint = t.planner.choose(view.agents[0])
    np.testing.assert_allclose(waypoint, _centre(1, 2) + t.planner.policies(1.0)[np.argmin(g)])
    assert len(t.planner.plan_of(0)) == 1


def _same_branch_moves(grid: Grid, *args: object) -> tuple:
    """:func:`branch_moves_compiled` and :func:`branch_moves_numpy` of ``args`` agree
    exactly (an empty window may have other bounds); the numpy answer."""
    fast = branch_moves_compiled(grid, *args)  # type: ignore[arg-type]
    slow = branch_moves_numpy(grid, *args)  # type: ignore[arg-type]
    assert fast[1] == slow[1] or (fast[1].is_empty and slow[1].is_empty)
    for a, b in zip((fast[0], *fast[2:]), (slow[0], *slow[2:]), strict=True):
        np.testing.assert_array_equal(a, b)
    return slow


def test_compiled_branch_moves_equal_the_numpy_ones() -> None:
    """The compiled bookkeeping of a depth (moved nadirs, one window, the looks within
    reach) equals the numpy statement exactly: branches inside, on the edges and off the
    map (an empty window), with and without team-mates."""
    rng = np.random.default_rng(3)
    grid = Grid(rows=60, cols=90, cell_m=2.0)
    moves = 12.0 * np.column_stack(
        [np.cos(np.arange(8) * np.pi / 4), np.sin(np.arange(8) * np.pi / 4)]
    )
    cases = 0
    for _ in range(40):
        n_b = int(rng.integers(1, 7))
        here = rng.uniform(-30.0, [grid.width_m + 30.0, grid.height_m + 30.0], (n_b, 2))
        if rng.random() < 0.2:  # every branch far off the map: no window
            here = here + np.array([grid.width_m + 500.0, 0.0])
        team = rng.uniform(0.0, [grid.width_m, grid.height_m], (int(rng.integers(0, 9)), 2))
        team_now = team[: len(team) // 2]
        radius = float(rng.uniform(3.0, 25.0))
        reach = float(np.max(np.hypot(*moves.T)))
        slow = _same_branch_moves(grid, here, moves, radius, reach, team, team_now)
        cases += int(not slow[1].is_empty) + int(0 < len(slow[2]) < len(team))
    assert cases > 20  # windows found and looks filtered, not only the trivial answers


@pytest.mark.parametrize(
    "grid",
    [Grid(rows=1, cols=40, cell_m=1.0), Grid(rows=30, cols=1, cell_m=2.5), Grid(20, 30, 1)],
)
def test_compiled_branch_moves_equal_the_numpy_ones_at_the_edges(grid: Grid) -> None:
    """One-row and one-column maps, an integer cell size, no branch, no move, a NaN end
    (no window, NaN nadirs), read-only team-mates: the same answers either way."""
    rng = np.random.default_rng(4)
    size = np.array([grid.width_m, grid.height_m])
    team = rng.uniform(0.0, 1.0, (5, 2)) * size
    team.flags.writeable = False
    moves = np.array([[3.0, 0.0], [0.0, -3.0], [0.0, 0.0]])
    heres = [
        rng.uniform(-2.0, 1.0, (4, 2)) * size,
        np.zeros((0, 2)),
        np.array([[np.nan, 1.0], [0.5, 0.5]]),
        np.array([[np.nan, np.nan]]),
    ]
    for here in heres:
        for mv in (moves, np.zeros((0, 2))):
            _same_branch_moves(grid, here, mv, 2.0, 3.0, team, team[:2])
