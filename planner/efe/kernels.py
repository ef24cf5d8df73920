r"""Compiled kernels of :class:`uavsim.planner.efe.EfePlanner`: one agent's policies scored in
a few fused loops.

:func:`uavsim.planner.efe.footprint.one_step_numpy` and
:func:`uavsim.planner.efe.horizon.future_value_numpy` state the planner's equations in
plain numpy (policies x footprint samples as flat vectors, the binary entropies with
``log``/``log1p``, one masked ``exp`` per team-mate); that implementation stays as the
oracle (``EfePlanner.compiled = False``) and ``tests/test_efe_kernels.py`` checks these
kernels against it (``G``, the epistemic and the pragmatic sums to <= 1e-9 relative, on
random maps, team-mates, occluders and footprints over the map's edges). The kernels:

``predictive_table(m_t, m_f, last_seen, alpha, now, out)``
    every cell's predictive probability of a detection at tick ``now``, once per tick
    and retention (shared by the agents' calls of ``epistemic``).
``epistemic(nx, ny, kvec, radius, cell, predictive, vis, use_vis, mates, seen,
per_sample, out)``
    the expected information gain of every policy over its footprint lattice.
``pragmatic(nx, ny, radius, cell, m_t, last_seen, vis, use_vis, alpha, now, mates,
cells, i0, i1, j0, j1, out)``
    ``sum alpha m_t v w (team miss)`` of every policy over the cells of a window with
    ``m_t`` above the floor (times the preference, outside): ``cells`` lists the map's
    cells above the floor (flat, row order; found once per view by numpy, shared by the
    agents), of which the kernel sums those in the window's rows ``[i0, i1)``.
``share_denominators(d_all, nearest, length, out)``
    the denominators of the team's soft shares of the horizon's goals (once per view).
``goal_values(gx, gy, value, den, nearest, share, px, py, length, val, lnv)``
    one agent's (shared) value of every goal and its logarithm (once per agent and tick).
``horizon(nx, ny, gx, gy, val, lnv, length, out)``
    the horizon term: the best goal's value discounted by its distance.
``branch_moves(here, moves, lo, x_hi, y_hi, cell, rows, cols, window_radius, team,
team_now, reachable2, nadirs, near, near_now, bounds)``
    a search's kept branches moved by every later move, their window and the
    team-mates' looks they can meet (the bookkeeping of one depth, in one call).
``clearance(ox, oy, px, py, dirs, lengths, out)``
    the least distance from every policy's straight step to another agent.
``learn_visibility(seen, hidden, vis, blocked, footprint, observed, i0, j0, partial)``
    one agent's look into the visibility counts and the learned visibility.

Where the time went and what replaces it (per agent and tick on ``paper-swarm``: 49
policies x 317 lattice samples, ~4 team-mates within reach, ~500 cells above the
``m_t`` floor):

- *Fewer logarithms.* With ``phi(x) = x ln x`` and ``q`` the team-mates' miss
  probability of a sample (1 without one), ``W1 = 1 - q (1 - w)``, ``W0 = 1 - q``, the
  marginal gain ``I(p, W1) - I(p, W0)`` (``I(p, w) = H_b(p w) - p H_b(w)``) is, exactly,

  .. math::

      -p q w \ln p - \phi(1 - p W_1) + \phi(1 - p W_0)
      + p \big(q\, \phi(1 - w) - w\, \phi(q)\big),

  (``phi(p W) - p phi(W) = p W ln p`` for both terms, and ``phi(q (1-w)) - phi(q) =
  q phi(1-w) - w phi(q)``): four logarithms instead of eight, two without a team-mate
  (``q = 1``), and ``phi(1 - w)`` is a constant of the lattice where the cell is fully
  visible. The logarithms and exponentials are :mod:`uavsim.planner.fast.arith`'s branch-free
  polynomial ones (<= 1 ulp; numba's own are scalar libm calls on this machine, 5-10x
  slower than numpy's vectorised ones), written so that the entropy loop vectorises.
- *No exponential per (sample, team-mate).* The lattice of a footprint is a product of
  one row and one column offset, so a team-mate's ``exp(-o^2 / 2 r^2)`` is the product of
  a per-column and a per-row factor: ``2 (2 n + 1)`` exponentials per (policy, mate)
  instead of one per sample. The test ``o^2 <= r^2`` of whether the sample is in the
  mate's disc is computed exactly as the oracle does, so the same samples count.
- *Retention by table.* ``alpha = exp(-age / T)`` for an integer age is read from a
  table of ``exp(-a / T)``, ``a = 0..now``, computed by numpy once per tick and radius.
- *The predictive probability by table.* A sample's ``p = (1 + alpha (m_t - m_f)) / 2``
  is that of its cell: computed for every cell once per tick and retention
  (:func:`predictive_table`, 0.2-0.4 ms on the paper's map) instead of at every sample of
  every call (some thirty calls per tick on ``paper-swarm``), the sample loop reads one
  array where it read four (``m_t``, ``m_f``, ``last_seen`` and the retention table).
  The same expression on the same operands: the same bits. Measured, ``epistemic``
  alone: 216 against 282 us per call.
- *The horizon term's maximum* ``max_g V_g exp(-d_g / L)`` is that of
  ``ln V_g - d_g / L``: one logarithm per goal, a square root per (policy, goal), one
  exponential per policy (of the best goal, as the oracle computes it).
- *The goals' shares once.* The soft split's denominators depend on the team only, so
  they are computed once per view (:func:`share_denominators`), and an agent's value of
  every goal once per tick (:func:`goal_values`), not at each of the three depths of
  its search: the split was two thirds of the term's time (41 of 64 us per call on
  ``paper-swarm``: 345 goals x 10 agents).

Results equal the oracle's up to the last bits (sums in the same order, products and
logarithms rearranged as above; the measured worst relative difference on the tests'
random cases is 2e-15). Arrays are whole C-contiguous grids (``last_seen`` int64, the
map's arrays read-only views), policies as separate ``x`` and ``y`` vectors, blocks as
Python ints, so one specialisation serves every call; :func:`warm_up` loads (or
compiles, the first time on a machine, a few seconds) exactly those signatures. numba
is imported only when a planner first scores a policy
(:func:`uavsim.planner.efe.compiled.load_kernels`), never by importing the planner.
Every kernel releases the GIL; no fastmath, so the results are deterministic.
"""

