"""The learning environments: API checkers, seeds, the efe planner flown through the
environment, observations, actions, rewards, loss, info and frames."""

from __future__ import annotations

import copy
import dataclasses
import math
import tomllib
import warnings
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import parallel_api_test
from scenarios import WIND_OFF_THE_MAP, trio

import uavsim.envs
from uavsim.cli import main
from uavsim.envs import ReconEnv, ReconParallelEnv
from uavsim.envs.actions import ContinuousMoves, DiscreteMoves
from uavsim.envs.observations import (
    CHANNELS,
    PEAK_BELIEF,
    ObservationBuilder,
    ObservationParams,
)
from uavsim.errors import ConfigError
from uavsim.models.grid import Grid
from uavsim.models.sensor import footprint_radius
from uavsim.output.run_folder import write_ticks
from uavsim.planner.efe import EfeOptions, EfePlanner
from uavsim.scenario import load_scenario

ROOT = Path(__file__).resolve().parent.parent


def short_quick(duration_s: float = 4.0, **settings: Any):
    return load_scenario("quick").with_settings({"timing.duration_s": duration_s, **settings})


def same(a: Any, b: Any) -> bool:
    """Deep equality of observations, infos and rewards (arrays exactly, NaN == NaN)."""
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, list | tuple):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.array_equal(np.asarray(a), np.asarray(b), equal_nan=True)
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


# --------------------------------------------------------------------------- API checks
@pytest.mark.parametrize("action", ["discrete", "continuous"])
def test_gymnasium_env_checker_passes(action: str) -> None:
    env = gym.make(
        "uavsim/Recon-v0", scenario=short_quick(), action=action, render_mode="rgb_array"
    )
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped, skip_render_check=False)
    assert not [str(w.message) for w in caught], "the checker warned"
    env.close()


@pytest.mark.parametrize("action", ["discrete", "continuous"])
def test_pettingzoo_parallel_api_test_passes(action: str) -> None:
    env = ReconParallelEnv(trio(), action=action)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        parallel_api_test(env, num_cycles=100)
    assert not [str(w.message) for w in caught], "the API test warned"
    env.close()


def test_registered_ids_take_their_episode_length_from_the_scenario() -> None:
    assert set(uavsim.envs.ENV_IDS) == {"uavsim/Recon-v0", "uavsim/ReconSwarm-v0"}
    for env_id, scenario in uavsim.envs.ENV_IDS.items():
        made = gym.make(env_id, dynamics="kinematic")
        assert made.spec.max_episode_steps == load_scenario(scenario).timing.n_ticks
        made.close()
    # the time limit is the scenario given, not the registered id's (quick: 20 s at 5 Hz)
    quick = gym.make("uavsim/Recon-v0", scenario="quick", dynamics="kinematic")
    assert quick.spec.max_episode_steps == quick.unwrapped.max_episode_steps == 100
    quick.reset(seed=1)
    steps, done = 0, False
    while not done:
        *_, terminated, truncated, _ = quick.step(48)
        steps, done = steps + 1, terminated or truncated
    assert steps == 100 and truncated
    quick.close()
    env = gym.make("uavsim/ReconSwarm-v0", dynamics="kinematic", reward="coverage")
    inner = env.unwrapped
    assert isinstance(inner, ReconEnv)
    assert inner.scenario.name == "paper-swarm" and inner.agent == 0
    assert inner.max_episode_steps == 300
    obs, _ = env.reset(seed=2)
    assert env.observation_space.contains(obs)
    env.close()


def test_the_rl_extra_is_part_of_the_test_extra() -> None:
    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"][
        "optional-dependencies"
    ]
    assert {"gymnasium>=1.0", "pettingzoo>=1.24"} == set(extras["rl"])
    assert set(extras["rl"]) <= set(extras["test"])


# --------------------------------------------------------------------------- seeds
def _episode(env: ReconEnv, seed: int | None, actions_seed: int) -> list[Any]:
    env.action_space.seed(actions_seed)
    out: list[Any] = list(env.reset(seed=seed))
    done = False
    while not done:
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        out.append((obs, reward, terminated, truncated, info))
        done = terminated or truncated
    return out


