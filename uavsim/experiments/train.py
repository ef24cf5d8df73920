"""``uavsim train``: parameter-shared PPO of a patrol policy, exported for numpy.

The method: proximal policy optimisation (Schulman, Wolski, Dhariwal, Radford, Klimov,
"Proximal policy optimization algorithms", arXiv 1707.06347, 2017) as
stable-baselines3 implements it (Raffin et al., "Stable-Baselines3: reliable
reinforcement learning implementations", JMLR 22(268), 2021), with one policy shared
by every agent of every team (parameter sharing: each agent is one slot of the
vectorised environment, with its own observation, and every slot's transitions train
the same network), on the ``"unmonitored"`` team reward of Chen, Baskaran, Zhang and
Tokekar (IROS 2021, doi:10.1109/IROS51168.2021.9635898) in the training configuration of
the kinematic environment (:mod:`uavsim.envs.training`). Adaptations: no graph
attention between the agents (Chen et al.'s MA-G-PPO); a team-mate is seen in the
observation's windows only (:mod:`uavsim.planner.policy_obs`).

The missions: the built-in families (``paper-random``, ``patrol-wide``, ``urban``) drawn
with the *tuning* seeds 1001-1010 (the seeds 1-30 are the ones the families tables
report, and are refused). Lanes of the vectorised environment each fly the scenarios of
one team size in turn (:func:`lanes_of`).

A run folder ``DIR`` receives:

``policy.npz``
    The final policy for :class:`uavsim.planner.learned.LearnedPlanner` (the actor's
    layers, :func:`export_policy`), with the command, steps and wall time in its meta.
``learning_curve.csv``, ``learning_curve.png``
    After every rollout: agent-steps so far, episodes ended, the mean per-tick team
    reward of the episodes that ended in it (``-`` the mean unmonitored share), wall
    time.
``checkpoints/ppo_<steps>.zip`` and ``checkpoints/latest.zip``
    stable-baselines3's saved model every ``checkpoint_every`` steps; ``--resume``
    continues from ``latest.zip`` (its step count) up to ``steps``.
``train.json``
    The options, the scenarios, the steps done and the wall time.

Needs the ``train`` extra (torch, stable-baselines3): imported only here.
"""

from __future__ import annotations

import csv
import io
import json
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from uavsim.errors import ConfigError
from uavsim.output.atomic import atomic_save_figure, atomic_write_text
from uavsim.planner.learned import save_policy
from uavsim.planner.policy_obs import PolicyObsParams

__all__ = [
    "REPORTED_SEEDS",
    "TUNING_SEEDS",
    "TrainOptions",
    "export_policy",
    "lanes_of",
    "train",
]

#: The seeds the families tables report (never trained on).
REPORTED_SEEDS = range(1, 31)
#: The tuning seeds, the default training set.
TUNING_SEEDS: tuple[int, ...] = tuple(range(1001, 1011))
#: The built-in families trained on by default.
FAMILIES: tuple[str, ...] = ("paper-random", "patrol-wide", "urban")