from __future__ import annotations

import numpy as np
from numba import njit

# the polynomial exp/log of the evidence map's kernels: branch-free, <= 1 ulp, inlined
from uavsim.planner.fast.arith import (
    INLINE,
    JIT,
    poly_exp,
    poly_log0,
    poly_log_normal,
    poly_log_pair,
)

__all__ = [
    "branch_moves",
    "clearance",
    "epistemic",
    "goal_values",
    "horizon",
    "learn_visibility",
    "pragmatic",
    "predictive_table",
    "share_denominators",
    "warm_up",
]


_TINY = 2.2250738585072014e-308  # smallest normal float64


@njit(**INLINE)
def _normal(x):
    """``x`` if it is a normal positive number, else 1 (whose logarithm is 0): with it
    ``x ln x`` is 0 at 0 (and below 1e-305 for a subnormal ``x``) with no branch."""
    return x if x >= _TINY else 1.0


@njit(**INLINE)
def _phi(x):
    """``x ln x`` for ``x >= 0``, 0 at 0."""
    return x * poly_log_normal(_normal(x))


@njit(**INLINE)
def _phi_pair(x, y):
    """``(x ln x, y ln y)`` with one division."""
    lx, ly = poly_log_pair(_normal(x), _normal(y))
    return x * lx, y * ly


@njit(**INLINE)
def _age_index(now, last, size):
    """Index of the retention table for a cell last seen at tick ``last``."""
    a = now - last
    a = a if a > 0 else 0
    return a if a < size else size - 1


