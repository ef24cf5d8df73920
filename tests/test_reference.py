"""The scenario and sweep file formats: generated from the dataclasses, complete,
faithful to the readers, and held verbatim by the reference pages of the docs (docs/reference).

After a change of a documented dataclass, a registry or this generator, the docs'
blocks are rewritten with::

    UAVSIM_UPDATE_README=1 .venv/bin/python -m pytest tests/test_reference.py
"""

from __future__ import annotations

import dataclasses
import os
import re
import tomllib
import typing
from pathlib import Path

import pytest

from uavsim.experiments.sweep.reference import sweep_reference
from uavsim.scenario import load_scenario, scenario_from_dict, scenario_to_dict
from uavsim.scenario.reference import (
    NO_VALUE,
    ReferenceError,
    attribute_docs,
    key_index,
    problems,
    scenario_reference,
    scenario_tables,
)

DOCS = Path(__file__).resolve().parent.parent / "docs" / "reference"
#: the page that holds each generated reference
PAGES = {"scenario": DOCS / "scenario-format.md", "sweep": DOCS / "sweep-format.md"}
BLOCK = re.compile(
    r"(<!-- BEGIN uavsim reference (?P<what>\w+)[^\n]*-->\n)(?P<body>.*?)"
    r"(<!-- END uavsim reference (?P=what) -->)",
    flags=re.S,
)
GENERATORS = {"scenario": scenario_reference, "sweep": sweep_reference}


def _blocks(text: str) -> dict[str, str]:
    return {m.group("what"): m.group("body") for m in BLOCK.finditer(text)}


def test_the_docs_hold_both_references_verbatim() -> None:
    for what, page in PAGES.items():
        text = page.read_text(encoding="utf-8")
        if os.environ.get("UAVSIM_UPDATE_README") == "1":
            new = BLOCK.sub(
                lambda m: m.group(1) + GENERATORS[m.group("what")]() + m.group(4), text
            )
            page.write_text(new, encoding="utf-8")
            continue
        blocks = _blocks(text)
        assert set(blocks) == {what}, page
        assert blocks[what] == GENERATORS[what](), (
            f"{page.name}: the {what} reference is stale: regenerate it with "
            "UAVSIM_UPDATE_README=1 python -m pytest tests/test_reference.py"
        )
    if os.environ.get("UAVSIM_UPDATE_README") == "1":
        pytest.skip("the docs' reference blocks rewritten")


def _dataclasses_walked() -> list[type]:
    """Every dataclass whose fields are keys of a scenario file."""
    from uavsim.control.registry import CONTROLLERS
    from uavsim.planner.registry import PLANNERS
    from uavsim.scenario.spec import Scenario

    seen: list[type] = []

    def walk(cls: type) -> None:
        if cls in seen:
            return
        seen.append(cls)
        for tp in typing.get_type_hints(cls).values():
            for candidate in (tp, *typing.get_args(tp)):
                if dataclasses.is_dataclass(candidate):
                    walk(candidate)  # type: ignore[arg-type]

    walk(Scenario)
    for name in PLANNERS.names():
        if PLANNERS.entry(name).source == "built-in" and PLANNERS.get(name).options:
            walk(PLANNERS.get(name).options)
    for name in CONTROLLERS.names():
        walk(CONTROLLERS.get(name).tuning)
    return seen


def test_every_field_of_every_scenario_dataclass_has_an_entry_with_a_unit() -> None:
    assert problems() == []
    walked = _dataclasses_walked()
    names = {c.__name__ for c in walked}
    # the dataclasses the issue names are all reached
    assert {
        "Scenario", "MapSpec", "TimingSpec", "AgentSpec", "TargetSpec", "OccluderSpec",
        "SensorSpec", "SensorParams", "PlannerSpec", "MetricsParams", "WindSpec",
        "OutputSpec", "EfeOptions", "GreedyOptions", "PIDGains", "LQRWeights",
    } <= names  # fmt: skip
    for cls in walked:
        docs = attribute_docs(cls)
        for f in dataclasses.fields(cls):
            assert docs.get(f.name), f"{cls.__name__}.{f.name} has no docstring entry"


