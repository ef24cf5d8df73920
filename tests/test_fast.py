"""The compiled kernels of planner/fast.py against the public plain-numpy equations.

The oracle is the public functions (``planner.diffuse``, ``fuse_negative``,
``pignistic``, ``bayes_update``, ``free_energy``) and, for the region semantics of the
diffusion, the numpy kernels of ``planner/blocked_diffusion.py`` behind ``planner.diffuse``.

Tolerance (``_close``): ``|x - ref| <= RTOL |ref| + atol`` cell by cell, RTOL = 1e-9,
with ``atol = 0`` (purely relative, so it is honest for values near 0) except:

- m_t over a long sequence: atol = 1e-14. eq. (12) is ``1 - prod(...)``: the numpy
  oracle itself holds m_t only to an absolute ~2**-53 per tick (a small m_t is a
  multiple of 2**-53, a cell with m_t = 1e-3 has only ~1e-13 relative accuracy), so
  two evaluations that differ by an ulp upstream differ by such quanta, and these
  random-walk over hundreds of ticks (measured: <= 1e-15 absolute after 320 ticks); a
  relative bound cannot hold for small m_t and is not asked for. Single steps are
  checked bit for bit.
- F: atol = 1e-13 nats. eq. (27) sums terms of up to ~60 nats, so the oracle's own
  rounding is ~1e-14 absolute; where F itself is near 0 only an absolute bound is
  meaningful. (Measured relative errors are far below 1e-9 anyway: ~1e-14.)

Exact zeros: wherever the oracle gives exactly 0 the fast path must too (and vice
versa); single-step diffusion of m_t is checked bit for bit.
"""

from __future__ import annotations

import threading

import numpy as np
import pytest

from uavsim import planner
from uavsim.models.grid import Grid, Window
from uavsim.planner import blocked_diffusion as kernels
from uavsim.planner import fast as fm
from uavsim.planner.routing import deconflict
from uavsim.planner.stencil import get_stencil

RTOL = 1e-9
ATOL_MT_LONG = 1e-14
ATOL_F = 1e-13
TOPOLOGIES = ("square", "hex")
SHAPES = [(1, 1), (1, 6), (6, 1), (2, 2), (2, 5), (3, 3), (4, 7), (7, 4), (5, 5), (23, 31)]


def _close(x, ref, atol=0.0, mask=None, what=""):
    x = np.asarray(x)
    ref = np.asarray(ref)
    if mask is not None:
        x, ref = x[mask], ref[mask]
    err = np.abs(x - ref)
    bound = RTOL * np.abs(ref) + atol
    bad = ~(err <= bound)
    assert not bad.any(), (
        f"{what}: {bad.sum()} cells out of tolerance, worst |err| {err[bad].max():.3g} "
        f"at ref {ref[bad][np.argmax(err[bad])]:.6g}"
    )
    assert np.array_equal(x == 0.0, ref == 0.0), f"{what}: zero pattern differs"


def _masses(rng, shape, zero_frac=0.1):
    mt = rng.uniform(0.0, 0.75, shape)
    mt[rng.random(shape) < zero_frac] = 0.0
    mf = rng.uniform(0.0, 1.0, shape) * (1.0 - mt)
    mf[rng.random(shape) < zero_frac] = 0.0
    return mt, mf


def _fast_diffuse(mt, mf, topology, region=None):
    rows, cols = mt.shape
    i0, i1, j0, j1 = region if region is not None else (0, rows, 0, cols)
    out_t = np.zeros_like(mt)
    out_f = np.zeros_like(mf)
    fm.diffuse_t(mt, out_t, topology == "hex", i0, i1, j0, j1)
    fm.diffuse_f(mf, out_f, topology == "hex", i0, i1, j0, j1)
    return out_t, out_f


# ------------------------------------------------------------------ log / exp cores
def test_log_is_within_one_ulp_and_handles_zero_and_subnormals():
    rng = np.random.default_rng(0)
    x = np.concatenate(
        [
            np.exp(rng.uniform(-745.0, 709.0, 200_000)),
            rng.uniform(0.5, 2.0, 100_000),
            1.0 + rng.uniform(-1e-8, 1e-8, 10_000),
            [5e-324, 1e-310, 2.2250738585072014e-308, 1.0, 2.0, 0.5, 1e300],
        ]
    )
    x = x[x > 0]
    got = fm.fast_log(x)
    ref = np.log(x)
    ulps = np.abs(got - ref) / np.spacing(np.abs(ref))
    assert ulps.max() <= 1.0
    assert fm.fast_log(np.array([0.0]))[0] == -np.inf
    assert fm.fast_log(np.array([1.0]))[0] == 0.0


def test_exp_is_within_one_ulp_down_to_subnormal_results():
    rng = np.random.default_rng(1)
    x = np.concatenate([rng.uniform(-708.0, 709.0, 200_000), rng.uniform(-2, 2, 50_000)])
    got = fm.fast_exp(x)
    ref = np.exp(x)
    assert (np.abs(got - ref) / np.spacing(ref)).max() <= 1.0
    # subnormal results: within one unit of 2**-1074 (one rounding)
    x = rng.uniform(-745.2, -708.0, 50_000)
    got, ref = fm.fast_exp(x), np.exp(x)
    assert (np.abs(got - ref) <= np.maximum(np.spacing(ref), 5e-324)).all()
    special = fm.fast_exp(np.array([-np.inf, -1000.0, -746.0, 0.0]))
    assert list(special) == [0.0, 0.0, 0.0, 1.0]


