"""``uavsim pareto``: target hold against mean idleness, the ``efe`` knob's curve beside every
other planner, on the same missions.

The ``efe`` planner's one option ``priority`` (``rho`` in [0, 1]) moves it from coverage
(low idleness) to targets (high hold). :func:`run_pareto` flies it at every priority
asked for and every other planner on the same missions (a scenario or a family, seeds
``A..B``), as two sweeps in one folder (``DIR/knob``, ``DIR/planners``: each an ordinary
sweep, resumable with the same identities; with ``stored`` rows, ``uavsim pareto --others
FILE``, the other planners' points are taken from runs already flown and only the knob's
sweep flies), and writes

- ``pareto.csv`` and ``pareto.md``: per arm (``efe, priority=rho`` or a planner) the
  median target hold and median mean idleness over the missions, each with its
  bootstrap 95 % interval (:func:`uavsim.experiments.stats.median_interval`), the
  runs, and for every other planner whether a point of the knob's curve dominates it
  (at least its hold at no more idleness, better in one);
- ``pareto.png``: hold against idleness, the knob's curve (its points joined, labelled
  by ``rho``) and every other planner's point, each with its two intervals as error
  bars.

Pure Python over the sweep machinery; the figure with matplotlib (Agg).
"""

from __future__ import annotations

import csv
import io
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from uavsim.errors import ConfigError
from uavsim.experiments.stats import fmt
from uavsim.experiments.sweep import SweepSpec, run_sweep
from uavsim.experiments.sweep.plan import run_keys
from uavsim.experiments.tradeoff import KNOB, ParetoPoint, pareto_points, plot_pareto
from uavsim.output.atomic import atomic_write_text
from uavsim.planner.registry import PLANNERS
from uavsim.scenario.keypath import full_path

__all__ = ["KNOB", "ParetoPoint", "ParetoResult", "pareto_points", "run_pareto"]

#: Default priorities of the knob's curve.
DEFAULT_PRIORITIES: tuple[float, ...] = (0.0, 0.25, 0.5, 0.75, 1.0)


@dataclass(frozen=True)
class ParetoResult:
    """What :func:`run_pareto` wrote."""

    #: The folder.
    out_dir: Path
    #: The knob's points (by priority), then the other planners'.
    points: tuple[ParetoPoint, ...]
    #: ``pareto.md``'s table.
    table: str
    #: Runs that failed (reported, left out of the points).
    failed: int


def _table(points: Sequence[ParetoPoint]) -> str:
    lines = [
        "| arm | n | target hold [-] | mean idleness [s] | dominated by the knob's |",
        "|---|---|---|---|---|",
    ]
    for p in points:
        verdict = "" if p.priority is not None else (p.dominated_by or "no")
        lines.append(
            f"| {p.arm} | {p.hold.n} | {fmt(p.hold.value)} [{fmt(p.hold.lo)}, {fmt(p.hold.hi)}]"
            f" | {fmt(p.idleness.value)} [{fmt(p.idleness.lo)}, {fmt(p.idleness.hi)}]"
            f" | {verdict} |"
        )
    return "\n".join(lines) + "\n"


def _csv(points: Sequence[ParetoPoint]) -> str:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(
        ["arm", "priority", "n", "hold", "hold_lo", "hold_hi", "idle_s", "idle_lo_s",
         "idle_hi_s", "dominated_by"]
    )  # fmt: skip
    for p in points:
        writer.writerow(
            [
                p.arm, "" if p.priority is None else p.priority, p.hold.n,
                p.hold.value, p.hold.lo, p.hold.hi,
                p.idleness.value, p.idleness.lo, p.idleness.hi, p.dominated_by or "",
            ]
        )  # fmt: skip
    return buf.getvalue()


#: The keys the trade-off's own runs sweep, each with the flag that gives it.
_SWEPT = {
    "planner.name": "--planners",
    "seed": "--seeds",
    f"planner.options.{KNOB[1]}": "--priorities",
}


