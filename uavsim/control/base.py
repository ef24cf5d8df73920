"""The controller interface, the setpoint type and the registry of controllers by name.

Every controller maps the measured :class:`~models.quadrotor.VehicleState` and a
:class:`Setpoint` to four rotor-speed commands [rad/s]::

    ctrl = make_controller("lqr", RECON)
    ctrl.reset()
    w_cmd = ctrl.update(state, Setpoint((10.0, 0.0, 100.0)), dt=1 / 240)

Controllers are stateful (integrators, previous measurements); call ``reset()`` before
reusing one on a new flight.
"""

from __future__ import annotations

import importlib
from typing import Any, NamedTuple, Protocol, runtime_checkable

from models.quadrotor import QuadrotorParams, VehicleState
from uavsim.errors import ConfigError

_ZERO3 = (0.0, 0.0, 0.0)


class Setpoint(NamedTuple):
    """A tracking reference.

    Attributes
    ----------
    pos : tuple of 3 floats
        Position, world ENU [m].
    vel : tuple of 3 floats
        Velocity feedforward, world [m/s] (zero for a plain position setpoint).
    acc : tuple of 3 floats
        Acceleration feedforward, world [m/s^2].
    yaw : float
        Heading [rad].
    """

    pos: tuple[float, float, float]
    vel: tuple[float, float, float] = _ZERO3
    acc: tuple[float, float, float] = _ZERO3
    yaw: float = 0.0


@runtime_checkable
class Controller(Protocol):
    """What the flight stack needs from a controller."""

    def reset(self) -> None:
        """Clear integrators and memories (start of a new flight)."""

    def update(self, state: VehicleState, setpoint: Setpoint, dt: float) -> list[float]:
        """Return the four rotor-speed commands [rad/s] for this control period.

        Parameters
        ----------
        state : VehicleState
            Measured state (world-frame angular velocity, quaternion x, y, z, w).
        setpoint : Setpoint
            Reference position, velocity and acceleration feedforward and yaw.
        dt : float
            Control period [s].
        """
        ...


#: Controllers by name: (module, class). Imported lazily, like the CLI commands.
CONTROLLERS: dict[str, tuple[str, str]] = {
    "pid": ("uavsim.control.pid", "PIDController"),
    "lqr": ("uavsim.control.lqr", "LQRController"),
}


def controller_class(name: str) -> type:
    """The controller class registered under ``name``; unknown names raise ConfigError."""
    try:
        module_name, class_name = CONTROLLERS[name]
    except KeyError:
        known = ", ".join(sorted(CONTROLLERS))
        raise ConfigError(f"unknown controller {name!r} (choose from {known})") from None
    return getattr(importlib.import_module(module_name), class_name)


def make_controller(name: str, params: QuadrotorParams, **options: Any) -> Controller:
    """Build the controller ``name`` for ``params``; options go to its constructor."""
    return controller_class(name)(params, **options)
