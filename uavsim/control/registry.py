"""Controllers by name: the registry that ``agents.controller`` and ``--controller`` read.

A registry module imports its implementations (lazily, when a name is first used: a fleet
of PID controllers never imports python-control), never the other way round.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from uavsim.control.base import Controller
from uavsim.errors import ConfigError
from uavsim.models.quadrotor import QuadrotorParams
from uavsim.models.registry import Registry, UnknownNameError

__all__ = ["CONTROLLERS", "ControllerKind", "controller_class", "make_controller"]


@dataclass(frozen=True)
class ControllerKind:
    """A registered controller."""

    #: The controller class, built as ``cls(params, **options)``.
    cls: type
    #: Name of its tuning table in scenarios and tune configs (``"gains"``, ``"weights"``):
    #: ``[controller.NAME.TABLE]``.
    table: str
    #: The frozen dataclass of that table.
    tuning: type
    #: Default tuning per vehicle preset name.
    defaults: Mapping[str, Any]


def _pid() -> ControllerKind:
    from uavsim.control.pid import DEFAULT_PID_GAINS, PIDController, PIDGains

    return ControllerKind(PIDController, "gains", PIDGains, DEFAULT_PID_GAINS)


def _lqr() -> ControllerKind:
    from uavsim.control.lqr import DEFAULT_LQR_WEIGHTS, LQRController, LQRWeights

    return ControllerKind(LQRController, "weights", LQRWeights, DEFAULT_LQR_WEIGHTS)


#: Controllers by name (``agents.controller``, ``--controller``); imported when first used.
CONTROLLERS: Registry[ControllerKind] = Registry("controller")
CONTROLLERS.register(
    "pid",
    loader=_pid,
    summary="cascaded PID (PX4-like) with anti-windup, speed and tilt limits",
    source="built-in",
)
CONTROLLERS.register(
    "lqr",
    loader=_lqr,
    summary="LQR on the hover linearisation (python-control), integral action",
    source="built-in",
)


def controller_class(name: str) -> type:
    """The controller class registered under ``name``; unknown names raise ConfigError."""
    try:
        return CONTROLLERS.get(name).cls
    except UnknownNameError as exc:
        raise ConfigError(str(exc)) from None


def make_controller(name: str, params: QuadrotorParams, **options: Any) -> Controller:
    """Build the controller ``name`` for ``params``; options go to its constructor."""
    return controller_class(name)(params, **options)
