"""Running a sweep: plan, check, arrange, execute, summarise (:func:`run_sweep`)."""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from uavsim.experiments.identity import code_version
from uavsim.experiments.sweep.execute import JobOutput, executor
from uavsim.experiments.sweep.plan import SweepJob, SweepSpec, run_keys
from uavsim.experiments.sweep.resume import RunStore, SweepResult, arrange, open_sweep_folder
from uavsim.experiments.sweep.spec import sweep_spec_to_toml
from uavsim.experiments.sweep.summarise import (
    PARQUET_FILE,
    results_row,
    write_box_plots,
    write_parquet,
    write_results,
    write_summaries,
    write_trade_off_plots,
)
from uavsim.output.atomic import atomic_write_text

__all__ = ["run_sweep"]


def run_sweep(
    spec: SweepSpec,
    out_dir: str | Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: Callable[[int, int], None] | None = None,
    figures: bool = True,
    keys: Mapping[str, str] | None = None,
) -> SweepResult:
    """Run every job of a sweep that is not finished yet; write the tables and figures.

    Parameters
    ----------
    spec : SweepSpec
    out_dir : str or Path
        Sweep folder (created; resolved to an absolute path on the client); a previous
        sweep's folder resumes it.
    workers : int, optional
        Local processes (default: the CPU count); 1 runs in this process. Ignored with
        ``scheduler``.
    scheduler : str, optional
        Address of a Dask distributed scheduler (``tcp://host:8786``).
    progress : callable, optional
        ``progress(done, total)`` after each finished or reused run.
    figures : bool
        Write the box plots at the end.
    keys : mapping, optional
        Every run's key by run id, as :func:`uavsim.experiments.sweep.plan.run_keys` gives
        them for ``spec.jobs()``: a caller that has checked the runs already passes them, so
        that no scenario is built twice (default: worked out here).

    Returns
    -------
    SweepResult

    Raises
    ------
    ConfigError
        ``out_dir`` cannot be written, the scheduler cannot be reached, or the spec is
        invalid.
    ScenarioError
        A scenario or swept value is invalid (checked for every run before any flies).

    Notes
    -----
    A sweep refused at the start (a bad spec, scenario or swept value, an unreachable
    scheduler) leaves ``out_dir`` as it was: nothing is created, moved or written until
    every run's scenario is valid and the runs have somewhere to execute.
    """
    jobs = spec.jobs()
    # fail fast on a bad scenario or key, before any process starts or anything is
    # written; the keys say which finished runs can be reused
    keys = run_keys(jobs) if keys is None else keys
    n_workers = workers if workers is not None else (os.cpu_count() or 1)
    with executor(n_workers, scheduler) as execute:
        out = open_sweep_folder(Path(out_dir))
        store = RunStore(out)
        result = SweepResult()
        reused, todo = arrange(jobs, keys, store, result)
        done: dict[str, dict[str, Any]] = {
            job.run_id: results_row(job, reused[job.run_id], keys[job.run_id])
            for job in jobs
            if job.run_id in reused
        }

        def rows() -> list[dict[str, Any]]:
            return [done[j.run_id] for j in jobs if j.run_id in done]

        atomic_write_text(out / "sweep.toml", sweep_spec_to_toml(spec))
        write_results(out, rows())
        count = [len(done)]
        if progress is not None:
            progress(count[0], len(jobs))
        mine = code_version()

        def on_done(job: SweepJob, output: JobOutput | None, error: str | None) -> None:
            if output is not None and output.key != keys[job.run_id]:
                error = (
                    f"UavsimError: the worker flies other code (code version "
                    f"{output.code_version}, here {mine}): install the same uavsim on every "
                    "worker"
                )
                output = None
            if output is not None:
                store.write(job, output)
                done[job.run_id] = results_row(job, output.metrics, output.key)
                result.ran.append(job.run_id)
                write_results(out, rows())
            else:
                result.failed[job.run_id] = error or "failed"
                store.write_error(job, error or "")
            count[0] += 1
            if progress is not None:
                progress(count[0], len(jobs))

        execute(todo, on_done)
    write_results(out, rows())
    result.rows = rows()
    if result.rows:
        write_parquet(out / PARQUET_FILE, result.rows)
    write_summaries(out, result.rows)
    if figures and result.rows:
        write_box_plots(result.rows, out / "figures")
        write_trade_off_plots(result.rows, out / "figures")
    return result
