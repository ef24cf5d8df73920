"""The expected-free-energy planner picks the policy of higher expected information gain."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uavsim.models.grid import Grid, Window
from uavsim.models.sensor import SensorParams, observation_scores
from uavsim.planner.efe import EfePlanner, binary_entropy, information_gain, retention
from uavsim.planner.evidence_map import EvidenceMap
from uavsim.planner.protocol import AgentView, PlannerView

SENSOR = SensorParams()


class Setup:
    """An efe planner on a hand-made evidence map (white-box: the tests write the
    map's masses and last-seen ticks), at 1 tick per second so that ``memory_s`` is in
    ticks. The one-step rule (``depth = 1``) unless a test asks for a plan's depth: these
    tests state what the first move's terms do; tests/test_efe_lookahead.py the plans."""

    def __init__(self, grid: Grid, n_agents: int = 1, **options) -> None:
        self.grid = grid
        self.map = EvidenceMap(grid)
        # the terms' own weights: no idleness budget unless a test asks for one
        self.planner = EfePlanner(**{"depth": 1, "budget": False, **options})
        self.planner.reset(grid, n_agents, np.random.default_rng(0))

    # the map swaps its buffers at every update: always read the current ones
    @property
    def m_t(self) -> np.ndarray:
        return self.map._m_t

    @property
    def m_f(self) -> np.ndarray:
        return self.map._m_f

    @property
    def last_seen(self) -> np.ndarray:
        return self.map._last_seen

    def set_tick(self, tick: int) -> None:
        self.map.tick = tick

    def view(
        self, positions, altitude: float, step_m: float, min_separation_m: float = 0.0
    ) -> PlannerView:
        agents = tuple(
            AgentView(
                index=k,
                position_xy=np.asarray(p, dtype=float),
                altitude_m=altitude,
                scores=observation_scores(self.grid, SENSOR, p, altitude),
                argmin_xy=np.full(2, np.nan),
                argmin_f=math.inf,
                step_m=step_m,
            )
            for k, p in enumerate(positions)
        )
        return PlannerView(
            self.map.view(),
            agents,
            tick=self.map.tick,
            time_s=float(self.map.tick),
            dt_s=1.0,
            rate_hz=1.0,
            min_separation_m=min_separation_m,
        )

    def observe(self, positions, altitude: float, step_m: float, **kw) -> PlannerView:
        view = self.view(positions, altitude, step_m, **kw)
        self.planner.observe(view)
        return view

    def choose(self, pos, altitude: float, step_m: float, **kw) -> np.ndarray:
        view = self.observe([pos], altitude, step_m, **kw)
        return self.planner.choose(view.agents[0])


def test_information_gain_by_hand() -> None:
    assert information_gain(0.5, 1.0) == pytest.approx(math.log(2.0))  # outcome reveals it
    assert information_gain(0.0, 0.7) == pytest.approx(0.0)  # known empty
    assert information_gain(0.5, 0.0) == pytest.approx(0.0)  # blind
    p, w = 0.3, 0.6
    hb = lambda x: -x * math.log(x) - (1 - x) * math.log(1 - x)  # noqa: E731
    assert information_gain(p, w) == pytest.approx(hb(p * w) - p * hb(w))
    assert binary_entropy(np.array([0.0, 1.0])).tolist() == [0.0, 0.0]


def test_efe_heads_for_the_unexplored_side() -> None:
    t = Setup(Grid(rows=60, cols=60, cell_m=1.0), n_headings=8)
    t.m_f[:] = 0.9  # well observed: p = 0.05, little to learn ...
    t.m_f[:, 36:] = 0.0  # ... except the vacuous east (p = 0.5)
    pos = np.array([30.0, 30.0])
    t.observe([pos], 10.0, 5.0)
    g, epistemic, pragmatic = t.planner.expected_free_energy(pos, 10.0, 5.0)
    assert epistemic[0] > epistemic[4]  # east (heading 0) beats west (heading 4)
    assert np.all(pragmatic == 0.0)
    assert int(np.argmin(g)) == 0
    np.testing.assert_allclose(t.choose(pos, 10.0, 5.0), [35.0, 30.0], atol=1e-9)


def test_efe_prefers_seeing_a_confirmed_target() -> None:
    grid = Grid(rows=60, cols=60, cell_m=1.0)
    t = Setup(grid, n_headings=4, target_preference=5.0)
    t.m_f[:] = 0.5
    t.m_f[44:47, 29:32] = 0.0
    t.m_t[44:47, 29:32] = 0.9  # a target 15 m north (heading 1 of 4)
    pos = np.array([30.5, 30.5])
    t.observe([pos], 10.0, 5.0)
    _, _, pragmatic = t.planner.expected_free_energy(pos, 10.0, 5.0)
    assert pragmatic[1] > 0 and pragmatic[3] == 0.0
    np.testing.assert_allclose(t.choose(pos, 10.0, 5.0), [30.5, 35.5], atol=1e-9)
    # without the preference, the target's cells are merely a little more uncertain
    indifferent = Setup(grid, n_headings=4, target_preference=0.0)
    indifferent.m_f[:] = t.m_f
    indifferent.m_t[:] = t.m_t
    indifferent.observe([pos], 10.0, 5.0)
    _, _, none = indifferent.planner.expected_free_energy(pos, 10.0, 5.0)
    assert np.all(none == 0.0)


def test_efe_keeps_its_heading_on_ties() -> None:
    t = Setup(Grid(rows=80, cols=80, cell_m=1.0), n_headings=8, horizon_weight=0.0)
    pos = np.array([40.0, 40.0])  # vacuous map: every heading is as good (one step)
    t.planner.set_heading(0, np.array([0.0, -1.0]))
    np.testing.assert_allclose(t.choose(pos, 10.0, 5.0), [40.0, 35.0], atol=1e-9)


def test_efe_validates_its_options() -> None:
    with pytest.raises(ValueError, match=r"^n_headings"):
        EfePlanner(n_headings=1)
    with pytest.raises(ValueError, match=r"^target_preference"):
        EfePlanner(target_preference=-1.0)
    with pytest.raises(ValueError, match=r"^step_fractions"):
        EfePlanner(step_fractions=(1.0, 1.5))
    with pytest.raises(ValueError, match=r"^step_fractions"):
        EfePlanner(step_fractions=())
    with pytest.raises(ValueError, match=r"^step_fractions"):
        EfePlanner(step_fractions=(0.5, 0.5))
    with pytest.raises(ValueError, match=r"^memory_s"):
        EfePlanner(memory_s=0.0)
    with pytest.raises(ValueError, match=r"^memory_s: has no effect"):
        EfePlanner(memory_s=5.0, forgetting=False)
    with pytest.raises(ValueError, match=r"^horizon_weight"):
        EfePlanner(horizon_weight=-0.1)
    with pytest.raises(ValueError, match=r"^horizon_fraction"):
        EfePlanner(horizon_fraction=0.0)
    with pytest.raises(ValueError, match=r"^horizon_memory_s"):
        EfePlanner(horizon_memory_s=0.0)
    with pytest.raises(TypeError):
        EfePlanner(headings=8)


def test_efe_horizon_pulls_toward_stale_land_beyond_the_next_footprint() -> None:
    """Land seen at the last tick all around, land never seen far to the east: the
    one-step rule cannot tell the headings apart (beyond its reach), the horizon term
    turns the agent east; it is the best goal's staleness, discounted by distance."""
    grid = Grid(rows=40, cols=200, cell_m=1.0)
    for weight, east in ((0.0, False), (0.5, True)):
        t = Setup(grid, n_headings=8, memory_s=20.0, horizon_weight=weight)
        t.set_tick(100)
        t.m_f[:] = 0.5
        t.last_seen[:] = 100
        t.last_seen[:, 80:] = 0  # never seen, beyond the one-step reach (r + step = 15 m)
        t.m_f[:, 80:] = 0.0
        pos = np.array([40.0, 20.0])
        t.observe([pos], 10.0, 5.0)
        g, _, _ = t.planner.expected_free_energy(pos, 10.0, 5.0)
        k = int(np.argmin(g))
        if east:
            np.testing.assert_allclose(t.planner.policies(5.0)[k], [5.0, 0.0], atol=1e-9)
            future = t.planner.future_value(
                grid.clip_xy(pos + t.planner.policies(5.0)), 10.0, pos, 101
            )
            assert future[0] > future[4]  # east beats west
        else:
            # one step: east and west are the same (the map is the same within reach)
            assert g[0] == pytest.approx(g[4])


def test_efe_horizon_density_values_a_corner_footprint_as_a_whole_one() -> None:
    """A map never seen (staleness 1 everywhere), radius 10 m in 1 m cells: the goal
    lattice's stride is round(2.5) = 2 cells and the disc's reach 10 // 2 = 5 samples,
    so a whole footprint holds the 81 offsets with di^2 + dj^2 <= 25, worth 81 * 2^2 = 324
    sample-cells. A goal at the map's corner sees the quarter of them with di, dj >= 0:
    6 + 5 + 5 + 5 + 4 + 1 = 26 (104). Summed, the corner is worth 104; by density
    (``horizon_density``), 324 like every goal."""
    from uavsim.planner.efe.horizon import value_field

    grid = Grid(rows=40, cols=40, cell_m=1.0)
    for density, corner in ((False, 104.0), (True, 324.0)):
        t = Setup(grid, occlusion=False, horizon_density=density)
        t.set_tick(50)
        t.observe([np.array([20.0, 20.0])], 10.0, 5.0)
        goals, value = value_field(t.planner._context(), 10.0, 51)
        np.testing.assert_allclose(goals[0], [1.5, 1.5])  # the first sample: cell (1, 1)
        assert value[0] == pytest.approx(corner)
        assert value.max() == pytest.approx(324.0)  # a goal whose disc is on the map
        if density:
            np.testing.assert_allclose(value, 324.0)


def test_efe_does_not_fly_through_another_agent() -> None:
    grid = Grid(rows=80, cols=80, cell_m=1.0)
    t = Setup(grid, 2, n_headings=8, horizon_weight=0.0)  # the one-step rule
    a, b = np.array([40.0, 40.0]), np.array([46.0, 40.0])
    t.map.update([observation_scores(grid, SENSOR, p, 10.0) for p in (a, b)])
    t.m_f[:] = 0.9
    t.m_f[:, 47:] = 0.0  # the east is the place to learn, but agent 1 is in the way
    view = t.observe([a, b], 10.0, 10.0, min_separation_m=5.0)  # notes both positions
    clear = t.planner.clearance(0, a, 10.0)
    assert clear[0] == pytest.approx(0.0) and clear[4] == pytest.approx(6.0)
    assert clear[1] == pytest.approx(6.0 / math.sqrt(2.0))
    wp = t.planner.choose(view.agents[0])
    # east and the diagonals east pass within 5 m of agent 1: another policy is chosen
    k = int(np.argmin(np.hypot(*(a + t.planner.policies(10.0) - wp).T)))
    assert clear[k] >= 5.0 and not np.allclose(wp, [50.0, 40.0])
    # alone, it goes due east
    alone = Setup(grid, n_headings=8, horizon_weight=0.0)
    alone.map.update([observation_scores(grid, SENSOR, p, 10.0) for p in (a, b)])
    alone.m_f[:] = t.m_f
    np.testing.assert_allclose(
        alone.choose(a, 10.0, 10.0, min_separation_m=5.0), [50.0, 40.0], atol=1e-9
    )


def test_efe_team_term_values_what_team_mates_will_not_see() -> None:
    t = Setup(Grid(rows=80, cols=80, cell_m=1.0), 2, n_headings=8)
    pos = np.array([40.0, 40.0])  # vacuous map: alone, every heading is as good
    t.observe([pos, pos], 10.0, 5.0)
    _, alone, _ = t.planner.expected_free_energy(pos, 10.0, 5.0)
    np.testing.assert_allclose(alone, alone[0], rtol=0.02)  # up to the cell lattice
    _, team, _ = t.planner.expected_free_energy(pos, 10.0, 5.0, np.array([[52.0, 40.0]]))
    assert team[4] > team[0]  # west, away from the team-mate, is worth more
    assert np.all(team <= alone + 1e-9)  # shared land is worth at most as much
    assert team[4] == pytest.approx(alone[4], rel=0.05)


def test_retention_by_hand() -> None:
    assert retention(0, 100.0) == pytest.approx(1.0)
    assert retention(100, 100.0) == pytest.approx(math.exp(-1.0))
    assert retention(np.array([1, 50]), 10.0) == pytest.approx(np.exp([-0.1, -5.0]))
    assert retention(10_000, math.inf) == pytest.approx(1.0)  # forgetting off


def test_efe_policies_are_headings_at_each_fraction_and_a_hover() -> None:
    t = Setup(Grid(rows=20, cols=20, cell_m=1.0), n_headings=4)  # fractions 1, 1/2, 1/4, 0
    planner = t.planner
    u = planner.policies(8.0)
    assert u.shape == (13, 2)
    np.testing.assert_allclose(u[:4], 8.0 * planner.headings, atol=1e-12)
    np.testing.assert_allclose(u[4:8], 4.0 * planner.headings, atol=1e-12)
    np.testing.assert_allclose(u[8:12], 2.0 * planner.headings, atol=1e-12)
    np.testing.assert_allclose(u[12], [0.0, 0.0])
    t.observe([np.array([10.0, 10.0])], 10.0, 8.0)
    assert planner.memory_for(10.0) == pytest.approx(10.0)  # T = r / cell_m
    seven = Setup(Grid(rows=20, cols=20, cell_m=1.0), memory_s=7.0)
    seven.observe([np.array([10.0, 10.0])], 10.0, 8.0)
    assert seven.planner.memory_for(10.0) == 7.0  # 7 s at 1 tick per second
    assert EfePlanner(memory_s=2.0).options.memory_ticks(5.0) == 10.0
    assert EfePlanner(forgetting=False).options.memory_ticks(5.0) == math.inf


def test_efe_discounts_old_evidence_by_hand() -> None:
    """Hover on a uniform map: the footprint's gain is that of p = (1 - alpha m_f) / 2."""
    grid = Grid(rows=41, cols=41, cell_m=1.0)
    r, memory, m_f = 4.0, 5.0, 0.8
    t = Setup(grid, n_headings=4, lattice_fraction=0.25, step_fractions=(0.0,), memory_s=memory)
    t.m_f[:] = m_f
    t.set_tick(9)
    t.last_seen[:] = 7  # the next observation is at tick 10: 3 ticks old
    pos = np.array([20.5, 20.5])  # a cell centre, so the samples are the cells of the disc
    t.observe([pos], r, 1.0)
    _, epistemic, _ = t.planner.expected_free_energy(pos, r, 1.0)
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
    keep = Setup(grid, lattice_fraction=0.25, step_fractions=(0.0,), forgetting=False)
    keep.m_f[:] = m_f
    keep.set_tick(9)
    keep.last_seen[:] = 7
    keep.observe([pos], r, 1.0)
    _, forever, _ = keep.planner.expected_free_energy(pos, r, 1.0)
    assert forever[0] == pytest.approx(by_hand(0.5 * (1.0 - m_f)), rel=1e-12)
    assert forever[0] < epistemic[0]


def test_efe_values_a_stale_cell_more_than_a_fresh_one() -> None:
    grid = Grid(rows=60, cols=60, cell_m=1.0)
    t = Setup(grid, n_headings=8, memory_s=20.0)
    t.m_f[:] = 0.95  # seen well everywhere ...
    t.set_tick(100)
    t.last_seen[:] = 100  # ... at the last tick ...
    t.last_seen[:, :25] = 40  # ... except the west, last seen 61 ticks ago
    pos = np.array([30.0, 30.0])
    t.observe([pos], 10.0, 5.0)
    _, epistemic, _ = t.planner.expected_free_energy(pos, 10.0, 5.0)
    assert epistemic[4] > epistemic[0]  # west (heading 4) beats east (heading 0)
    np.testing.assert_allclose(t.choose(pos, 10.0, 5.0), [25.0, 30.0], atol=1e-9)
    # with evidence kept for ever, old and new look the same: no preference
    keep = Setup(grid, n_headings=8, forgetting=False)
    keep.m_f[:], keep.last_seen[:] = t.m_f, t.last_seen
    keep.set_tick(100)
    keep.observe([pos], 10.0, 5.0)
    _, same, _ = keep.planner.expected_free_energy(pos, 10.0, 5.0)
    assert same[4] == pytest.approx(same[0], rel=1e-12)


def test_efe_hovers_over_the_land_it_alone_has_not_seen_for_long() -> None:
    grid = Grid(rows=80, cols=80, cell_m=1.0)
    t = Setup(grid, n_headings=8, memory_s=20.0)
    t.m_f[:] = 0.95
    t.set_tick(100)
    t.last_seen[:] = 100  # fresh all around ...
    pos = np.array([40.5, 40.5])
    t.last_seen[grid.disc_mask(pos, 10.0, Window(0, 80, 0, 80))] = 50  # ... stale below
    t.planner.set_heading(0, np.array([1.0, 0.0]))
    t.observe([pos], 10.0, 8.0)
    g, _, _ = t.planner.expected_free_energy(pos, 10.0, 8.0)
    assert int(np.argmin(g)) == len(g) - 1  # the hover policy
    np.testing.assert_allclose(t.choose(pos, 10.0, 8.0), pos, atol=1e-9)
    np.testing.assert_allclose(t.planner.heading_of(0), [1.0, 0.0])  # heading kept


def test_efe_team_hovers_where_it_covers_the_land() -> None:
    """Two agents that split a strip between them: moving only overlaps the team-mate."""
    t = Setup(
        Grid(rows=20, cols=40, cell_m=1.0), 2, n_headings=8, memory_s=20.0, horizon_weight=0.0
    )
    t.m_f[:] = 0.95
    t.set_tick(100)
    t.last_seen[:] = 100  # the team saw all of it at the last tick
    a, b = np.array([10.0, 10.0]), np.array([30.0, 10.0])
    t.observe([a, b], 14.2, 8.0)
    g, _, _ = t.planner.expected_free_energy(a, 14.2, 8.0, b[None, :])
    assert int(np.argmin(g)) == len(g) - 1  # hover
    # alone, it would move east, away from the map's edge, into the team-mate's land
    alone, _, _ = t.planner.expected_free_energy(a, 14.2, 8.0)
    assert int(np.argmin(alone)) == 0


def test_efe_reads_when_cells_were_last_seen_from_the_map() -> None:
    """The same masses: land the map saw at the last tick is worth less than land it
    never saw (its evidence is fresher, alpha larger, p further from 1/2)."""
    grid = Grid(rows=60, cols=60, cell_m=1.0)
    pos = np.array([20.0, 20.0])
    seen = Setup(grid, n_headings=8, memory_s=20.0, step_fractions=(0.0,))
    seen.map.update([observation_scores(grid, SENSOR, pos, 10.0)])
    never = Setup(grid, n_headings=8, memory_s=20.0, step_fractions=(0.0,))
    never.map.update([observation_scores(grid, SENSOR, (50.0, 50.0), 3.0)])
    never.m_t[:], never.m_f[:] = seen.m_t, seen.m_f
    assert seen.last_seen[20, 20] == 1 and never.last_seen[20, 20] == 0
    gains = []
    for t in (seen, never):
        t.observe([pos], 10.0, 5.0)
        gains.append(t.planner.expected_free_energy(pos, 10.0, 5.0)[1][0])
    assert gains[0] < gains[1]


def test_efe_clearance_of_hover_is_the_distance_to_the_others() -> None:
    t = Setup(Grid(rows=80, cols=80, cell_m=1.0), 2, n_headings=8)
    a, b = np.array([40.0, 40.0]), np.array([43.0, 44.0])
    t.observe([a, b], 10.0, 10.0)
    assert t.planner.clearance(0, a, 10.0)[-1] == pytest.approx(5.0)
