"""Allocation-free, cache-blocked kernels behind :class:`planner.ActiveInferencePlanner`.

They evaluate exactly the equations of :mod:`planner.evidence` and
:mod:`planner.generative` (tests compare them cell by cell), but in place, on blocks of
rows small enough to stay in the CPU cache, with preallocated scratch buffers: on a
580 x 380 map every full-grid numpy pass costs ~0.3 ms, so the number of passes is the
cost model.
"""

from __future__ import annotations

import numpy as np

from planner.generative import PROB_CLIP
from planner.stencil import Stencil

#: Rows per block: 32 rows of a 580-column map are ~150 kB per array, so the dozen
#: arrays a block touches stay in a 2 MB L2 cache.
BLOCK_ROWS = 32

_HI = 1.0 - PROB_CLIP


class Scratch:
    """Reusable scratch buffers of shape ``(BLOCK_ROWS + 2, cols)``."""

    def __init__(self, cols: int, count: int = 6) -> None:
        self.cols = cols
        self.buffers = [np.empty((BLOCK_ROWS + 2, cols)) for _ in range(count)]

    def take(self, rows: int, cols: int) -> list[np.ndarray]:
        """Views of every buffer of shape ``(rows, cols)``."""
        return [b[:rows, :cols] for b in self.buffers]


def diffuse_into(
    m_t: np.ndarray,
    m_f: np.ndarray,
    stencil: Stencil,
    out_t: np.ndarray,
    out_f: np.ndarray,
    scratch: Scratch,
) -> None:
    """Eq. (12)-(13) from ``(m_t, m_f)`` into ``(out_t, out_f)`` (distinct arrays).

    Interior cells in blocks of rows (square: separable 3 x 3 products of
    ``1 - m_t / 9`` and sums of ``ln m_f``; hex: the 7-cell odd-r neighbourhood), then
    the outer ring through the stencil's gather tables.
    """
    rows, cols = m_t.shape
    n1 = stencil.n_interior + 1
    w = 1.0 / n1
    if stencil.has_interior:
        square = stencil.topology == "square"
        for i0 in range(1, rows - 1, BLOCK_ROWS):
            i1 = min(rows - 1, i0 + BLOCK_ROWS)
            n = i1 - i0
            src = slice(i0 - 1, i1 + 1)
            fac, lg, acc, acc2, _, _ = scratch.take(n + 2, cols)
            np.multiply(m_t[src], -w, out=fac)
            fac += 1.0
            dst_t = out_t[i0:i1, 1:-1]
            dst_f = out_f[i0:i1, 1:-1]
            if square:
                # prod m_f ** (1/9) as a product of ninth roots: two cube roots, which
                # (unlike log and exp) have no slow path for the many zeros of m_f.
                np.cbrt(m_f[src], out=lg)
                np.cbrt(lg, out=lg)
                row_p = acc[:, : cols - 2]
                np.multiply(fac[:, :-2], fac[:, 1:-1], out=row_p)
                row_p *= fac[:, 2:]
                np.multiply(row_p[:-2], row_p[1:-1], out=dst_t)
                dst_t *= row_p[2:]
                row_p = acc2[:, : cols - 2]
                np.multiply(lg[:, :-2], lg[:, 1:-1], out=row_p)
                row_p *= lg[:, 2:]
                np.multiply(row_p[:-2], row_p[1:-1], out=dst_f)
                dst_f *= row_p[2:]
            else:
                with np.errstate(divide="ignore"):
                    np.log(m_f[src], out=lg)
                _hex_block(fac, np.multiply, dst_t, i0)
                _hex_block(lg, np.add, dst_f, i0)
                dst_f *= w
                np.exp(dst_f, out=dst_f)
            np.subtract(1.0, dst_t, out=dst_t)
    flat_t = m_t.reshape(-1)
    flat_f = m_f.reshape(-1)
    members = stencil.ring_members
    valid = stencil.ring_valid
    weight = stencil.ring_weight
    ring_factors = np.where(valid, 1.0 - flat_t[members] * weight[:, None], 1.0)
    with np.errstate(divide="ignore"):
        ring_logs = np.where(valid, np.log(flat_f[members]), 0.0)
    out_t.reshape(-1)[stencil.ring_flat] = 1.0 - np.prod(ring_factors, axis=1)
    out_f.reshape(-1)[stencil.ring_flat] = np.exp(np.sum(ring_logs, axis=1) * weight)


