"""What the learning environments need from a mission: ``Mission.sense()`` (the view
before the move), ``routing.team_view`` and the running metrics, all without changing
any result."""

from __future__ import annotations

import numpy as np
import pytest
import scenarios
from team import plan_team

from uavsim.mission.loop import Mission
from uavsim.planner.efe import EfePlanner
from uavsim.planner.routing import (
    PreprogrammedRoutes,
    TeamRules,
    team_view,
    team_waypoints,
)
from uavsim.scenario import load_scenario


def trio():
    return scenarios.trio(duration_s=6.0)


class Recording:
    """Wraps a planner and keeps every view it was given."""

    def __init__(self, inner) -> None:
        self.inner = inner
        self.views = []

    def reset(self, grid, n_agents, rng) -> None:
        self.inner.reset(grid, n_agents, rng)

    def plan(self, view):
        self.views.append(view)
        return self.inner.plan(view)


def _fly(scenario, *, sense_first: bool, planner=None):
    with Mission(scenario, planner) as mission:
        mission.reset()
        while not mission.done:
            if sense_first:
                first = mission.sense()
                assert mission.sense() is first  # idempotent within a tick
            mission.step()
        return mission.result()


@pytest.mark.parametrize("scenario", [load_scenario("quick"), trio()], ids=["quick", "trio"])
def test_sensing_first_changes_nothing(scenario) -> None:
    plain = _fly(scenario, sense_first=False)
    split = _fly(scenario, sense_first=True)
    for name in ("positions", "waypoints", "argmin_xy", "argmin_f", "detected"):
        assert np.array_equal(getattr(plain.ticks, name), getattr(split.ticks, name)), name
    plain.metrics.pop("wall_time_s"), plain.metrics.pop("rtf")
    split.metrics.pop("wall_time_s"), split.metrics.pop("rtf")
    assert plain.metrics == split.metrics


def test_the_planner_gets_the_view_that_sense_returned() -> None:
    recording = Recording(EfePlanner())
    with Mission(trio(), recording) as mission:
        mission.reset()
        for tick in range(5):
            view = mission.sense()
            assert view.tick == tick + 1 and view.time_s == pytest.approx(0.2 * tick)
            mission.step()
            assert recording.views[-1] is view


def test_overriding_with_the_planners_own_choice_changes_nothing() -> None:
    scenario = trio()
    reference = _fly(scenario, sense_first=False)
    shadow = EfePlanner()
    with Mission(scenario) as mission:
        mission.reset()
        shadow.reset(scenario.grid, 3, np.random.default_rng(0))
        while not mission.done:
            choice = shadow.plan(mission.sense())
            mission.step(override={1: choice[1], 2: choice[2]})
        ticks = mission.result().ticks
    assert np.array_equal(ticks.positions, reference.ticks.positions)


def test_sense_after_the_last_tick_raises() -> None:
    scenario = load_scenario("quick").with_settings({"timing.duration_s": 0.4})
    with Mission(scenario) as mission:
        mission.run(progress=False)
        with pytest.raises(RuntimeError, match="done"):
            mission.sense()


def test_team_view_is_what_team_waypoints_builds() -> None:
    scenario = load_scenario("quick")
    with Mission(scenario) as mission:
        mission.reset()
        view = mission.sense()
        grid = scenario.grid
        scores = [a.scores for a in view.agents]
        xy = view.positions()
        rules = TeamRules(dt_s=0.2, rate_hz=5.0, step_m=20.0)
        args = {"time_s": 0.0, "heights_m": [40.0]}
        routes = PreprogrammedRoutes(grid, [[(40.0, 50.0)]], 5.0)
        prepared = team_view(mission.map, scores, xy, routes, rules, **args)
        again = team_view(mission.map, scores, xy, routes, rules, **args)  # routes unchanged
        heading = prepared[0].agents[0].route_heading
        assert heading is not None
        assert np.array_equal(heading, again[0].agents[0].route_heading)
        planner = EfePlanner()
        planner.reset(grid, 1, np.random.default_rng(0))
        with_view = team_waypoints(planner, *prepared)
        planner.reset(grid, 1, np.random.default_rng(0))
        routes_b = PreprogrammedRoutes(grid, [[(40.0, 50.0)]], 5.0)
        without = plan_team(planner, mission.map, scores, xy, routes_b, rules, **args)
        assert np.array_equal(with_view, without)


@pytest.mark.parametrize("scenario", [load_scenario("quick"), trio()], ids=["quick", "trio"])
def test_running_metrics_equal_the_full_metrics_at_every_tick(scenario) -> None:
    keys = (
        "coverage_fraction",
        "mean_idleness_s",
        "target_hold_fraction",
        "tracking_error_m",
        "brier_score",
        "targets_detected",
    )
    with Mission(scenario) as mission:
        mission.reset()
        assert mission.running_metrics()["mean_idleness_s"] == 0.0
        while not mission.done:
            mission.step()
            running, full = mission.running_metrics(), mission.metrics()
            for key in keys:
                assert running[key] == full[key], (mission.tick, key)
            assert running["ticks"] == full["ticks"] == mission.tick
            assert 0 <= running["targets_held"] <= running["targets_on_map"]
