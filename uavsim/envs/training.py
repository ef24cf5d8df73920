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

:class:`Lanes` steps several missions in this process; :class:`WorkerLanes` splits them
between this process and worker processes (each limited to one BLAS thread), for the
2-worker training.
Both return every agent's observation, reward and episode end as arrays with one row per
agent *slot* (the lanes' agents in order), and start a lane's next episode as soon as
its mission ends (the observation of the last tick is kept in ``final``).
"""

from __future__ import annotations

import contextlib
import math
import multiprocessing
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uavsim._threads import limited_threads_for_children
from uavsim.models.grid import Grid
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
    "WorkerLanes",
    "moves",
    "start_workers",
    "stop_workers",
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
        if not (math.isfinite(self.cell_m) and self.cell_m > 0):
            raise ValueError(f"cell_m: must be > 0, got {self.cell_m!r}")
        if not (isinstance(self.n_headings, int) and self.n_headings >= 2):
            raise ValueError(f"n_headings: must be an integer >= 2, got {self.n_headings!r}")
        if self.reward not in ("unmonitored", "refresh"):
            raise ValueError(f"reward: must be 'unmonitored' or 'refresh', got {self.reward!r}")


def moves(n_headings: int) -> np.ndarray:
    """The unit moves of the actions, shape (n_headings, 2): the ``efe`` planner's
    headings (east first, counter-clockwise) at the full step."""
    return EfePlanner(n_headings=n_headings, step_fractions=(1.0,)).policies(1.0)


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
        self._starts = np.array([a.start_xy for a in agents], dtype=float)
        self.last_seen = np.zeros(self.grid.shape, dtype=np.int64)
        self.positions = self._starts.copy()
        self.velocities = np.zeros_like(self.positions)
        self._moved = np.zeros_like(self.positions)
        self.tick = 0
        self.map_tick = 0

    @property
    def done(self) -> bool:
        """True once the mission's last tick is flown."""
        return self.tick >= self.n_ticks

    def reset(self) -> np.ndarray:
        """A new episode from the scenario's starts; every agent's observation, shape
        (n_agents, size)."""
        self.last_seen[:] = 0
        self.positions = self._starts.copy()
        self.velocities[:] = 0.0
        self._moved = np.zeros_like(self.positions)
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
            An action outside ``[0, n_headings)``.
        """
        index = np.asarray(actions, dtype=np.intp).reshape(self.n_agents)
        if np.any((index < 0) | (index >= len(self.moves))):
            raise ValueError(f"action: must be integers in [0, {len(self.moves)}), got {actions}")
        waypoints = self._clip(self.positions + self.moves[index] * self.steps[:, None])
        before = self.positions
        self._fly(waypoints)
        # what the planner knows of a velocity: the change of position over the tick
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
    """Several missions stepped in this process, each in a loop over its scenarios.

    Parameters
    ----------
    lanes : sequence of sequence of Scenario
        Per lane, the scenarios it flies in turn (each one episode); a lane's scenarios
        must have one team size.
    config : TrainingConfig
    """

    def __init__(self, lanes: Sequence[Sequence[Scenario]], config: TrainingConfig) -> None:
        self.config = config
        self._missions = [[TrainingMission(s, config) for s in lane] for lane in lanes]
        for lane in self._missions:
            if len({m.n_agents for m in lane}) != 1:
                raise ValueError("lanes: the scenarios of a lane must have one team size")
        self._turn = [0] * len(lanes)
        self._returns = [0.0] * len(lanes)
        self.sizes = [lane[0].n_agents for lane in self._missions]
        self.n_slots = int(sum(self.sizes))
        self.obs_size = self._missions[0][0].builder.size

    def _current(self, lane: int) -> TrainingMission:
        missions = self._missions[lane]
        return missions[self._turn[lane] % len(missions)]

    def reset(self) -> np.ndarray:
        """Every lane's first episode; observations (slots, size)."""
        self._turn = [0] * len(self._missions)
        self._returns = [0.0] * len(self._missions)
        return np.concatenate([self._current(n).reset() for n in range(len(self._missions))])

    def step(self, actions: np.ndarray) -> LaneStep:
        """One tick of every lane with one action per slot."""
        actions = np.asarray(actions).reshape(self.n_slots)
        obs, rewards, dones = [], [], []
        final: dict[int, np.ndarray] = {}
        returns: list[float] = []
        slot = 0
        for n, size in enumerate(self.sizes):
            mission = self._current(n)
            o, r = mission.step(actions[slot : slot + size])
            self._returns[n] -= mission.penalty
            done = mission.done
            if done:
                for k in range(size):
                    final[slot + k] = o[k]
                returns.append(self._returns[n] / mission.n_ticks)
                self._returns[n] = 0.0
                self._turn[n] += 1
                o = self._current(n).reset()
            obs.append(o)
            rewards.append(r.astype(np.float32))
            dones.append(np.full(size, done))
            slot += size
        return LaneStep(np.concatenate(obs), np.concatenate(rewards), np.concatenate(dones),
                        final, returns)  # fmt: skip

    def close(self) -> None:
        """Nothing to release (the interface of :class:`WorkerLanes`)."""


#: How long a process polls a pipe before it blocks on it [s]: a worker for the next
#: tick's actions, the calling process for a worker's reply. Both come within a
#: millisecond or two, and a process that sleeps in between wakes slowly on a virtual
#: machine: polling, two workers ran 8 500-11 300 lane-ticks per second against
#: 7 900-9 300 blocking at once (6 pairs of runs in a row, measured when the calling
#: process only waited); a process left waiting longer (the PPO update) blocks and
#: takes no CPU.
POLL_BEFORE_BLOCK_S = 0.002


def _receive(pipe: Any) -> Any:
    """The next message on ``pipe``: polled for :data:`POLL_BEFORE_BLOCK_S`, then waited
    for."""
    deadline = time.perf_counter() + POLL_BEFORE_BLOCK_S
    while not pipe.poll(0.0) and time.perf_counter() < deadline:
        pass
    return pipe.recv()


def _worker(pipe: Any, lanes: Sequence[Sequence[Scenario]], config: TrainingConfig) -> None:
    """A worker process: its own lanes, stepped on the parent's word."""
    own = Lanes(lanes, config)
    pipe.send((own.n_slots, own.obs_size))
    while True:
        command, payload = _receive(pipe)
        if command == "step":
            pipe.send(own.step(payload))
        elif command == "reset":
            pipe.send(own.reset())
        else:
            pipe.close()
            return


class WorkerLanes:
    """The lanes split between this process and ``workers - 1`` worker processes
    (``spawn``), stepped together.

    This process steps the first share itself while the workers step theirs, rather
    than idling until they answer: two busy processes on two cores instead of three,
    and one pipe fewer (with ``workers = 1`` every lane is stepped here, as
    :class:`Lanes` does).

    Parameters
    ----------
    lanes : sequence of sequence of Scenario
        As :class:`Lanes`; lane ``n`` goes to share ``n mod workers`` (share 0 is this
        process's).
    config : TrainingConfig
    workers : int
        Processes stepping lanes, this one included, ``>= 1``.
    """

    def __init__(
        self, lanes: Sequence[Sequence[Scenario]], config: TrainingConfig, workers: int
    ) -> None:
        if workers < 1:
            raise ValueError(f"workers: must be >= 1, got {workers}")
        groups = [list(lanes[w::workers]) for w in range(workers)]
        groups = [g for g in groups if g]
        self._pipes, self._procs = start_workers(_worker, [(g, config) for g in groups[1:]])
        self._own = Lanes(groups[0], config)  # built while the workers build theirs
        shapes = [(self._own.n_slots, self._own.obs_size)] + [p.recv() for p in self._pipes]
        self._slots = [n for n, _ in shapes]
        self.n_slots = int(sum(self._slots))
        self.obs_size = shapes[0][1]
        # slot order: share by share (this process's first; each share's lanes in order)
        self.sizes = self._slots

    def reset(self) -> np.ndarray:
        """Every share's lanes reset; observations (slots, size)."""
        for pipe in self._pipes:
            pipe.send(("reset", None))
        own = self._own.reset()
        return np.concatenate([own] + [pipe.recv() for pipe in self._pipes])

    def step(self, actions: np.ndarray) -> LaneStep:
        """One tick of every lane (this process's share while the workers step theirs)."""
        actions = np.asarray(actions).reshape(self.n_slots)
        start = self._slots[0]
        for pipe, n in zip(self._pipes, self._slots[1:], strict=True):
            pipe.send(("step", actions[start : start + n]))
            start += n
        parts = [self._own.step(actions[: self._slots[0]])]
        parts += [_receive(pipe) for pipe in self._pipes]
        final: dict[int, np.ndarray] = {}
        offset = 0
        for part, n in zip(parts, self._slots, strict=True):
            final.update({offset + k: v for k, v in part.final.items()})
            offset += n
        return LaneStep(
            np.concatenate([p.obs for p in parts]),
            np.concatenate([p.rewards for p in parts]),
            np.concatenate([p.dones for p in parts]),
            final,
            [r for p in parts for r in p.returns],
        )

    def close(self) -> None:
        """Stop the workers; idempotent."""
        stop_workers(self._pipes, self._procs)
        self._pipes, self._procs = [], []


def start_workers(
    target: Callable[..., None], args: Sequence[tuple[Any, ...]]
) -> tuple[list[Any], list[Any]]:
    """One daemon process (``spawn``, one BLAS thread) per entry of ``args``, each
    running ``target(pipe, *entry)``; their pipes' ends here and the processes."""
    context = multiprocessing.get_context("spawn")
    pipes, procs = [], []
    with limited_threads_for_children():
        for entry in args:
            parent, child = context.Pipe()
            proc = context.Process(target=target, args=(child, *entry), daemon=True)
            proc.start()
            child.close()
            pipes.append(parent)
            procs.append(proc)
    return pipes, procs


def stop_workers(pipes: Sequence[Any], procs: Sequence[Any]) -> None:
    """Ask each worker to stop (the message ``("close", None)`` on its pipe), wait up to
    5 s for each, and end those still running."""
    for pipe in pipes:
        with contextlib.suppress(BrokenPipeError, OSError):  # a worker already gone
            pipe.send(("close", None))
    for proc in procs:
        proc.join(timeout=5)
        if proc.is_alive():
            proc.terminate()
