"""Exceptions that the command line turns into one-line messages."""

from __future__ import annotations


class UavsimError(Exception):
    """Base class for errors a user can fix (bad input, bad configuration).

    The CLI prints ``uavsim: error: <message>`` and exits with status 2, without a
    traceback. Messages name the offending key, argument or value.
    """


class ScenarioError(UavsimError, ValueError):
    """A scenario file or value is malformed; the message names the key."""


class ConfigError(UavsimError, ValueError):
    """A run-time configuration (rates, presets, controller names) is invalid."""
