"""``--set KEY=VALUE``: one-off scenario settings from the command line.

``uavsim run``, ``uavsim sensor-study`` and ``uavsim tune`` take ``--set`` (repeatable)
with the dotted key paths of a sweep's ``[set]`` table and of
:func:`uavsim.scenario.with_settings` (``timing.duration_s``, ``agents.altitude_m``,
``planner.options.memory_s``, or a short name of ``uavsim reference sweep``).

The value is read as a TOML value: ``3`` is an integer, ``2.5`` a float, ``true`` a
boolean, ``"efe"`` a string, ``[1, 2]`` an array. A *bare word* that is not TOML (letters,
digits, ``_``, ``-``, ``.`` and ``+``, starting with a letter or ``_``:
``planner.name=efe``) is taken as that string, so shell quoting is needed only for
strings with other characters (``--set 'name="my run"'``). Anything else (``1 2``,
``[1,``) is refused with a one-line error naming the key; so is a key given twice.
"""

from __future__ import annotations

import argparse
import re
import tomllib
from collections.abc import Sequence
from typing import Any

from uavsim.errors import ConfigError

__all__ = ["add_set_option", "parse_settings"]

_BARE_WORD = re.compile(r"^[A-Za-z_][A-Za-z0-9_.+-]*$")


def add_set_option(
    parser: argparse.ArgumentParser, what: str, flag: str = "--set", dest: str = "settings"
) -> None:
    """Add ``--set KEY=VALUE`` (into ``args.settings``, a list of the texts given).

    Parameters
    ----------
    parser : argparse.ArgumentParser
    what : str
        The end of the help text: which keys the command takes and where they go.
    flag, dest : str
        The option's name and its attribute, for a command with a second such option
        (``uavsim pareto --knob-set``).
    """
    parser.add_argument(
        flag,
        action="append",
        default=[],
        dest=dest,
        metavar="KEY=VALUE",
        help="set a key by its dotted path (repeatable); VALUE is read as TOML (3, 2.5, "
        "true, '\"efe\"', [1, 2]), a bare word that is not TOML as a string "
        f"(planner.name=efe); {what}",
    )


def parse_value(key: str, text: str, flag: str = "--set") -> Any:
    """``text`` read as one TOML value, or as a string when it is a bare word.

    Raises
    ------
    ConfigError
        Neither (the message names the key).
    """
    try:
        document = tomllib.loads(f"value = {text}")
    except tomllib.TOMLDecodeError:
        document = {}
    if set(document) == {"value"}:
        return document["value"]
    if _BARE_WORD.match(text):
        return text
    raise ConfigError(
        f"{flag} {key}: {text!r} is not a TOML value (quote a string: {key}='\"...\"')"
    )


def parse_settings(items: Sequence[str], flag: str = "--set") -> dict[str, Any]:
    """``["timing.duration_s=3", "planner.name=efe"]`` as ``{key: value}``, in order.

    Raises
    ------
    ConfigError
        An item without ``=`` or without a key, a value that is neither TOML nor a bare
        word, or a key given twice (a short name and its key path count as one); the
        message names the key.
    """
    from uavsim.scenario.keypath import full_path

    settings: dict[str, Any] = {}
    paths: dict[str, str] = {}
    for item in items:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ConfigError(f"{flag}: expected KEY=VALUE, got {item!r}")
        path = full_path(key)
        if path in paths:
            raise ConfigError(f"{flag} {key}: given twice (also as {paths[path]})")
        paths[path] = key
        settings[key] = parse_value(key, text.strip(), flag)
    return settings