def test_a_field_without_an_entry_or_a_unit_stops_the_generator() -> None:
    from uavsim.scenario import reference

    @dataclasses.dataclass(frozen=True)
    class Bad:
        """A table."""

        #: How fast, but no unit.
        speed_m_s: float = 1.0
        undocumented: int = 2

    with pytest.raises(ReferenceError, match=r"Bad\.undocumented: no description"):
        reference._keys(Bad, {}, {"undocumented"})
    with pytest.raises(ReferenceError, match=r"Bad\.speed_m_s: a number without a unit"):
        reference._keys(Bad, {}, {"speed_m_s"})


def test_attribute_docs_reads_numpydoc() -> None:
    @dataclasses.dataclass
    class Doc:
        """Summary.

        Attributes
        ----------
        a, b : float
            Two sides [m], on
            two lines.
        c : str

        Notes
        -----
        d : not an attribute
        """

    both = "Two sides [m], on two lines."
    assert attribute_docs(Doc) == {"a": both, "b": both, "c": ""}


def _minimal() -> dict:
    return {
        "map": {"width_m": 100.0, "height_m": 80.0},
        "timing": {"duration_s": 1.0, "planner_hz": 5.0},
        "agents": [{"start_xy": [10.0, 10.0], "altitude_m": 30.0}],
        "targets": [{"start_xy": [50.0, 50.0]}],
        "occluders": [{"center_xy": [20.0, 20.0], "size_xyz": [5.0, 5.0, 10.0]}],
    }


def _resolved_keys(doc: dict, prefix: str = "") -> dict[str, object]:
    """Dotted path -> value of every key of a resolved scenario document."""
    out: dict[str, object] = {}
    for key, value in doc.items():
        path = f"{prefix}.{key}" if prefix else key
        if isinstance(value, dict):
            out.update(_resolved_keys(value, path))
        elif isinstance(value, list) and value and isinstance(value[0], dict):
            out.update(_resolved_keys(value[0], path))
        else:
            out[path] = value
    return out


def test_documented_defaults_are_the_readers_and_every_resolved_key_is_documented() -> None:
    index = key_index()
    scenario = scenario_from_dict(_minimal(), default_name="mini")
    resolved = _resolved_keys(scenario_to_dict(scenario))
    # every key the reader fills in is documented ...
    assert set(resolved) - set(index) == set()
    # ... with the default the reader gave it
    given = set(_resolved_keys(_minimal()))
    for path, value in resolved.items():
        entry = index[path]
        if path in given or entry.value is NO_VALUE:
            continue
        expected = list(entry.value) if isinstance(entry.value, tuple) else entry.value
        assert value == expected, path
    # keys whose default the reader computes: documented in words, checked here
    assert scenario.name == "mini" and "file's name" in index["name"].default
    assert scenario.agents[0].name == "uav0" and '"uav0"' in index["agents.name"].default
    # unset keys are left out of the resolved scenario
    assert index["planner.step_m"].default == "unset" and "planner.step_m" not in resolved


def test_every_documented_key_is_accepted_by_the_reader() -> None:
    """A document that sets every documented key to its default reads back."""
    doc = _minimal()
    for table in scenario_tables():
        if table.qualifier or table.path.startswith(("controller", "generate")):
            continue
        for key in table.keys:
            if key.value is NO_VALUE or key.value is None or key.default == "required":
                continue
            value = list(key.value) if isinstance(key.value, tuple) else key.value
            if not table.path:
                doc[key.key] = value
            elif table.header.startswith("[["):
                doc[table.path][0][key.key] = value
            else:
                doc.setdefault(table.path, {})[key.key] = value
    doc["planner"]["name"] = "efe"
    efe = next(t for t in scenario_tables() if t.qualifier == 'planner.name = "efe"')
    doc["planner"]["options"] = {
        k.key: list(k.value) if isinstance(k.value, tuple) else k.value
        for k in efe.keys
        if k.value is not None
    }
    pid = next(t for t in scenario_tables() if t.header == "[controller.pid.gains]")
    doc["controller"] = {"pid": {"gains": {k.key: k.value for k in pid.keys}}}
    scenario = scenario_from_dict(doc)
    assert scenario.planner.options["n_headings"] == 16


