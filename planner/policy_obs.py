"""What a learned patrol policy sees: a local window, a coarse global map, a few states.

The observation of Chen, Baskaran, Zhang and Tokekar, "Multi-agent reinforcement
learning for visibility-based persistent monitoring", IROS 2021,
doi:10.1109/IROS51168.2021.9635898 (arXiv 2011.01129): each agent sees a local window
around itself and a low-resolution map of the whole area, so that one policy serves any
map size and any team size. Built here from one field, the *staleness* of each cell,

    s_c = min(1, (tick - last_seen_c) dt / T_stale)            (0: seen at the last look,
                                                               1: unseen for T_stale or more)

(``last_seen`` as :attr:`uavsim.planner.evidence_map.EvidenceMap.last_seen`: the map tick
of the cell's last observation, 0 for never, so a cell never seen ages from the
mission's start), and from the *monitorable* cells: on the map and not under an
occluder's footprint (:func:`monitorable_mask`; a camera never sees the ground there).

The vector (``float32``, :attr:`PolicyObservation.size` values, in this order):

``local``, ``3 x L x L`` (``L = local_px``, odd; row 0 north, column 0 west)
    A square of ``2 h r`` metres centred on the agent (``h = local_radii`` footprint
    radii ``r`` of the agent on each side, so the window scales with the altitude), cut
    into ``L x L`` pixels: the mean staleness of the pixel's monitorable cells (0 when
    it has none), the share of its cells that are monitorable (0 beyond the map's
    edges), and 1 where a team-mate's nadir lies in the pixel.
``global``, ``4 x G x G`` (``G = global_px``)
    The whole map cut into ``G x G`` blocks (whatever its size and aspect): the mean
    staleness of each block's monitorable cells, the monitorable share, 1 in the block
    holding the agent's nadir, and the number of team-mates' nadirs in it over the team
    size minus one (0 alone).
``state``, 6 values in ``[-1, 1]``
    ``x``, ``y`` over the map (``-1`` west/south edge, ``1`` east/north), ``vx``, ``vy``
    over ``speed_m_s`` (the velocity over the last tick: the change of position over the
    planner period, what a planner can know), and the footprint radius over the map's width and
    height (how much of the map one look covers).

Adaptations: Chen et al. give each pixel the penalty of its points; here a pixel is the
mean over its cells (computed for every pixel from one summed-area table of the
field, four look-ups a pixel, so the cost is one pass over the map per tick whatever
the window sizes). Their observation also carries obstacles; ours the monitorable share
(the same information for a downward camera: an occluder's footprint is never seen).

Pure numpy.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from types import ModuleType

import numpy as np

from uavsim.models.grid import Grid
from uavsim.models.options import check_bounds
from uavsim.models.scene import OccluderSpec, footprint_mask

__all__ = [
    "PolicyObsParams",
    "PolicyObservation",
    "monitorable_mask",
    "staleness",
    "unmonitored_share",
]


@dataclass(frozen=True)
class PolicyObsParams:
    """Sizes of a learned policy's observation."""

    #: ``L``, pixels along each side of the local window [-], odd, ``>= 3``.
    local_px: int = 11
    #: ``h``, half-width of the local window in footprint radii [-], ``> 0``.
    local_radii: float = 2.5
    #: ``G``, blocks along each side of the global map [-], ``>= 2``.
    global_px: int = 8
    #: ``T_stale``, the time unseen at which a cell's staleness saturates [s], ``> 0``.
    stale_s: float = 60.0
    #: The speed that scales the velocity entries of the state [m/s], ``> 0`` (a planner does not
    #: know the vehicle's limit; 15 m/s is above every preset's).
    speed_m_s: float = 15.0

    def __post_init__(self) -> None:
        if not (isinstance(self.local_px, int) and self.local_px >= 3 and self.local_px % 2):
            raise ValueError(f"local_px: must be an odd integer >= 3, got {self.local_px!r}")
        if not (isinstance(self.global_px, int) and self.global_px >= 2):
            raise ValueError(f"global_px: must be an integer >= 2, got {self.global_px!r}")
        check_bounds(self, local_radii="finite > 0", stale_s="finite > 0", speed_m_s="finite > 0")


