"""Planners on missions nobody tuned for (issue 12): both failures reproduced with the
old rule, and gone with the new one.

- ``efe`` parked beside buildings: cells it can never see kept the full information
  value of unseen ground. With the old rule (``occlusion = false``, and no horizon
  term, ``c = 4``; one move, the unweighted sum, no idleness budget) it still parks on
  an ``urban`` mission; with it on, it flies the map.
- ``aif`` rode the map's edge: the argmin sat on the clipped edge and the waypoint was
  clipped onto it. With the edge band off (``edge_margin_fraction = 0``) it still does on
  a ``paper-random`` mission; on, it never comes within 10 m of the edge in the second
  half.

The missions are drawn from the tuning seeds (1001-1010), not from the evaluation seeds.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from team import Team, plan_team

import uavsim.sim._pybullet  # noqa: F401
from uavsim.mission.loop import run_mission
from uavsim.models.grid import Grid
from uavsim.models.scene import OccluderSpec
from uavsim.models.sensor import SensorParams, observation_scores
from uavsim.planner.aif import AifPlanner
from uavsim.planner.efe import EfePlanner
from uavsim.planner.protocol import AgentView, PlannerView
from uavsim.planner.routing import TeamRules
from uavsim.scenario.generate import generate_family


def fly(family: str, seed: int, settings: dict[str, Any]) -> tuple[Any, np.ndarray]:
    scenario = generate_family(family, seed, {"output.figures": False, **settings})
    result = run_mission(scenario)
    return scenario, result.ticks.positions[:, :, :2]


def parked(xy: np.ndarray) -> float:
    """Share of the second half's ticks within 40 m of that half's median position."""
    half = xy[len(xy) // 2 :]
    med = np.median(half, axis=0)
    return float(np.mean(np.hypot(*(half - med).transpose(2, 0, 1)) < 40.0))


def on_edge(xy: np.ndarray, width: float, height: float) -> float:
    """Share of the second half's ticks within 10 m of the map's edge."""
    half = xy[len(xy) // 2 :]
    d = np.minimum.reduce(
        [half[..., 0], width - half[..., 0], half[..., 1], height - half[..., 1]]
    )
    return float(np.mean(d < 10.0))


def test_efe_no_longer_parks_beside_buildings() -> None:
    base = {"planner.name": "efe", "timing.duration_s": 120.0}
    old_rule = {  # the efe before issue 12: no occlusion, no horizon, c = 4 nats
        "planner.options.occlusion": False,
        "planner.options.horizon_weight": 0.0,
        "planner.options.target_preference": 4.0,
        # and what came after it: one move, the unweighted sum, no idleness budget
        "planner.options.depth": 1,
        "planner.options.priority": 0.5,
        "planner.options.budget": False,
    }
    scenario, old = fly("urban", 1003, {**base, **old_rule})
    assert scenario.occluders and parked(old) == 1.0  # the failure, reproduced
    _, new = fly("urban", 1003, base)
    assert parked(new) < 0.5
    assert np.ptp(new[:, 0, 0]) > 250.0  # it crossed most of the 600 m map


def test_aif_no_longer_rides_the_edge() -> None:
    base = {"planner.name": "aif", "timing.duration_s": 240.0}
    scenario, old = fly(
        "paper-random", 1006, {**base, "planner.options.edge_margin_fraction": 0.0}
    )
    w, h = scenario.map.width_m, scenario.map.height_m
    assert on_edge(old, w, h) > 0.5  # the failure, reproduced
    _, new = fly("paper-random", 1006, base)
    assert on_edge(new, w, h) == 0.0


def test_efe_visibility_declared_and_learned() -> None:
    grid = Grid(rows=60, cols=60, cell_m=1.0)
    planner = EfePlanner()
    team = Team(grid, planner, 1)
    sensor = SensorParams()
    building = OccluderSpec(center_xy=(40.0, 30.0), size_xyz=(6.0, 6.0, 10.0))
    # hide a 4 x 4 block west of the nadir from the camera, as a building's shadow would
    visible = np.ones(grid.window(np.array([30.0, 30.0]), 20.0).shape, dtype=bool)
    win = grid.window(np.array([30.0, 30.0]), 20.0)
    visible[28 - win.i0 : 32 - win.i0, 14 - win.j0 : 18 - win.j0] = False
    sw = observation_scores(grid, sensor, (30.0, 30.0), 20.0, visible=visible)
    for k in range(3):
        team.map.update([sw])
        plan_team(
            planner,
            team.map,
            [sw],
            np.array([[30.0, 30.0]]),
            team.routes,
            TeamRules(dt_s=0.2, rate_hz=5.0, occluders=(building,)),
            time_s=0.2 * k,
        )
    v = planner.visibility
    assert v[30, 40] == 0.0 and v[27, 37] == 0.0  # under the declared building
    assert v[30, 15] == 1.0 / 4.0  # hidden in 3 of 3 looks: (0 + 1) / (0 + 3 + 1)
    assert v[30, 25] == 1.0  # seen in 3 of 3: (3 + 1) / (3 + 0 + 1)
    assert v[5, 5] == 1.0  # never in a footprint: no evidence either way
    # a policy toward the hidden block is worth less than with occlusion ignored
    blind = EfePlanner(occlusion=False)
    team2 = Team(grid, blind, 1)
    team2.map.update([sw])
    blind.observe(_view(team2, sw))
    planner.observe(_view(team, sw))
    g_aware = planner.expected_free_energy(np.array([30.0, 30.0]), 20.0, 10.0)[1]
    g_blind = blind.expected_free_energy(np.array([30.0, 30.0]), 20.0, 10.0)[1]
    assert np.all(g_aware <= g_blind + 1e-12) and np.any(g_aware < g_blind - 1e-6)


def _view(team: Team, sw: Any) -> PlannerView:
    agent = AgentView(0, np.array([30.0, 30.0]), 20.0, sw, np.array([30.5, 30.5]), 0.0, 10.0)
    return PlannerView(team.map.view(), (agent,), team.map.tick, 0.0, 0.2, 5.0)


def test_aif_argmin_leaves_out_the_edge_band() -> None:
    grid = Grid(rows=100, cols=100, cell_m=1.0)
    sensor = SensorParams()
    planner = AifPlanner()
    team = Team(grid, planner, 1)
    pos = np.array([3.0, 50.0])
    out = team.tick([(pos, observation_scores(grid, sensor, pos, 20.0))])
    # the band is r/2 = 10 m wide: the argmin, and so the heading, point inward
    assert out.waypoints[0, 0] > pos[0] + 5.0
    old = AifPlanner(edge_margin_fraction=0.0)
    team = Team(grid, old, 1)
    out = team.tick([(pos, observation_scores(grid, sensor, pos, 20.0))])
    assert out.argmin_xy[0, 0] < 10.0  # the map's own argmin lies in the band
