"""The controller interface and the setpoint type.

Every controller maps the measured :class:`~uavsim.models.quadrotor.VehicleState` and a
:class:`Setpoint` to four rotor-speed commands [rad/s]::

    ctrl = make_controller("lqr", RECON)  # uavsim.control.registry
    ctrl.reset()
    w_cmd = ctrl.update(state, Setpoint((10.0, 0.0, 100.0)), dt=1 / 240)

Controllers are stateful (integrators, previous measurements); call ``reset()`` before
reusing one on a new flight.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple, Protocol, runtime_checkable

from uavsim.models.quadrotor import VehicleState

_ZERO3 = (0.0, 0.0, 0.0)


class Setpoint(NamedTuple):
    """A tracking reference."""

    #: Position, world ENU [m].
    pos: tuple[float, float, float]
    #: Velocity feedforward, world [m/s] (zero for a plain position setpoint).
    vel: tuple[float, float, float] = _ZERO3
    #: Acceleration feedforward, world [m/s^2].
    acc: tuple[float, float, float] = _ZERO3
    #: Heading [rad].
    yaw: float = 0.0


@dataclass(frozen=True)
class CompiledForm:
    """A controller as the fleet's compiled step loop flies it (:mod:`uavsim.sim._fleet_kernels`).

    A built-in controller hands this over through ``compiled_form()`` and takes its state
    back through ``load_compiled_state(state)``, so the compiled loop never reads a
    controller's attributes.
    """

    #: Which compiled law flies it: ``"pid"`` or ``"lqr"``.
    mode: str
    #: Everything the law needs that flying does not change, in the kernel's order.
    constants: tuple[float, ...]
    #: Integrators and memories, in the kernel's order.
    state: tuple[float, ...]


@runtime_checkable
class Compilable(Protocol):
    """A controller the compiled step loop can fly (PID, LQR)."""

    def compiled_form(self) -> CompiledForm | None:
        """Its constants and state, or ``None`` when it must fly in Python (a subclass
        that changes ``update``)."""
        ...

    def load_compiled_state(self, state: Sequence[float]) -> None:
        """Take back the state the compiled loop flew on (``CompiledForm.state`` order)."""
        ...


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
