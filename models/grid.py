"""Map grid geometry (README, "The planner": frames and grid).

World frame ENU, metres. Cell ``(i, j)`` (row ``i``, column ``j``) covers
``x in [j*c, (j+1)*c)`` and ``y in [i*c, (i+1)*c)`` for cell size ``c``; its centre is
``((j + 0.5) c, (i + 0.5) c)``. Grid arrays are ``float64`` of shape ``(rows, cols)``.

The geometry here is always the square lattice; a hex topology changes only the
neighbourhood used by the planner's diffusion (:mod:`uavsim.planner.stencil`), not where cell
centres lie.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Window:
    """Half-open index ranges ``[i0, i1) x [j0, j1)`` of a rectangular block of cells."""

    i0: int
    i1: int
    j0: int
    j1: int

    @property
    def shape(self) -> tuple[int, int]:
        """``(rows, cols)`` of the block."""
        return (self.i1 - self.i0, self.j1 - self.j0)

    @property
    def slices(self) -> tuple[slice, slice]:
        """Row and column slices to index a full-grid array with."""
        return (slice(self.i0, self.i1), slice(self.j0, self.j1))

    @property
    def is_empty(self) -> bool:
        """True when the block holds no cell."""
        return self.i1 <= self.i0 or self.j1 <= self.j0


def bounding_window(windows: Sequence[Window]) -> Window:
    """Smallest block holding every non-empty window (empty if there is none)."""
    live = [w for w in windows if not w.is_empty]
    if not live:
        return Window(0, 0, 0, 0)
    return Window(
        min(w.i0 for w in live),
        max(w.i1 for w in live),
        min(w.j0 for w in live),
        max(w.j1 for w in live),
    )


@dataclass(frozen=True)
class Grid:
    """A rectangular map of square cells."""

    #: Number of rows (cells along y, north).
    rows: int
    #: Number of columns (cells along x, east).
    cols: int
    #: Cell edge length [m].
    cell_m: float

    def __post_init__(self) -> None:
        if int(self.rows) != self.rows or self.rows < 1:
            raise ValueError(f"rows: must be a positive integer, got {self.rows!r}")
        if int(self.cols) != self.cols or self.cols < 1:
            raise ValueError(f"cols: must be a positive integer, got {self.cols!r}")
        if not (self.cell_m > 0 and math.isfinite(self.cell_m)):
            raise ValueError(f"cell_m: must be a positive finite number, got {self.cell_m!r}")

    @classmethod
    def from_extent(cls, width_m: float, height_m: float, cell_m: float) -> Grid:
        """Grid covering ``[0, width_m) x [0, height_m)``, rounding cell counts up."""
        if not cell_m > 0:
            raise ValueError(f"cell_m: must be > 0, got {cell_m!r}")
        if not width_m > 0:
            raise ValueError(f"width_m: must be > 0, got {width_m!r}")
        if not height_m > 0:
            raise ValueError(f"height_m: must be > 0, got {height_m!r}")
        cols = max(1, math.ceil(width_m / cell_m - 1e-9))
        rows = max(1, math.ceil(height_m / cell_m - 1e-9))
        return cls(rows=rows, cols=cols, cell_m=float(cell_m))

    @property
    def shape(self) -> tuple[int, int]:
        """``(rows, cols)``."""
        return (self.rows, self.cols)

    @property
    def width_m(self) -> float:
        """Extent along x [m]."""
        return self.cols * self.cell_m

    @property
    def height_m(self) -> float:
        """Extent along y [m]."""
        return self.rows * self.cell_m

    @property
    def cell_centers_x(self) -> np.ndarray:
        """x of the cell centres of each column [m], shape ``(cols,)``."""
        return (np.arange(self.cols) + 0.5) * self.cell_m

    @property
    def cell_centers_y(self) -> np.ndarray:
        """y of the cell centres of each row [m], shape ``(rows,)``."""
        return (np.arange(self.rows) + 0.5) * self.cell_m

    def cell_of(self, xy: np.ndarray | tuple[float, float]) -> tuple[int, int]:
        """Return the ``(i, j)`` of the cell holding point ``xy`` (clipped to the map)."""
        x, y = float(xy[0]), float(xy[1])
        j = min(max(math.floor(x / self.cell_m), 0), self.cols - 1)
        i = min(max(math.floor(y / self.cell_m), 0), self.rows - 1)
        return (i, j)

    def center_of(self, i: int, j: int) -> tuple[float, float]:
        """Centre ``(x, y)`` [m] of cell ``(i, j)``."""
        return ((j + 0.5) * self.cell_m, (i + 0.5) * self.cell_m)

    def contains(self, xy: np.ndarray | tuple[float, float]) -> bool:
        """True when ``xy`` lies in ``[0, width) x [0, height)``."""
        x, y = float(xy[0]), float(xy[1])
        return 0.0 <= x < self.width_m and 0.0 <= y < self.height_m

    def clip_xy(self, xy: np.ndarray) -> np.ndarray:
        """Clip points to the map (to the closed range of cell centres), shape ``(..., 2)``."""
        half = 0.5 * self.cell_m
        # np.clip's per-column bounds as one pair of ufuncs over both columns (the same
        # comparisons, NaN passed through as np.clip does; a few microseconds less per call)
        lo = np.array([half, half])
        hi = np.array([self.width_m - half, self.height_m - half])
        return np.minimum(np.maximum(np.asarray(xy, dtype=float), lo), hi)

    def window(self, center_xy: np.ndarray | tuple[float, float], radius_m: float) -> Window:
        """Block of cells whose centres may lie within ``radius_m`` of ``center_xy``.

        Parameters
        ----------
        center_xy : array_like, shape (2,)
            Disc centre [m].
        radius_m : float
            Disc radius [m], ``>= 0``.

        Returns
        -------
        Window
            Clipped to the map; may be empty when the disc lies outside it.
        """
        x, y = float(center_xy[0]), float(center_xy[1])
        c = self.cell_m
        # centre of column j is (j + 0.5) c; it is within the radius only if
        # |x - (j + 0.5) c| <= r, i.e. j in [(x - r)/c - 0.5, (x + r)/c - 0.5].
        j0 = max(0, math.ceil((x - radius_m) / c - 0.5))
        j1 = min(self.cols, math.floor((x + radius_m) / c - 0.5) + 1)
        i0 = max(0, math.ceil((y - radius_m) / c - 0.5))
        i1 = min(self.rows, math.floor((y + radius_m) / c - 0.5) + 1)
        return Window(i0, max(i0, i1), j0, max(j0, j1))

    def bounding_window_of(self, centers_xy: np.ndarray, radius_m: float) -> Window:
        """The smallest block holding :meth:`window` of every centre, ``radius_m`` [m]
        around each (the same bounds, computed for all the centres at once; windows
        that are empty are left out, as :func:`bounding_window` does).

        Parameters
        ----------
        centers_xy : ndarray, shape (n, 2)
            Disc centres [m].
        radius_m : float
            Disc radius [m], ``>= 0``.
        """
        xy = np.asarray(centers_xy, dtype=float).reshape(-1, 2)
        c = self.cell_m
        # window()'s bounds, elementwise (the same floating-point operations)
        j0 = np.maximum(0, np.ceil((xy[:, 0] - radius_m) / c - 0.5))
        j1 = np.minimum(self.cols, np.floor((xy[:, 0] + radius_m) / c - 0.5) + 1)
        i0 = np.maximum(0, np.ceil((xy[:, 1] - radius_m) / c - 0.5))
        i1 = np.minimum(self.rows, np.floor((xy[:, 1] + radius_m) / c - 0.5) + 1)
        live = (i1 > i0) & (j1 > j0)
        if not live.any():
            return Window(0, 0, 0, 0)
        return Window(
            int(i0[live].min()), int(i1[live].max()), int(j0[live].min()), int(j1[live].max())
        )

    def window_offsets(
        self, center_xy: np.ndarray | tuple[float, float], window: Window
    ) -> tuple[np.ndarray, np.ndarray]:
        """Offsets of the window's cell centres from ``center_xy`` [m].

        Returns
        -------
        dx : ndarray, shape (cols_w,)
            x offset of each window column.
        dy : ndarray, shape (rows_w,)
            y offset of each window row.
        """
        c = self.cell_m
        dx = (np.arange(window.j0, window.j1) + 0.5) * c - float(center_xy[0])
        dy = (np.arange(window.i0, window.i1) + 0.5) * c - float(center_xy[1])
        return dx, dy

    def disc_mask(
        self, center_xy: np.ndarray | tuple[float, float], radius_m: float, window: Window
    ) -> np.ndarray:
        """Boolean mask over ``window`` of the cells whose centres are within the disc."""
        dx, dy = self.window_offsets(center_xy, window)
        return (dy[:, None] ** 2 + dx[None, :] ** 2) <= radius_m * radius_m