def _hex_block(src: np.ndarray, op: np.ufunc, dst: np.ndarray, first_row: int) -> None:
    """Reduce ``src`` (block rows with a one-row halo) over odd-r hex neighbourhoods.

    ``dst`` row ``r`` is grid row ``first_row + r`` and column ``c`` is grid column
    ``c + 1``; ``src`` row ``r + 1`` is the same grid row.
    """
    width = dst.shape[1]
    op(src[1:-1, 1:-1], src[1:-1, :-2], out=dst)
    op(dst, src[1:-1, 2:], out=dst)
    for parity, shift in ((0, 0), (1, 1)):
        # even grid rows reach columns j-1, j above and below; odd rows j, j+1.
        r0 = (parity - first_row) % 2
        part = dst[r0::2]
        k = part.shape[0]
        if k == 0:
            continue
        up = src[r0 : r0 + 2 * k : 2]
        down = src[r0 + 2 : r0 + 2 + 2 * k : 2]
        op(part, up[:, shift : shift + width], out=part)
        op(part, up[:, shift + 1 : shift + 1 + width], out=part)
        op(part, down[:, shift : shift + width], out=part)
        op(part, down[:, shift + 1 : shift + 1 + width], out=part)


def fuse_infer_negative(
    m_t: np.ndarray,
    m_f: np.ndarray,
    prior: np.ndarray,
    s_f: np.ndarray,
    keep: np.ndarray,
    observed: np.ndarray,
    pignistic_likelihood: bool,
    p_obs_out: np.ndarray,
    f_out: np.ndarray,
    scratch: Scratch,
) -> None:
    """Negative fusion, pignistic transform, Bayes and free energy, in place.

    All arrays are views of one block of the grid; ``keep`` is ``1 - s_f``. ``m_t``,
    ``m_f`` and ``prior`` are overwritten with the fused masses and the posterior,
    ``p_obs_out`` receives ``p(phi)`` and ``f_out`` the free energy. Values on cells
    that are not ``observed`` are left for the caller to mask: there ``s_f = 0``, so
    the fusion is an exact identity, and so is the pignistic-likelihood Bayes update
    (``L = 1/2`` gives ``0.5 p / (0.5 p + 0.5 (1 - p)) = p`` exactly in binary floating
    point); with the literal likelihood the prior is restored explicitly. Cells with a
    positive score are handled afterwards by the general path.
    """
    rows, cols = m_t.shape
    for i0 in range(0, rows, BLOCK_ROWS):
        i1 = min(rows, i0 + BLOCK_ROWS)
        b = slice(i0, i1)
        mt, mf, pr, s, kp = m_t[b], m_f[b], prior[b], s_f[b], keep[b]
        p_obs = p_obs_out[b]
        t1, t2, t3, den, q, omq = scratch.take(i1 - i0, cols)
        # eq. (16)-(17) with den = 1 - m_t s_f
        np.multiply(mt, s, out=den)
        np.subtract(1.0, den, out=den)
        np.add(mt, mf, out=t2)
        np.subtract(1.0, t2, out=t2)
        t2 *= s
        t2 += mf
        np.divide(t2, den, out=mf)
        mt *= kp
        mt /= den
        # eq. (25)
        np.subtract(mt, mf, out=q)
        q += 1.0
        q *= 0.5
        # eq. (20)-(23)
        if pignistic_likelihood:
            # L = (1 + 0 - s_f) / 2; p(phi) lies in [min(L, 1-L), max(L, 1-L)], far
            # inside the clipping range, so it needs no clipping below.
            np.multiply(kp, 0.5, out=t1)
            np.multiply(t1, pr, out=t3)  # L p
            np.subtract(1.0, t1, out=t1)
            np.subtract(1.0, pr, out=t2)
            t1 *= t2  # (1 - L)(1 - p)
            np.add(t3, t1, out=p_obs)
            np.divide(t3, p_obs, out=pr)
            oc = p_obs
        else:
            # L = s_t = 0: p(phi) = 1 - p and the posterior is 0 on observed cells.
            np.subtract(1.0, pr, out=p_obs)
            np.copyto(pr, 0.0, where=observed[b])
            oc = np.clip(p_obs, PROB_CLIP, _HI, out=den)
        # eq. (27), clipped, as sum_theta q ln(q / (post p(phi)))
        np.clip(q, PROB_CLIP, _HI, out=q)
        np.subtract(1.0, q, out=omq)
        np.clip(pr, PROB_CLIP, _HI, out=t3)
        np.multiply(t3, oc, out=t1)
        np.divide(q, t1, out=t1)
        np.log(t1, out=t1)
        t1 *= q
        np.subtract(1.0, t3, out=t2)
        t2 *= oc
        np.divide(omq, t2, out=t2)
        np.log(t2, out=t2)
        t2 *= omq
        np.add(t1, t2, out=f_out[b])