@pytest.mark.parametrize("reward", ["unmonitored", "efe", "coverage", "hold"])
def test_seeded_episodes_are_identical(reward: str) -> None:
    first = ReconEnv(short_quick(), action="continuous", reward=reward)
    second = ReconEnv(short_quick(), action="continuous", reward=reward)
    a, b = _episode(first, 3, 11), _episode(second, 3, 11)
    assert len(a) == 2 + 20
    assert same(a, b)
    # the same environment again: identical as well
    assert same(_episode(first, 3, 11), a)
    # another mission seed: the sensor noise differs, so do the maps
    other = _episode(first, 4, 11)
    assert not same(other[-1][0]["map"], a[-1][0]["map"])


def test_unseeded_resets_start_from_the_scenario_seed_then_draw_new_seeds() -> None:
    env = ReconEnv(short_quick(1.0))
    seeds = []
    for _ in range(3):
        env.reset()
        seeds.append(env.scenario.seed)
    assert seeds[0] == 7  # quick's seed
    again = ReconEnv(short_quick(1.0))
    assert [again.reset() and again.scenario.seed for _ in range(3)] == seeds
    assert len(set(seeds)) == 3
    env.reset(seed=7)
    follow = [env.reset() and env.scenario.seed for _ in range(2)]
    assert follow == seeds[1:]


def test_seeded_parallel_episodes_are_identical() -> None:
    def episode() -> list[Any]:
        env = ReconParallelEnv(trio(), reward="efe")
        for k, agent in enumerate(env.possible_agents):
            env.action_space(agent).seed(100 + k)
        out: list[Any] = [env.reset(seed=9)]
        while env.agents:
            actions = {a: env.action_space(a).sample() for a in env.agents}
            out.append(env.step(actions))
        env.close()
        return out

    assert same(episode(), episode())


# ------------------------------------------------------------- the planner, unchanged
def test_flying_the_efe_planners_choices_reproduces_uavsim_run(tmp_path: Path) -> None:
    assert main(["run", "quick", "--planner", "efe", "--no-figures", "--quiet",
                 "--out", str(tmp_path / "run")]) == 0  # fmt: skip
    env = ReconEnv("quick")
    _, info = env.reset(seed=7)
    policy = EfePlanner()
    policy.reset(env.scenario.grid, len(env.scenario.agents), np.random.default_rng(0))
    steps = 0
    done = False
    while not done:
        waypoint = policy.plan(env.view)[env.agent]
        distance = np.hypot(*(env.candidate_waypoints() - waypoint).T)
        action = int(np.argmin(distance))
        if info["planned"]:
            assert distance[action] == 0.0  # the planner's move is one of the actions
        _, _, terminated, truncated, info = env.step(action)
        steps += 1
        done = terminated or truncated
    assert steps == 100 and truncated and not terminated
    write_ticks(tmp_path / "env.csv", env.mission.result())
    assert (tmp_path / "env.csv").read_bytes() == (tmp_path / "run" / "ticks.csv").read_bytes()


def test_the_other_agents_are_flown_by_the_named_planner() -> None:
    # agent b learns and flies what efe would: the team flies exactly the plain mission
    from uavsim.mission.loop import Mission

    with Mission(trio()) as mission:
        reference = mission.run(progress=False).ticks.positions
    env = ReconEnv(trio(), agent="b", planner="efe")
    env.reset(seed=5)
    policy = EfePlanner()
    policy.reset(env.scenario.grid, 3, np.random.default_rng(0))
    done = False
    while not done:
        waypoint = policy.plan(env.view)[1]
        action = int(np.argmin(np.hypot(*(env.candidate_waypoints() - waypoint).T)))
        *_, terminated, truncated, info = env.step(action)
        done = terminated or truncated
    assert np.array_equal(env.mission.result().ticks.positions, reference)
    assert info["metrics"]["planner"] == "efe"


# --------------------------------------------------------------------------- observations
def _builder(grid: Grid, size: int = 8, window_m: float = 16.0, stale_s: float = 1.0):
    return ObservationBuilder(grid, ObservationParams(size_px=size), window_m, stale_s, 0.2)


