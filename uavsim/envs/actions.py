"""What a learning agent does: its next waypoint, as a move from where it is.

Two action models, chosen by name (:data:`ACTIONS`):

``"discrete"``
    ``Discrete(P)``: the candidate moves of the ``efe`` planner
    (:meth:`uavsim.planner.efe.EfePlanner.policies`): ``K`` headings (default 16, east first,
    counter-clockwise) at each of the step fractions (default 1, 1/2, 1/4 of the
    waypoint step), then hovering (fraction 0); ``P = 3 K + 1 = 49`` by default. The
    options are the scenario's ``[planner.options]`` when its planner is ``efe``, else
    :class:`uavsim.planner.efe.EfeOptions`' defaults (or ``efe_options=``).
``"continuous"``
    ``Box(-1, 1, (2,))``: the waypoint displacement ``(dx, dy)`` in units of the
    waypoint step (each component up to one step, so a diagonal reaches ``sqrt 2``
    steps); values outside ``[-1, 1]`` are clipped.

The waypoint is the agent's position at the tick's observation plus the move; the
mission then clips it to the map and deconflicts it like any planner's. While the agent
flies its pre-programmed route, the route's waypoint replaces the action (the
observation's ``planned`` flag says so); with ``planner.tick_policy = "on_arrival"`` the
mission keeps each waypoint until the agent reaches it, so an action takes effect only
then.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np
from gymnasium import spaces

from uavsim.models.registry import Registry
from uavsim.planner.efe import EfeOptions, EfePlanner

__all__ = ["ACTIONS", "ActionModel", "ContinuousMoves", "DiscreteMoves"]


class ActionModel(Protocol):
    """Turns an action into a waypoint."""

    #: The action space of one agent.
    space: spaces.Space[Any]

    def waypoint(self, action: Any, position_xy: np.ndarray, step_m: float) -> np.ndarray:
        """The waypoint [m], shape (2,), of ``action`` for an agent at ``position_xy``
        whose waypoint step is ``step_m`` [m].

        Raises
        ------
        ValueError
            An action that is not in :attr:`space` (naming ``action``).
        """
        ...


class DiscreteMoves:
    """The ``efe`` planner's candidate moves as ``Discrete(P)`` (see the module docstring).

    Parameters
    ----------
    efe_options : EfeOptions
        Headings and step fractions.
    """

    def __init__(self, efe_options: EfeOptions) -> None:
        self._planner = EfePlanner(
            n_headings=efe_options.n_headings, step_fractions=efe_options.step_fractions
        )
        self._unit = self._planner.policies(1.0)
        self.space: spaces.Discrete = spaces.Discrete(len(self._unit))
        self._cache: dict[float, np.ndarray] = {}

    def moves(self, step_m: float) -> np.ndarray:
        """Every action's displacement [m], shape (P, 2) (``EfePlanner.policies``)."""
        moves = self._cache.get(step_m)
        if moves is None:
            moves = self._planner.policies(step_m)
            moves.flags.writeable = False
            self._cache[step_m] = moves
        return moves

    def waypoint(self, action: Any, position_xy: np.ndarray, step_m: float) -> np.ndarray:
        """``position + moves(step)[action]`` [m] (the ``efe`` planner's arithmetic)."""
        try:
            index = int(action)
        except (TypeError, ValueError):
            raise ValueError(f"action: must be an integer, got {action!r}") from None
        if index != action or not 0 <= index < self.space.n:
            raise ValueError(f"action: must be an integer in [0, {self.space.n}), got {action!r}")
        return position_xy + self.moves(step_m)[index]


class ContinuousMoves:
    """A displacement in ``Box(-1, 1, (2,))`` times the waypoint step."""

    def __init__(self, efe_options: EfeOptions | None = None) -> None:
        self.space: spaces.Box = spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)

    def waypoint(self, action: Any, position_xy: np.ndarray, step_m: float) -> np.ndarray:
        """``position + clip(action, -1, 1) step`` [m]."""
        try:
            move = np.asarray(action, dtype=float).reshape(2)
        except (TypeError, ValueError):
            raise ValueError(f"action: must be two numbers, got {action!r}") from None
        if not np.all(np.isfinite(move)):
            raise ValueError(f"action: must be finite, got {action!r}")
        return position_xy + np.clip(move, -1.0, 1.0) * step_m


#: Action models by name; each is built as ``cls(efe_options)``.
ACTIONS: Registry[type] = Registry("action")
for _name, _cls, _summary in (
    (
        "discrete",
        DiscreteMoves,
        "the efe planner's candidate moves (headings x step fractions, and hover)",
    ),
    ("continuous", ContinuousMoves, "a waypoint displacement in Box(-1, 1, (2,)) times the step"),
):
    ACTIONS.register(_name, _cls, summary=_summary, source="built-in")
