"""Frozen option dataclasses from plain mappings (TOML tables), generically.

:func:`from_mapping` builds any frozen dataclass of options (a sensor, the metrics, a
planner's options) from a mapping of field names to TOML-like values, by the fields'
annotated types: ``float`` (an int is accepted), ``int``, ``bool``, ``str``, a
``StrEnum``, ``tuple[float, ...]`` or ``tuple[float, float]`` (from a list), and any of
these ``| None`` (a missing key keeps the default; TOML has no null). The dataclass's own
``__post_init__`` then checks the values; every error is a ``ValueError`` whose message
starts with the field name, so that a caller can prefix the key path
(``"sensor.fov_deg: must be > 0, got -3"``).

Pure Python; no PyBullet.
"""

from __future__ import annotations

import dataclasses
import enum
import json
import math
import operator
import types
import typing
from collections.abc import Callable, Mapping, Sequence
from typing import Any, TypeVar

__all__ = [
    "NoOptions",
    "check_bounds",
    "check_choice",
    "describe",
    "field_types",
    "from_mapping",
    "take_options",
    "to_mapping",
]


@dataclasses.dataclass(frozen=True)
class NoOptions:
    """The options of a component that takes none (its options table must be empty)."""


T = TypeVar("T")


def describe(value: Any) -> str:
    """Short text for a bad value: its TOML-ish spelling (or its kind for big ones)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float):
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, Mapping):
        return "a table"
    if isinstance(value, list | tuple):
        text = json.dumps(list(value), default=str)
        return text if len(text) <= 40 else "an array"
    return type(value).__name__


def field_types(cls: type) -> dict[str, Any]:
    """The resolved annotation of every field of a dataclass ``cls``."""
    hints = typing.get_type_hints(cls)
    return {f.name: hints[f.name] for f in dataclasses.fields(cls)}


def _optional(tp: Any) -> tuple[Any, bool]:
    """``(X, True)`` for ``X | None``, else ``(tp, False)``."""
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(args) == 1 and len(typing.get_args(tp)) == 2:
            return args[0], True
    return tp, False


def _number(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ValueError(f"{name}: must be a number, got {describe(value)}")
    number = float(value)
    if not math.isfinite(number):
        raise ValueError(f"{name}: must be a finite number, got {describe(value)}")
    return number


def _coerce(name: str, tp: Any, value: Any) -> Any:
    inner, optional = _optional(tp)
    if value is None and optional:
        return None
    tp = inner
    if tp is float:
        return _number(name, value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ValueError(f"{name}: must be an integer, got {describe(value)}")
        return int(value)
    if tp is bool:
        if not isinstance(value, bool):
            raise ValueError(f"{name}: must be true or false, got {describe(value)}")
        return value
    if isinstance(tp, type) and issubclass(tp, enum.Enum):
        try:
            return tp(value)
        except ValueError:
            options = ", ".join(json.dumps(m.value) for m in tp)
            raise ValueError(f"{name}: must be one of {options}, got {describe(value)}") from None
    if tp is str:
        if not isinstance(value, str):
            raise ValueError(f"{name}: must be a string, got {describe(value)}")
        return value
    if typing.get_origin(tp) is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, list | tuple):
            raise ValueError(f"{name}: must be an array, got {describe(value)}")
        if len(args) == 2 and args[1] is Ellipsis:
            if not value:
                raise ValueError(f"{name}: must be a non-empty array, got {describe(value)}")
            return tuple(_coerce(f"{name}[{k}]", args[0], v) for k, v in enumerate(value))
        if len(value) != len(args):
            raise ValueError(f"{name}: must be an array of {len(args)}, got {describe(value)}")
        return tuple(
            _coerce(f"{name}[{k}]", a, v) for k, (a, v) in enumerate(zip(args, value, strict=True))
        )
    return value  # a type this reader does not know: the dataclass checks it


def from_mapping(
    cls: type[T], values: Mapping[str, Any], *, what: str = "option", owner: str = ""
) -> T:
    """Build the frozen dataclass ``cls`` from ``values`` (missing keys: defaults).

    Parameters
    ----------
    cls : type
        A dataclass whose fields all have defaults (or are given in ``values``).
    values : mapping of str to value
        Field name to TOML-like value.
    what : str
        What a key is, for the unknown-key message (``"option"``, ``"key"``).
    owner : str
        Whose keys they are, for that message (``"planner 'aif'"``).

    Raises
    ------
    ValueError
        An unknown key (``"x: unknown option (known: a, b)"``), a value of the wrong
        type, or one the dataclass rejects; the message starts with the field name.
    """
    if not isinstance(values, Mapping):
        raise ValueError(f"must be a table, got {describe(values)}")
    types_ = field_types(cls)
    unknown = sorted(set(values) - set(types_))
    if unknown:
        known = f"known: {', '.join(types_)}" if types_ else "it takes none"
        of = f" of {owner}" if owner else ""
        raise ValueError(f"{unknown[0]}: unknown {what}{of} ({known})")
    clean = {name: _coerce(name, types_[name], value) for name, value in values.items()}
    try:
        return cls(**clean)
    except TypeError as exc:  # a required field missing
        raise ValueError(str(exc)) from None


def to_mapping(instance: Any) -> dict[str, Any]:
    """Field name to value of an options dataclass (tuples as lists, enums as values,
    ``None`` left out: TOML has no null)."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(instance):
        value = getattr(instance, f.name)
        if value is None:
            continue
        if isinstance(value, enum.Enum):
            value = value.value
        elif isinstance(value, tuple):
            value = list(value)
        out[f.name] = value
    return out


