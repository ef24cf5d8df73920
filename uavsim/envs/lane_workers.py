"""Training lanes stepped by several processes at once, on one shared memory.

:class:`uavsim.envs.training.Lanes` keeps every lane's state and every output of a tick in
one buffer. :class:`WorkerLanes` puts that buffer in shared memory (a
``multiprocessing`` ``RawArray``) and starts ``workers - 1`` worker processes that build
the same lanes on it. A tick: this process writes the actions there and tells the
workers to go; then it and every worker take the tick's lanes one at a time (a counter in
the buffer, under one lock) and step each lane they take, until none is left; each worker
says when it has none left. So a process that the machine slows for a moment steps fewer
lanes of that tick instead of holding up the others, and no lane's state or observation
crosses a pipe (the messages are a few bytes).

Why not give each process a fixed share of the lanes: a tick then lasts as long as the
slower share, and on a shared virtual machine the speed of each process changes from one
tick to the next (measured in the docs' learning page, with the speed-ups of both
schemes).

A lane's tick depends only on its state and its actions, and every process steps it with
the same code, so which process steps a lane changes nothing: the outputs are those of
:class:`~uavsim.envs.training.Lanes` in one process, bit for bit, in the same slot order
(the lanes' agents in lane order).
"""

from __future__ import annotations

import contextlib
import ctypes
import multiprocessing
import signal
import time
import traceback
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from uavsim._threads import limited_threads_for_children
from uavsim.envs.training import Lanes, LaneStep, TrainingConfig
from uavsim.scenario.spec import Scenario

__all__ = [
    "LOCK_PATIENCE_S",
    "POLL_BEFORE_BLOCK_S",
    "LostLockError",
    "WorkerLanes",
    "start_workers",
    "stop_workers",
]

#: How long a process polls a pipe before it blocks on it [s]: a worker for the word to
#: step, the calling process for the workers' word that they are done. Both come within
#: a millisecond or two, and a process that sleeps in between wakes slowly on a virtual
#: machine (the docs' learning page gives the measurement); a process left waiting
#: longer (the PPO update) blocks and takes no CPU.
POLL_BEFORE_BLOCK_S = 0.002


def _receive(pipe: Any) -> Any:
    """The next message on ``pipe``: polled for :data:`POLL_BEFORE_BLOCK_S`, then waited
    for."""
    deadline = time.perf_counter() + POLL_BEFORE_BLOCK_S
    while not pipe.poll(0.0) and time.perf_counter() < deadline:
        pass
    return pipe.recv()


#: How long a process waits for the lanes' lock before it checks that the other
#: processes still run [s] (a process that died holding it never releases it).
LOCK_PATIENCE_S = 0.5


class LostLockError(RuntimeError):
    """A process of the lanes ended while it held their lock (it is never released)."""


def _taker(lanes: Lanes, lock: Any, others_alive: Callable[[], bool]) -> Callable[[], int]:
    """:meth:`Lanes.take` under ``lock`` (shared by every process of the lanes);
    :class:`LostLockError` when the lock stays taken and ``others_alive()`` is False."""

    def take() -> int:
        while not lock.acquire(timeout=LOCK_PATIENCE_S):
            if not others_alive():
                raise LostLockError("lanes: a process of the lanes ended holding their lock")
        try:
            return lanes.take()
        finally:
            lock.release()

    return take


def _parent_alive() -> bool:
    parent = multiprocessing.parent_process()
    return parent is not None and parent.is_alive()


def _worker(
    pipe: Any, spec: Sequence[Sequence[Scenario]], config: TrainingConfig, shared: Any, lock: Any
) -> None:
    """A worker process: the lanes built on the shared buffer, stepped on the word; it
    ends on any other word, or quietly when the calling process has gone."""

    def memory(nbytes: int) -> Any:
        if nbytes != len(shared):
            raise ValueError(f"lanes: {nbytes} bytes here, {len(shared)} shared")
        return shared

    with contextlib.suppress(BrokenPipeError, EOFError):  # the calling process has gone
        lanes = Lanes(spec, config, memory=memory, fresh=False)
        lanes.warm_up()
        take = _taker(lanes, lock, _parent_alive)
        pipe.send("ready")
        while _receive(pipe) == "step":
            try:
                pipe.send(("done", lanes.step_taken(take)))
            except Exception as exc:  # reported to the calling process, which raises it
                pipe.send(("error", f"{type(exc).__name__}: {exc}"))
        pipe.close()


