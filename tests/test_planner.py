"""The stateful planner: one tick equals the public equations composed; waypoints."""

from __future__ import annotations

import numpy as np
import pytest

import planner
from models.grid import Grid
from models.sensor import ScoreWindow, SensorParams, observation_scores
from planner import ActiveInferencePlanner, AgentObservation, Likelihood, PlannerParams

SENSOR = SensorParams()


def full(grid: Grid, sw: ScoreWindow, name: str) -> np.ndarray:
    out = np.zeros(grid.shape, dtype=bool if name in ("observed", "footprint") else float)
    out[sw.window.slices] = getattr(sw, name)
    return out


def reference_tick(m_t, m_f, prior, grid, sws, likelihood, topology="square"):
    """SPEC steps 1-6 with the public functions, for one or more observations."""
    m_t, m_f = planner.diffuse(m_t, m_f, topology)
    neg_keep = np.ones(grid.shape)
    pos_keep = np.ones(grid.shape)
    observed = np.zeros(grid.shape, dtype=bool)
    for sw in sws:
        neg_keep *= 1 - full(grid, sw, "s_f")
        pos_keep *= 1 - full(grid, sw, "s_t")
        observed |= full(grid, sw, "observed")
    s_t, s_f = 1 - pos_keep, 1 - neg_keep
    m_t, m_f = planner.fuse_positive(m_t, m_f, s_t)
    m_t, m_f = planner.fuse_negative(m_t, m_f, s_f)
    q = planner.pignistic(m_t, m_f)
    conflict = 1 - s_t * s_f
    obs_t, obs_f = s_t * (1 - s_f) / conflict, s_f * (1 - s_t) / conflict
    lik = 0.5 * (1 + obs_t - obs_f) if likelihood is Likelihood.PIGNISTIC else obs_t
    post, p_obs = planner.bayes_update(prior, lik)
    post = np.where(observed, post, prior)
    f = np.where(observed, planner.free_energy(q, post, p_obs), np.inf)
    return m_t, m_f, post, f, observed


@pytest.mark.parametrize("likelihood", list(Likelihood))
@pytest.mark.parametrize("with_target", [False, True])
@pytest.mark.parametrize("topology", ["square", "hex"])
def test_tick_equals_public_equations(likelihood, with_target, topology) -> None:
    grid = Grid.from_extent(90.0, 70.0, 1.0)
    pl = ActiveInferencePlanner(
        grid, 1, PlannerParams(likelihood=likelihood, topology=topology, assumed_targets=2)
    )
    m_t, m_f = np.zeros(grid.shape), np.zeros(grid.shape)
    prior = np.full(grid.shape, 2 / grid.shape[0] / grid.shape[1])
    rng = np.random.default_rng(0)
    path = [(30.0, 30.0), (33.0, 31.0), (36.0, 33.0), (40.0, 36.0), (44.0, 38.0), (47.0, 40.0)]
    for x, y in path:
        est = np.array([[38.0 + rng.normal(), 35.0 + rng.normal()]]) if with_target else None
        sw = observation_scores(grid, SENSOR, (x, y), 25.0, est)
        pl.tick([AgentObservation(np.array([x, y]), sw)])
        m_t, m_f, prior, f, observed = reference_tick(
            m_t, m_f, prior, grid, [sw], likelihood, topology
        )
        np.testing.assert_allclose(pl.m_t, m_t, rtol=1e-11, atol=1e-14)
        np.testing.assert_allclose(pl.m_f, m_f, rtol=1e-11, atol=1e-14)
        np.testing.assert_allclose(pl.posterior_t, prior, rtol=1e-10, atol=1e-300)
        np.testing.assert_array_equal(pl.observed, observed)
        fin = np.isfinite(f)
        np.testing.assert_array_equal(np.isfinite(pl.free_energy), fin)
        np.testing.assert_allclose(pl.free_energy[fin], f[fin], rtol=1e-9, atol=1e-9)
    if with_target:
        assert pl.m_t.max() > 0.3


