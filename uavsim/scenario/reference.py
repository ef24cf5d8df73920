"""The scenario file format as Markdown, generated from the code.

Every key of a scenario file is a field of one of the frozen dataclasses that hold a
scenario: :class:`~uavsim.scenario.spec.Scenario` and the dataclasses it embeds
(``MapSpec``, ``TimingSpec``, ``AgentSpec``, :class:`uavsim.models.targets.TargetSpec`,
:class:`uavsim.models.scene.OccluderSpec`, ``SensorSpec`` with
:class:`uavsim.models.sensor.SensorParams`, ``PlannerSpec`` with each planner's options
dataclass from :data:`uavsim.planner.registry.PLANNERS`,
:class:`uavsim.scenario.tables.MetricsParams`, ``WindSpec``, ``OutputSpec``, and the
controllers' gain and weight dataclasses from
:data:`uavsim.control.registry.CONTROLLERS`). :func:`scenario_tables` walks them from
``Scenario`` down and takes

- each key's type and default from the dataclass field,
- its meaning and unit from the ``#:`` comment above the field (or an entry of the
  numpydoc ``Attributes`` section of the class docstring; the unit is the first
  ``[...]`` of the text, ``[-]`` for a pure number),
- its allowed names from the registries (built-in names only, so the text does not
  depend on the plug-ins installed),

so the text cannot drift from the code: a field without a docstring entry, or a number
without a unit, raises :class:`ReferenceError` (``tests/test_reference.py`` also
checks that the defaults shown are those the reader fills in, and that the README holds
this text verbatim). :func:`scenario_reference` renders it and ``uavsim reference
scenario`` prints it; the sweep file's reference (:mod:`uavsim.experiments.sweep.reference`)
documents its keys through :func:`key_index`.
"""

from __future__ import annotations

import dataclasses
import enum
import inspect
import re
import types
import typing
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

__all__ = [
    "KeyDoc",
    "ReferenceError",
    "TableDoc",
    "attribute_docs",
    "field_comments",
    "key_index",
    "problems",
    "scenario_reference",
    "scenario_tables",
]


class ReferenceError(ValueError):
    """A dataclass field the reference cannot document (no docstring entry, no unit)."""


@dataclass(frozen=True)
class KeyDoc:
    """One key of a table."""

    #: The key as written in the file.
    key: str
    #: Its TOML type (``"number"``, ``"array of 2 numbers"``, ...).
    type: str
    #: Its unit (``"m"``, ``"-"``), empty for strings and booleans.
    unit: str
    #: Markdown: the default as TOML text in backticks, ``required``, ``unset`` (no value: the
    #: meaning says what then) or a description of the reader's default.
    default: str
    #: Markdown: the allowed values when they are names (TOML text in backticks), and a note; empty
    #: otherwise.
    allowed: tuple[str, ...]
    #: What it is, from the docstring (Markdown).
    meaning: str
    #: The default value itself (``None`` for unset), :data:`NO_VALUE` when required or described
    #: in words.
    value: Any = None


#: :attr:`KeyDoc.value` of a key that has no default value of its own.
NO_VALUE: Any = dataclasses.MISSING


@dataclass(frozen=True)
class TableDoc:
    """One TOML table of the format.

    Attributes
    ----------
    keys : tuple of KeyDoc
    """

    #: ``""`` for the top level, else ``"[map]"``, ``"[[agents]]"``, ...
    header: str
    #: Dotted key path of its keys (``"agents"``; ``""`` for the top level).
    path: str
    #: One line: the dataclass's summary and whether the table is required.
    summary: str
    keys: tuple[KeyDoc, ...]
    #: When the table's keys depend on another key (``planner.name = "efe"``), else ``""``.
    qualifier: str = ""


# ---------------------------------------------------------------------------------------
# Docstrings
# ---------------------------------------------------------------------------------------

_SECTION_RULE = re.compile(r"^-{3,}$")
_ENTRY = re.compile(r"^([A-Za-z_][\w, ]*?)\s*:\s*(.+)$|^([A-Za-z_]\w*)$")
_UNIT = re.compile(r"\s*\[([^\[\],()]*(?:\([^\[\]()]*\)[^\[\],()]*)*)\]")


_FIELD = re.compile(r"^([A-Za-z_]\w*)\s*:")