def test_observation_pixels_read_the_cells_under_their_centres_north_up() -> None:
    grid = Grid(rows=20, cols=30, cell_m=1.0)
    m_t = np.zeros(grid.shape)
    m_f = np.zeros(grid.shape)
    seen = np.zeros(grid.shape, dtype=np.int64)
    m_f[12, 9] = 0.6  # the cell north of the agent's, one pixel up
    seen[10, 11] = 8  # two cells east of the agent: one pixel right
    builder = _builder(grid, size=8, window_m=16.0)  # k = 2 cells per pixel
    assert builder.cells_per_px == 2 and builder.window_m == 16.0
    image = builder.image(m_t, m_f, seen, 10, np.array([9.5, 10.5]), np.zeros((0, 2)), [])
    assert image.shape == (len(CHANNELS), 8, 8) and image.dtype == np.float32
    belief, uncertain, age, mates, on_map = image
    # the agent's cell (10, 9) is the middle cell of pixel (4, 4) (row 4 counted from
    # the north); its northern neighbour pixel is row 3
    assert belief[3, 4] == pytest.approx(0.5 * (1 - 0.6)) and uncertain[3, 4] == pytest.approx(0.4)
    assert belief[4, 4] == 0.5 and uncertain[4, 4] == 1.0
    # age: (10 - 8) ticks x 0.2 s over a 1 s threshold = 0.4; unseen cells: saturated
    assert age[4, 5] == pytest.approx(0.4) and age[4, 4] == 1.0
    assert mates.max() == 0.0 and on_map.min() == 1.0


def test_beyond_the_map_every_channel_is_zero_and_on_map_says_so() -> None:
    grid = Grid(rows=20, cols=30, cell_m=1.0)
    builder = _builder(grid, size=8, window_m=16.0)
    zeros = np.zeros(grid.shape)
    image = builder.image(
        zeros, zeros, np.zeros(grid.shape, np.int64), 3, np.array([0.5, 19.5]), [], []
    )
    on_map = image[-1]
    # agent in the north-west corner: the pixels north and west of it are off the map
    assert on_map[:4].max() == 0.0 and on_map[:, :4].max() == 0.0
    assert on_map[4:, 4:].min() == 1.0
    assert np.all(image[:, on_map == 0] == 0.0)


def test_a_target_peak_shows_whatever_the_resolution() -> None:
    grid = Grid(rows=200, cols=200, cell_m=1.0)
    m_t = np.zeros(grid.shape)
    m_f = np.full(grid.shape, 0.8)
    # a single cell of strong belief, not under any pixel centre (k = 5, centres at
    # offsets 0, +-5, ...)
    m_t[101, 102], m_f[101, 102] = 0.9, 0.0
    builder = _builder(grid, size=16, window_m=80.0)
    assert builder.cells_per_px == 5
    image = builder.image(
        m_t, m_f, np.zeros(grid.shape, np.int64), 1, np.array([100.5, 100.5]), [], []
    )
    belief = image[0]
    assert belief.max() == pytest.approx(0.95)
    assert np.count_nonzero(belief > 0.5) == 1
    # below the threshold, a cell between the samples is not seen
    m_t[101, 102] = PEAK_BELIEF / 2
    image = builder.image(
        m_t, m_f, np.zeros(grid.shape, np.int64), 1, np.array([100.5, 100.5]), [], []
    )
    assert image[0].max() == pytest.approx(0.1)


def test_mates_footprints_are_discs_at_the_pixel_centres() -> None:
    grid = Grid(rows=100, cols=100, cell_m=1.0)
    zeros = np.zeros(grid.shape)
    builder = _builder(grid, size=32, window_m=64.0)  # k = 2
    image = builder.image(
        zeros,
        zeros,
        np.zeros(grid.shape, np.int64),
        1,
        np.array([50.5, 50.5]),
        np.array([[70.5, 50.5], [5.0, 5.0]]),
        np.array([10.0, 0.0]),  # the second mate is blind
    )
    mates = image[3]
    # 20 m east = 10 pixels right of the centre pixel (16, 16); radius 10 m = 5 pixels
    assert mates[16, 26] == 1.0 and mates[16, 31] == 1.0 and mates[16, 20] == 0.0
    assert mates[11, 26] == 1.0 and mates[10, 26] == 0.0
    assert np.count_nonzero(mates) == pytest.approx(math.pi * 25, rel=0.15)


def test_observations_have_a_fixed_size_whatever_the_map_and_a_uint8_option() -> None:
    small = ReconEnv(short_quick(0.4), obs_size=32)
    large = ReconEnv(load_scenario("paper").with_settings({"timing.duration_s": 0.4}), obs_size=32)
    for env in (small, large):
        obs, _ = env.reset()
        assert obs["map"].shape == (5, 32, 32) and env.observation_space.contains(obs)
    assert large.core.builders[0].cells_per_px == 12  # 400 m / 32 px / 1 m, rounded
    as_bytes = ReconEnv(short_quick(0.4), obs_dtype="uint8")
    obs, _ = as_bytes.reset()
    assert obs["map"].dtype == np.uint8 and as_bytes.observation_space.contains(obs)
    as_floats = ReconEnv(short_quick(0.4))
    reference, _ = as_floats.reset()
    assert np.array_equal(obs["map"], np.rint(reference["map"] * 255).astype(np.uint8))
    for env in (small, large, as_bytes, as_floats):
        env.close()