@dataclass(frozen=True)
class TrainOptions:
    """Options of one training run."""

    #: Agent-steps in total (one step of one agent) [-], ``>= 1``.
    steps: int = 1_000_000
    #: Scenario families (built-in names or family files).
    families: tuple[str, ...] = FAMILIES
    #: Mission seeds drawn from each family (none of 1-30).
    seeds: tuple[int, ...] = TUNING_SEEDS
    #: Missions stepped at once [-] (0: the scenarios' count of team sizes, at least 8).
    lanes: int = 0
    #: Processes stepping the lanes [-] (1: this process).
    workers: int = 1
    #: Ticks per lane and rollout [-] (a rollout has ``n_steps x slots`` agent-steps).
    n_steps: int = 256
    #: Minibatch size of the PPO update [-].
    batch_size: int = 512
    #: Passes over a rollout per update [-].
    n_epochs: int = 5
    #: Adam's step size [-].
    learning_rate: float = 3e-4
    #: Discount per tick [-].
    gamma: float = 0.99
    #: GAE's lambda [-].
    gae_lambda: float = 0.95
    #: Entropy bonus weight [-].
    ent_coef: float = 0.01
    #: Widths of the actor's and critic's hidden layers (``tanh``) [-].
    hidden: tuple[int, ...] = (64, 64)
    #: Seed of the network's initialisation and of PPO's sampling.
    seed: int = 0
    #: Learning cell of the training configuration [m].
    cell_m: float = 10.0
    #: Moves (headings) of the policy [-].
    n_headings: int = 8
    #: Agent-steps between checkpoints [-].
    checkpoint_every: int = 100_000
    #: Threads of torch in this process [-].
    torch_threads: int = 1
    #: The training reward (:class:`uavsim.envs.training.TrainingConfig`): ``"refresh"`` (each
    #: agent's part of the decrease of Chen et al.'s penalty) or ``"unmonitored"`` (the team
    #: penalty itself).
    reward: str = "refresh"
    obs: PolicyObsParams = field(default_factory=PolicyObsParams)

    def __post_init__(self) -> None:
        for name in ("steps", "n_steps", "batch_size", "n_epochs", "workers", "torch_threads"):
            value = getattr(self, name)
            if isinstance(value, bool) or int(value) != value or value < 1:
                raise ConfigError(f"--{name.replace('_', '-')}: must be an integer >= 1")
        if self.lanes < 0:
            raise ConfigError("--lanes: must be >= 0")
        reported = sorted(set(self.seeds) & set(REPORTED_SEEDS))
        if reported:
            raise ConfigError(
                f"--seeds: {reported[0]} is a reported seed (1-30 are the tables'); "
                "train on others, e.g. the tuning seeds 1001-1010"
            )
        if not self.seeds or not self.families:
            raise ConfigError("--seeds and --families: need at least one each")


def scenarios_of(options: TrainOptions) -> list[Any]:
    """Every family drawn with every seed (:func:`uavsim.scenario.generate_family`)."""
    from uavsim.scenario.generate import generate_family

    return [generate_family(f, s) for f in options.families for s in options.seeds]


