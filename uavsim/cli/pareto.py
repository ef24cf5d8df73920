"""``uavsim pareto SCENARIO-OR-FAMILY --seeds A:B``: the efe knob's curve beside every other
planner (CLI layer of :mod:`uavsim.experiments.pareto`)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from uavsim.cli._options import add_where, check_workers
from uavsim.cli._settings import add_set_option
from uavsim.errors import ConfigError


def configure_parser(parser: argparse.ArgumentParser) -> None:
    """Options of ``uavsim pareto``."""
    parser.add_argument(
        "mission",
        help="a scenario family (`uavsim list families`; each seed draws a mission) or a "
        "built-in scenario or TOML file (each seed moves the noise and gusts)",
    )
    parser.add_argument(
        "--seeds", default="1:30", help="the missions' seeds, A:B (inclusive) or a,b,c (1:30)"
    )
    parser.add_argument(
        "--priorities",
        default="0:1:0.25",
        help="efe's priority values, start:stop:step or a,b,c, each in [0, 1] (0:1:0.25)",
    )
    parser.add_argument(
        "--planners",
        default=None,
        help="comma-separated other planners (default: every registered planner but efe)",
    )
    parser.add_argument(
        "--out", type=Path, default=None, help="folder (default runs/pareto-MISSION; resumed)"
    )
    parser.add_argument(
        "--others",
        type=Path,
        default=None,
        metavar="RESULTS.csv",
        help="take the other planners' points from runs already flown (a sweep's "
        "results.csv, or docs/data/evaluation.csv) instead of flying them",
    )
    add_where(parser, "local processes (default: the CPU count)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar, no table")
    add_set_option(parser, "set in every run, as a sweep's [set] table")
    add_set_option(
        parser,
        "set in efe's runs alone, after --set (an option only efe knows, such as "
        "planner.options.horizon_density)",
        flag="--knob-set",
        dest="knob_settings",
    )


def _numbers(text: str, flag: str, integer: bool = False) -> list[float]:
    from uavsim.experiments.sweep import parse_range

    if ":" in text:
        values = parse_range(text, flag)
    else:
        try:
            values = [float(v) for v in text.split(",") if v.strip()]
        except ValueError:
            raise ConfigError(f"{flag}: expected numbers, got {text!r}") from None
    if integer and any(v != int(v) for v in values):
        raise ConfigError(f"{flag}: expected whole numbers, got {text!r}")
    return values


def _source(mission: str) -> str:
    """``"family"`` for a built-in family or a file with a ``[generate]`` table."""
    import tomllib

    from uavsim.scenario.generate import FAMILIES

    if mission in FAMILIES:
        return "family"
    path = Path(mission)
    if path.suffix == ".toml" and path.is_file():
        try:
            return "family" if "generate" in tomllib.loads(path.read_text()) else "scenario"
        except (OSError, tomllib.TOMLDecodeError) as exc:
            raise ConfigError(f"{mission}: not a readable TOML file ({exc})") from None
    return "scenario"


def run_command(args: argparse.Namespace) -> int:
    """Fly the curve and the planners; print the table."""
    from uavsim.cli._settings import parse_settings
    from uavsim.experiments.goal import read_results
    from uavsim.experiments.pareto import run_pareto
    from uavsim.output.progress import progress_bar

    check_workers(args)
    seeds = [int(s) for s in _numbers(args.seeds, "--seeds", integer=True)]
    planners = None
    if args.planners is not None:
        planners = [p.strip() for p in args.planners.split(",") if p.strip()]
    out = args.out or Path("runs") / f"pareto-{Path(args.mission).stem}"
    stored = None if args.others is None else read_results([args.others])
    result = run_pareto(
        _source(args.mission),
        args.mission,
        seeds,
        out,
        priorities=_numbers(args.priorities, "--priorities"),
        planners=planners,
        settings=parse_settings(args.settings),
        knob_settings=parse_settings(args.knob_settings, "--knob-set"),
        workers=args.workers,
        scheduler=args.scheduler,
        progress=progress_bar(not args.quiet, "run"),
        stored=stored,
        stored_name=str(args.others),
    )
    if not args.quiet:
        print(f"wrote {result.out_dir}/pareto.md, pareto.csv, pareto.png")
        print(result.table, end="")
    if result.failed:  # said even with --quiet: the table leaves those runs out
        print(
            f"uavsim: {result.failed} run(s) failed, left out of the table "
            f"(see {result.out_dir}/*/runs/*/error.txt)",
            file=sys.stderr,
        )
    return 1 if result.failed else 0