def field_comments(cls: type) -> dict[str, str]:
    """Field name -> description, from the ``#:`` comment lines right above each field of
    the class body (those of its base classes first), joined by spaces."""
    out: dict[str, str] = {}
    for klass in reversed(cls.__mro__):
        if klass is object:
            continue
        try:
            lines = inspect.getsource(klass).splitlines()
        except (OSError, TypeError):  # built in, or defined where no source is kept
            continue
        start = next((k for k, ln in enumerate(lines) if ln.lstrip().startswith("class ")), 0)
        body = [ln for ln in lines[start + 1 :] if ln.strip()]
        indent = len(body[0]) - len(body[0].lstrip()) if body else 0
        pending: list[str] = []
        for line in body:
            text = line.strip()
            if text.startswith("#:"):
                pending.append(text[2:].strip())
                continue
            match = _FIELD.match(text)
            if pending and match and len(line) - len(line.lstrip()) == indent:
                out[match.group(1)] = " ".join(pending)
            pending = []
    return out


def attribute_docs(cls: type) -> dict[str, str]:
    """Field name -> description: the ``#:`` comment above the field
    (:func:`field_comments`), else its entry in the ``Attributes`` section of ``cls``'s
    docstring.

    An entry may name several fields (``width_m, height_m : float``); the description is
    its indented lines joined by spaces (empty when there are none).
    """
    return {**_section_docs(cls), **field_comments(cls)}


def _section_docs(cls: type) -> dict[str, str]:
    doc = inspect.getdoc(cls) or ""
    lines = doc.splitlines()
    out: dict[str, str] = {}
    k = 0
    while k < len(lines) and not (
        lines[k].strip() == "Attributes"
        and k + 1 < len(lines)
        and _SECTION_RULE.match(lines[k + 1].strip())
    ):
        k += 1
    k += 2
    names: list[str] = []
    text: list[str] = []

    def flush() -> None:
        for name in names:
            out[name] = " ".join(text).strip()

    while k < len(lines):
        line = lines[k]
        if k + 1 < len(lines) and _SECTION_RULE.match(lines[k + 1].strip()) and line.strip():
            break  # the next section
        if line and not line[0].isspace():
            flush()
            match = _ENTRY.match(line.strip())
            head = (match.group(1) or match.group(3)) if match else ""
            names = [n.strip() for n in head.split(",") if n.strip()]
            text = []
        elif line.strip():
            text.append(line.strip())
        k += 1
    flush()
    return out


def _markdown(text: str) -> str:
    """numpydoc/RST inline markup as Markdown, safe inside a table cell."""
    text = re.sub(r":(?:class|func|data|meth|mod|attr):`~?([^`]+)`", r"`\1`", text)
    text = re.sub(r"``([^`]+)``", r"`\1`", text)
    text = text.replace("`None`", "unset")  # TOML has no null: the key is left out
    return text.replace("|", "\\|")


def _split_unit(description: str) -> tuple[str, str]:
    """``("Extent [m]; ...", ) -> ("m", "Extent; ...")``: the first bracketed unit."""
    match = _UNIT.search(description)
    if match is None:
        return "", description
    meaning = description[: match.start()] + description[match.end() :]
    return match.group(1).strip(), re.sub(r"\s+([;,.])", r"\1", meaning).strip()


# ---------------------------------------------------------------------------------------
# Types and defaults
# ---------------------------------------------------------------------------------------


def _optional(tp: Any) -> tuple[Any, bool]:
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(args) == 1:
            return args[0], True
    return tp, False


_SCALARS: dict[Any, str] = {float: "number", int: "integer", bool: "boolean", str: "string"}


def _toml_type(tp: Any) -> str:
    tp, _ = _optional(tp)
    if tp in _SCALARS:
        return _SCALARS[tp]
    if isinstance(tp, type) and issubclass(tp, enum.Enum):
        return "string"
    if typing.get_origin(tp) is tuple:
        args = typing.get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            inner = args[0]
            if typing.get_origin(inner) is tuple:
                n = len(typing.get_args(inner))
                return "array of [x, y] pairs" if n == 2 else f"array of {n}-arrays"
            return f"array of {_toml_type(inner)}s"
        if all(a is args[0] for a in args):
            return f"array of {len(args)} {_toml_type(args[0])}s"
    if typing.get_origin(tp) in (Mapping, dict) or tp in (Mapping, dict):
        return "table"
    return getattr(tp, "__name__", str(tp))


def _is_numeric(tp: Any) -> bool:
    tp, _ = _optional(tp)
    if tp in (float, int):
        return True
    if typing.get_origin(tp) is tuple:
        return all(_is_numeric(a) for a in typing.get_args(tp) if a is not Ellipsis)
    return False


def toml_text(value: Any) -> str:
    """A value as TOML text (``None`` as ``unset``)."""
    if value is None:
        return "unset"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, enum.Enum):
        return toml_text(value.value)
    if isinstance(value, int | float):
        return repr(value)
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, tuple | list):
        return "[" + ", ".join(toml_text(v) for v in value) + "]"
    if isinstance(value, Mapping):
        return "{}" if not value else "a table"
    return repr(value)


