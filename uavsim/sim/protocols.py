"""The simulation as the mission sees it: typed contracts of the world, fleet, sensor and targets.

The mission (:mod:`uavsim.mission`) and the learning environments hold these, never the
concrete classes, so that a flight stack is chosen at run time (PyBullet rigid bodies,
:class:`uavsim.sim.fleet.PyBulletFleet`, or kinematic point masses,
:class:`uavsim.sim.kinematic.KinematicFleet`) and so that naming the types loads no
PyBullet. Each built-in implementation is checked against its protocol by the tests.

Arrays are world ENU, metres, seconds, radians; one row per agent in scenario order.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uavsim.errors import ConfigError
from uavsim.models.grid import Grid
from uavsim.sim.readings import LiveTarget, SensorReading

__all__ = ["Fleet", "Sensor", "TargetBodies", "World"]


@runtime_checkable
class World(Protocol):
    """A physics world (one PyBullet client)."""

    #: The physics client id the sensor's rays and the bodies use.
    client: int
    #: Physics rate [Hz].
    physics_hz: int
    #: Physics step [s].
    dt: float

    def close(self) -> None:
        """Disconnect; idempotent."""
        ...


def checked_setpoints(positions: ArrayLike, n: int) -> NDArray[np.float64]:
    """``positions`` as the float array every :meth:`Fleet.set_setpoints` takes.

    Parameters
    ----------
    positions : array_like, shape (n, 3)
        Targets, world ENU [m], one row per vehicle in spec order.
    n : int
        Number of vehicles.

    Raises
    ------
    ConfigError
        Another shape, or a value that is not finite.
    """
    pos = np.asarray(positions, dtype=float)
    if pos.shape != (n, 3):
        raise ConfigError(f"setpoints must have shape ({n}, 3), got {pos.shape}")
    if not np.all(np.isfinite(pos)):
        raise ConfigError("setpoints must be finite")
    return pos


@runtime_checkable
class Fleet(Protocol):
    """The team's vehicles, flown together (rigid bodies or point masses)."""

    @property
    def n(self) -> int:
        """Number of vehicles."""
        ...

    def set_setpoints(self, positions: ArrayLike) -> None:
        """Every vehicle's target position, shape (n, 3) [m] (see :func:`checked_setpoints`)."""
        ...

    def step(self, n_steps: int = 1) -> None:
        """Advance ``n_steps`` physics steps."""
        ...

    def positions(self) -> NDArray[np.float64]:
        """Body positions, shape (n, 3) [m]."""
        ...

    def velocities(self) -> NDArray[np.float64]:
        """Body velocities, shape (n, 3) [m/s]."""
        ...

    def quaternions(self) -> NDArray[np.float64]:
        """Attitudes as (x, y, z, w) quaternions, shape (n, 4)."""
        ...

    def tilts(self) -> NDArray[np.float64]:
        """Angle between each body's z axis and the vertical, shape (n,) [rad]."""
        ...

    def energies_j(self) -> NDArray[np.float64]:
        """Electrical energy each vehicle has drawn since the start, shape (n,) [J]."""
        ...

    def depleted(self) -> NDArray[np.bool_]:
        """True for agents whose battery has ended their flight, shape (n,)."""
        ...

    def phases(self) -> list[str]:
        """Each agent's flight phase (``"flying"``, ``"landing"``, ``"landed"``, ``"lost"``)."""
        ...


@runtime_checkable
class Sensor(Protocol):
    """A camera that raycasts one observation (:class:`uavsim.sim.camera.RaycastSensor`)."""

    def observe(
        self,
        client_id: int,
        camera_xyz: Sequence[float],
        targets: Sequence[LiveTarget],
        occluder_ids: Sequence[int],
        grid: Grid,
        attitude_quat: Sequence[float] | None = None,
    ) -> SensorReading:
        """What the camera at ``camera_xyz`` sees of ``targets`` on ``grid``."""
        ...


@runtime_checkable
class TargetBodies(Protocol):
    """The targets' bodies in the world, kept in step with their true positions."""

    def sync(self, positions_xy: NDArray[np.float64], alive: NDArray[np.bool_]) -> tuple[int, ...]:
        """Move the bodies, remove the dead; the indices removed now."""
        ...

    def live(self) -> tuple[LiveTarget, ...]:
        """The targets still in the world."""
        ...
