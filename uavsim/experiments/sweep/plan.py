"""Planning a sweep's runs: the product of its axes, each run's id, scenario and key.

A :class:`SweepSpec` is the validated content of a sweep file
(:mod:`uavsim.experiments.sweep.spec` reads it): swept keys with their values, and keys
set in every run. :meth:`SweepSpec.jobs` is every combination of the values, in product
order (the last axis fastest), one :class:`SweepJob` each, named by its swept values
(:func:`run_id`). :func:`build_scenario` resolves a job's scenario and :func:`run_keys`
the identity of every job (:func:`uavsim.experiments.identity.run_key`), which is what
says whether a finished run can be reused.
"""

from __future__ import annotations

import itertools
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from uavsim.errors import ConfigError, ScenarioError
from uavsim.experiments.identity import run_key
from uavsim.scenario import load_scenario, with_settings
from uavsim.scenario.generate import family_document, generate_family
from uavsim.scenario.keypath import full_path
from uavsim.scenario.spec import Scenario

__all__ = ["SOURCES", "SweepJob", "SweepSpec", "build_scenario", "run_id", "run_keys", "safe_id"]

#: Swept keys that say where a run's scenario comes from.
SOURCES: tuple[str, ...] = ("scenario", "family")
_ID_UNSAFE = re.compile(r"[^A-Za-z0-9.+-]+")
#: Keys of a family's drawn scenario (set after the draw); every other key changes the
#: family before it.
_DRAWN_KEYS = ("agents", "targets", "occluders", "seed")


@dataclass(frozen=True)
class SweepJob:
    """One run of a sweep."""

    #: Folder name of the run, from the swept values.
    run_id: str
    #: Built-in scenario name or scenario file path; or, when ``source`` is ``"family"``, the
    #: family's name or file.
    scenario: str
    #: The swept values of this run, in spec order (the source first).
    values: tuple[tuple[str, Any], ...]
    #: Scenario key paths and values to set (fixed ones, then swept ones).
    settings: tuple[tuple[str, Any], ...]
    #: ``"scenario"`` or ``"family"``.
    source: str = "scenario"


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep specification."""

    #: Sweep name.
    name: str
    #: Swept keys (as written, the source, ``scenario`` or ``family``, first) and their values.
    axes: tuple[tuple[str, tuple[Any, ...]], ...]
    #: Scenario key paths (or short names) set in every run. A key also swept, or given
    #: twice (a short name and its path), is refused: the later value would win unsaid.
    fixed: tuple[tuple[str, Any], ...] = ()

    def __post_init__(self) -> None:
        # a key given twice would be set twice in every run, the later value silently
        # winning (an axis over [set]): refused, so what the spec says is what flies
        swept: dict[str, str] = {}
        for key, _ in self.axes:
            path = full_path(key)
            if path in swept:
                raise ConfigError(f"sweep.{key}: the same key as sweep.{swept[path]}")
            swept[path] = key
        fixed: dict[str, str] = {}
        for key, _ in self.fixed:
            path = full_path(key)
            if path in swept:
                raise ConfigError(
                    f"set.{key}: also swept (sweep.{swept[path]}), whose values would replace "
                    "it in every run; give it in one place"
                )
            if path in fixed:
                raise ConfigError(f"set.{key}: the same key as set.{fixed[path]}")
            fixed[path] = key

    @property
    def source(self) -> str:
        """``"scenario"`` or ``"family"``: what the first axis sweeps."""
        return self.axes[0][0]

    def jobs(self) -> list[SweepJob]:
        """Every combination of the axes, in product order (the last axis fastest).

        Raises
        ------
        ConfigError
            Two combinations whose run ids are the same.
        """
        names = [k for k, _ in self.axes]
        source = self.source
        jobs: list[SweepJob] = []
        seen: set[str] = set()
        for combo in itertools.product(*(v for _, v in self.axes)):
            values = tuple(zip(names, combo, strict=True))
            scenario = str(dict(values)[source])
            settings = [(full_path(key), value) for key, value in self.fixed]
            for key, value in values:
                if key != source:
                    settings.append((full_path(key), value))
            name = run_id(values, source)
            if name in seen:
                raise ConfigError(f"sweep: two runs would share the folder {name!r}")
            seen.add(name)
            jobs.append(SweepJob(name, scenario, values, tuple(settings), source))
        return jobs


def safe_id(text: str) -> str:
    """``text`` with every run of characters unsafe in a file name replaced by ``_``."""
    return _ID_UNSAFE.sub("_", text)


def _format_value(value: Any) -> str:
    if isinstance(value, float) and value.is_integer():
        return str(int(value))
    return str(value)


def run_id(values: Sequence[tuple[str, Any]], source: str = "scenario") -> str:
    """The folder name of a run: its source's stem, then ``KEY-VALUE`` per swept value.

    ``KEY`` is the last part of a key path (``"planner.options.memory_s"``:
    ``memory_s``), whole floats are written without their ``.0``; the parts are joined
    and every run of characters unsafe in a file name (``_`` included) becomes one
    ``_`` (:func:`safe_id`): ``quick_seed-1_planner-aif``.
    """
    parts = []
    for key, value in values:
        text = _format_value(Path(str(value)).stem if key == source else value)
        short = key.split(".")[-1]
        parts.append(text if key == source else f"{short}-{text}")
    return safe_id("__".join(parts))


def build_scenario(job: SweepJob) -> Scenario:
    """The validated scenario of a job (figures off).

    For a family, the job's ``seed`` (default: the family file's, else 1) draws the
    mission; settings of ``agents``, ``targets`` and ``occluders`` change the drawn
    scenario, every other setting (``map.width_m``, ``generate.targets.count``,
    ``planner.name``, ...) changes the family before the draw.

    Raises
    ------
    ScenarioError
        The scenario or a swept value is invalid (the message names the key).
    """
    settings = dict(job.settings)
    settings.setdefault("output.figures", False)
    if job.source == "family":
        post = {k: v for k, v in settings.items() if re.split(r"[.\[]", k)[0] in _DRAWN_KEYS}
        pre = {k: v for k, v in settings.items() if k not in post}
        seed = post.pop("seed", None)
        if seed is None:
            seed = family_document(job.scenario)[0].get("seed", 1)
        drawn = generate_family(job.scenario, int(seed), pre)
        return with_settings(drawn, post)
    return with_settings(load_scenario(job.scenario), settings)


def run_keys(jobs: Sequence[SweepJob]) -> dict[str, str]:
    """Run id -> identity of every job; builds every job's scenario, so a bad scenario or
    swept value is an error before any run flies.

    Raises
    ------
    ScenarioError
        As :func:`build_scenario`, the message ending with the run that set the value.
    """
    keys = {}
    for job in jobs:
        try:
            keys[job.run_id] = run_key(build_scenario(job))
        except ScenarioError as exc:
            # the message names the scenario or family file the value reached, not the
            # spec that swept it there: say which of the sweep's runs it was
            raise ScenarioError(f"{exc} (sweep run {job.run_id})") from None
    return keys
