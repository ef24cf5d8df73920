"""The compiled path of the efe planner (planner/efe/kernels.py) against its numpy
oracle (``EfePlanner.compiled = False``): the same G, epistemic and pragmatic values to
1e-9 relative on random maps, team-mates, occluders and footprints over the map's
edges, the same visibility counts and clearances, the same waypoints over a mission."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from uavsim.models.grid import Grid
from uavsim.models.sensor import SensorParams, observation_scores
from uavsim.planner.efe import EfePlanner
from uavsim.planner.evidence_map import EvidenceMap
from uavsim.planner.protocol import AgentView, PlannerView

SENSOR = SensorParams()
RTOL = 1e-9


def _view(grid: Grid, em: EvidenceMap, positions: np.ndarray, radius: float) -> PlannerView:
    agents = tuple(
        AgentView(
            index=k,
            position_xy=np.asarray(p, dtype=float),
            altitude_m=radius,
            scores=observation_scores(grid, SENSOR, p, radius),
            argmin_xy=np.full(2, np.nan),
            argmin_f=math.inf,
            step_m=0.5 * radius,
        )
        for k, p in enumerate(positions)
    )
    return PlannerView(em.view(), agents, em.tick, float(em.tick), 0.2, 5.0)


def _random_case(rng: np.random.Generator, **options):
    """A planner that has observed a random map: masses, last-seen ticks, visibility
    (zeros under 'occluders', learned fractions elsewhere) and team positions."""
    cell = float(rng.choice([1.0, 2.0]))
    grid = Grid(rows=int(rng.integers(40, 90)), cols=int(rng.integers(40, 90)), cell_m=cell)
    em = EvidenceMap(grid)
    tick = int(rng.integers(5, 300))
    em.tick = tick
    m_t = np.where(rng.random(grid.shape) < 0.15, rng.random(grid.shape) * 0.6, 0.0)
    m_t[rng.random(grid.shape) < 0.05] = 1e-5  # below the pragmatic floor
    em._m_t[:] = m_t
    em._m_f[:] = rng.random(grid.shape) * (1.0 - m_t)
    em._m_f[rng.random(grid.shape) < 0.1] = 0.0
    em._last_seen[:] = np.where(rng.random(grid.shape) < 0.3, 0, rng.integers(0, tick, grid.shape))
    n_agents = int(rng.integers(1, 6))
    # agents anywhere, some on the edge so that footprints reach over it
    positions = rng.random((n_agents, 2)) * [grid.width_m, grid.height_m]
    positions[0] = rng.choice([0.3, 0.5, grid.width_m - 0.4]), rng.random() * grid.height_m
    radius = float(rng.uniform(6.0, 22.0)) * cell / 1.0 + 1e-7 * rng.standard_normal()
    planner = EfePlanner(**options)
    planner.reset(grid, n_agents, np.random.default_rng(0))
    planner.observe(_view(grid, em, positions, radius))
    if planner.options.occlusion:
        vis = np.where(rng.random(grid.shape) < 0.3, rng.random(grid.shape), 1.0)
        vis[rng.random(grid.shape) < 0.05] = 0.0
        planner.visibility_model.values[:] = vis
        planner.visibility_model.partial = True
    return planner, grid, positions, radius


def _both(planner: EfePlanner, *args):
    planner.compiled = True
    fast = planner.expected_free_energy(*args)
    planner.compiled = False
    slow = planner.expected_free_energy(*args)
    planner.compiled = True
    return fast, slow


@pytest.mark.parametrize(
    "options",
    [
        {},
        {"occlusion": False},
        {"forgetting": False, "horizon_weight": 0.0},
        {"target_preference": 0.0, "n_headings": 5, "step_fractions": (1.0, 0.3)},
        {"lattice_fraction": 0.25, "memory_s": 3.0, "horizon_fraction": 0.7},
    ],
)
def test_compiled_scores_equal_the_numpy_oracle(options: dict) -> None:
    rng = np.random.default_rng(12)
    worst = 0.0
    for _ in range(12):
        planner, _grid, positions, radius = _random_case(rng, **options)
        pos = positions[0]
        step = float(rng.uniform(0.2, 1.0)) * radius
        n_mates = int(rng.integers(0, 6))
        # team-mates near (sharing the footprint), on the agent itself, and far away
        mates = pos + rng.normal(0.0, radius, (n_mates, 2))
        if n_mates:
            mates[0] = pos
            mates = np.vstack([mates, pos + np.array([5.0 * radius, 0.0])])
        for others in (None, mates):
            fast, slow = _both(planner, pos, radius, step, others)
            for name, a, b in zip(("G", "epistemic", "pragmatic"), fast, slow, strict=True):
                assert a.shape == b.shape == (len(planner.policies(step)),)
                np.testing.assert_allclose(a, b, rtol=RTOL, atol=0.0, err_msg=name)
                nz = b != 0
                if nz.any():
                    worst = max(worst, float(np.max(np.abs(a[nz] - b[nz]) / np.abs(b[nz]))))
    assert worst < RTOL


def test_compiled_horizon_equals_the_numpy_oracle() -> None:
    rng = np.random.default_rng(3)
    for _ in range(10):
        planner, grid, positions, radius = _random_case(rng)
        pos = positions[0]
        nadirs = grid.clip_xy(pos + planner.policies(0.5 * radius))
        planner.compiled = True
        fast = planner.future_value(nadirs, radius, pos, planner.now)
        planner.compiled = False
        slow = planner.future_value(nadirs, radius, pos, planner.now)
        np.testing.assert_allclose(fast, slow, rtol=RTOL, atol=0.0)
        assert np.all(fast > 0)


def test_compiled_clearance_equals_the_numpy_oracle() -> None:
    rng = np.random.default_rng(5)
    grid = Grid(rows=50, cols=50, cell_m=1.0)
    em = EvidenceMap(grid)
    planner = EfePlanner()
    planner.reset(grid, 6, np.random.default_rng(0))
    positions = rng.random((6, 2)) * 50.0
    planner.observe(_view(grid, em, positions, 8.0))
    for k in range(6):
        planner.compiled = True
        fast = planner.clearance(k, positions[k], 7.0)
        planner.compiled = False
        slow = planner.clearance(k, positions[k], 7.0)
        np.testing.assert_allclose(fast, slow, rtol=1e-12, atol=1e-12)
        assert fast[-1] == pytest.approx(
            np.delete(np.hypot(*(positions - positions[k]).T), k).min()
        )


def test_compiled_visibility_learning_equals_the_numpy_oracle() -> None:
    """Random looks (masks with holes) into two planners, one compiled: the same counts
    and the same visibility, bit for bit."""
    rng = np.random.default_rng(8)
    grid = Grid(rows=60, cols=70, cell_m=1.0)
    em = EvidenceMap(grid)
    planners = [EfePlanner(), EfePlanner()]
    planners[1].compiled = False
    for p in planners:
        p.reset(grid, 2, np.random.default_rng(0))
    for look in range(6):
        positions = rng.random((2, 2)) * [70.0, 60.0]
        agents = []
        for k, pos in enumerate(positions):
            win = grid.window(pos, 12.0)
            visible = rng.random(win.shape) < (1.0 if look < 2 else 0.8)
            sw = observation_scores(grid, SENSOR, pos, 12.0, visible=visible)
            agents.append(AgentView(k, pos, 12.0, sw, np.full(2, np.nan), math.inf, 6.0))
        view = PlannerView(em.view(), tuple(agents), look, 0.2 * look, 0.2, 5.0)
        for p in planners:
            p.observe(view)
        if look < 2:  # nothing hidden yet: every cell fully visible
            assert not planners[0].visibility_model.partial and np.all(
                planners[0].visibility == 1.0
            )
    fast, slow = planners
    assert fast.visibility_model.partial and slow.visibility_model.partial
    np.testing.assert_array_equal(fast.visibility_model.seen, slow.visibility_model.seen)
    np.testing.assert_array_equal(fast.visibility_model.hidden, slow.visibility_model.hidden)
    np.testing.assert_array_equal(fast.visibility, slow.visibility)
    assert np.any(fast.visibility < 1.0)


def test_lattice_cache_does_not_grow_with_a_wavering_radius() -> None:
    """Under PyBullet the sensor radius changes by micrometres every tick: the lattice
    cache is keyed by its integer geometry, so it holds one entry per geometry, and the
    scores are exactly those of a planner that never saw another radius."""
    rng = np.random.default_rng(1)
    planner, _grid, positions, radius = _random_case(rng)
    pos = positions[0]
    radius = 15.3
    for compiled in (True, False):
        planner.compiled = compiled
        for _ in range(200):
            r = radius + 1e-6 * rng.standard_normal()
            planner.expected_free_energy(pos, r, 5.0)
    assert len(planner.lattice) == 1
    r = radius + 3e-6
    planner.compiled = False
    again = planner.expected_free_energy(pos, r, 5.0)
    planner.lattice.clear()
    fresh = planner.expected_free_energy(pos, r, 5.0)
    for a, b in zip(again, fresh, strict=True):
        np.testing.assert_array_equal(a, b)


def _fly_compiled_and_numpy(
    grid: Grid, pos: np.ndarray, radius: float, separation: float, ticks: int, **options: Any
) -> tuple[EfePlanner, np.ndarray]:
    """A team at ``pos`` planned by the compiled planner and by the numpy oracle for
    ``ticks`` ticks (moving at most 6 m a tick), ``options`` the planners' options: the same
    waypoints at every tick. The compiled planner and the team's last positions."""
    from team import Team

    fast, slow = EfePlanner(**options), EfePlanner(**options)
    slow.compiled = False
    teams = [Team(grid, p, len(pos), min_separation_m=separation) for p in (fast, slow)]
    for _ in range(ticks):
        outs = []
        for team in teams:
            obs = [(p, observation_scores(grid, SENSOR, p, radius)) for p in pos]
            outs.append(team.tick(obs).waypoints)
        np.testing.assert_array_equal(outs[0], outs[1])
        pos = pos + np.clip(outs[0] - pos, -6.0, 6.0)
    return fast, pos


