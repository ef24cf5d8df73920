"""CLI layer of :mod:`uavsim.experiments.sweep`."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from uavsim.cli._options import add_where, check_workers


def configure_parser(parser: argparse.ArgumentParser) -> None:
    """Options of ``uavsim sweep``."""
    parser.add_argument("spec", type=Path, help="sweep spec (TOML; `uavsim reference sweep`)")
    parser.add_argument("--out", type=Path, required=True, help="sweep folder (resumed)")
    add_where(parser, "local processes (default: the CPU count)")
    parser.add_argument("--no-figures", action="store_true", help="skip the box plots")
    parser.add_argument("--quiet", action="store_true", help="no progress bar, no summary")


def run_command(args: argparse.Namespace) -> int:
    """Run the sweep; print the summary table; exit 1 if some runs failed."""
    from uavsim.errors import ScenarioError, UavsimError
    from uavsim.experiments.sweep import load_sweep_spec, run_sweep, summary_table
    from uavsim.output.progress import progress_bar

    check_workers(args)
    spec = load_sweep_spec(args.spec)
    start = time.perf_counter()
    try:
        result = run_sweep(
            spec,
            args.out,
            workers=args.workers,
            scheduler=args.scheduler,
            progress=progress_bar(not args.quiet, "run"),
            figures=not args.no_figures,
        )
    except ScenarioError as exc:  # a bad swept value, found before any run flies
        raise ScenarioError(f"{exc} (sweep spec {args.spec})") from None
    wall = time.perf_counter() - start
    if not args.quiet:
        rate = f", {60.0 * len(result.ran) / wall:.1f} runs per minute" if result.ran else ""
        print(f"{args.out}: {result.report()}; {wall:.1f} s{rate}")
        print(summary_table(result.rows), end="")
    if result.failed:
        first = next(iter(result.failed.items()))
        raise UavsimError(
            f"{len(result.failed)} run(s) failed, e.g. {first[0]}: {first[1]} "
            f"(see {args.out}/runs/*/error.txt)"
        )
    return 0