def lanes_of(scenarios: Sequence[Any], lanes: int) -> list[list[Any]]:
    """Lanes of one team size each: the scenarios grouped by team size, ``lanes`` lanes
    (at least one per group) dealt to the groups in turn, each lane starting its
    group's scenarios at another place (so that lanes of one group fly different
    missions at once)."""
    groups: dict[int, list[Any]] = {}
    for scenario in scenarios:
        groups.setdefault(len(scenario.agents), []).append(scenario)
    sizes = sorted(groups)
    count = max(lanes, len(sizes))
    dealt: list[list[Any]] = []
    for n in range(count):
        group = groups[sizes[n % len(sizes)]]
        turn = n // len(sizes)
        shift = (turn * max(1, len(group) // max(1, math.ceil(count / len(sizes))))) % len(group)
        dealt.append(group[shift:] + group[:shift])
    return dealt


def _vec_env(lanes: Any, n_headings: int, obs_size: int) -> Any:
    """stable-baselines3's ``VecEnv`` over the lanes' agent slots."""
    from gymnasium import spaces
    from stable_baselines3.common.vec_env import VecEnv

    class SlotVecEnv(VecEnv):
        """Every agent of every lane a slot (parameter sharing); the lanes start their
        next episode by themselves, each ended slot reporting its last observation."""

        def __init__(self) -> None:
            super().__init__(
                lanes.n_slots,
                spaces.Box(-1.0, 1.0, (obs_size,), dtype=np.float32),
                spaces.Discrete(n_headings),
            )
            self.lanes = lanes
            self.returns: list[float] = []
            self._actions = np.zeros(lanes.n_slots, dtype=np.intp)

        def reset(self) -> np.ndarray:
            return self.lanes.reset()

        def step_async(self, actions: np.ndarray) -> None:
            self._actions = np.asarray(actions).reshape(-1)

        def step_wait(self) -> Any:
            out = self.lanes.step(self._actions)
            infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
            for slot, last in out.final.items():
                infos[slot] = {"terminal_observation": last, "TimeLimit.truncated": True}
            self.returns.extend(out.returns)
            return out.obs, out.rewards, out.dones, infos

        def close(self) -> None:
            self.lanes.close()

        def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
            return [None] * self.num_envs

        def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
            return None

        def env_method(self, method_name: str, *args: Any, indices: Any = None, **kw: Any):
            return [None] * self.num_envs

        def env_is_wrapped(self, wrapper_class: Any, indices: Any = None) -> list[bool]:
            return [False] * self.num_envs

    return SlotVecEnv()


def export_policy(model: Any) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """The actor of a stable-baselines3 ``MlpPolicy`` PPO model as layers for
    :class:`uavsim.planner.learned.MlpPolicy`: its ``policy_net`` (linear and ``tanh``
    layers) then ``action_net``; weights transposed to ``(inputs, outputs)``.

    Raises
    ------
    ValueError
        A policy of another shape (a feature extractor that is not a flatten, another
        activation).
    """
    import torch

    policy = model.policy
    layers = [m for m in policy.mlp_extractor.policy_net]
    weights, biases = [], []
    for n, layer in enumerate(layers):
        if isinstance(layer, torch.nn.Linear):
            weights.append(layer.weight.detach().cpu().numpy().T.copy())
            biases.append(layer.bias.detach().cpu().numpy().copy())
        elif not isinstance(layer, torch.nn.Tanh):
            raise ValueError(f"policy_net[{n}]: {type(layer).__name__} is not Linear or Tanh")
    head = policy.action_net
    weights.append(head.weight.detach().cpu().numpy().T.copy())
    biases.append(head.bias.detach().cpu().numpy().copy())
    return weights, biases


class _Curve:
    """The learning curve: one row per rollout, written whole after each (atomic)."""

    FIELDS = ("steps", "episodes", "mean_reward_per_tick", "wall_s")

    def __init__(self, folder: Path, rows: list[dict[str, Any]]) -> None:
        self.csv = folder / "learning_curve.csv"
        self.png = folder / "learning_curve.png"
        self.rows = rows

    @classmethod
    def read(cls, folder: Path) -> _Curve:
        path = folder / "learning_curve.csv"
        rows: list[dict[str, Any]] = []
        if path.is_file():
            with open(path, newline="", encoding="utf-8") as handle:
                rows = list(csv.DictReader(handle))
        return cls(folder, rows)

    def add(self, row: dict[str, Any]) -> None:
        self.rows.append(row)
        buffer = io.StringIO()
        writer = csv.DictWriter(buffer, fieldnames=self.FIELDS, lineterminator="\n")
        writer.writeheader()
        writer.writerows(self.rows)
        atomic_write_text(self.csv, buffer.getvalue())

    def figure(self) -> None:
        import matplotlib

        matplotlib.use("Agg")
        from matplotlib.figure import Figure

        points = [
            (float(r["steps"]), float(r["mean_reward_per_tick"]))
            for r in self.rows
            if r["mean_reward_per_tick"] not in ("", "nan")
        ]
        fig = Figure(figsize=(6.0, 3.6))
        ax = fig.add_subplot()
        if points:
            x, y = np.array(points).T
            ax.plot(x, y, color="0.6", lw=0.8, label="per rollout")
            k = max(1, len(y) // 20)
            smooth = np.convolve(y, np.ones(k) / k, mode="valid")
            ax.plot(x[k - 1 :], smooth, color="C0", lw=1.6, label=f"mean of {k}")
            ax.legend(loc="lower right")
        ax.set_xlabel("agent-steps")
        ax.set_ylabel("team reward per tick (- unmonitored share)")
        ax.set_title("uavsim train: learning curve")
        ax.grid(alpha=0.3)
        fig.tight_layout()
        atomic_save_figure(fig, self.png)


def train(
    options: TrainOptions,
    out: str | Path,
    *,
    resume: bool = False,
    progress: bool = True,
    command: str = "",
    log: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Train a policy into the run folder ``out`` (see the module docstring).

    Returns
    -------
    dict
        ``train.json``'s content.

    Raises
    ------
    ConfigError
        The extra missing, a bad option, a folder that holds a run without ``resume``,
        or ``resume`` without a checkpoint.
    """
    try:
        import torch
        from stable_baselines3 import PPO
        from stable_baselines3.common.callbacks import BaseCallback
    except ImportError as exc:
        raise ConfigError(
            f"uavsim train needs the 'train' extra (pip install 'uavsim[train]'): {exc}"
        ) from None
    from uavsim.envs.lane_workers import WorkerLanes
    from uavsim.envs.training import TrainingConfig

    folder = Path(out)
    checkpoints = folder / "checkpoints"
    latest = checkpoints / "latest.zip"
    if resume and not latest.is_file():
        raise ConfigError(f"--resume: {latest} does not exist")
    if not resume and (folder / "train.json").exists():
        raise ConfigError(f"{folder}: holds a training run (give --resume, or another DIR)")
    checkpoints.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(options.torch_threads)
    try:
        config = TrainingConfig(
            cell_m=options.cell_m,
            n_headings=options.n_headings,
            obs=options.obs,
            reward=options.reward,
        )
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    scenarios = scenarios_of(options)
    lanes_spec = lanes_of(scenarios, options.lanes or 8)
    lanes = WorkerLanes(lanes_spec, config, options.workers)  # 1: all in this process
    start = time.perf_counter()
    try:  # the lanes are closed (the workers stopped) however this ends
        venv = _vec_env(lanes, options.n_headings, lanes.obs_size)
        rollout = options.n_steps * venv.num_envs
        batch = min(options.batch_size, rollout)
        if resume:
            model = PPO.load(latest, env=venv, device="cpu")
            curve = _Curve.read(folder)
            done_before = int(model.num_timesteps)
            wall_before = float(curve.rows[-1]["wall_s"]) if curve.rows else 0.0
        else:
            model = PPO(
                "MlpPolicy",
                venv,
                n_steps=options.n_steps,
                batch_size=batch,
                n_epochs=options.n_epochs,
                learning_rate=options.learning_rate,
                gamma=options.gamma,
                gae_lambda=options.gae_lambda,
                ent_coef=options.ent_coef,
                policy_kwargs={
                    "net_arch": {"pi": list(options.hidden), "vf": list(options.hidden)},
                    "activation_fn": torch.nn.Tanh,
                },
                seed=options.seed,
                device="cpu",
                verbose=0,
            )
            curve = _Curve(folder, [])
            done_before, wall_before = 0, 0.0
        remaining = max(0, options.steps - done_before)
        bar = _progress(progress, options.steps, done_before)
        every = options.checkpoint_every

        class Record(BaseCallback):
            def __init__(self) -> None:
                super().__init__()
                self.next_checkpoint = (done_before // every + 1) * every

            def _on_step(self) -> bool:
                if bar is not None:
                    bar.update(venv.num_envs)
                return True

            def _on_rollout_end(self) -> None:
                steps = int(self.model.num_timesteps)
                ticks, venv.returns = venv.returns, []
                per_tick = float(np.mean(ticks)) if ticks else math.nan
                curve.add(
                    {
                        "steps": steps,
                        "episodes": len(ticks),
                        "mean_reward_per_tick": "nan"
                        if math.isnan(per_tick)
                        else f"{per_tick:.5f}",
                        "wall_s": f"{wall_before + time.perf_counter() - start:.1f}",
                    }
                )
                if steps >= self.next_checkpoint:
                    _save(self.model, checkpoints, steps)
                    self.next_checkpoint = (steps // every + 1) * every
                if log is not None and bar is None:
                    ended = (
                        f"reward per tick {per_tick:.4f} over {len(ticks)} episodes"
                        if ticks
                        else "no episode ended in this rollout"
                    )
                    log(f"{steps} steps, {ended}")

        if remaining > 0:
            model.learn(total_timesteps=remaining, callback=Record(), reset_num_timesteps=False)
        if bar is not None:
            bar.close()
    finally:
        lanes.close()
    steps_done = int(model.num_timesteps)
    _save(model, checkpoints, steps_done)
    wall = wall_before + time.perf_counter() - start
    weights, biases = export_policy(model)
    summary = {
        "command": command,
        "steps": steps_done,
        "wall_s": round(wall, 1),
        "options": _jsonable(asdict(options)),
        "scenarios": [f"{s.name} seed {s.seed}" for s in scenarios],
        "slots": venv.num_envs,
        "lanes": len(lanes_spec),
    }
    save_policy(
        folder / "policy.npz",
        weights,
        biases,
        options.obs,
        options.n_headings,
        extra={"training": summary, "cell_m": options.cell_m},
    )
    curve.figure()
    atomic_write_text(folder / "train.json", json.dumps(summary, indent=2) + "\n")
    return summary


def _save(model: Any, checkpoints: Path, steps: int) -> None:
    """``ppo_<steps>.zip`` and ``latest.zip`` (written under temporary names, renamed)."""
    for name in (f"ppo_{steps}.zip", "latest.zip"):
        final = checkpoints / name
        partial = final.with_name(f".{final.stem}.partial.zip")
        model.save(partial)
        partial.replace(final)


def _progress(enabled: bool, total: int, initial: int) -> Any:
    """A tqdm bar on stderr over the agent-steps (``None`` when disabled)."""
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit="step", unit_scale=True, dynamic_ncols=True)


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    return value