def take_options(cls: type[T], options: T | None, fields: Mapping[str, Any]) -> T:
    """A component's options: the validated instance it was handed, or one built from
    keyword fields when it is constructed directly.

    The registries validate a table once (:func:`from_mapping`) and hand the instance over;
    a constructor calls this so that it never validates again.

    Parameters
    ----------
    cls : type
        The options dataclass.
    options : cls or None
        The validated instance, if handed over.
    fields : mapping
        Keyword fields of a direct construction (empty when ``options`` is given).

    Raises
    ------
    TypeError
        Both an instance and fields, or an instance of another type.
    ValueError
        A bad field (from the dataclass's own checks).
    """
    if options is None:
        return cls(**fields)
    if fields:
        raise TypeError(
            f"pass either an options instance or its fields, not both: {sorted(fields)}"
        )
    if not isinstance(options, cls):
        raise TypeError(f"options: expected {cls.__name__}, got {type(options).__name__}")
    return options


_COMPARISONS: dict[str, Callable[[Any, Any], bool]] = {
    ">": operator.gt,
    ">=": operator.ge,
    "<": operator.lt,
    "<=": operator.le,
}


def check_bounds(options: object, **rules: str) -> None:
    """Check fields of ``options`` against bounds: ``check_bounds(self, memory_s="> 0")``.

    Each rule is a comparison and a number (``"> 0"``, ``">= 1"``), or ``"finite"`` and
    one (``"finite > 0"``: infinities fail too); a value that fails it (NaN fails every
    rule) raises ``ValueError("memory_s: must be > 0, got nan")`` (``"must be a finite
    number > 0"``), for the first failing field in the order given.
    """
    for name, rule in rules.items():
        finite = rule.startswith("finite ")
        comparison = rule.removeprefix("finite ")
        op, _, bound = comparison.partition(" ")
        value = getattr(options, name)
        if not _COMPARISONS[op](value, float(bound)) or (finite and not math.isfinite(value)):
            wanted = f"a finite number {comparison}" if finite else comparison
            raise ValueError(f"{name}: must be {wanted}, got {value!r}")


def check_choice(options: object, name: str, choices: Sequence[str]) -> None:
    """Check that field ``name`` of ``options`` is one of ``choices``: otherwise
    ``ValueError("detection: must be one of certain, ttpf, got 'x'")``."""
    value = getattr(options, name)
    if value not in choices:
        raise ValueError(f"{name}: must be one of {', '.join(choices)}, got {value!r}")
