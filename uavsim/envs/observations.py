"""What a learning agent sees: an agent-centred window of the evidence map, and its state.

An observation is a ``dict`` with two entries:

``"map"``, shape ``(C, S, S)`` (channels first; row 0 is north, column 0 west)
    An ``S x S`` window of the map centred on the agent (default ``S = 64``), each pixel
    standing for ``k x k`` cells, ``k = max(1, round(window_m / (S cell_m)))``, with
    ``window_m`` (default four sensor radii at the agent's altitude) rounded to
    ``S k cell_m``; the agent's cell is the middle cell of pixel ``(S // 2, S // 2)``,
    so the window reaches ``S / 2`` pixels north and west of it, ``S / 2 - 1`` south
    and east. Channels (:data:`CHANNELS`), each in ``[0, 1]``:

    ============ ==============================================================
    ``belief``   pignistic probability of a target ``(1 + m_t - m_f) / 2``
                 (eq. 25)
    ``uncertain`` Dempster-Shafer uncertainty ``1 - m_t - m_f``
    ``age``      time since the cell was last observed over
                 ``metrics.stale_threshold_s`` (1: stale), from
                 :attr:`uavsim.planner.EvidenceMap.last_seen` (mission start for cells
                 never seen)
    ``mates``    1 inside a team-mate's footprint (the disc its camera sees from
                 where it is), else 0
    ``on_map``   1 on the map, 0 beyond its edges (every other channel is 0 there)
    ============ ==============================================================

    A pixel reads the cell under its centre (no averaging: an average over the ``k^2``
    cells costs a pass over the whole window, ten times the rest of the observation).
    So that a target never falls between samples, every cell of the window whose
    ``m_t`` reaches :data:`PEAK_BELIEF` also raises its pixel's ``belief`` to its own
    value (the maximum). ``float32``, or ``uint8`` in ``[0, 255]`` with
    ``dtype="uint8"`` (the image format of CNN policies).

``"state"``, shape ``(6,)``, ``float32`` in ``[-1, 1]``
    ``x`` and ``y`` scaled to ``[-1, 1]`` over the map, ``vx`` and ``vy`` over the
    vehicle's ``max_speed`` (clipped), the mission time over its duration, and 1 when
    the next action is used (0 while the agent flies its pre-programmed route, whose
    waypoints replace the action).

Cost: a few gathers of ``S^2`` values per agent, and one comparison over the map per
tick for the peaks, shared by a team (about 0.1-0.2 ms per agent at ``S = 64`` on the
paper map).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uavsim.models.grid import Grid
from uavsim.models.options import check_bounds

__all__ = [
    "CHANNELS",
    "PEAK_BELIEF",
    "STATE_FIELDS",
    "ObservationBuilder",
    "ObservationParams",
    "Peaks",
    "peak_cells",
]

#: The image channels of ``obs["map"]``, in order.
CHANNELS: tuple[str, ...] = ("belief", "uncertain", "age", "mates", "on_map")
#: The entries of ``obs["state"]``, in order.
STATE_FIELDS: tuple[str, ...] = ("x", "y", "vx", "vy", "time", "planned")
#: ``m_t`` at which a cell's belief shows whatever the window's resolution [-].
PEAK_BELIEF = 0.05


@dataclass(frozen=True)
class ObservationParams:
    """Size and format of the observations."""

    #: ``S``, pixels along each side of the window [-], ``>= 8``.
    size_px: int = 64
    #: Requested extent of the window [m], ``> 0``; ``None``: four sensor radii at the agent's
    #: nominal altitude. The extent used is ``S k cell_m`` (see the module docstring).
    window_m: float | None = None
    #: ``"float32"`` (values in ``[0, 1]``) or ``"uint8"`` (``[0, 255]``).
    dtype: str = "float32"

    def __post_init__(self) -> None:
        size = self.size_px
        if isinstance(size, bool) or not isinstance(size, int) or size < 8:
            raise ValueError(f"obs_size: must be an integer >= 8, got {size!r}")
        if self.window_m is not None:
            check_bounds(self, window_m="finite > 0")
        if self.dtype not in ("float32", "uint8"):
            raise ValueError(f"obs_dtype: must be 'float32' or 'uint8', got {self.dtype!r}")


@dataclass(frozen=True)
class Peaks:
    """The cells of strong belief in a target (``m_t >= PEAK_BELIEF``) on a map.

    Attributes
    ----------
    rows, cols : ndarray of int, shape (n,)
        Their cell indices.
    """

    rows: np.ndarray
    cols: np.ndarray
    #: Their pignistic probability ``(1 + m_t - m_f) / 2``; an array of float32, shape ``(n,)``.
    belief: np.ndarray


def peak_cells(m_t: np.ndarray, m_f: np.ndarray) -> Peaks:
    """The :class:`Peaks` of a map (one comparison over the grid; ``m_t`` is sparse in
    them, a few cells around each target seen lately).

    Parameters
    ----------
    m_t, m_f : ndarray, shape (rows, cols)
        The fused masses.
    """
    # flatnonzero on a contiguous mask: some 40 times cheaper than a 2-D nonzero
    hits = np.flatnonzero(np.ascontiguousarray(m_t) >= PEAK_BELIEF)
    rows, cols = np.divmod(hits, m_t.shape[1])
    flat_t, flat_f = m_t.reshape(-1), m_f.reshape(-1)
    belief = (0.5 * (1.0 + flat_t[hits] - flat_f[hits])).astype(np.float32)
    return Peaks(rows, cols, belief)


class ObservationBuilder:
    """Builds the ``"map"`` image and the ``"state"`` vector of one agent.

    Parameters
    ----------
    grid : Grid
        The map.
    params : ObservationParams
        Size and format.
    window_m : float
        Requested window extent [m] (``params.window_m`` resolved by the caller).
    stale_s : float
        Idleness that saturates the ``age`` channel [s], ``>= 0``.
    dt_s : float
        Planner period [s].
    """

    def __init__(
        self, grid: Grid, params: ObservationParams, window_m: float, stale_s: float, dt_s: float
    ) -> None:
        self.grid = grid
        self.params = params
        size = params.size_px
        self.cells_per_px = max(1, round(window_m / (size * grid.cell_m)))
        k = self.cells_per_px
        #: the window's extent [m]
        self.window_m = size * k * grid.cell_m
        # offsets [cells] from the agent's cell of each pixel's centre cell: the agent's
        # cell is the middle cell of pixel (S // 2, S // 2); image rows go north to south
        half = size // 2
        self._col_centres = (np.arange(size) - half) * k
        self._row_centres = (half - np.arange(size)) * k
        #: first row and column offsets of the window [cells] (south-west corner)
        self._row_lo = (half - size + 1) * k - k // 2
        self._col_lo = -half * k - k // 2
        # per tick; a threshold of 0 makes every cell not seen at the last look stale
        self._age_scale = dt_s / stale_s if stale_s > 0 else 1.0
        self.dtype = np.dtype(params.dtype)

    @property
    def shape(self) -> tuple[int, int, int]:
        """``(C, S, S)``."""
        s = self.params.size_px
        return (len(CHANNELS), s, s)

    def image(
        self,
        m_t: np.ndarray,
        m_f: np.ndarray,
        last_seen: np.ndarray,
        map_tick: int,
        position_xy: np.ndarray,
        mates_xy: np.ndarray,
        mates_radius_m: np.ndarray,
        peaks: Peaks | None = None,
    ) -> np.ndarray:
        """The ``"map"`` channels around ``position_xy``, shape ``(C, S, S)``.

        Parameters
        ----------
        m_t, m_f : ndarray, shape (rows, cols)
            The fused masses.
        last_seen : ndarray of int, shape (rows, cols)
            Map tick of each cell's last observation (0: never).
        map_tick : int
            The map's tick count (``last_seen == map_tick`` on the cells seen last).
        position_xy : ndarray, shape (2,)
            The agent's position [m].
        mates_xy : ndarray, shape (m, 2)
            The team-mates' nadirs [m].
        mates_radius_m : ndarray, shape (m,)
            Their footprint radii [m] (0: blind, left out).
        peaks : Peaks, optional
            :func:`peak_cells` of these masses (computed here when not given; a team
            shares one per tick).
        """
        grid = self.grid
        size = self.params.size_px
        ai, aj = grid.cell_of(position_xy)
        rows = ai + self._row_centres  # north to south: row 0 of the image is north
        cols = aj + self._col_centres
        row_ok = (rows >= 0) & (rows < grid.rows)
        col_ok = (cols >= 0) & (cols < grid.cols)
        flat = (
            np.clip(rows, 0, grid.rows - 1)[:, None] * grid.cols
            + np.clip(cols, 0, grid.cols - 1)[None, :]
        ).ravel()
        shape = (size, size)
        mt = np.take(m_t.reshape(-1), flat).reshape(shape)
        mf = np.take(m_f.reshape(-1), flat).reshape(shape)
        seen = np.take(last_seen.reshape(-1), flat).reshape(shape)
        out = np.empty((len(CHANNELS), size, size), dtype=np.float32)
        belief, uncertain, age, mates, on_map = out
        # belief = (1 + m_t - m_f) / 2, in [0, 1] since m_t, m_f >= 0 and m_t + m_f <= 1
        np.subtract(mt, mf, out=belief, casting="same_kind")
        belief += 1.0
        belief *= 0.5
        if self.cells_per_px > 1:
            self._raise_peaks(belief, peaks if peaks is not None else peak_cells(m_t, m_f), ai, aj)
        np.add(mt, mf, out=uncertain, casting="same_kind")
        np.subtract(1.0, uncertain, out=uncertain)
        np.maximum(uncertain, 0.0, out=uncertain)  # 1 - (m_t + m_f) rounds to -1e-16
        np.subtract(map_tick, seen, out=age, casting="unsafe")
        age *= self._age_scale
        np.minimum(age, 1.0, out=age)
        mates[...] = 0.0
        self._paint_mates(mates, rows, cols, ai, aj, mates_xy, mates_radius_m)
        np.multiply(row_ok[:, None], col_ok[None, :], out=on_map, casting="unsafe")
        if not (row_ok.all() and col_ok.all()):
            out[:4] *= on_map
        if self.dtype == np.uint8:
            return np.rint(out * 255.0).astype(np.uint8)
        return out

    def _paint_mates(
        self,
        mates: np.ndarray,
        rows: np.ndarray,
        cols: np.ndarray,
        ai: int,
        aj: int,
        mates_xy: np.ndarray,
        mates_radius_m: np.ndarray,
    ) -> None:
        """Set to 1 the pixels whose sample cell's centre lies in a mate's footprint.

        Each disc is tested only on the block of pixels that can hold it (pixel
        centres are a regular lattice, so the block follows from the disc's extent).
        """
        cell = self.grid.cell_m
        k = self.cells_per_px
        size = self.params.size_px
        half = size // 2
        px = (cols + 0.5) * cell  # the pixels' sample-cell centres [m]
        py = (rows + 0.5) * cell
        for (mx, my), radius in zip(
            np.asarray(mates_xy, dtype=float).reshape(-1, 2),
            np.asarray(mates_radius_m, dtype=float).reshape(-1),
            strict=True,
        ):
            if not radius > 0:
                continue
            # px[c] = (aj + (c - half) k + 0.5) cell; py[r] = (ai + (half - r) k + 0.5) cell
            c0 = max(0, math.ceil(half + ((mx - radius) / cell - 0.5 - aj) / k))
            c1 = min(size - 1, math.floor(half + ((mx + radius) / cell - 0.5 - aj) / k))
            r0 = max(0, math.ceil(half - ((my + radius) / cell - 0.5 - ai) / k))
            r1 = min(size - 1, math.floor(half - ((my - radius) / cell - 0.5 - ai) / k))
            if c0 > c1 or r0 > r1:
                continue
            dx2 = (px[c0 : c1 + 1] - mx) ** 2
            dy2 = (py[r0 : r1 + 1] - my) ** 2
            block = mates[r0 : r1 + 1, c0 : c1 + 1]
            block[dy2[:, None] + dx2[None, :] <= radius * radius] = 1.0

    def _raise_peaks(self, belief: np.ndarray, peaks: Peaks, ai: int, aj: int) -> None:
        """Raise each pixel's belief to that of its peak cells (``m_t >= PEAK_BELIEF``)."""
        if peaks.rows.size == 0:
            return
        k = self.cells_per_px
        size = self.params.size_px
        # cell offset d lies in the pixel whose centre is round-half-down(d / k) away
        half, shift = size // 2, k // 2
        rows = half - (peaks.rows - ai + shift) // k
        cols = half + (peaks.cols - aj + shift) // k
        inside = (rows >= 0) & (rows < size) & (cols >= 0) & (cols < size)
        if inside.any():
            np.maximum.at(belief, (rows[inside], cols[inside]), peaks.belief[inside])

    def state(
        self,
        position: np.ndarray,
        velocity: np.ndarray,
        max_speed: float,
        time_fraction: float,
        planned: bool,
    ) -> np.ndarray:
        """The ``"state"`` vector, shape ``(6,)``, ``float32`` in ``[-1, 1]``.

        Parameters
        ----------
        position : ndarray, shape (>= 2,)
            Position [m].
        velocity : ndarray, shape (>= 2,)
            Velocity [m/s].
        max_speed : float
            The vehicle's speed limit [m/s].
        time_fraction : float
            Mission time over duration [-].
        planned : bool
            Whether the next action is used.
        """
        grid = self.grid
        values = np.array(
            [
                2.0 * float(position[0]) / grid.width_m - 1.0,
                2.0 * float(position[1]) / grid.height_m - 1.0,
                float(velocity[0]) / max_speed,
                float(velocity[1]) / max_speed,
                time_fraction,
                1.0 if planned else 0.0,
            ],
            dtype=np.float32,
        )
        return np.clip(values, -1.0, 1.0)
