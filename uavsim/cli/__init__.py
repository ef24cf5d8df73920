"""The ``uavsim`` command: a thin argparse layer over library functions.

Each sub-command lives in its own module exposing ``configure_parser(parser)`` and
``run_command(args) -> int``; this file only wires them together and turns user errors
into one-line messages with exit status 2 (never a traceback).

Start-up is cheap: the sub-command modules import only the standard library at module
level (numpy, PyBullet, matplotlib, SciPy, python-control and Dask are imported inside
``run_command``), so ``uavsim --help`` and every ``uavsim CMD --help`` answer at once
(``uavsim bench startup`` measures it; ``tests/test_cli.py`` checks that no heavy module
is imported). Help texts therefore do not enumerate registry names; ``uavsim list``
does.

Ctrl-C at any moment ends with ``uavsim: interrupted`` on stderr and exit status 130,
never a traceback. When the command starts, the first thing this module does is to
install a handler that exits at once (nothing has been written yet); :func:`main` then
installs its own, which notes the interrupt and
raises ``KeyboardInterrupt``. A library that turns that exception into another (numpy's
import gives an ``ImportError``, a class body a ``RuntimeError``) cannot hide it: any
exception after the note ends as an interrupt. A second Ctrl-C while the first is being
handled is ignored. Before any of this code runs, while the Python interpreter itself
starts (its first 10-30 ms: ``site`` and the installed packages' ``.pth`` files), a
Ctrl-C is the interpreter's own: it ends the process, with Python's traceback if it
lands in ``site``.
"""

from __future__ import annotations

import os
import signal
import sys


def _interrupted_while_starting(signum: int, frame: object) -> None:
    # Until main() installs its own handler: nothing has been written yet. The worker
    # processes of a local sweep start as the command does and keep this handler; a
    # terminal's Ctrl-C reaches them too, and they end silently (their unfinished runs
    # have no metrics.json: the sweep flies them again when resumed).
    # A spawned child runs this module while it starts (multiprocessing imports the
    # command's main module), before parent_process() knows its parent: the flag on its
    # command line says what it is.
    multiprocessing = sys.modules.get("multiprocessing")
    child = "--multiprocessing-fork" in getattr(sys, "orig_argv", ())
    if not child and (multiprocessing is None or multiprocessing.parent_process() is None):
        os.write(2, b"uavsim: interrupted\n")
    os._exit(130)


def _started_as_the_command() -> bool:
    """True in the ``uavsim`` console script and in ``python -m uavsim[.cli]``."""
    argv0 = sys.argv[0] if sys.argv else ""
    name = os.path.basename(argv0)
    if name in ("uavsim", "uavsim.exe", "uavsim-script.py"):
        return True
    return name == "__main__.py" and os.path.basename(os.path.dirname(argv0)) in ("uavsim", "cli")


# First of all, and only in the command (a program that imports this module keeps its
# own Ctrl-C); the command imports this module in its main thread.
if _started_as_the_command() and signal.getsignal(signal.SIGINT) is signal.default_int_handler:
    signal.signal(signal.SIGINT, _interrupted_while_starting)

# The command is a process uavsim starts: one BLAS thread (before numpy is imported;
# its local sweep workers inherit the setting). A program importing uavsim keeps its own.
if _started_as_the_command():
    from uavsim._threads import limit_threads

    limit_threads()

import argparse  # noqa: E402  (after the start-up handler: imports take the first milliseconds)
from collections.abc import Sequence  # noqa: E402

from uavsim.cli._subcommands import add_subcommands, glue_negative_values  # noqa: E402
from uavsim.errors import UavsimError  # noqa: E402

