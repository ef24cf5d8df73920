"""Scenario families: missions drawn from a seed (``[generate]``).

A *family* is a scenario file without agents, targets or occluders of its own, plus a
``[generate]`` table saying how to draw them. :func:`draw_scenario` draws one mission
from a seed: the flight altitude, the agents' starts, the targets (how many, which move,
how fast, where to) and the occluders (buildings and tree canopy covering a drawn share
of the map), then validates the result as an ordinary :class:`~uavsim.scenario.Scenario`
whose ``seed`` is the same seed (so it also seeds the run: sensor noise, gusts, the
planner's generator). The drawn scenario is resolved: its ``scenario.toml`` (as every
run folder keeps it) flies the same mission again without the family.

Layout of the ``[generate]`` table (every key optional; defaults in the dataclasses)::

    [generate.agents]     count = [lo, hi], altitude_m = [lo, hi], margin_m,
                          min_spacing_m, vehicle, controller
    [generate.targets]    count = [lo, hi], moving_fraction, speed_m_s = [lo, hi],
                          heading_deg = [lo, hi], margin_m
    [generate.occluders]  cover_fraction = [lo, hi], size_m = [lo, hi],
                          height_m = [lo, hi], canopy_fraction, canopy_base_m = [lo, hi],
                          canopy_thickness_m = [lo, hi], gap_m

Ranges are inclusive and drawn uniformly (integers for counts). The draws use their own
stream, ``numpy.random.SeedSequence(seed, spawn_key=(DRAW_STREAM,))``, apart from the
mission's streams (``SeedSequence(seed).spawn(3)``), so the same seed gives the same
mission and the same run. Draw order: altitude, occluders, agents, targets (a family
without occluders draws nothing for them, so adding occluders to a family changes its
agents and targets too).

Rules: occluders are boxes whose footprints lie inside the map and keep ``gap_m`` from
each other; buildings stand on the ground, canopy floats ``canopy_base_m`` above it;
both stay at least 10 m below the flight altitude. Agents start at least ``margin_m``
inside the map and ``min_spacing_m`` from each other. Targets start at least
``margin_m`` inside the map and outside every occluder's footprint (a target inside a
building would never be seen); moving targets drive on straight lines at a drawn
speed and heading and leave the map when they reach its edge.

Built-in families are the ``families/*.toml`` files next to this module, listed by
the registry :data:`FAMILIES`.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from uavsim.errors import ScenarioError
from uavsim.models.options import describe, from_mapping
from uavsim.models.registry import Registry
from uavsim.scenario.files import named_document, text_registry
from uavsim.scenario.keypath import set_path
from uavsim.scenario.spec import Scenario, scenario_from_document

__all__ = [
    "DRAW_STREAM",
    "FAMILIES",
    "AgentDraw",
    "GenerateSpec",
    "OccluderDraw",
    "TargetDraw",
    "draw_scenario",
    "family_document",
    "generate_family",
]

#: Spawn key of the drawing stream (distinct from the mission's children 0, 1, 2).
DRAW_STREAM = 100
#: Occluders stay at least this far below the flight altitude [m].
CLEARANCE_M = 10.0
_TRIES = 20000


def _check_range(name: str, value: tuple[float, float], *, ge: float = 0.0) -> None:
    lo, hi = value
    if not (lo >= ge and hi >= lo):
        raise ValueError(f"{name}: must be [lo, hi] with {ge:g} <= lo <= hi, got {list(value)}")


def _check_distance(name: str, value: float) -> None:
    if not value >= 0:
        raise ValueError(f"{name}: must be >= 0, got {value!r}")


def _check_share(name: str, value: float) -> None:
    if not 0.0 <= value <= 1.0:
        raise ValueError(f"{name}: must be in [0, 1], got {value!r}")


# AgentDraw, TargetDraw and OccluderDraw share a form (ranges drawn uniformly, each
# checked by the helpers above) but not their fields: one parameter set per
# [generate.TABLE], so that each table is read and documented as its own dataclass.


@dataclass(frozen=True)
class AgentDraw:
    """How the team is drawn (``[generate.agents]``)."""

    #: Inclusive range of the number of agents [-], ``1 <= lo <= hi``.
    count: tuple[int, int] = (1, 1)
    #: Range of the flight altitude [m], one altitude for the whole team, ``> 0``.
    altitude_m: tuple[float, float] = (100.0, 100.0)
    #: Least distance of a start from the map's edge [m].
    margin_m: float = 20.0
    #: Least distance between two starts [m].
    min_spacing_m: float = 40.0
    #: Vehicle preset of every agent (``uavsim list vehicles``).
    vehicle: str = "recon"
    #: Tracking controller of every agent (``uavsim list controllers``).
    controller: str = "pid"

    def __post_init__(self) -> None:
        _check_range("count", self.count, ge=1)
        _check_range("altitude_m", self.altitude_m, ge=1e-9)
        _check_distance("margin_m", self.margin_m)
        _check_distance("min_spacing_m", self.min_spacing_m)


@dataclass(frozen=True)
class TargetDraw:
    """How the ground targets are drawn (``[generate.targets]``)."""

    #: Inclusive range of the number of targets [-], ``0 <= lo <= hi``.
    count: tuple[int, int] = (4, 8)
    #: Probability that a target moves [-], in ``[0, 1]``.
    moving_fraction: float = 0.4
    #: Speed range of a moving target [m/s], ``> 0``.
    speed_m_s: tuple[float, float] = (0.5, 2.0)
    #: Heading range of a moving target [deg], ENU from +x (east), counter-clockwise.
    heading_deg: tuple[float, float] = (0.0, 360.0)
    #: Least distance of a start from the map's edge [m].
    margin_m: float = 10.0

    def __post_init__(self) -> None:
        _check_range("count", self.count)
        _check_share("moving_fraction", self.moving_fraction)
        _check_range("speed_m_s", self.speed_m_s, ge=1e-9)
        if not self.heading_deg[1] >= self.heading_deg[0]:
            raise ValueError(f"heading_deg: must be [lo, hi], lo <= hi, got {self.heading_deg}")
        _check_distance("margin_m", self.margin_m)


# Its docstring has the shape of every draw table's: a documentation convention.
@dataclass(frozen=True)
class OccluderDraw:
    """How buildings and canopy are drawn (``[generate.occluders]``)."""

    #: Range of the share of the map's area under occluders [-], in ``[0, 0.5]``. Boxes are added
    #: until the drawn share is reached (the last may overshoot it by one box).
    cover_fraction: tuple[float, float] = (0.0, 0.0)
    #: Range of a box's edge lengths along x and y [m] (drawn independently), ``> 0``.
    size_m: tuple[float, float] = (10.0, 40.0)
    #: Range of a building's height [m], ``> 0``.
    height_m: tuple[float, float] = (8.0, 30.0)
    #: Probability that a box is tree canopy rather than a building [-].
    canopy_fraction: float = 0.3
    #: Range of the canopy's underside above the ground [m].
    canopy_base_m: tuple[float, float] = (3.0, 6.0)
    #: Range of the canopy's thickness [m], ``> 0``.
    canopy_thickness_m: tuple[float, float] = (4.0, 10.0)
    #: Least distance between two boxes' footprints [m].
    gap_m: float = 4.0

    def __post_init__(self) -> None:
        _check_range("cover_fraction", self.cover_fraction)
        if self.cover_fraction[1] > 0.5:
            raise ValueError(f"cover_fraction: must be at most 0.5, got {self.cover_fraction[1]}")
        _check_range("size_m", self.size_m, ge=1e-9)
        _check_range("height_m", self.height_m, ge=1e-9)
        _check_share("canopy_fraction", self.canopy_fraction)
        _check_range("canopy_base_m", self.canopy_base_m)
        _check_range("canopy_thickness_m", self.canopy_thickness_m, ge=1e-9)
        _check_distance("gap_m", self.gap_m)


@dataclass(frozen=True)
class GenerateSpec:
    """The ``[generate]`` table of a family."""

    #: How the team is drawn (``[generate.agents]``).
    agents: AgentDraw = AgentDraw()
    #: How the targets are drawn (``[generate.targets]``).
    targets: TargetDraw = TargetDraw()
    #: How the buildings and canopy are drawn (``[generate.occluders]``).
    occluders: OccluderDraw = OccluderDraw()

    @classmethod
    def from_table(cls, table: Any, source: str = "") -> GenerateSpec:
        """Validate a ``[generate]`` table (errors name ``generate.TABLE.KEY``)."""
        suffix = f" (in {source})" if source else ""
        if not isinstance(table, Mapping):
            raise ScenarioError(f"generate: must be a table, got {describe(table)}{suffix}")
        parts: dict[str, Any] = {}
        kinds = {"agents": AgentDraw, "targets": TargetDraw, "occluders": OccluderDraw}
        for key in table:
            if key not in kinds:
                known = ", ".join(kinds)
                raise ScenarioError(f"generate.{key}: unknown key (allowed here: {known}){suffix}")
        for key, kind in kinds.items():
            try:
                parts[key] = from_mapping(kind, table.get(key, {}), what="key")
            except ValueError as exc:
                raise ScenarioError(f"generate.{key}.{exc}{suffix}") from None
        return cls(**parts)


def _uniform(rng: np.random.Generator, bounds: tuple[float, float]) -> float:
    lo, hi = bounds
    return float(lo) if hi == lo else float(rng.uniform(lo, hi))


def _integer(rng: np.random.Generator, bounds: tuple[int, int]) -> int:
    return int(rng.integers(bounds[0], bounds[1] + 1))


def _round(x: float) -> float:
    """Positions to the centimetre, so the resolved TOML stays readable."""
    return round(float(x), 2)


def _draw_occluders(
    rng: np.random.Generator, spec: OccluderDraw, width: float, height: float, altitude: float
) -> list[dict[str, Any]]:
    goal = _uniform(rng, spec.cover_fraction) * width * height
    boxes: list[tuple[float, float, float, float]] = []  # x0, x1, y0, y1
    out: list[dict[str, Any]] = []
    area = 0.0
    ceiling = altitude - CLEARANCE_M
    tries = 0
    while area < goal:
        tries += 1
        if tries > _TRIES:
            raise ScenarioError(
                "generate.occluders.cover_fraction: cannot place enough boxes on the map "
                f"(reached {area / (width * height):.3f} of {goal / (width * height):.3f})"
            )
        sx, sy = _uniform(rng, spec.size_m), _uniform(rng, spec.size_m)
        sx, sy = min(sx, width), min(sy, height)
        cx = float(rng.uniform(0.5 * sx, width - 0.5 * sx))
        cy = float(rng.uniform(0.5 * sy, height - 0.5 * sy))
        canopy = bool(rng.random() < spec.canopy_fraction)
        if canopy:
            base = _uniform(rng, spec.canopy_base_m)
            tall = _uniform(rng, spec.canopy_thickness_m)
        else:
            base = 0.0
            tall = _uniform(rng, spec.height_m)
        if base + tall > ceiling:
            if base >= ceiling:
                raise ScenarioError(
                    "generate.occluders: canopy_base_m must stay 10 m below the altitude"
                )
            tall = ceiling - base
        x0, x1, y0, y1 = cx - sx / 2, cx + sx / 2, cy - sy / 2, cy + sy / 2
        g = spec.gap_m
        if any(x0 < b[1] + g and b[0] < x1 + g and y0 < b[3] + g and b[2] < y1 + g for b in boxes):
            continue
        boxes.append((x0, x1, y0, y1))
        area += sx * sy
        out.append(
            {
                "center_xy": [_round(cx), _round(cy)],
                "size_xyz": [_round(sx), _round(sy), _round(tall)],
                "base_z": _round(base),
            }
        )
    return out


def _footprints(occluders: list[dict[str, Any]]) -> np.ndarray:
    """``(n, 4)`` bounds ``x0, x1, y0, y1`` of the occluders' footprints [m]."""
    rows = []
    for o in occluders:
        (cx, cy), (sx, sy) = o["center_xy"], o["size_xyz"][:2]
        rows.append((cx - sx / 2, cx + sx / 2, cy - sy / 2, cy + sy / 2))
    return np.array(rows, dtype=float).reshape(-1, 4)