# ---------------------------------------------------------------------- diffusion
@pytest.mark.parametrize("topology", TOPOLOGIES)
@pytest.mark.parametrize("shape", SHAPES)
def test_diffusion_matches_public_diffuse(topology, shape):
    rng = np.random.default_rng(hash((topology, shape)) % 2**32)
    for _ in range(3):
        mt, mf = _masses(rng, shape)
        ref_t, ref_f = planner.diffuse(mt, mf, topology)
        got_t, got_f = _fast_diffuse(mt, mf, topology)
        # eq. (12): the same operations in the same order, so bit for bit
        assert np.array_equal(got_t, ref_t)
        _close(got_f, ref_f, what=f"m_f {topology} {shape}")


@pytest.mark.parametrize("topology", TOPOLOGIES)
def test_diffusion_edge_and_corner_cells_and_tiny_values(topology):
    rng = np.random.default_rng(7)
    shape = (9, 10)
    mt, mf = _masses(rng, shape, zero_frac=0.0)
    # tiny and subnormal masses, on the edges and inside
    mf[0, 0], mf[0, 5], mf[4, 0], mf[8, 9], mf[4, 4] = 1e-300, 3e-310, 7.4e-18, 1e-200, 1e-320
    mt[0, 9], mt[8, 0], mt[4, 5] = 1e-17, 5e-324, 1e-300
    ref_t, ref_f = planner.diffuse(mt, mf, topology)
    got_t, got_f = _fast_diffuse(mt, mf, topology)
    assert np.array_equal(got_t, ref_t)
    ring = np.ones(shape, bool)
    ring[1:-1, 1:-1] = False
    _close(got_f, ref_f, mask=ring, what="m_f ring")
    # subnormal inputs: the oracle's cube roots / logs and ours agree to ~1e-13 here
    _close(got_f, ref_f, what="m_f")


@pytest.mark.parametrize("topology", TOPOLOGIES)
def test_a_zero_anywhere_in_the_neighbourhood_gives_exactly_zero(topology):
    shape = (12, 13)
    mf = np.full(shape, 0.6)
    for i, j in [(0, 0), (0, 6), (5, 0), (6, 6), (7, 7), (11, 12), (11, 3)]:
        mf[i, j] = 0.0
    mt = np.zeros(shape)
    ref_t, ref_f = planner.diffuse(mt, mf, topology)
    got_t, got_f = _fast_diffuse(mt, mf, topology)
    assert np.array_equal(got_f == 0.0, ref_f == 0.0)
    assert np.array_equal(got_t, ref_t) and not got_t.any()
    _close(got_f, ref_f)


@pytest.mark.parametrize("topology", TOPOLOGIES)
def test_region_semantics_match_the_numpy_kernels(topology):
    """Only the region's cells are written; inside, the numpy kernels' results."""
    rng = np.random.default_rng(3)
    shape = (40, 50)
    stencil = get_stencil(shape, topology)
    scratch = kernels.Scratch(shape[1])
    for region in [(0, 40, 0, 50), (5, 17, 3, 29), (0, 7, 44, 50), (33, 40, 0, 4),
                   (1, 2, 1, 49), (10, 11, 10, 11), (-3, 60, 20, 90), (8, 8, 3, 9)]:  # fmt: skip
        mt, mf = _masses(rng, shape)
        w = Window(*(int(np.clip(v, 0, n)) for v, n in zip(region, (40, 40, 50, 50), strict=True)))
        ref_t = np.full(shape, np.nan)
        ref_f = np.full(shape, np.nan)
        if not w.is_empty:
            kernels.diffuse_t_region(mt, stencil, ref_t, scratch, w)
            kernels.diffuse_f_region(mf, stencil, ref_f, scratch, w)
        got_t = np.full(shape, np.nan)
        got_f = np.full(shape, np.nan)
        fm.diffuse_t(mt, got_t, topology == "hex", *region)
        fm.diffuse_f(mf, got_f, topology == "hex", *region)
        assert np.array_equal(np.isnan(got_t), np.isnan(ref_t))
        assert np.array_equal(got_t, ref_t, equal_nan=True)
        inside = ~np.isnan(ref_f)
        assert np.array_equal(np.isnan(got_f), ~inside)
        _close(got_f, ref_f, mask=inside, what=f"region {region}")


# ------------------------------------------------------------------ fusion / infer
def _oracle_step(mt, mf, prior, s_f, observed, pignistic):
    """Public equations: fuse_negative on every cell (s_f = 0 is an identity), Bayes and
    F on the observed cells, the prior kept elsewhere."""
    nt, nf = planner.fuse_negative(mt, mf, s_f)
    lik = 0.5 * (1.0 - s_f) if pignistic else np.zeros_like(s_f)
    post, p_obs = planner.bayes_update(prior, lik)
    post = np.where(observed, post, prior)
    f_val = planner.free_energy(planner.pignistic(nt, nf), post, p_obs)
    return nt, nf, post, p_obs, f_val


