"""``uavsim sensor-study``: coverage, detections, idleness and target hold against altitude.

Flying higher widens the footprint (``r(h) = h tan(fov/2)``) but coarsens the image:
the Johnson image-quality factor ``q(h)`` falls, and with it the scores
``mT_max = 0.7 q``, ``mF_max = 0.3 q`` (``uavsim.models.sensor``). The study flies one scenario
at each altitude (every agent) and seed with one planner, through :mod:`uavsim.experiments.sweep`
(so it runs in a process pool or on Dask and is resumable), and writes

- ``OUT/runs/...``, ``OUT/results.csv``: the runs and their metrics (as a sweep);
- ``OUT/study.csv`` and ``OUT/study.md``: per altitude the footprint radius, ``q(h)``
  and the median and interquartile range of each study metric over the seeds;
- ``OUT/sensor_study.png``: the metrics against altitude (median, IQR band), with
  ``r(h)`` and ``q(h)`` above them.

The waypoint step follows the altitude: ``planner.step_m`` is unset, so it is half the
sensor radius (the default) at every altitude; ``--keep-step`` keeps the scenario's.
Other scenario keys are set in every run by ``settings`` (``--set KEY=VALUE``: the
sweep's ``[set]`` table, so each run's ``scenario.toml`` and key hold them, and ``r(h)``
and ``q(h)`` are those of the sensor as set); the keys the study sets itself are refused.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from uavsim.errors import ConfigError
from uavsim.experiments.stats import spread
from uavsim.experiments.sweep import SweepSpec, run_sweep
from uavsim.models.sensor import DETECTION_MODELS, footprint_radius, image_quality
from uavsim.output.atomic import atomic_save_figure, atomic_write_text
from uavsim.planner.registry import PLANNERS
from uavsim.scenario import load_scenario, with_settings
from uavsim.scenario.keypath import full_path

__all__ = ["STUDY_METRICS", "StudyResult", "run_study"]

#: The keys the study sets itself, and the option that sets each.
_STUDY_FLAGS: dict[str, str] = {
    "planner.name": "--planner",
    "sensor.detection": "--detection",
    "planner.step_m": "unset unless --keep-step",
    "timing.duration_s": "--duration",
}

#: Metrics of the study and their axis labels.
STUDY_METRICS: dict[str, str] = {
    "coverage_fraction": "coverage [-]",
    "targets_detected": "targets detected [-]",
    "detection_ticks": "detection ticks [-]",
    "mean_idleness_s": "mean idleness [s]",
    "target_hold_fraction": "target hold [-]",
    "energy_wh_per_covered_km2": "energy per covered km^2 [Wh/km^2]",
}


@dataclass(frozen=True)
class StudyResult:
    """Outcome of :func:`run_study`."""

    #: One per altitude: ``altitude_m``, ``footprint_radius_m``, ``image_quality``, ``runs`` and,
    #: per metric ``M``, ``M_median``, ``M_q25``, ``M_q75``.
    rows: list[dict[str, Any]]
    #: The markdown table.
    table: str
    #: The study folder.
    out_dir: Path


def run_study(
    out_dir: str | Path,
    *,
    scenario: str = "paper",
    altitudes_m: Sequence[float] = (50.0, 100.0, 150.0, 200.0, 250.0, 300.0, 350.0, 400.0),
    planner: str = "aif",
    seeds: int = 10,
    duration_s: float | None = None,
    keep_step: bool = False,
    detection: str = "ttpf",
    workers: int | None = None,
    scheduler: str | None = None,
    progress: Callable[[int, int], None] | None = None,
    settings: Mapping[str, Any] | None = None,
) -> StudyResult:
    """Fly the altitude study and write its table and plot.

    Parameters
    ----------
    out_dir : str or Path
        Study folder (resumed if it exists).
    scenario : str
        Built-in scenario name or file.
    altitudes_m : sequence of float
        Flight altitudes [m], each ``> 0``.
    planner : str
        Planner name.
    seeds : int
        Seeds ``1 .. seeds`` per altitude.
    duration_s : float, optional
        Override the mission duration [s].
    keep_step : bool
        Keep the scenario's ``planner.step_m`` instead of half the sensor radius.
    detection : str
        Sensor detection model (``uavsim.models.sensor.DETECTION_MODELS``). The default
        ``"ttpf"`` detects a visible target with probability ``q(h)``, which is what
        makes a higher, wider view pay with missed targets; ``"certain"`` is the
        paper's sensor, which only weakens the evidence with altitude.
    workers, scheduler, progress
        As :func:`uavsim.experiments.sweep.run_sweep`.
    settings : mapping of str to value, optional
        Scenario key paths (or short names) set in every run, as a sweep's ``[set]``
        table; not those the study sets (the planner, the detection model, the altitude,
        the seed, the step unless ``keep_step``, the duration when ``duration_s`` is
        given).

    Returns
    -------
    StudyResult
    """
    if not altitudes_m:
        raise ConfigError("--altitudes: at least one altitude is needed")
    for h in altitudes_m:
        if not (h > 0 and math.isfinite(h)):
            raise ConfigError(f"--altitudes: altitudes must be finite numbers > 0, got {h!r}")
    if seeds < 1:
        raise ConfigError(f"--seeds: must be >= 1, got {seeds}")
    if planner not in PLANNERS:
        raise ConfigError(
            f"--planner: unknown planner {planner!r}; known: {', '.join(PLANNERS.names())}"
        )
    base = load_scenario(scenario)
    if detection not in DETECTION_MODELS:
        raise ConfigError(
            f"--detection: must be one of {', '.join(DETECTION_MODELS)}, got {detection!r}"
        )
    fixed: list[tuple[str, Any]] = [("planner.name", planner), ("sensor.detection", detection)]
    if not keep_step:
        fixed.append(("planner.step_m", None))
    if duration_s is not None:
        if not duration_s > 0:
            raise ConfigError(f"--duration: must be > 0, got {duration_s}")
        fixed.append(("timing.duration_s", float(duration_s)))
    own = {path: _STUDY_FLAGS[path] for path, _ in fixed}
    own.update({"agents.altitude_m": "--altitudes", "seed": "--seeds"})
    for key, value in (settings or {}).items():
        if full_path(key) in own:
            raise ConfigError(f"--set {key}: the study sets it ({own[full_path(key)]})")
        fixed.append((full_path(key), value))
    # the scenario every run starts from, before its altitude and seed: a bad setting
    # is refused here, and the sensor as set gives r(h) and q(h)
    resolved = with_settings(base, dict(fixed))
    spec = SweepSpec(
        name=f"sensor-study-{base.name}",
        axes=(
            ("scenario", (scenario,)),
            ("altitude", tuple(float(h) for h in altitudes_m)),
            ("seed", tuple(range(1, seeds + 1))),
        ),
        fixed=tuple(fixed),
    )
    out = Path(out_dir)
    sweep = run_sweep(
        spec, out, workers=workers, scheduler=scheduler, progress=progress, figures=False
    )
    if sweep.failed:
        first = next(iter(sweep.failed.items()))
        raise ConfigError(f"{len(sweep.failed)} study run(s) failed, e.g. {first[0]}: {first[1]}")
    params = resolved.sensor.params
    rows: list[dict[str, Any]] = []
    for h in altitudes_m:
        group = [r for r in sweep.rows if math.isclose(float(r["altitude"]), float(h))]
        row: dict[str, Any] = {
            "altitude_m": float(h),
            "footprint_radius_m": footprint_radius(h, params),
            "image_quality": image_quality(h, params),
            "runs": len(group),
        }
        for key in STUDY_METRICS:
            s = spread(r.get(key) for r in group)
            row[f"{key}_median"] = s.median
            row[f"{key}_q25"] = s.q25
            row[f"{key}_q75"] = s.q75
        rows.append(row)
    table = _markdown(rows, planner, base.name)
    _write_csv(out / "study.csv", rows)
    atomic_write_text(out / "study.md", table)
    _plot(out / "sensor_study.png", rows, planner, base.name)
    return StudyResult(rows=rows, table=table, out_dir=out)


def _write_csv(path: Path, rows: Sequence[Mapping[str, Any]]) -> None:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    atomic_write_text(path, buf.getvalue())


def _markdown(rows: Sequence[Mapping[str, Any]], planner: str, scenario: str) -> str:
    header = ["altitude [m]", "r(h) [m]", "q(h) [-]", "runs", *STUDY_METRICS.values()]
    lines = [
        f"Sensor study: scenario {scenario}, planner {planner}; median [q25, q75] over seeds.",
        "",
        "| " + " | ".join(header) + " |",
        "|" + "---|" * len(header),
    ]
    for row in rows:
        cells = [
            f"{row['altitude_m']:g}",
            f"{row['footprint_radius_m']:.0f}",
            f"{row['image_quality']:.3f}",
            str(row["runs"]),
        ]
        for key in STUDY_METRICS:
            med, q25, q75 = row[f"{key}_median"], row[f"{key}_q25"], row[f"{key}_q75"]
            cells.append("-" if math.isnan(med) else f"{med:.3g} [{q25:.3g}, {q75:.3g}]")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _plot(path: Path, rows: Sequence[Mapping[str, Any]], planner: str, scenario: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    h = np.array([r["altitude_m"] for r in rows])
    n = len(STUDY_METRICS) + 1
    fig, axes = plt.subplots(n, 1, figsize=(6.0, 2.0 * n), sharex=True)
    ax0 = axes[0]
    ax0.plot(h, [r["footprint_radius_m"] for r in rows], "o-", color="tab:blue")
    ax0.set_ylabel("r(h) [m]", color="tab:blue")
    twin = ax0.twinx()
    twin.plot(h, [r["image_quality"] for r in rows], "s--", color="tab:red")
    twin.set_ylabel("q(h) [-]", color="tab:red")
    twin.set_ylim(0, 1.05)
    ax0.set_title(f"Sensor study: {scenario}, planner {planner}")
    for ax, (key, label) in zip(axes[1:], STUDY_METRICS.items(), strict=True):
        med = np.array([r[f"{key}_median"] for r in rows])
        lo = np.array([r[f"{key}_q25"] for r in rows])
        hi = np.array([r[f"{key}_q75"] for r in rows])
        ax.fill_between(h, lo, hi, alpha=0.25)
        ax.plot(h, med, "o-")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("altitude [m]")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_save_figure(fig, path)
    plt.close(fig)