def _settings(settings: Mapping[str, Any]) -> tuple[tuple[str, Any], ...]:
    """The settings of every run, checked: the keys the trade-off sweeps are its own."""
    for key in settings:
        flag = _SWEPT.get(full_path(key))
        if flag is not None:
            raise ConfigError(f"--set {key}: swept by the trade-off's runs (give it with {flag})")
    return tuple(settings.items())


def _knob_settings(
    knob_settings: Mapping[str, Any], fixed: Sequence[tuple[str, Any]]
) -> tuple[tuple[str, Any], ...]:
    """The knob's own settings, checked: the swept keys would overwrite them silently."""
    everywhere = {full_path(k) for k, _ in fixed}
    for key in knob_settings:
        path = full_path(key)
        if path in _SWEPT:
            raise ConfigError(
                f"--knob-set {key}: swept by the knob's runs (the planner is {KNOB[0]}; "
                f"give it with {_SWEPT[path]})"
            )
        if path in everywhere:
            raise ConfigError(f"--knob-set {key}: also given to --set (give it once)")
    return tuple(knob_settings.items())


def run_pareto(
    source: str,
    name: str,
    seeds: Sequence[int],
    out_dir: str | Path,
    *,
    priorities: Sequence[float] = DEFAULT_PRIORITIES,
    planners: Sequence[str] | None = None,
    settings: Mapping[str, Any] | None = None,
    knob_settings: Mapping[str, Any] | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: Callable[[int, int], None] | None = None,
    stored: Sequence[Mapping[str, Any]] | None = None,
    stored_name: str = "stored",
) -> ParetoResult:
    """Fly the knob's curve and the other planners on the same missions; write the table
    and the figure (see the module docstring).

    Parameters
    ----------
    source : {"scenario", "family"}
        Whether ``name`` is a scenario (the seed moves noise and gusts) or a family (the
        seed draws the mission).
    name : str
        A built-in name or a file.
    seeds : sequence of int
        The missions' seeds.
    out_dir : str or Path
        The folder (resumed).
    priorities : sequence of float
        The knob's values, each in [0, 1].
    planners : sequence of str, optional
        The other planners (default: every registered planner but ``efe``).
    settings : mapping, optional
        Scenario key paths set in every run (a sweep's ``[set]`` table).
    knob_settings : mapping, optional
        Scenario key paths set in the knob's runs alone, after ``settings``: an option
        only ``efe`` knows (``planner.options.horizon_density``), which the other
        planners would refuse. Neither the planner nor the knob itself.
    workers, scheduler, progress
        As :func:`uavsim.experiments.sweep.run_sweep`.
    stored : sequence of mapping, optional
        Results rows already flown (``uavsim pareto --others FILE``: a sweep's
        ``results.csv``, or ``docs/data/evaluation.csv``): the other planners' points are
        taken from their rows of this mission (a ``scenario`` of the mission's name, or
        of a file's with the same stem: ``my-family.toml`` and ``specs/my-family.toml``
        are one) and these seeds instead of flying them; only the knob flies. Every other
        planner needs one row of every seed.
    stored_name : str
        What to call ``stored`` in errors (its file).

    Raises
    ------
    ConfigError
        A priority outside [0, 1], no seed, an unknown planner (naming the option); a
        key of ``settings`` that the trade-off sweeps (the planner, the seed, the knob); a
        key of ``knob_settings`` that is the planner, the knob or also in ``settings``.
    ScenarioError
        A run's scenario that cannot be built (naming the key and the run), e.g. an option
        of ``efe`` alone in ``settings``: raised before any run flies.
    """
    if source not in ("scenario", "family"):
        raise ConfigError(f"source: must be 'scenario' or 'family', got {source!r}")
    if not seeds:
        raise ConfigError("--seeds: at least one seed is needed")
    rhos = tuple(float(r) for r in priorities)
    if not rhos:
        raise ConfigError("--priorities: at least one priority is needed")
    for rho in rhos:
        if not 0.0 <= rho <= 1.0:
            raise ConfigError(f"--priorities: each must be in [0, 1], got {rho:g}")
    others = (
        tuple(p for p in PLANNERS.names() if p != KNOB[0]) if planners is None else tuple(planners)
    )
    for planner in others:
        if planner not in PLANNERS:
            known = ", ".join(PLANNERS.names())
            raise ConfigError(f"--planners: unknown planner {planner!r}; known: {known}")
    fixed = _settings(settings or {})
    knob_fixed = _knob_settings(knob_settings or {}, fixed)
    if stored is not None and fixed:
        raise ConfigError(
            f"--others {stored_name}: --set {fixed[0][0]} cannot reach runs already flown "
            "(give the knob's runs what the stored ones were flown with by --knob-set)"
        )
    mission = ((source, (name,)), ("seed", tuple(int(s) for s in seeds)))
    knob_spec = SweepSpec(
        name=f"pareto-knob-{Path(name).stem}",
        axes=(*mission, ("planner", (KNOB[0],)), (f"planner.options.{KNOB[1]}", rhos)),
        fixed=fixed + knob_fixed,
    )
    planner_spec = SweepSpec(
        name=f"pareto-planners-{Path(name).stem}",
        axes=(*mission, ("planner", others)),
        fixed=fixed,
    )
    # every run's scenario is built and checked, both sweeps', before anything flies or is
    # written: an option only efe knows, set in every run, is refused by the other planners'
    # (each sweep takes its keys from here, so no scenario is built twice)
    knob_keys = run_keys(knob_spec.jobs())
    planner_keys = None if stored is not None else run_keys(planner_spec.jobs())
    other_rows: Sequence[Mapping[str, Any]] = (
        () if stored is None else _stored_rows(stored, stored_name, name, seeds, others)
    )
    out = Path(out_dir)
    knob = run_sweep(
        knob_spec, out / "knob", workers=workers, scheduler=scheduler, progress=progress,
        figures=False, keys=knob_keys,
    )  # fmt: skip
    failed = len(knob.failed)
    if planner_keys is not None:
        rest = run_sweep(
            planner_spec, out / "planners", workers=workers, scheduler=scheduler,
            progress=progress, figures=False, keys=planner_keys,
        )  # fmt: skip
        other_rows, failed = rest.rows, failed + len(rest.failed)
    knob_rows = [{**r, "priority": r[f"planner.options.{KNOB[1]}"]} for r in knob.rows]
    points = pareto_points(knob_rows, other_rows)
    table = _table(points)
    title = f"{name} ({source}), seeds {min(seeds)}-{max(seeds)}"
    atomic_write_text(
        out / "pareto.md",
        f"# Trade-off: target hold against mean idleness\n\n{title}; median over the "
        "missions [bootstrap 95 % interval of the median]. A planner is dominated when a "
        "point of the knob's curve holds at least as long at no more idleness (better in "
        "one).\n\n" + table,
    )
    atomic_write_text(out / "pareto.csv", _csv(points))
    plot_pareto(points, out / "pareto.png", title)
    return ParetoResult(out, tuple(points), table, failed)


