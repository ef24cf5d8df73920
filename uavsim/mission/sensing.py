"""Step 2 of a tick: every agent's camera raycast and turned into score arrays.

For each agent, :meth:`uavsim.sim.protocols.Sensor.observe` from its flown body position
and attitude, then :func:`uavsim.models.sensor.observation_scores` on the reading. An
agent whose flight has ended (battery), or that is off the map or below the ground,
sees nothing (:func:`blind`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uavsim.mission.episode import Episode
from uavsim.models.grid import Grid, Window
from uavsim.models.sensor import ScoreWindow, SensorParams, observation_scores

__all__ = ["TeamReading", "blind", "sense_team"]


@dataclass(frozen=True)
class TeamReading:
    """What the team saw at one instant."""

    #: Every agent's observation, in agent order.
    scores: list[ScoreWindow]
    #: Every camera's height above the ground [m].
    heights: list[float]
    #: Targets some agent detected; an array of bool, shape ``(n_targets,)``.
    detected: np.ndarray


def blind(position_xy: np.ndarray) -> ScoreWindow:
    """An empty observation (no cell observed), for a vehicle off the map or crashed."""
    empty = np.zeros((0, 0))
    return ScoreWindow(
        window=Window(0, 0, 0, 0),
        s_t=empty,
        s_f=empty.copy(),
        observed=np.zeros((0, 0), dtype=bool),
        footprint=np.zeros((0, 0), dtype=bool),
        nadir_xy=np.asarray(position_xy, dtype=float).copy(),
        radius_m=0.0,
    )


def sense_team(
    episode: Episode,
    grid: Grid,
    params: SensorParams,
    positions: np.ndarray,
    quats: np.ndarray,
    n_targets: int,
) -> TeamReading:
    """Every agent's observation of this instant.

    Parameters
    ----------
    episode : Episode
        The world, sensor, target bodies and occluders of the episode.
    grid : Grid
        The map.
    params : SensorParams
        The sensor model (footprint, image quality, scores).
    positions : ndarray, shape (n_agents, 3)
        Body positions [m] (the cameras sit at the bodies' origins).
    quats : ndarray, shape (n_agents, 4)
        Body attitudes, (x, y, z, w).
    n_targets : int
        Targets of the scenario (the length of ``detected``).
    """
    live = episode.bodies.live()
    scores: list[ScoreWindow] = []
    heights: list[float] = []
    detected = np.zeros(n_targets, dtype=bool)
    client = episode.world.client
    ended = episode.fleet.depleted()
    for k in range(len(positions)):
        if ended[k]:  # its flight has ended (battery): it sees nothing
            scores.append(blind(positions[k][:2]))
            heights.append(float(positions[k][2]))
            continue
        reading = episode.sensor.observe(
            client, positions[k], live, episode.occluder_ids, grid, attitude_quat=quats[k]
        )
        if reading.altitude_m > 0 and grid.contains(reading.nadir_xy):
            sw = observation_scores(
                grid,
                params,
                reading.nadir_xy,
                reading.altitude_m,
                reading.estimates_xy,
                reading.visible,
            )
        elif grid.contains(positions[k][:2]) and positions[k][2] > 0:
            sw = observation_scores(grid, params, positions[k][:2], 1.0)
        else:  # off the map or below the ground (a lost vehicle): sees nothing
            sw = blind(positions[k][:2])
        for det in reading.detections:
            if det.target_index >= 0:
                detected[det.target_index] = True
        scores.append(sw)
        heights.append(float(reading.altitude_m))
    return TeamReading(scores, heights, detected)
