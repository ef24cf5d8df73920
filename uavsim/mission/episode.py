"""One episode of a mission: the simulated world it flies in and what it has recorded so far.

:func:`start_episode` builds the PyBullet side of a mission from its scenario (world,
fleet, target and occluder bodies, the raycast sensor), the pre-programmed routes and
the metrics tracker; :class:`Episode` holds them with the records of the ticks flown.
The random streams come from the scenario's seed through
:class:`numpy.random.SeedSequence` children, in a fixed order (sensor noise, wind gusts,
the planner's generator), so the same scenario and seed give identical runs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from uavsim.mission.metrics import MetricsTracker
from uavsim.models.quadrotor import VEHICLES
from uavsim.models.sensor import ScoreWindow
from uavsim.models.targets import TargetField
from uavsim.output.record import FieldSnapshot, TickRecord
from uavsim.output.snapshots import SnapshotRecorder
from uavsim.planner.protocol import PlannerView
from uavsim.planner.routing import PreprogrammedRoutes, RouteStep
from uavsim.sim.protocols import Fleet, Sensor, TargetBodies, World

if TYPE_CHECKING:  # (a plain import once the scenario layer stops importing the mission)
    from uavsim.scenario.spec import Scenario

__all__ = ["REPLAY_FRAMES", "Episode", "Sensed", "Streams", "start_episode"]

#: Frames a mission keeps for its replay (one every ``ceil(n_ticks / 300)`` ticks: every
#: tick of ``paper-swarm``, every 9th of ``paper``, 1.8 s).
REPLAY_FRAMES = 300


@dataclass(frozen=True)
class Streams:
    """The mission's random generators, one per consumer."""

    #: Sensor noise.
    sensor: np.random.Generator
    #: Wind gusts.
    wind: np.random.Generator
    #: The planner's own randomness.
    planner: np.random.Generator

    @classmethod
    def from_seed(cls, seed: int) -> Streams:
        """The three children of ``SeedSequence(seed)``.

        ``spawn(3)[:2]`` equals ``spawn(2)``: adding the planner's stream kept older runs
        identical.
        """
        sensor, wind, planner = np.random.SeedSequence(seed).spawn(3)
        return cls(
            np.random.default_rng(sensor),
            np.random.default_rng(wind),
            np.random.default_rng(planner),
        )


@dataclass
class Sensed:
    """Steps 1-3 of a tick (targets, sense, fuse), waiting for the rest of the tick."""

    #: Tick index, from 0.
    tick: int
    #: Time of the observation (the tick's start) [s].
    t_tick: float
    #: Body positions at the observation [m]; an array, shape ``(n_agents, 3)``.
    positions: np.ndarray
    #: Every agent's observation.
    scores: list[ScoreWindow]
    #: Every camera's height above the ground [m].
    heights: list[float]
    #: Targets some agent detected; an array of bool, shape ``(n_targets,)``.
    detected: np.ndarray
    #: True target positions (NaN once removed) [m]; an array, shape ``(n_targets, 2)``.
    targets_xy: np.ndarray
    #: What the planner gets.
    view: PlannerView
    #: The pre-programmed routes' decision for this tick.
    route: RouteStep


@dataclass
class Episode:
    """The simulated side of one episode and its records (built by :func:`start_episode`).

    Attributes
    ----------
    world, fleet, sensor, bodies
        The physics world, the team's vehicles, the camera, the targets' bodies.
    records, snapshots
        Every tick's record; the map's fields every ``output.snapshot_every_s``.
    max_alt_error, max_tilt : float
        Worst altitude error [m] and tilt [rad] of the agents still flying.
    """

    world: World
    fleet: Fleet
    #: The targets' truth (closed-form motion).
    targets: TargetField
    bodies: TargetBodies
    #: Body ids of the occluders (what may hide cells from the camera).
    occluder_ids: tuple[int, ...]
    sensor: Sensor
    #: The running surveillance metrics.
    tracker: MetricsTracker
    #: Waypoints the agents fly before the planner takes over.
    routes: PreprogrammedRoutes
    #: The waypoint each agent flies now [m]; an array, shape ``(n_agents, 2)``.
    current_wp: np.ndarray
    records: list[TickRecord] = field(default_factory=list)
    snapshots: list[FieldSnapshot] = field(default_factory=list)
    #: Per target, the ticks at which it was detected.
    detections: list[int] = field(default_factory=list)
    max_alt_error: float = 0.0
    max_tilt: float = 0.0
    #: Time of the next field snapshot [s] (inf: none).
    next_snapshot: float = math.inf
    #: Wall-clock time spent in the mission's own calls [s].
    wall_s: float = 0.0
    #: The last footprint of each agent: nadir x, y and radius [m]; an array, shape
    #: ``(n_agents, 3)``.
    footprints: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    #: The replay's record, when asked for.
    recorder: SnapshotRecorder | None = None
    #: The next tick's first half, when :meth:`uavsim.mission.Mission.sense` ran it.
    sensed: Sensed | None = None