def staleness(last_seen: np.ndarray, tick: int, dt_s: float, stale_s: float) -> np.ndarray:
    """``min(1, (tick - last_seen) dt / T_stale)`` per cell (see the module docstring).

    Parameters
    ----------
    last_seen : ndarray of int, shape (rows, cols)
        Map tick of each cell's last observation (0: never).
    tick : int
        The map's tick count now.
    dt_s : float
        Time per tick [s].
    stale_s : float
        Saturation time [s], ``> 0``.

    Returns
    -------
    ndarray of float64, shape (rows, cols), in ``[0, 1]``.
    """
    age = np.subtract(tick, last_seen, dtype=np.float64)
    age *= dt_s / stale_s
    return np.minimum(age, 1.0, out=age)


def unmonitored_share(stale: np.ndarray, monitorable: np.ndarray) -> float:
    """The mean staleness of the monitorable cells [-] (0 when none is): the share of
    the area left unmonitored, each cell weighted by how long it has been (up to
    ``T_stale``). The penalty per step of the ``"unmonitored"`` reward."""
    count = int(np.count_nonzero(monitorable))
    if count == 0:
        return 0.0
    return float(np.sum(stale, where=monitorable)) / count


def monitorable_mask(grid: Grid, occluders: Sequence[OccluderSpec]) -> np.ndarray:
    """Cells whose centre lies outside every occluder's footprint, shape (rows, cols)."""
    return ~footprint_mask(grid, occluders)


def _summed(values: np.ndarray) -> np.ndarray:
    """Summed-area table with a zero first row and column, shape (rows + 1, cols + 1)."""
    table = np.zeros((values.shape[0] + 1, values.shape[1] + 1))
    np.cumsum(values, axis=0, out=table[1:, 1:])
    np.cumsum(table[1:, 1:], axis=1, out=table[1:, 1:])
    return table


def _block_sums(table: np.ndarray, r0: np.ndarray, r1: np.ndarray, c0, c1) -> np.ndarray:
    """Sums over the blocks ``[r0, r1) x [c0, c1)`` (indices into ``table``'s cells)."""
    return (
        table[r1[:, None], c1[None, :]]
        - table[r0[:, None], c1[None, :]]
        - table[r1[:, None], c0[None, :]]
        + table[r0[:, None], c0[None, :]]
    )


