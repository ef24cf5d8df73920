"""Reading a scenario document: TOML values validated into the tables of :mod:`.tables`.

:func:`scenario_fields` checks every key of a parsed document (without a ``[generate]``
table: families are drawn first, :mod:`uavsim.scenario.generate`) and returns the
validated tables as the keyword arguments of :class:`uavsim.scenario.spec.Scenario`
(which builds itself from them, :func:`uavsim.scenario.spec.scenario_from_document`).

Every problem is reported as a :class:`uavsim.errors.ScenarioError` whose one-line
message starts with the full key path, e.g.
``agents[0].altitude_m: must be > 0, got -5 (in my.toml)``. Unknown keys are errors (a
typo must not silently fall back to a default). Option tables (``[sensor]``, ``[wind]``,
``[output]``, ``[metrics]``) are read generically from their dataclasses' fields
(:func:`uavsim.models.options.from_mapping`); the ``[planner.options]`` table goes to the
named planner's registration (:func:`uavsim.planner.registry.resolve_planner_options`).
Lists of allowed names come from the registries (planners, vehicles, controllers).
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Callable, Mapping, Sequence
from typing import Any, NoReturn, TypeVar

import uavsim.scenario.tables as tables
from uavsim.control.config import controller_options
from uavsim.control.registry import CONTROLLERS
from uavsim.errors import ScenarioError
from uavsim.models.options import describe, from_mapping
from uavsim.models.quadrotor import VEHICLES
from uavsim.models.scene import OccluderSpec
from uavsim.models.sensor import SensorParams
from uavsim.models.targets import DEFAULT_TARGET_SIZE_M, TargetSpec
from uavsim.planner._checks import TOPOLOGIES
from uavsim.planner.evidence_map import Likelihood
from uavsim.planner.registry import PLANNERS, resolve_planner_options

__all__ = ["LIKELIHOODS", "scenario_fields"]

T = TypeVar("T")

#: ``planner.likelihood`` values.
LIKELIHOODS: tuple[str, ...] = tuple(m.value for m in Likelihood)

_NAME_RE = re.compile(r"^[A-Za-z0-9_-]+$")


_REQUIRED = object()


class _Checker:
    """Reads one TOML table, tracking its key path and the keys it has consumed."""

    def __init__(self, data: Any, path: str, source: str) -> None:
        self.path = path
        self.source = source
        if not isinstance(data, Mapping):
            self.fail(path or "<top level>", f"must be a table, got {describe(data)}")
        self.data: Mapping[str, Any] = data
        self.used: set[str] = set()

    def key(self, name: str) -> str:
        return f"{self.path}.{name}" if self.path else name

    def fail(self, key: str, message: str) -> NoReturn:
        suffix = f" (in {self.source})" if self.source else ""
        raise ScenarioError(f"{key}: {message}{suffix}")

    def has(self, name: str) -> bool:
        return name in self.data

    def raw(self, name: str, default: Any = _REQUIRED) -> Any:
        self.used.add(name)
        if name not in self.data:
            if default is _REQUIRED:
                self.fail(self.key(name), "required key is missing")
            return default
        return self.data[name]

    def finish(self) -> None:
        unknown = sorted(set(self.data) - self.used)
        if unknown:
            allowed = ", ".join(sorted(self.used))
            self.fail(self.key(unknown[0]), f"unknown key (allowed here: {allowed})")

    # typed readers: a missing key gives the default unchecked, a present one is checked

    def number(
        self,
        name: str,
        default: Any = _REQUIRED,
        *,
        gt: float | None = None,
        ge: float | None = None,
    ) -> float:
        if not self.has(name):
            return float(self.raw(name, default))
        return _as_number(self, self.key(name), self.raw(name), gt=gt, ge=ge)

    def optional_number(self, name: str, *, gt: float | None = None) -> float | None:
        if not self.has(name):
            self.used.add(name)
            return None
        return self.number(name, gt=gt)

    def integer(self, name: str, default: Any = _REQUIRED, *, ge: int | None = None) -> Any:
        # Any: the default may be None (optional integers such as assumed_targets).
        if not self.has(name):
            return self.raw(name, default)
        value = self.raw(name)
        key = self.key(name)
        if isinstance(value, bool) or not isinstance(value, int):
            self.fail(key, f"must be an integer, got {describe(value)}")
        if ge is not None and value < ge:
            self.fail(key, f"must be >= {ge}, got {value}")
        return int(value)

    def boolean(self, name: str, default: Any = _REQUIRED) -> bool:
        value = self.raw(name, default)
        if not isinstance(value, bool):
            self.fail(self.key(name), f"must be true or false, got {describe(value)}")
        return value

    def string(
        self, name: str, default: Any = _REQUIRED, *, choices: Sequence[str] | None = None
    ) -> str:
        value = self.raw(name, default)
        key = self.key(name)
        if not isinstance(value, str):
            self.fail(key, f"must be a string, got {describe(value)}")
        if choices is not None and value not in choices:
            options = ", ".join(f'"{c}"' for c in choices)
            self.fail(key, f"must be one of {options}, got {json.dumps(value)}")
        return value

    def vector(
        self,
        name: str,
        length: int,
        default: Any = _REQUIRED,
        *,
        gt: float | None = None,
    ) -> tuple[float, ...]:
        if not self.has(name):
            return tuple(self.raw(name, default))
        return _as_vector(self, self.key(name), self.raw(name), length, gt=gt)

    def numbers(
        self, name: str, default: Any = _REQUIRED, *, ge: float | None = None
    ) -> tuple[float, ...]:
        """A non-empty array of numbers of any length."""
        if not self.has(name):
            return tuple(self.raw(name, default))
        value = self.raw(name)
        key = self.key(name)
        if not isinstance(value, list) or not value:
            self.fail(key, f"must be a non-empty array of numbers, got {describe(value)}")
        return tuple(_as_number(self, f"{key}[{k}]", v, ge=ge) for k, v in enumerate(value))

    def tables(self, name: str) -> list[tuple[str, Any]]:
        value = self.raw(name, [])
        key = self.key(name)
        if not isinstance(value, list):
            self.fail(key, f"must be an array of tables ([[{name}]]), got {describe(value)}")
        return [(f"{key}[{k}]", item) for k, item in enumerate(value)]

    def table(self, name: str) -> _Checker:
        value = self.raw(name, {})
        return _Checker(value, self.key(name), self.source)

    def required_table(self, name: str) -> _Checker:
        if name not in self.data:
            self.fail(self.key(name), "required table is missing")
        return self.table(name)

    def dataclass(self, cls: type[T]) -> T:
        """This whole table read as the options dataclass ``cls``, field by field."""
        self.used.update(self.data)
        try:
            return from_mapping(cls, self.data, what="key")
        except ValueError as exc:
            # the dataclass names the field first ("fov_deg: must be ..."); add the path
            self.fail(self.key(str(exc).partition(":")[0]), str(exc).partition(": ")[2])


def _as_number(
    checker: _Checker,
    key: str,
    value: Any,
    *,
    gt: float | None = None,
    ge: float | None = None,
) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        checker.fail(key, f"must be a number, got {describe(value)}")
    number = float(value)
    if not math.isfinite(number):
        checker.fail(key, f"must be a finite number, got {describe(value)}")
    if gt is not None and not number > gt:
        checker.fail(key, f"must be > {_fmt(gt)}, got {describe(value)}")
    if ge is not None and not number >= ge:
        checker.fail(key, f"must be >= {_fmt(ge)}, got {describe(value)}")
    return number


def _as_vector(
    checker: _Checker, key: str, value: Any, length: int, *, gt: float | None = None
) -> tuple[float, ...]:
    if not isinstance(value, list) or len(value) != length:
        checker.fail(key, f"must be an array of {length} numbers, got {describe(value)}")
    return tuple(_as_number(checker, f"{key}[{k}]", item, gt=gt) for k, item in enumerate(value))


def _fmt(x: float) -> str:
    return repr(int(x)) if float(x).is_integer() else repr(x)


def _check_inside(
    checker: _Checker, key: str, xy: Sequence[float], map_spec: tables.MapSpec
) -> None:
    x, y = xy
    if not (0.0 <= x < map_spec.width_m and 0.0 <= y < map_spec.height_m):
        checker.fail(
            key,
            f"({_fmt(x)}, {_fmt(y)}) is outside the map "
            f"[0, {_fmt(map_spec.width_m)}) x [0, {_fmt(map_spec.height_m)})",
        )


def _point(
    checker: _Checker, key: str, value: Any, map_spec: tables.MapSpec
) -> tuple[float, float]:
    """``value`` as an ``[x, y]`` inside the map (``key`` names it in errors)."""
    x, y = _as_vector(checker, key, value, 2)
    _check_inside(checker, key, (x, y), map_spec)
    return (x, y)


def _read_array(top: _Checker, name: str, read: Callable[[_Checker], T]) -> tuple[T, ...]:
    """Every table of the array ``[[name]]``, each read by ``read`` and then checked for
    unknown keys."""
    items: list[T] = []
    for path, data in top.tables(name):
        c = _Checker(data, path, top.source)
        items.append(read(c))
        c.finish()
    return tuple(items)


def _is_multiple(numerator: float, denominator: float) -> bool:
    ratio = numerator / denominator
    return ratio >= 1.0 - tables.RATIO_TOL and abs(ratio - round(ratio)) <= tables.RATIO_TOL * max(
        1.0, ratio
    )


def _require_multiples(c: _Checker, key: str, checks: Sequence[tuple[float, float, str]]) -> None:
    """Fail on ``key`` with the message of the first ``(numerator, denominator, message)``
    whose numerator is not a whole multiple of its denominator."""
    for numerator, denominator, message in checks:
        if not _is_multiple(numerator, denominator):
            c.fail(c.key(key), message)


def _read_map(top: _Checker) -> tables.MapSpec:
    c = top.required_table("map")
    width = c.number("width_m", gt=0)
    height = c.number("height_m", gt=0)
    cell = c.number("cell_m", 1.0, gt=0)
    topology = c.string("topology", "square", choices=TOPOLOGIES)
    c.finish()
    _require_multiples(
        c,
        "cell_m",
        [
            (extent, cell, f"{key} {_fmt(extent)} is not a whole multiple of cell_m {_fmt(cell)}")
            for key, extent in (("width_m", width), ("height_m", height))
        ],
    )
    return tables.MapSpec(width_m=width, height_m=height, cell_m=cell, topology=topology)


def _read_timing(top: _Checker) -> tables.TimingSpec:
    c = top.required_table("timing")
    duration = c.number("duration_s", gt=0)
    planner_hz = c.number("planner_hz", gt=0)
    physics_hz = c.integer("physics_hz", 240, ge=1)
    control_hz = c.integer("control_hz", 240, ge=1)
    c.finish()
    _require_multiples(
        c,
        "physics_hz",
        [
            (physics_hz, rate, f"must be a whole multiple of {key} {_fmt(rate)}, got {physics_hz}")
            for key, rate in (("planner_hz", planner_hz), ("control_hz", control_hz))
        ],
    )
    return tables.TimingSpec(
        duration_s=duration, planner_hz=planner_hz, physics_hz=physics_hz, control_hz=control_hz
    )


def _read_agents(top: _Checker, map_spec: tables.MapSpec) -> tuple[tables.AgentSpec, ...]:
    seen: dict[str, str] = {}

    def agent(c: _Checker) -> tables.AgentSpec:
        name = c.string("name", f"uav{len(seen)}")
        if not _NAME_RE.match(name):
            c.fail(c.key("name"), f"must use only letters, digits, '_' and '-', got {name!r}")
        if name in seen:
            c.fail(c.key("name"), f"duplicate agent name {name!r} (also {seen[name]})")
        seen[name] = c.path
        start = _point(c, c.key("start_xy"), c.raw("start_xy"), map_spec)
        altitude = c.number("altitude_m", gt=0)
        vehicle = c.string("vehicle", "recon", choices=VEHICLES.names())
        controller = c.string("controller", "pid", choices=CONTROLLERS.names())
        raw_wps = c.raw("waypoints", [])
        wp_key = c.key("waypoints")
        if not isinstance(raw_wps, list):
            c.fail(wp_key, f"must be an array of [x, y] pairs, got {describe(raw_wps)}")
        waypoints = tuple(
            _point(c, f"{wp_key}[{k}]", item, map_spec) for k, item in enumerate(raw_wps)
        )
        return tables.AgentSpec(
            name=name,
            start_xy=start,
            altitude_m=altitude,
            vehicle=vehicle,
            controller=controller,
            waypoints=waypoints,
        )

    agents = _read_array(top, "agents", agent)
    if not agents:
        top.fail("agents", "at least one [[agents]] table is required")
    return agents


def _read_targets(top: _Checker, map_spec: tables.MapSpec) -> tuple[TargetSpec, ...]:
    def target(c: _Checker) -> TargetSpec:
        start = _point(c, c.key("start_xy"), c.raw("start_xy"), map_spec)
        vx, vy = c.vector("velocity_xy", 2, (0.0, 0.0))
        sx, sy, sz = c.vector("size_m", 3, DEFAULT_TARGET_SIZE_M, gt=0)
        return TargetSpec(start_xy=start, velocity_xy=(vx, vy), size_m=(sx, sy, sz))

    return _read_array(top, "targets", target)


def _read_occluders(top: _Checker, map_spec: tables.MapSpec) -> tuple[OccluderSpec, ...]:
    def occluder(c: _Checker) -> OccluderSpec:
        center = _point(c, c.key("center_xy"), c.raw("center_xy"), map_spec)
        sx, sy, sz = c.vector("size_xyz", 3, gt=0)
        base_z = c.number("base_z", 0.0, ge=0)
        return OccluderSpec(center_xy=center, size_xyz=(sx, sy, sz), base_z=base_z)

    return _read_array(top, "occluders", occluder)


def _read_sensor(top: _Checker) -> tables.SensorSpec:
    c = top.table("sensor")
    lattice = c.number("occlusion_lattice_m", tables.SensorSpec.occlusion_lattice_m, gt=0)
    gimbal = c.boolean("gimbal_stabilised", True)
    rest = {k: v for k, v in c.data.items() if k not in c.used}
    params = _Checker(rest, c.path, c.source).dataclass(SensorParams)
    c.used.update(rest)
    return tables.SensorSpec(params=params, occlusion_lattice_m=lattice, gimbal_stabilised=gimbal)


def _read_planner(top: _Checker) -> tables.PlannerSpec:
    c = top.table("planner")
    d = tables.PlannerSpec()
    name = c.string("name", d.name, choices=PLANNERS.names())
    likelihood = c.string("likelihood", d.likelihood, choices=LIKELIHOODS)
    step = c.optional_number("step_m", gt=0)
    assumed = c.integer("assumed_targets", None, ge=1)
    separation = c.number("min_separation_m", d.min_separation_m, ge=0)
    policy = c.string("tick_policy", d.tick_policy, choices=tables.TICK_POLICIES)
    arrival = c.number("arrival_radius_m", d.arrival_radius_m, gt=0)
    raw_options = c.raw("options", {})
    if not isinstance(raw_options, Mapping):
        c.fail(c.key("options"), f"must be a table, got {describe(raw_options)}")
    try:
        options = resolve_planner_options(name, raw_options)
    except ValueError as exc:
        # the planner names the option first ("n_headings: must be ...")
        option, _, message = str(exc).partition(": ")
        c.fail(f"{c.key('options')}.{option}", message)
    c.finish()
    return tables.PlannerSpec(
        name=name,
        likelihood=likelihood,
        step_m=step,
        assumed_targets=assumed,
        min_separation_m=separation,
        tick_policy=policy,
        arrival_radius_m=arrival,
        options=options,
    )


def scenario_fields(
    data: Mapping[str, Any], *, source: str = "", default_name: str = "scenario"
) -> dict[str, Any]:
    """Validate a parsed scenario document (no ``[generate]`` table).

    ``data``, ``source`` (for messages) and ``default_name`` (when the document has no
    ``name``) are those of :func:`uavsim.scenario.scenario_from_dict`.

    Returns
    -------
    dict
        The keyword arguments of :class:`uavsim.scenario.spec.Scenario`: one validated
        value or table per field.

    Raises
    ------
    ScenarioError
        On any unknown key (``generate`` too) or bad value; the message names the key
        path.
    """
    top = _Checker(data, "", source)
    name = top.string("name", default_name)
    description = top.string("description", "")
    seed = top.integer("seed", 0, ge=0)
    map_spec = _read_map(top)
    timing = _read_timing(top)
    agents = _read_agents(top, map_spec)
    targets = _read_targets(top, map_spec)
    occluders = _read_occluders(top, map_spec)
    sensor = _read_sensor(top)
    planner = _read_planner(top)
    wind = top.table("wind").dataclass(tables.WindSpec)
    battery = top.table("battery").dataclass(tables.BatterySpec)
    output = top.table("output").dataclass(tables.OutputSpec)
    metrics = top.table("metrics").dataclass(tables.MetricsParams)
    controller = _read_controller(top, agents, source)
    top.finish()
    grid_cells = map_spec.grid.rows * map_spec.grid.cols
    if planner.assumed_targets is not None and planner.assumed_targets >= grid_cells:
        top.fail(
            "planner.assumed_targets",
            f"must be fewer than the {grid_cells} cells of the map, got {planner.assumed_targets}",
        )
    if output.snapshot_every_s is not None and output.snapshot_every_s < timing.planner_dt_s:
        top.fail(
            "output.snapshot_every_s",
            f"must be >= the planner period {_fmt(timing.planner_dt_s)} s, "
            f"got {_fmt(output.snapshot_every_s)}",
        )
    return {
        "name": name,
        "description": description,
        "seed": seed,
        "map": map_spec,
        "timing": timing,
        "agents": agents,
        "targets": targets,
        "occluders": occluders,
        "sensor": sensor,
        "planner": planner,
        "wind": wind,
        "battery": battery,
        "output": output,
        "metrics": metrics,
        "controller": controller,
    }


def _read_controller(
    top: _Checker, agents: Sequence[tables.AgentSpec], source: str
) -> dict[str, Any]:
    table = top.raw("controller", {})
    if not isinstance(table, Mapping):
        top.fail("controller", "expected a table")
    suffix = f" (in {source})" if source else ""

    def fail(message: str) -> None:
        raise ScenarioError(message + suffix)

    class _Error(Exception):
        pass

    for agent in agents:
        try:
            controller_options(agent.controller, agent.vehicle, table, "controller", _Error)
        except _Error as exc:
            fail(str(exc))
    for name in table:
        try:
            controller_options(name, "recon", table, "controller", _Error)
        except _Error as exc:
            fail(str(exc))
    return {
        name: {kind: dict(values) for kind, values in entry.items()}
        for name, entry in table.items()
    }