def _fast_step(mt, mf, prior, s_f, observed, pignistic, region=None, lone_cell=False):
    mt, mf, prior = mt.copy(), mf.copy(), prior.copy()
    p_obs = np.zeros_like(mt)
    f_val = np.zeros_like(mt)
    rows, cols = mt.shape
    i0, i1, j0, j1 = region if region is not None else (0, rows, 0, cols)
    keep = 1.0 - s_f
    seen = np.zeros(mt.shape, dtype=np.int64)
    fm.fuse_infer_negative(
        mt, mf, prior, s_f, keep, observed, pignistic, p_obs, f_val, i0, i1, j0, j1, lone_cell,
        seen, 7,
    )  # fmt: skip
    # the tick of the last observation goes to the observed cells of the block
    inside = np.zeros(mt.shape, dtype=bool)
    inside[max(i0, 0) : i1, max(j0, 0) : j1] = True
    assert np.array_equal(seen, np.where(observed & inside, 7, 0))
    return mt, mf, prior, p_obs, f_val


def _check_fused(got, ref, observed, what):
    (gt, gf, gp, go, gF), (rt, rf, rp, ro, rF) = got, ref
    _close(gt, rt, mask=observed, what=f"{what} m_t")
    _close(gf, rf, mask=observed, what=f"{what} m_f")
    _close(gp, rp, what=f"{what} posterior")
    _close(go, ro, mask=observed, what=f"{what} p_obs")
    _close(gF, rF, atol=ATOL_F, mask=observed, what=f"{what} F")


def _map_case(seed, shape, prior_max):
    """A seeded generator, then masses and a prior in ``[0, prior_max)`` drawn from it."""
    rng = np.random.default_rng(seed)
    mt, mf = _masses(rng, shape)
    return rng, mt, mf, rng.uniform(0, prior_max, shape)


def _scores(rng, shape, observed_frac=0.8):
    s_f = rng.uniform(0.0, 0.95, shape)
    s_f.flat[:12] = 10.0 ** -np.arange(1, 13)  # tiny scores: no cancellation allowed
    s_f.flat[12:16] = [0.99, 0.999, 1 - 1e-6, 0.5]
    observed = rng.random(shape) < observed_frac
    return np.where(observed, s_f, 0.0), observed


@pytest.mark.parametrize("pignistic", [True, False])
@pytest.mark.parametrize("shape", [(1, 1), (1, 9), (3, 3), (17, 23), (64, 70)])
def test_fusion_matches_public_equations(pignistic, shape):
    rng = np.random.default_rng(11 + shape[0] * 7 + pignistic)
    mt, mf = _masses(rng, shape)
    prior = np.exp(rng.uniform(np.log(1e-300), 0.0, shape))
    prior.flat[::17] = rng.uniform(0, 1, prior.flat[::17].shape)
    prior.flat[1::29] = 1e-13  # posteriors below the clip
    prior.flat[2::31] = 1.0 - 1e-14  # and above it
    s_f, observed = _scores(rng, shape)
    got = _fast_step(mt, mf, prior, s_f, observed, pignistic)
    ref = _oracle_step(mt, mf, prior, s_f, observed, pignistic)
    _check_fused(got, ref, observed, f"pignistic={pignistic} {shape}")


@pytest.mark.parametrize("pignistic", [True, False])
def test_unobserved_cells_keep_their_masses_bit_for_bit(pignistic):
    rng = np.random.default_rng(5)
    shape = (30, 40)
    mt, mf = _masses(rng, shape)
    mf[4, 4] = 7.4e-18
    prior = rng.uniform(0, 1, shape)
    s_f, observed = _scores(rng, shape, 0.5)
    observed[4, 4] = False
    s_f[4, 4] = 0.0
    gt, gf, gp, _, _ = _fast_step(mt, mf, prior, s_f, observed, pignistic)
    un = ~observed
    assert np.array_equal(gt[un], mt[un]) and np.array_equal(gf[un], mf[un])
    assert np.array_equal(gp[un], prior[un])
    assert gf[4, 4] == 7.4e-18


def test_unobserved_cells_are_left_alone_even_with_a_stray_score():
    """Stronger than today's kernel: the mask alone decides (today s_f = 0 does)."""
    shape = (3, 4)
    mt, mf, prior = np.full(shape, 0.2), np.full(shape, 0.3), np.full(shape, 0.1)
    observed = np.ones(shape, bool)
    observed[1, 2] = False
    s_f = np.full(shape, 0.25)
    gt, gf, gp, _, _ = _fast_step(mt, mf, prior, s_f, observed, True)
    assert gt[1, 2] == 0.2 and gf[1, 2] == 0.3 and gp[1, 2] == 0.1


def test_literal_likelihood_keeps_a_certain_prior():
    prior = np.array([[1.0, 0.3, 0.0]])
    observed = np.ones((1, 3), bool)
    s_f = np.array([[0.2, 0.2, 0.2]])
    z = np.zeros((1, 3))
    _, _, post, p_obs, f_val = _fast_step(z, z, prior, s_f, observed, False)
    ref_post, ref_p = planner.bayes_update(prior, np.zeros((1, 3)))
    assert np.array_equal(post, ref_post) and np.array_equal(p_obs, ref_p)
    assert np.all(np.isfinite(f_val))
    ref = _oracle_step(z, z, prior, s_f, observed, False)
    _close(f_val, ref[4], atol=ATOL_F)


