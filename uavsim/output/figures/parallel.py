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
the process, and when the process runs a single thread of the operating system's (a
process with other threads, a Dask worker, a notebook kernel or BLAS's worker threads
outside the ``uavsim`` command, could have a lock held at the fork; a sweep runs its runs
side by side anyway). Otherwise, and for fewer than three jobs, the jobs run in order
here.

Stopping. The child ignores Ctrl-C (it is held back while the process forks): the
parent takes it (or any exception of its own jobs), tells the child through a pipe to
stop, and waits for it; the child finishes the figure it is drawing (every file is
written whole, by :func:`uavsim.output.atomic.atomic_write_bytes`) and draws no other.
An exception in a child's job stops the child's share, is sent back and raised in the
parent once the parent's own jobs are done. A child that ends without an answer, or
gives none long after the parent's share is done (``max(30 s, 5 x`` the parent's
share), is ended and the parent draws the child's share itself: the figures are all
written either way.
"""

from __future__ import annotations

import contextlib
import os
import pickle
import select
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

__all__ = ["can_fork", "run_jobs"]

T = TypeVar("T")

#: The least time the parent waits for the child's answer after its own share [s].
PATIENCE_S = 30.0


def can_fork() -> bool:
    """Whether :func:`run_jobs` may draw in a forked child here (see the module docstring)."""
    if not _forkable() or not sys.platform.startswith("linux"):
        return False
    try:
        threads = len(os.listdir("/proc/self/task"))
    except OSError:
        return False
    return threads == 1 and len(os.sched_getaffinity(0)) >= 2


def _forkable() -> bool:
    """``os.fork`` exists, this is the main thread, and the fonts can be made the child's."""
    return (
        hasattr(os, "fork")
        and threading.current_thread() is threading.main_thread()
        and _own_fonts(check=True)
    )