def _default(f: dataclasses.Field[Any]) -> Any:
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return dataclasses.MISSING


# ---------------------------------------------------------------------------------------
# What the registries and the reader add
# ---------------------------------------------------------------------------------------


def _builtin(registry: Any) -> tuple[str, ...]:
    return tuple(n for n in registry.names() if registry.entry(n).source == "built-in")


def _allowed_names() -> dict[tuple[str, str], Callable[[], Sequence[str]]]:
    """(class name, field) -> the allowed names, from the registries and name tables."""
    from uavsim.control.registry import CONTROLLERS
    from uavsim.models.quadrotor import VEHICLES
    from uavsim.models.sensor import DETECTION_MODELS
    from uavsim.planner._checks import TOPOLOGIES
    from uavsim.planner.ergodic import DENSITIES
    from uavsim.planner.registry import PLANNERS
    from uavsim.scenario.read import LIKELIHOODS
    from uavsim.scenario.tables import TICK_POLICIES

    return {
        ("MapSpec", "topology"): lambda: TOPOLOGIES,
        ("AgentSpec", "vehicle"): lambda: _builtin(VEHICLES),
        ("AgentSpec", "controller"): lambda: _builtin(CONTROLLERS),
        ("AgentDraw", "vehicle"): lambda: _builtin(VEHICLES),
        ("AgentDraw", "controller"): lambda: _builtin(CONTROLLERS),
        ("PlannerSpec", "name"): lambda: _builtin(PLANNERS),
        ("PlannerSpec", "likelihood"): lambda: LIKELIHOODS,
        ("PlannerSpec", "tick_policy"): lambda: TICK_POLICIES,
        ("SensorParams", "detection"): lambda: DETECTION_MODELS,
        ("ErgodicOptions", "density"): lambda: DENSITIES,
    }


#: (class name, field) -> the default the reader gives a key the dataclass requires.
READER_DEFAULTS: dict[tuple[str, str], str] = {
    ("Scenario", "name"): "the file's name without `.toml`",
    ("AgentSpec", "name"): '`"uav0"`, `"uav1"`, ... by position',
}

#: (class name, field) -> a note after the allowed names.
ALLOWED_NOTES: dict[tuple[str, str], str] = {
    ("PlannerSpec", "name"): "or a plug-in's (`uavsim list planners`)",
}


# ---------------------------------------------------------------------------------------
# Walking the dataclasses
# ---------------------------------------------------------------------------------------


#: Problems found by the walk when collecting them (:func:`problems`), else ``None``.
_COLLECTED: list[str] | None = None


def _problem(message: str) -> None:
    if _COLLECTED is None:
        raise ReferenceError(message)
    _COLLECTED.append(message)


def problems() -> list[str]:
    """Every field the reference cannot document (no docstring entry, a number without a
    unit), instead of stopping at the first; empty when the format is fully documented."""
    global _COLLECTED
    _COLLECTED = []
    try:
        scenario_tables()
        return list(_COLLECTED)
    finally:
        _COLLECTED = None


def _keys(
    cls: type,
    allowed: Mapping[tuple[str, str], Callable[[], Sequence[str]]],
    only: set[str] | None = None,
) -> list[KeyDoc]:
    """The keys of one table read as the dataclass ``cls`` (its fields in ``only``, or
    all); fields that are dataclasses themselves are flattened into the same table
    (``[sensor]`` holds ``SensorParams``); tables of options (mapping fields) are
    documented separately."""
    hints = typing.get_type_hints(cls)
    docs = attribute_docs(cls)
    keys: list[KeyDoc] = []
    for f in dataclasses.fields(cls):
        if only is not None and f.name not in only:
            continue
        tp = hints[f.name]
        if dataclasses.is_dataclass(tp):
            keys.extend(_keys(tp, allowed))  # type: ignore[arg-type]
            continue
        if f.name not in docs or not docs[f.name]:
            _problem(
                f"{cls.__name__}.{f.name}: no description (a #: comment above the field) in "
                f"{cls.__module__}.{cls.__name__}"
            )
            continue
        bare, _ = _optional(tp)
        if typing.get_origin(bare) in (Mapping, dict) or bare in (Mapping, dict):
            continue
        unit, meaning = _split_unit(docs[f.name])
        if _is_numeric(tp) and not unit:
            _problem(
                f"{cls.__name__}.{f.name}: a number without a unit in [brackets] in "
                f"{cls.__module__}.{cls.__name__}"
            )
        where = (cls.__name__, f.name)
        value = _default(f)
        if where in READER_DEFAULTS:
            default, value = READER_DEFAULTS[where], NO_VALUE
        elif value is dataclasses.MISSING:
            default = "required"
        elif value is None:
            default = "unset"
        else:
            default = f"`{toml_text(value)}`"
        names: tuple[str, ...] = ()
        if where in allowed:
            names = tuple(toml_text(n) for n in allowed[where]())
        elif isinstance(bare, type) and issubclass(bare, enum.Enum):
            names = tuple(toml_text(m.value) for m in bare)
        elif bare is bool:
            names = ("true", "false")
        names = tuple(f"`{n}`" for n in names)
        if where in ALLOWED_NOTES:
            names = (*names, ALLOWED_NOTES[where])
        keys.append(
            KeyDoc(
                key=f.name,
                type=_toml_type(tp),
                unit=unit if unit or _is_numeric(tp) else "",
                default=default,
                allowed=names,
                meaning=_markdown(meaning),
                value=value,
            )
        )
    return keys


