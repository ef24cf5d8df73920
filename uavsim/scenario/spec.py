"""The scenario: what a mission flies, and its document, to and from TOML.

:class:`Scenario` holds one frozen table of :mod:`uavsim.scenario.tables` per table of
the file. Its document (nested dicts and lists, every default filled in) is
:func:`scenario_to_dict`; :func:`scenario_to_toml` writes it as text
(:mod:`uavsim.scenario.write`), :func:`scenario_from_document` builds a scenario from a
document again (:func:`uavsim.scenario.read.scenario_fields` validates it), and
:func:`with_settings` changes values by dotted key path
(:mod:`uavsim.scenario.keypath`) in between: the document is the one form in which a
scenario is changed, so a changed scenario is validated exactly as a file is.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import uavsim.scenario.tables as tables
from uavsim.control.config import controller_options
from uavsim.errors import ScenarioError
from uavsim.models.grid import Grid
from uavsim.models.scene import OccluderSpec
from uavsim.models.sensor import SensorParams, footprint_radius
from uavsim.models.targets import TargetSpec
from uavsim.planner.routing import waypoint_step
from uavsim.scenario.keypath import Settings, full_path, set_path
from uavsim.scenario.read import scenario_fields
from uavsim.scenario.write import TABLE_ORDER, document_to_toml

__all__ = [
    "Scenario",
    "scenario_from_document",
    "scenario_to_dict",
    "scenario_to_toml",
    "with_settings",
]


@dataclass(frozen=True)
class Scenario:
    """A fully validated mission description."""

    #: Scenario name.
    name: str
    #: The area (the ``[map]`` table).
    map: tables.MapSpec
    #: Duration and rates (``[timing]``).
    timing: tables.TimingSpec
    #: The UAVs (``[[agents]]``), at least one.
    agents: tuple[tables.AgentSpec, ...]
    #: Ground targets (``[[targets]]``), in order (their index identifies them in the outputs).
    targets: tuple[TargetSpec, ...] = ()
    #: Buildings and canopy that hide the ground (``[[occluders]]``).
    occluders: tuple[OccluderSpec, ...] = ()
    #: The camera (``[sensor]``).
    sensor: tables.SensorSpec = field(default_factory=tables.SensorSpec)
    #: The planner (``[planner]`` and ``[planner.options]``).
    planner: tables.PlannerSpec = field(default_factory=tables.PlannerSpec)
    #: The wind (``[wind]``).
    wind: tables.WindSpec = field(default_factory=tables.WindSpec)
    #: The agents' batteries (``[battery]``).
    battery: tables.BatterySpec = field(default_factory=tables.BatterySpec)
    #: What is written besides the table and metrics (``[output]``).
    output: tables.OutputSpec = field(default_factory=tables.OutputSpec)
    #: Thresholds of the surveillance metrics (``[metrics]``, computed by
    #: :mod:`uavsim.mission.metrics`).
    metrics: tables.MetricsParams = field(default_factory=tables.MetricsParams)
    #: Seed of every random stream of the run [-], ``>= 0``.
    seed: int = 0
    #: Free text.
    description: str = ""
    #: ``{"pid": {"gains": {...}}, "lqr": {"weights": {...}}}``: the ``[controller.NAME.TABLE]``
    #: tables (what ``uavsim tune --optimize`` prints), overriding default gains.
    controller: Mapping[str, Any] = field(default_factory=dict)

    def with_settings(self, settings: Settings) -> Scenario:
        """A copy with values set by dotted key path, validated again (see
        :func:`with_settings`), e.g.
        ``scenario.with_settings({"planner.name": "efe", "timing.duration_s": 100})``."""
        return with_settings(self, settings)

    def to_toml(self) -> str:
        """The resolved scenario as TOML (see :func:`scenario_to_toml`)."""
        return scenario_to_toml(self)

    def controller_options(self, agent: tables.AgentSpec) -> dict[str, Any]:
        """Keyword options for the agent's controller (tuned gains or weights)."""
        return controller_options(agent.controller, agent.vehicle, self.controller, "controller")

    @property
    def grid(self) -> Grid:
        """The map's :class:`uavsim.models.grid.Grid`."""
        return self.map.grid

    def sensor_radius_m(self, agent: tables.AgentSpec) -> float:
        """Footprint radius [m] of the agent's camera at its nominal altitude."""
        return footprint_radius(agent.altitude_m, self.sensor.params)

    def step_m_for(self, agent: tables.AgentSpec) -> float:
        """Waypoint step [m] of an agent (:func:`uavsim.planner.routing.waypoint_step`)."""
        return waypoint_step(self.planner.step_m, self.sensor_radius_m(agent))

    @property
    def assumed_targets(self) -> int:
        """Targets assumed by the planner's prior (``planner.assumed_targets`` resolved)."""
        if self.planner.assumed_targets is not None:
            return self.planner.assumed_targets
        return max(1, len(self.targets))