class PolicyObservation:
    """Builds the observation vectors of a team on one map (see the module docstring).

    Parameters
    ----------
    grid : Grid
        The map the staleness field lives on.
    monitorable : ndarray of bool, shape (rows, cols)
        :func:`monitorable_mask` of the map.
    params : PolicyObsParams
        Sizes.
    compiled : bool
        Build with the numba kernels of :mod:`uavsim.planner._policy_obs_kernels`
        (``False``: numpy, the statement of the observation; the same values to 1e-6).
    """

    #: Names of the channels of the local window, then of the global map.
    LOCAL_CHANNELS: tuple[str, ...] = ("staleness", "monitorable", "mates")
    GLOBAL_CHANNELS: tuple[str, ...] = ("staleness", "monitorable", "self", "mates")
    #: Names of the state values.
    STATE_FIELDS: tuple[str, ...] = ("x", "y", "vx", "vy", "radius_x", "radius_y")

    def __init__(
        self,
        grid: Grid,
        monitorable: np.ndarray,
        params: PolicyObsParams,
        *,
        compiled: bool = True,
    ) -> None:
        if monitorable.shape != grid.shape:
            raise ValueError(f"monitorable: shape {monitorable.shape} is not {grid.shape}")
        self.grid = grid
        self.params = params
        self.compiled = compiled
        self._kernels = _kernels() if compiled else None
        self.monitorable = np.ascontiguousarray(monitorable, dtype=bool)
        self._mask = self.monitorable.astype(np.float64)
        self._count = int(np.count_nonzero(self.monitorable))
        self._mask_table = _summed(self._mask)
        g = params.global_px
        # block edges of the global map [cells]; at least one cell per block
        self._g_rows = _edges(grid.rows, g)
        self._g_cols = _edges(grid.cols, g)
        gr, gc = self._g_rows, self._g_cols
        area = np.maximum(np.outer(np.diff(gr), np.diff(gc)), 1).astype(float)
        monitor = _block_sums(self._mask_table, gr[:-1], gr[1:], gc[:-1], gc[1:])[::-1]
        self._g_monitor = monitor  # north first
        self._global = np.zeros((len(self.GLOBAL_CHANNELS), g, g))
        self._global[1] = monitor / area
        self._stale_table = np.zeros_like(self._mask_table)
        lp = params.local_px
        self._local_size = len(self.LOCAL_CHANNELS) * lp * lp
        self._global_size = len(self.GLOBAL_CHANNELS) * g * g

    @property
    def size(self) -> int:
        """Values in one observation vector."""
        return self._local_size + self._global_size + len(self.STATE_FIELDS)

    @classmethod
    def size_for(cls, params: PolicyObsParams) -> int:
        """Values in one observation vector of these sizes (any map, any team)."""
        lp, gp = params.local_px, params.global_px
        return (
            len(cls.LOCAL_CHANNELS) * lp * lp
            + len(cls.GLOBAL_CHANNELS) * gp * gp
            + len(cls.STATE_FIELDS)
        )

    def set_seen(self, last_seen: np.ndarray, tick: int, dt_s: float) -> float:
        """Take this tick's map (one pass over it, shared by the team's observations).

        Parameters
        ----------
        last_seen, tick, dt_s
            As for :func:`staleness` (``last_seen`` of int64).

        Returns
        -------
        float
            :func:`unmonitored_share` of the field (the ``"unmonitored"`` penalty).
        """
        scale = dt_s / self.params.stale_s
        if self._kernels is not None:
            total = self._kernels.stale_table(
                np.ascontiguousarray(last_seen, dtype=np.int64), self.monitorable, int(tick),
                float(scale), self._stale_table,
            )  # fmt: skip
        else:
            stale = staleness(last_seen, tick, dt_s, self.params.stale_s)
            self._stale_table = _summed(stale * self._mask)
            total = float(self._stale_table[-1, -1])
        gr, gc = self._g_rows, self._g_cols
        sums = _block_sums(self._stale_table, gr[:-1], gr[1:], gc[:-1], gc[1:])[::-1]
        self._global[0] = 0.0
        np.divide(sums, self._g_monitor, out=self._global[0], where=self._g_monitor > 0)
        return total / self._count if self._count else 0.0

    def build(
        self,
        k: int,
        positions_xy: np.ndarray,
        velocities_xy: np.ndarray,
        radius_m: float,
    ) -> np.ndarray:
        """Agent ``k``'s observation on the map of the last :meth:`set_seen`.

        Parameters
        ----------
        k : int
            The agent (a row of ``positions_xy``).
        positions_xy : ndarray, shape (n, 2)
            The team's nadirs [m] (non-finite rows: left out).
        velocities_xy : ndarray, shape (n, 2)
            The team's horizontal velocities over the last tick [m/s].
        radius_m : float
            Agent ``k``'s footprint radius [m] (the local window's scale; at least a
            cell).

        Returns
        -------
        ndarray of float32, shape (size,)
        """
        grid, params = self.grid, self.params
        cell = grid.cell_m
        positions = np.asarray(positions_xy, dtype=float).reshape(-1, 2)
        x, y = float(positions[k, 0]), float(positions[k, 1])
        n = len(positions)
        mates = np.delete(positions, k, axis=0)
        mates = mates[np.isfinite(mates).all(axis=1)]
        lp = params.local_px
        half = params.local_radii * max(float(radius_m), cell)
        px = 2.0 * half / lp
        out = np.empty(self.size, dtype=np.float64)
        local = out[: self._local_size].reshape(len(self.LOCAL_CHANNELS), lp, lp)
        if self._kernels is not None:
            self._kernels.local_window(
                self._stale_table, self._mask_table, x, y, half, px, cell,
                np.ascontiguousarray(mates[:, 0]), np.ascontiguousarray(mates[:, 1]), local,
            )  # fmt: skip
        else:
            local[...] = self._local_numpy(x, y, half, px, mates)
        glob = out[self._local_size : self._local_size + self._global_size].reshape(
            self._global.shape
        )
        glob[...] = self._global
        gi, gj = self._block_of(x, y)
        glob[2, gi, gj] = 1.0
        for mx, my in mates:
            mi, mj = self._block_of(mx, my)
            glob[3, mi, mj] += 1.0 / (n - 1)
        vx, vy = np.asarray(velocities_xy, dtype=float).reshape(-1, 2)[k]
        state = (
            2.0 * x / grid.width_m - 1.0,
            2.0 * y / grid.height_m - 1.0,
            vx / params.speed_m_s,
            vy / params.speed_m_s,
            radius_m / grid.width_m,
            radius_m / grid.height_m,
        )
        out[self._local_size + self._global_size :] = [min(1.0, max(-1.0, v)) for v in state]
        return out.astype(np.float32)

    def _local_numpy(
        self, x: float, y: float, half: float, px: float, mates: np.ndarray
    ) -> np.ndarray:
        """The local window (3, L, L), north first, in numpy (the kernel's oracle)."""
        grid = self.grid
        cell = grid.cell_m
        lp = self.params.local_px
        # pixel edges in metres, then cells (at least one cell per pixel)
        edges = np.arange(lp + 1) * px - half
        c_lo = np.floor((x + edges[:-1]) / cell).astype(np.intp)
        c_hi = np.maximum(c_lo + 1, np.ceil((x + edges[1:]) / cell).astype(np.intp))
        r_lo = np.floor((y + edges[:-1]) / cell).astype(np.intp)
        r_hi = np.maximum(r_lo + 1, np.ceil((y + edges[1:]) / cell).astype(np.intp))
        area = np.outer(r_hi - r_lo, c_hi - c_lo).astype(float)
        rows = [np.clip(a, 0, grid.rows) for a in (r_lo, r_hi)]
        cols = [np.clip(a, 0, grid.cols) for a in (c_lo, c_hi)]
        monitor = _block_sums(self._mask_table, rows[0], rows[1], cols[0], cols[1])
        stale = _block_sums(self._stale_table, rows[0], rows[1], cols[0], cols[1])
        local = np.zeros((3, lp, lp))
        np.divide(stale, monitor, out=local[0], where=monitor > 0)
        local[1] = monitor / area
        if len(mates):
            mc = np.floor((mates[:, 0] - x + half) / px).astype(np.intp)
            mr = np.floor((mates[:, 1] - y + half) / px).astype(np.intp)
            inside = (mc >= 0) & (mc < lp) & (mr >= 0) & (mr < lp)
            local[2, mr[inside], mc[inside]] = 1.0
        return local[:, ::-1, :]

    def _block_of(self, x: float, y: float) -> tuple[int, int]:
        """Global-map block (row north first, column) holding the point ``(x, y)`` [m]."""
        i, j = self.grid.cell_of((x, y))
        row = int(np.searchsorted(self._g_rows, i, side="right")) - 1
        col = int(np.searchsorted(self._g_cols, j, side="right")) - 1
        gp = self.params.global_px
        return gp - 1 - min(max(row, 0), gp - 1), min(max(col, 0), gp - 1)


_KERNELS: list[ModuleType] = []


def _kernels() -> ModuleType:
    """:mod:`uavsim.planner._policy_obs_kernels`, imported and warmed up on first use."""
    if not _KERNELS:
        from uavsim.planner import _policy_obs_kernels

        _policy_obs_kernels.warm_up()
        _KERNELS.append(_policy_obs_kernels)
    return _KERNELS[0]


def _edges(cells: int, blocks: int) -> np.ndarray:
    """``blocks + 1`` increasing block edges over ``cells`` cells, each block at least one
    cell wide when there are enough cells (a map narrower than ``blocks`` cells repeats
    its last cell's block)."""
    edges = np.round(np.linspace(0.0, cells, blocks + 1)).astype(np.intp)
    for b in range(1, blocks + 1):
        edges[b] = max(edges[b], min(edges[b - 1] + 1, cells))
    return edges