def _summary(cls: type) -> str:
    doc = inspect.getdoc(cls) or ""
    return _markdown(doc.strip().splitlines()[0]) if doc.strip() else ""


def _planner_option_tables(
    allowed: Mapping[tuple[str, str], Callable[[], Sequence[str]]],
) -> tuple[list[TableDoc], list[str]]:
    """One table per built-in planner with options; the names of those without."""
    from uavsim.planner.registry import PLANNERS

    tables: list[TableDoc] = []
    without: list[str] = []
    for name in _builtin(PLANNERS):
        options = PLANNERS.get(name).options
        if options is None or not dataclasses.fields(options):
            without.append(name)
            continue
        tables.append(
            TableDoc(
                header="[planner.options]",
                path="planner.options",
                summary=_summary(options),
                keys=tuple(_keys(options, allowed)),
                qualifier=f'planner.name = "{name}"',
            )
        )
    return tables, without


def _controller_tables(
    allowed: Mapping[tuple[str, str], Callable[[], Sequence[str]]],
) -> list[TableDoc]:
    """``[controller.NAME.TABLE]`` per built-in controller; defaults per vehicle."""
    from uavsim.control.registry import CONTROLLERS
    from uavsim.models.quadrotor import VEHICLES

    vehicles = _builtin(VEHICLES)
    tables: list[TableDoc] = []
    for name in _builtin(CONTROLLERS):
        kind = CONTROLLERS.get(name)
        keys = []
        for key in _keys(kind.tuning, allowed):
            values = {v: getattr(kind.defaults.get(v, kind.tuning()), key.key) for v in vehicles}
            first = values[vehicles[0]]
            default = f"`{toml_text(first)}`"
            others = [f"{v}: `{toml_text(x)}`" for v, x in values.items() if x != first]
            if others:
                default = f"{default} ({vehicles[0]}; {', '.join(others)})"
            keys.append(dataclasses.replace(key, default=default, value=first))
        tables.append(
            TableDoc(
                header=f"[controller.{name}.{kind.table}]",
                path=f"controller.{name}.{kind.table}",
                summary=(
                    f"Tuned {kind.table} of the `{name}` controller for every agent that "
                    f"flies it (what `uavsim tune --optimize` prints); a key left out keeps "
                    f"the vehicle preset's default. {_summary(kind.tuning)}"
                ),
                keys=tuple(keys),
            )
        )
    return tables


def scenario_tables() -> list[TableDoc]:
    """Every table of a scenario file, in the order a file is usually written.

    Raises
    ------
    ReferenceError
        A field without a docstring entry, or a number without a unit.
    """
    from uavsim.scenario.spec import Scenario

    allowed = _allowed_names()
    hints = typing.get_type_hints(Scenario)
    top: list[dataclasses.Field[Any]] = []
    tables: list[tuple[dataclasses.Field[Any], type, bool]] = []
    for f in dataclasses.fields(Scenario):
        tp = hints[f.name]
        if dataclasses.is_dataclass(tp):
            tables.append((f, tp, False))  # type: ignore[arg-type]
        elif typing.get_origin(tp) is tuple and dataclasses.is_dataclass(typing.get_args(tp)[0]):
            tables.append((f, typing.get_args(tp)[0], True))
        elif typing.get_origin(tp) in (Mapping, dict):
            continue  # [controller.*] below
        else:
            top.append(f)
    top_keys = _keys(Scenario, allowed, {f.name for f in top})
    out = [
        TableDoc(
            header="",
            path="",
            summary="Keys before the first table.",
            keys=tuple(top_keys),
        )
    ]
    order = ("map", "timing", "agents", "targets", "occluders", "sensor", "planner")
    tables.sort(key=lambda t: order.index(t[0].name) if t[0].name in order else len(order))
    for f, cls, repeated in tables:
        required = _default(f) is dataclasses.MISSING
        header = f"[[{f.name}]]" if repeated else f"[{f.name}]"
        if repeated:
            note = f" One `{header}` table each" + ("; at least one." if required else ".")
        else:
            note = " Required." if required else " Optional; every key has a default."
        out.append(
            TableDoc(
                header=header,
                path=f.name,
                summary=_summary(cls) + note,
                keys=tuple(_keys(cls, allowed)),
            )
        )
        if f.name == "planner":
            option_tables, without = _planner_option_tables(allowed)
            names = ", ".join(f"`{n}`" for n in without)
            out.extend(
                dataclasses.replace(
                    t,
                    summary=t.summary
                    + " The table belongs to the named planner; planners without options "
                    + f"({names}) take an empty table.",
                )
                for t in option_tables
            )
    out.extend(_controller_tables(allowed))
    out.extend(_generate_tables(allowed))
    return out