@njit(**JIT)
def predictive_table(m_t, m_f, last_seen, alpha, now, out):
    """Every cell's predictive probability of a detection, into ``out`` (shape of ``m_t``):
    ``p = (1 + alpha (m_t - m_f)) / 2``, ``alpha`` read from the retention table by the
    cell's age at tick ``now`` (the evidence retained since the cell was last seen)."""
    mt_flat = m_t.reshape(-1)
    mf_flat = m_f.reshape(-1)
    last_flat = last_seen.reshape(-1)
    out_flat = out.reshape(-1)
    n_age = alpha.size
    for c in range(mt_flat.size):  # vectorises (a gather from the table)
        a = alpha[_age_index(now, last_flat[c], n_age)]
        out_flat[c] = 0.5 * (1.0 + a * (mt_flat[c] - mf_flat[c]))


@njit(**JIT)
def epistemic(
    nx, ny, kvec, radius, cell, predictive, vis, use_vis, mates, seen, per_sample, out
):  # fmt: skip
    """Expected information gain of every policy [nats], into ``out`` (shape (P,)).

    ``nx, ny`` (P,): the policies' nadirs [m]; ``kvec`` (2n+1,): the lattice's row and
    column offsets [m] (the samples are the points ``(kvec[b], kvec[a])`` within
    ``radius`` of the nadir, in row order, as the oracle's ``meshgrid``); ``mates``
    (M, 2): the nadirs of the earlier looks that see with the footprint's profile ``w``
    (team-mates) [m]; ``seen`` (P, S, 2): per policy, the nadirs of earlier looks that
    resolve every visible cell of their disc (the agent's own earlier plan steps) [m];
    ``predictive`` (rows, cols): every cell's predictive probability of a detection
    (:func:`predictive_table`).
    """
    rows, cols = predictive.shape
    p_flat = predictive.reshape(-1)
    vis_flat = vis.reshape(-1)
    n_pol = nx.size
    k1 = kvec.size
    r2 = radius * radius
    two_r2 = 2.0 * radius * radius
    inv = 1.0 / (2.0 * radius * radius)
    n_mates = mates.shape[0]
    n_seen = seen.shape[1]
    # the lattice cut to the disc, row by row: row r holds the columns b0[r] .. b0[r] +
    # (start[r + 1] - start[r]) - 1 of lattice row a[r] (a disc's row is an interval)
    s_w = np.empty(k1 * k1)
    s_phi = np.empty(k1 * k1)
    row_a = np.empty(k1, np.int64)
    row_b0 = np.empty(k1, np.int64)
    row_start = np.empty(k1 + 1, np.int64)
    n = 0
    n_rows = 0
    for a in range(k1):
        dy = kvec[a]
        start = n
        for b in range(k1):
            dx = kvec[b]
            d2 = dx * dx + dy * dy
            if d2 <= r2:
                if n == start:
                    row_b0[n_rows] = b
                w = poly_exp(-d2 / two_r2)
                s_w[n] = w
                s_phi[n] = _phi(1.0 - w)
                n += 1
        if n > start:
            row_a[n_rows] = a
            row_start[n_rows] = start
            n_rows += 1
    row_start[n_rows] = n
    buf_p = np.empty(n)
    buf_w = np.empty(n)
    buf_v = np.empty(n)
    buf_q = np.empty(n)
    buf_phi = np.empty(n)
    buf_g = np.empty(n)
    col = np.empty(k1, np.int64)
    cidx = np.empty(n, np.int64)
    onmap = np.empty(n, np.bool_)
    ex = np.empty(k1)
    dx2 = np.empty(k1)
    reach2 = 4.0 * r2 * (1.0 + 1e-9) + 1e-9  # beyond, two discs of radius r cannot meet
    for p in range(n_pol):
        px = nx[p]
        py = ny[p]
        for b in range(k1):
            col[b] = np.int64(np.floor((px + kvec[b]) / cell))
        # 1. gather: the predictive probability, w and v of every sample
        partial = False
        for r in range(n_rows):
            i = np.int64(np.floor((py + kvec[row_a[r]]) / cell))
            s0 = row_start[r]
            b0 = row_b0[r] - s0
            s1 = row_start[r + 1]
            if 0 <= i < rows:
                base = i * cols
                for s in range(s0, s1):
                    j = col[b0 + s]
                    on = 0 <= j < cols
                    cidx[s] = base + j if on else 0
                    onmap[s] = on
            else:
                for s in range(s0, s1):
                    cidx[s] = 0
                    onmap[s] = False
        for s in range(n):
            c = cidx[s]
            pp = p_flat[c]
            v = vis_flat[c] if use_vis else 1.0
            on = onmap[s]
            buf_p[s] = pp if on else 0.5
            buf_v[s] = v if on else 0.0
            buf_q[s] = 1.0
        for s in range(n):
            w = s_w[s] * buf_v[s]
            buf_w[s] = w
            partial |= buf_v[s] != 1.0 and buf_v[s] != 0.0
        if partial:
            for s in range(n):
                buf_phi[s] = _phi(1.0 - buf_w[s])
        else:
            for s in range(n):
                buf_phi[s] = s_phi[s] if buf_v[s] == 1.0 else 0.0
        # 2. the team-mates' miss probability, prod (1 - v w_o), on the samples in their discs
        shared = False
        for m in range(n_mates):
            mx = mates[m, 0]
            my = mates[m, 1]
            ddx = px - mx
            ddy = py - my
            if ddx * ddx + ddy * ddy > reach2:
                continue
            shared = True
            for b in range(k1):
                d = (px + kvec[b]) - mx
                dx2[b] = d * d
                ex[b] = poly_exp(-(d * d) * inv)
            for r in range(n_rows):
                d = (py + kvec[row_a[r]]) - my
                dy2 = d * d
                if dy2 > r2:
                    continue
                ey = poly_exp(-dy2 * inv)
                s0 = row_start[r]
                b0 = row_b0[r] - s0
                for s in range(s0, row_start[r + 1]):
                    b = b0 + s
                    f = 1.0 - buf_v[s] * (ex[b] * ey)
                    buf_q[s] *= f if dx2[b] + dy2 <= r2 else 1.0
        # ... and the earlier looks that resolve their discs: miss only where hidden
        # Same reach test as the mates' loop above, another miss (hard, where hidden).
        for m in range(n_seen):
            mx = seen[p, m, 0]
            my = seen[p, m, 1]
            ddx = px - mx
            ddy = py - my
            if ddx * ddx + ddy * ddy > reach2:
                continue
            shared = True
            for r in range(n_rows):
                d = (py + kvec[row_a[r]]) - my
                dy2 = d * d
                if dy2 > r2:
                    continue
                s0 = row_start[r]
                b0 = row_b0[r] - s0
                for s in range(s0, row_start[r + 1]):
                    e = (px + kvec[b0 + s]) - mx
                    buf_q[s] *= (1.0 - buf_v[s]) if e * e + dy2 <= r2 else 1.0
        # 3. the gain of every sample (branch-free loops: they vectorise)
        if shared:
            for s in range(n):
                pp = buf_p[s]
                w = buf_w[s]
                q = buf_q[s]
                lnp = poly_log_normal(_normal(pp))
                f1, f0 = _phi_pair(1.0 - pp * (1.0 - q * (1.0 - w)), 1.0 - pp * (1.0 - q))
                buf_g[s] = ((f0 - f1) - pp * (q * w) * lnp) + pp * (q * buf_phi[s] - w * _phi(q))
        else:
            for s in range(n):
                pp = buf_p[s]
                w = buf_w[s]
                lp, l1 = poly_log_pair(_normal(pp), _normal(1.0 - pp * w))
                buf_g[s] = (pp * buf_phi[s] - (1.0 - pp * w) * l1) - (pp * w) * lp
        # 4. the sum over samples, in order
        acc = 0.0
        for s in range(n):
            acc += buf_g[s]
        out[p] = acc * per_sample


