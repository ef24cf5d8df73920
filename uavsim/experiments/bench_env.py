"""``uavsim bench env``: environment steps per second of the learning environments.

The cases (:data:`CASES`), each a fresh episode from ``reset(seed)`` flown with
seeded random discrete actions; the full-stack ones with the ``"efe"`` reward and
64 x 64 observations:

``recon-pybullet``
    :class:`uavsim.envs.ReconEnv` on ``paper`` (one agent, 580 x 380 cells), PyBullet.
``recon-kinematic``
    The same with ``dynamics="kinematic"`` (point masses on the reference shaper).
``swarm-pybullet``
    :class:`uavsim.envs.ReconParallelEnv` on ``paper-swarm`` (ten agents learning);
    one step is one tick for all ten (steps per second, not agent-steps).
``train-kinematic``
    The training configuration (:mod:`uavsim.envs.training`: the learning grid, point
    masses, the ``"unmonitored"`` reward, the learned planner's observations) on
    ``paper-random`` drawn with seed 1001 (one agent), in this process.
``train-kinematic-team``
    The same on ``patrol-wide`` seed 1001 (a team of three; a step is one tick of all).
``train-kinematic-1worker``, ``train-kinematic-2workers``
    64 lanes of ``train-kinematic`` stepped as ``uavsim train --workers 1`` and
    ``--workers 2`` step them (:class:`uavsim.envs.lane_workers.WorkerLanes`): all in
    the benchmark's process, and by the benchmark's process and a worker process at
    once, each taking the tick's lanes in turn; a step is one tick of one lane, so the
    second over the first is the speed-up of a second worker (64 lanes, so that a tick
    holds milliseconds of work against the pipe's round trip).
``train-kinematic-1independent``, ``train-kinematic-2independent``
    The reference of that speed-up, timed in the same run: 32 lanes (half of the 64)
    stepped in one process alone, and in each of two processes at once, with
    no worker protocol (:mod:`uavsim.experiments.lanes_reference`); the second over the
    first is what this machine gives a second process at the time, the ceiling of the
    workers' speed-up. Both speed-ups are reported (:data:`SPEEDUPS`, :func:`speedups`).

A run times ``steps`` environment steps after the reset (the reset itself, which builds
the PyBullet world, is left out) and reports steps per second of wall-clock time and of
the process's CPU time (on a shared machine the two differ: the second is what the
machine gives when idle); the median of ``repeats`` runs is given with every run. The
runs go round by round (each round times every case once), so that the speed-ups
between cases (:func:`speedups`) compare runs seconds apart.
The ``paper`` agent flies its pre-programmed route for its first ~250 ticks (the actions
are then ignored, the work is the same), and the map's cost grows over a mission as
belief spreads, so figures depend on ``steps``.

:func:`profile_case` splits one more run's step time into the parts of the stack, by
timing calls of the objects of the episode (map update, sensor, planner, physics and
control, metrics, observations, reward, info); what is left is the targets, the
records, the views and the environment's own glue. The machine's load average is
reported with every result (:func:`os.getloadavg`), since this machine is shared.
"""

from __future__ import annotations

import os
import platform
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uavsim.errors import ConfigError
from uavsim.experiments.stats import spread
from uavsim.mission import loop as mission_loop

__all__ = [
    "CASES",
    "EnvBenchResult",
    "make_case",
    "profile_case",
    "run_env_bench",
    "speedups",
    "time_case",
]

#: case name -> (environment class name, scenario, dynamics)
from uavsim.experiments.env_cases import CASES, INDEPENDENT, SPEEDUPS, TRAINING


@dataclass(frozen=True)
class EnvBenchResult:
    """Steps per second of one case."""

    #: A name of :data:`CASES`.
    case: str
    #: Steps timed per run.
    steps: int
    #: Median over the runs [1/s].
    steps_per_s: float
    #: Every run's steps per second [1/s].
    runs: tuple[float, ...]
    #: Median over the runs of steps per second of the process's CPU time [1/s]: what the machine
    #: would give idle (close to ``steps_per_s`` when it is).
    cpu_steps_per_s: float
    #: ``1000 / steps_per_s`` [ms].
    ms_per_step: float
    #: Mean time per step of each part (:func:`profile_case`) [ms]; empty if not profiled.
    breakdown_ms: dict[str, float] = field(default_factory=dict)
    #: One-minute load average before and after the case [-].
    load: tuple[float, float] = (0.0, 0.0)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {
            "case": self.case,
            "steps": self.steps,
            "steps_per_s": self.steps_per_s,
            "runs": list(self.runs),
            "cpu_steps_per_s": self.cpu_steps_per_s,
            "ms_per_step": self.ms_per_step,
            "breakdown_ms": dict(self.breakdown_ms),
            "load": list(self.load),
        }