def test_compiled_and_numpy_planners_fly_the_same_mission() -> None:
    """Five agents on a 120 x 100 m map for 40 ticks: the compiled planner and the numpy
    oracle choose the same waypoints at every tick."""
    pos = np.array([[10.0, 10.0], [30.0, 80.0], [60.0, 50.0], [100.0, 20.0], [110.0, 90.0]])
    _fly_compiled_and_numpy(Grid(rows=100, cols=120, cell_m=1.0), pos, 15.0, 8.0, 40)


def test_the_predictive_table_is_the_per_sample_expression_per_cell() -> None:
    """Every cell's ``p = (1 + alpha (m_t - m_f)) / 2``, ``alpha`` by the cell's age at
    ``now`` (never-seen cells and ages beyond the table clamp as the kernels do), the
    same bits as the expression in numpy; cached until the map's tick moves on."""
    rng = np.random.default_rng(5)
    planner, _grid, _positions, _radius = _random_case(rng)
    ctx = planner._context()
    m_t, m_f, last = ctx.grids()
    now, memory = ctx.tick + 1, 7.5
    table = ctx.predictive_table(now, memory)
    alpha = ctx.alpha_table(now, memory)
    age = np.clip(now - last, 0, alpha.size - 1)
    expected = 0.5 * (1.0 + alpha[age] * (m_t - m_f))
    np.testing.assert_array_equal(table, expected)
    assert not table.flags.writeable
    assert ctx.predictive_table(now, memory) is table
    assert ctx.predictive_table(now, 2.0 * memory) is not table
    grids, cells = ctx.grids(), ctx.cells_above_floor()
    assert ctx.grids() is grids and ctx.cells_above_floor() is cells
    ctx.evidence._map.tick += 1  # the map moved on under the same view: read it again
    assert ctx.predictive_table(now, memory) is not table
    assert ctx.grids() is not grids and ctx.cells_above_floor() is not cells