@njit(**JIT)
def pragmatic(
    nx, ny, radius, cell, m_t, last_seen, vis, use_vis, alpha, now, mates, cells, i0, i1,
    j0, j1, out,
):  # fmt: skip
    """``sum_c alpha_c m_t,c v_c w_uc (team miss)`` of every policy ``u``, into ``out``.

    Over the cells of ``cells`` (flat indices in row order: the map's cells above the
    ``m_t`` floor) in the window's rows ``[i0, i1)`` (found by bisection) whose column
    lies in ``[j0, j1)``; ``w_uc = exp(-e^2 / 2 r^2)`` within the disc, 0 outside.
    """
    cols = m_t.shape[1]
    k0 = np.searchsorted(cells, i0 * cols)
    k1 = np.searchsorted(cells, i1 * cols)
    mt_flat = m_t.reshape(-1)
    last_flat = last_seen.reshape(-1)
    vis_flat = vis.reshape(-1)
    n_pol = nx.size
    n_age = alpha.size
    n_mates = mates.shape[0]
    r2 = radius * radius
    inv = 1.0 / (2.0 * radius * radius)
    for p in range(n_pol):
        out[p] = 0.0
    for k in range(k0, k1):
        c = cells[k]
        i = c // cols
        j = c - i * cols
        if j < j0 or j >= j1:
            continue
        cy = (i + 0.5) * cell
        cx = (j + 0.5) * cell
        coef = mt_flat[c] * alpha[_age_index(now, last_flat[c], n_age)]
        v = vis_flat[c] if use_vis else 1.0
        if n_mates:
            q = 1.0
            for m in range(n_mates):
                dx = cx - mates[m, 0]
                dy = cy - mates[m, 1]
                o2 = dx * dx + dy * dy
                if o2 <= r2:
                    q *= 1.0 - v * poly_exp(-o2 * inv)
            coef = coef * q
        for p in range(n_pol):  # independent accumulators: vectorises over policies
            ex = cx - nx[p]
            ey = cy - ny[p]
            e2 = ex * ex + ey * ey
            we = poly_exp(-e2 * inv)
            we = we if e2 <= r2 else 0.0
            out[p] += (we * v) * coef


