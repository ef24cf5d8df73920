"""``uavsim bench startup``: how long the command takes to answer ``--help``.

Each command line is run in a fresh process (``subprocess``, output discarded), one
untimed run first so that every command starts from the same warm file cache, then
``repeats`` timed runs; the wall-clock median and maximum are reported. The process is
the ``uavsim`` console script installed next to the running Python when there is one,
else ``python -m uavsim`` (a few milliseconds slower: ``runpy``).

The limit the command is held to is :data:`STARTUP_LIMIT_S` per command (``--help``
imports no numpy, PyBullet, matplotlib, SciPy, python-control or Dask; see
:mod:`uavsim.cli`).
"""

from __future__ import annotations

import math
import os
import statistics
import subprocess
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = [
    "STARTUP_LIMIT_S",
    "StartupResult",
    "TimedRun",
    "launcher",
    "machine_load",
    "run_startup_bench",
    "run_timed",
    "time_command",
]

#: The longest a ``--help`` may take [s].
STARTUP_LIMIT_S = 0.5


@dataclass(frozen=True)
class StartupResult:
    """Start-up times of command lines.

    Attributes
    ----------
    median_s, max_s : dict of str to float
        Per command line (``"uavsim run --help"``), the median and the largest wall-clock
        time of the timed runs [s].
    """

    #: How ``uavsim`` was started (the console script, or ``python -m uavsim``).
    launcher: tuple[str, ...]
    #: Timed runs per command line [-].
    repeats: int
    median_s: dict[str, float]
    max_s: dict[str, float]

    @property
    def slowest_s(self) -> float:
        """The largest median [s] (0 for no command)."""
        return max(self.median_s.values(), default=0.0)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "launcher": list(self.launcher),
            "repeats": self.repeats,
            "median_s": dict(self.median_s),
            "max_s": dict(self.max_s),
            "slowest_s": self.slowest_s,
            "limit_s": STARTUP_LIMIT_S,
        }


def launcher() -> list[str]:
    """The ``uavsim`` console script beside ``sys.executable``, else ``python -m uavsim``."""
    folder = Path(sys.executable).parent
    for name in ("uavsim", "uavsim.exe"):
        script = folder / name
        if script.is_file() and os.access(script, os.X_OK):
            return [str(script)]
    return [sys.executable, "-m", "uavsim"]


def machine_load() -> float | None:
    """The 1-minute load average (``None`` where the OS does not tell)."""
    try:
        return round(os.getloadavg()[0], 2)
    except (AttributeError, OSError):
        return None


def time_command(argv: Sequence[str], repeats: int) -> list[float]:
    """Wall-clock seconds of ``repeats`` runs of ``argv``, each in a fresh process.

    Raises
    ------
    RuntimeError
        A run exits with a non-zero status (the message gives its stderr's last line).
    """
    return [run_timed(argv).wall_s for _ in range(repeats)]


@dataclass(frozen=True)
class TimedRun:
    """One run of a command in a fresh process."""

    #: Wall-clock time from start to exit [s].
    wall_s: float
    #: CPU time of the process, user and system, all its threads and children [s] (NaN where the OS
    #: does not tell): on a busy machine, closer than ``wall_s`` to what the run would take on an
    #: idle one.
    cpu_s: float
    #: What it printed (empty unless asked for).
    stdout: str = ""


def _children_cpu_s() -> float:
    """CPU seconds of this process's finished children so far (NaN if unknown)."""
    try:
        import resource
    except ImportError:  # pragma: no cover - not POSIX
        return math.nan
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def run_timed(argv: Sequence[str], *, capture: bool = False) -> TimedRun:
    """Run ``argv`` once in a fresh process and time it (``capture``: keep its stdout).

    Raises
    ------
    RuntimeError
        The run exits with a non-zero status (the message gives its stderr's last line).
    """
    cpu_before = _children_cpu_s()
    start = time.perf_counter()
    proc = subprocess.run(
        list(argv),
        stdout=subprocess.PIPE if capture else subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        check=False,
    )
    wall = time.perf_counter() - start
    if proc.returncode != 0:
        last = (proc.stderr.strip().splitlines() or [""])[-1]
        raise RuntimeError(f"{' '.join(argv)}: exit status {proc.returncode}: {last}")
    return TimedRun(wall, _children_cpu_s() - cpu_before, proc.stdout or "")


def run_startup_bench(
    arguments: Sequence[Sequence[str]],
    *,
    repeats: int = 5,
    command: Sequence[str] | None = None,
) -> StartupResult:
    """Time ``uavsim ARGS`` for every ``ARGS`` of ``arguments``.

    Parameters
    ----------
    arguments : sequence of sequence of str
        Argument lists, e.g. ``[["--help"], ["run", "--help"]]``.
    repeats : int
        Timed runs per argument list, ``>= 1``.
    command : sequence of str, optional
        How to start ``uavsim`` (default :func:`launcher`).

    Returns
    -------
    StartupResult
        Keys are ``"uavsim " + " ".join(ARGS)``.
    """
    if isinstance(repeats, bool) or not isinstance(repeats, int) or repeats < 1:
        raise ValueError(f"repeats: must be an integer >= 1, got {repeats!r}")
    start = list(command) if command is not None else launcher()
    medians: dict[str, float] = {}
    maxima: dict[str, float] = {}
    for args in arguments:
        argv = [*start, *args]
        time_command(argv, 1)  # untimed: the same warm cache for every command
        times = time_command(argv, repeats)
        key = " ".join(["uavsim", *args])
        medians[key] = statistics.median(times)
        maxima[key] = max(times)
    return StartupResult(tuple(start), repeats, medians, maxima)
