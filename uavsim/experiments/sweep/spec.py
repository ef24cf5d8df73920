"""The sweep file: TOML read into a :class:`~uavsim.experiments.sweep.plan.SweepSpec`,
and written back into the sweep folder.

Top-level keys ``name`` (optional), ``[sweep]`` (the swept keys; exactly one of
``scenario`` and ``family``) and ``[set]`` (keys set in every run); a swept value is a
list, a single value or a range ``"start:stop[:step]"`` (:func:`parse_range`).
``uavsim reference sweep`` prints the format (:mod:`uavsim.experiments.sweep.reference`).
"""

from __future__ import annotations

import math
import re
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from uavsim.errors import ConfigError
from uavsim.experiments.sweep.plan import SOURCES, SweepSpec
from uavsim.scenario.write import toml_value

__all__ = ["load_sweep_spec", "parse_range", "sweep_spec_from_dict", "sweep_spec_to_toml"]


def parse_range(text: str, key: str = "range") -> list[float]:
    """``"start:stop[:step]"`` (inclusive of ``stop``) as a list of numbers.

    Parameters
    ----------
    text : str
        E.g. ``"50:400:50"`` or ``"1:20"`` (step 1).
    key : str
        Name used in error messages.

    Raises
    ------
    ConfigError
        Malformed text, a step that is not positive, or ``stop < start``.
    """
    parts = str(text).split(":")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise ConfigError(f"{key}: expected start:stop[:step], got {text!r}") from None
    if len(values) not in (2, 3) or not all(math.isfinite(v) for v in values):
        raise ConfigError(f"{key}: expected start:stop[:step], got {text!r}")
    start, stop = values[0], values[1]
    step = values[2] if len(values) == 3 else 1.0
    if not step > 0:
        raise ConfigError(f"{key}: the step must be > 0, got {text!r}")
    if stop < start:
        raise ConfigError(f"{key}: stop must be >= start, got {text!r}")
    count = math.floor((stop - start) / step + 1e-9) + 1
    return [start + k * step for k in range(count)]


def _as_list(key: str, value: Any) -> tuple[Any, ...]:
    if isinstance(value, str) and key not in SOURCES and ":" in value:
        values = parse_range(value, f"sweep.{key}")
        if key == "seed" or all(float(n).is_integer() for n in values):
            return tuple(int(n) for n in values)
        return tuple(values)
    if isinstance(value, list):
        if not value:
            raise ConfigError(f"sweep.{key}: must not be empty")
        return tuple(value)
    if isinstance(value, Mapping):
        raise ConfigError(f"sweep.{key}: must be a value or a list of values, got a table")
    return (value,)


def sweep_spec_from_dict(data: Mapping[str, Any], default_name: str = "sweep") -> SweepSpec:
    """Validate a parsed sweep spec (see the module docstring).

    Raises
    ------
    ConfigError
        Unknown top-level keys, neither or both of ``sweep.scenario`` and
        ``sweep.family``, empty lists; the message names the key.
    """
    unknown = sorted(set(data) - {"name", "sweep", "set"})
    if unknown:
        raise ConfigError(f"{unknown[0]}: unknown key (allowed: name, sweep, set)")
    name = data.get("name", default_name)
    if not isinstance(name, str) or not name:
        raise ConfigError(f"name: must be a non-empty string, got {name!r}")
    sweep = data.get("sweep")
    if not isinstance(sweep, Mapping):
        raise ConfigError("sweep: required table is missing")
    given = [k for k in SOURCES if k in sweep]
    if not given:
        raise ConfigError("sweep.scenario: required key is missing (or sweep.family)")
    if len(given) > 1:
        raise ConfigError("sweep.family: give either sweep.scenario or sweep.family, not both")
    source = given[0]
    axes: list[tuple[str, tuple[Any, ...]]] = [(source, _as_list(source, sweep[source]))]
    for key, value in sweep.items():
        if key != source:
            axes.append((key, _as_list(key, value)))
    fixed_raw = data.get("set", {})
    if not isinstance(fixed_raw, Mapping):
        raise ConfigError("set: must be a table of scenario key paths")
    fixed = tuple(fixed_raw.items())
    return SweepSpec(name=name, axes=tuple(axes), fixed=fixed)


def load_sweep_spec(path: str | Path) -> SweepSpec:
    """Read and validate a sweep spec file.

    Raises
    ------
    ConfigError
        Unreadable or malformed file, or invalid content.
    """
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConfigError(f"{p}: no such sweep spec") from None
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read sweep spec: {exc.strerror}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{p}: malformed TOML: {exc}") from None
    try:
        return sweep_spec_from_dict(data, default_name=p.stem)
    except ConfigError as exc:
        raise ConfigError(f"{exc} (in {p})") from None


def sweep_spec_to_toml(spec: SweepSpec) -> str:
    """The spec as TOML (written into the sweep folder for the record)."""
    lines = [f"name = {toml_value(spec.name)}", "", "[sweep]"]
    for key, values in spec.axes:
        lines.append(f"{_quote_key(key)} = {toml_value(list(values))}")
    if spec.fixed:
        lines += ["", "[set]"]
        for key, value in spec.fixed:
            if value is None:  # TOML has no null: the key is unset (its default applies)
                lines.append(f"# {_quote_key(key)} unset: its default applies")
            else:
                lines.append(f"{_quote_key(key)} = {toml_value(value)}")
    return "\n".join(lines) + "\n"


def _quote_key(key: str) -> str:
    return key if re.fullmatch(r"[A-Za-z0-9_-]+", key) else f'"{key}"'