@njit(**JIT)
def share_denominators(d_all, nearest, length, out):
    """``sum_a exp(-(d_all[g, a] - nearest_g) / L)`` of every goal ``g``, into ``out``
    (shape (G,)): the denominator of every agent's soft share of the goal (``d_all``
    (G, n) the goals' distances to the team members [m], ``nearest`` the least per goal,
    ``length`` ``L`` [m]); the same for every agent of a view."""
    n_team = d_all.shape[1]
    for g in range(d_all.shape[0]):
        den = 0.0
        for a in range(n_team):
            den += poly_exp(-(d_all[g, a] - nearest[g]) / length)
        out[g] = den


@njit(**JIT)
def goal_values(gx, gy, value, den, nearest, share, px, py, length, val, lnv):
    """One agent's value of every goal, ``V'_g``, into ``val``, and ``ln V'_g`` (``-inf``
    where it is 0) into ``lnv``.

    ``V'_g = V_g exp(-(d_self,g - nearest_g) / L) / den_g`` when ``share`` (the soft
    nearest-agent split; ``den`` from :func:`share_denominators`, ``d_self,g`` the
    distance from the agent's position ``(px, py)`` [m]), else ``V_g``.
    """
    for g in range(value.size):
        v = value[g]
        if share:
            dx = gx[g] - px
            dy = gy[g] - py
            d_self = np.sqrt(dx * dx + dy * dy)
            v = v * (poly_exp(-(d_self - nearest[g]) / length) / den[g])
        val[g] = v
        lnv[g] = poly_log0(v) if v > 0.0 else -np.inf


@njit(**JIT)
def horizon(nx, ny, gx, gy, val, lnv, length, out):
    """``max_g V'_g exp(-d(x_u, g) / L)`` of every policy, into ``out`` (shape (P,)).

    ``val`` and ``lnv``: the agent's value of every goal and its logarithm
    (:func:`goal_values`).
    """
    n_goal = val.size
    n_pol = nx.size
    best = np.full(n_pol, -np.inf)
    arg = np.full(n_pol, -1, np.int64)
    inv_l = 1.0 / length
    for g in range(n_goal):
        if lnv[g] == -np.inf:
            continue
        lg = lnv[g]
        cx = gx[g]
        cy = gy[g]
        for p in range(n_pol):  # vectorises over policies
            dx = nx[p] - cx
            dy = ny[p] - cy
            score = lg - np.sqrt(dx * dx + dy * dy) * inv_l
            better = score > best[p]
            best[p] = score if better else best[p]
            arg[p] = g if better else arg[p]
    for p in range(n_pol):
        g = arg[p]
        if g < 0:
            out[p] = 0.0
        else:
            dx = nx[p] - gx[g]
            dy = ny[p] - gy[g]
            out[p] = val[g] * poly_exp(-np.sqrt(dx * dx + dy * dy) / length)


