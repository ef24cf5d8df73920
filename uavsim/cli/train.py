"""CLI layer of :mod:`uavsim.experiments.train`: ``uavsim train --steps N --out DIR``."""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

from uavsim.errors import ConfigError


def _ints(text: str) -> tuple[int, ...]:
    """``1001-1010`` or ``1001,1003`` (or both, comma-separated) as seeds."""
    seeds: list[int] = []
    try:
        for part in text.split(","):
            if "-" in part.strip()[1:]:
                lo, hi = part.split("-", 1)
                seeds.extend(range(int(lo), int(hi) + 1))
            elif part.strip():
                seeds.append(int(part))
    except ValueError:
        raise argparse.ArgumentTypeError(f"not seeds: {text!r} (e.g. 1001-1010)") from None
    return tuple(seeds)


def configure_parser(parser: argparse.ArgumentParser) -> None:
    """Options of ``uavsim train``."""
    parser.description = (
        "Train a patrol policy with parameter-shared PPO (stable-baselines3) on scenario "
        "families drawn with tuning seeds, in the training configuration of the kinematic "
        "environment, and export it for the 'learned' planner (DIR/policy.npz). Needs "
        "pip install 'uavsim[train]'."
    )
    parser.add_argument("--out", type=Path, required=True, help="run folder (DIR)")
    parser.add_argument("--steps", type=int, default=1_000_000, help="agent-steps (1000000)")
    parser.add_argument(
        "--families",
        default="paper-random,patrol-wide,urban",
        help="comma-separated families (paper-random,patrol-wide,urban)",
    )
    parser.add_argument(
        "--seeds", type=_ints, default="1001-1010", help="mission seeds, never 1-30 (1001-1010)"
    )
    parser.add_argument("--workers", type=int, default=1, help="processes stepping missions (1)")
    parser.add_argument("--lanes", type=int, default=8, help="missions stepped at once (8)")
    parser.add_argument("--n-steps", type=int, default=256, help="ticks per lane and rollout")
    parser.add_argument("--batch-size", type=int, default=512, help="PPO minibatch (512)")
    parser.add_argument("--learning-rate", type=float, default=3e-4, help="Adam step (3e-4)")
    parser.add_argument("--gamma", type=float, default=0.99, help="discount per tick (0.99)")
    parser.add_argument("--ent-coef", type=float, default=0.01, help="entropy weight (0.01)")
    parser.add_argument("--seed", type=int, default=0, help="network and sampling seed (0)")
    parser.add_argument(
        "--reward",
        choices=("refresh", "unmonitored"),
        default="refresh",
        help="training reward: each agent's refresh (default) or the team penalty",
    )
    parser.add_argument(
        "--checkpoint-every", type=int, default=100_000, help="agent-steps per checkpoint"
    )
    parser.add_argument("--torch-threads", type=int, default=1, help="torch threads (1)")
    parser.add_argument(
        "--resume", action="store_true", help="continue DIR/checkpoints/latest.zip to --steps"
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


#: the options that decide a training run (fields of TrainOptions), in the order the
#: recorded command lists them
_RECORDED = (
    "steps", "families", "seeds", "workers", "lanes", "n_steps", "batch_size",
    "learning_rate", "gamma", "ent_coef", "seed", "reward", "checkpoint_every",
    "torch_threads",
)  # fmt: skip


def _command(args: argparse.Namespace) -> str:
    """The command that repeats this training, every deciding option spelled out."""
    words = ["uavsim", "train", "--out", str(args.out)]
    for name in _RECORDED:
        value = getattr(args, name)
        if name == "seeds" and not isinstance(value, str):
            value = ",".join(str(s) for s in value)
        words += [f"--{name.replace('_', '-')}", str(value)]
    return shlex.join(words)


def run_command(args: argparse.Namespace) -> int:
    """Train, then print where the policy is."""
    from uavsim.experiments.train import TrainOptions, train

    seeds = _ints(args.seeds) if isinstance(args.seeds, str) else args.seeds
    families = tuple(f.strip() for f in args.families.split(",") if f.strip())
    if args.lanes < 1:
        raise ConfigError(f"--lanes: must be >= 1, got {args.lanes}")
    # the recorded options are TrainOptions' fields under the same names
    recorded = {name: getattr(args, name) for name in _RECORDED}
    recorded.update(families=families, seeds=seeds, checkpoint_every=max(1, args.checkpoint_every))
    options = TrainOptions(**recorded)
    command = _command(args)
    summary = train(
        options,
        args.out,
        resume=args.resume,
        progress=not args.no_progress and sys.stderr.isatty(),
        command=command,
        log=None if args.no_progress else lambda line: print(line, file=sys.stderr),
    )
    print(
        f"{summary['steps']} agent-steps in {summary['wall_s']:.0f} s; "
        f"policy: {Path(args.out) / 'policy.npz'}"
    )
    return 0
