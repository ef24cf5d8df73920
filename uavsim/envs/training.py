"""The training configuration of the kinematic environment: a team on a learning grid.

:class:`ReconEnv` flies the whole stack (raycast sensor, Dempster-Shafer evidence map,
metrics, records) and with kinematic vehicles still spends about 1.7 ms a tick even on a
map of 10 m cells (the map update is the smallest part of it): too slow to train a
policy on this machine. What the ``learned`` planner's policy needs from a tick is only
its observation (:mod:`uavsim.planner.policy_obs`: the staleness of the cells around it
and of the whole map) and the ``"unmonitored"`` reward of Chen et al. (the mean
staleness of the map), so :class:`TrainingMission` keeps only that:

- the map at a *learning cell* (:attr:`TrainingConfig.cell_m`, default 10 m; never
  finer than the scenario's), each cell with the tick it was last seen;
- the agents as point masses flying toward their waypoints at the vehicle's
  ``max_speed`` and ``max_accel`` (:data:`uavsim.models.quadrotor.VEHICLES`), one
  update a planner tick: the speed toward the waypoint ``min(v_max, sqrt(2 a d))`` (so
  they stop on it), the change of velocity at most ``a dt`` (the kinematic fleet's
  reference shaper also limits the jerk and plans at a finer rate);
- each look marks the cells whose centre lies within the footprint radius of the nadir
  at the vehicle's altitude (:func:`uavsim.models.sensor.footprint_radius`) and outside
  every occluder's footprint (:func:`uavsim.planner.policy_obs.monitorable_mask`);
  buildings do not hide the ground beside them here (the raycast sensor does);
- no targets, no wind, no deconfliction (the mission deconflicts the learned planner's
  waypoints when it flies).

The actions are the ``efe`` planner's moves (:meth:`uavsim.planner.efe.EfePlanner.policies`,
``n_headings`` headings at the full waypoint step :meth:`Scenario.step_m_for`) clipped to
the map, as the ``learned`` planner flies them. The observation of every agent is built
by :class:`uavsim.planner.policy_obs.PolicyObservation`, the builder the planner uses.
The order of a tick is the environments' (:mod:`uavsim.envs.core`): move, look, reward,
observe; the reward of tick ``n``'s move is ``-unmonitored_share`` after the look of
tick ``n + 1`` (with the scenario's ``metrics.stale_threshold_s``), a team reward: the
``"unmonitored"`` reward of :mod:`uavsim.envs.rewards` on the learning grid.

:class:`Lanes` steps several missions in this process, keeping all their state in one
buffer; :class:`uavsim.envs.lane_workers.WorkerLanes` puts that buffer in shared memory
and steps the lanes in this process and worker processes at once, for the 2-worker
training.
Both return every agent's observation, reward and episode end as arrays with one row per
agent *slot* (the lanes' agents in order), and start a lane's next episode as soon as
its mission ends (the observation of the last tick is kept in ``final``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uavsim.models.grid import Grid
from uavsim.models.options import check_bounds
from uavsim.models.quadrotor import VEHICLES
from uavsim.planner._policy_obs_kernels import mark
from uavsim.planner.efe import EfePlanner
from uavsim.planner.policy_obs import (
    PolicyObservation,
    PolicyObsParams,
    monitorable_mask,
    staleness,
    unmonitored_share,
)
from uavsim.scenario.spec import Scenario

__all__ = [
    "LaneStep",
    "Lanes",
    "TrainingConfig",
    "TrainingMission",
    "action_indices",
    "moves",
]


@dataclass(frozen=True)
class TrainingConfig:
    """The training configuration."""

    #: Learning cell [m], ``> 0`` (the scenario's cell when that is coarser).
    cell_m: float = 10.0
    #: Headings of the moves [-], ``>= 2`` (the actions: ``Discrete(n_headings)``).
    n_headings: int = 8
    #: The observation's sizes.
    obs: PolicyObsParams = field(default_factory=PolicyObsParams)
    #: ``"unmonitored"``: the team penalty (every agent gets it); ``"refresh"``: each agent's own
    #: part of its decrease, the staleness its look reset (see :meth:`TrainingMission.step`).
    reward: str = "refresh"

    def __post_init__(self) -> None:
        check_bounds(self, cell_m="finite > 0")
        if not (isinstance(self.n_headings, int) and self.n_headings >= 2):
            raise ValueError(f"n_headings: must be an integer >= 2, got {self.n_headings!r}")
        if self.reward not in ("unmonitored", "refresh"):
            raise ValueError(f"reward: must be 'unmonitored' or 'refresh', got {self.reward!r}")


def moves(n_headings: int) -> np.ndarray:
    """The unit moves of the actions, shape (n_headings, 2): the ``efe`` planner's
    headings (east first, counter-clockwise) at the full step."""
    return EfePlanner(n_headings=n_headings, step_fractions=(1.0,)).policies(1.0)


def action_indices(actions: Sequence[int] | np.ndarray, n_headings: int, size: int) -> np.ndarray:
    """``size`` actions as move indices (intp), each an integer in ``[0, n_headings)``
    (integral floats count; NaN, fractions and other kinds do not).

    Raises
    ------
    ValueError
        ``"action: must be integers in [0, n), got ..."``, the bad ones.
    """
    values = np.asarray(actions).reshape(size)
    good = (values >= 0) & (values < n_headings)  # False for NaN
    if values.dtype.kind == "f":
        good &= values == np.floor(values)
    elif values.dtype.kind not in "iu":
        good = np.zeros(values.shape, dtype=bool)
    if not np.all(good):
        raise ValueError(f"action: must be integers in [0, {n_headings}), got {values[~good]}")
    return values.astype(np.intp)


class _StateRow:
    """A mission attribute that is row ``row`` of its state array ``array`` (see
    :meth:`TrainingMission.bind`): read as a view, assigned in place."""

    def __init__(self, array: str, row: int) -> None:
        self.array, self.row = array, row

    def __get__(self, mission: Any, owner: Any = None) -> Any:
        if mission is None:  # read on the class (the API reference)
            return self
        return getattr(mission, self.array)[self.row]

    def __set__(self, mission: Any, value: Any) -> None:
        getattr(mission, self.array)[self.row] = value


class _StateCount:
    """A mission's tick count ``index`` in its state (see :meth:`TrainingMission.bind`),
    read as an ``int``."""

    def __init__(self, index: int) -> None:
        self.index = index

    def __get__(self, mission: Any, owner: Any = None) -> Any:
        if mission is None:
            return self
        return int(mission._counts[self.index])

    def __set__(self, mission: Any, value: int) -> None:
        mission._counts[self.index] = value


class TrainingMission:
    """One scenario's team on the learning grid (see the module docstring).

    Parameters
    ----------
    scenario : Scenario
        The mission (map, agents, occluders, timing, sensor, waypoint steps).
    config : TrainingConfig
    """

    def __init__(self, scenario: Scenario, config: TrainingConfig) -> None:
        self.scenario = scenario
        self.config = config
        base = scenario.grid
        self.grid = Grid.from_extent(base.width_m, base.height_m, max(config.cell_m, base.cell_m))
        self.monitorable = monitorable_mask(self.grid, scenario.occluders)
        self.builder = PolicyObservation(self.grid, self.monitorable, config.obs)
        agents = scenario.agents
        self.n_agents = len(agents)
        self.n_ticks = scenario.timing.n_ticks
        self.dt_s = scenario.timing.planner_dt_s
        self.radii = np.array([scenario.sensor_radius_m(a) for a in agents])
        self.steps = np.array([scenario.step_m_for(a) for a in agents])
        self.max_speed = np.array([VEHICLES[a.vehicle].max_speed for a in agents])
        self.max_accel = np.array([VEHICLES[a.vehicle].max_accel for a in agents])
        self._discs: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self.moves = moves(config.n_headings)
        self._reward_stale_s = scenario.metrics.stale_threshold_s
        self._refreshed = np.zeros(self.n_agents)
        self._footprint_cells = np.array(
            [max(1, len(self._disc(k)[0])) for k in range(self.n_agents)], dtype=float
        )
        self.penalty = 0.0
        half = 0.5 * base.cell_m  # the mission clips to the scenario map's cell centres
        self._lo = np.array([half, half])
        self._hi = np.array([base.width_m - half, base.height_m - half])
        #: The agents' start positions [m], shape (n_agents, 2).
        self.starts = np.array([a.start_xy for a in agents], dtype=float)
        self.bind(bytearray(self.state_nbytes))
        self.positions = self.starts

    @property
    def state_nbytes(self) -> int:
        """Bytes of the mission's state in a buffer (see :meth:`bind`)."""
        return 8 * (self.grid.rows * self.grid.cols + 3 * 2 * self.n_agents + 2)

    def bind(self, buffer: Any, offset: int = 0) -> None:
        """Keep the mission's state in ``buffer`` from byte ``offset`` on (a multiple of
        8; :attr:`state_nbytes` bytes): :attr:`last_seen`, the point masses' positions,
        velocities and last moves, the tick counts. All that a tick changes and the next
        one reads is there, so a mission built alike in another process and bound to the
        same shared memory steps on from where this one left off
        (:class:`uavsim.envs.lane_workers.WorkerLanes`). The state held before is not
        copied."""
        cells = self.grid.rows * self.grid.cols
        n = self.n_agents
        #: the tick each cell was last seen (0: not yet), shape (rows, cols)
        self.last_seen = np.ndarray(self.grid.shape, np.int64, buffer, offset)
        # rows: positions [m], velocities [m/s], the last tick's moves [m/s]
        self._kinematics = np.ndarray((3, n, 2), np.float64, buffer, offset + 8 * cells)
        self._counts = np.ndarray((2,), np.int64, buffer, offset + 8 * (cells + 6 * n))

    #: The point masses' positions [m], shape (n_agents, 2) (a view of the state).
    positions = _StateRow("_kinematics", 0)
    #: The point masses' velocities [m/s], shape (n_agents, 2) (a view of the state).
    velocities = _StateRow("_kinematics", 1)
    # what the planner knows of a velocity: the change of position over the last tick
    _moved = _StateRow("_kinematics", 2)
    #: Ticks flown in this episode.
    tick = _StateCount(0)
    #: Looks taken in this episode (the reset's included): the map's tick count.
    map_tick = _StateCount(1)

    @property
    def done(self) -> bool:
        """True once the mission's last tick is flown."""
        return self.tick >= self.n_ticks

    def reset(self) -> np.ndarray:
        """A new episode from the scenario's starts; every agent's observation, shape
        (n_agents, size)."""
        self.last_seen[:] = 0
        self.positions = self.starts
        self._kinematics[1:] = 0.0  # velocities and last moves
        self.tick = 0
        self.map_tick = 0
        self._look()
        return self.observations()

    def step(self, actions: Sequence[int] | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Fly one tick with one action per agent; the observations (n_agents, size) and
        the rewards (n_agents,).

        The rewards: with ``config.reward = "unmonitored"`` the team's
        ``-unmonitored_share`` after the next look; with ``"refresh"`` (the default of
        training) each agent's *refresh*: the staleness of the monitorable cells its
        look reset (cells a team-mate's look reset earlier in the same tick count for
        it, agents in order), over its footprint's cell count, in ``[0, 1]``. The
        penalty of the next tick is the penalty aged by one tick without any look, less
        the team's refresh over the monitorable cells, so the refresh is the part of
        Chen et al.'s reward that the tick's moves decide (a difference reward: each
        agent is credited with what its own look contributed). :attr:`penalty` is the
        team's ``unmonitored_share`` either way.

        Raises
        ------
        ValueError
            An action that is not an integer in ``[0, n_headings)`` (:func:`action_indices`).
        """
        return self.advance(action_indices(actions, len(self.moves), self.n_agents))

    def advance(self, index: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`step` with the actions already checked (:func:`action_indices`), as
        :class:`Lanes` has them."""
        waypoints = self._clip(self.positions + self.moves[index] * self.steps[:, None])
        before = self.positions.copy()  # a view of the state, which _fly rewrites
        self._fly(waypoints)
        self._moved = (self.positions - before) / self.dt_s
        self.tick += 1
        self._look()
        if self.config.reward == "unmonitored":
            rewards = np.full(self.n_agents, -self.penalty)
        else:
            rewards = self._refreshed / self._footprint_cells
        return self.observations(), rewards

    def _clip(self, xy: np.ndarray) -> np.ndarray:
        """:meth:`Grid.clip_xy` of the scenario's map (np.minimum/maximum: cheaper than
        np.clip on a few points)."""
        return np.minimum(np.maximum(xy, self._lo), self._hi)

    def _fly(self, waypoints: np.ndarray) -> None:
        """One planner tick of the point masses toward ``waypoints`` [m]."""
        dt = self.dt_s
        gap = waypoints - self.positions
        dist = np.hypot(gap[:, 0], gap[:, 1])
        speed = np.minimum(self.max_speed, np.sqrt(2.0 * self.max_accel * dist))
        with np.errstate(invalid="ignore", divide="ignore"):
            wanted = np.where(dist[:, None] > 0, gap * (speed / dist)[:, None], 0.0)
        change = wanted - self.velocities
        size = np.hypot(change[:, 0], change[:, 1])
        cap = self.max_accel * dt
        scale = np.where(size > cap, cap / np.maximum(size, 1e-12), 1.0)
        new = self.velocities + change * scale[:, None]
        self.positions = self._clip(self.positions + 0.5 * (self.velocities + new) * dt)
        self.velocities = new

    def _disc(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """Agent ``k``'s footprint on the learning grid around its cell: row and column
        offsets [cells] of the cells within its radius of the cell's centre."""
        if k not in self._discs:
            cell = self.grid.cell_m
            reach = int(self.radii[k] // cell) + 1
            di, dj = np.mgrid[-reach : reach + 1, -reach : reach + 1]
            inside = (di * cell) ** 2 + (dj * cell) ** 2 <= self.radii[k] ** 2
            self._discs[k] = (di[inside].astype(np.int64), dj[inside].astype(np.int64))
        return self._discs[k]

    def _look(self) -> None:
        """Every agent's look: the map tick advances, the footprints' cells are seen."""
        self.map_tick += 1
        scale = self.dt_s / self._reward_stale_s
        for k in range(self.n_agents):
            i, j = self.grid.cell_of(self.positions[k])
            di, dj = self._disc(k)
            self._refreshed[k] = mark(
                self.last_seen, self.monitorable, i, j, di, dj, self.map_tick, scale
            )
        #: the team's unmonitored share after this look [-]
        self.penalty = self.builder.set_seen(self.last_seen, self.map_tick, self.dt_s)
        if self._reward_stale_s != self.config.obs.stale_s:
            # the reward's threshold is the scenario's; the observation's the policy's
            stale = staleness(self.last_seen, self.map_tick, self.dt_s, self._reward_stale_s)
            self.penalty = unmonitored_share(stale, self.monitorable)

    def observations(self) -> np.ndarray:
        """Every agent's observation now, shape (n_agents, size), float32."""
        return np.stack(
            [
                self.builder.build(k, self.positions, self._moved, self.radii[k])
                for k in range(self.n_agents)
            ]
        )


@dataclass
class LaneStep:
    """What a step of the lanes returns, one row per agent slot."""

    #: The next observations (a lane whose episode ended: its new episode's first); an array
    #: of float32, shape ``(slots, size)``.
    obs: np.ndarray
    #: Each slot's reward of this step; an array of float32, shape ``(slots,)``.
    rewards: np.ndarray
    #: The slot's episode ended at this step (always by the time limit); an array of bool, shape
    #: ``(slots,)``.
    dones: np.ndarray
    #: For each slot whose episode ended: its episode's last observation.
    final: dict[int, np.ndarray]
    #: For each episode that ended, the mean over its ticks of the team's ``-unmonitored_share``
    #: (Chen et al.'s reward per tick, whatever the training reward).
    returns: list[float]


class Lanes:
    """Several missions, each lane in a loop over its scenarios, stepped in this process.

    Everything a tick changes that a later tick reads is kept in one buffer
    (:attr:`buffer`): each lane's state (its current mission's,
    :meth:`TrainingMission.bind`, its turn and running return), the tick's actions and
    every output of the tick. A process that builds the same
    lanes on the same buffer (shared memory) can step any of them:
    :class:`uavsim.envs.lane_workers.WorkerLanes` has this process and its workers take
    the lanes of a tick in turn (:meth:`step_taken`).

    Parameters
    ----------
    lanes : sequence of sequence of Scenario
        Per lane, the scenarios it flies in turn (each one episode); a lane's scenarios
        must have one team size.
    config : TrainingConfig
    memory : callable, optional
        Given the bytes needed, returns the writable buffer to keep them in (default: a
        new ``bytearray``; it must hold zeros, as a new ``bytearray`` or ``RawArray``
        does).
    fresh : bool, optional
        Put every lane at its first mission's start, as before a :meth:`reset`
        (default); False for a process that joins lanes whose buffer another process
        set.
    """

    def __init__(
        self,
        lanes: Sequence[Sequence[Scenario]],
        config: TrainingConfig,
        memory: Callable[[int], Any] = bytearray,
        fresh: bool = True,
    ) -> None:
        self.config = config
        self._missions = [[TrainingMission(s, config) for s in lane] for lane in lanes]
        for lane in self._missions:
            if len({m.n_agents for m in lane}) != 1:
                raise ValueError("lanes: the scenarios of a lane must have one team size")
        #: Agents of each lane, in lane order (the slots are the lanes' agents in order).
        self.sizes = [lane[0].n_agents for lane in self._missions]
        self.n_lanes = len(self._missions)
        self.n_slots = int(sum(self.sizes))
        self.obs_size = self._missions[0][0].builder.size
        self._first = np.concatenate([[0], np.cumsum(self.sizes)]).astype(int).tolist()
        # the buffer's layout: each lane's mission state (one block serves the lane's
        # missions in turn: a mission starts from its reset), then arrays of all lanes
        states = [max(m.state_nbytes for m in lane) for lane in self._missions]
        arrays: list[tuple[str, tuple[int, ...], Any]] = [
            ("turn", (self.n_lanes,), np.int64),  # episodes each lane has ended
            ("running", (self.n_lanes,), np.float64),  # sum of the episode's penalties
            ("taken", (1,), np.int64),  # lanes of this tick taken (step_taken)
            ("actions", (self.n_slots,), np.int64),
            ("obs", (self.n_slots, self.obs_size), np.float32),
            ("rewards", (self.n_slots,), np.float32),
            ("ended", (self.n_lanes,), np.bool_),
            ("final", (self.n_slots, self.obs_size), np.float32),
            ("returns", (self.n_lanes,), np.float64),  # of the episodes ended this tick
        ]
        sizes = states + [math.prod(shape) * np.dtype(kind).itemsize for _, shape, kind in arrays]
        offsets = np.cumsum([0] + [-(-n // 8) * 8 for n in sizes]).tolist()  # 8-byte aligned
        self.nbytes = int(offsets[-1])
        #: The buffer that holds the lanes' state and the tick's outputs.
        self.buffer = memory(self.nbytes)
        if memoryview(self.buffer).nbytes != self.nbytes:
            raise ValueError(f"lanes: memory must give {self.nbytes} bytes")
        for lane, offset in zip(self._missions, offsets, strict=False):
            for mission in lane:
                mission.bind(self.buffer, int(offset))
            if fresh:  # the rest of a mission's start is zeros
                lane[0].positions = lane[0].starts
        views = {
            name: np.ndarray(shape, kind, self.buffer, int(offset))
            for (name, shape, kind), offset in zip(arrays, offsets[len(states) :], strict=False)
        }
        self._turn, self._running, self._taken = views["turn"], views["running"], views["taken"]
        self._actions, self._obs, self._rewards = views["actions"], views["obs"], views["rewards"]
        self._ended, self._final, self._returns = views["ended"], views["final"], views["returns"]

    def warm_up(self) -> None:
        """One tick of a throwaway copy of the first lane's mission, so that the compiled
        kernels (one set for every mission) are loaded before a tick is timed or shared
        out: a process loads them from numba's cache at their first call, in tenths of
        a second. The lanes' state is not touched."""
        mission = TrainingMission(self._missions[0][0].scenario, self.config)
        mission.reset()
        mission.step(np.zeros(mission.n_agents, dtype=np.intp))

    def _current(self, lane: int) -> TrainingMission:
        missions = self._missions[lane]
        return missions[int(self._turn[lane]) % len(missions)]

    def reset(self) -> np.ndarray:
        """Every lane's first episode; observations (slots, size)."""
        self._turn[:] = 0
        self._running[:] = 0.0
        for n in range(self.n_lanes):
            self._obs[self._first[n] : self._first[n + 1]] = self._current(n).reset()
        return self._obs.copy()

    def step(self, actions: np.ndarray) -> LaneStep:
        """One tick of every lane with one action per slot."""
        self.start_tick(actions)
        for n in range(self.n_lanes):
            self.step_lane(n)
        return self.outcome()

    def start_tick(self, actions: np.ndarray) -> None:
        """Take a tick's actions, one per slot (checked here: a worker given a bad one
        would have to report it)."""
        self._actions[:] = action_indices(actions, self.config.n_headings, self.n_slots)
        self._taken[0] = 0

    def step_lane(self, n: int) -> None:
        """Lane ``n``'s tick with the actions of :meth:`start_tick`, its outputs written
        to the buffer (a lane whose episode ends starts its next one)."""
        first, last = self._first[n], self._first[n + 1]
        mission = self._current(n)
        obs, rewards = mission.advance(self._actions[first:last])
        self._running[n] -= mission.penalty
        self._rewards[first:last] = rewards
        self._ended[n] = mission.done
        if mission.done:
            self._final[first:last] = obs
            self._returns[n] = self._running[n] / mission.n_ticks
            self._running[n] = 0.0
            self._turn[n] += 1
            obs = self._current(n).reset()
        self._obs[first:last] = obs

    def step_taken(self, take: Callable[[], int]) -> int:
        """Step the lanes that ``take`` gives (each call a lane not yet taken this tick;
        ``n_lanes`` when none is left) until none is left; the count stepped here."""
        count = 0
        while (n := take()) < self.n_lanes:
            self.step_lane(n)
            count += 1
        return count

    def take(self) -> int:
        """The next lane of this tick not yet taken, for one process (see
        :class:`uavsim.envs.lane_workers.WorkerLanes` for several)."""
        n = int(self._taken[0])
        self._taken[0] = n + 1
        return min(n, self.n_lanes)

    def outcome(self) -> LaneStep:
        """The tick's outputs, copied out of the buffer."""
        ended = np.repeat(self._ended, self.sizes)
        final = {slot: self._final[slot].copy() for slot in np.flatnonzero(ended).tolist()}
        returns = self._returns[self._ended].tolist()
        return LaneStep(self._obs.copy(), self._rewards.copy(), ended, final, returns)

    def close(self) -> None:
        """Nothing to release (the interface of
        :class:`uavsim.envs.lane_workers.WorkerLanes`)."""
