"""``uavsim bench KIND``: benchmarks that print medians of repeated measurements.

The measurements themselves are library functions in :mod:`uavsim.experiments`
(``bench_planner``, ``bench_physics``, ``bench_startup``, ``bench_env``,
``bench_figures``); this module only parses options and prints (and imports them only
when run: see :mod:`uavsim.cli`).
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable
from typing import Any

from uavsim.cli._options import add_json


def _planner_parser(parser: argparse.ArgumentParser) -> None:
    """Options of ``uavsim bench planner``."""
    parser.add_argument("--ticks", type=int, default=60, help="timed ticks (default 60)")
    parser.add_argument("--warmup", type=int, default=10, help="untimed ticks first (default 10)")
    parser.add_argument("--agents", type=int, default=10, help="number of agents (default 10)")
    parser.add_argument("--targets", type=int, default=6, help="number of targets (default 6)")
    parser.add_argument(
        "--likelihood",
        default="pignistic",
        help="likelihood of the evidence map: pignistic (default) or literal",
    )
    parser.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    parser.add_argument(
        "--threads",
        type=int,
        default=2,
        help="evidence-map threads (default 2, as uavsim run: the diffusion pipelined into "
        "a worker thread; 1: everything on one core, in order)",
    )
    parser.add_argument(
        "--reference-ticks",
        type=int,
        default=12,
        help="ticks of the straightforward numpy reference timed in the same run "
        "(default 12; 0: none)",
    )
    parser.add_argument(
        "--planners",
        default=None,
        help="comma-separated planner names to time in turn, each in --rounds rounds "
        "(ratios to the first; no reference tick); default: the paper's planner alone",
    )
    parser.add_argument("--rounds", type=int, default=3, help="rounds of --planners (default 3)")
    add_json(parser)


def _workload(args: argparse.Namespace, likelihood: object) -> dict[str, Any]:
    """The keywords that say what both planner benchmarks time (ticks, team, map, seed)."""
    return {
        "ticks": args.ticks,
        "warmup": args.warmup,
        "agents": args.agents,
        "targets": args.targets,
        "likelihood": likelihood,
        "seed": args.seed,
        "threads": args.threads,
    }


def _run_cases(args: argparse.Namespace, likelihood: object) -> int:
    """``--planners``: every named planner's case in turn, ``--rounds`` times."""
    from uavsim.experiments.bench_planner import run_planner_cases

    names = [n.strip() for n in args.planners.split(",") if n.strip()]
    cases = run_planner_cases(
        names,
        args.rounds,
        **_workload(args, likelihood),
    )
    if args.json:
        print(json.dumps({"cases": [c.as_dict() for c in cases]}, sort_keys=True))
        return 0
    print(
        f"planner tick, median of {args.rounds} round(s) of {args.ticks} ticks each, "
        f"{args.agents} agents, {args.threads} thread(s); ratio to {cases[0].planner}:"
    )
    for c in cases:
        rounds = ", ".join(f"{v:.2f}" for v in c.rounds_ms)
        print(
            f"  {c.planner:16s} {c.ms_per_tick_median:8.2f} ms  (rounds {rounds}; "
            f"waypoints {c.waypoints_ms_median:.2f} ms)  x{c.ratio:.2f}"
        )
    return 0


def _run_planner(args: argparse.Namespace) -> int:
    """Run the benchmark and print its result."""
    from uavsim.errors import ConfigError
    from uavsim.experiments.bench_planner import run_planner_bench
    from uavsim.planner.evidence_map import Likelihood

    try:
        likelihood = Likelihood(args.likelihood)
    except ValueError:
        known = ", ".join(m.value for m in Likelihood)
        raise ConfigError(
            f"--likelihood: must be one of {known}, got {args.likelihood!r}"
        ) from None
    if args.planners is not None:
        return _run_cases(args, likelihood)
    result = run_planner_bench(
        **_workload(args, likelihood),
        reference_ticks=args.reference_ticks,
    )
    if args.json:
        print(json.dumps(result.as_dict(), sort_keys=True))
    else:
        rows, cols = result.grid
        phases = ", ".join(f"{k} {v:.2f}" for k, v in result.phases_ms.items())
        print(
            f"planner tick: {result.ms_per_tick_median:.2f} ms median "
            f"(p90 {result.ms_per_tick_p90:.2f} ms) over {result.ticks} ticks, "
            f"{rows} x {cols} grid, {result.agents} agents, radius {result.radius_cells:g} cells, "
            f"{result.threads} thread(s); phases (ms) {phases}; "
            f"sensor scores {result.ms_scores_median:.2f} ms"
        )
        if result.reference_ratio is not None:
            print(
                f"reference (straightforward numpy tick, same run): "
                f"{result.reference_ms_median:.1f} ms median over {result.reference_ticks} "
                f"ticks; ratio {result.reference_ratio:.1f}x"
            )
    return 0


