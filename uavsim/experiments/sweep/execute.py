"""Executing a sweep's runs: in this process, a local process pool, or on Dask.

:func:`run_job` flies one run into a temporary folder of the worker and returns its
metrics and files (:class:`JobOutput`): workers never write into the sweep folder, so a
Dask cluster whose workers have another working folder, or another machine's disk,
cannot scatter the results. :func:`executor` opens where the runs execute (for Dask it
connects to the scheduler, so an unreachable one is refused before anything is written)
and gives the function that executes a list of jobs, reporting each to a callback as it
finishes; one failed run never stops the others.
"""

from __future__ import annotations

import multiprocessing
import tempfile
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from uavsim.errors import ConfigError
from uavsim.experiments.identity import code_version, run_key
from uavsim.experiments.sweep.plan import SweepJob, build_scenario

__all__ = ["Execute", "JobOutput", "OnDone", "executor", "run_job"]


@dataclass(frozen=True)
class JobOutput:
    """What a worker sends back for one run (nothing is written on the worker's disk)."""

    #: The run's folder name in the sweep.
    run_id: str
    #: The run's identity as the worker computed it (its own code version).
    key: str
    #: The worker's code version.
    code_version: str
    #: The run's ``metrics.json`` content.
    metrics: dict[str, Any]
    #: Every file of the run folder (``scenario.toml``, ``ticks.csv``, ``metrics.json``, figures)
    #: by name.
    files: dict[str, bytes]


#: ``on_done(job, output, error)``: ``output`` of a finished run, else ``error`` (one line).
OnDone = Callable[[SweepJob, JobOutput | None, str | None], None]
#: ``execute(jobs, on_done)``: fly the jobs, calling ``on_done`` as each ends.
Execute = Callable[[Sequence[SweepJob], OnDone], None]


def run_job(job: SweepJob, figures: bool = False) -> JobOutput:
    """Fly one job and return its metrics and files (written by the caller).

    The run folder is written into a temporary folder of the worker, read back and
    removed. Top-level and picklable, for process pools and Dask workers.
    """
    import uavsim.sim._pybullet  # noqa: F401  (PyBullet without its banner)
    from uavsim.mission.loop import run_mission

    scenario = build_scenario(job)
    key = run_key(scenario)
    with tempfile.TemporaryDirectory(prefix="uavsim-run-") as tmp:
        folder = Path(tmp) / job.run_id
        result = run_mission(scenario, folder, figures=figures, overwrite=True)
        files = {
            p.name: p.read_bytes()
            for p in sorted(folder.iterdir())
            if p.is_file() and not p.name.startswith(".")
        }
    return JobOutput(job.run_id, key, code_version(), dict(result.metrics), files)


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    message = text[0] if text else ""
    return f"{type(exc).__name__}: {message}"


def _report(job: SweepJob, result: Callable[[], JobOutput], on_done: OnDone) -> None:
    """Call ``on_done`` with the job's output, or with its error in one line."""
    try:
        output = result()
    except Exception as exc:  # one failed run must not stop a sweep
        on_done(job, None, _one_line(exc))
    else:
        on_done(job, output, None)


def _in_process(jobs: Sequence[SweepJob], on_done: OnDone) -> None:
    for job in jobs:
        # run_job looked up when called: a test may replace it
        def call(job: SweepJob = job) -> JobOutput:
            return run_job(job)

        _report(job, call, on_done)


def _in_pool(workers: int, jobs: Sequence[SweepJob], on_done: OnDone) -> None:
    if not jobs:
        return
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
        pending: dict[Future[JobOutput], SweepJob] = {
            pool.submit(run_job, job): job for job in jobs
        }
        for fut in as_completed(pending):
            _report(pending[fut], fut.result, on_done)


def _on_dask(client: Any, jobs: Sequence[SweepJob], on_done: OnDone) -> None:
    if not jobs:
        return
    from distributed import as_completed as dask_completed

    futures = {
        client.submit(run_job, job, pure=False, key=f"run-{job.run_id}"): job for job in jobs
    }
    for fut in dask_completed(futures):
        _report(futures[fut], fut.result, on_done)
        fut.release()


@contextmanager
def executor(workers: int, scheduler: str | None = None) -> Iterator[Execute]:
    """Where a sweep's runs execute, open for the ``with`` block.

    Parameters
    ----------
    workers : int
        Local processes; 1 runs in this process. Ignored with ``scheduler``.
    scheduler : str, optional
        Address of a Dask distributed scheduler (``tcp://host:8786``), connected to on
        entering.

    Yields
    ------
    callable
        ``execute(jobs, on_done)``.

    Raises
    ------
    ConfigError
        The scheduler cannot be reached (or Dask is not installed).
    """
    if scheduler is None:
        if workers <= 1:
            yield _in_process
        else:
            yield lambda jobs, on_done: _in_pool(workers, jobs, on_done)
        return
    try:
        from distributed import Client
    except ImportError:  # pragma: no cover - dask is a dependency
        raise ConfigError("--scheduler: the dask[distributed] package is not installed") from None
    try:
        client = Client(scheduler, timeout="20s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise ConfigError(f"--scheduler: cannot reach {scheduler}: {exc}") from None
    with client:
        yield lambda jobs, on_done: _on_dask(client, jobs, on_done)