def _stored_rows(
    rows: Sequence[Mapping[str, Any]],
    source_name: str,
    mission: str,
    seeds: Sequence[int],
    planners: Sequence[str],
) -> list[Mapping[str, Any]]:
    """The stored rows of ``planners`` on ``mission`` at ``seeds``, one per planner and
    seed, in the planners' order (a :class:`ConfigError` naming the file, the planner and
    the seed for one missing or twice)."""
    scenario = Path(mission).stem  # a sweep writes a file as it was given: a/b.toml
    wanted = {int(s) for s in seeds}
    picked: dict[tuple[str, int], Mapping[str, Any]] = {}
    for row in rows:
        planner = str(row.get("planner", ""))
        if Path(str(row.get("scenario"))).stem != scenario or planner not in planners:
            continue
        try:
            seed = int(str(row.get("seed")))
        except ValueError:
            continue
        if seed not in wanted:
            continue
        if (planner, seed) in picked:
            raise ConfigError(
                f"--others {source_name}: two runs of {planner} on {scenario}, seed {seed}"
            )
        picked[(planner, seed)] = row
    for planner in planners:
        for seed in sorted(wanted):
            if (planner, seed) not in picked:
                raise ConfigError(
                    f"--others {source_name}: no run of {planner} on {scenario}, seed {seed}"
                )
    return [picked[(p, s)] for p in planners for s in sorted(wanted)]