def _load() -> float:
    try:
        return round(os.getloadavg()[0], 2)
    except OSError:  # pragma: no cover - platforms without a load average
        return float("nan")


def make_case(case: str, **overrides: Any) -> Any:
    """The environment of ``case`` (keyword ``overrides`` go to its constructor).

    Raises
    ------
    ConfigError
        An unknown case, or the ``rl`` extra missing.
    """
    if case not in CASES:
        raise ConfigError(f"case: unknown {case!r}; known: {', '.join(CASES)}")
    try:
        import uavsim.envs as envs
    except ImportError as exc:
        raise ConfigError(str(exc)) from None
    cls_name, scenario, dynamics = CASES[case]
    if case in TRAINING:
        return TrainingCase(case)
    if case in INDEPENDENT:
        from uavsim.experiments.lanes_reference import IndependentLanes

        family, seed = scenario.split("@")
        return IndependentLanes(family, int(seed), *INDEPENDENT[case])
    # the efe reward, as these cases were always measured (the default is now unmonitored)
    kwargs: dict[str, Any] = {"dynamics": dynamics, "reward": "efe", **overrides}
    return getattr(envs, cls_name)(scenario, **kwargs)


class TrainingCase:
    """A training case's lanes (:data:`TRAINING`), stepped as an environment: one
    ``step`` flies one tick of every lane (``lanes`` steps)."""

    def __init__(self, case: str) -> None:
        from uavsim.envs.lane_workers import WorkerLanes
        from uavsim.envs.training import Lanes, TrainingConfig
        from uavsim.scenario.generate import generate_family

        family, seed = CASES[case][1].split("@")
        scenario = generate_family(family, int(seed))
        n_lanes, workers = TRAINING[case]
        config = TrainingConfig()
        spec = [[scenario]] * n_lanes
        self.lanes: Any
        #: in process (workers == 0, Lanes), the lanes' missions, here to read
        self.missions: list[Any] = []
        if workers:
            self.lanes = WorkerLanes(spec, config, workers)  # warmed up as they start
        else:
            lanes = Lanes(spec, config)
            lanes.warm_up()  # a run times no kernel loading
            self.lanes = lanes
            self.missions = [m for lane in lanes._missions for m in lane]
        self.n_lanes = n_lanes
        self.max_episode_steps = scenario.timing.n_ticks
        self.n_headings = config.n_headings

    def close(self) -> None:
        self.lanes.close()


class _Stepper:
    """Resets a case's environment and steps it with seeded random actions."""

    def __init__(self, env: Any, seed: int) -> None:
        self.env = env
        self.training = isinstance(env, TrainingCase)
        #: environment steps that one step() flies
        self.per_step = env.n_lanes if self.training else 1
        self.parallel = hasattr(env, "possible_agents")
        self.seed = seed
        self.rng = np.random.default_rng(seed)

    def reset(self) -> None:
        if self.training:
            self.env.lanes.reset()
        else:
            self.env.reset(seed=self.seed)
        self.rng = np.random.default_rng(self.seed)

    def step(self) -> bool:
        env = self.env
        if self.training:
            env.lanes.step(self.rng.integers(env.n_headings, size=env.lanes.n_slots))
            return True
        if self.parallel:
            n = env.action_space(env.possible_agents[0]).n
            actions = {a: int(self.rng.integers(n)) for a in env.agents}
            env.step(actions)
            return bool(env.agents)
        _, _, terminated, truncated, _ = env.step(int(self.rng.integers(env.action_space.n)))
        return not (terminated or truncated)

    @property
    def episode_steps(self) -> int:
        return int(self.env.max_episode_steps)


