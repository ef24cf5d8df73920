"""The machine's own two-process speed-up, the reference of the 2-worker training case.

A second worker process can speed up the training lanes at most as much as the machine
runs two busy processes faster than one; on a shared virtual machine that is often far
from 2 (in this project's machine, two plain Python loops started together ran
1.1-2.0 times as fast as one alone, from one minute to the next). So ``uavsim bench
env`` times, in the same run, the work of ``train-kinematic-2workers`` without any
worker protocol: :class:`IndependentLanes` starts ``processes`` processes, each with its
own :class:`uavsim.envs.training.Lanes` (half of the two workers' lanes), lets
them all start timing at the same moment (each says when it is ready, then all are told
to go) and counts all their steps over the time of the slowest. The ratio
``train-kinematic-2independent`` over ``train-kinematic-1independent`` is the ceiling
of the ratio ``train-kinematic-2workers`` over ``train-kinematic-1worker`` at that time.

The processes are started once per case and time each run on the parent's word, so a
run times only stepping (no start-up, no imports).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from uavsim.envs.lane_workers import start_workers, stop_workers
from uavsim.envs.training import Lanes, TrainingConfig
from uavsim.scenario.generate import generate_family

__all__ = ["IndependentLanes"]


def _independent(pipe: Any, family: str, seed: int, n_lanes: int) -> None:
    """One process: its own lanes, timed from the parent's word to start."""
    config = TrainingConfig()
    scenario = generate_family(family, seed)
    lanes = Lanes([[scenario]] * n_lanes, config)
    lanes.warm_up()  # as the training workers do
    pipe.send(int(scenario.timing.n_ticks))
    while True:
        command, payload = pipe.recv()
        if command != "run":
            pipe.close()
            return
        ticks, action_seed = payload
        rng = np.random.default_rng(action_seed)
        lanes.reset()
        actions = [rng.integers(config.n_headings, size=lanes.n_slots) for _ in range(ticks)]
        pipe.send("ready")
        pipe.recv()  # "go": every process starts stepping at once
        start = time.perf_counter()
        for tick in range(ticks):
            lanes.step(actions[tick])
        pipe.send((ticks * lanes.n_slots, time.perf_counter() - start))


class IndependentLanes:
    """``processes`` processes, each stepping ``n_lanes`` lanes of one mission alone.

    Parameters
    ----------
    family, seed : str, int
        The mission (a family drawn with a seed), as the training cases fly it.
    n_lanes : int
        Lanes in each process, ``>= 1``.
    processes : int
        Processes, ``>= 1``.
    """

    def __init__(self, family: str, seed: int, n_lanes: int, processes: int) -> None:
        self.n_lanes = n_lanes * processes
        args = [(family, seed, n_lanes)] * processes
        self._pipes, self._procs = start_workers(_independent, args)
        self.max_episode_steps = min(pipe.recv() for pipe in self._pipes)

    def rate(self, ticks: int, seed: int) -> float:
        """Lane steps per second of all processes together: each steps its lanes
        ``ticks`` times from a reset, all starting at once; all their steps over the
        time of the slowest [1/s] (a process that ends first is not counted as running
        on alone)."""
        for pipe in self._pipes:
            pipe.send(("run", (ticks, seed)))
        for pipe in self._pipes:  # each has reset its lanes and drawn its actions
            pipe.recv()
        for pipe in self._pipes:
            pipe.send("go")
        done = [pipe.recv() for pipe in self._pipes]
        return float(sum(steps for steps, _ in done) / max(wall for _, wall in done))

    def close(self) -> None:
        """Stop the processes; idempotent."""
        stop_workers(self._pipes, self._procs)
        self._pipes, self._procs = [], []
