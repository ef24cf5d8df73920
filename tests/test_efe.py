"""The expected-free-energy planner picks the policy of higher expected information gain."""

from __future__ import annotations

import math

import numpy as np
import pytest

from models.grid import Grid, Window
from models.sensor import SensorParams, observation_scores
from planner.aif import AgentObservation, PlannerParams
from planner.efe import EfePlanner, binary_entropy, information_gain, retention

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
    with pytest.raises(ValueError, match="step_fractions"):
        EfePlanner(grid, 1, step_fractions=(1.0, 1.5))
    with pytest.raises(ValueError, match="step_fractions"):
        EfePlanner(grid, 1, step_fractions=())
    with pytest.raises(ValueError, match="step_fractions"):
        EfePlanner(grid, 1, step_fractions=(0.5, 0.5))
    with pytest.raises(ValueError, match="memory_ticks"):
        EfePlanner(grid, 1, memory_ticks=0.0)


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


def test_retention_by_hand() -> None:
    assert retention(0, 100.0) == pytest.approx(1.0)
    assert retention(100, 100.0) == pytest.approx(math.exp(-1.0))
    assert retention(np.array([1, 50]), 10.0) == pytest.approx(np.exp([-0.1, -5.0]))
    assert retention(10_000, math.inf) == pytest.approx(1.0)  # forgetting off


def test_efe_policies_are_headings_at_each_fraction_and_a_hover() -> None:
    grid = Grid(rows=20, cols=20, cell_m=1.0)
    planner = EfePlanner(grid, 1, n_headings=4)  # default fractions 1, 1/2, 1/4, 0
    u = planner.policies(8.0)
    assert u.shape == (13, 2)
    np.testing.assert_allclose(u[:4], 8.0 * planner.headings, atol=1e-12)
    np.testing.assert_allclose(u[4:8], 4.0 * planner.headings, atol=1e-12)
    np.testing.assert_allclose(u[8:12], 2.0 * planner.headings, atol=1e-12)
    np.testing.assert_allclose(u[12], [0.0, 0.0])
    assert planner.memory_for(10.0) == pytest.approx(10.0)  # T = r / cell_m
    assert EfePlanner(grid, 1, memory_ticks=7.0).memory_for(10.0) == 7.0


def test_efe_discounts_old_evidence_by_hand() -> None:
    """Hover on a uniform map: the footprint's gain is that of p = (1 - alpha m_f) / 2."""
    grid = Grid(rows=41, cols=41, cell_m=1.0)
    r, memory, m_f = 4.0, 5.0, 0.8
    planner = EfePlanner(
        grid, 1, n_headings=4, lattice_fraction=0.25, step_fractions=(0.0,), memory_ticks=memory
    )
    planner.m_f[:] = m_f
    planner.tick_count = 9
    planner.last_seen[:] = 7  # the next observation is at tick 10: 3 ticks old
    pos = np.array([20.5, 20.5])  # a cell centre, so the samples are the cells of the disc
    _, epistemic, _ = planner.expected_free_energy(pos, r, 1.0)
    hb = lambda x: 0.0 if x in (0.0, 1.0) else -x * math.log(x) - (1 - x) * math.log(1 - x)  # noqa: E731

    def by_hand(p: float) -> float:
        total = 0.0
        for di in range(-4, 5):
            for dj in range(-4, 5):
                d2 = di * di + dj * dj
                if d2 <= r * r:
                    w = math.exp(-d2 / (2 * r * r))
                    total += hb(p * w) - p * hb(w)
        return total

    assert epistemic.shape == (1,)
    p = 0.5 * (1.0 - math.exp(-3.0 / memory) * m_f)  # alpha = exp(-3 / 5)
    assert epistemic[0] == pytest.approx(by_hand(p), rel=1e-12)
    # without forgetting the same cells hold only what m_f leaves uncertain
    keep = EfePlanner(grid, 1, lattice_fraction=0.25, step_fractions=(0.0,), memory_ticks=math.inf)
    keep.m_f[:] = m_f
    keep.tick_count, keep.last_seen[:] = 9, 7
    _, forever, _ = keep.expected_free_energy(pos, r, 1.0)
    assert forever[0] == pytest.approx(by_hand(0.5 * (1.0 - m_f)), rel=1e-12)
    assert forever[0] < epistemic[0]