def run_jobs(jobs: Sequence[Callable[[], T]], *, fork: bool | None = None) -> list[T]:
    """Call every job; their results in the order of ``jobs``.

    Parameters
    ----------
    jobs : sequence of callable
        Functions of no argument (each draws and writes one figure, say); their results
        must pickle when they run in the child.
    fork : bool, optional
        ``None`` (default): fork a child when :func:`can_fork`; ``False``: every job in
        order here; ``True``: fork wherever ``os.fork`` can be called (tests).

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
    use_fork = can_fork() if fork is None else (fork and _forkable())
    if not use_fork or len(jobs) < 3:
        return [job() for job in jobs]
    # the even jobs here, the odd ones in the child (forking before the first job was
    # measured faster than drawing it first for the child to inherit its set-up)
    mine, theirs = list(range(0, len(jobs), 2)), list(range(1, len(jobs), 2))
    for stream in (sys.stdout, sys.stderr):  # nothing buffered is written twice
        with contextlib.suppress(AttributeError, OSError, ValueError):
            stream.flush()
    result_r, result_w = os.pipe()
    stop_r, stop_w = os.pipe()
    os.set_blocking(stop_r, False)
    # Ctrl-C is held back across the fork, so that it cannot strike the child before
    # the child ignores it; here it arrives once the mask is restored
    held = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        pid = os.fork()
    except BaseException:
        signal.pthread_sigmask(signal.SIG_SETMASK, held)
        for fd in (result_r, result_w, stop_r, stop_w):
            os.close(fd)
        raise
    if pid == 0:  # the child: never returns
        _child(jobs, theirs, result_w, stop_r, held, (result_r, stop_w))
    os.close(result_w)
    os.close(stop_r)
    results: dict[int, Any] = {}
    try:
        started = time.monotonic()
        try:
            signal.pthread_sigmask(signal.SIG_SETMASK, held)
            for k in mine:
                results[k] = jobs[k]()
        except BaseException:
            with contextlib.suppress(OSError):  # the child may have ended already
                os.write(stop_w, b"x")
            _answer(pid, result_r, None)
            raise
        patience = max(PATIENCE_S, 5.0 * (time.monotonic() - started))
        status, payload = _answer(pid, result_r, patience)
    finally:
        os.close(stop_w)
    if status == "error":
        raise payload
    if status == "ok":
        results.update(payload)
    for k in theirs:  # no answer from the child: its share is drawn here
        if k not in results:
            results[k] = jobs[k]()
    return [results[k] for k in range(len(jobs))]


def _child(
    jobs: Sequence[Callable[[], Any]],
    indices: list[int],
    out_fd: int,
    stop_fd: int,
    mask: Any,
    unused: tuple[int, ...],
) -> None:
    """Run ``jobs[indices]`` until done, failed or told to stop; send the results; exit.
    Nothing escapes: whatever happens, the child process ends here."""
    code = 1
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)
        for fd in unused:
            os.close(fd)
        _own_fonts()
        done: dict[int, Any] = {}
        try:
            for k in indices:
                if _told_to_stop(stop_fd):
                    break
                done[k] = jobs[k]()
            message: tuple[str, Any] = ("ok", done)
        except BaseException as exc:  # sent to the parent, which raises it
            message = ("error", exc)
        with os.fdopen(out_fd, "wb") as out:
            out.write(_portable(message))
        code = 0
    finally:
        os._exit(code)


def _told_to_stop(stop_fd: int) -> bool:
    """A byte from the parent (stop) or the end of the pipe (the parent is gone)."""
    try:
        os.read(stop_fd, 1)
    except BlockingIOError:
        return False
    return True


def _portable(message: tuple[str, Any]) -> bytes:
    """``message`` pickled so that the parent can load it: an exception that does not
    survive the round trip becomes a ``RuntimeError`` naming it; results that do not
    pickle, one saying so."""
    try:
        data = pickle.dumps(message)
        pickle.loads(data)
        return data
    except Exception:
        status, payload = message
        if status == "error":
            text = f"{type(payload).__name__}: {payload}"
        else:
            text = "the figures drawn in the child process returned results that do not pickle"
        return pickle.dumps(("error", RuntimeError(text)))


def _own_fonts(check: bool = False) -> bool:
    """Drop, in the child, every cached font object it inherited (``check``: only say
    whether that can be done).

    A font object reads its file through a file descriptor, and a forked child shares
    each descriptor's offset with its parent: two processes reading glyphs of one font
    at once would read each other's bytes ("failed to load glyph"). matplotlib empties
    its font cache in a forked child itself; the parsed mathtext it caches holds font
    objects too, so that cache goes as well, and the child opens the fonts anew. Where a
    matplotlib version keeps these caches elsewhere, nothing is forked.
    """
    caches: list[Any] = []
    mathtext = sys.modules.get("matplotlib.mathtext")
    if mathtext is not None:
        caches.append(getattr(getattr(mathtext, "MathTextParser", None), "_parse_cached", None))
    font_manager = sys.modules.get("matplotlib.font_manager")
    if font_manager is not None:
        caches.append(getattr(font_manager, "_get_font", None))
    if not all(hasattr(cache, "cache_clear") for cache in caches):
        return False
    if not check:
        for cache in caches:
            cache.cache_clear()
    return True


def _answer(pid: int, result_fd: int, patience_s: float | None) -> tuple[str, Any]:
    """The child's message once it has exited: ``("ok", results)``, ``("error", exc)``, or
    ``("none", None)`` when it ended without one or gave none within ``patience_s``
    (then it is ended). A second Ctrl-C while waiting ends the child and goes on."""
    chunks: list[bytes] = []
    deadline = None if patience_s is None else time.monotonic() + patience_s
    poller = select.poll()
    poller.register(result_fd, select.POLLIN | select.POLLHUP)
    try:
        while True:
            wait_ms = None if deadline is None else max(0.0, deadline - time.monotonic()) * 1e3
            if not poller.poll(wait_ms):  # nothing before the deadline
                _end(pid)
                return "none", None
            chunk = os.read(result_fd, 1 << 16)
            if not chunk:
                break
            chunks.append(chunk)
    except BaseException:
        _end(pid)
        raise
    finally:
        os.close(result_fd)
    with contextlib.suppress(ChildProcessError):
        os.waitpid(pid, 0)
    if not chunks:
        return "none", None
    status, payload = pickle.loads(b"".join(chunks))
    return status, payload


def _end(pid: int) -> None:
    """End the child now and reap it."""
    with contextlib.suppress(ProcessLookupError):
        os.kill(pid, signal.SIGKILL)
    with contextlib.suppress(ChildProcessError):
        os.waitpid(pid, 0)