@pytest.mark.parametrize("pignistic", [True, False])
def test_lone_cell_with_certain_target_mass(pignistic):
    """A 1 x 1 grid: diffusion keeps m_t, which can reach 1; fusion must keep it <= 1."""
    for m_t, m_f, s in [(1.0, 0.0, 0.3), (1.0, 0.0, 0.7), (0.9999999, 0.0, 0.6), (0.4, 0.6, 0.5)]:
        mt, mf = np.array([[m_t]]), np.array([[m_f]])
        dt, df = planner.diffuse(mt, mf)
        gt, gf = _fast_diffuse(mt, mf, "square")
        assert np.array_equal(gt, dt)
        _close(gf, df)
        s_f, observed, prior = np.array([[s]]), np.ones((1, 1), bool), np.array([[0.25]])
        got = _fast_step(dt, df, prior, s_f, observed, pignistic, lone_cell=True)
        assert got[0][0, 0] <= 1.0 and got[0][0, 0] + got[1][0, 0] <= 1.0 + 1e-15
        _check_fused(got, _oracle_step(dt, df, prior, s_f, observed, pignistic), observed, "lone")


@pytest.mark.parametrize("pignistic", [True, False])
def test_block_arguments_restrict_the_update(pignistic):
    shape = (30, 40)
    rng, mt, mf, prior = _map_case(9, shape, 0.5)
    s_f, observed = _scores(rng, shape, 0.9)
    region = (4, 19, 7, 33)
    got = _fast_step(mt, mf, prior, s_f, observed, pignistic, region=region)
    inside = np.zeros(shape, bool)
    inside[4:19, 7:33] = True
    ref = _oracle_step(mt, mf, prior, s_f, observed & inside, pignistic)
    _check_fused(got, ref, observed & inside, "block")
    out = ~inside
    for g, orig in zip(got[:3], (mt, mf, prior), strict=True):
        assert np.array_equal(g[out], orig[out])
    assert not got[3][out].any() and not got[4][out].any()


@pytest.mark.parametrize("pignistic", [True, False])
def test_s_f_none_derives_the_score_from_keep_bit_for_bit(pignistic):
    shape = (20, 30)
    rng, mt, mf, prior = _map_case(13, shape, 0.3)
    keep = np.where(rng.random(shape) < 0.8, rng.uniform(0.05, 1.0, shape), 1.0)
    observed = keep < 1.0
    s_f = np.subtract(1.0, keep)  # as the planner computes it
    outs = []
    for arg in (s_f, None):
        a = [mt.copy(), mf.copy(), prior.copy(), np.zeros(shape), np.zeros(shape)]
        seen = np.zeros(shape, dtype=np.int64)
        fm.fuse_infer_negative(a[0], a[1], a[2], arg, keep, observed, pignistic, a[3], a[4],
                               0, 20, 0, 30, False, seen, 1)  # fmt: skip
        outs.append(a)
    for x, y in zip(*outs, strict=True):
        assert np.array_equal(x, y)


@pytest.mark.parametrize("topology", TOPOLOGIES)
def test_combined_diffuse_call_equals_the_two_kernels(topology):
    rng = np.random.default_rng(14)
    shape = (31, 37)
    mt, mf = _masses(rng, shape)
    a_t, a_f = np.zeros(shape), np.zeros(shape)
    fm.diffuse(mt, mf, a_t, a_f, topology == "hex", 0, 31, 0, 37, 3, 20, 5, 30)
    b_t, b_f = np.zeros(shape), np.zeros(shape)
    fm.diffuse_t(mt, b_t, topology == "hex", 0, 31, 0, 37)
    fm.diffuse_f(mf, b_f, topology == "hex", 3, 20, 5, 30)
    assert np.array_equal(a_t, b_t) and np.array_equal(a_f, b_f)


def test_accumulate_scores_matches_the_numpy_statements():
    rng = np.random.default_rng(15)
    shape = (40, 50)
    keep_np, obs_np = np.ones(shape), np.zeros(shape, bool)
    keep_nb, obs_nb = keep_np.copy(), obs_np.copy()
    for _ in range(1, 7):
        i0, j0 = rng.integers(0, 30), rng.integers(0, 40)
        h, w = rng.integers(1, shape[0] - i0 + 1), rng.integers(1, shape[1] - j0 + 1)
        seen = rng.random((h, w)) < 0.7
        s_f = np.where(seen, rng.uniform(0, 0.3, (h, w)), 0.0)
        region = keep_np[i0 : i0 + h, j0 : j0 + w]
        region -= region * s_f
        obs_np[i0 : i0 + h, j0 : j0 + w] |= seen
        fm.accumulate_scores(keep_nb, obs_nb, s_f, seen, int(i0), int(j0))
    assert np.array_equal(keep_nb, keep_np) and np.array_equal(obs_nb, obs_np)


