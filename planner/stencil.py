"""Neighbourhoods of the evidence-map grid (README, "The planner": frames and grid).

The diffusion of eq. (12)-(13) runs over a cell and its in-map neighbours, with ``N``
the number of in-map neighbours of the cell itself. Interior cells (all but the outer
ring) share one ``N`` (8 on a square grid, 6 on the odd-r hex grid) and are computed
with shifted slices; the outer ring, whose cells have fewer neighbours, is computed by
gathering its neighbours through a precomputed index table.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

#: Neighbour offsets ``(di, dj)`` for a square grid (8-neighbourhood).
SQUARE_OFFSETS: tuple[tuple[int, int], ...] = (
    (-1, -1),
    (-1, 0),
    (-1, 1),
    (0, -1),
    (0, 1),
    (1, -1),
    (1, 0),
    (1, 1),
)
#: Odd-r hex offsets for even rows and for odd rows.
HEX_EVEN_OFFSETS: tuple[tuple[int, int], ...] = (
    (0, -1),
    (0, 1),
    (-1, -1),
    (-1, 0),
    (1, -1),
    (1, 0),
)
HEX_ODD_OFFSETS: tuple[tuple[int, int], ...] = ((0, -1), (0, 1), (-1, 0), (-1, 1), (1, 0), (1, 1))


def neighbour_offsets(topology: str, row: int) -> tuple[tuple[int, int], ...]:
    """Offsets of the neighbours of a cell in row ``row`` for ``topology``."""
    if topology == "square":
        return SQUARE_OFFSETS
    return HEX_EVEN_OFFSETS if row % 2 == 0 else HEX_ODD_OFFSETS


@dataclass(frozen=True, eq=False)
class Stencil:
    """Precomputed neighbourhood tables of one grid shape and topology.

    Attributes
    ----------
    ring_rows, ring_cols : ndarray of int, shape (n_ring,)
        Row and column of each outer-ring cell.
    """

    #: ``(rows, cols)``.
    shape: tuple[int, int]
    #: ``"square"`` or ``"hex"``.
    topology: str
    #: In-map neighbour count ``N`` of each cell; an array of int, shape ``(rows, cols)``.
    n_neighbours: np.ndarray
    #: ``N`` of the interior cells (8 or 6).
    n_interior: int
    ring_rows: np.ndarray
    ring_cols: np.ndarray
    #: Flat indices of the outer-ring cells; an array of int, shape ``(n_ring,)``.
    ring_flat: np.ndarray
    #: Flat indices of each ring cell's neighbourhood (itself first); unused entries repeat the
    #: cell's own index and are masked out by ``ring_valid``; an array of int, shape
    #: ``(n_ring, K)``.
    ring_members: np.ndarray
    #: Which entries of ``ring_members`` are real in-map members; an array of bool, shape
    #: ``(n_ring, K)``.
    ring_valid: np.ndarray
    #: ``1 / (N + 1)`` of each ring cell; an array, shape ``(n_ring,)``.
    ring_weight: np.ndarray

    @property
    def has_interior(self) -> bool:
        """True when the grid has cells off the outer ring (at least 3 x 3)."""
        return self.shape[0] >= 3 and self.shape[1] >= 3


@lru_cache(maxsize=16)
def get_stencil(shape: tuple[int, int], topology: str) -> Stencil:
    """Build (and cache) the stencil of a grid shape and topology."""
    rows, cols = shape
    k = 9 if topology == "square" else 7
    n_interior = k - 1
    counts = np.zeros(shape, dtype=np.int64)
    for i in range(rows):
        for di, dj in neighbour_offsets(topology, i):
            ii = i + di
            if not 0 <= ii < rows:
                continue
            j0, j1 = max(0, -dj), min(cols, cols - dj)
            counts[i, j0:j1] += 1
    ring = np.ones(shape, dtype=bool)
    if rows >= 3 and cols >= 3:
        ring[1:-1, 1:-1] = False
    ring_i, ring_j = np.nonzero(ring)
    n_ring = ring_i.size
    members = np.empty((n_ring, k), dtype=np.int64)
    valid = np.zeros((n_ring, k), dtype=bool)
    for r, (i, j) in enumerate(zip(ring_i.tolist(), ring_j.tolist(), strict=True)):
        own = i * cols + j
        members[r, :] = own
        valid[r, 0] = True
        for slot, (di, dj) in enumerate(neighbour_offsets(topology, i), start=1):
            ii, jj = i + di, j + dj
            if 0 <= ii < rows and 0 <= jj < cols:
                members[r, slot] = ii * cols + jj
                valid[r, slot] = True
    weight = 1.0 / (counts[ring_i, ring_j] + 1.0)
    for arr in (counts, members, valid, weight, ring_i, ring_j):
        arr.setflags(write=False)
    flat = (ring_i * cols + ring_j).astype(np.int64)
    flat.setflags(write=False)
    return Stencil(
        shape=(rows, cols),
        topology=topology,
        n_neighbours=counts,
        n_interior=n_interior,
        ring_rows=ring_i,
        ring_cols=ring_j,
        ring_flat=flat,
        ring_members=members,
        ring_valid=valid,
        ring_weight=weight,
    )


def disc_sum(values: np.ndarray, reach: int) -> np.ndarray:
    """Sum of ``values`` over the disc of radius ``reach`` samples around every sample.

    Parameters
    ----------
    values : ndarray, shape (h, w)
        A field on a lattice (samples beyond its edge count as 0).
    reach : int
        Disc radius in samples, >= 0: offsets ``(di, dj)`` with ``di^2 + dj^2 <= reach^2``.

    Returns
    -------
    ndarray, shape (h, w)
        The sums, added offset by offset in row order (shifted slices of the padded field).
    """
    padded = np.pad(values, reach)
    total = np.zeros_like(values)
    h, w = values.shape
    for di in range(-reach, reach + 1):
        for dj in range(-reach, reach + 1):
            if di * di + dj * dj <= reach * reach:
                total += padded[reach + di : reach + di + h, reach + dj : reach + dj + w]
    return total