def _physics_parser(parser: argparse.ArgumentParser) -> None:
    """Options of ``uavsim bench physics``."""
    add_json(parser)
    parser.add_argument(
        "--seconds", type=float, default=5.0, help="simulated seconds per run (default 5)"
    )
    parser.add_argument(
        "--repeats", type=int, default=5, help="runs per figure, median printed (default 5)"
    )
    parser.add_argument(
        "--baseline",
        action="store_true",
        help="also time this flight stack's PyBullet calls alone (JSON key 'pybullet_only')",
    )
    parser.add_argument(
        "--no-reference",
        action="store_true",
        help="skip the bare-loop reference (and the ratios)",
    )


def _run_physics(args: argparse.Namespace) -> int:
    """Run the benchmark and print the medians and the ratios to the bare loop."""
    from uavsim.experiments.bench_physics import (
        FLEET_SIZES,
        run_baseline,
        run_benchmark,
        step_costs,
    )
    from uavsim.experiments.bench_startup import machine_load

    load_before = machine_load()
    result: dict[str, dict[str, float]] = run_benchmark(
        args.seconds, args.repeats, reference=not args.no_reference
    )
    if args.baseline:
        result["pybullet_only"] = run_baseline(args.seconds, args.repeats)
    costs = step_costs()
    if args.json:
        print(json.dumps({**result, "step_costs_us": costs, "load_1min": load_before}))
    else:
        print(
            f"real-time factor, 240 Hz physics and control, median of {args.repeats} runs "
            f"(1-minute load {load_before})"
        )
        for name, figures in result.items():
            cells = "  ".join(
                f"{n} vehicle(s): {figures[f'rtf_{n}']:.1f}"
                + (f" ({figures[f'ratio_{n}']:.2f} of bare)" if f"ratio_{n}" in figures else "")
                for n in FLEET_SIZES
            )
            print(f"  {name:13s} {cells}")
        print("  per call [us]: " + ", ".join(f"{k} {v:.2f}" for k, v in costs.items()))
    return 0


def _startup_parser(parser: argparse.ArgumentParser) -> None:
    """Options of ``uavsim bench startup``."""
    parser.add_argument(
        "--repeats", type=int, default=5, help="timed runs per command, median printed (5)"
    )
    add_json(parser)


def startup_arguments() -> list[list[str]]:
    """``--help`` of ``uavsim``, of every sub-command and of every benchmark kind."""
    from uavsim.cli import COMMANDS

    out = [["--help"]]
    for name, _, _ in COMMANDS:
        out.append([name, "--help"])
        if name == "bench":
            out.extend(["bench", kind, "--help"] for kind in BENCHMARKS)
    return out


def _run_startup(args: argparse.Namespace) -> int:
    """Time every ``--help`` in fresh processes and print the medians."""
    from uavsim.errors import ConfigError
    from uavsim.experiments.bench_startup import STARTUP_LIMIT_S, run_startup_bench

    if args.repeats < 1:
        raise ConfigError(f"--repeats: must be >= 1, got {args.repeats}")
    result = run_startup_bench(startup_arguments(), repeats=args.repeats)
    if args.json:
        print(json.dumps(result.as_dict(), sort_keys=True))
        return 0
    print(
        f"start-up: median [max] of {result.repeats} fresh processes each "
        f"({' '.join(result.launcher)})"
    )
    width = max(len(k) for k in result.median_s)
    for key, median in result.median_s.items():
        print(f"  {key:{width}s}  {median:.3f} s  [{result.max_s[key]:.3f}]")
    verdict = "within" if result.slowest_s <= STARTUP_LIMIT_S else "OVER"
    print(f"slowest median {result.slowest_s:.3f} s: {verdict} the {STARTUP_LIMIT_S:g} s limit")
    return 0


def _env_parser(parser: argparse.ArgumentParser) -> None:
    """Options of ``uavsim bench env``."""
    from uavsim.experiments.env_cases import CASES

    parser.add_argument("--steps", type=int, default=500, help="steps timed per run (default 500)")
    parser.add_argument(
        "--repeats", type=int, default=3, help="runs per case, median printed (default 3)"
    )
    parser.add_argument(
        "--cases",
        default=",".join(CASES),
        help=f"comma-separated cases (default all: {', '.join(CASES)})",
    )
    parser.add_argument("--seed", type=int, default=1, help="episode and action seed")
    parser.add_argument("--no-profile", action="store_true", help="skip the per-part breakdown")
    add_json(parser)


