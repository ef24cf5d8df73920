"""The training configuration of the kinematic environment (uavsim.envs.training): the
rewards against the penalty they come from, the point masses, lanes in worker processes
equal to lanes here, and the observation the learned planner builds."""

from __future__ import annotations

import multiprocessing

import numpy as np
import pytest

pytest.importorskip("gymnasium")

from tests.scenarios import trio
from uavsim.envs.lane_workers import LostLockError, WorkerLanes, _taker
from uavsim.envs.training import Lanes, TrainingConfig, TrainingMission
from uavsim.planner.policy_obs import PolicyObservation, staleness, unmonitored_share
from uavsim.scenario.generate import generate_family
from uavsim.scenario.spec import Scenario


def test_each_look_refreshes_what_the_penalty_loses() -> None:
    # the penalty after a tick = the penalty aged one tick without a look, less the
    # team's refresh (each agent's reward times its footprint cells) over the cells
    mission = TrainingMission(trio(20.0), TrainingConfig(cell_m=4.0))
    mission.reset()
    rng = np.random.default_rng(1)
    count = np.count_nonzero(mission.monitorable)
    stale_s = mission.scenario.metrics.stale_threshold_s
    for _ in range(60):
        before = mission.last_seen.copy()
        aged = unmonitored_share(
            staleness(before, mission.map_tick + 1, mission.dt_s, stale_s), mission.monitorable
        )
        _, rewards = mission.step(rng.integers(8, size=mission.n_agents))
        assert np.all((rewards >= 0.0) & (rewards <= 1.0))
        refreshed = float(np.sum(rewards * mission._footprint_cells)) / count
        assert mission.penalty == pytest.approx(aged - refreshed, abs=1e-12)


def test_the_unmonitored_training_reward_is_the_team_penalty() -> None:
    mission = TrainingMission(trio(4.0), TrainingConfig(reward="unmonitored"))
    mission.reset()
    _, rewards = mission.step([0, 2, 4])
    assert np.all(rewards == -mission.penalty) and mission.penalty > 0.0


def test_point_masses_keep_their_limits_and_stop_at_the_edge() -> None:
    scenario = generate_family("paper-random", 1001)
    mission = TrainingMission(scenario, TrainingConfig())
    mission.reset()
    vmax, amax = float(mission.max_speed[0]), float(mission.max_accel[0])
    dt = mission.dt_s
    speeds = []
    for _ in range(200):  # east, full step, every tick: to the east edge and stay there
        previous = mission.velocities.copy()
        mission.step([0])
        speeds.append(float(np.hypot(*mission.velocities[0])))
        assert np.hypot(*(mission.velocities[0] - previous[0])) <= amax * dt + 1e-9
        assert speeds[-1] <= vmax + 1e-9
    assert max(speeds) == pytest.approx(vmax)
    assert mission.positions[0, 0] == pytest.approx(scenario.grid.width_m - 0.5)
    assert speeds[-1] < 0.5  # stopped on the waypoint at the edge


def test_an_episode_ends_after_the_scenarios_ticks_and_lanes_start_the_next() -> None:
    scenario = trio(2.0)  # 10 ticks
    lanes = Lanes([[scenario]], TrainingConfig())
    obs = lanes.reset()
    assert obs.shape == (3, lanes.obs_size)
    for tick in range(10):
        out = lanes.step(np.zeros(3, dtype=int))
        assert bool(out.dones.all()) == (tick == 9)
    assert set(out.final) == {0, 1, 2} and len(out.returns) == 1
    first = Lanes([[scenario]], TrainingConfig()).reset()
    assert np.array_equal(out.obs, first)  # the next episode starts as the first did


def _same_ticks(here: Lanes, away: WorkerLanes, ticks: int, seed: int) -> None:
    """``here`` and ``away`` give the same observations, rewards, ends, last observations
    and returns over ``ticks`` ticks of the same random actions (``away`` closed after)."""
    try:
        assert here.n_slots == away.n_slots and here.sizes == away.sizes
        assert np.array_equal(here.reset(), away.reset())
        rng = np.random.default_rng(seed)
        ended = 0
        for _ in range(ticks):
            actions = rng.integers(8, size=here.n_slots)
            a, b = here.step(actions), away.step(actions)
            assert np.array_equal(a.obs, b.obs) and np.array_equal(a.rewards, b.rewards)
            assert np.array_equal(a.dones, b.dones) and a.final.keys() == b.final.keys()
            assert all(np.array_equal(a.final[k], b.final[k]) for k in a.final)
            assert a.returns == b.returns
            ended += len(a.returns)
        assert ended > 0  # the ticks crossed an episode's end
    finally:
        away.close()


def _spec() -> list[list[Scenario]]:
    # three lanes in lane order: a trio flying two maps of other sizes in turn, one
    # agent, a trio; the slots are the lanes' agents in that order
    wide = trio(2.0, **{"map.width_m": 160.0, "map.cell_m": 4.0})
    return [[trio(2.0), wide], [generate_family("paper-random", 1002)], [trio(4.0)]]


def test_lanes_in_two_workers_equal_lanes_here_slot_for_slot() -> None:
    spec = _spec()
    away = WorkerLanes(spec, TrainingConfig(), workers=2)
    assert away.sizes == [3, 1, 3] and away.n_slots == 7
    _same_ticks(Lanes(spec, TrainingConfig()), away, ticks=25, seed=4)


