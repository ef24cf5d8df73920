"""CLI layer of :mod:`uavsim.scenario.generate`: ``uavsim scenario generate FAMILY``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from uavsim.errors import ConfigError


def configure_parser(parser: argparse.ArgumentParser) -> None:
    """Sub-commands of ``uavsim scenario``."""
    sub = parser.add_subparsers(dest="scenario_command", metavar="ACTION", required=True)
    gen = sub.add_parser(
        "generate",
        help="draw a mission of a scenario family and print or write it, resolved",
        description="Draw the mission of a family (a built-in one, `uavsim list families`, "
        "or a family file with a [generate] table) for a seed; the resolved scenario "
        "flies with `uavsim run FILE`.",
    )
    gen.add_argument("family", help="built-in family name (`uavsim list families`) or family file")
    gen.add_argument("--seed", type=int, default=1, help="seed of the draw and the run (1)")
    gen.add_argument("--out", type=Path, default=None, help="write to this file (default: stdout)")
    gen.add_argument("--overwrite", action="store_true", help="replace an existing --out file")


def run_command(args: argparse.Namespace) -> int:
    """Draw and write the scenario."""
    from uavsim.output.atomic import atomic_write_text
    from uavsim.scenario.generate import generate_family

    if args.seed < 0:
        raise ConfigError(f"--seed: must be >= 0, got {args.seed}")
    text = generate_family(args.family, args.seed).to_toml()
    if args.out is None:
        sys.stdout.write(text)
        return 0
    if args.out.exists() and not args.overwrite:
        raise ConfigError(f"--out: {args.out} exists (give --overwrite to replace it)")
    if not args.out.parent.is_dir():
        raise ConfigError(f"--out: no folder {args.out.parent}")
    atomic_write_text(args.out, text)
    print(f"wrote {args.out}", file=sys.stderr)
    return 0