def test_the_state_vector_is_normalised() -> None:
    env = ReconEnv(short_quick(2.0, **{"agents.waypoints": []}), action="continuous")
    obs, info = env.reset()
    x, y, vx, vy, time_fraction, planned = obs["state"]
    assert x == pytest.approx(2 * 20 / 120 - 1) and y == pytest.approx(2 * 20 / 80 - 1)
    assert vx == vy == time_fraction == 0.0 and planned == 1.0 and info["planned"]
    for _ in range(5):
        obs, *_ = env.step(np.array([1.0, 0.0]))
    x2, _, vx2, _, t2, _ = obs["state"]
    assert x2 > x and 0.0 < vx2 <= 1.0 and t2 == pytest.approx(5 / 10)
    env.close()


# --------------------------------------------------------------------------- actions
def test_discrete_actions_are_the_efe_planners_moves() -> None:
    moves = DiscreteMoves(EfeOptions())
    assert moves.space.n == 3 * 16 + 1
    assert np.array_equal(moves.moves(20.0), EfePlanner().policies(20.0))
    origin = np.array([50.0, 40.0])
    assert np.allclose(moves.waypoint(0, origin, 20.0), [70.0, 40.0])  # east, full step
    assert np.allclose(moves.waypoint(4, origin, 20.0), [50.0, 60.0])  # north
    assert np.allclose(moves.waypoint(16, origin, 20.0), [60.0, 40.0])  # east, half
    assert np.array_equal(moves.waypoint(48, origin, 20.0), origin)  # hover
    custom = DiscreteMoves(EfeOptions(n_headings=8, step_fractions=(1.0, 0.0)))
    assert custom.space.n == 9
    for bad in (49, -1, 2.5, "x"):
        with pytest.raises(ValueError, match="action"):
            moves.waypoint(bad, origin, 20.0)


def test_continuous_actions_scale_the_step_and_clip() -> None:
    moves = ContinuousMoves()
    origin = np.array([50.0, 40.0])
    assert np.allclose(moves.waypoint([0.5, -1.0], origin, 20.0), [60.0, 20.0])
    assert np.allclose(moves.waypoint([3.0, 0.0], origin, 20.0), [70.0, 40.0])
    with pytest.raises(ValueError, match="action"):
        moves.waypoint([math.nan, 0.0], origin, 20.0)
    with pytest.raises(ValueError, match="action"):
        moves.waypoint([1.0], origin, 20.0)


def test_the_environment_flies_the_action_as_the_waypoint() -> None:
    env = ReconEnv(short_quick(1.0, **{"agents.waypoints": []}), action="continuous")
    env.reset()
    start = env.view.agents[0].position_xy.copy()
    *_, info = env.step(np.array([0.5, 0.25]))
    assert np.allclose(info["waypoint"], start + np.array([10.0, 5.0]))
    env.close()


def test_actions_are_ignored_while_the_agent_flies_its_route() -> None:
    runs = []
    for action in (0, 24):
        env = ReconEnv(short_quick(2.0))  # quick's agent first flies to (40, 50)
        env.reset()
        infos = [env.step(action)[-1] for _ in range(5)]
        assert not any(i["planned"] for i in infos)
        runs.append(env.core._positions.copy())
        env.close()
    assert np.array_equal(runs[0], runs[1])


# --------------------------------------------------------------------------- rewards
def test_the_coverage_rewards_add_up_to_the_coverage_after_the_first_look() -> None:
    env = ReconEnv(short_quick(4.0, **{"agents.waypoints": []}), reward="coverage")
    env.reset()
    rewards, infos, done = [], [], False
    while not done:
        _, reward, terminated, truncated, info = env.step(0)  # east, full step
        rewards.append(reward)
        infos.append(info)
        done = terminated or truncated
    # after step 0 the tracker holds tick 0's look; step n's reward is tick n + 1's news
    first_look = infos[0]["coverage_fraction"]
    final = infos[-1]["metrics"]["coverage_fraction"]
    assert rewards[-1] == 0.0  # no look after the last move
    assert first_look + sum(rewards) == pytest.approx(final, abs=1e-12)
    assert all(r >= 0.0 for r in rewards) and sum(rewards) > 0.0
    for step in range(len(rewards) - 1):
        gained = infos[step + 1]["coverage_fraction"] - infos[step]["coverage_fraction"]
        assert rewards[step] == pytest.approx(gained, abs=1e-12)
    env.close()


