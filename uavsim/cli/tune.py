"""CLI layer of :mod:`uavsim.experiments.tune`.

A tune run flies one controller on one vehicle, not a scenario: what it takes from a
scenario is the ``[controller.NAME.TABLE]`` tables (``--config``). So ``--set`` sets
keys of those tables, by the same dotted paths as a scenario's
(``--set controller.pid.gains.pos_p_xy=0.8``), on top of ``--config``, for the
controller flown; the gains or weights flown are the starting point of ``--optimize``
too. The JSON report lists the settings under ``"set"``.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

from uavsim.cli._options import add_json, add_name
from uavsim.cli._settings import add_set_option
from uavsim.errors import ConfigError

if TYPE_CHECKING:
    from uavsim.experiments.tune import TuneConfig


def configure_parser(parser: argparse.ArgumentParser) -> None:
    """Options of ``uavsim tune``."""
    add_name(parser, "--controller", "pid", "controller")
    add_name(parser, "--vehicle", "recon", "vehicle preset")
    parser.add_argument("--altitude", type=float, default=100.0, help="altitude [m]")
    parser.add_argument(
        "--step",
        type=float,
        default=None,
        help="horizontal step and square side [m] (default 50 for recon, 1 for cf2x)",
    )
    parser.add_argument(
        "--wind",
        type=float,
        default=4.0,
        help="mean wind speed along x for the hover flight [m/s] (default 4)",
    )
    parser.add_argument(
        "--turbulence",
        default="light",
        help="Dryden gust level: none, light (default), moderate, severe",
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of the gusts")
    parser.add_argument("--control-hz", type=int, default=240, help="controller rate [Hz]")
    parser.add_argument("--physics-hz", type=int, default=240, help="physics rate [Hz]")
    parser.add_argument("--out", type=Path, default=None, help="directory for PNG plots")
    add_json(parser)
    parser.add_argument(
        "--quick", action="store_true", help="shorter flights (smoke test, figures rougher)"
    )
    parser.add_argument(
        "--config",
        type=Path,
        default=None,
        help="TOML file with [controller.pid.gains] / [controller.lqr.weights] to fly "
        "(the table --optimize prints; a scenario file works too)",
    )
    parser.add_argument("--optimize", action="store_true", help="tune gains/weights first")
    parser.add_argument("--maxiter", type=int, default=40, help="cost evaluations for --optimize")
    add_set_option(
        parser,
        "KEY is controller.NAME.TABLE.KEY of the controller flown (a gain or weight, "
        "e.g. controller.pid.gains.pos_p_xy=0.8), on top of --config",
    )


def config_from_args(args: argparse.Namespace) -> TuneConfig:
    """Validate the CLI arguments (ConfigError naming the argument) and build the config."""
    from uavsim.control.registry import CONTROLLERS
    from uavsim.experiments.tune import TURBULENCE_W20, TuneConfig
    from uavsim.models.quadrotor import VEHICLES
    from uavsim.models.wind import WindModel, dryden_low_altitude
    from uavsim.sim.fleet import check_rate

    if args.controller not in CONTROLLERS:
        raise ConfigError(
            f"--controller {args.controller!r} unknown (choose from {', '.join(CONTROLLERS)})"
        )
    if args.vehicle not in VEHICLES:
        raise ConfigError(
            f"--vehicle {args.vehicle!r} unknown (choose from {', '.join(VEHICLES)})"
        )
    params = VEHICLES[args.vehicle]
    if not (math.isfinite(args.altitude) and args.altitude > 0):
        raise ConfigError(f"--altitude must be a finite number > 0 m, got {args.altitude}")
    step = args.step if args.step is not None else (50.0 if args.vehicle == "recon" else 1.0)
    if not (math.isfinite(step) and step > 0):
        raise ConfigError(f"--step must be a finite number > 0 m, got {step}")
    if step / 10.0 >= args.altitude:
        raise ConfigError(f"--altitude {args.altitude} m too low for the altitude step")
    if not (math.isfinite(args.wind) and args.wind >= 0):
        raise ConfigError(f"--wind must be >= 0 m/s, got {args.wind}")
    if args.turbulence not in TURBULENCE_W20:
        raise ConfigError(
            f"--turbulence {args.turbulence!r} unknown (choose from {', '.join(TURBULENCE_W20)})"
        )
    if args.physics_hz <= 0:
        raise ConfigError(f"--physics-hz must be > 0, got {args.physics_hz}")
    check_rate(args.physics_hz, args.control_hz, "--control-hz")
    if args.out is not None and args.out.exists() and not args.out.is_dir():
        raise ConfigError(f"--out {args.out} exists and is not a directory")
    if args.maxiter < 1:
        raise ConfigError(f"--maxiter must be >= 1, got {args.maxiter}")
    if args.seed is not None and args.seed < 0:
        raise ConfigError(f"--seed must be >= 0, got {args.seed}")
    w20 = TURBULENCE_W20[args.turbulence]
    if w20 > 0:
        wind = dryden_low_altitude(args.altitude, mean=(args.wind, 0.0, 0.0), wind_20ft=w20)
    else:
        wind = WindModel(mean=(args.wind, 0.0, 0.0))
    options = _controller_options(args, params.name)
    return TuneConfig(
        controller=args.controller,
        params=params,
        options=options,
        altitude=float(args.altitude),
        step=float(step),
        wind=wind,
        seed=args.seed,
        physics_hz=args.physics_hz,
        control_hz=args.control_hz,
        time_scale=0.25 if args.quick else 1.0,
    )


def _config_table(path: Path) -> dict[str, Any]:
    """The ``[controller]`` table of a ``--config`` file (empty when it has none)."""
    import tomllib

    try:
        data = tomllib.loads(path.read_text())
    except OSError as exc:
        raise ConfigError(f"--config {path}: cannot read ({exc.strerror})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"--config {path}: malformed TOML ({exc})") from None
    table = data.get("controller", {})
    if not isinstance(table, dict):
        raise ConfigError(f"--config {path}: controller: expected a table")
    return table


def _controller_options(args: argparse.Namespace, vehicle: str) -> dict[str, Any]:
    """The flown controller's options: ``--config``'s tables, then ``--set`` on top.

    Raises
    ------
    ConfigError
        A ``--set`` key that is not ``controller.NAME.TABLE.KEY`` of the controller
        flown, or a table or value the controller rejects (the key named).
    """
    from uavsim.cli._settings import parse_settings
    from uavsim.control.config import controller_options
    from uavsim.scenario.keypath import set_path

    config = getattr(args, "config", None)
    doc = {"controller": _config_table(config) if config is not None else {}}
    for key, value in parse_settings(getattr(args, "settings", [])).items():
        parts = key.split(".")
        if len(parts) != 4 or parts[0] != "controller" or parts[1] != args.controller:
            raise ConfigError(
                f"--set {key}: uavsim tune takes controller.{args.controller}.TABLE.KEY, "
                "the gains or weights of the controller flown (--controller)"
            )
        set_path(doc, key, value, new_table=lambda prefix: True)
    return controller_options(args.controller, vehicle, doc["controller"], key_path="controller")


def _toml_table(cfg: TuneConfig, best: Any) -> str:
    from uavsim.experiments.tune import OPTIMIZED_FIELDS

    kind = "gains" if cfg.controller == "pid" else "weights"
    lines = [f"[controller.{cfg.controller}.{kind}]  # {cfg.params.name}"]
    for name in OPTIMIZED_FIELDS[cfg.controller]:
        lines.append(f"{name} = {getattr(best, name):.4g}")
    return "\n".join(lines)


def run_command(args: argparse.Namespace) -> int:
    """Fly the manoeuvres, print the figures, write plots."""
    from dataclasses import replace

    from uavsim.cli._settings import parse_settings
    from uavsim.experiments.tune import OPTIMIZED_FIELDS, fly_all, optimize, write_plots

    cfg = config_from_args(args)
    report: dict[str, Any] = {"controller": cfg.controller, "vehicle": cfg.params.name}
    if args.settings:
        report["set"] = parse_settings(args.settings)
    if args.optimize:
        best, before, after = optimize(cfg, args.maxiter)
        key = "gains" if cfg.controller == "pid" else "weights"
        cfg = replace(cfg, options={key: best})
        report["optimized"] = {
            "cost_before": round(before, 4),
            "cost_after": round(after, 4),
            key: {n: getattr(best, n) for n in OPTIMIZED_FIELDS[cfg.controller]},
            "toml": _toml_table(cfg, best),
        }
    fig, traces = fly_all(cfg)
    report.update({k: (None if v is None else round(v, 4)) for k, v in fig.items()})
    if args.out is not None:
        try:
            report["plots"] = [str(p) for p in write_plots(traces, cfg, args.out)]
        except OSError as exc:
            raise ConfigError(f"--out {args.out}: cannot write plots ({exc})") from exc
    if args.json:
        print(json.dumps(report))
        return 0
    print(f"uavsim tune: {cfg.controller} on {cfg.params.name}, altitude {cfg.altitude:g} m")
    for key, value in report.get("set", {}).items():
        print(f"  set {key} = {value}")
    for k, v in fig.items():
        print(f"  {k:18s} {'not settled' if v is None else f'{v:.3f}'}")
    if "optimized" in report:
        opt = report["optimized"]
        print(f"optimized: cost {opt['cost_before']:.3f} -> {opt['cost_after']:.3f}")
        print(opt["toml"])
    for p in report.get("plots", []):
        print(f"  wrote {p}")
    return 0
