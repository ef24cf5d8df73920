"""The tables of a scenario file: one frozen dataclass per table, a unit on every field.

Each ``[TABLE]`` of a scenario file is one of these dataclasses (``[[agents]]`` one
:class:`AgentSpec` per entry; ``[[targets]]`` and ``[[occluders]]`` are
:class:`uavsim.models.targets.TargetSpec` and :class:`uavsim.models.scene.OccluderSpec`).
They hold plain, validated values: :mod:`uavsim.scenario.read` checks a document's
values against them, :class:`uavsim.scenario.spec.Scenario` holds one of each.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from uavsim.models.battery import BatteryParams
from uavsim.models.grid import Grid
from uavsim.models.options import check_bounds, check_choice
from uavsim.models.sensor import SensorParams
from uavsim.models.wind import WindModel, dryden_low_altitude
from uavsim.planner.ergodic_metric import DEFAULT_MODES

__all__ = [
    "FIGURE_FORMATS",
    "ON_BATTERY_EMPTY",
    "RATIO_TOL",
    "TICK_POLICIES",
    "AgentSpec",
    "BatterySpec",
    "MapSpec",
    "MetricsParams",
    "OutputSpec",
    "PlannerSpec",
    "SensorSpec",
    "TimingSpec",
    "WindSpec",
]

#: ``battery.on_empty`` values.
ON_BATTERY_EMPTY: tuple[str, ...] = ("land", "lost")
#: ``output.formats`` values.
FIGURE_FORMATS: tuple[str, ...] = ("png", "pdf", "svg")
#: ``planner.tick_policy`` values.
TICK_POLICIES: tuple[str, ...] = ("every_tick", "on_arrival")
# Rates are compared as ratios of floats; 1e-9 absorbs the round-off of e.g. 240 / 0.2.
RATIO_TOL = 1e-9


@dataclass(frozen=True)
class MapSpec:
    """The reconnaissance area.

    Attributes
    ----------
    width_m, height_m : float
        Extent along x (east) and y (north) [m], ``> 0``; whole multiples of ``cell_m``.
    """

    width_m: float
    height_m: float
    #: Cell edge length [m], ``> 0``.
    cell_m: float = 1.0
    #: Neighbourhood of the evidence-map diffusion, ``"square"`` or ``"hex"``.
    topology: str = "square"

    @property
    def grid(self) -> Grid:
        """The :class:`uavsim.models.grid.Grid` of this map."""
        return Grid(
            rows=round(self.height_m / self.cell_m),
            cols=round(self.width_m / self.cell_m),
            cell_m=self.cell_m,
        )


@dataclass(frozen=True)
class TimingSpec:
    """Mission length and loop rates."""

    #: Simulated mission time [s], ``> 0``.
    duration_s: float
    #: Planner ticks per second [Hz], ``> 0`` (the paper: 5).
    planner_hz: float
    #: Physics steps per second [Hz]; a whole multiple of ``planner_hz`` and ``control_hz``.
    physics_hz: int = 240
    #: Controller updates per second [Hz]; divides ``physics_hz``.
    control_hz: int = 240

    @property
    def n_ticks(self) -> int:
        """Number of planner ticks in the mission (``duration * planner_hz``, rounded down)."""
        return math.floor(self.duration_s * self.planner_hz + RATIO_TOL)

    @property
    def planner_dt_s(self) -> float:
        """Planner period [s]."""
        return 1.0 / self.planner_hz

    @property
    def physics_steps_per_tick(self) -> int:
        """Physics steps per planner tick."""
        return round(self.physics_hz / self.planner_hz)


@dataclass(frozen=True)
class AgentSpec:
    """One UAV."""

    #: Unique name (letters, digits, ``_``, ``-``); used in output column names.
    name: str
    #: Start position [m], inside the map; the agent starts hovering there at its altitude.
    start_xy: tuple[float, float]
    #: Flight altitude above the ground [m], ``> 0``; held for the whole mission.
    altitude_m: float
    #: Vehicle preset, a name of :data:`uavsim.models.quadrotor.VEHICLES` (``"recon"``,
    #: ``"cf2x"``).
    vehicle: str = "recon"
    #: Tracking controller, a name of :data:`uavsim.control.registry.CONTROLLERS` (``"pid"``,
    #: ``"lqr"``).
    controller: str = "pid"
    #: Pre-programmed waypoints [m], inside the map, visited in order before the planner takes over
    #: (each until the agent is within ``planner.arrival_radius_m``).
    waypoints: tuple[tuple[float, float], ...] = ()


@dataclass(frozen=True)
class SensorSpec:
    """The camera: the score model's parameters and the raycast options."""

    #: Footprint, image quality, scores and position noise (``uavsim.models.sensor``).
    params: SensorParams = field(default_factory=SensorParams)
    #: Spacing of the occlusion ray lattice [m], ``> 0`` (never finer than a cell).
    occlusion_lattice_m: float = 3.0
    #: True: the camera looks straight down whatever the vehicle's attitude.
    gimbal_stabilised: bool = True