@njit(**INLINE)
def _near_any(looks, here, reachable2, out):
    """Whether each look is closer than ``sqrt(reachable2)`` to one of ``here``."""
    for m in range(looks.shape[0]):
        hit = False
        for b in range(here.shape[0]):
            dx = looks[m, 0] - here[b, 0]
            dy = looks[m, 1] - here[b, 1]
            hit |= dx * dx + dy * dy < reachable2
        out[m] = hit


@njit(**JIT)
def branch_moves(
    here, moves, lo, x_hi, y_hi, cell, rows, cols, window_radius, team, team_now,
    reachable2, nadirs, near, near_now, bounds,
):  # fmt: skip
    """Every branch's end ``here`` (B, 2) moved by every move (K', 2) and clipped to
    ``[lo, x_hi] x [lo, y_hi]``, into ``nadirs`` (B K', 2); the block of the branches'
    windows of ``window_radius``, into ``bounds`` ``(i0, i1, j0, j1)`` (zeros when every
    window is empty); whether each look of ``team`` and ``team_now`` is closer than
    ``sqrt(reachable2)`` to one of ``here``, into ``near`` and ``near_now``. The
    operations of ``Grid.clip_xy``, ``Grid.bounding_window_of`` and the look filter of
    :func:`uavsim.planner.efe.lookahead.branch_moves_numpy`, in their order, with numpy's
    ``maximum``/``minimum`` (a NaN end gives NaN nadirs and no window, as there)."""
    n_b = here.shape[0]
    n_m = moves.shape[0]
    for b in range(n_b):
        for k in range(n_m):
            x = here[b, 0] + moves[k, 0]
            y = here[b, 1] + moves[k, 1]
            nadirs[b * n_m + k, 0] = np.minimum(np.maximum(x, lo), x_hi)
            nadirs[b * n_m + k, 1] = np.minimum(np.maximum(y, lo), y_hi)
    found = False
    i_lo, i_hi, j_lo, j_hi = 0.0, 0.0, 0.0, 0.0
    for b in range(n_b):
        x = here[b, 0]
        y = here[b, 1]
        j0 = np.maximum(0.0, np.ceil((x - window_radius) / cell - 0.5))
        j1 = np.minimum(float(cols), np.floor((x + window_radius) / cell - 0.5) + 1)
        i0 = np.maximum(0.0, np.ceil((y - window_radius) / cell - 0.5))
        i1 = np.minimum(float(rows), np.floor((y + window_radius) / cell - 0.5) + 1)
        if i1 > i0 and j1 > j0:
            if not found:
                i_lo, i_hi, j_lo, j_hi = i0, i1, j0, j1
                found = True
            else:
                i_lo = min(i_lo, i0)
                i_hi = max(i_hi, i1)
                j_lo = min(j_lo, j0)
                j_hi = max(j_hi, j1)
    bounds[0] = np.int64(i_lo)
    bounds[1] = np.int64(i_hi)
    bounds[2] = np.int64(j_lo)
    bounds[3] = np.int64(j_hi)
    _near_any(team, here, reachable2, near)
    _near_any(team_now, here, reachable2, near_now)


@njit(**JIT)
def clearance(ox, oy, px, py, dirs, lengths, out):
    """Least distance from every policy's straight step to the points ``(ox, oy)`` [m].

    The step of policy ``k`` runs from ``(px, py)`` along ``dirs[k]`` for
    ``lengths[k]``; ``+inf`` without points.
    """
    n_pol = lengths.size
    for k in range(n_pol):
        dx = dirs[k, 0]
        dy = dirs[k, 1]
        best = np.inf
        for m in range(ox.size):
            rx = ox[m] - px
            ry = oy[m] - py
            along = rx * dx + ry * dy
            along = min(max(along, 0.0), lengths[k])
            ex = rx - along * dx
            ey = ry - along * dy
            d = np.sqrt(ex * ex + ey * ey)
            if d < best:
                best = d
        out[k] = best


