"""``uavsim goal RESULTS.csv ...``: does a planner beat every other on hold, at their
idleness? (CLI layer of :mod:`uavsim.experiments.goal`)."""

from __future__ import annotations

import argparse
from pathlib import Path


def configure_parser(parser: argparse.ArgumentParser) -> None:
    """Options of ``uavsim goal``."""
    parser.add_argument(
        "results",
        nargs="+",
        type=Path,
        help="results files of sweeps (results.csv), put together; runs pair by scenario and seed",
    )
    parser.add_argument(
        "--planner",
        default="efe",
        help="the arm judged, as the results name it (efe, or 'efe, KEY=VALUE' for a swept "
        "option; default efe); every arm of another planner is held against it",
    )
    parser.add_argument(
        "--max-ratio",
        type=float,
        default=None,
        help="the bound on its median idleness over the others' lowest (default 1.10)",
    )


def run_command(args: argparse.Namespace) -> int:
    """Print the goal table; exit 0 when the goal is met on every scenario, 1 when not."""
    from uavsim.errors import ConfigError
    from uavsim.experiments.goal import MAX_RATIO, goal_table, goal_verdicts, read_results

    ratio = MAX_RATIO if args.max_ratio is None else args.max_ratio
    if not ratio > 0:
        raise ConfigError(f"--max-ratio: must be > 0, got {ratio:g}")
    rows = read_results(args.results)
    verdicts = goal_verdicts(rows, args.planner, max_ratio=ratio)
    print(goal_table(verdicts), end="")
    met = sum(v.met for v in verdicts)
    print(f"\nmet on {met} of {len(verdicts)}")
    return 0 if met == len(verdicts) else 1
