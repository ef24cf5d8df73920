"""``uavsim run SCENARIO|FILE``: fly a mission and write its run folder.

``--set KEY=VALUE`` (repeatable, :mod:`uavsim.cli._settings`) sets any scenario key by
its dotted path after the override flags, exactly as a sweep's ``[set]`` table does
(``--set timing.duration_s=3``, ``--set planner.options.memory_s=20``); the run folder's
``scenario.toml`` is the resolved scenario, so it holds every value set. A key also set
by a flag (``--planner`` and ``--set planner.name=...``) is refused.

The default run folder is ``runs/NAME[-PLANNER][-DURATIONs][-CONTROLLER][-KEY_VALUE...]
-seedSEED``: the parts in brackets appear when ``--planner``, ``--duration`` or
``--controller`` (or ``--set`` of their keys) set a value other than the scenario's own,
and one ``KEY_VALUE`` part (the last part of the key path) for every other ``--set`` key
but those of ``output``, so ``uavsim run paper`` (``runs/paper-seed1``), ``uavsim run
paper --planner efe`` (``runs/paper-efe-seed1``) and ``uavsim run paper --set
sensor.fov_deg=60`` (``runs/paper-fov_deg_60-seed1``) never collide, while two commands
that fly the same mission the same way share a folder (the second is refused unless
``--overwrite``). Options that do not change the results (``--snapshot-every``,
``--no-figures``, ``--threads``, ``--gui``, ``--quiet``, ``--set output.KEY=...``) do not
change the name.
"""

from __future__ import annotations

import argparse
import json
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from uavsim.cli._settings import add_set_option

#: Entries of ``metrics.json`` printed in the one-line summary.
SUMMARY_KEYS: tuple[str, ...] = (
    "ticks",
    "sim_time_s",
    "wall_time_s",
    "rtf",
    "targets_detected",
    "detection_ticks",
    "coverage_fraction",
    "mean_idleness_s",
    "target_hold_fraction",
)

_UNSAFE = re.compile(r"[^A-Za-z0-9._+-]+")

#: Key paths the default run folder already names by their own part (the scenario's
#: name, the planner, the duration, the controllers, the seed).
_NAMED_PATHS = ("name", "planner.name", "timing.duration_s", "agents.controller", "seed")

#: The override flags: short name (uavsim.scenario.keypath.ALIASES) -> flag.
_FLAGS = {
    "seed": "--seed",
    "controller": "--controller",
    "planner": "--planner",
    "duration_s": "--duration",
    "figures": "--no-figures",
    "snapshot_every_s": "--snapshot-every",
}