def test_posterior_outside_footprint_equals_prior_exactly() -> None:
    grid = Grid.from_extent(100.0, 60.0, 1.0)
    for likelihood in Likelihood:
        pl = ActiveInferencePlanner(grid, 1, PlannerParams(likelihood=likelihood))
        sw = observation_scores(grid, SENSOR, (25.0, 25.0), 15.0)
        pl.tick([AgentObservation(np.array([25.0, 25.0]), sw)])
        before = pl.posterior_t.copy()
        sw2 = observation_scores(grid, SENSOR, (70.0, 30.0), 15.0)
        pl.tick([AgentObservation(np.array([70.0, 30.0]), sw2)])
        outside = ~full(grid, sw2, "observed")
        np.testing.assert_array_equal(pl.posterior_t[outside], before[outside])
        assert np.all(np.isinf(pl.free_energy[outside]))
        assert np.all(np.isfinite(pl.free_energy[~outside]))
        assert np.all(np.isnan(pl.kl[outside])) and np.all(np.isnan(pl.surprisal[outside]))


def test_literal_likelihood_zeroes_negatively_observed_posterior() -> None:
    grid = Grid.from_extent(60.0, 60.0, 1.0)
    pl = ActiveInferencePlanner(grid, 1, PlannerParams(likelihood=Likelihood.LITERAL))
    sw = observation_scores(grid, SENSOR, (30.0, 30.0), 10.0)
    pl.tick([AgentObservation(np.array([30.0, 30.0]), sw)])
    observed = full(grid, sw, "observed")
    assert np.all(pl.posterior_t[observed] == 0.0)
    assert np.all(pl.posterior_t[~observed] == pytest.approx(1 / 3600))


def test_masses_and_probabilities_stay_valid_over_a_mission() -> None:
    grid = Grid.from_extent(120.0, 80.0, 2.0)
    pl = ActiveInferencePlanner(grid, 2, PlannerParams(min_separation_m=10))
    rng = np.random.default_rng(3)
    pos = np.array([[20.0, 20.0], [100.0, 60.0]])
    for _ in range(40):
        obs = []
        for k in range(2):
            est = rng.uniform([0, 0], [120, 80], size=(1, 2))
            obs.append(
                AgentObservation(
                    pos[k].copy(), observation_scores(grid, SENSOR, pos[k], 20.0, est)
                )
            )
        res = pl.tick(obs)
        pos = pos + np.clip(res.waypoints - pos, -4, 4)
        for arr in (pl.m_t, pl.m_f, pl.posterior_t, pl.q_t):
            assert np.all(np.isfinite(arr)) and arr.min() >= 0 and arr.max() <= 1
        assert np.max(pl.m_t + pl.m_f) <= 1 + 1e-9
        assert np.all(np.isfinite(res.argmin_f))


def test_waypoint_is_one_step_toward_the_argmin() -> None:
    grid = Grid.from_extent(300.0, 300.0, 1.0)
    pl = ActiveInferencePlanner(grid, 1)
    pos = np.array([150.0, 150.0])
    sw = observation_scores(grid, SENSOR, pos, 40.0, np.array([[170.0, 160.0]]))
    res = pl.tick([AgentObservation(pos, sw)])
    f = pl.free_energy
    i, j = np.unravel_index(np.argmin(f), f.shape)
    np.testing.assert_allclose(res.argmin_xy[0], grid.center_of(i, j))
    assert res.argmin_f[0] == f[i, j]
    step = res.waypoints[0] - pos
    assert np.hypot(*step) == pytest.approx(20.0)  # half the 40 m sensor radius
    direction = (res.argmin_xy[0] - pos) / np.hypot(*(res.argmin_xy[0] - pos))
    np.testing.assert_allclose(step / 20.0, direction, atol=1e-12)
    assert res.sources[0] is planner.WaypointSource.FREE_ENERGY