def test_efe_values_a_stale_cell_more_than_a_fresh_one() -> None:
    grid = Grid(rows=60, cols=60, cell_m=1.0)
    planner = EfePlanner(grid, 1, PlannerParams(step_m=5.0), n_headings=8, memory_ticks=20.0)
    planner.m_f[:] = 0.95  # seen well everywhere ...
    planner.tick_count = 100
    planner.last_seen[:] = 100  # ... at the last tick ...
    planner.last_seen[:, :25] = 40  # ... except the west, last seen 61 ticks ago
    pos = np.array([30.0, 30.0])
    _, epistemic, _ = planner.expected_free_energy(pos, 10.0, 5.0)
    assert epistemic[4] > epistemic[0]  # west (heading 4) beats east (heading 0)
    np.testing.assert_allclose(choose(planner, pos, 10.0), [25.0, 30.0], atol=1e-9)
    # with evidence kept for ever, old and new look the same: no preference
    keep = EfePlanner(grid, 1, PlannerParams(step_m=5.0), n_headings=8, memory_ticks=math.inf)
    keep.m_f[:], keep.tick_count, keep.last_seen[:] = planner.m_f, 100, planner.last_seen
    _, same, _ = keep.expected_free_energy(pos, 10.0, 5.0)
    assert same[4] == pytest.approx(same[0], rel=1e-12)


def test_efe_hovers_over_the_land_it_alone_has_not_seen_for_long() -> None:
    grid = Grid(rows=80, cols=80, cell_m=1.0)
    planner = EfePlanner(grid, 1, PlannerParams(step_m=8.0), n_headings=8, memory_ticks=20.0)
    planner.m_f[:] = 0.95
    planner.tick_count = 100
    planner.last_seen[:] = 100  # fresh all around ...
    pos = np.array([40.5, 40.5])
    planner.last_seen[grid.disc_mask(pos, 10.0, Window(0, 80, 0, 80))] = 50  # ... stale below
    planner.set_heading(0, np.array([1.0, 0.0]))
    g, _, _ = planner.expected_free_energy(pos, 10.0, 8.0)
    assert int(np.argmin(g)) == len(g) - 1  # the hover policy
    np.testing.assert_allclose(choose(planner, pos, 10.0), pos, atol=1e-9)
    np.testing.assert_allclose(planner.heading_of(0), [1.0, 0.0])  # heading kept


def test_efe_team_hovers_where_it_covers_the_land() -> None:
    """Two agents that split a strip between them: moving only overlaps the team-mate."""
    grid = Grid(rows=20, cols=40, cell_m=1.0)
    params = PlannerParams(step_m=8.0)
    planner = EfePlanner(grid, 2, params, n_headings=8, memory_ticks=20.0)
    planner.m_f[:] = 0.95
    planner.tick_count = 100
    planner.last_seen[:] = 100  # the team saw all of it at the last tick
    a, b = np.array([10.0, 10.0]), np.array([30.0, 10.0])
    g, _, _ = planner.expected_free_energy(a, 14.2, 8.0, b[None, :])
    assert int(np.argmin(g)) == len(g) - 1  # hover
    # alone, it would move east, away from the map's edge, into the team-mate's land
    alone, _, _ = planner.expected_free_energy(a, 14.2, 8.0)
    assert int(np.argmin(alone)) == 0


def test_efe_notes_when_cells_were_last_seen() -> None:
    grid = Grid(rows=60, cols=60, cell_m=1.0)
    planner = EfePlanner(grid, 1, PlannerParams(step_m=5.0))
    pos = np.array([20.0, 20.0])
    sw = observation_scores(grid, SENSOR, pos, 10.0)
    planner.tick([AgentObservation(pos, sw)])
    seen = np.zeros(grid.shape, dtype=bool)
    seen[sw.window.slices] = sw.observed
    assert np.all(planner.last_seen[seen] == 1) and np.all(planner.last_seen[~seen] == 0)
    pos2 = np.array([40.0, 40.0])
    planner.tick([AgentObservation(pos2, observation_scores(grid, SENSOR, pos2, 10.0))])
    assert np.all(planner.last_seen[seen & (planner.last_seen != 2)] == 1)
    assert planner.last_seen[40, 40] == 2 and planner.last_seen[20, 20] == 1


def test_efe_clearance_of_hover_is_the_distance_to_the_others() -> None:
    grid = Grid(rows=80, cols=80, cell_m=1.0)
    planner = EfePlanner(grid, 2, PlannerParams(step_m=10.0), n_headings=8)
    a, b = np.array([40.0, 40.0]), np.array([43.0, 44.0])
    obs = [AgentObservation(p, observation_scores(grid, SENSOR, p, 10.0)) for p in (a, b)]
    planner.tick(obs)
    assert planner.clearance(0, a, 10.0)[-1] == pytest.approx(5.0)
