"""The expected-free-energy planner picks the heading of higher expected information gain."""

from __future__ import annotations

import math

import numpy as np
import pytest

from models.grid import Grid
from models.sensor import SensorParams, observation_scores
from planner.aif import AgentObservation, PlannerParams
from planner.efe import EfePlanner, binary_entropy, information_gain

SENSOR = SensorParams()


def test_information_gain_by_hand() -> None:
    assert information_gain(0.5, 1.0) == pytest.approx(math.log(2.0))  # outcome reveals it
    assert information_gain(0.0, 0.7) == pytest.approx(0.0)  # known empty
    assert information_gain(0.5, 0.0) == pytest.approx(0.0)  # blind
    p, w = 0.3, 0.6
    hb = lambda x: -x * math.log(x) - (1 - x) * math.log(1 - x)  # noqa: E731
    assert information_gain(p, w) == pytest.approx(hb(p * w) - p * hb(w))
    assert binary_entropy(np.array([0.0, 1.0])).tolist() == [0.0, 0.0]


def choose(planner: EfePlanner, pos: np.ndarray, altitude: float) -> np.ndarray:
    sw = observation_scores(planner.grid, SENSOR, pos, altitude)
    wp, _ = planner.select_waypoint(
        0, AgentObservation(pos, sw), pos, np.full(2, np.nan), math.inf
    )
    return wp


def test_efe_heads_for_the_unexplored_side() -> None:
    grid = Grid(rows=60, cols=60, cell_m=1.0)
    planner = EfePlanner(grid, 1, PlannerParams(step_m=5.0), n_headings=8)
    planner.m_f[:] = 0.9  # well observed: p = 0.05, little to learn ...
    planner.m_f[:, 36:] = 0.0  # ... except the vacuous east (p = 0.5)
    pos = np.array([30.0, 30.0])
    g, epistemic, pragmatic = planner.expected_free_energy(pos, 10.0, 5.0)
    assert epistemic[0] > epistemic[4]  # east (heading 0) beats west (heading 4)
    assert np.all(pragmatic == 0.0)
    assert int(np.argmin(g)) == 0
    np.testing.assert_allclose(choose(planner, pos, 10.0), [35.0, 30.0], atol=1e-9)


def test_efe_prefers_seeing_a_confirmed_target() -> None:
    grid = Grid(rows=60, cols=60, cell_m=1.0)
    planner = EfePlanner(grid, 1, PlannerParams(step_m=5.0), n_headings=4, target_preference=5.0)
    planner.m_f[:] = 0.5
    planner.m_f[44:47, 29:32] = 0.0
    planner.m_t[44:47, 29:32] = 0.9  # a target 15 m north (heading 1 of 4)
    pos = np.array([30.5, 30.5])
    _, _, pragmatic = planner.expected_free_energy(pos, 10.0, 5.0)
    assert pragmatic[1] > 0 and pragmatic[3] == 0.0
    np.testing.assert_allclose(choose(planner, pos, 10.0), [30.5, 35.5], atol=1e-9)
    # without the preference, the target's cells are merely a little more uncertain
    indifferent = EfePlanner(grid, 1, PlannerParams(step_m=5.0), n_headings=4)
    indifferent.m_f[:] = planner.m_f
    indifferent.m_t[:] = planner.m_t
    indifferent.target_preference = 0.0
    _, _, none = indifferent.expected_free_energy(pos, 10.0, 5.0)
    assert np.all(none == 0.0)


def test_efe_keeps_its_heading_on_ties() -> None:
    grid = Grid(rows=80, cols=80, cell_m=1.0)
    planner = EfePlanner(grid, 1, PlannerParams(step_m=5.0), n_headings=8)
    pos = np.array([40.0, 40.0])  # vacuous map: every heading is as good
    planner.set_heading(0, np.array([0.0, -1.0]))
    np.testing.assert_allclose(choose(planner, pos, 10.0), [40.0, 35.0], atol=1e-9)


def test_efe_validates_its_options() -> None:
    grid = Grid(rows=10, cols=10, cell_m=1.0)
    with pytest.raises(ValueError, match="n_headings"):
        EfePlanner(grid, 1, n_headings=1)
    with pytest.raises(ValueError, match="target_preference"):
        EfePlanner(grid, 1, target_preference=-1.0)


def test_efe_does_not_fly_through_another_agent() -> None:
    grid = Grid(rows=80, cols=80, cell_m=1.0)
    params = PlannerParams(step_m=10.0, min_separation_m=5.0)
    planner = EfePlanner(grid, 2, params, n_headings=8)
    a, b = np.array([40.0, 40.0]), np.array([46.0, 40.0])
    obs = [AgentObservation(p, observation_scores(grid, SENSOR, p, 10.0)) for p in (a, b)]
    planner.tick(obs)  # notes both positions
    planner.m_f[:] = 0.9
    planner.m_f[:, 47:] = 0.0  # the east is the place to learn, but agent 1 is in the way
    clear = planner.clearance(0, a, 10.0)
    assert clear[0] == pytest.approx(0.0) and clear[4] == pytest.approx(6.0)
    assert clear[1] == pytest.approx(6.0 / math.sqrt(2.0))
    wp, _ = planner.select_waypoint(0, obs[0], a, np.full(2, np.nan), math.inf)
    # east and the diagonals east pass within 5 m of agent 1; north and south are the
    # best of the rest (their footprints reach the east the most), north first on ties
    np.testing.assert_allclose(wp, [40.0, 50.0], atol=1e-9)
    # alone, it goes due east
    alone = EfePlanner(grid, 1, params, n_headings=8)
    alone.m_f[:] = planner.m_f
    np.testing.assert_allclose(choose(alone, a, 10.0), [50.0, 40.0], atol=1e-9)


def test_efe_team_term_values_what_team_mates_will_not_see() -> None:
    grid = Grid(rows=80, cols=80, cell_m=1.0)
    planner = EfePlanner(grid, 2, PlannerParams(step_m=5.0), n_headings=8)
    pos = np.array([40.0, 40.0])  # vacuous map: alone, every heading is as good
    _, alone, _ = planner.expected_free_energy(pos, 10.0, 5.0)
    np.testing.assert_allclose(alone, alone[0], rtol=0.02)  # up to the cell lattice
    _, team, _ = planner.expected_free_energy(pos, 10.0, 5.0, np.array([[52.0, 40.0]]))
    assert team[4] > team[0]  # west, away from the team-mate, is worth more
    assert np.all(team <= alone + 1e-9)  # shared land is worth at most as much
    assert team[4] == pytest.approx(alone[4], rel=0.05)