#: (command, module, one-line help). ``bench`` and ``reference`` have their own kinds.
COMMANDS: tuple[tuple[str, str, str], ...] = (
    ("run", "uavsim.cli.run", "fly a scenario and write its run folder"),
    ("list", "uavsim.cli.listing", "list scenarios, families, planners, controllers and vehicles"),
    ("reference", "uavsim.cli.reference", "print the scenario or sweep file format (Markdown)"),
    ("bench", "uavsim.cli.bench", "time the planner, the physics or the start-up (medians)"),
    ("tune", "uavsim.cli.tune", "fly standard manoeuvres, report controller figures"),
    ("sweep", "uavsim.cli.sweep", "run the product of scenario values, locally or on Dask"),
    ("sensor-study", "uavsim.cli.study", "coverage, detections, idleness and hold vs altitude"),
    ("pareto", "uavsim.cli.pareto", "target hold against idleness: efe's knob and the others"),
    ("goal", "uavsim.cli.goal", "does a planner out-hold every other at their idleness?"),
    ("replay", "uavsim.cli.replay", "a run folder's snapshots as an animated GIF and MP4"),
    ("scenario", "uavsim.cli.scenario", "scenario families: draw a mission from a seed"),
    ("train", "uavsim.cli.train", "train a patrol policy (PPO) for the learned planner"),
)

EXIT_USAGE = 2
EXIT_INTERRUPTED = 130


def _version() -> str:
    from uavsim import __version__

    return f"uavsim {__version__}"


def build_parser() -> argparse.ArgumentParser:
    """Return the top-level parser with every registered sub-command."""
    parser = argparse.ArgumentParser(
        prog="uavsim",
        description="Headless physics-based simulator of reconnaissance UAVs.",
    )
    parser.add_argument("--version", action="version", version=_version())
    add_subcommands(parser, COMMANDS, dest="command", metavar="COMMAND", run_attr="_run")
    return parser


class _Interrupts:
    """The SIGINT handler of :func:`main`: notes the interrupt, then raises."""

    def __init__(self) -> None:
        self.seen = False

    def __call__(self, signum: int, frame: object) -> None:
        self.seen = True
        raise KeyboardInterrupt


def _interrupted() -> int:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # a second Ctrl-C must not interrupt this
    sys.stderr.write("uavsim: interrupted\n")
    sys.stderr.flush()
    if _started_as_the_command():
        # Everything this command writes is complete or removed by now; end here, so
        # that no library's exit handler (thread pools being joined, numba, Dask) can
        # turn the interrupt into an exit by SIGINT or a traceback.
        sys.stdout.flush()
        os._exit(EXIT_INTERRUPTED)
    return EXIT_INTERRUPTED


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``uavsim`` console script; returns the exit status.

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments (default ``sys.argv[1:]``). A negative number given as the value
        of an option (``--altitudes -50,100``) is read as that value.

    Returns
    -------
    int
        0 on success, 2 for a user error (``uavsim: error: ...`` on stderr), 130 when
        interrupted (``uavsim: interrupted``); ``--help`` and argparse's own errors exit
        through ``SystemExit`` (0 and 2).
    """
    interrupts = _Interrupts()
    try:
        previous = signal.signal(signal.SIGINT, interrupts)
    except ValueError:  # not the main thread: Python's KeyboardInterrupt, caught below
        previous = None
    try:
        parser = build_parser()
        args = parser.parse_args(
            glue_negative_values(parser, list(sys.argv[1:] if argv is None else argv))
        )
        status = int(args._run(args) or 0)
        return _interrupted() if interrupts.seen else status
    except KeyboardInterrupt:
        return _interrupted()
    except BaseException as exc:
        if interrupts.seen:  # a KeyboardInterrupt that a library turned into another error
            return _interrupted()
        if isinstance(exc, UavsimError):
            print(f"uavsim: error: {exc}", file=sys.stderr)
            return EXIT_USAGE
        if isinstance(exc, BrokenPipeError):
            # the reader went away (``uavsim reference scenario | head``): stop quietly
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
            return 1
        raise
    finally:
        if previous is not None and signal.getsignal(signal.SIGINT) is interrupts:
            if previous is _interrupted_while_starting:
                previous = signal.default_int_handler
            signal.signal(signal.SIGINT, previous)
