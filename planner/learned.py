"""The ``learned`` planner: a patrol policy trained with ``uavsim train``, flown in numpy.

Each tick every agent's observation is built by
:class:`uavsim.planner.policy_obs.PolicyObservation` from the evidence map's
``last_seen`` (the staleness of each cell), the occluders the scene declares and the
team's positions, exactly as the training environment
(:mod:`uavsim.envs.training`) builds it; the policy (a multilayer perceptron, the
actor of stable-baselines3's ``MlpPolicy``: ``tanh`` hidden layers, then the logits
of the moves) chooses the move of highest logit (the deterministic policy), and the
waypoint is the agent's position plus that move: one of the ``efe`` planner's
``n_headings`` headings (:meth:`uavsim.planner.efe.EfePlanner.policies`) at the agent's
full waypoint step. Observations do not depend on the map's size or the team's, so one
policy flies any scenario.

The policy file (``planner.options.policy``; ``"shipped"``: the policy in the package,
``policies/patrol.npz``, trained by ``uavsim train``, see the README) is a ``.npz``
written by :func:`save_policy`: the arrays ``w0, b0, w1, b1, ...`` of the layers
(``w`` of shape ``(inputs, outputs)``) and ``meta``, a JSON text naming the format
(:data:`FORMAT`), the observation's sizes (:class:`PolicyObsParams`), ``n_headings``,
the layer count, and how it was trained. A file that is not such a policy, or whose
layers do not fit its observation, is a :class:`ValueError` naming the file (the
command turns it into one line and exit status 2).

Pure numpy: neither torch nor stable-baselines3 is imported.
"""

from __future__ import annotations

import json
import zipfile
from dataclasses import asdict, dataclass, fields
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from uavsim.models.grid import Grid
from uavsim.models.options import take_options
from uavsim.planner.efe import EfePlanner
from uavsim.planner.policy_obs import PolicyObservation, PolicyObsParams, monitorable_mask
from uavsim.planner.protocol import PlannerView

__all__ = [
    "FORMAT",
    "SHIPPED",
    "LearnedOptions",
    "LearnedPlanner",
    "MlpPolicy",
    "load_policy",
    "policy_path",
    "save_policy",
]

#: The ``format`` of a policy file's ``meta``.
FORMAT = "uavsim-policy-1"
#: The value of ``planner.options.policy`` that names the shipped policy.
SHIPPED = "shipped"


@dataclass(frozen=True)
class LearnedOptions:
    """Options of the ``learned`` planner."""

    #: Path of a policy file (``.npz``), or ``"shipped"``: the package's own.
    policy: str = SHIPPED


def policy_path(policy: str) -> Path:
    """The file a ``planner.options.policy`` value names."""
    if policy == SHIPPED:
        return Path(str(resources.files("uavsim.planner").joinpath("policies", "patrol.npz")))
    return Path(policy).expanduser()


class MlpPolicy:
    """A multilayer perceptron: ``tanh`` after every layer but the last.

    Parameters
    ----------
    weights : sequence of ndarray
        Layer ``l``'s weights, shape ``(n_l, n_{l+1})``.
    biases : sequence of ndarray
        Its biases, shape ``(n_{l+1},)``.
    """

    def __init__(self, weights: list[np.ndarray], biases: list[np.ndarray]) -> None:
        self.weights = [np.asarray(w, dtype=np.float64) for w in weights]
        self.biases = [np.asarray(b, dtype=np.float64) for b in biases]

    @property
    def n_inputs(self) -> int:
        """Observation size."""
        return int(self.weights[0].shape[0])

    @property
    def n_actions(self) -> int:
        """Logits out."""
        return int(self.weights[-1].shape[1])

    def logits(self, obs: np.ndarray) -> np.ndarray:
        """The action logits, shape ``(..., n_actions)``, of observations ``(..., n_inputs)``."""
        h = np.asarray(obs, dtype=np.float64)
        last = len(self.weights) - 1
        for layer, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            h = h @ w + b
            if layer < last:
                h = np.tanh(h)
        return h

    def act(self, obs: np.ndarray) -> np.ndarray:
        """The deterministic action (the highest logit; the first on ties), shape ``(...)``."""
        return np.argmax(self.logits(obs), axis=-1)


@dataclass(frozen=True)
class LoadedPolicy:
    """A policy file's content."""

    #: The file it was read from.
    path: Path
    #: The network's weights, ready for numpy inference.
    network: MlpPolicy
    #: The sizes of the observation the network was trained on.
    obs: PolicyObsParams
    #: How many headings the action chooses from.
    n_headings: int
    #: The whole ``meta`` record (training command, steps, ...).
    meta: dict[str, Any]


def save_policy(
    path: str | Path,
    weights: list[np.ndarray],
    biases: list[np.ndarray],
    obs: PolicyObsParams,
    n_headings: int,
    extra: dict[str, Any] | None = None,
) -> Path:
    """Write a policy file (see the module docstring); returns its path.

    The file is written whole under a temporary name, then renamed.
    """
    path = Path(path)
    meta = {
        "format": FORMAT,
        "obs": asdict(obs),
        "n_headings": int(n_headings),
        "layers": len(weights),
        **(extra or {}),
    }
    arrays: dict[str, np.ndarray] = {"meta": np.array(json.dumps(meta, sort_keys=True))}
    for n, (w, b) in enumerate(zip(weights, biases, strict=True)):
        arrays[f"w{n}"] = np.asarray(w, dtype=np.float32)
        arrays[f"b{n}"] = np.asarray(b, dtype=np.float32)
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(f".{path.name}.partial")
    with open(partial, "wb") as handle:
        # numpy's stub matches **arrays against allow_pickle: bool too (the keys here are
        # meta, w0, b0, ...)
        np.savez_compressed(handle, **arrays)  # type: ignore[arg-type]
    partial.replace(path)
    return path