def test_agents_of_other_radii_in_one_view_get_their_own_cached_terms() -> None:
    """Agents of different sensor radii (other horizon fields, lengths and goal values)
    and places scored in turn in one view, each twice: every compiled horizon term, with
    the view's caches filled by the others, equals the numpy oracle's on an empty cache."""
    rng = np.random.default_rng(8)
    planner, grid, positions, radius = _random_case(rng)
    while len(positions) < 3:  # a team: the goals are shared, their values depend on L
        planner, grid, positions, radius = _random_case(rng)
    p0 = grid.clip_xy(positions[0])
    p1 = grid.clip_xy(positions[0] + np.array([9.0, -6.0]))
    # the same field (stride r / 4 and reach in whole cells) at another length L
    stride = max(1, round(0.25 * radius / grid.cell_m))
    longer = (int(radius // (stride * grid.cell_m)) + 0.5) * stride * grid.cell_m
    assert max(1, round(0.25 * longer / grid.cell_m)) == stride and longer > radius
    # other places, other strides, and the same place and field at another length
    cases = [(p0, radius), (p1, 1.7 * radius), (p0, longer), (p1, radius)]
    ctx = planner._context()
    planner.compiled = True
    fast = [
        planner.future_value(grid.clip_xy(p + planner.policies(0.5 * r)), r, p, planner.now)
        for _ in range(2)
        for p, r in cases
    ]
    planner.compiled = False
    for k, (p, r) in enumerate(cases):
        ctx.cache.clear()
        slow = planner.future_value(grid.clip_xy(p + planner.policies(0.5 * r)), r, p, planner.now)
        for got in (fast[k], fast[k + len(cases)]):
            np.testing.assert_allclose(got, slow, rtol=RTOL, atol=0.0, err_msg=f"case {k}")
    planner.compiled = True


@pytest.mark.parametrize("density", [True, False])
def test_a_map_too_narrow_for_a_horizon_goal_flies_the_same_both_ways(density: bool) -> None:
    """On a one-row map the horizon's coarse lattice has no goal: the term is 0, and the
    numpy oracle flies the compiled planner's waypoints, by density (the default) and by
    the sum (they used to fail on the empty maximum: the oracle's, then the density's
    scale)."""
    grid = Grid(rows=1, cols=120, cell_m=1.0)
    start = np.array([[10.0, 0.5], [90.0, 0.5]])
    fast, pos = _fly_compiled_and_numpy(grid, start, 12.0, 4.0, 6, horizon_density=density)
    nadirs = grid.clip_xy(pos[0] + fast.policies(6.0))
    assert np.all(fast.future_value(nadirs, 12.0, pos[0], fast.now) == 0.0)
