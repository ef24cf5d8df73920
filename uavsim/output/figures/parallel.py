"""Drawing a run's figures on two cores: :func:`run_jobs`.

A run's figures are independent of each other and each costs a tenth to a third of a
second of matplotlib (layout, text, rasterising, PNG encoding), all of it holding the
GIL, so threads do not help. A forked child process does: it inherits the imported
matplotlib and the data, draws every second figure while the parent draws the others,
and sends back only the paths it wrote. On a machine with two free cores the figures
of ``uavsim run quick`` take about 0.6 times as long as in one process (``uavsim bench
figures`` measures both in the same rounds).

Fonts: the child opens its own font files (:func:`_own_fonts`); a font object shared
across the fork would read through a file offset both processes move.

The child is forked only where that is safe and useful: on Linux (``fork`` is the
system's own; macOS and Windows draw in order), with at least two cores available to
the process, and when the process runs a single thread (forking a multi-threaded
process, a Dask worker say, could copy a lock another thread holds; a sweep runs its
runs side by side anyway). Otherwise, and for a single job, the jobs run in order here.

Stopping. The child ignores Ctrl-C: the parent takes it (or any exception of its own
jobs), tells the child through a pipe to stop, and waits for it; the child finishes the
figure it is drawing (every file is written whole, by
:func:`uavsim.output.atomic.atomic_write_bytes`) and draws no other. An exception in
a child's job stops the child's share, is sent back and raised in the parent once the
parent's own jobs are done.
"""

from __future__ import annotations

import os
import pickle
import select
import signal
import sys
import threading
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

__all__ = ["can_fork", "run_jobs"]

T = TypeVar("T")


def can_fork() -> bool:
    """Whether :func:`run_jobs` may draw in a forked child here (see the module docstring)."""
    if not sys.platform.startswith("linux") or not hasattr(os, "fork"):
        return False
    if threading.active_count() != 1:
        return False
    return len(os.sched_getaffinity(0)) >= 2


def run_jobs(jobs: Sequence[Callable[[], T]], *, fork: bool | None = None) -> list[T]:
    """Call every job; their results in the order of ``jobs``.

    Parameters
    ----------
    jobs : sequence of callable
        Functions of no argument (each draws and writes one figure, say); their results
        must pickle when they run in the child.
    fork : bool, optional
        ``None`` (default): fork a child when :func:`can_fork`; ``False``: every job in
        order here; ``True``: fork wherever ``os.fork`` exists.

    Returns
    -------
    list
        ``[job() for job in jobs]``, computed in two processes when forked: the even
        jobs (first, third, ...) here, the odd ones in the child.

    Raises
    ------
    BaseException
        The first exception of this process's jobs (the child stopped first), else the
        first of the child's.
    """
    use_fork = can_fork() if fork is None else (fork and hasattr(os, "fork"))
    if not use_fork or len(jobs) < 3:
        return [job() for job in jobs]
    # the even jobs here, the odd ones in the child (forking before the first job was
    # measured faster than drawing it first for the child to inherit its set-up)
    results: dict[int, Any] = {}
    mine, theirs = list(range(0, len(jobs), 2)), list(range(1, len(jobs), 2))
    sys.stdout.flush()
    sys.stderr.flush()
    result_r, result_w = os.pipe()
    stop_r, stop_w = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: never returns
        os.close(result_r)
        os.close(stop_w)
        _child(jobs, theirs, result_w, stop_r)
    os.close(result_w)
    os.close(stop_r)
    try:
        for k in mine:
            results[k] = jobs[k]()
    except BaseException:
        os.write(stop_w, b"x")
        _collect(pid, result_r)
        raise
    else:
        status, payload = _collect(pid, result_r)
    finally:
        os.close(stop_w)
    if status == "error":
        raise payload
    results.update(payload)
    return [results[k] for k in range(len(jobs))]


def _child(
    jobs: Sequence[Callable[[], Any]], indices: list[int], out_fd: int, stop_fd: int
) -> None:
    """Run ``jobs[indices]`` until done, failed or told to stop; send the results; exit."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _own_fonts()
    code = 0
    try:
        done: dict[int, Any] = {}
        try:
            for k in indices:
                # a byte: the parent stopped; end of file: the parent is gone
                if select.select([stop_fd], [], [], 0)[0]:
                    break
                done[k] = jobs[k]()
            message: tuple[str, Any] = ("ok", done)
        except BaseException as exc:  # sent to the parent, which raises it
            message = ("error", exc)
        try:
            data = pickle.dumps(message)
        except Exception as exc:  # an exception that does not pickle: its text
            data = pickle.dumps(("error", RuntimeError(f"{type(exc).__name__}: {message[1]}")))
        with os.fdopen(out_fd, "wb") as out:
            out.write(data)
    except BaseException:
        code = 1
    finally:
        os._exit(code)


def _own_fonts() -> None:
    """Drop, in the child, every cached font object it inherited.

    A font object reads its file through a file descriptor, and a forked child shares
    each descriptor's offset with its parent: two processes reading glyphs of one font
    at once would read each other's bytes ("failed to load glyph"). matplotlib empties
    its font cache in a forked child itself; the parsed mathtext it caches holds font
    objects too, so that cache goes as well, and the child opens the fonts anew.
    """
    mathtext = sys.modules.get("matplotlib.mathtext")
    if mathtext is not None:
        mathtext.MathTextParser._parse_cached.cache_clear()
    font_manager = sys.modules.get("matplotlib.font_manager")
    if font_manager is not None:
        font_manager._get_font.cache_clear()


def _collect(pid: int, result_fd: int) -> tuple[str, Any]:
    """The child's message (read to the end) once it has exited."""
    with os.fdopen(result_fd, "rb") as source:
        data = source.read()
    while True:
        try:
            os.waitpid(pid, 0)
            break
        except ChildProcessError:
            break
        except InterruptedError:  # pragma: no cover - retried by Python itself
            continue
    if not data:
        return "error", RuntimeError("the figure process ended without a result")
    status, payload = pickle.loads(data)
    return status, payload
