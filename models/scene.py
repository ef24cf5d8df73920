"""Static scene specifications: occluders (buildings, tree canopy) over the ground.

Plain parameters, no PyBullet: the simulation layer (``uavsim.sim.scene``) builds bodies
from them, and planners may use their footprints to reason about what can be seen
(:func:`footprint_mask`) and where the ground is (:func:`building_mask`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from uavsim.models.grid import Grid

__all__ = ["OccluderSpec", "building_mask", "footprint_mask"]


@dataclass(frozen=True)
class OccluderSpec:
    """A static box that hides the ground from the camera (a building, tree canopy)."""

    #: Centre of the box's footprint [m], inside the map.
    center_xy: tuple[float, float]
    #: Box size along x, y, z [m], each ``> 0``.
    size_xyz: tuple[float, float, float]
    #: Height of the box's bottom face above the ground [m]; ``> 0`` for canopy.
    base_z: float = 0.0

    @property
    def top_z(self) -> float:
        """Height of the box's top face above the ground [m]."""
        return self.base_z + self.size_xyz[2]

    @property
    def is_building(self) -> bool:
        """True for a box standing on the ground (``base_z == 0``), False for canopy."""
        return self.base_z <= 0.0

    @property
    def bounds_xy(self) -> tuple[float, float, float, float]:
        """Horizontal bounds ``(x0, x1, y0, y1)`` of the box [m]."""
        (cx, cy), (sx, sy) = self.center_xy, self.size_xyz[:2]
        return (cx - 0.5 * sx, cx + 0.5 * sx, cy - 0.5 * sy, cy + 0.5 * sy)

    @property
    def rect_xy(self) -> tuple[float, float, float, float]:
        """The box's footprint as ``(center_x, center_y, size_x, size_y)`` [m]."""
        return (self.center_xy[0], self.center_xy[1], self.size_xyz[0], self.size_xyz[1])


def footprint_mask(grid: Grid, occluders: Sequence[OccluderSpec]) -> np.ndarray:
    """Cells whose centres lie under the footprint of any of ``occluders``.

    Parameters
    ----------
    grid : Grid
        The map.
    occluders : sequence of OccluderSpec
        Boxes; a cell centre on a box's edge counts as under it.

    Returns
    -------
    ndarray of bool, shape (rows, cols)
    """
    mask = np.zeros(grid.shape, dtype=bool)
    x = grid.cell_centers_x
    y = grid.cell_centers_y
    for o in occluders:
        x0, x1, y0, y1 = o.bounds_xy
        cols = np.flatnonzero((x >= x0) & (x <= x1))
        rows = np.flatnonzero((y >= y0) & (y <= y1))
        if cols.size and rows.size:
            mask[rows[0] : rows[-1] + 1, cols[0] : cols[-1] + 1] = True
    return mask


def building_mask(grid: Grid, occluders: Sequence[OccluderSpec]) -> np.ndarray:
    """Cells under a building (:attr:`OccluderSpec.is_building`), shape (rows, cols).

    Buildings are not ground a target can be on or a waypoint may lie on; tree canopy
    (a box above the ground) is: targets drive and park under it.
    """
    return footprint_mask(grid, [o for o in occluders if o.is_building])