def _run_env(args: argparse.Namespace) -> int:
    """Run the environment benchmark and print steps per second and where time goes."""
    from uavsim.experiments.bench_env import machine, run_env_bench, speedups

    cases = [c.strip() for c in args.cases.split(",") if c.strip()]
    results = run_env_bench(
        cases,
        steps=args.steps,
        repeats=args.repeats,
        seed=args.seed,
        profile=not args.no_profile,
    )
    if args.json:
        print(
            json.dumps(
                {
                    "machine": machine(),
                    "cases": [r.as_dict() for r in results],
                    "speedups": speedups(results),
                },
                sort_keys=True,
            )
        )
        return 0
    print(f"environment steps per second, median of {args.repeats} runs ({machine()})")
    for r in results:
        runs = ", ".join(f"{v:g}" for v in r.runs)
        print(
            f"  {r.case:16s} {r.steps_per_s:8.1f} steps/s ({r.ms_per_step:.2f} ms/step; "
            f"runs {runs}; per CPU second {r.cpu_steps_per_s:g}; {r.steps} steps; "
            f"load {r.load[0]:g} -> {r.load[1]:g})"
        )
        if r.breakdown_ms:
            parts = "  ".join(f"{k} {v:.2f}" for k, v in r.breakdown_ms.items())
            print(f"  {'':16s} ms/step: {parts}")
    for name, ratio in speedups(results).items():
        print(f"  speed-up, {name}: {ratio:.2f}x")
    return 0


def _figures_parser(parser: argparse.ArgumentParser) -> None:
    """Options of ``uavsim bench figures``."""
    parser.add_argument(
        "--repeats", type=int, default=3, help="fresh processes of each kind, median (3)"
    )
    parser.add_argument("--scenario", default="quick", help="scenario flown (default quick)")
    parser.add_argument("--duration", type=float, default=None, help="override its duration [s]")
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def _run_figures(args: argparse.Namespace) -> int:
    """Time a run with and without figures, and the figures alone; print the medians."""
    from uavsim.errors import ConfigError
    from uavsim.experiments.bench_figures import FIGURES_LIMIT_S, run_figures_bench

    if args.repeats < 1:
        raise ConfigError(f"--repeats: must be >= 1, got {args.repeats}")
    if args.duration is not None and not args.duration > 0:
        raise ConfigError(f"--duration: must be > 0, got {args.duration}")
    result = run_figures_bench(
        repeats=args.repeats, scenario=args.scenario, duration_s=args.duration
    )
    if args.json:
        print(json.dumps(result.as_dict(), sort_keys=True))
        return 0
    run = f"uavsim run {result.scenario}" + (
        "" if result.duration_s is None else f" --duration {result.duration_s:g}"
    )
    before, after = result.load
    print(
        f"figures of `{run}`: medians of {result.repeats} fresh processes each, "
        f"wall-clock / CPU [s] (1-minute load {before} -> {after})"
    )
    rows = [
        ("run with figures", result.run),
        ("run --no-figures", result.no_figures),
        ("import (in the run)", result.imported),
        ("write_all_figures", result.written),
        ("  in one process", result.written_alone),
    ]
    for label, timing in rows:
        walls = ", ".join(f"{t:.2f}" for t in timing.runs_s)
        print(f"  {label:20s} {timing.wall_s:6.2f} / {timing.cpu_s:5.2f}  [{walls}]")
    (d_wall, d_cpu), (f_wall, f_cpu) = result.difference_s, result.figures_s
    print(f"  {'difference':20s} {d_wall:6.2f} / {d_cpu:5.2f}")
    rounds = ", ".join(f"{s:.2f}" for s in result.round_speedups)
    print(f"  write_all_figures {result.speedup:.2f}x as fast as in one process [{rounds}]")
    verdict = "within" if f_wall <= FIGURES_LIMIT_S else "OVER"
    print(
        f"figures ({result.files} files): import + write {f_wall:.2f} s wall-clock, "
        f"{f_cpu:.2f} s CPU: {verdict} the {FIGURES_LIMIT_S:g} s limit"
    )
    return 0


#: kind -> (one-line help, add its options, run it)
BENCHMARKS: dict[
    str,
    tuple[str, Callable[[argparse.ArgumentParser], None], Callable[[argparse.Namespace], int]],
] = {
    "planner": (
        "median ms per planner tick (paper configuration)",
        _planner_parser,
        _run_planner,
    ),
    "physics": ("median real-time factor, closed-loop flight", _physics_parser, _run_physics),
    "startup": ("median seconds of every --help, fresh processes", _startup_parser, _run_startup),
    "env": (
        "learning environments: steps per second, and where a step's time goes",
        _env_parser,
        _run_env,
    ),
    "figures": (
        "what a run's figures cost: runs with and without them, and their drawing alone",
        _figures_parser,
        _run_figures,
    ),
}


def configure_parser(parser: argparse.ArgumentParser) -> None:
    """Add one sub-command per benchmark kind."""
    sub = parser.add_subparsers(dest="bench_kind", metavar="KIND", required=True)
    for kind, (help_text, add_options, run) in BENCHMARKS.items():
        child = sub.add_parser(kind, help=help_text, description=help_text)
        add_options(child)
        child.set_defaults(_bench_run=run)


def run_command(args: argparse.Namespace) -> int:
    """Run the chosen benchmark."""
    return int(args._bench_run(args) or 0)