class WorkerLanes:
    """The lanes stepped by this process and ``workers - 1`` worker processes
    (``spawn``, one BLAS thread each) on shared memory, the lanes of each tick taken in
    turn (see the module docstring).

    Parameters
    ----------
    lanes : sequence of sequence of Scenario
        As :class:`~uavsim.envs.training.Lanes`.
    config : TrainingConfig
    workers : int
        Processes stepping lanes, this one included, ``>= 1`` (with 1 every lane is
        stepped here, as :class:`~uavsim.envs.training.Lanes` does).

    Attributes
    ----------
    n_slots, obs_size, sizes
        As :class:`~uavsim.envs.training.Lanes`.
    lanes_stepped_here : int
        Lane-ticks this process has stepped itself (the rest were the workers').
    """

    def __init__(
        self, lanes: Sequence[Sequence[Scenario]], config: TrainingConfig, workers: int
    ) -> None:
        if workers < 1:
            raise ValueError(f"workers: must be >= 1, got {workers}")
        context = multiprocessing.get_context("spawn")
        self._shared: Any = None
        self._pipes: list[Any] = []
        self._procs: list[Any] = []
        self._state = "ready"  # "broken" after a tick that failed; "closed"

        count = min(workers, len(lanes)) - 1  # no worker without a lane to take

        def memory(nbytes: int) -> Any:
            if count:
                self._shared = context.RawArray(ctypes.c_uint8, nbytes)
            else:
                self._shared = bytearray(nbytes)
            return self._shared

        self._lanes = Lanes(lanes, config, memory=memory)
        self.n_slots = self._lanes.n_slots
        self.obs_size = self._lanes.obs_size
        self.sizes = self._lanes.sizes
        self.lanes_stepped_here = 0
        self._take: Callable[[], int] = self._lanes.take
        self._lock: Any = None
        self._owed: list[int] = []
        if not count:
            self._lanes.warm_up()  # as with workers: no tick loads the kernels
            return
        # Held by no local name, so that close() frees it even while an exception's
        # traceback keeps this frame (Ctrl-C while the workers start): see close().
        self._lock = context.Lock()
        self._take = _taker(self._lanes, self._lock, self._workers_alive)
        try:
            self._pipes, self._procs = start_workers(
                _worker, [(lanes, config, self._shared, self._lock)] * count
            )
            self._owed = [0] * count  # answers not yet read, per worker
            self._lanes.warm_up()  # while the workers build theirs
            for pipe in self._pipes:
                pipe.recv()  # "ready": built on the shared buffer, warmed up
        except (EOFError, OSError):
            self.close()
            raise RuntimeError("lanes: a worker process ended while building its lanes") from None
        except BaseException as exc:  # Ctrl-C among them: no worker is left behind
            # and the lock is freed: the finished frames of the traceback (inside
            # start_workers) would keep it
            traceback.clear_frames(exc.__traceback__)
            self.close()
            raise

    def _workers_alive(self) -> bool:
        return all(proc.is_alive() for proc in self._procs)

    def _check(self) -> None:
        if self._state == "closed":
            raise RuntimeError("lanes: closed")

    def _answers(self) -> list[tuple[str, Any]]:
        """Every answer owed for the words sent (a worker answers each "step" once)."""
        answers = []
        try:
            for n, pipe in enumerate(self._pipes):
                while self._owed[n]:
                    answers.append(_receive(pipe))
                    self._owed[n] -= 1
        except (EOFError, OSError):  # BrokenPipeError among them
            raise RuntimeError("lanes: a worker process has ended") from None
        return answers

    def reset(self) -> np.ndarray:
        """Every lane's first episode (stepped here); observations (slots, size). Also
        after a tick that failed: the lanes are whole again."""
        self._check()
        self._answers()  # after a tick that failed: the workers are done with it
        self._state = "ready"
        return self._lanes.reset()

    def step(self, actions: np.ndarray) -> LaneStep:
        """One tick of every lane, stepped by whichever process takes it.

        Raises
        ------
        ValueError
            A bad action (nothing is stepped).
        RuntimeError
            A worker failed or ended, or an earlier tick failed (some lanes were stepped,
            others not: :meth:`reset` makes the lanes whole again), or the lanes are
            closed.
        """
        self._check()
        if self._state == "broken":
            raise RuntimeError("lanes: an earlier tick failed; reset the lanes first")
        self._lanes.start_tick(actions)
        self._state = "broken"  # until every process has answered for this tick
        try:
            try:
                for n, pipe in enumerate(self._pipes):
                    pipe.send("step")
                    self._owed[n] += 1
                here = self._lanes.step_taken(self._take)
            except LostLockError:
                self.close()  # the other workers wait for the lock: they cannot answer
                raise
            finally:
                # every word sent is answered before anything else happens, whatever this
                # process met (Ctrl-C among it): the pipes stay in step with the ticks
                replies = self._answers()
        except (EOFError, OSError):  # BrokenPipeError among them
            raise RuntimeError("lanes: a worker process has ended") from None
        errors = [value for kind, value in replies if kind == "error"]
        if errors:
            raise RuntimeError(f"lanes: a worker failed: {errors[0]}")
        total = here + sum(value for _, value in replies)
        if total != self._lanes.n_lanes:  # cannot happen while the protocol holds
            raise RuntimeError(f"lanes: {total} lanes stepped of {self._lanes.n_lanes}")
        self.lanes_stepped_here += here
        self._state = "ready"
        return self._lanes.outcome()

    def close(self) -> None:
        """Stop the workers and free the lock; idempotent."""
        stop_workers(self._pipes, self._procs)
        self._pipes, self._procs, self._owed = [], [], []
        # the lock's named semaphore is unlinked when the lock is collected: now, rather
        # than at an exit that may skip it (the command ends a Ctrl-C with os._exit, and
        # multiprocessing's resource tracker then warns of a leaked semaphore)
        self._take = self._lanes.take
        self._lock = None
        self._state = "closed"


def _ignoring_interrupts(target: Callable[..., None], *args: Any) -> None:
    """``target(*args)`` with Ctrl-C ignored: the terminal sends it to the whole process
    group, and the calling process answers it (it stops its workers)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    target(*args)


def start_workers(
    target: Callable[..., None], args: Sequence[tuple[Any, ...]]
) -> tuple[list[Any], list[Any]]:
    """One daemon process (``spawn``, one BLAS thread, Ctrl-C ignored) per entry of
    ``args``, each running ``target(pipe, *entry)``; their pipes' ends here and the
    processes."""
    context = multiprocessing.get_context("spawn")
    pipes, procs = [], []
    with limited_threads_for_children():
        for entry in args:
            parent, child = context.Pipe()
            proc = context.Process(
                target=_ignoring_interrupts, args=(target, child, *entry), daemon=True
            )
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