def test_hold_rewards_are_the_next_ticks_held_targets() -> None:
    env = ReconEnv(short_quick(4.0), reward="hold")
    env.reset()
    terms, infos = [], []
    done = False
    while not done:
        _, reward, terminated, truncated, info = env.step(48)
        terms.append(info["reward_terms"])
        infos.append(info)
        held, on_map = terms[-1]["targets_held"], terms[-1]["targets_on_map"]
        assert reward == (held / on_map if on_map else 0.0)
        done = terminated or truncated
    # the reward of step n counts the targets the tracker finds held at tick n + 1
    for step in range(len(terms) - 1):
        assert terms[step]["targets_held"] == infos[step + 1]["targets_held"]
        assert terms[step]["targets_on_map"] == infos[step + 1]["targets_on_map"]
    assert any(t["targets_held"] > 0 for t in terms)
    env.close()


def test_the_efe_reward_is_the_efe_planners_value_of_the_footprint_reached() -> None:
    scenario = short_quick(2.0, **{"agents.waypoints": []})
    env = ReconEnv(scenario, reward="efe")
    env.reset()
    # the view reads through to the map, which the next tick updates: keep a copy
    view = dataclasses.replace(env.view, map=copy.deepcopy(env.mission.map).view())
    _, reward, *_, info = env.step(0)
    position = env.core._positions[0]
    planner = EfePlanner(step_fractions=(0.0,))
    planner.reset(scenario.grid, 1, np.random.default_rng(0))
    planner.observe(view)
    # the footprint of the camera's real height (about 40 m: quick flies at 40 m, 90 deg)
    radius = round(footprint_radius(float(position[2]), scenario.sensor.params), 2)
    assert radius == pytest.approx(40.0, abs=0.05)
    _, epistemic, pragmatic = planner.expected_free_energy(position[:2], radius, 0.0)
    cells = math.pi * radius**2 / scenario.grid.cell_m**2
    assert reward == pytest.approx(float(epistemic[0] + pragmatic[0]) / cells, rel=1e-6)
    assert info["reward_terms"]["epistemic_nats"] == pytest.approx(float(epistemic[0]))
    # hovering over land just seen is worth less than flying on to unseen land
    hover = ReconEnv(scenario, reward="efe")
    hover.reset()
    fly = ReconEnv(scenario, reward="efe")
    fly.reset()
    for _ in range(6):
        _, r_hover, *_ = hover.step(48)
        _, r_fly, *_ = fly.step(2)  # north-east, full step
    assert 0.0 < r_hover < r_fly
    for e in (env, hover, fly):
        e.close()


# --------------------------------------------------------------------------- loss, info
def _windy(**settings: Any):
    # a 25 m/s wind blows the vehicle, started near the east edge, off the map
    return short_quick(
        6.0,
        **{
            "wind.enabled": True,
            "wind.mean_xy": [25.0, 0.0],
            "agents.start_xy": [110.0, 40.0],
            "agents.waypoints": [],
            **settings,
        },
    )


def test_an_agent_blown_off_the_map_terminates_its_episode() -> None:
    env = ReconEnv(_windy(), action="continuous", reward="efe")
    env.reset()
    done, steps = False, 0
    while not done:
        _, reward, terminated, truncated, info = env.step(np.array([1.0, 0.0]))
        steps += 1
        done = terminated or truncated
    assert terminated and not truncated and info["lost"] and steps < 30
    assert info["metrics"]["ticks"] == steps and info["metrics"]["agents_lost"] == 1
    assert not env.scenario.grid.contains(env.core._positions[0, :2])
    assert reward == 0.0  # nothing seen from off the map
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.array([0.0, 0.0]))
    env.close()


def test_a_lost_swarm_agent_is_removed_and_never_revived() -> None:
    scenario = trio(**WIND_OFF_THE_MAP)
    env = ReconParallelEnv(scenario, action="continuous")
    env.reset()
    gone: set[str] = set()
    while env.agents:
        live = set(env.agents)
        actions = {a: np.array([1.0, 0.0]) if a == "c" else np.zeros(2) for a in env.agents}
        _, rewards, terminations, _, _ = env.step(actions)
        assert set(rewards) == live
        assert not gone & set(env.agents)
        gone |= {a for a in live if terminations[a]}
    assert "c" in gone
    env.close()


