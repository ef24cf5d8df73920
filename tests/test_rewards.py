"""The environments' rewards: the 'unmonitored' penalty by hand, the lost agent's charge,
and a default reward that no trivial policy wins (nothing is trained here)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("gymnasium")

from tests.scenarios import WIND_OFF_THE_MAP, trio
from uavsim.envs import ReconEnv, ReconParallelEnv
from uavsim.planner.baselines import LawnmowerPlanner
from uavsim.planner.policy_obs import monitorable_mask
from uavsim.scenario import load_scenario


def _quick(**settings: object):
    return load_scenario("quick").with_settings({"agents.waypoints": [], **settings})


def test_unmonitored_is_minus_the_mean_staleness_of_the_monitorable_cells() -> None:
    scenario = _quick(**{"timing.duration_s": 2.0})
    env = ReconEnv(scenario, action="continuous", dynamics="kinematic")
    env.reset(seed=1)
    grid = scenario.grid
    mask = monitorable_mask(grid, scenario.occluders)
    dt, stale = scenario.timing.planner_dt_s, scenario.metrics.stale_threshold_s
    for _ in range(env.max_episode_steps - 1):
        _, reward, *_, info = env.step(np.array([1.0, 0.0]))
        evidence = env.mission.map
        age = np.minimum((evidence.tick - evidence.last_seen) * dt / stale, 1.0)
        assert reward == pytest.approx(-float(age[mask].mean()), abs=1e-12)
        assert info["reward_terms"]["unmonitored_share"] == pytest.approx(-reward)
        assert -1.0 <= reward <= 0.0
    # the last move has no look after it: the same map, one tick older
    evidence = env.mission.map
    age = np.minimum((evidence.tick + 1 - evidence.last_seen) * dt / stale, 1.0)
    _, reward, _, truncated, _ = env.step(np.array([1.0, 0.0]))
    assert truncated and reward == pytest.approx(-float(age[mask].mean()), abs=1e-12)
    env.close()


def test_the_unmonitored_reward_is_the_teams() -> None:
    env = ReconParallelEnv(trio(), dynamics="kinematic")
    env.reset(seed=2)
    _, rewards, *_ = env.step({a: 0 for a in env.agents})
    assert len(set(rewards.values())) == 1 and next(iter(rewards.values())) < 0.0
    env.close()


def test_a_lost_agent_is_charged_the_worst_penalty_of_every_tick_left() -> None:
    # a 25 m/s wind blows the vehicle, started near the east edge, off the map
    windy = _quick(**WIND_OFF_THE_MAP, **{"agents.start_xy": [110.0, 40.0]})
    env = ReconEnv(windy, action="continuous")
    env.reset(seed=1)
    total, steps, terminated = 0.0, 0, False
    while not terminated:
        _, reward, terminated, truncated, info = env.step(np.array([1.0, -1.0]))
        steps += 1
        assert not truncated, "the agent was never lost"
        if not terminated:
            total += reward
    left = env.max_episode_steps - steps
    assert info["lost"] and left > 0
    assert reward == pytest.approx(-info["reward_terms"]["unmonitored_share"] - left)
    env.close()


def _episode_return(policy: str, seed: int) -> float:
    """The default reward's return of one quick episode (kinematic, no route)."""
    scenario = _quick()
    env = ReconEnv(scenario, action="continuous", dynamics="kinematic")
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    patrol = LawnmowerPlanner()
    patrol.reset(scenario.grid, len(scenario.agents), np.random.default_rng(seed))
    total, done = 0.0, False
    while not done:
        agent = env.view.agents[0]
        if policy == "hover":
            action = np.zeros(2)
        elif policy == "random":
            action = rng.uniform(-1.0, 1.0, 2)
        else:  # the lawnmower's next waypoint, as a move in waypoint steps
            waypoint = patrol.plan(env.view)[0]
            action = np.clip((waypoint - agent.position_xy) / agent.step_m, -1.0, 1.0)
        _, reward, terminated, truncated, _ = env.step(action)
        total += reward
        done = terminated or truncated
    env.close()
    return total


def test_no_trivial_policy_wins_the_default_reward() -> None:
    seeds = (1, 2, 3)
    scores = {p: np.mean([_episode_return(p, s) for s in seeds]) for p in ("hover", "random")}
    scores["patrol"] = _episode_return("patrol", 1)  # deterministic: the same every seed
    assert scores["hover"] < scores["random"] < scores["patrol"], scores