def test_short_vector_keeps_previous_heading_and_clips_to_map() -> None:
    grid = Grid.from_extent(100.0, 100.0, 1.0)
    pl = ActiveInferencePlanner(grid, 1, PlannerParams(step_m=30.0))
    pos = np.array([50.0, 50.0])
    sw = observation_scores(grid, SENSOR, pos, 20.0, np.array([[60.0, 50.0]]))
    first = pl.tick([AgentObservation(pos, sw)])
    heading = (first.waypoints[0] - pos) / 30.0
    # stand on the argmin cell's centre: the vector is shorter than half a cell
    here = first.argmin_xy[0].copy()
    pl._free_energy[:] = np.inf  # white-box: force the next argmin onto `here`
    sw2 = observation_scores(grid, SENSOR, here, 0.2, None)
    second = pl.tick([AgentObservation(here, sw2)])
    if np.hypot(*(second.argmin_xy[0] - here)) < 0.5:
        np.testing.assert_allclose(
            second.waypoints[0], grid.clip_xy(here + 30.0 * heading), atol=1e-9
        )
    # a waypoint beyond the map edge is clipped onto the map
    edge = np.array([99.0, 50.0])
    pl2 = ActiveInferencePlanner(grid, 1, PlannerParams(step_m=30.0))
    res = pl2.tick(
        [
            AgentObservation(
                edge, observation_scores(grid, SENSOR, edge, 20.0, np.array([[99.4, 50.0]]))
            )
        ]
    )
    assert 0 <= res.waypoints[0, 0] <= 100 and 0 <= res.waypoints[0, 1] <= 100


def test_preprogrammed_waypoints_come_first() -> None:
    grid = Grid.from_extent(200.0, 200.0, 2.0)
    route = [(20.0, 20.0), (180.0, 20.0)]
    pl = ActiveInferencePlanner(grid, 1, PlannerParams(reach_radius_m=5.0), preprogrammed=[route])
    pos = np.array([100.0, 100.0])
    res = pl.tick([AgentObservation(pos, observation_scores(grid, SENSOR, pos, 30.0))])
    np.testing.assert_allclose(res.waypoints[0], (20.0, 20.0))
    assert res.sources[0] is planner.WaypointSource.PREPROGRAMMED
    pos = np.array([21.0, 22.0])  # within reach of the first: on to the next
    res = pl.tick([AgentObservation(pos, observation_scores(grid, SENSOR, pos, 30.0))])
    np.testing.assert_allclose(res.waypoints[0], (180.0, 20.0))
    pos = np.array([178.0, 21.0])
    res = pl.tick([AgentObservation(pos, observation_scores(grid, SENSOR, pos, 30.0))])
    assert res.sources[0] is planner.WaypointSource.FREE_ENERGY


def test_agent_order_does_not_change_the_map() -> None:
    grid = Grid.from_extent(150.0, 100.0, 1.0)
    rng = np.random.default_rng(12)
    positions = [np.array([40.0, 40.0]), np.array([70.0, 50.0]), np.array([100.0, 60.0])]
    sws = [
        observation_scores(grid, SENSOR, p, 30.0, rng.uniform(30, 90, size=(1, 2)))
        for p in positions
    ]
    a = ActiveInferencePlanner(grid, 3)
    b = ActiveInferencePlanner(grid, 3)
    ra = a.tick([AgentObservation(p, s) for p, s in zip(positions, sws, strict=True)])
    rb = b.tick([AgentObservation(p, s) for p, s in zip(positions[::-1], sws[::-1], strict=True)])
    np.testing.assert_allclose(a.m_t, b.m_t, atol=1e-14)
    np.testing.assert_allclose(a.m_f, b.m_f, atol=1e-14)
    np.testing.assert_allclose(a.posterior_t, b.posterior_t, rtol=1e-12)
    np.testing.assert_allclose(ra.waypoints, rb.waypoints[::-1], atol=1e-9)