@dataclass(frozen=True)
class PlannerSpec:
    """The planner and the mission steps around it."""

    #: Waypoint rule, a name of :data:`uavsim.planner.registry.PLANNERS`: ``"aif"`` (the paper),
    #: ``"aif-literal"`` (the paper with the literal likelihood whatever ``likelihood`` says),
    #: ``"lawnmower"``, ``"random"``, ``"greedy"``, ``"efe"``, the patrols, the planners of the
    #: literature (``"decay-coverage"``, ``"ergodic"``, ``"importance"``), the ``"learned"``
    #: policy, or a plug-in's. Every planner flies on the same evidence map.
    name: str = "aif"
    #: ``"pignistic"``: ``p(phi|T) = (1 + s_t - s_f) / 2``; ``"literal"``: the paper's eq. (22),
    #: ``p(phi|T) = s_t`` (the evidence map's generative process).
    likelihood: str = "pignistic"
    #: Distance from the agent to the next waypoint [m]; ``None``: half the sensor radius at the
    #: agent's altitude (see :meth:`Scenario.step_m_for`).
    step_m: float | None = None
    #: Targets assumed for the prior ``eps = assumed / cells`` [-], ``>= 1`` and fewer than the
    #: cells; ``None``: the number of targets in the scenario, at least 1 (see
    #: :meth:`Scenario.assumed_targets`).
    assumed_targets: int | None = None
    #: Minimum distance kept between agents' waypoints [m], ``>= 0``.
    min_separation_m: float = 10.0
    #: ``"every_tick"``: a new waypoint at every planner tick (the paper); ``"on_arrival"``: keep
    #: the waypoint until the agent is within ``arrival_radius_m`` of it.
    tick_policy: str = "every_tick"
    #: Horizontal distance at which a waypoint counts as reached [m], ``> 0`` (pre-programmed
    #: waypoints, the ``on_arrival`` policy, and the planners' own goals).
    arrival_radius_m: float = 5.0
    #: The named planner's options (the ``[planner.options]`` table), checked by the planner's
    #: registration; resolved scenarios list every option with its default. Options belong to one
    #: planner: changing ``name`` drops them unless new ones are set too.
    options: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class WindSpec:
    """Wind acting on the vehicles."""

    #: False: still air, whatever the other fields say.
    enabled: bool = False
    #: Mean horizontal wind velocity [m/s], ENU (the direction the air moves to).
    mean_xy: tuple[float, float] = (0.0, 0.0)
    #: Standard deviation of the horizontal gusts [m/s], ``>= 0``; the vertical one follows the
    #: low-altitude Dryden ratio and the length scales follow the agent's altitude
    #: (:func:`uavsim.models.wind.dryden_low_altitude`).
    gust_intensity_m_s: float = 0.0

    def __post_init__(self) -> None:
        check_bounds(self, gust_intensity_m_s=">= 0")

    def wind_model(self, altitude_m: float) -> WindModel | None:
        """The :class:`uavsim.models.wind.WindModel` at an altitude, or ``None`` when disabled.

        Parameters
        ----------
        altitude_m : float
            Flight altitude [m]; sets the Dryden length scales.
        """
        if not self.enabled:
            return None
        mean = (self.mean_xy[0], self.mean_xy[1], 0.0)
        ref = dryden_low_altitude(altitude_m, mean=mean)
        g = self.gust_intensity_m_s
        vertical = g * ref.sigma[2] / ref.sigma[0] if ref.sigma[0] > 0 else 0.0
        return WindModel(mean=mean, sigma=(g, g, vertical), length_scale=ref.length_scale)