# ------------------------------------------------------------------ long sequence
def _footprints(rng, shape, n_agents, radius):
    rows, cols = shape
    yy, xx = np.mgrid[0:rows, 0:cols] + 0.5
    keep = np.ones(shape)
    observed = np.zeros(shape, bool)
    for _ in range(n_agents):
        cy, cx = rng.uniform(0, rows), rng.uniform(0, cols)
        d2 = (yy - cy) ** 2 + (xx - cx) ** 2
        fp = d2 <= radius**2
        visible = fp & (rng.random(shape) > 0.05)  # a few occluded cells
        keep *= np.where(visible, 1.0 - 0.3 * np.exp(-d2 / (2 * radius**2)), 1.0)
        observed |= visible
    return 1.0 - keep, keep, observed


@pytest.mark.parametrize("topology", TOPOLOGIES)
@pytest.mark.parametrize("pignistic", [True, False])
def test_long_sequence_does_not_accumulate_error(topology, pignistic):
    """320 ticks of diffuse -> (positive detections) -> negative fusion -> infer, the
    fast state and the oracle state each evolving on its own."""
    rng = np.random.default_rng(2024 + pignistic + 2 * (topology == "hex"))
    shape = (48, 64)
    rows, cols = shape
    hexg = topology == "hex"
    ref_t, ref_f = np.zeros(shape), np.zeros(shape)
    ref_p = np.full(shape, 3.0 / (rows * cols))
    mt, mf, prior = ref_t.copy(), ref_f.copy(), ref_p.copy()
    spare_t, spare_f = np.zeros(shape), np.zeros(shape)
    p_obs, f_val = np.zeros(shape), np.zeros(shape)
    seen = np.zeros(shape, dtype=np.int64)
    worst = {"m_t": 0.0, "m_t_abs": 0.0, "m_f": 0.0, "post": 0.0, "F": 0.0, "F_abs": 0.0}
    for tick in range(320):
        ref_t, ref_f = planner.diffuse(ref_t, ref_f, topology)
        fm.diffuse_t(mt, spare_t, hexg, 0, rows, 0, cols)
        fm.diffuse_f(mf, spare_f, hexg, 0, rows, 0, cols)
        mt, spare_t = spare_t, mt
        mf, spare_f = spare_f, mf
        if tick % 15 == 0:  # a detection: the caller's general path, same on both
            i, j = rng.integers(2, rows - 2), rng.integers(2, cols - 2)
            s_t = np.zeros(shape)
            s_t[i - 2 : i + 3, j - 2 : j + 3] = 0.6
            ref_t, ref_f = planner.fuse_positive(ref_t, ref_f, s_t)
            mt, mf = planner.fuse_positive(mt, mf, s_t)
        s_f, keep, observed = _footprints(rng, shape, 3, rng.uniform(6, 18))
        ref_t, ref_f, ref_p, ref_o, ref_F = _oracle_step(
            ref_t, ref_f, ref_p, s_f, observed, pignistic
        )
        fm.fuse_infer_negative(
            mt, mf, prior, s_f, keep, observed, pignistic, p_obs, f_val, 0, rows, 0, cols, False,
            seen, tick,
        )  # fmt: skip
        _close(mt, ref_t, atol=ATOL_MT_LONG, what=f"tick {tick} m_t")
        _close(mf, ref_f, what=f"tick {tick} m_f")
        _close(prior, ref_p, what=f"tick {tick} posterior")
        _close(p_obs, ref_o, mask=observed, what=f"tick {tick} p_obs")
        _close(f_val, ref_F, atol=ATOL_F, mask=observed, what=f"tick {tick} F")
        big = np.abs(ref_t) > 1e-3  # below, m_t's error is absolute (2**-53 quanta)
        worst["m_t_abs"] = max(worst["m_t_abs"], float(np.max(np.abs(mt - ref_t))))
        worst["F_abs"] = max(worst["F_abs"], float(np.max(np.abs(f_val - ref_F)[observed])))
        checks = (("m_t", mt, ref_t, big), ("m_f", mf, ref_f, ref_f > 0),
                  ("post", prior, ref_p, ref_p > 0),
                  ("F", f_val, ref_F, observed & (np.abs(ref_F) > 1e-3)))  # fmt: skip
        for key, got, ref, m in checks:
            if m.any():
                rel = float(np.max(np.abs(got - ref)[m] / np.abs(ref[m])))
                worst[key] = max(worst[key], rel)
    assert np.count_nonzero(mt) > rows * cols // 4 and np.count_nonzero(mf) > rows * cols // 4
    print(f"{topology} pignistic={pignistic} worst relative errors: {worst}")
    assert max(worst.values()) < 1e-11  # relative (m_t > 1e-3, |F| > 1e-3), or absolute
    zeros_ref, zeros_got = np.count_nonzero(ref_t == 0), np.count_nonzero(mt == 0)
    assert zeros_ref == zeros_got and np.array_equal(mf == 0, ref_f == 0)