def start_episode(
    scenario: Scenario,
    streams: Streams,
    *,
    dynamics: str,
    gui: bool,
    record: bool,
    keep_snapshots: bool,
) -> Episode:
    """Build the world of one episode of ``scenario``.

    Parameters
    ----------
    scenario : Scenario
        The validated scenario.
    streams : Streams
        The episode's sensor and wind generators are taken from here.
    dynamics : str
        A name of :data:`uavsim.sim.registry.DYNAMICS`.
    gui : bool
        Open the PyBullet GUI.
    record : bool
        Keep the downsampled record for the replay.
    keep_snapshots : bool
        Keep the map's fields every ``output.snapshot_every_s``.
    """
    # imported here: the PyBullet layer loads only when a mission flies
    from uavsim.sim.camera import RaycastSensor
    from uavsim.sim.fleet import VehicleSpec
    from uavsim.sim.registry import DYNAMICS
    from uavsim.sim.scene import create_occluders, create_target_bodies
    from uavsim.sim.world import World as PyBulletWorld

    grid = scenario.grid
    timing = scenario.timing
    routes = PreprogrammedRoutes(
        grid, [list(a.waypoints) for a in scenario.agents], scenario.planner.arrival_radius_m
    )
    tracker = MetricsTracker(grid, len(scenario.targets), timing.planner_dt_s, scenario.metrics)
    world = PyBulletWorld(grid.width_m, grid.height_m, physics_hz=timing.physics_hz, gui=gui)
    try:
        specs = [
            VehicleSpec(
                VEHICLES[agent.vehicle],
                (agent.start_xy[0], agent.start_xy[1], agent.altitude_m),
                agent.controller,
                options=scenario.controller_options(agent),
            )
            for agent in scenario.agents
        ]
        altitudes = [a.altitude_m for a in scenario.agents]
        fleet = DYNAMICS[dynamics](
            world,
            specs,
            control_hz=timing.control_hz,
            wind=scenario.wind.wind_model(float(np.mean(altitudes))),
            rng=streams.wind,
            batteries=scenario.battery.params,
            on_depleted=scenario.battery.on_empty,
            landing_speed=scenario.battery.landing_speed_m_s,
        )
        targets = TargetField(scenario.targets, grid.width_m, grid.height_m)
        bodies = create_target_bodies(world.client, scenario.targets, targets.positions)
        occluders = create_occluders(world.client, scenario.occluders)
        sensor = RaycastSensor(
            scenario.sensor.params,
            streams.sensor,
            lattice_m=scenario.sensor.occlusion_lattice_m,
            gimbal_stabilised=scenario.sensor.gimbal_stabilised,
        )
    except BaseException:
        world.close()
        raise
    recorder = None
    if record:
        recorder = SnapshotRecorder(
            grid.shape,
            (grid.width_m, grid.height_m),
            # about REPLAY_FRAMES frames spread over the whole mission from the start,
            # rather than every tick thinned later: a frame costs ~0.5 ms
            every_ticks=max(1, math.ceil(timing.n_ticks / REPLAY_FRAMES)),
            occluders=[o.rect_xy for o in scenario.occluders],
            agent_names=tuple(a.name for a in scenario.agents),
        )
    every = scenario.output.snapshot_every_s
    return Episode(
        world=world,
        fleet=fleet,
        targets=targets,
        bodies=bodies,
        occluder_ids=tuple(occluders.body_ids),
        sensor=sensor,
        tracker=tracker,
        routes=routes,
        current_wp=np.array([a.start_xy for a in scenario.agents], dtype=float),
        detections=[0] * len(scenario.targets),
        next_snapshot=every if (keep_snapshots and every) else math.inf,
        recorder=recorder,
    )