def _point(
    rng: np.random.Generator,
    width: float,
    height: float,
    margin: float,
    key: str,
    ok: Callable[[float, float], bool],
) -> tuple[float, float]:
    lo_x, hi_x = min(margin, width / 2), max(width - margin, width / 2)
    lo_y, hi_y = min(margin, height / 2), max(height - margin, height / 2)
    for _ in range(_TRIES):
        x, y = _round(rng.uniform(lo_x, hi_x)), _round(rng.uniform(lo_y, hi_y))
        # strictly inside [0, width) x [0, height)
        x, y = min(x, width - 0.01), min(y, height - 0.01)
        if ok(x, y):
            return (x, y)
    raise ScenarioError(f"{key}: cannot place it on the map with the given spacing and margins")


def draw_scenario(data: Mapping[str, Any], seed: int, *, source: str = "") -> Scenario:
    """Draw one mission of a family document and validate it.

    Parameters
    ----------
    data : mapping
        The family's TOML document (a scenario without ``agents``, ``targets`` and
        ``occluders`` of its own would be drawn entirely; ones it lists are kept and the
        drawn ones added after them), with its ``[generate]`` table.
    seed : int
        Seed of the draw and of the run, ``>= 0``.
    source : str
        Where the document came from, for error messages.

    Returns
    -------
    Scenario
        The drawn mission, resolved; ``seed`` set, ``description`` saying which seed
        drew it.

    Raises
    ------
    ScenarioError
        A bad ``[generate]`` table or a family that cannot be drawn (the key named).
    """
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ScenarioError(f"seed: must be an integer >= 0, got {describe(seed)}")
    doc = copy.deepcopy(dict(data))
    spec = GenerateSpec.from_table(doc.pop("generate", {}), source)
    map_table = doc.get("map")
    if not isinstance(map_table, Mapping):
        raise ScenarioError(f"map: required table is missing (in {source or 'family'})")
    # read the map through the scenario reader's checks first (one agent is a stand-in)
    probe = {k: v for k, v in doc.items() if k not in ("agents", "targets", "occluders")}
    probe["agents"] = [{"start_xy": [0.0, 0.0], "altitude_m": 1.0}]
    width_height = scenario_from_document(probe, source=source).map
    width, height = width_height.width_m, width_height.height_m

    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(DRAW_STREAM,)))
    altitude = _round(_uniform(rng, spec.agents.altitude_m))
    occluders = list(doc.get("occluders", []))
    occluders += _draw_occluders(rng, spec.occluders, width, height, altitude)
    boxes = _footprints(occluders)

    agents = list(doc.get("agents", []))
    starts: list[tuple[float, float]] = []
    n_agents = _integer(rng, spec.agents.count)
    spacing = spec.agents.min_spacing_m
    for _ in range(n_agents):
        xy = _point(
            rng,
            width,
            height,
            spec.agents.margin_m,
            "generate.agents.min_spacing_m",
            lambda x, y: all(math.hypot(x - a, y - b) >= spacing for a, b in starts),
        )
        starts.append(xy)
        agents.append(
            {
                "name": f"uav{len(agents)}",
                "start_xy": list(xy),
                "altitude_m": altitude,
                "vehicle": spec.agents.vehicle,
                "controller": spec.agents.controller,
            }
        )

    def outside(x: float, y: float) -> bool:
        if not len(boxes):
            return True
        inside = (boxes[:, 0] <= x) & (x <= boxes[:, 1]) & (boxes[:, 2] <= y) & (y <= boxes[:, 3])
        return not bool(inside.any())

    targets = list(doc.get("targets", []))
    for _ in range(_integer(rng, spec.targets.count)):
        xy = _point(rng, width, height, spec.targets.margin_m, "generate.targets", outside)
        target: dict[str, Any] = {"start_xy": list(xy)}
        if rng.random() < spec.targets.moving_fraction:
            speed = _uniform(rng, spec.targets.speed_m_s)
            heading = math.radians(_uniform(rng, spec.targets.heading_deg))
            target["velocity_xy"] = [
                round(speed * math.cos(heading), 3),
                round(speed * math.sin(heading), 3),
            ]
        targets.append(target)

    doc["agents"], doc["targets"], doc["occluders"] = agents, targets, occluders
    doc["seed"] = int(seed)
    name = str(doc.get("name", "family"))
    described = str(doc.get("description", "")).strip()
    note = f"{name} drawn with seed {seed}"
    doc["description"] = f"{described} [{note}]" if described else note
    return scenario_from_document(doc, source=source, default_name=name)


