"""Allocation-free, cache-blocked kernels behind :class:`planner.ActiveInferencePlanner`.

They evaluate exactly the equations of :mod:`planner.evidence` and
:mod:`planner.generative` (tests compare them cell by cell), but in place, on blocks of
rows small enough to stay in the CPU cache, with preallocated scratch buffers: on a
580 x 380 map every full-grid numpy pass costs ~0.3 ms, so the number of passes is the
cost model.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from models.grid import Window
from planner.generative import PROB_CLIP
from planner.stencil import Stencil

#: Cells per block: 16384 cells are 128 kB per array, so the dozen arrays a block
#: touches stay in a 2 MB L2 cache, while each numpy call still has enough work to hide
#: its ~1 us of call overhead.
BLOCK_ELEMENTS = 16384


def block_rows(width: int) -> int:
    """Rows per block for a band ``width`` cells wide."""
    return max(4, BLOCK_ELEMENTS // max(1, width))


_HI = 1.0 - PROB_CLIP


class Scratch:
    """Reusable flat scratch buffers, handed out as contiguous ``(rows, width)`` views."""

    def __init__(self, cols: int, count: int = 6) -> None:
        self.capacity = 3 * BLOCK_ELEMENTS + 4 * (cols + 2)
        self.buffers = [np.empty(self.capacity) for _ in range(count)]

    def take(self, rows: int, width: int) -> list[np.ndarray]:
        """Views of every buffer of shape ``(rows, width)``."""
        n = rows * width
        if n > self.capacity:
            raise ValueError(f"rows: a {rows} x {width} block exceeds the scratch capacity")
        return [b[:n].reshape(rows, width) for b in self.buffers]


def diffuse_into(
    m_t: np.ndarray,
    m_f: np.ndarray,
    stencil: Stencil,
    out_t: np.ndarray,
    out_f: np.ndarray,
    scratch: Scratch,
    region_t: Window | None = None,
    region_f: Window | None = None,
) -> None:
    """Eq. (12)-(13) from ``(m_t, m_f)`` into ``(out_t, out_f)`` (distinct arrays).

    Only the cells of ``region_t`` (for ``m_t``) and ``region_f`` (for ``m_f``) are
    written (default: the whole grid). The caller guarantees that every other cell of
    the output is zero already and must stay zero, which holds when ``region_t``
    covers the non-zero ``m_t`` grown by one cell and ``region_f`` covers the non-zero
    ``m_f`` (a geometric mean that includes a zero is zero).
    """
    rows, cols = m_t.shape
    full = Window(0, rows, 0, cols)
    region_t = full if region_t is None else region_t
    region_f = full if region_f is None else region_f
    if not region_t.is_empty:
        diffuse_t_region(m_t, stencil, out_t, scratch, region_t)
    if not region_f.is_empty:
        diffuse_f_region(m_f, stencil, out_f, scratch, region_f)


def _interior_part(region: Window, shape: tuple[int, int]) -> Window:
    rows, cols = shape
    return Window(
        max(region.i0, 1), min(region.i1, rows - 1), max(region.j0, 1), min(region.j1, cols - 1)
    )


def _ring_in(stencil: Stencil, region: Window) -> np.ndarray:
    """Indices (into the ring tables) of the ring cells inside ``region``."""
    ring_i, ring_j = stencil.ring_rows, stencil.ring_cols
    inside = (
        (ring_i >= region.i0) & (ring_i < region.i1) & (ring_j >= region.j0) & (ring_j < region.j1)
    )
    return np.nonzero(inside)[0]


def _interior_blocks(
    src: np.ndarray, out: np.ndarray, stencil: Stencil, scratch: Scratch, region: Window
) -> Iterator[tuple[int, np.ndarray, np.ndarray, list[np.ndarray]]]:
    """Cache-sized row blocks of the interior cells of ``region``.

    Yields ``(i0, block, dst, buffers)``: the first grid row of the block, the block of
    ``src`` with a one-cell halo (shape ``(n + 2, width + 2)``), the matching view of
    ``out`` without it (``(n, width)``) and scratch buffers of the halo shape.
    """
    inner = _interior_part(region, src.shape)
    if not stencil.has_interior or inner.is_empty:
        return
    j0, j1 = inner.j0, inner.j1
    width = j1 - j0
    step = block_rows(width + 2)
    for i0 in range(inner.i0, inner.i1, step):
        i1 = min(inner.i1, i0 + step)
        buffers = scratch.take(i1 - i0 + 2, width + 2)
        yield i0, src[i0 - 1 : i1 + 1, j0 - 1 : j1 + 1], out[i0:i1, j0:j1], buffers


def _square_product(values: np.ndarray, spare: np.ndarray, dst: np.ndarray) -> None:
    """``dst`` = product over each cell's 3 x 3 window of ``values`` (with its halo),
    separably: products along rows into ``spare``, then along columns."""
    width = dst.shape[1]
    row_p = spare[:, :width]
    np.multiply(values[:, :-2], values[:, 1:-1], out=row_p)
    row_p *= values[:, 2:]
    np.multiply(row_p[:-2], row_p[1:-1], out=dst)
    dst *= row_p[2:]


def diffuse_t_region(
    m_t: np.ndarray, stencil: Stencil, out_t: np.ndarray, scratch: Scratch, region: Window
) -> None:
    w = 1.0 / (stencil.n_interior + 1)
    for i0, src, dst, (fac, acc, *_) in _interior_blocks(m_t, out_t, stencil, scratch, region):
        np.multiply(src, -w, out=fac)
        fac += 1.0
        if stencil.topology == "square":
            _square_product(fac, acc, dst)
        else:
            _hex_block(fac, np.multiply, dst, i0)
        np.subtract(1.0, dst, out=dst)
    sel = _ring_in(stencil, region)
    if sel.size:
        members = stencil.ring_members[sel]
        weight = stencil.ring_weight[sel]
        factors = np.where(
            stencil.ring_valid[sel], 1.0 - m_t.reshape(-1)[members] * weight[:, None], 1.0
        )
        out_t.reshape(-1)[stencil.ring_flat[sel]] = 1.0 - np.prod(factors, axis=1)


def diffuse_f_region(
    m_f: np.ndarray, stencil: Stencil, out_f: np.ndarray, scratch: Scratch, region: Window
) -> None:
    w = 1.0 / (stencil.n_interior + 1)
    for i0, src, dst, (root, acc, *_) in _interior_blocks(m_f, out_f, stencil, scratch, region):
        if stencil.topology == "square":
            # prod m_f ** (1/9) as a product of ninth roots: two cube roots, which
            # (unlike log and exp) have no slow path for the many zeros of m_f.
            np.cbrt(src, out=root)
            np.cbrt(root, out=root)
            _square_product(root, acc, dst)
        else:
            # prod m_f ** (1/7) = exp(sum ln m_f / 7), zeros kept apart so that the
            # logarithms never see them.
            zero = src == 0.0
            np.log(np.where(zero, 1.0, src), out=root)
            _hex_block(root, np.add, dst, i0)
            dst *= w
            np.exp(dst, out=dst)
            any_zero = np.zeros(dst.shape)
            _hex_block(zero.astype(np.float64), np.add, any_zero, i0)
            dst[any_zero > 0] = 0.0
    sel = _ring_in(stencil, region)
    if sel.size:
        members = stencil.ring_members[sel]
        weight = stencil.ring_weight[sel]
        valid = stencil.ring_valid[sel]
        values = np.where(valid, m_f.reshape(-1)[members], 1.0)
        has_zero = np.any(values == 0.0, axis=1)
        logs = np.log(np.where(values == 0.0, 1.0, values))
        result = np.exp(np.sum(logs, axis=1) * weight)
        result[has_zero] = 0.0
        out_f.reshape(-1)[stencil.ring_flat[sel]] = result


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
    lone_cell: bool = False,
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

    The equations are rearranged to need few passes: with ``den = 1 - m_t s_f`` and
    ``r = (1 - s_f) / den``, eq. (16)-(17) read ``m_t' = m_t r`` and
    ``m_f' = m_f r + (1 - r)``; ``r = 1`` exactly where ``s_f = 0``, so those cells keep
    their masses bit for bit. ``r <= 1`` because ``m_t <= 1``; only a ``lone_cell`` (a
    1 x 1 grid, where diffusion leaves ``m_t`` unchanged and it can reach 1) needs ``r``
    clamped against rounding, which everywhere else keeps ``m_t <= 3/4`` after diffusion.
    """
    rows, cols = m_t.shape
    step = block_rows(cols)
    for i0 in range(0, rows, step):
        i1 = min(rows, i0 + step)
        # Only the columns where this band of rows holds observed cells: elsewhere
        # every update is an identity (see above), so the top and bottom bands of a
        # footprint disc cost less than the full window.
        span = np.flatnonzero(observed[i0:i1].any(axis=0))
        if span.size == 0:
            continue
        b = (slice(i0, i1), slice(int(span[0]), int(span[-1]) + 1))
        mt, mf, pr, s, kp = m_t[b], m_f[b], prior[b], s_f[b], keep[b]
        p_obs = p_obs_out[b]
        ratio, cf, t1, t2, q, omq = scratch.take(i1 - i0, int(span[-1]) + 1 - int(span[0]))
        # eq. (16)-(17)
        np.multiply(mt, s, out=t1)
        np.subtract(1.0, t1, out=t1)
        np.divide(kp, t1, out=ratio)
        if lone_cell:
            np.minimum(ratio, 1.0, out=ratio)
        mt *= ratio
        np.subtract(1.0, ratio, out=cf)
        mf *= ratio
        mf += cf
        # eq. (25), clipped (one pass, as cheap as testing whether it is needed)
        np.subtract(mt, mf, out=q)
        q += 1.0
        q *= 0.5
        np.clip(q, PROB_CLIP, _HI, out=q)
        np.subtract(1.0, q, out=omq)
        # eq. (20)-(23)
        if pignistic_likelihood:
            # L = (1 - s_f) / 2, so p(phi) = L p + (1 - L)(1 - p) = 1/2 + s_f (1/2 - p);
            # it lies in [min(L, 1-L), max(L, 1-L)], inside the clipping range while
            # s_f <= 1 - 2e-12 (the sensor's peak scores are below 1).
            np.subtract(0.5, pr, out=t1)
            t1 *= s
            np.add(t1, 0.5, out=p_obs)
            np.multiply(kp, 0.5, out=t2)
            t2 *= pr  # L p
            np.divide(t2, p_obs, out=pr)
            oc = p_obs
        else:
            # L = s_t = 0: p(phi) = 1 - p and the posterior is 0 on observed cells,
            # but for a prior of exactly 1, where p(phi) = 0 and Bayes keeps the prior
            # (as planner.bayes_update does).
            np.subtract(1.0, pr, out=p_obs)
            np.copyto(pr, 0.0, where=observed[b] & (p_obs > 0.0))
            oc = np.clip(p_obs, PROB_CLIP, _HI, out=cf)
        # eq. (27), clipped, as sum_theta q ln(q / (post p(phi)))
        pc = np.clip(pr, PROB_CLIP, _HI, out=ratio)
        np.multiply(pc, oc, out=t1)
        np.divide(q, t1, out=t1)
        np.log(t1, out=t1)
        t1 *= q
        np.subtract(1.0, pc, out=t2)
        t2 *= oc
        np.divide(omq, t2, out=t2)
        np.log(t2, out=t2)
        t2 *= omq
        np.add(t1, t2, out=f_out[b])
