"""Figures drawn in two processes (:mod:`uavsim.output.figures.parallel`): the same
results in the same order as in one, and every stop ends both processes cleanly."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from uavsim.output.figures import parallel
from uavsim.output.figures.parallel import run_jobs

needs_fork = pytest.mark.skipif(not hasattr(os, "fork"), reason="no os.fork here")


def _writer(folder: Path, k: int):
    def job() -> tuple[int, int]:
        (folder / f"{k}.txt").write_text(str(k))
        return k, os.getpid()

    return job


@needs_fork
def test_forked_jobs_give_the_results_of_the_jobs_in_order(tmp_path: Path) -> None:
    jobs = [_writer(tmp_path, k) for k in range(7)]
    results = run_jobs(jobs, fork=True)
    assert [k for k, _ in results] == list(range(7))
    pids = {pid for _, pid in results}
    # the even jobs here, the odd ones in one child
    assert {pid for k, pid in results if k % 2 == 0} == {os.getpid()}
    assert len(pids) == 2 and os.getpid() in pids
    assert sorted(p.name for p in tmp_path.iterdir()) == [f"{k}.txt" for k in range(7)]


def test_unforked_and_short_lists_run_here_in_order(tmp_path: Path) -> None:
    for fork, n in ((False, 6), (True, 2)):
        results = run_jobs([_writer(tmp_path, k) for k in range(n)], fork=fork)
        assert results == [(k, os.getpid()) for k in range(n)]


@needs_fork
def test_a_failing_child_job_is_raised_here_after_this_process_s_jobs(tmp_path: Path) -> None:
    def fails() -> None:
        raise ValueError("figure 1 cannot be drawn")

    jobs = [_writer(tmp_path, 0), fails, _writer(tmp_path, 2), _writer(tmp_path, 3)]
    with pytest.raises(ValueError, match="figure 1 cannot be drawn"):
        run_jobs(jobs, fork=True)
    # this process drew its share (0 and 2); the child stopped at its first job
    assert sorted(p.name for p in tmp_path.iterdir()) == ["0.txt", "2.txt"]


@needs_fork
def test_an_interrupt_here_stops_the_child_before_its_next_job(tmp_path: Path) -> None:
    import time

    started = tmp_path / "started"

    def slow_then(k: int):
        def job() -> int:
            started.touch()
            time.sleep(0.3)
            (tmp_path / f"{k}.txt").write_text("")
            return k

        return job

    def interrupted() -> None:
        deadline = time.monotonic() + 30
        while not started.exists() and time.monotonic() < deadline:
            time.sleep(0.005)
        raise KeyboardInterrupt

    # job 0 here is interrupted while the child is in job 1: the child finishes that
    # one (whole) and does not start job 3
    jobs = [interrupted, slow_then(1), slow_then(2), slow_then(3)]
    with pytest.raises(KeyboardInterrupt):
        run_jobs(jobs, fork=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["1.txt", "started"]


def test_can_fork_needs_linux_two_cores_and_one_thread(monkeypatch: pytest.MonkeyPatch) -> None:
    import threading

    if not hasattr(os, "sched_getaffinity"):
        pytest.skip("no sched_getaffinity here")
    monkeypatch.setattr(parallel.sys, "platform", "linux")
    monkeypatch.setattr(parallel.os, "sched_getaffinity", lambda pid: {0, 1})
    monkeypatch.setattr(threading, "active_count", lambda: 1)
    assert parallel.can_fork()
    monkeypatch.setattr(threading, "active_count", lambda: 2)
    assert not parallel.can_fork()
    monkeypatch.setattr(threading, "active_count", lambda: 1)
    monkeypatch.setattr(parallel.os, "sched_getaffinity", lambda pid: {0})
    assert not parallel.can_fork()
    monkeypatch.setattr(parallel.sys, "platform", "darwin")
    assert not parallel.can_fork()