def scenario_from_document(
    data: Mapping[str, Any], *, source: str = "", default_name: str = "scenario"
) -> Scenario:
    """Validate a parsed scenario document (no ``[generate]`` table) into a :class:`Scenario`.

    A family's document is drawn first (:func:`uavsim.scenario.scenario_from_dict` takes
    either). ``source`` and ``default_name`` are those of
    :func:`uavsim.scenario.read.scenario_fields`.

    Raises
    ------
    ScenarioError
        On any unknown key or bad value; the message names the key path.
    """
    return Scenario(**scenario_fields(data, source=source, default_name=default_name))


def scenario_to_dict(scenario: Scenario) -> dict[str, Any]:
    """The TOML document (as nested dicts and lists) of a resolved scenario.

    ``None`` values are left out (TOML has no null; a missing key reads back as ``None``).
    """
    sensor: dict[str, Any] = {
        f.name: getattr(scenario.sensor.params, f.name) for f in dataclasses.fields(SensorParams)
    }
    sensor["occlusion_lattice_m"] = scenario.sensor.occlusion_lattice_m
    sensor["gimbal_stabilised"] = scenario.sensor.gimbal_stabilised
    doc: dict[str, Any] = {
        "name": scenario.name,
        "description": scenario.description,
        "seed": scenario.seed,
        "map": dataclasses.asdict(scenario.map),
        "timing": dataclasses.asdict(scenario.timing),
        "sensor": sensor,
        "planner": dataclasses.asdict(scenario.planner),
        "wind": dataclasses.asdict(scenario.wind),
        "battery": dataclasses.asdict(scenario.battery),
        "output": dataclasses.asdict(scenario.output),
        "metrics": dataclasses.asdict(scenario.metrics),
        "agents": [dataclasses.asdict(a) for a in scenario.agents],
        "targets": [dataclasses.asdict(t) for t in scenario.targets],
        "occluders": [dataclasses.asdict(o) for o in scenario.occluders],
    }
    if scenario.controller:
        doc["controller"] = {
            name: {kind: dict(values) for kind, values in entry.items()}
            for name, entry in scenario.controller.items()
        }
    return _drop_none(doc)


def _drop_none(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _drop_none(v) for k, v in value.items() if v is not None}
    if isinstance(value, (list, tuple)):
        return [_drop_none(v) for v in value]
    return value


def scenario_to_toml(scenario: Scenario) -> str:
    """Write a resolved scenario as TOML that :func:`uavsim.scenario.load_scenario` reads
    back equal.

    Returns
    -------
    str
        The document; keys in a fixed order, so equal scenarios give identical text.
    """
    return document_to_toml(scenario_to_dict(scenario))


def new_scenario_table(prefix: str) -> bool:
    """Whether :func:`with_settings` may create a missing table of a scenario document:
    an optional table (``[battery]``) or one of ``[controller.NAME.TABLE]``."""
    return prefix in TABLE_ORDER or prefix.split(".")[0] == "controller"


def with_settings(scenario: Scenario, settings: Settings, *, _note: bool = True) -> Scenario:
    """A copy of a scenario with values set by dotted key path, validated again.

    Parameters
    ----------
    scenario : Scenario
    settings : mapping of str to value
        ``{"planner.name": "greedy", "timing.duration_s": 60.0, "seed": 3}``. A path
        through an array of tables (``agents``, ``targets``, ``occluders``) sets the key
        in every element (``"agents.altitude_m": 150.0``), or in one element when
        indexed (``"agents[0].altitude_m"``). ``None`` removes the key, so its default
        applies (``"planner.step_m": None``: half the sensor radius). A short name of
        :data:`uavsim.scenario.keypath.ALIASES` stands for its key path (``"planner"``:
        ``"planner.name"``). Changing ``planner.name`` drops the old planner's
        ``planner.options`` (options belong to one planner); options set in the same
        call apply to the new one.

    Returns
    -------
    Scenario
        The scenario with the settings, validated as a file is; the input is unchanged.

    Raises
    ------
    ScenarioError
        An empty or unknown path, or a value the scenario rejects; the message names
        the key.
    """
    doc = scenario_to_dict(scenario)
    paths = {full_path(str(k)): v for k, v in settings.items()}
    renamed = "planner.name" in paths and paths["planner.name"] != scenario.planner.name
    if renamed:  # options belong to one planner: the new one starts from its defaults
        doc.setdefault("planner", {})["options"] = {}
    for path, value in paths.items():
        set_path(doc, path, value, new_table=new_scenario_table)
    try:
        return scenario_from_document(doc, source="", default_name=scenario.name)
    except ScenarioError as exc:
        if not _note:
            raise
        raise ScenarioError(f"{exc} (set: {', '.join(paths)})") from None