def test_a_worker_steps_lanes_as_this_process_does() -> None:
    # this process takes no lane: the two workers step every one of them
    spec = _spec()
    away = WorkerLanes(spec, TrainingConfig(), workers=3)
    away._take = lambda: away._lanes.n_lanes
    _same_ticks(Lanes(spec, TrainingConfig()), away, ticks=25, seed=5)
    assert away.lanes_stepped_here == 0


@pytest.mark.parametrize("bad", [8, -1, np.nan, 2.5])
def test_a_bad_action_is_refused_before_any_lane_steps(bad: float) -> None:
    spec = _spec()
    here, away = Lanes(spec, TrainingConfig()), WorkerLanes(spec, TrainingConfig(), workers=2)
    try:
        here.reset()
        away.reset()
        with pytest.raises(ValueError, match=r"action: must be integers in \[0, 8\)"):
            away.step(np.array([0, 1, 2, bad, 0, 0, 0]))
        actions = np.arange(7.0)  # integral floats are actions
        assert np.array_equal(here.step(actions).obs, away.step(actions).obs)
    finally:
        away.close()


@pytest.mark.parametrize("bad", [8, -1, np.nan, 2.5])
def test_a_mission_refuses_the_actions_lanes_refuse(bad: float) -> None:
    mission = TrainingMission(trio(2.0), TrainingConfig())
    mission.reset()
    with pytest.raises(ValueError, match=r"action: must be integers in \[0, 8\)"):
        mission.step(np.array([0, bad, 1]))
    assert mission.tick == 0


def test_lanes_stepped_before_a_reset_fly_from_the_starts() -> None:
    mission = TrainingMission(trio(2.0), TrainingConfig())
    lanes = Lanes([[trio(2.0)]], TrainingConfig())
    actions = np.array([0, 3, 5])
    assert np.array_equal(lanes.step(actions).obs, mission.step(actions)[0])


def test_a_tick_broken_in_this_process_keeps_the_workers_in_step() -> None:
    # Ctrl-C in this process at its second take of a tick (a lane taken, or none left):
    # the worker's answer is still read, the next step is refused until a reset, and
    # then the lanes equal lanes here
    spec = _spec()
    away = WorkerLanes(spec, TrainingConfig(), workers=2)
    take = away._take
    calls = []

    def interrupted() -> int:
        calls.append(take())
        if len(calls) == 2:
            raise KeyboardInterrupt
        return calls[-1]

    try:
        away.reset()
        away._take = interrupted
        with pytest.raises(KeyboardInterrupt):
            away.step(np.zeros(7, dtype=int))
        away._take = take
        with pytest.raises(RuntimeError, match="an earlier tick failed"):
            away.step(np.zeros(7, dtype=int))
        _same_ticks(Lanes(spec, TrainingConfig()), away, ticks=25, seed=6)
    finally:
        away.close()
    with pytest.raises(RuntimeError, match="lanes: closed"):
        away.step(np.zeros(7, dtype=int))


def test_a_worker_that_ended_is_an_error() -> None:
    away = WorkerLanes(_spec(), TrainingConfig(), workers=2)
    try:
        away.reset()
        away._procs[0].kill()
        away._procs[0].join()
        with pytest.raises(RuntimeError, match="a worker process has ended"):
            away.step(np.zeros(7, dtype=int))
    finally:
        away.close()


def test_a_lock_left_taken_by_a_process_that_ended_is_an_error() -> None:
    lock = multiprocessing.get_context("spawn").Lock()
    lock.acquire()  # as by a process that died holding it
    take = _taker(Lanes(_spec(), TrainingConfig()), lock, others_alive=lambda: False)
    with pytest.raises(LostLockError, match="ended holding their lock"):
        take()


def test_lanes_whose_lock_was_lost_stop_their_workers() -> None:
    # the other workers wait for the lock and cannot answer: they are stopped, not waited for
    away = WorkerLanes(_spec(), TrainingConfig(), workers=3)

    def lost() -> int:
        raise LostLockError("lanes: a process of the lanes ended holding their lock")

    away.reset()
    away._take = lost
    with pytest.raises(LostLockError):
        away.step(np.zeros(7, dtype=int))
    with pytest.raises(RuntimeError, match="lanes: closed"):
        away.step(np.zeros(7, dtype=int))


def test_the_training_observation_is_the_planners_builder_on_the_learning_grid() -> None:
    mission = TrainingMission(trio(4.0), TrainingConfig(cell_m=4.0))
    mission.reset()
    obs = mission.step([1, 3, 5])[0]
    own = PolicyObservation(mission.grid, mission.monitorable, mission.config.obs)
    own.set_seen(mission.last_seen, mission.map_tick, mission.dt_s)
    for k in range(3):
        assert np.array_equal(obs[k], own.build(k, mission.positions, mission._moved,
                                                mission.radii[k]))  # fmt: skip


def test_bad_configurations_name_the_field() -> None:
    with pytest.raises(ValueError, match="cell_m"):
        TrainingConfig(cell_m=0.0)
    with pytest.raises(ValueError, match="reward"):
        TrainingConfig(reward="coverage")
    mission = TrainingMission(trio(4.0), TrainingConfig())
    mission.reset()
    with pytest.raises(ValueError, match=r"action: must be integers in \[0, 8\)"):
        mission.step([0, 8, 1])
