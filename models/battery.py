"""Battery parameter sets (pure data, no PyBullet).

A battery is an energy budget: the flight stack (:class:`uavsim.sim.fleet.PyBulletFleet`)
integrates each vehicle's electrical energy (``QuadrotorParams.motor_efficiency``, see
:func:`uavsim.models.quadrotor.rotor_power`) and ends the flight when the usable part of the
pack is spent. Voltage sag, temperature and the rate dependence of the capacity are not
modelled: the capacity is the pack's rated energy.
"""

from __future__ import annotations

from dataclasses import dataclass

from uavsim.models.options import check_bounds

#: Joules per watt-hour.
J_PER_WH = 3600.0


@dataclass(frozen=True)
class BatteryParams:
    """A battery pack."""

    #: Preset name.
    name: str
    #: Rated energy of the pack [Wh].
    capacity_wh: float
    #: Share of ``capacity_wh`` that the mission may use before the flight ends [-]; the rest is
    #: the reserve that a landing flies on (a vehicle that spends the whole capacity before
    #: touching down loses power and falls).
    usable_fraction: float = 0.8

    def __post_init__(self) -> None:
        check_bounds(self, capacity_wh="> 0")
        if not 0.0 < self.usable_fraction <= 1.0:
            raise ValueError(f"usable_fraction: must be in (0, 1], got {self.usable_fraction!r}")

    @property
    def capacity_j(self) -> float:
        """Rated energy [J]."""
        return self.capacity_wh * J_PER_WH

    @property
    def usable_j(self) -> float:
        """Energy the mission may use [J]."""
        return self.usable_fraction * self.capacity_j


# DJI TB47D, the Matrice 100's standard pack: 4500 mAh, 22.2 V (6S), 99.9 Wh (DJI M100
# specifications). 20 % kept in reserve for the landing (an operating rule, not a
# property of the pack).
TB47D = BatteryParams(name="tb47d", capacity_wh=99.9, usable_fraction=0.8)

# Crazyflie 2.1 stock pack: 250 mAh single-cell LiPo, 3.7 V nominal -> 0.925 Wh
# (Bitcraze Crazyflie 2.1 datasheet).
CF_250MAH = BatteryParams(name="cf-250mah", capacity_wh=0.925, usable_fraction=0.8)

#: The battery of each vehicle preset (keys of :data:`uavsim.models.quadrotor.VEHICLES`).
DEFAULT_BATTERIES: dict[str, BatteryParams] = {"recon": TB47D, "cf2x": CF_250MAH}
