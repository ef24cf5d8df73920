"""``uavsim bench KIND``: benchmarks that print medians of repeated measurements.

Each benchmark kind lives in its own module exposing ``configure_parser(parser)`` and
``run_command(args) -> int``.
"""

from __future__ import annotations

import argparse
import importlib

#: (kind, module, one-line help)
BENCHMARKS: tuple[tuple[str, str, str], ...] = (
    ("planner", "uavsim.bench_planner", "median ms per planner tick (paper configuration)"),
    ("physics", "uavsim.bench_physics", "median real-time factor, closed-loop flight"),
)


def configure_parser(parser: argparse.ArgumentParser) -> None:
    """Add one sub-command per benchmark kind."""
    sub = parser.add_subparsers(dest="bench_kind", metavar="KIND", required=True)
    for name, module_name, help_text in BENCHMARKS:
        module = importlib.import_module(module_name)
        kind_parser = sub.add_parser(name, help=help_text, description=help_text)
        module.configure_parser(kind_parser)
        kind_parser.set_defaults(_bench_run=module.run_command)


def run_command(args: argparse.Namespace) -> int:
    """Run the chosen benchmark."""
    return int(args._bench_run(args) or 0)