@njit(**JIT)
def learn_visibility(seen, hidden, vis, blocked, footprint, observed, i0, j0, partial):
    """Count one look (cells inside ``footprint``, seen if ``observed``; both uint8
    views of the window's masks) into ``seen`` / ``hidden`` at ``(i0, j0)`` and update
    ``vis = (s + 1) / (s + h + 1)`` (0 where
    ``blocked``) on those cells; returns the number of cells counted hidden.

    A cell never hidden and not blocked keeps ``vis = (s + 1) / (s + 1) = 1`` exactly, so
    only the others are recomputed, and none when no cell of the map was ever hidden or
    blocked (``partial`` false) and none is in this look.
    """
    h, w = footprint.shape
    n_hidden = 0
    for a in range(h):  # branch-free on rows of the window: vectorises
        seen_row = seen[i0 + a, j0 : j0 + w]
        hidden_row = hidden[i0 + a, j0 : j0 + w]
        f_row = footprint[a]
        o_row = observed[a]
        for b in range(w):
            f = f_row[b]
            o = o_row[b]
            seen_row[b] += f & o
            miss = f & (1 - o)
            hidden_row[b] += miss
            n_hidden += miss
    if not (partial or n_hidden > 0):
        return n_hidden
    for a in range(h):
        i = i0 + a
        for b in range(w):
            j = j0 + b
            if footprint[a, b] and (hidden[i, j] > 0 or blocked[i, j]):
                s = seen[i, j]
                vis[i, j] = 0.0 if blocked[i, j] else (s + 1.0) / ((s + hidden[i, j]) + 1.0)
    return n_hidden


def warm_up() -> None:
    """Load (or compile, the first time on a machine) every kernel for exactly the
    argument types :class:`~uavsim.planner.efe.EfePlanner` passes (the map's read-only grids,
    its own writable ones, Python ints and floats), so that no mission compiles
    mid-flight."""

    def ro(a: np.ndarray) -> np.ndarray:
        a = a.view()
        a.flags.writeable = False
        return a

    z = np.zeros((4, 4))
    last = ro(np.zeros((4, 4), dtype=np.int64))
    vis = np.ones((4, 4))
    v1 = np.zeros(3)
    mates = np.zeros((1, 2))
    kvec = np.array([-1.0, 0.0, 1.0])
    alpha = np.ones(3)
    out = np.zeros(3)
    seen = np.zeros((3, 1, 2))
    table = np.zeros((4, 4))
    predictive_table(ro(z), ro(z), last, alpha, 2, table)
    epistemic(v1, v1, kvec, 1.0, 1.0, ro(table), vis, True, mates, seen, 1.0, out)
    cells = np.zeros(2, dtype=np.int64)
    pragmatic(v1, v1, 1.0, 1.0, ro(z), last, vis, True, alpha, 2, mates, cells, 0, 2, 0, 4, out)
    share_denominators(np.ones((3, 2)), v1, 1.0, out)
    goal_values(v1, v1, v1, v1, v1, True, 0.0, 0.0, 1.0, out, out.copy())
    horizon(v1, v1, v1, v1, v1, v1, 1.0, out)
    clearance(v1, v1, 0.0, 0.0, np.zeros((3, 2)), v1, out)
    xy = np.zeros((3, 2))
    flags = np.zeros(3, dtype=np.bool_)
    bounds = np.zeros(4, dtype=np.int64)
    moved = np.zeros((9, 2))  # 3 branches x 3 moves
    branch_moves(xy, xy, 0.5, 1.0, 1.0, 1.0, 4, 4, 1.0, xy, xy, 1.0, moved, flags, flags, bounds)
    mask = ro(np.zeros((2, 2), dtype=np.uint8))
    counts = np.zeros((4, 4), dtype=np.int32)
    blocked = np.zeros((4, 4), dtype=np.bool_)
    learn_visibility(counts, counts.copy(), vis, blocked, mask, mask, 1, 1, True)