def time_case(case: str, steps: int, seed: int = 1, env: Any = None) -> tuple[float, float]:
    """Steps per second of one run of ``case``: ``steps`` steps after a reset (capped to
    the episode's length), per wall-clock second and per second of this process's CPU
    time (which other processes on a shared machine do not inflate)."""
    own = env is None
    env = make_case(case) if own else env
    try:
        if case in INDEPENDENT:  # timed in its processes: the rate of all of them
            rate = env.rate(min(steps, int(env.max_episode_steps)), seed)
            return rate, rate
        stepper = _Stepper(env, seed)
        stepper.reset()
        n = min(steps, stepper.episode_steps)
        start, cpu = time.perf_counter(), time.process_time()
        for _ in range(n):
            stepper.step()
        wall, cpu = time.perf_counter() - start, time.process_time() - cpu
        if stepper.training and TRAINING[case][1]:
            # the work is in the worker processes: CPU seconds are not this process's
            cpu = wall
        return n * stepper.per_step / wall, n * stepper.per_step / cpu
    finally:
        if own:
            env.close()


class _Timers:
    """Wall time of calls of some objects' methods, wrapped in place on the instances."""

    def __init__(self) -> None:
        self.totals: dict[str, float] = {}
        self._wrapped: list[tuple[Any, str, Any]] = []

    def restore(self) -> None:
        """Put every wrapped attribute back as it was (an instance forgets the wrapper, a
        module gets its own function again)."""
        for owner, method, own in reversed(self._wrapped):
            if own is None:
                delattr(owner, method)
            else:
                setattr(owner, method, own)
        self._wrapped.clear()

    def wrap(self, owner: Any, method: str, label: str) -> None:
        inner: Callable[..., Any] | None = getattr(owner, method, None)
        if inner is None:
            return
        totals = self.totals
        totals.setdefault(label, 0.0)
        clock = time.perf_counter

        def timed(*args: Any, **kwargs: Any) -> Any:
            start = clock()
            try:
                return inner(*args, **kwargs)
            finally:
                totals[label] += clock() - start

        self._wrapped.append((owner, method, vars(owner).get(method)))
        setattr(owner, method, timed)


def profile_case(case: str, steps: int, seed: int = 1) -> dict[str, float]:
    """Mean time per step [ms] of each part of the stack over one run of ``case``.

    Parts: ``map_update`` (diffusion, fusion, free energy), ``sensor`` (raycasts and
    score windows), ``planner`` (the other agents' planner, or the placeholder),
    ``physics_control`` (``fleet.step``), ``metrics`` (the tracker), ``observation``,
    ``reward``, ``info``, and ``other`` (the rest of the step: targets, records, views,
    waypoints, the environment's glue), which with the parts makes ``total``.
    """
    if case in INDEPENDENT:  # references: their time is spent in other processes
        return {}
    env = make_case(case)
    if isinstance(env, TrainingCase):
        return _profile_training(env, steps, seed)
    try:
        stepper = _Stepper(env, seed)
        stepper.reset()
        core = env.core
        mission = core.mission
        flight = mission.episode
        timers = _Timers()
        timers.wrap(mission.map, "update", "map_update")
        # the sensing step is a module function of the loop: wrapped there for this run
        timers.wrap(mission_loop, "sense_team", "sensor")
        timers.wrap(mission.planner, "plan", "planner")
        timers.wrap(flight.fleet, "step", "physics_control")
        timers.wrap(flight.tracker, "update", "metrics")
        timers.wrap(core, "observation", "observation")
        timers.wrap(core.reward, "moved", "reward")
        timers.wrap(core.reward, "observed", "reward")
        timers.wrap(core, "info", "info")
        n, total = _timed_steps(stepper, steps)
    finally:
        timers.restore()
        env.close()
    parts = {label: 1e3 * value / n for label, value in timers.totals.items()}
    parts["other"] = 1e3 * total / n - sum(parts.values())
    parts["total"] = 1e3 * total / n
    return {k: round(v, 3) for k, v in parts.items()}


def _timed_steps(stepper: _Stepper, steps: int) -> tuple[int, float]:
    """Step ``stepper`` ``steps`` times (at most an episode): the steps taken and the wall
    time they took [s]."""
    n = min(steps, stepper.episode_steps)
    start = time.perf_counter()
    for _ in range(n):
        stepper.step()
    return n, time.perf_counter() - start


