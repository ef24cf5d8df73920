"""What the sensor reports, as plain data: detections, readings, the live targets it aims at.

Kept apart from the PyBullet code (:mod:`uavsim.sim.camera`, :mod:`uavsim.sim.scene`) so
that the layers above can name these types without loading PyBullet.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from uavsim.models.grid import Window

__all__ = ["Detection", "LiveTarget", "SensorReading"]


@dataclass(frozen=True)
class LiveTarget:
    """A target body still in the simulation, as the sensor needs it."""

    #: The target's index in the scenario.
    index: int
    #: PyBullet body id.
    body_id: int
    #: True ground position [m].
    xy: tuple[float, float]
    #: Height of the box centre above the ground [m] (the sensor aims its ray there).
    center_z: float


@dataclass(frozen=True)
class Detection:
    """One detected target in a reading."""

    #: Index of the target in the scenario; ``-1`` for a false detection.
    target_index: int
    #: True ground position [m]; ``None`` for a false detection.
    true_xy: tuple[float, float] | None
    #: Estimated ground position [m] (what the planner gets).
    estimate_xy: tuple[float, float]

    @property
    def is_false(self) -> bool:
        """True for a false detection (no target there)."""
        return self.target_index < 0


@dataclass(frozen=True)
class SensorReading:
    """What one camera saw at one instant."""

    #: Camera position [m].
    camera_xyz: tuple[float, float, float]
    #: Footprint centre on the ground [m].
    nadir_xy: tuple[float, float]
    #: Camera height above the ground [m].
    altitude_m: float
    #: Footprint radius [m] (0 when the camera is not above the ground).
    radius_m: float
    #: ``grid.window(nadir_xy, radius_m)``: the block of cells ``visible`` covers.
    window: Window
    #: True detections by ascending target index, then false ones.
    detections: tuple[Detection, ...]
    #: Cells not hidden by occluders; ``None`` when nothing is hidden; an array of bool, shape
    #: ``window.shape``.
    visible: NDArray[np.bool_] | None
    #: Targets that were in the footprint (and got a ray), detected or not.
    raycast_indices: tuple[int, ...]
    #: Rays cast for this reading.
    n_rays: int

    @property
    def estimates_xy(self) -> NDArray[np.float64]:
        """Position estimates ``(k, 2)`` [m], for ``uavsim.models.sensor.observation_scores``."""
        if not self.detections:
            return np.zeros((0, 2), dtype=np.float64)
        return np.array([d.estimate_xy for d in self.detections], dtype=np.float64)

    @property
    def detected_indices(self) -> tuple[int, ...]:
        """Indices of the truly detected targets (false detections left out)."""
        return tuple(d.target_index for d in self.detections if not d.is_false)

    @property
    def is_valid(self) -> bool:
        """False when the camera was not above the ground (no footprint)."""
        return self.radius_m > 0.0