def test_info_carries_the_running_metrics_and_the_final_metrics() -> None:
    env = ReconEnv(short_quick(2.0))
    _, info = env.reset()
    assert info["tick"] == 0 and info["coverage_fraction"] == 0.0
    done = False
    while not done:
        _, _, terminated, truncated, info = env.step(48)
        done = terminated or truncated
        running = env.mission.running_metrics()
        for key in ("coverage_fraction", "mean_idleness_s", "target_hold_fraction"):
            assert info[key] == running[key]
        assert ("metrics" in info) == done
    full = env.mission.metrics()
    assert info["tick"] == 10 and info["t_s"] == pytest.approx(2.0)
    for key, value in info["metrics"].items():
        assert value == full[key], key
    assert "wall_time_s" not in info["metrics"] and "rtf" not in info["metrics"]
    assert info["mean_idleness_s"] == full["mean_idleness_s"]
    env.close()


# --------------------------------------------------------------------------- frames
def test_rgb_frames_show_the_map_targets_and_footprints() -> None:
    env = ReconEnv(short_quick(1.0), render_mode="rgb_array")
    assert env.metadata["render_modes"] == ["rgb_array"]
    assert env.metadata["render_fps"] == 5.0
    env.reset()
    for _ in range(3):
        env.step(48)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.shape == (400, 600, 3)  # 10 px per 2 m cell
    # the target at (95, 25) m: column 475, row 400 - 125 = 275 (north up)
    assert np.array_equal(frame[275, 475 - 10], [230, 0, 230])
    # the learner's footprint ring (yellow) around it, 40 m = 200 px
    x, y = env.core._positions[0, :2] * 5
    assert np.array_equal(frame[int(400 - y), int(x + 200)], [255, 215, 0])
    assert ReconEnv(short_quick(1.0)).render() is None
    env.close()


def test_swarm_frames_render() -> None:
    env = ReconParallelEnv(trio(), render_mode="rgb_array")
    env.reset()
    env.step({a: 48 for a in env.agents})
    frame = env.render()
    assert frame.shape == (400, 600, 3)
    assert np.count_nonzero(np.all(frame == [255, 215, 0], axis=-1)) > 3 * 500  # 3 rings
    env.close()


# --------------------------------------------------------------------------- errors
@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"action": "joystick"}, r"action: unknown 'joystick'; known: discrete, continuous"),
        ({"reward": "fun"}, r"reward: unknown 'fun'; known: unmonitored, efe, coverage, hold"),
        ({"dynamics": "rigid"}, r"dynamics: unknown 'rigid'"),
        ({"agent": "uav9"}, r"agent: unknown 'uav9'"),
        ({"agent": 3}, r"agent: must be an index"),
        ({"render_mode": "human"}, r"render_mode"),
        ({"obs_size": 4}, r"obs_size"),
        ({"obs_dtype": "int16"}, r"obs_dtype"),
        ({"window_m": -5.0}, r"window_m"),
        ({"planner": "nope"}, r"planner"),
        ({"efe_options": {"n_headings": 1}}, r"efe_options: n_headings"),
    ],
)
def test_bad_arguments_are_named(kwargs: dict[str, Any], message: str) -> None:
    scenario = trio() if "planner" in kwargs else short_quick(1.0)
    with pytest.raises(ConfigError, match=message):
        ReconEnv(scenario, **kwargs)


def test_when_every_agent_learns_the_planner_only_sets_the_map() -> None:
    from uavsim.planner.evidence_map import Likelihood

    env = ReconEnv(short_quick(1.0, **{"planner.name": "aif-literal"}))
    assert env.mission.map.likelihood is Likelihood.LITERAL
    env.reset()
    for _ in range(5):
        *_, info = env.step(48)
    assert info["metrics"]["planner"] == "policy"
    env.close()
    with pytest.raises(ConfigError, match="planner"):
        ReconEnv(short_quick(1.0), planner="nope")
    swarm = ReconParallelEnv(trio())
    assert swarm.mission.planner_name == "policy"
    swarm.close()


def test_a_parallel_step_needs_every_live_agents_action() -> None:
    env = ReconParallelEnv(trio())
    env.reset()
    with pytest.raises(ValueError, match="no action for live agent"):
        env.step({"a": 0, "b": 0})
    env.close()