def test_free_energy_is_as_accurate_as_numpy_against_a_50_digit_reference():
    """Near F = 0 (literal likelihood, q ~ clip) eq. (27) cancels: numpy and the fast
    path both have ~1e-16 absolute error there; elsewhere both ~1e-15 relative. With
    posteriors near 1 (pignistic likelihood) numpy loses up to ~1e-6 relative (it forms
    ``1 - post`` from the rounded posterior), the fast path stays at ~1e-15."""
    from decimal import Decimal as Dec
    from decimal import localcontext

    rng = np.random.default_rng(21)
    n = 400
    mt = rng.uniform(0, 1e-6, n)
    mf = 1 - mt - np.exp(rng.uniform(np.log(1e-13), np.log(0.9), n))
    s = rng.uniform(0.05, 0.9, n)
    prior = np.exp(rng.uniform(-30, 0, n))
    prior[::4] = 1.0 - 10.0 ** rng.uniform(-12, -3, prior[::4].size)  # posteriors near 1
    obs = np.ones((1, n), bool)
    for pig in (False, True):
        got = _fast_step(mt[None], mf[None], prior[None], s[None], obs, pig)[4][0]
        ref = _oracle_step(mt[None], mf[None], prior[None], s[None], obs, pig)[4][0]
        exact = np.empty(n)
        with localcontext() as ctx:
            ctx.prec = 50
            lo, hi = Dec("1e-12"), 1 - Dec("1e-12")
            for i in range(n):
                t, f, p, sc = Dec(mt[i]), Dec(mf[i]), Dec(prior[i]), Dec(s[i])
                den = 1 - t * sc
                q = (1 + t * (1 - sc) / den - (f + sc * (1 - t - f)) / den) / 2
                lik = (1 - sc) / 2 if pig else Dec(0)
                po = lik * p + (1 - lik) * (1 - p)
                post = lik * p / po if po > 0 else p
                qc, pc, oc = (min(max(v, lo), hi) for v in (q, post, po))
                exact[i] = float(
                    qc * (qc / (pc * oc)).ln() + (1 - qc) * ((1 - qc) / ((1 - pc) * oc)).ln()
                )
        err_fast = np.abs(got - exact)
        err_np = np.abs(ref - exact)
        print(
            f"pignistic={pig}: worst error in ulps of F, fast "
            f"{(err_fast / np.spacing(np.abs(exact))).max():.1f}, numpy "
            f"{(err_np / np.spacing(np.abs(exact))).max():.1f}"
        )
        assert err_fast.max() <= max(2 * err_np.max(), 1e-15, 4 * np.spacing(np.abs(exact)).max())
        big = np.abs(exact) > 1e-2
        rel_fast = (err_fast[big] / np.abs(exact[big])).max()
        rel_np = (err_np[big] / np.abs(exact[big])).max()
        print(
            f"pignistic={pig}: max |F error| fast {err_fast.max():.2e} numpy "
            f"{err_np.max():.2e}; relative (|F| > 0.01) fast {rel_fast:.2e} numpy {rel_np:.2e}"
        )
        assert rel_fast <= max(2 * rel_np, 1e-14)


# ------------------------------------------------------------------ threads, GIL
def test_kernels_are_compiled_nogil_and_without_fastmath():
    for f in (fm.diffuse_t, fm.diffuse_f, fm.diffuse, fm.fuse_infer_negative,
              fm.accumulate_scores, fm.argmin_in_window, fm.deconflict_points):  # fmt: skip
        assert f.targetoptions["nogil"] is True
        assert not f.targetoptions.get("fastmath")
        assert type(f._cache).__name__ == "FunctionCache"  # cache=True