def _generate_tables(
    allowed: Mapping[tuple[str, str], Callable[[], Sequence[str]]],
) -> list[TableDoc]:
    """``[generate.agents]``, ``[generate.targets]``, ``[generate.occluders]``: the tables
    of a scenario family (a scenario file with a ``[generate]`` table, without agents,
    targets or occluders), from :class:`uavsim.scenario.generate.GenerateSpec`."""
    from uavsim.scenario.generate import GenerateSpec

    hints = typing.get_type_hints(GenerateSpec)
    family = (
        " A table of a scenario family only (a scenario file with a `[generate]` table "
        "and no `[[agents]]`, `[[targets]]` or `[[occluders]]`: each seed draws them); "
        "optional, every key has a default."
    )
    return [
        TableDoc(
            header=f"[generate.{f.name}]",
            path=f"generate.{f.name}",
            summary=_summary(hints[f.name]) + family,
            keys=tuple(_keys(hints[f.name], allowed)),
        )
        for f in dataclasses.fields(GenerateSpec)
    ]


def key_index(tables: Sequence[TableDoc] | None = None) -> dict[str, KeyDoc]:
    """Dotted key path (``"timing.duration_s"``, ``"agents.altitude_m"``) -> its entry.

    Keys of the per-planner ``[planner.options]`` tables are listed once (the first
    planner that has them).
    """
    index: dict[str, KeyDoc] = {}
    for table in scenario_tables() if tables is None else tables:
        for key in table.keys:
            path = f"{table.path}.{key.key}" if table.path else key.key
            index.setdefault(path, key)
    return index


# ---------------------------------------------------------------------------------------
# Markdown
# ---------------------------------------------------------------------------------------


def _table_markdown(table: TableDoc) -> list[str]:
    title = f"`{table.header}`" if table.header else "Top level"
    if table.qualifier:
        title += f" with `{table.qualifier}`"
    lines = [f"### {title}", "", table.summary, ""]
    lines.append("| key | type | unit | default | allowed | meaning |")
    lines.append("| --- | --- | --- | --- | --- | --- |")
    for k in table.keys:
        allowed = ", ".join(k.allowed).replace("|", "\\|")
        lines.append(
            f"| `{k.key}` | {k.type} | {k.unit} | {k.default} | {allowed} | {k.meaning} |"
        )
    lines.append("")
    return lines


def scenario_reference() -> str:
    """The scenario file format as Markdown (what ``uavsim reference scenario`` prints)."""
    from uavsim.scenario.load import SCENARIOS

    builtins = ", ".join(f"`{n}`" for n in _builtin(SCENARIOS))
    lines = [
        "## Scenario file format",
        "",
        "A scenario is a TOML file; `uavsim run FILE` flies it, and the built-in ones "
        f"({builtins}; `uavsim list scenarios`) are in `uavsim/scenario/builtin/`. "
        "Unknown keys are errors. A key marked *required* must be given; every other "
        "key may be left out and takes the default shown (*unset*: no value, the "
        "meaning says what happens then). Units are in the *unit* column (`-`: a pure "
        "number); positions and velocities are east-north (ENU) in metres on the map, "
        "whose corner `(0, 0)` is south-west. Each run folder's `scenario.toml` is the "
        "resolved scenario: every key with its value.",
        "",
        "This section is generated from the code (`uavsim reference scenario` prints it).",
        "",
    ]
    for table in scenario_tables():
        lines.extend(_table_markdown(table))
    return "\n".join(lines).rstrip() + "\n"