def test_deconfliction_keeps_minimum_separation() -> None:
    grid = Grid.from_extent(200.0, 200.0, 1.0)
    pts = np.array([[100.0, 100.0], [101.0, 100.0], [100.0, 100.5], [150.0, 150.0]])
    out = planner.deconflict(pts, 20.0, grid)
    d = np.hypot(*(out[:, None, :] - out[None, :, :]).transpose(2, 0, 1))
    assert d[np.triu_indices(4, 1)].min() >= 20.0 - 1e-5
    np.testing.assert_allclose(out[3], pts[3])  # far agents are left alone


def test_bad_arguments() -> None:
    grid = Grid.from_extent(50.0, 50.0, 1.0)
    with pytest.raises(ValueError, match=r"^n_agents"):
        ActiveInferencePlanner(grid, 0)
    with pytest.raises(ValueError, match=r"^topology"):
        PlannerParams(topology="tri")
    with pytest.raises(ValueError, match=r"likelihood|Likelihood"):
        PlannerParams(likelihood="bogus")
    with pytest.raises(ValueError, match=r"^step_m"):
        PlannerParams(step_m=-1.0)
    with pytest.raises(ValueError, match=r"^preprogrammed"):
        ActiveInferencePlanner(grid, 2, preprogrammed=[[(1.0, 1.0)]])
    pl = ActiveInferencePlanner(grid, 2)
    sw = observation_scores(grid, SENSOR, (10.0, 10.0), 5.0)
    with pytest.raises(ValueError, match=r"^observations"):
        pl.tick([AgentObservation(np.array([10.0, 10.0]), sw)])