def test_every_documented_generate_key_is_accepted_by_the_family_reader() -> None:
    """A family's ``[generate]`` with every documented key at its default reads back as
    the defaults (the family reader refuses a key it does not know), and its three tables
    are documented."""
    from uavsim.scenario.generate import GenerateSpec

    tables = [t for t in scenario_tables() if t.path.startswith("generate.")]
    assert [t.header for t in tables] == [
        "[generate.agents]",
        "[generate.targets]",
        "[generate.occluders]",
    ]
    table = {
        t.path.split(".")[1]: {
            k.key: list(k.value) if isinstance(k.value, tuple) else k.value for k in t.keys
        }
        for t in tables
    }
    assert GenerateSpec.from_table(table) == GenerateSpec()
    # and a documented key set off its default is read as that value
    table["targets"]["moving_fraction"] = 0.9
    assert GenerateSpec.from_table(table).targets.moving_fraction == 0.9


def test_allowed_names_come_from_the_registries() -> None:
    from uavsim.control.registry import CONTROLLERS
    from uavsim.models.quadrotor import VEHICLES
    from uavsim.planner.registry import PLANNERS, register_planner

    index = key_index()
    assert index["agents.vehicle"].allowed == tuple(f'`"{n}"`' for n in VEHICLES.names())
    assert index["agents.controller"].allowed == tuple(f'`"{n}"`' for n in CONTROLLERS.names())
    names = [a for a in index["planner.name"].allowed if a.startswith("`")]
    assert names == [f'`"{n}"`' for n in PLANNERS.names()]
    assert index["map.topology"].allowed == ('`"square"`', '`"hex"`')

    class Nothing:
        def reset(self, grid, n_agents, rng):  # pragma: no cover - never flown
            pass

    register_planner("zz-test-only", Nothing, summary="test")
    try:
        # a planner registered by code is not a built-in: the text does not change
        assert '"zz-test-only"' not in scenario_reference()
    finally:
        PLANNERS.unregister("zz-test-only")


def test_sweep_reference_short_names_and_keys_match_the_sweep_reader() -> None:
    from uavsim.errors import ConfigError
    from uavsim.experiments.sweep import SUMMARY_METRICS, sweep_spec_from_dict
    from uavsim.experiments.sweep.reference import SWEEP_KEYS
    from uavsim.scenario.keypath import ALIASES

    text = sweep_reference()
    for short, path in ALIASES.items():
        assert f"| `{short}` | `{path}` |" in text
    for metric in SUMMARY_METRICS:
        assert f"| `{metric}` |" in text
    with pytest.raises(ConfigError) as err:
        sweep_spec_from_dict({"sweep": {"scenario": ["quick"]}, "extra": 1})
    allowed = re.search(r"allowed: ([\w, ]+)\)", str(err.value)).group(1).split(", ")
    assert [k.strip("[]") for k, *_ in SWEEP_KEYS] == allowed
    # the example in the text is a valid sweep of 12 runs whose scenarios load
    example = re.search(r"```toml\n(.*?)```", text, flags=re.S).group(1)
    spec = sweep_spec_from_dict(tomllib.loads(example))
    assert len(spec.jobs()) == 12
    load_scenario(spec.jobs()[0].scenario)


def test_cli_prints_the_references(capsys: pytest.CaptureFixture[str]) -> None:
    from uavsim.cli import main

    assert main(["reference", "scenario"]) == 0
    assert capsys.readouterr().out == scenario_reference()
    assert main(["reference", "sweep"]) == 0
    assert capsys.readouterr().out == sweep_reference()
