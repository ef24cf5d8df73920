"""Small scenarios shared by the tests."""

from __future__ import annotations

from typing import Any

from uavsim.scenario import Scenario, parse_scenario

#: Settings of a 25 m/s east wind for 6 s: it blows an agent off the map within seconds.
WIND_OFF_THE_MAP: dict[str, Any] = {
    "timing.duration_s": 6.0,
    "wind.enabled": True,
    "wind.mean_xy": [25.0, 0.0],
}

#: Three agents (one on a pre-programmed route) and two targets (one moving) on a
#: 120 x 80 m map, flown by ``efe``; ``duration_s`` is filled in by :func:`trio`.
TRIO = """
name = "trio"
seed = 5
[map]
width_m = 120.0
height_m = 80.0
cell_m = 2.0
[timing]
duration_s = {duration_s}
planner_hz = 5.0
[planner]
name = "efe"
min_separation_m = 15.0
[[agents]]
name = "a"
start_xy = [20.0, 20.0]
altitude_m = 30.0
waypoints = [[40.0, 40.0]]
[[agents]]
name = "b"
start_xy = [60.0, 60.0]
altitude_m = 30.0
[[agents]]
name = "c"
start_xy = [100.0, 20.0]
altitude_m = 30.0
[[targets]]
start_xy = [40.0, 50.0]
[[targets]]
start_xy = [90.0, 30.0]
velocity_xy = [-1.0, 0.5]
"""


def trio(duration_s: float = 4.0, **settings: Any) -> Scenario:
    """The ``TRIO`` scenario lasting ``duration_s`` [s], with scenario ``settings``
    (key path -> value) applied."""
    scenario = parse_scenario(TRIO.format(duration_s=duration_s))
    return scenario.with_settings(settings) if settings else scenario