def configure_parser(parser: argparse.ArgumentParser) -> None:
    """Options of ``uavsim run``."""
    parser.add_argument(
        "scenario",
        help="a built-in scenario name (`uavsim list scenarios`) or a TOML file",
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=None,
        help="run folder (default runs/NAME[-PLANNER][-DURATIONs][-CONTROLLER]-seedN, "
        "naming what the options changed)",
    )
    parser.add_argument("--seed", type=int, default=None, help="override the scenario's seed")
    parser.add_argument(
        "--controller",
        default=None,
        metavar="NAME",
        help="controller of every agent (`uavsim list controllers`)",
    )
    parser.add_argument(
        "--planner",
        default=None,
        metavar="NAME",
        help="waypoint rule, overrides planner.name (`uavsim list planners`)",
    )
    parser.add_argument(
        "--duration", type=float, default=None, metavar="S", help="override the duration [s]"
    )
    parser.add_argument(
        "--snapshot-every",
        type=float,
        default=None,
        metavar="S",
        help="also write figures every S seconds",
    )
    parser.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    parser.add_argument(
        "--overwrite",
        action="store_true",
        help="replace the run files of a non-empty run folder",
    )
    parser.add_argument(
        "--gui", action="store_true", help="open the PyBullet GUI (needs a display)"
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar, no summary")
    parser.add_argument(
        "--threads",
        type=int,
        default=2,
        help="threads of the mission (default 2: the next tick's map diffusion runs in a "
        "worker thread during the physics; 1: the plain sequential order on one core; "
        "N: N - 1 diffusion workers). Results do not depend on it",
    )
    add_set_option(
        parser,
        "after the flags above; recorded in the run folder's scenario.toml and named "
        "in the default run folder (KEY_VALUE)",
    )


def _part(value: Any) -> str:
    if isinstance(value, float):
        value = f"{value:g}"
    return _UNSAFE.sub("_", str(value))


def default_run_folder(
    base: Any, scenario: Any, settings: Mapping[str, Any] | None = None
) -> Path:
    """``runs/NAME[-PLANNER][-DURATIONs][-CONTROLLER][-KEY_VALUE...]-seedN`` (see the
    module docstring).

    Parameters
    ----------
    base : Scenario
        The scenario as loaded, before the command line's overrides.
    scenario : Scenario
        The scenario that flies (after the overrides and settings).
    settings : mapping of str to value, optional
        The ``--set`` settings, by key path or short name, in the order given.
    """
    from uavsim.scenario.keypath import full_path

    parts = [_part(scenario.name)]
    if scenario.planner.name != base.planner.name:
        parts.append(_part(scenario.planner.name))
    if scenario.timing.duration_s != base.timing.duration_s:
        parts.append(_part(scenario.timing.duration_s) + "s")
    controllers = {a.controller for a in scenario.agents}
    if controllers != {a.controller for a in base.agents}:
        parts.append("+".join(_part(c) for c in sorted(controllers)))
    for key, value in (settings or {}).items():
        path = full_path(key)
        if path not in _NAMED_PATHS and not path.startswith("output."):
            parts.append(f"{_part(path.rsplit('.', 1)[-1])}_{_part(value)}")
    parts.append(f"seed{scenario.seed}")
    return Path("runs") / "-".join(parts)


def _check_names(args: argparse.Namespace) -> None:
    """Unknown planner or controller names, with the known ones listed."""
    from uavsim.errors import ConfigError

    if args.controller is not None:
        from uavsim.control.registry import CONTROLLERS

        if args.controller not in CONTROLLERS:
            known = ", ".join(CONTROLLERS.names())
            raise ConfigError(
                f"--controller: unknown controller {args.controller!r}; known: {known}"
            )
    if args.planner is not None:
        from uavsim.planner.registry import PLANNERS

        if args.planner not in PLANNERS:
            known = ", ".join(PLANNERS.names())
            raise ConfigError(f"--planner: unknown planner {args.planner!r}; known: {known}")


def run_command(args: argparse.Namespace) -> int:
    """Load, override, fly, and print a one-line summary."""
    from uavsim.errors import ConfigError, UavsimError

    if args.threads < 1:
        raise ConfigError(f"--threads: must be >= 1, got {args.threads}")
    if args.duration is not None and not args.duration > 0:
        raise ConfigError(f"--duration: must be > 0, got {args.duration}")
    if args.snapshot_every is not None and not args.snapshot_every > 0:
        raise ConfigError(f"--snapshot-every: must be > 0, got {args.snapshot_every}")
    if args.seed is not None and args.seed < 0:
        raise ConfigError(f"--seed: must be >= 0, got {args.seed}")
    if args.gui:
        from uavsim.cli._gui import require_display

        require_display()
    import uavsim.sim._pybullet  # noqa: F401  (first: imports PyBullet without its banner)
    from uavsim.cli._settings import parse_settings
    from uavsim.mission.loop import run_mission
    from uavsim.output.run_folder import METRICS_FILE, OutputExistsError
    from uavsim.scenario import load_scenario, with_overrides, with_settings
    from uavsim.scenario.keypath import ALIASES, full_path

    _check_names(args)
    settings = parse_settings(args.settings)
    overrides = {
        "seed": args.seed,
        "controller": args.controller,
        "planner": args.planner,
        "duration_s": args.duration,
        "figures": False if args.no_figures else None,
        "snapshot_every_s": args.snapshot_every,
    }
    flagged = {ALIASES[k]: _FLAGS[k] for k, v in overrides.items() if v is not None}
    for key in settings:
        if full_path(key) in flagged:
            raise ConfigError(f"--set {key}: also set by {flagged[full_path(key)]}")
    base = load_scenario(args.scenario)
    scenario = with_overrides(base, **overrides)
    if settings:
        scenario = with_settings(scenario, settings)
    out = args.out if args.out is not None else default_run_folder(base, scenario, settings)
    # the folders this command will create (the run's and any missing parent, ``runs/``)
    created = [p for p in (out, *out.parents) if not p.exists()]
    try:
        run_mission(
            scenario,
            out,
            gui=args.gui,
            overwrite=args.overwrite,
            progress=not args.quiet,
            threads=args.threads,
        )
    except OutputExistsError as exc:
        raise UavsimError(
            f"run folder {out} exists and is not empty: pass --overwrite to replace its "
            "run files, or choose another --out"
        ) from exc
    except BaseException:
        # interrupted or failed: the run's files are gone (write_run removes what it
        # wrote); the empty folders this command created go too, the run's first
        for folder in created:
            if folder.is_dir() and not any(folder.iterdir()):
                folder.rmdir()
        raise
    if not args.quiet:
        m = json.loads((out / METRICS_FILE).read_text())
        summary = {k: m[k] for k in SUMMARY_KEYS}
        print(f"wrote {out}: {json.dumps(summary)}")
    return 0