@dataclass(frozen=True)
class BatterySpec:
    """The agents' batteries (every agent carries the same pack)."""

    #: Rated energy of each agent's pack [Wh]; unset: no battery limit (energy is still counted).
    #: The recon vehicle's DJI TB47D pack holds 99.9 Wh.
    capacity_wh: float | None = None
    #: Share of the capacity the mission may spend before the flight ends [-], in (0, 1]; the rest
    #: is the reserve a landing flies on.
    usable_fraction: float = 0.8
    #: What an agent does when its usable energy is spent: ``"land"`` (descends and stops, rotors
    #: off on touch-down) or ``"lost"`` (rotors cut: it falls).
    on_empty: str = "land"
    #: Speed limit while landing [m/s], ``> 0``.
    landing_speed_m_s: float = 1.0

    def __post_init__(self) -> None:
        if self.capacity_wh is not None and not self.capacity_wh > 0:
            raise ValueError(f"capacity_wh: must be > 0 or unset, got {self.capacity_wh!r}")
        if not 0.0 < self.usable_fraction <= 1.0:
            raise ValueError(f"usable_fraction: must be in (0, 1], got {self.usable_fraction!r}")
        check_choice(self, "on_empty", ON_BATTERY_EMPTY)
        check_bounds(self, landing_speed_m_s="> 0")

    @property
    def params(self) -> BatteryParams | None:
        """Each agent's :class:`~uavsim.models.battery.BatteryParams`, ``None``: no limit."""
        if self.capacity_wh is None:
            return None
        return BatteryParams("scenario", self.capacity_wh, self.usable_fraction)


@dataclass(frozen=True)
class OutputSpec:
    """What a run writes besides its table and metrics."""

    #: Write the paper-style figures at the end of the run.
    figures: bool = True
    #: Also write figures every this many simulated seconds [s], at least the planner period;
    #: ``None``: only at the end.
    snapshot_every_s: float | None = None
    #: Resolution of the figures [1/in], in [50, 1200].
    dpi: float = 300.0
    #: Figure formats, any of ``"png"``, ``"pdf"``, ``"svg"``.
    formats: tuple[str, ...] = ("png",)
    #: Figure width [-]: 1 (a single column of a two-column paper, 3.5 in) or 2 (7.16 in).
    columns: int = 1
    #: Keep a downsampled record of the mission (``snapshots.npz``), from which ``uavsim replay``
    #: draws an animation.
    snapshots: bool = True
    #: Also write the replay (``replay.gif`` and ``replay.mp4``) at the end of the run; needs
    #: ``snapshots``.
    replay: bool = False

    def __post_init__(self) -> None:
        if self.snapshot_every_s is not None and not self.snapshot_every_s > 0:
            raise ValueError(f"snapshot_every_s: must be > 0, got {self.snapshot_every_s!r}")
        if not 50.0 <= self.dpi <= 1200.0:
            raise ValueError(f"dpi: must be in [50, 1200], got {self.dpi!r}")
        bad = [f for f in self.formats if f not in FIGURE_FORMATS]
        if bad or len(set(self.formats)) != len(self.formats):
            raise ValueError(
                f"formats: must be distinct values of {', '.join(FIGURE_FORMATS)}, "
                f"got {list(self.formats)}"
            )
        if self.columns not in (1, 2):
            raise ValueError(f"columns: must be 1 or 2, got {self.columns!r}")
        if self.replay and not self.snapshots:
            raise ValueError("replay: needs snapshots = true (the replay is drawn from them)")


@dataclass(frozen=True)
class MetricsParams:
    """Options of the surveillance metrics."""

    #: Idleness above which a cell counts as stale [s].
    stale_threshold_s: float = 60.0
    #: Ticks before this time are left out of ``worst_idleness_s`` [s].
    warmup_s: float = 10.0
    #: A target is held when the belief reaches ``hold_belief`` within this distance of its true
    #: position [m].
    hold_radius_m: float = 10.0
    #: Fused basic belief ``m_t`` that counts as holding a target [-], in (0, 1].
    hold_belief: float = 0.3
    #: Rate of the full-grid samples of the Brier score [Hz].
    sample_hz: float = 1.0
    #: Cosine modes per axis of ``ergodicity`` [-], ``>= 1``; the shortest wavelength resolved
    #: along a side of length ``L`` is ``2 L / (modes - 1)`` (the default's choice:
    #: :data:`uavsim.planner.ergodic_metric.DEFAULT_MODES`).
    ergodicity_modes: int = DEFAULT_MODES

    def __post_init__(self) -> None:
        check_bounds(self, stale_threshold_s=">= 0", warmup_s=">= 0", hold_radius_m="> 0")
        if not 0.0 < self.hold_belief <= 1.0:
            raise ValueError(f"hold_belief: must be in (0, 1], got {self.hold_belief!r}")
        check_bounds(self, sample_hz="> 0")
        if isinstance(self.ergodicity_modes, bool) or not (
            int(self.ergodicity_modes) == self.ergodicity_modes and self.ergodicity_modes >= 1
        ):
            raise ValueError(
                f"ergodicity_modes: must be an integer >= 1, got {self.ergodicity_modes!r}"
            )
