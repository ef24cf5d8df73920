"""The sweep file format as Markdown, generated from the code (``uavsim reference sweep``).

The short names come from :data:`uavsim.scenario.keypath.ALIASES`, each with the type,
unit and default of the scenario key it sets (:func:`uavsim.scenario.reference.key_index`),
the example's run ids from :meth:`~uavsim.experiments.sweep.plan.SweepSpec.jobs`, and the
summarised metrics from :data:`uavsim.experiments.sweep.summarise.SUMMARY_METRICS`; the
README holds the same text (``tests/test_reference.py`` checks both).
"""

from __future__ import annotations

import tomllib

from uavsim.experiments.sweep.spec import sweep_spec_from_dict
from uavsim.experiments.sweep.summarise import SUMMARY_METRICS
from uavsim.scenario.keypath import ALIASES
from uavsim.scenario.reference import ReferenceError, key_index

__all__ = ["SWEEP_EXAMPLE", "SWEEP_KEYS", "sweep_reference"]

#: Top-level keys of a sweep file (checked against the sweep reader by the tests).
SWEEP_KEYS: tuple[tuple[str, str, str, str], ...] = (
    ("name", "string", "the file's name without `.toml`", "Sweep name."),
    (
        "[sweep]",
        "table",
        "required",
        "The swept keys. Every combination of their values is one run (the last key "
        "varies fastest). A value is an array (one run per element), a range string "
        '`"start:stop[:step]"` (inclusive, step 1 by default; integers when all are '
        "whole) or a single value. One of `scenario` (built-in scenario names or scenario "
        "files) and `family` (built-in scenario families, `uavsim list families`, or "
        "family files: each seed draws a mission) is required, not both.",
    ),
    (
        "[set]",
        "table",
        "empty",
        "Scenario keys set to one value in every run. A key also in `[sweep]`, or given "
        "twice (a short name and its key path), is refused.",
    ),
)

#: The example of the sweep reference (its run ids are computed from it).
SWEEP_EXAMPLE = """\
name = "altitude-planners"
[sweep]
scenario = ["quick"]
planner = ["aif", "lawnmower"]
altitude = [40.0, 60.0]
seed = "1:3"
[set]
"timing.duration_s" = 10.0
"planner.min_separation_m" = 5.0
"""


def sweep_reference() -> str:
    """The sweep file format as Markdown (what ``uavsim reference sweep`` prints)."""
    index = key_index()
    lines = [
        "## Sweep file format",
        "",
        "`uavsim sweep FILE --out DIR` flies every combination of the values of a sweep "
        "file as independent runs (in parallel with `--workers N`, or on a Dask cluster "
        "with `--scheduler ADDRESS`). It is TOML with these top-level keys:",
        "",
        "| key | type | default | meaning |",
        "| --- | --- | --- | --- |",
    ]
    for key, kind, default, meaning in SWEEP_KEYS:
        lines.append(f"| `{key}` | {kind} | {default} | {meaning} |")
    lines += [
        "",
        "A key of `[sweep]` or `[set]` is a short name below or any scenario key path "
        '(quoted, with dots: `"sensor.fov_deg"`, `"planner.options.memory_s"`; '
        '`"agents.KEY"` sets the key of every agent), with the type, unit and allowed '
        "values of the scenario file format. Short names:",
        "",
        "| short name | sets | type | unit | default in a scenario file |",
        "| --- | --- | --- | --- | --- |",
    ]
    for short, path in ALIASES.items():
        entry = index.get(path)
        if entry is None:
            raise ReferenceError(f"ALIASES[{short!r}]: {path!r} is not a documented key")
        lines.append(f"| `{short}` | `{path}` | {entry.type} | {entry.unit} | {entry.default} |")
    spec = sweep_spec_from_dict(tomllib.loads(SWEEP_EXAMPLE), default_name="example")
    jobs = spec.jobs()
    lines += [
        "",
        "For example,",
        "",
        "```toml",
        SWEEP_EXAMPLE.rstrip(),
        "```",
        "",
        f"is {len(jobs)} runs (1 scenario x 2 planners x 2 altitudes x 3 seeds), from "
        f"`{jobs[0].run_id}` to `{jobs[-1].run_id}`.",
        "",
        "A sweep folder holds `runs/RUN_ID/` (one run folder per run, named by its swept "
        "values, without figures), `results.csv` and `results.parquet` (one row per "
        "finished run: the swept values, `mission` (every swept value but the planner: "
        "what planners are paired on), `arm` (the planner and every swept value but "
        "`scenario`, `family` and `seed`, when there is one: `aif, altitude=40.0`) and "
        "every number of its `metrics.json`; rewritten after every run), and at the end "
        "`summary.md` (per scenario and arm, the median of the metrics below with its "
        "bootstrap 95 % interval, then the paired differences of the planners on the same "
        "missions), `paired.csv` and box plots `figures/SCENARIO_METRIC.png`. A run is "
        "reused when its folder holds a finished run of the same resolved scenario and "
        "code version, so the same command started again flies only what is missing or "
        "changed.",
        "",
        "| metric in `summary.md` | column |",
        "| --- | --- |",
    ]
    for metric, header in SUMMARY_METRICS.items():
        lines.append(f"| `{metric}` | {header} |")
    return "\n".join(lines).rstrip() + "\n"