def test_results_are_deterministic_across_runs_and_threads():
    rng = np.random.default_rng(12)
    shape = (90, 120)
    maps = [_masses(rng, shape) for _ in range(4)]
    serial = [_fast_diffuse(mt, mf, "hex") for mt, mf in maps]
    again = [_fast_diffuse(mt, mf, "hex") for mt, mf in maps]
    results = [None] * len(maps)

    def work(k):
        results[k] = _fast_diffuse(*maps[k], "hex")

    threads = [threading.Thread(target=work, args=(k,)) for k in range(len(maps))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for a, b, c in zip(serial, again, results, strict=True):
        for x, y, z in zip(a, b, c, strict=True):
            assert np.array_equal(x, y) and np.array_equal(x, z)


# ------------------------------------------------------------------ argmin, deconflict
def _numpy_argmin(f, observed, footprint, i0, j0):
    h, w = footprint.shape
    mask = footprint & observed[i0 : i0 + h, j0 : j0 + w]
    if not mask.any():
        return -1, np.inf
    masked = np.where(mask, f[i0 : i0 + h, j0 : j0 + w], np.inf)
    k = int(np.argmin(masked))
    return k, masked.flat[k]


def test_argmin_in_window_is_numpys_argmin_including_ties_zeros_and_nan():
    rng = np.random.default_rng(16)
    shape = (30, 40)
    for trial in range(300):
        f = rng.uniform(-1.0, 5.0, shape)
        if trial % 3 == 0:
            f = np.round(f, 1)  # many ties: the first in row-major order wins
        if trial % 5 == 0:
            f[rng.random(shape) < 0.2] = rng.choice([0.0, -0.0, np.inf, -np.inf])
        if trial % 11 == 0:
            f.flat[rng.integers(f.size)] = np.nan
        observed = rng.random(shape) < rng.uniform(0.0, 1.0)
        i0, j0 = int(rng.integers(0, 20)), int(rng.integers(0, 30))
        h, w = int(rng.integers(1, 31 - i0)), int(rng.integers(1, 41 - j0))
        footprint = rng.random((h, w)) < 0.8
        footprint.flags.writeable = False
        got = fm.argmin_in_window(f, observed, footprint, i0, j0)
        ref = _numpy_argmin(f, observed, footprint, i0, j0)
        assert got[0] == ref[0], trial
        assert np.array_equal(np.float64(got[1]), np.float64(ref[1]), equal_nan=True)
        assert np.signbit(got[1]) == np.signbit(ref[1])


def _numpy_deconflict(waypoints, min_separation_m, grid, iterations=100):
    """The passes of planner.routing.deconflict as numpy complex-array statements (its
    implementation before it was compiled)."""
    pts = np.array(waypoints, dtype=float)
    n = pts.shape[0]
    z = pts[:, 0] + 1j * pts[:, 1]
    upper = np.triu(np.ones((n, n), dtype=bool), k=1)
    lo_x, hi_x = 0.5 * grid.cell_m, grid.width_m - 0.5 * grid.cell_m
    lo_y, hi_y = 0.5 * grid.cell_m, grid.height_m - 0.5 * grid.cell_m
    for _ in range(iterations):
        delta = z[None, :] - z[:, None]
        dist = np.abs(delta)
        short = dist < min_separation_m - 1e-6
        short &= upper
        if not short.any():
            break
        a, b = np.nonzero(short)
        gap = dist[a, b]
        apart = gap > 1e-9
        direction = np.where(apart, delta[a, b] / np.where(apart, gap, 1.0), 1.0)
        push = (0.5 * (min_separation_m - gap) + 1e-6) * direction
        moves = np.zeros(n, dtype=complex)
        np.add.at(moves, a, -push)
        np.add.at(moves, b, push)
        z = z + moves
        z = np.clip(z.real, lo_x, hi_x) + 1j * np.clip(z.imag, lo_y, hi_y)
    return np.column_stack([z.real, z.imag])


def test_deconflict_is_bit_for_bit_the_numpy_passes():
    rng = np.random.default_rng(17)
    grid = Grid.from_extent(580.0, 380.0, 1.0)
    for trial in range(400):
        n = int(rng.integers(2, 14))
        if trial % 3 == 0:  # crowded: many passes
            w = rng.uniform([200.0, 150.0], [260.0, 200.0], size=(n, 2))
        else:
            w = rng.uniform([0.0, 0.0], [580.0, 380.0], size=(n, 2))
        if trial % 7 == 0:
            w[1] = w[0]  # coincident points go east
        if trial % 13 == 0:
            w[:, 0] = 0.5  # against the edge
        sep = float(rng.uniform(5.0, 80.0))
        got = deconflict(w, sep, grid)
        assert np.array_equal(got, _numpy_deconflict(w, sep, grid)), trial


# ------------------------------------------------------------------ the map itself
def test_map_pipelined_in_threads_equals_the_sequential_map():
    """start_diffusion() in worker threads (any number) gives the same bits as the plain
    order, whenever it is called."""
    from uavsim.models.sensor import SensorParams, observation_scores

    grid = Grid.from_extent(160.0, 110.0, 1.0)
    maps = {n: planner.EvidenceMap(grid, threads=n, assumed_targets=3) for n in (1, 2, 4)}
    rng = np.random.default_rng(18)
    try:
        for tick in range(40):
            pos = [np.array([30.0 + 2.5 * tick, 40.0]), np.array([130.0 - 2.0 * tick, 70.0])]
            est = rng.uniform(20, 140, size=(1, 2)) if tick % 4 == 0 else None
            sws = [observation_scores(grid, SensorParams(), p, 30.0, est) for p in pos]
            for n, em in maps.items():
                if n > 1 and tick % 3 != 1:
                    em.start_diffusion()  # as a mission does before its physics
                    em.start_diffusion()  # a second call is a no-op
                em.update(sws)
            ref = maps[1]
            for em in maps.values():
                for name in ("m_t", "m_f", "posterior", "free_energy", "last_seen"):
                    assert np.array_equal(getattr(em, name), getattr(ref, name)), name
                assert np.array_equal(em.argmin_xy, ref.argmin_xy, equal_nan=True)
    finally:
        for em in maps.values():
            em.close()


def test_map_over_a_long_team_mission_stays_within_1e9_of_the_public_equations():
    """300 ticks, three agents crossing a 120 x 90 map with detections: the map (fast
    path) and the public functions composed, each evolving on its own."""
    from uavsim.models.sensor import SensorParams, observation_scores

    grid = Grid.from_extent(120.0, 90.0, 1.0)
    em = planner.EvidenceMap(grid, assumed_targets=2)
    ref_t, ref_f = np.zeros(grid.shape), np.zeros(grid.shape)
    ref_p = np.full(grid.shape, 2 / grid.rows / grid.cols)
    rng = np.random.default_rng(19)
    targets = np.array([[40.0, 30.0], [85.0, 60.0]])
    peak_t = peak_post = 0.0
    for tick in range(300):
        sws = []
        for k in range(3):
            phase = 0.02 * tick + 2.1 * k
            pos = np.array([60.0 + 45.0 * np.cos(phase), 45.0 + 35.0 * np.sin(1.3 * phase)])
            seen = np.hypot(*(targets - pos).T) <= 15.0
            est = targets[seen] + rng.normal(0.0, 0.3, size=(int(seen.sum()), 2))
            sws.append(observation_scores(grid, SensorParams(), pos, 15.0, est))
        em.update(sws)
        ref_t, ref_f = planner.diffuse(ref_t, ref_f)
        neg = np.ones(grid.shape)
        pos_keep = np.ones(grid.shape)
        observed = np.zeros(grid.shape, dtype=bool)
        for sw in sws:
            neg[sw.window.slices] *= 1 - sw.s_f
            pos_keep[sw.window.slices] *= 1 - sw.s_t
            observed[sw.window.slices] |= sw.observed
        s_t, s_f = 1 - pos_keep, 1 - neg
        ref_t, ref_f = planner.fuse_positive(ref_t, ref_f, s_t)
        ref_t, ref_f = planner.fuse_negative(ref_t, ref_f, s_f)
        conflict = 1 - s_t * s_f
        lik = 0.5 * (1 + s_t * (1 - s_f) / conflict - s_f * (1 - s_t) / conflict)
        post, p_obs = planner.bayes_update(ref_p, lik)
        ref_p = np.where(observed, post, ref_p)
        ref_fe = planner.free_energy(planner.pignistic(ref_t, ref_f), ref_p, p_obs)
        _close(em.m_t, ref_t, atol=ATOL_MT_LONG, what=f"tick {tick} m_t")
        _close(em.m_f, ref_f, what=f"tick {tick} m_f")
        _close(em.posterior, ref_p, what=f"tick {tick} posterior")
        fe = em.free_energy
        assert np.array_equal(np.isfinite(fe), observed)
        _close_f(fe, ref_fe, em, ref_t, ref_f, ref_p, p_obs, observed, f"tick {tick}")
        peak_t = max(peak_t, float(em.m_t.max()))
        peak_post = max(peak_post, float(em.posterior.max()))
    assert peak_t > 0.3 and np.count_nonzero(em.m_f) > 0  # targets were held
    assert peak_post > 1.0 - 1e-6  # on the targets' cells, where F is ill-conditioned


def _close_f(fe, ref_fe, em, ref_t, ref_f, ref_p, ref_pobs, observed, what):
    """F of the map against the oracle's, relative 1e-9 plus what F's own condition
    number makes of the two states' differences (each already checked to 1e-9) and of
    one rounding of ``post`` and ``q`` near 1.

    Near a posterior (or ``q``) of 1, eq. (27) needs ``1 - post``: a float near 1 holds
    it only to 2**-53 absolute, i.e. 1e-6 relative when ``1 - post = 1e-10``, in the
    oracle as in the fast path (which computes ``1 - post`` more accurately, from
    ``1 - prior``: see the 50-digit test above). So the bound adds the first-order
    propagation ``|dF/dpost| (|d post| + 8 eps) + |dF/dq| (|d q| + 8 eps) +
    |d p(phi)| / p(phi)``; away from 0 and 1 it is ~1e-15 and the check is relative.
    """
    eps = np.finfo(float).eps
    lo, hi = 1e-12, 1.0 - 1e-12
    q_ref = np.clip(planner.pignistic(ref_t, ref_f), lo, hi)
    q_fast = np.clip(em.q_t, lo, hi)
    p_c = np.clip(ref_p, lo, hi)
    d_post = np.abs(np.clip(em.posterior, lo, hi) - p_c)
    d_q = np.abs(q_fast - q_ref)
    d_pobs = np.abs(em.p_obs - ref_pobs) / np.clip(ref_pobs, lo, hi)
    dfd_post = np.abs((1 - q_ref) / (1 - p_c) - q_ref / p_c)
    dfd_q = np.abs(np.log(q_ref / (1 - q_ref)) - np.log(p_c / (1 - p_c)))
    cond = dfd_post * (d_post + 8 * eps) + dfd_q * (d_q + 8 * eps) + d_pobs
    err = np.abs(fe - ref_fe)[observed]
    bound = (RTOL * np.abs(ref_fe) + ATOL_F + cond)[observed]
    bad = ~(err <= bound)
    assert not bad.any(), f"{what} F: {bad.sum()} cells out of tolerance"
    well = observed & (np.minimum(p_c, 1 - p_c) > 1e-6) & (np.minimum(q_ref, 1 - q_ref) > 1e-6)
    _close(fe, ref_fe, atol=ATOL_F, mask=well, what=f"{what} F, well-conditioned cells")


def test_numba_is_imported_only_when_a_map_is_built():
    """``import planner``, ``import uavsim`` and the CLI's parser stay free of numba's
    0.3-0.5 s import; building an EvidenceMap loads it."""
    import subprocess
    import sys

    code = (
        "import sys, planner, uavsim, uavsim.cli, models.sensor\n"
        "uavsim.cli.build_parser()\n"
        "assert 'numba' not in sys.modules, 'numba imported too early'\n"
        "from models.grid import Grid\n"
        "planner.EvidenceMap(Grid(rows=3, cols=3, cell_m=1.0))\n"
        "assert 'numba' in sys.modules\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
