"""PyBullet bodies of the scene: ground targets and occluders.

Targets are vehicle-sized boxes resting on the ground (whose top face is ``z = 0``), yawed
along their velocity. They have no mass: their motion comes from :mod:`uavsim.models.targets` and
is imposed each tick with ``resetBasePositionAndOrientation``, so physics never pushes
them around; a target that leaves the map is removed from the client.

Occluders (buildings, tree canopy) are static boxes; canopy floats at ``base_z`` above
the ground (trunks are not modelled: they hide little from a nadir camera).

Every call passes ``physicsClientId``; nothing here connects to PyBullet by itself.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from uavsim.models.scene import OccluderSpec
from uavsim.models.targets import TargetSpec
from uavsim.sim._pybullet import pb
from uavsim.sim.readings import LiveTarget

#: Colours used when the GUI is on (RGBA).
TARGET_RGBA: tuple[float, float, float, float] = (0.1, 0.1, 0.1, 1.0)
OCCLUDER_RGBA: tuple[float, float, float, float] = (0.55, 0.5, 0.45, 1.0)
CANOPY_RGBA: tuple[float, float, float, float] = (0.2, 0.5, 0.2, 0.9)


def _yaw_quaternion(yaw_rad: float) -> tuple[float, float, float, float]:
    half = 0.5 * yaw_rad
    return (0.0, 0.0, math.sin(half), math.cos(half))


def _box_body(
    client_id: int,
    size_xyz: Sequence[float],
    center_xyz: Sequence[float],
    yaw_rad: float,
    rgba: Sequence[float],
) -> int:
    half = [0.5 * float(s) for s in size_xyz]
    collision = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=half, physicsClientId=client_id)
    visual = pb.createVisualShape(
        pb.GEOM_BOX, halfExtents=half, rgbaColor=list(rgba), physicsClientId=client_id
    )
    return pb.createMultiBody(
        baseMass=0.0,
        baseCollisionShapeIndex=collision,
        baseVisualShapeIndex=visual,
        basePosition=[float(c) for c in center_xyz],
        baseOrientation=_yaw_quaternion(yaw_rad),
        physicsClientId=client_id,
    )


@dataclass
class TargetBodies:
    """The target boxes of one client, kept in step with the target positions.

    Create with :func:`create_target_bodies`.
    """

    #: PyBullet client the bodies live in.
    client_id: int
    #: The targets, in scenario order.
    specs: tuple[TargetSpec, ...]
    #: Body id per target; ``None`` once a target has been removed.
    body_ids: list[int | None]
    #: Last ground positions set [m]; an array, shape ``(n, 2)``.
    positions: NDArray[np.float64] = field(repr=False)

    @property
    def alive(self) -> NDArray[np.bool_]:
        """``(n,)`` True for targets whose body still exists."""
        return np.array([b is not None for b in self.body_ids], dtype=bool)

    def sync(self, positions_xy: NDArray[np.float64], alive: NDArray[np.bool_]) -> tuple[int, ...]:
        """Move live target bodies to new positions and remove the ones no longer alive.

        Parameters
        ----------
        positions_xy : ndarray, shape (n, 2)
            Ground positions [m] (e.g. :attr:`uavsim.models.targets.TargetField.positions`).
        alive : ndarray of bool, shape (n,)
            Which targets are still on the map; a removed target is never re-created.

        Returns
        -------
        tuple of int
            Indices of the targets whose bodies were removed by this call.
        """
        pos = np.asarray(positions_xy, dtype=np.float64)
        keep = np.asarray(alive, dtype=bool)
        n = len(self.specs)
        if pos.shape != (n, 2):
            raise ValueError(f"positions_xy: expected shape ({n}, 2), got {pos.shape}")
        if keep.shape != (n,):
            raise ValueError(f"alive: expected shape ({n},), got {keep.shape}")
        removed: list[int] = []
        for k, spec in enumerate(self.specs):
            body = self.body_ids[k]
            if body is None:
                continue
            if not keep[k]:
                pb.removeBody(body, physicsClientId=self.client_id)
                self.body_ids[k] = None
                removed.append(k)
                continue
            # Unmoved (stationary) boxes skip the pose reset: it is the costly call.
            if pos[k, 0] != self.positions[k, 0] or pos[k, 1] != self.positions[k, 1]:
                pb.resetBasePositionAndOrientation(
                    body,
                    [float(pos[k, 0]), float(pos[k, 1]), 0.5 * spec.size_m[2]],
                    _yaw_quaternion(spec.heading_rad),
                    physicsClientId=self.client_id,
                )
            self.positions[k] = pos[k]
        return tuple(removed)

    def live(self) -> tuple[LiveTarget, ...]:
        """The targets still in the simulation, for :meth:`RaycastSensor.observe`."""
        return tuple(
            LiveTarget(
                index=k,
                body_id=body,
                xy=(float(self.positions[k, 0]), float(self.positions[k, 1])),
                center_z=0.5 * self.specs[k].size_m[2],
            )
            for k, body in enumerate(self.body_ids)
            if body is not None
        )


def create_target_bodies(
    client_id: int,
    specs: Sequence[TargetSpec],
    positions_xy: NDArray[np.float64] | None = None,
    alive: NDArray[np.bool_] | None = None,
    rgba: Sequence[float] = TARGET_RGBA,
) -> TargetBodies:
    """Create one box per target, resting on the ground.

    Parameters
    ----------
    client_id : int
        PyBullet client.
    specs : sequence of TargetSpec
        The ``n`` targets.
    positions_xy : ndarray, shape (n, 2), optional
        Initial ground positions [m]; default: the specs' start positions.
    alive : ndarray of bool, shape (n,), optional
        Targets to create; the others get no body (``None``). Default: all.
    rgba : sequence of 4 floats
        Colour in the GUI.

    Returns
    -------
    TargetBodies
    """
    specs = tuple(specs)
    n = len(specs)
    if positions_xy is None:
        pos = np.array([s.start_xy for s in specs], dtype=np.float64).reshape(n, 2)
    else:
        pos = np.array(positions_xy, dtype=np.float64).reshape(n, 2)
    keep = np.ones(n, dtype=bool) if alive is None else np.asarray(alive, dtype=bool)
    body_ids: list[int | None] = []
    for k, spec in enumerate(specs):
        if not keep[k]:
            body_ids.append(None)
            continue
        center = (pos[k, 0], pos[k, 1], 0.5 * spec.size_m[2])
        body_ids.append(_box_body(client_id, spec.size_m, center, spec.heading_rad, rgba))
    return TargetBodies(client_id=client_id, specs=specs, body_ids=body_ids, positions=pos)


@dataclass(frozen=True)
class OccluderBodies:
    """The occluder boxes of one client."""

    #: PyBullet client.
    client_id: int
    #: Body id per occluder, in scenario order.
    body_ids: tuple[int, ...]


def create_occluders(client_id: int, specs: Sequence[OccluderSpec]) -> OccluderBodies:
    """Create one static box per occluder.

    Parameters
    ----------
    client_id : int
        PyBullet client.
    specs : sequence of OccluderSpec
        Boxes: footprint centre ``center_xy`` [m], size ``size_xyz`` [m] and bottom
        height ``base_z`` [m] (0 for a building, > 0 for canopy).

    Returns
    -------
    OccluderBodies
    """
    ids: list[int] = []
    for spec in specs:
        sx, sy, sz = spec.size_xyz
        center = (spec.center_xy[0], spec.center_xy[1], spec.base_z + 0.5 * sz)
        rgba = CANOPY_RGBA if spec.base_z > 0.0 else OCCLUDER_RGBA
        ids.append(_box_body(client_id, (sx, sy, sz), center, 0.0, rgba))
    return OccluderBodies(client_id=client_id, body_ids=tuple(ids))
