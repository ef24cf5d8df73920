"""CLI layer of :mod:`uavsim.experiments.study`."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from uavsim.cli._options import add_name, add_where, check_workers
from uavsim.cli._settings import add_set_option
from uavsim.errors import ConfigError


def configure_parser(parser: argparse.ArgumentParser) -> None:
    """Options of ``uavsim sensor-study``."""
    parser.add_argument(
        "--altitudes",
        default="50:400:50",
        help="start:stop:step or a,b,c [m], each > 0 (50:400:50)",
    )
    add_name(parser, "--planner", "aif", "planner")
    parser.add_argument(
        "--detection",
        default="ttpf",
        help="detection model: ttpf (probability q(h), default) or certain (the paper's)",
    )
    parser.add_argument("--seeds", type=int, default=10, help="seeds 1..N per altitude (10)")
    parser.add_argument("--scenario", default="paper", help="scenario name or file (paper)")
    parser.add_argument(
        "--duration", type=float, default=None, metavar="S", help="override the duration [s]"
    )
    parser.add_argument(
        "--keep-step", action="store_true", help="keep the scenario's planner.step_m"
    )
    parser.add_argument(
        "--out", type=Path, default=Path("runs/sensor-study"), help="study folder (resumed)"
    )
    add_where(parser, "local processes (default: the CPU count)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar, no table")
    add_set_option(
        parser,
        "set in every run, as a sweep's [set] table (not the keys the study sets: the "
        "planner, detection, altitude, seed, step, duration)",
    )


def parse_altitudes(text: str) -> list[float]:
    """``"50:400:50"`` or ``"50,100,200"`` as altitudes [m].

    Raises
    ------
    ConfigError
        Not numbers, no number, or an altitude that is not a finite number > 0.
    """
    if ":" in text:
        from uavsim.experiments.sweep import parse_range

        values = parse_range(text, "--altitudes")
    else:
        try:
            values = [float(v) for v in text.split(",") if v.strip()]
        except ValueError:
            raise ConfigError(f"--altitudes: expected numbers, got {text!r}") from None
    if not values:
        raise ConfigError(f"--altitudes: expected at least one altitude, got {text!r}")
    for value in values:
        if not (math.isfinite(value) and value > 0):
            raise ConfigError(
                f"--altitudes: altitudes must be finite numbers > 0 m, got {value:g} in {text!r}"
            )
    return values


def run_command(args: argparse.Namespace) -> int:
    """Run the study and print its table."""
    from uavsim.cli._settings import parse_settings
    from uavsim.experiments.study import run_study
    from uavsim.models.sensor import DETECTION_MODELS
    from uavsim.output.progress import progress_bar

    if args.detection not in DETECTION_MODELS:
        known = ", ".join(DETECTION_MODELS)
        raise ConfigError(f"--detection: must be one of {known}, got {args.detection!r}")
    check_workers(args)
    # the options that are run_study's parameters of the same name
    same = ("scenario", "planner", "seeds", "keep_step", "detection", "workers", "scheduler")
    result = run_study(
        args.out,
        altitudes_m=parse_altitudes(args.altitudes),
        duration_s=args.duration,
        progress=progress_bar(not args.quiet, "run"),
        settings=parse_settings(args.settings),
        **{name: getattr(args, name) for name in same},
    )
    if not args.quiet:
        print(f"wrote {result.out_dir}/study.md, study.csv, sensor_study.png")
        print(result.table, end="")
    return 0