def _profile_training(env: TrainingCase, steps: int, seed: int) -> dict[str, float]:
    """The parts of a training case's tick [ms per step]: ``move`` (the point masses),
    ``look`` (footprints, staleness tables, the reward), ``observation``, ``other``;
    empty for the worker cases (their time is spent in other processes)."""
    if not env.missions:
        env.close()
        return {}
    try:
        stepper = _Stepper(env, seed)
        stepper.reset()
        timers = _Timers()
        for mission in env.missions:
            timers.wrap(mission, "_fly", "move")
            timers.wrap(mission, "_look", "look")
            timers.wrap(mission, "observations", "observation")
        n, total = _timed_steps(stepper, steps)
    finally:
        timers.restore()
        env.close()
    per = n * stepper.per_step
    parts = {label: 1e3 * value / per for label, value in timers.totals.items()}
    parts["other"] = 1e3 * total / per - sum(parts.values())
    parts["total"] = 1e3 * total / per
    return {k: round(v, 4) for k, v in parts.items()}


def run_env_bench(
    cases: Sequence[str] | None = None,
    steps: int = 500,
    repeats: int = 3,
    seed: int = 1,
    profile: bool = True,
) -> list[EnvBenchResult]:
    """Benchmark every case (see the module docstring).

    Parameters
    ----------
    cases : sequence of str, optional
        Names of :data:`CASES`; ``None``: all.
    steps : int
        Steps timed per run (capped to the episode), ``>= 1``.
    repeats : int
        Runs per case (the median is reported), ``>= 1``.
    seed : int
        Episode and action seed.
    profile : bool
        Also split the step time into parts (:func:`profile_case`, one more run).

    Raises
    ------
    ConfigError
        Unknown cases or non-positive counts, naming the option.
    """
    if isinstance(steps, bool) or int(steps) != steps or steps < 1:
        raise ConfigError(f"--steps must be a positive integer, got {steps}")
    if isinstance(repeats, bool) or int(repeats) != repeats or repeats < 1:
        raise ConfigError(f"--repeats must be a positive integer, got {repeats}")
    chosen = list(CASES) if cases is None else list(cases)
    for case in chosen:
        if case not in CASES:
            raise ConfigError(f"--cases: unknown {case!r}; known: {', '.join(CASES)}")
    # every case's environment first, then the runs round by round (each round times
    # every case once): the ratios between cases compare runs seconds apart, not
    # minutes, on a machine whose speed drifts by tens of per cent from minute to minute
    envs: dict[str, Any] = {}
    timed: dict[str, list[tuple[float, float]]] = {case: [] for case in chosen}
    before: dict[str, float] = {}  # the load at a case's first run, and after its last
    after: dict[str, float] = {}
    try:
        for case in chosen:
            envs[case] = make_case(case)
        for _ in range(repeats):
            for case in chosen:
                before.setdefault(case, _load())
                timed[case].append(time_case(case, steps, seed, env=envs[case]))
                after[case] = _load()
        capped = {
            case: min(steps, int(env.max_episode_steps)) * getattr(env, "n_lanes", 1)
            for case, env in envs.items()
        }
    finally:
        for env in envs.values():
            env.close()
    results = []
    for case in chosen:
        breakdown = profile_case(case, steps, seed) if profile else {}
        runs = timed[case]
        median = spread(wall for wall, _ in runs).median
        results.append(
            EnvBenchResult(
                case=case,
                steps=capped[case],
                steps_per_s=round(median, 1),
                runs=tuple(round(wall, 1) for wall, _ in runs),
                cpu_steps_per_s=round(spread(cpu for _, cpu in runs).median, 1),
                ms_per_step=round(1e3 / median, 3),
                breakdown_ms=breakdown,
                load=(before[case], after[case]),
            )
        )
    return results


def speedups(results: Sequence[EnvBenchResult]) -> dict[str, float]:
    """Each speed-up of :data:`SPEEDUPS` whose two cases are among ``results``: the
    median over the rounds of the faster case's steps per second over the slower's in
    the same round (:func:`run_env_bench` times the cases round by round) [-]."""
    runs = {r.case: r.runs for r in results}
    out = {}
    for name, (fast, slow) in SPEEDUPS.items():
        if fast in runs and slow in runs:
            ratios = [f / s for f, s in zip(runs[fast], runs[slow], strict=True) if s > 0]
            if ratios:
                out[name] = round(float(np.median(ratios)), 3)
    return out


def machine() -> str:
    """A one-line description of this machine (processor, cores, Python)."""
    return f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}"
