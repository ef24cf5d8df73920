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
    if not hasattr(os, "sched_getaffinity") or not hasattr(os, "fork"):
        pytest.skip("no sched_getaffinity or fork here")
    tasks = ["1"]
    real_listdir = os.listdir

    def listdir(path: str) -> list[str]:
        return list(tasks) if path == "/proc/self/task" else real_listdir(path)

    monkeypatch.setattr(parallel.sys, "platform", "linux")
    monkeypatch.setattr(parallel.os, "listdir", listdir)
    monkeypatch.setattr(parallel.os, "sched_getaffinity", lambda pid: {0, 1})
    assert parallel.can_fork()
    tasks.append("2")  # a second thread of the operating system's (BLAS, say)
    assert not parallel.can_fork()
    tasks.pop()
    monkeypatch.setattr(parallel.os, "sched_getaffinity", lambda pid: {0})
    assert not parallel.can_fork()
    monkeypatch.setattr(parallel.os, "sched_getaffinity", lambda pid: {0, 1})
    monkeypatch.setattr(parallel.sys, "platform", "darwin")
    assert not parallel.can_fork()


def _pipes() -> set[str]:
    """This process's pipe ends (as ``pipe:[inode]``)."""
    found = set()
    for fd in os.listdir("/proc/self/fd"):
        try:
            target = os.readlink(f"/proc/self/fd/{fd}")
        except OSError:
            continue
        if target.startswith("pipe:"):
            found.add(target)
    return found


def _children() -> list[str]:
    """This process's child processes (zombies included)."""
    me = str(os.getpid())
    found = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                stat = Path(f"/proc/{entry}/stat").read_text()
            except OSError:
                continue
            if stat.rsplit(")", 1)[1].split()[1] == me:
                found.append(entry)
    return found


linux_only = pytest.mark.skipif(not os.path.isdir("/proc/self/fd"), reason="needs /proc")


@needs_fork
@linux_only
def test_an_error_here_after_the_child_has_finished_is_the_error_raised(tmp_path: Path) -> None:
    import time

    def late_failure() -> None:
        time.sleep(0.5)  # the child's one job is long done, its pipe closed
        raise ValueError("the last figure fails")

    pipes, children = _pipes(), set(_children())
    jobs = [_writer(tmp_path, 0), _writer(tmp_path, 1), late_failure]
    with pytest.raises(ValueError, match="the last figure fails"):
        run_jobs(jobs, fork=True)
    # no pipe end left open, no child left (not even a zombie)
    assert _pipes() <= pipes and set(_children()) <= children


@needs_fork
def test_an_exception_that_does_not_load_is_named_in_a_runtime_error(tmp_path: Path) -> None:
    class OddError(Exception):
        def __init__(self, a: int, b: int) -> None:
            super().__init__(f"{a} and {b}")

    def fails() -> None:
        raise OddError(1, 2)

    with pytest.raises(RuntimeError, match=r"^OddError: 1 and 2$"):
        run_jobs([_writer(tmp_path, 0), fails, _writer(tmp_path, 2)], fork=True)


@needs_fork
@linux_only
def test_a_child_that_ends_or_hangs_without_an_answer_leaves_its_share_to_this_process(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import time

    parent = os.getpid()

    def dies_in_the_child() -> str:
        if os.getpid() != parent:
            os._exit(3)
        return "drawn here"

    def hangs_in_the_child() -> str:
        if os.getpid() != parent:
            time.sleep(60)
        return "drawn here"

    monkeypatch.setattr(parallel, "PATIENCE_S", 1.0)
    children = set(_children())
    for odd in (dies_in_the_child, hangs_in_the_child):
        start = time.monotonic()
        results = run_jobs([lambda: "first", odd, lambda: "third"], fork=True)
        assert results == ["first", "drawn here", "third"]
        assert time.monotonic() - start < 20 and set(_children()) <= children


@needs_fork
@linux_only
def test_a_process_with_many_open_files_still_forks(tmp_path: Path) -> None:
    import resource

    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    if min(soft, hard) < 1200:
        pytest.skip("too few file descriptors allowed")
    held = [os.open(os.devnull, os.O_RDONLY) for _ in range(1100)]
    try:
        results = run_jobs([_writer(tmp_path, k) for k in range(4)], fork=True)
    finally:
        for fd in held:
            os.close(fd)
    assert [k for k, _ in results] == [0, 1, 2, 3] and len({p for _, p in results}) == 2