#: Built-in families by name (the text of each file; ``summary`` its description).
FAMILIES: Registry[str] = text_registry("families", "scenario family")


def family_document(name_or_path: str | Path) -> tuple[dict[str, Any], str]:
    """The TOML document of a built-in family or of a family file, and its source name.

    Raises
    ------
    ScenarioError
        An unknown family (the message lists the built-ins), an unreadable or malformed
        file, or a file without a ``[generate]`` table.
    """
    data, source, name = named_document(name_or_path, FAMILIES, plural="families", word="family")
    if "generate" not in data:
        raise ScenarioError(f"generate: required table is missing (in {source})")
    data.setdefault("name", name)
    return data, source


def generate_family(
    name_or_path: str | Path, seed: int, settings: Mapping[str, Any] | None = None
) -> Scenario:
    """Draw the mission of a family for a seed.

    Parameters
    ----------
    name_or_path : str or Path
        A built-in family (``paper-random``, ``patrol-wide``, ``urban``) or a family file.
    seed : int
        Seed of the draw and of the run.
    settings : mapping of str to value, optional
        Dotted key paths set in the family document before drawing (e.g.
        ``{"generate.targets.count": [2, 2], "timing.duration_s": 60.0}``).

    Returns
    -------
    Scenario
    """
    data, source = family_document(name_or_path)
    for key, value in (settings or {}).items():
        root = key.split(".")[0].split("[")[0]
        if root in ("agents", "targets", "occluders"):
            raise ScenarioError(f"{key}: {root} are drawn; set them on the drawn scenario")
        # a family document has no fixed set of tables: any missing one is created
        set_path(data, key, value, new_table=lambda prefix: True)
    return draw_scenario(data, seed, source=source)
