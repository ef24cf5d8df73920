"""``uavsim list [KIND]``: the names a scenario or option accepts, from the registries.

Scenarios, scenario families, planners, controllers and vehicles, each name with its
one-line summary (and where it comes from when it is not built in: a plug-in's
distribution, or code).
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from uavsim.cli._options import add_json

if TYPE_CHECKING:  # the registry module is imported only when a kind is listed
    from uavsim.models.registry import Registry


def _entries(registry: Registry[Any]) -> list[tuple[str, str, str]]:
    """``(name, summary, source)`` of every name of a registry, in its order."""
    return [(n, registry.entry(n).summary, registry.entry(n).source) for n in registry]


def _scenarios() -> list[tuple[str, str, str]]:
    from uavsim.scenario import SCENARIOS

    return _entries(SCENARIOS)


def _families() -> list[tuple[str, str, str]]:
    from uavsim.scenario.generate import FAMILIES

    return _entries(FAMILIES)


def _planners() -> list[tuple[str, str, str]]:
    from uavsim.planner.registry import PLANNERS, planner_summary

    # a planner's summary may come from its factory's docstring, not the registry entry
    return [(n, planner_summary(n), PLANNERS.entry(n).source) for n in PLANNERS]


def _controllers() -> list[tuple[str, str, str]]:
    from uavsim.control.registry import CONTROLLERS

    return _entries(CONTROLLERS)


def _vehicles() -> list[tuple[str, str, str]]:
    from uavsim.models.quadrotor import VEHICLES

    return _entries(VEHICLES)


#: kind -> the ``(name, summary, source)`` of every registered name, in registry order.
KINDS: dict[str, Callable[[], list[tuple[str, str, str]]]] = {
    "scenarios": _scenarios,
    "families": _families,
    "planners": _planners,
    "controllers": _controllers,
    "vehicles": _vehicles,
}


def configure_parser(parser: argparse.ArgumentParser) -> None:
    """Options of ``uavsim list``."""
    parser.add_argument(
        "kind",
        nargs="?",
        choices=tuple(KINDS),
        default=None,
        help="only this kind (default: all five)",
    )
    add_json(parser)


def listing(kinds: list[str]) -> dict[str, list[dict[str, Any]]]:
    """``{kind: [{"name", "summary", "source"}, ...]}`` for the given kinds."""
    return {
        kind: [{"name": n, "summary": s, "source": src} for n, s, src in KINDS[kind]()]
        for kind in kinds
    }


def format_listing(table: dict[str, list[dict[str, Any]]]) -> str:
    """The plain-text form: a heading per kind, one indented line per name."""
    lines: list[str] = []
    for kind, entries in table.items():
        if lines:
            lines.append("")
        lines.append(f"{kind}:")
        width = max((len(e["name"]) for e in entries), default=0)
        for e in entries:
            source = "" if e["source"] == "built-in" else f" ({e['source']})"
            lines.append(f"  {e['name']:{width}s}  {e['summary']}{source}".rstrip())
    return "\n".join(lines) + "\n"


def run_command(args: argparse.Namespace) -> int:
    """Print the names."""
    table = listing([args.kind] if args.kind else list(KINDS))
    if args.json:
        print(json.dumps(table))
    else:
        print(format_listing(table), end="")
    return 0