def load_policy(policy: str | Path) -> LoadedPolicy:
    """Read and check a policy file (``"shipped"``: the package's).

    Raises
    ------
    ValueError
        ``"<file>: <what is wrong>"``: missing, not an ``.npz``, not a uavsim policy,
        or layers that do not chain or do not fit the observation and the moves.
    """
    path = policy_path(policy) if isinstance(policy, str) else Path(policy)
    if path.is_file() and not zipfile.is_zipfile(path):
        # np.load reads any other file as .npy or pickle and says so, misleadingly
        raise ValueError(f"{path}: not a policy file (.npz): not a zip archive")
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {name: data[name] for name in data.files}
    except FileNotFoundError:
        raise ValueError(f"{path}: no such policy file") from None
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise ValueError(f"{path}: not a policy file (.npz): {_one_line(exc)}") from None
    try:
        meta = json.loads(str(arrays["meta"]))
        if meta.get("format") != FORMAT:
            raise ValueError(f"format {meta.get('format')!r}, expected {FORMAT!r}")
        known = {f.name for f in fields(PolicyObsParams)}
        obs = PolicyObsParams(**{k: v for k, v in meta["obs"].items() if k in known})
        n_headings = int(meta["n_headings"])
        layers = int(meta["layers"])
        weights = [arrays[f"w{n}"] for n in range(layers)]
        biases = [arrays[f"b{n}"] for n in range(layers)]
    except KeyError as exc:
        raise ValueError(f"{path}: not a uavsim policy: missing {exc}") from None
    except (ValueError, TypeError, AttributeError) as exc:
        raise ValueError(f"{path}: not a uavsim policy: {_one_line(exc)}") from None
    network = MlpPolicy(weights, biases)
    size = PolicyObservation.size_for(obs)
    inputs = size
    for n, (w, b) in enumerate(zip(network.weights, network.biases, strict=True)):
        if w.ndim != 2 or w.shape[0] != inputs or b.shape != (w.shape[1],):
            raise ValueError(
                f"{path}: layer {n} has weights {w.shape} and biases {b.shape}, "
                f"expected ({inputs}, m) and (m,)"
            )
        if not (np.all(np.isfinite(w)) and np.all(np.isfinite(b))):
            raise ValueError(f"{path}: layer {n} holds values that are not finite")
        inputs = w.shape[1]
    if network.n_actions != n_headings:
        raise ValueError(f"{path}: {network.n_actions} action logits for {n_headings} headings")
    return LoadedPolicy(path, network, obs, n_headings, meta)


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__


class LearnedPlanner:
    """Flies a trained policy (see the module docstring).

    Parameters
    ----------
    options : LearnedOptions, optional
        The validated options (``policy``: a policy file, or ``"shipped"``), or their
        fields as keywords.

    Raises
    ------
    ValueError
        A policy file that cannot be read or does not fit (naming the file).
    """

    Options = LearnedOptions
    name = "learned"

    def __init__(self, options: LearnedOptions | None = None, **fields: Any) -> None:
        self.options = take_options(LearnedOptions, options, fields)
        self.policy = load_policy(self.options.policy)
        self._moves = EfePlanner(
            n_headings=self.policy.n_headings, step_fractions=(1.0,)
        ).policies(1.0)
        self._builder: PolicyObservation | None = None
        self._key: tuple[Grid, tuple[Any, ...]] | None = None
        self._previous: np.ndarray | None = None
        self._radii = np.zeros(0)

    def reset(self, grid: Grid, n_agents: int, rng: np.random.Generator) -> None:
        """A new mission (the policy is deterministic: ``rng`` is not used)."""
        self._builder, self._key, self._previous = None, None, None
        self._radii = np.zeros(n_agents)

    def _observation_builder(self, view: PlannerView) -> PolicyObservation:
        key = (view.grid, tuple(view.occluders))
        if self._builder is None or self._key != key:
            mask = monitorable_mask(view.grid, view.occluders)
            self._builder = PolicyObservation(view.grid, mask, self.policy.obs)
            self._key = key
        return self._builder

    def observations(self, view: PlannerView) -> np.ndarray:
        """Every agent's observation at this tick, shape (n_agents, size), float32.

        Velocities are the change of position since the last call over the planner
        period (zero at the first tick), as in training; an agent's footprint radius is
        that of its last look that saw the ground.
        """
        builder = self._observation_builder(view)
        builder.set_seen(view.map.last_seen, view.map.tick, view.dt_s)
        positions = view.positions()
        previous = self._previous if self._previous is not None else positions
        moved = (positions - previous) / view.dt_s
        self._previous = positions
        if len(self._radii) != view.n_agents:
            self._radii = np.zeros(view.n_agents)
        # a blind look (radius 0) keeps the window of the agent's last look
        seen = np.array([a.radius_m for a in view.agents])
        self._radii = np.where(seen > 0, seen, self._radii)
        return np.stack(
            [
                builder.build(k, positions, moved, float(self._radii[k]))
                for k in range(view.n_agents)
            ]
        )

    def plan(self, view: PlannerView) -> np.ndarray:
        """Every agent's waypoint [m], shape (n_agents, 2): its position plus the move
        the policy chooses, times its waypoint step."""
        actions = self.policy.network.act(self.observations(view))
        steps = np.array([a.step_m for a in view.agents])
        return view.positions() + self._moves[actions] * steps[:, None]
