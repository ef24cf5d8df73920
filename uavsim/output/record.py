"""The record of a run as the run folder writes it: ticks, map snapshots, the whole result.

The mission (:mod:`uavsim.mission`) produces these; the writers of this package
(:mod:`uavsim.output.run_folder`, the figures, the replay) read them, and name the
result they write only by the :class:`RunRecord` protocol, which
:class:`uavsim.mission.result.MissionResult` implements. So the output layer never
imports the mission.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

if TYPE_CHECKING:  # (a plain import once the scenario layer stops importing the mission)
    from uavsim.scenario.spec import Scenario

__all__ = ["FieldSnapshot", "RunRecord", "TickArrays", "TickRecord"]


@dataclass(frozen=True)
class TickRecord:
    """What one planner tick leaves (one row of ``ticks.csv``)."""

    #: Tick index, from 0.
    tick: int
    #: End time of the tick [s].
    t_s: float
    #: Body positions after the tick's physics [m]; an array, shape ``(n_agents, 3)``.
    positions: np.ndarray
    #: Body velocities [m/s]; an array, shape ``(n_agents, 3)``.
    velocities: np.ndarray
    #: Roll, pitch, yaw [rad]; an array, shape ``(n_agents, 3)``.
    rpy: np.ndarray
    #: The waypoint flown during the tick [m]; an array, shape ``(n_agents, 2)``.
    waypoints: np.ndarray
    #: ``argmin F`` in each agent's footprint [m] (NaN when none); an array, shape
    #: ``(n_agents, 2)``.
    argmin_xy: np.ndarray
    #: ``F`` there [nats] (``inf`` when none); an array, shape ``(n_agents,)``.
    argmin_f: np.ndarray
    #: True target positions at the tick's start [m] (NaN once removed); an array, shape
    #: ``(n_targets, 2)``.
    targets_xy: np.ndarray
    #: Targets some agent detected at the tick's start; an array of bool, shape ``(n_targets,)``.
    detected: np.ndarray
    #: Electrical energy each agent has drawn since the start [Wh]; an array, shape
    #: ``(n_agents,)``.
    energy_wh: np.ndarray


# The fields of TickRecord, stacked over the ticks: the row and the columns it makes.
@dataclass(frozen=True)
class TickArrays:
    """Every tick of a mission as arrays (the fields of :class:`TickRecord`, stacked).

    Attributes
    ----------
    t_s : ndarray, shape (T,)
    positions, velocities, rpy : ndarray, shape (T, n_agents, 3)
    waypoints, argmin_xy : ndarray, shape (T, n_agents, 2)
    argmin_f : ndarray, shape (T, n_agents)
    targets_xy : ndarray, shape (T, n_targets, 2)
    detected : ndarray of bool, shape (T, n_targets)
    energy_wh : ndarray, shape (T, n_agents)
    """

    t_s: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    rpy: np.ndarray
    waypoints: np.ndarray
    argmin_xy: np.ndarray
    argmin_f: np.ndarray
    targets_xy: np.ndarray
    detected: np.ndarray
    energy_wh: np.ndarray

    @classmethod
    def stack(cls, records: list[TickRecord], n_agents: int, n_targets: int) -> TickArrays:
        """The arrays of ``records`` (empty arrays of the right shapes for none)."""

        def cat(name: str, shape: tuple[int, ...], dtype: type = float) -> np.ndarray:
            if not records:
                return np.zeros((0, *shape), dtype=dtype)
            return np.stack([getattr(r, name) for r in records]).astype(dtype, copy=False)

        return cls(
            t_s=np.array([r.t_s for r in records], dtype=float),
            positions=cat("positions", (n_agents, 3)),
            velocities=cat("velocities", (n_agents, 3)),
            rpy=cat("rpy", (n_agents, 3)),
            waypoints=cat("waypoints", (n_agents, 2)),
            argmin_xy=cat("argmin_xy", (n_agents, 2)),
            argmin_f=cat("argmin_f", (n_agents,)),
            targets_xy=cat("targets_xy", (n_targets, 2)),
            detected=cat("detected", (n_targets,), bool),
            energy_wh=cat("energy_wh", (n_agents,)),
        )

    def __len__(self) -> int:
        return len(self.t_s)


@dataclass(frozen=True)
class FieldSnapshot:
    """The map's fields and the tracks at one moment, for the paper's figures."""

    #: Mission time [s].
    t_s: float
    #: ``m_t``, ``posterior``, ``kl``, ``surprisal``, ``free_energy``, ``observed``; each an array,
    #: shape ``(rows, cols)``.
    fields: dict[str, np.ndarray]
    #: Ticks recorded up to then (the tracks are the first ``ticks`` rows).
    ticks: int
    #: The last ``argmin F`` of each agent [m]; an array, shape ``(n_agents, 2)``.
    argmin_xy: np.ndarray
    #: The last footprint of each agent: nadir ``x, y`` and radius [m] (radius 0 when it saw
    #: nothing); an array, shape ``(n_agents, 3)``.
    footprints: np.ndarray


class RunRecord(Protocol):
    """What a run leaves for its folder (:func:`uavsim.output.run_folder.write_run`).

    Attributes
    ----------
    scenario : Scenario
        The scenario flown (seed included).
    metrics : dict
        The content of ``metrics.json``.
    ticks : TickArrays
        Every tick's record.
    agent_names : tuple of str
        Agent names, in order (the columns of ``ticks.csv``).
    final : FieldSnapshot
        The map at the end.
    snapshots : tuple of FieldSnapshot
        The map every ``output.snapshot_every_s``, if asked for.
    progress : tuple of ndarray
        Time, coverage, mean idleness and targets detected over time.
    replay : SnapshotRecorder or None
        The downsampled record for ``uavsim replay``.
    """

    @property
    def scenario(self) -> Scenario: ...

    @property
    def metrics(self) -> dict[str, Any]: ...

    @property
    def ticks(self) -> TickArrays: ...

    @property
    def agent_names(self) -> tuple[str, ...]: ...

    @property
    def final(self) -> FieldSnapshot: ...

    @property
    def snapshots(self) -> tuple[FieldSnapshot, ...]: ...

    @property
    def progress(self) -> tuple[np.ndarray, ...]: ...

    @property
    def replay(self) -> Any: ...
