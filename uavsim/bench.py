"""``uavsim bench KIND``: benchmarks that print medians of repeated measurements.

Each benchmark kind lives in its own module exposing ``configure_parser(parser)`` and
``run_command(args) -> int``.
"""

from __future__ import annotations

import argparse

from uavsim._subcommands import add_subcommands

#: (kind, module, one-line help)
BENCHMARKS: tuple[tuple[str, str, str], ...] = (
    ("planner", "uavsim.bench_planner", "median ms per planner tick (paper configuration)"),
    ("physics", "uavsim.bench_physics", "median real-time factor, closed-loop flight"),
)


def configure_parser(parser: argparse.ArgumentParser) -> None:
    """Add one sub-command per benchmark kind."""
    add_subcommands(parser, BENCHMARKS, dest="bench_kind", metavar="KIND", run_attr="_bench_run")


def run_command(args: argparse.Namespace) -> int:
    """Run the chosen benchmark."""
    return int(args._bench_run(args) or 0)
