"""The goal's verdict: does one planner beat every other on hold, at their idleness?

Issue 20's goal for ``efe``, per family (or scenario) of a sweep's results: its *target
hold* beats every other planner's with the paired 95 % interval of the difference above
zero, and its *median mean idleness* is at most ``max_ratio`` (1.10) times the lowest
median of the others. :func:`goal_verdicts` computes it from results rows (a sweep's
``results.csv``, or several put together), :func:`goal_table` writes it as the docs'
Markdown table, and ``uavsim goal RESULTS.csv ...`` prints it.

The candidate is an *arm* (a planner, with the settings its sweep swept: ``efe``, or
``efe, horizon_density=True``); the others are every arm of another planner (so the
candidate is never held against a variant of itself). Runs are paired by their seed
within a scenario: a family's seed draws the mission, so the rows of one seed are the
same mission whichever sweep flew them, and a variant flown alone pairs with the other
planners' stored runs. The paired interval is
:func:`uavsim.experiments.stats.bootstrap_interval` of the mean difference (the sweeps'
``paired.csv``), the medians :func:`numpy.median` over the missions.

The verdict is taken on the unrounded numbers: a ratio shown as ``1.10`` may be 1.104,
and then not within the goal.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from uavsim.errors import ConfigError
from uavsim.experiments.stats import (
    arms_by_scenario,
    bootstrap_interval,
    fmt,
    median_interval,
    numbers,
    paired_differences,
)

__all__ = [
    "HOLD",
    "IDLENESS",
    "MAX_RATIO",
    "GoalVerdict",
    "goal_table",
    "goal_verdicts",
    "read_results",
]

#: The metric the candidate must hold longest on [-].
HOLD = "target_hold_fraction"
#: The metric whose median it must keep near the lowest [s].
IDLENESS = "mean_idleness_s"
#: The goal's bound on the median idleness, as a multiple of the others' lowest [-].
MAX_RATIO = 1.10


@dataclass(frozen=True)
class GoalVerdict:
    """The goal on one scenario (or family) of the results."""

    #: The scenario or family.
    scenario: str
    #: The candidate arm.
    candidate: str
    #: Missions the candidate flew with both metrics.
    n: int
    #: The others whose paired hold interval (candidate - other) does not clear 0, with its
    #: lower end [-], in the rows' order.
    hold_short: tuple[tuple[str, float], ...]
    #: The candidate's median mean idleness [s].
    idleness_s: float
    #: The other arm of the lowest median mean idleness.
    lowest_other: str
    #: Its median [s].
    lowest_idleness_s: float
    #: The bound on the ratio [-].
    max_ratio: float = MAX_RATIO

    @property
    def ratio(self) -> float:
        """The candidate's median idleness over the lowest other's [-]."""
        return self.idleness_s / self.lowest_idleness_s

    @property
    def hold_met(self) -> bool:
        """Every paired hold interval above 0."""
        return not self.hold_short

    @property
    def idleness_met(self) -> bool:
        """The ratio at most :attr:`max_ratio`."""
        return self.ratio <= self.max_ratio

    @property
    def met(self) -> bool:
        """Both halves."""
        return self.hold_met and self.idleness_met


def read_results(paths: Sequence[str | Path]) -> list[dict[str, str]]:
    """The rows of one or more results files (a sweep's ``results.csv``), in order.

    Raises
    ------
    ConfigError
        A file that cannot be read, or without the columns the goal needs (naming it).
    """
    rows: list[dict[str, str]] = []
    needed = ("scenario", "seed", "planner", HOLD, IDLENESS)
    for path in paths:
        p = Path(path)
        try:
            with p.open(encoding="utf-8", newline="") as fh:
                reader = csv.DictReader(fh)
                missing = [c for c in needed if c not in (reader.fieldnames or ())]
                if missing:
                    raise ConfigError(f"{p}: not a results file (no column {missing[0]!r})")
                rows.extend(reader)
        except FileNotFoundError:
            raise ConfigError(f"{p}: no such results file") from None
        except (OSError, UnicodeDecodeError, csv.Error) as exc:
            raise ConfigError(f"{p}: cannot read results: {exc}") from None
    return rows


def _by_seed(row: Mapping[str, Any]) -> str:
    return str(row.get("seed", ""))


def _planner(arm: str, group: Sequence[Mapping[str, Any]]) -> str:
    return str(group[0].get("planner") or arm.split(",")[0])


def goal_verdicts(
    rows: Sequence[Mapping[str, Any]],
    candidate: str = "efe",
    *,
    max_ratio: float = MAX_RATIO,
) -> list[GoalVerdict]:
    """The goal per scenario of ``rows`` where ``candidate`` flew, in the rows' order.

    Parameters
    ----------
    rows : sequence of mapping
        Results rows: ``scenario``, ``seed``, ``planner`` (and ``arm`` where a sweep swept
        more than the planner), :data:`HOLD` and :data:`IDLENESS`.
    candidate : str
        The arm judged.
    max_ratio : float
        The bound on the median idleness over the lowest other's, ``> 0``.

    Raises
    ------
    ConfigError
        ``candidate`` is in no row; an arm with two rows of one seed on a scenario (the
        pairing would be ambiguous: two sweeps of one arm, or a sweep of more than the
        planner and the seed); a scenario with the candidate and no other planner; a
        bound that is not ``> 0``. The message names the arm and the scenario.
    """
    if not max_ratio > 0:
        raise ConfigError(f"max_ratio: must be > 0, got {max_ratio!r}")
    groups = arms_by_scenario(rows)
    if not any(candidate in arms for arms in groups.values()):
        known = sorted({arm for arms in groups.values() for arm in arms})
        raise ConfigError(f"{candidate!r}: no such arm in the rows; they have: {', '.join(known)}")
    verdicts = []
    for scenario, arms in groups.items():
        if candidate not in arms:
            continue
        for arm, group in arms.items():
            seeds = [_by_seed(r) for r in group]
            twice = next((s for s in seeds if seeds.count(s) > 1), None)
            if twice is not None:
                raise ConfigError(
                    f"{arm!r} on {scenario}: two rows of seed {twice} (pairing by seed needs "
                    "one run per seed and arm)"
                )
        mine = arms[candidate]
        own = _planner(candidate, mine)
        others = {a: g for a, g in arms.items() if _planner(a, g) != own}
        if not others:
            raise ConfigError(f"{scenario}: no planner but {own!r} flew it")
        short = []
        for arm, group in others.items():
            d = paired_differences(mine, group, HOLD, key=_by_seed)
            lo = bootstrap_interval(d, "mean").lo
            if not lo > 0:  # NaN (no pair) counts as not cleared
                short.append((arm, lo))
        medians = {a: _median(g) for a, g in others.items()}
        lowest = min((a for a in medians if math.isfinite(medians[a])), key=medians.__getitem__)
        both = [r for r in mine if numbers([r.get(HOLD)]).size and numbers([r.get(IDLENESS)]).size]
        verdicts.append(
            GoalVerdict(
                scenario=scenario,
                candidate=candidate,
                n=len(both),
                hold_short=tuple(short),
                idleness_s=_median(mine),
                lowest_other=lowest,
                lowest_idleness_s=medians[lowest],
                max_ratio=max_ratio,
            )
        )
    return verdicts


def _median(group: Sequence[Mapping[str, Any]]) -> float:
    """The median mean idleness of an arm [s] (the summaries' median; NaN for none)."""
    return median_interval(r.get(IDLENESS) for r in group).value


def goal_table(verdicts: Sequence[GoalVerdict]) -> str:
    """The verdicts as the docs' Markdown table: a line per scenario."""
    lines = [
        "| family | hold: paired interval above 0 against every other planner "
        "| median idleness against the lowest other | goal |",
        "|---|---|---|---|",
    ]
    for v in verdicts:
        hold = (
            "yes"
            if v.hold_met
            else "no: " + ", ".join(f"{arm} (lower end {fmt(lo)})" for arm, lo in v.hold_short)
        )
        idle = (
            f"{fmt(v.idleness_s)} s against {v.lowest_other} {fmt(v.lowest_idleness_s)} s: "
            f"{v.ratio:.2f} times"
        )
        verdict = "**met**" if v.met else "**not met**"
        lines.append(f"| `{v.scenario}` | {hold} | {idle} | {verdict} |")
    return "\n".join(lines) + "\n"