def test_long_mission_matches_public_equations() -> None:
    """60 ticks of an agent crossing the map: the planner's active-block bookkeeping
    (diffusing only where masses can be non-zero, tightened every 25 ticks) must give
    exactly the dense equations."""
    grid = Grid.from_extent(120.0, 60.0, 1.0)
    pl = ActiveInferencePlanner(grid, 1, PlannerParams(assumed_targets=1))
    m_t, m_f = np.zeros(grid.shape), np.zeros(grid.shape)
    prior = np.full(grid.shape, 1 / grid.rows / grid.cols)
    rng = np.random.default_rng(1)
    for k in range(60):
        x = 10.0 + 1.7 * k
        pos = np.array([x, 30.0])
        est = np.array([[50.0, 30.0]]) + rng.normal(size=(1, 2)) if abs(x - 50) < 12 else None
        sw = observation_scores(grid, SENSOR, pos, 12.0, est)
        pl.tick([AgentObservation(pos, sw)])
        m_t, m_f, prior, _, _ = reference_tick(m_t, m_f, prior, grid, [sw], Likelihood.PIGNISTIC)
    np.testing.assert_allclose(pl.m_t, m_t, rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(pl.m_f, m_f, rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(pl.posterior_t, prior, rtol=1e-9, atol=1e-300)
    assert np.count_nonzero(m_f) < m_f.size  # the trail has contracted behind the agent


def test_worker_threads_give_identical_maps() -> None:
    grid = Grid.from_extent(200.0, 150.0, 1.0)
    one = ActiveInferencePlanner(grid, 2, PlannerParams(threads=1))
    two = ActiveInferencePlanner(grid, 2, PlannerParams(threads=2))
    rng = np.random.default_rng(4)
    for k in range(12):
        pos = [np.array([50.0 + 3 * k, 60.0]), np.array([150.0 - 2 * k, 90.0])]
        sws = [
            observation_scores(grid, SENSOR, p, 40.0, rng.uniform(40, 140, size=(1, 2)))
            for p in pos
        ]
        obs = [AgentObservation(p, s) for p, s in zip(pos, sws, strict=True)]
        ra, rb = one.tick(obs), two.tick(obs)
        np.testing.assert_array_equal(ra.waypoints, rb.waypoints)
    for name in ("m_t", "m_f", "posterior_t", "free_energy"):
        np.testing.assert_array_equal(getattr(one, name), getattr(two, name))
    two.close()
    with pytest.raises(ValueError, match=r"^threads"):
        PlannerParams(threads=0)


def _kernel(
    m_t: np.ndarray,
    m_f: np.ndarray,
    prior: np.ndarray,
    s_f: np.ndarray,
    observed: np.ndarray,
    pignistic: bool = True,
    lone_cell: bool = False,
    keep: np.ndarray | None = None,
) -> tuple[np.ndarray, ...]:
    """The block kernel on copies: fused m_t, m_f, posterior, p(phi), F."""
    from planner.kernels import Scratch, fuse_infer_negative

    m_t, m_f, prior = m_t.copy(), m_f.copy(), prior.copy()
    p_obs, f_val = np.zeros(m_t.shape), np.zeros(m_t.shape)
    keep = 1.0 - s_f if keep is None else keep
    fuse_infer_negative(
        m_t, m_f, prior, s_f, keep, observed, pignistic, p_obs, f_val,
        Scratch(m_t.shape[1]), lone_cell=lone_cell,
    )  # fmt: skip
    return m_t, m_f, prior, p_obs, f_val


def test_kernel_leaves_unobserved_cells_bit_for_bit() -> None:
    """An occluded cell in a footprint (s_f = 0) keeps even a tiny m_f exactly.

    Rounding it to 0 would be amplified: the geometric-mean diffusion then zeroes the
    cell's neighbours at the next tick.
    """
    m_t = np.full((5, 5), 0.1)
    m_f = np.full((5, 5), 0.5)
    m_f[2, 2] = 7.4e-18
    observed = np.ones((5, 5), dtype=bool)
    observed[2, 2] = False
    s_f = np.where(observed, 0.25, 0.0)
    out_t, out_f, *_ = _kernel(m_t, m_f, np.full((5, 5), 0.01), s_f, observed)
    assert out_f[2, 2] == m_f[2, 2] and out_t[2, 2] == m_t[2, 2]
    ref_t, ref_f = planner.fuse_negative(m_t, m_f, s_f)
    np.testing.assert_allclose(out_f, ref_f, rtol=1e-14, atol=0)
    _, diffused = planner.diffuse(out_t, out_f)
    np.testing.assert_allclose(diffused, planner.diffuse(ref_t, ref_f)[1], rtol=1e-12)
    assert np.all(diffused[1:4, 1:4] > 0.0)


def test_kernel_literal_likelihood_keeps_a_certain_prior() -> None:
    """p(phi) = 1 - p = 0 for a prior of 1: Bayes keeps the prior, as bayes_update does."""
    prior = np.array([[1.0, 0.3]])
    observed = np.ones((1, 2), dtype=bool)
    s_f = np.array([[0.2, 0.2]])
    _, _, post, p_obs, f_val = _kernel(
        np.zeros((1, 2)), np.zeros((1, 2)), prior, s_f, observed, pignistic=False
    )
    ref_post, ref_p = planner.bayes_update(prior, np.zeros((1, 2)))
    np.testing.assert_array_equal(post, ref_post)
    np.testing.assert_array_equal(p_obs, ref_p)
    assert np.all(np.isfinite(f_val))


def test_kernel_on_a_lone_cell_keeps_masses_valid() -> None:
    """On a 1 x 1 grid m_t can reach 1; overlapping agents' scores must not push m_f below 0."""
    rng = np.random.default_rng(3)
    # keep = prod over agents of (1 - s_f) and s_f = 1 - keep, as the planner combines
    # three or more overlapping agents; 1 - (1 - keep) differs from keep by an ulp
    keep = np.prod(1.0 - rng.uniform(0.1, 0.3, size=(4, 1, 2000)), axis=0)
    out_t, out_f, *_ = _kernel(
        np.ones((1, 2000)), np.zeros((1, 2000)), np.full((1, 2000), 0.5), 1.0 - keep,
        np.ones((1, 2000), dtype=bool), lone_cell=True, keep=keep,
    )  # fmt: skip
    assert np.all(out_f >= 0.0) and np.all(out_t <= 1.0)
    assert np.all(out_t + out_f <= 1.0 + 1e-15)
