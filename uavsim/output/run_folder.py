"""The run folder: resolved scenario, per-tick table, metrics, figures.

A run folder holds::

    scenario.toml   the resolved scenario (loads back to an equal Scenario)
    ticks.csv       one row per planner tick (columns below)
    metrics.json    summary numbers, keys sorted
    *.png           figures (uavsim.output.figures)

Nothing that looks complete is ever half-written: every file is written under a
temporary name in the same folder and moved into place with ``os.replace`` (atomic on
POSIX and Windows) once complete. The tick table streams into ``ticks.csv.partial`` and
is renamed to ``ticks.csv`` only by :meth:`TickWriter.close` (an aborted writer leaves
the ``.partial`` file for inspection and no ``ticks.csv``). :func:`write_run` writes
``metrics.json`` last and is all or nothing: interrupted, it removes the run files it
had written, so a folder holds a finished run or none.

``ticks.csv`` columns, in this order (``A`` an agent's name, ``k`` a target's index)::

    t_s
    for each agent, in scenario order:
        A.x_m A.y_m A.z_m            position of the PyBullet body [m]
        A.vx_m_s A.vy_m_s A.vz_m_s   velocity [m/s]
        A.roll_rad A.pitch_rad A.yaw_rad
        A.wp_x_m A.wp_y_m            current waypoint [m]
        A.fmin_x_m A.fmin_y_m        argmin of the free energy in A's footprint [m]
        A.fmin                       the free energy there [nats]
        A.energy_wh                  electrical energy drawn since the start [Wh]
    for each target, in scenario order:
        target{k}.x_m target{k}.y_m  true position [m] (nan once removed)
        target{k}.detected           1 if some agent detected it this tick, else 0

Floats are written with ``repr`` (the shortest text that reads back to the same double;
``nan`` for missing values), so equal inputs give byte-identical files. ``t_s`` is the
end of the tick, ``(n + 1) / planner_hz`` for row ``n`` (:func:`tick_time_s`), so it
reads ``0.6``, never ``0.6000000000000001``.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

import numpy as np
from numpy.typing import NDArray

from uavsim._closing import Closing
from uavsim.errors import UavsimError
from uavsim.output.atomic import atomic_write_text
from uavsim.output.record import RunRecord

SCENARIO_FILE = "scenario.toml"
TICKS_FILE = "ticks.csv"
METRICS_FILE = "metrics.json"
PARTIAL_SUFFIX = ".partial"

#: Per-agent column suffixes of ``ticks.csv``, in order.
AGENT_COLUMNS: tuple[str, ...] = (
    "x_m",
    "y_m",
    "z_m",
    "vx_m_s",
    "vy_m_s",
    "vz_m_s",
    "roll_rad",
    "pitch_rad",
    "yaw_rad",
    "wp_x_m",
    "wp_y_m",
    "fmin_x_m",
    "fmin_y_m",
    "fmin",
    "energy_wh",
)
#: Per-target column suffixes of ``ticks.csv``, in order.
TARGET_COLUMNS: tuple[str, ...] = ("x_m", "y_m", "detected")


class OutputExistsError(UavsimError):
    """The run folder exists and is not empty, and overwriting was not asked for."""


def format_float(value: float) -> str:
    """Repr-exact text of a float: ``repr(float(value))`` (``nan``, ``inf`` as such)."""
    return repr(float(value))


# ---------------------------------------------------------------------------------------
# Tick table
# ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class AgentRecord:
    """One agent's row fields at one tick."""

    #: Body position [m].
    position_xyz: Sequence[float]
    #: Body velocity [m/s].
    velocity_xyz: Sequence[float]
    #: Roll, pitch, yaw [rad].
    rpy: Sequence[float]
    #: Current waypoint [m].
    waypoint_xy: Sequence[float]
    #: Argmin of the free energy [m] (nan when not computed).
    fmin_xy: Sequence[float] = (math.nan, math.nan)
    #: Free energy at the argmin [nats] (nan when not computed).
    fmin: float = math.nan
    #: Electrical energy drawn since the start [Wh].
    energy_wh: float = math.nan

    def values(self) -> list[float]:
        """The 15 floats in :data:`AGENT_COLUMNS` order."""
        out = [
            *self.position_xyz,
            *self.velocity_xyz,
            *self.rpy,
            *self.waypoint_xy,
            *self.fmin_xy,
            self.fmin,
            self.energy_wh,
        ]
        if len(out) != len(AGENT_COLUMNS):
            raise ValueError(
                f"AgentRecord: expected {len(AGENT_COLUMNS)} values, got {len(out)} "
                "(position 3, velocity 3, rpy 3, waypoint 2, fmin_xy 2, fmin 1, energy 1)"
            )
        return [float(v) for v in out]


@dataclass(frozen=True)
class TargetRecord:
    """One target's row fields at one tick."""

    #: True ground position [m]; ``None`` once the target has been removed.
    xy: Sequence[float] | None
    #: Detected by at least one agent this tick.
    detected: bool = False


def tick_columns(agent_names: Sequence[str], n_targets: int) -> list[str]:
    """Header of ``ticks.csv`` for these agents and this many targets."""
    cols = ["t_s"]
    for name in agent_names:
        cols.extend(f"{name}.{suffix}" for suffix in AGENT_COLUMNS)
    for k in range(n_targets):
        cols.extend(f"target{k}.{suffix}" for suffix in TARGET_COLUMNS)
    return cols


class TickWriter(Closing):
    """Streams ``ticks.csv`` into ``ticks.csv.partial``; :meth:`close` renames it.

    Use as a context manager: a clean exit closes (renames), an exception aborts (keeps
    the ``.partial`` file, writes no ``ticks.csv``).

    Parameters
    ----------
    path : str or Path
        Final path of the table (e.g. ``run/ticks.csv``).
    agent_names : sequence of str
        Agent names, in scenario order.
    n_targets : int
        Number of targets.
    """

    def __init__(self, path: str | Path, agent_names: Sequence[str], n_targets: int) -> None:
        self.path = Path(path)
        self.partial_path = self.path.with_name(self.path.name + PARTIAL_SUFFIX)
        self.agent_names = tuple(agent_names)
        self.n_targets = int(n_targets)
        self.columns = tick_columns(self.agent_names, self.n_targets)
        self.rows_written = 0
        # newline="" keeps "\n" on every platform: byte-identical files everywhere.
        # The file outlives this call (closed by close/abort), so no context manager.
        self._fh: IO[str] | None = open(  # noqa: SIM115
            self.partial_path, "w", encoding="utf-8", newline=""
        )
        self._fh.write(",".join(self.columns) + "\n")

    @property
    def closed(self) -> bool:
        """True after :meth:`close` or :meth:`abort`."""
        return self._fh is None

    def write(
        self,
        t_s: float,
        agents: Sequence[AgentRecord],
        targets: Sequence[TargetRecord] = (),
    ) -> None:
        """Append one row.

        Parameters
        ----------
        t_s : float
            Simulated time [s].
        agents : sequence of AgentRecord
            One per agent, in the writer's agent order.
        targets : sequence of TargetRecord
            One per target, in index order.
        """
        if self._fh is None:
            raise ValueError(f"{self.path}: the tick writer is closed")
        if len(agents) != len(self.agent_names):
            raise ValueError(
                f"agents: expected {len(self.agent_names)} records, got {len(agents)}"
            )
        if len(targets) != self.n_targets:
            raise ValueError(f"targets: expected {self.n_targets} records, got {len(targets)}")
        fields = [format_float(t_s)]
        for record in agents:
            fields.extend(format_float(v) for v in record.values())
        for target in targets:
            if target.xy is None:
                fields.extend(("nan", "nan"))
            else:
                fields.extend((format_float(target.xy[0]), format_float(target.xy[1])))
            fields.append("1" if target.detected else "0")
        self._fh.write(",".join(fields) + "\n")
        self.rows_written += 1

    def write_values(self, values: Sequence[float]) -> None:
        """Append one row given as flat numbers in :attr:`columns` order.

        ``detected`` columns must be 0 or 1; they are written as integers.
        """
        if self._fh is None:
            raise ValueError(f"{self.path}: the tick writer is closed")
        if len(values) != len(self.columns):
            raise ValueError(f"values: expected {len(self.columns)} numbers, got {len(values)}")
        fields = [
            str(int(v)) if col.endswith(".detected") else format_float(v)
            for col, v in zip(self.columns, values, strict=True)
        ]
        self._fh.write(",".join(fields) + "\n")
        self.rows_written += 1

    def close(self) -> Path:
        """Finish the table: flush, fsync and rename ``.partial`` to the final name."""
        if self._fh is None:
            return self.path
        fh, self._fh = self._fh, None
        fh.flush()
        os.fsync(fh.fileno())
        fh.close()
        os.replace(self.partial_path, self.path)
        return self.path

    def abort(self) -> None:
        """Stop writing and leave the ``.partial`` file (no ``ticks.csv``)."""
        if self._fh is not None:
            fh, self._fh = self._fh, None
            fh.close()

    def __exit__(self, exc_type: type[BaseException] | None, *rest: object) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


def _jsonable(value: Any) -> Any:
    # NaN/inf are not JSON: write null so every reader accepts the file.
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return [_jsonable(v) for v in value.tolist()]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        number = float(value)
        return number if math.isfinite(number) else None
    if isinstance(value, Path):
        return str(value)
    return value


def metrics_json(metrics: Mapping[str, Any]) -> str:
    """The text of ``metrics.json``: sorted keys, 2-space indent, NaN as ``null``."""
    return json.dumps(_jsonable(metrics), sort_keys=True, indent=2, allow_nan=False) + "\n"


# ---------------------------------------------------------------------------------------
# Run folder
# ---------------------------------------------------------------------------------------


class RunFolder:
    """A run's output folder.

    Parameters
    ----------
    path : str or Path
        Folder to create (parents too).
    overwrite : bool
        Allow writing into an existing non-empty folder (files of the same name are
        replaced; others are left alone).

    Raises
    ------
    OutputExistsError
        The folder exists, is not empty, and ``overwrite`` is False.
    UavsimError
        The path exists and is not a folder, or cannot be created.
    """

    def __init__(self, path: str | Path, *, overwrite: bool = False) -> None:
        self.path = Path(path)
        if self.path.exists() and not self.path.is_dir():
            raise UavsimError(f"output path {self.path} exists and is not a folder")
        if self.path.is_dir() and any(self.path.iterdir()) and not overwrite:
            raise OutputExistsError(
                f"output folder {self.path} exists and is not empty "
                "(choose another folder, or overwrite it: --overwrite, overwrite=True)"
            )
        if overwrite and self.path.is_dir():
            self.remove_run_files()
        try:
            self.path.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise UavsimError(f"cannot create output folder {self.path}: {exc.strerror}") from None

    def remove_run_files(self) -> None:
        """Delete what a run wrote here (an earlier run's files before overwriting them,
        or an unfinished write's), so that the folder never mixes two runs.

        Only the files a run writes are removed (scenario, table, metrics, figures and
        snapshots, leftovers of interrupted writes); anything else is left alone.
        """
        patterns = (
            SCENARIO_FILE,
            TICKS_FILE,
            TICKS_FILE + PARTIAL_SUFFIX,
            METRICS_FILE,
            *(f"{stem}.{ext}" for stem in ("fig*", "t*s_fig*") for ext in ("png", "pdf", "svg")),
            "snapshots.npz",
            "replay.gif",
            "replay.mp4",
            ".*.tmp",
        )
        for pattern in patterns:
            for old in self.path.glob(pattern):
                if old.is_file():
                    try:
                        old.unlink()
                    except OSError as exc:
                        raise UavsimError(f"cannot remove {old}: {exc.strerror}") from None

    def file(self, name: str) -> Path:
        """Path of a file in the folder."""
        return self.path / name

    def write_scenario(self, toml_text: str) -> Path:
        """Write ``scenario.toml`` (the resolved scenario's TOML text), atomically."""
        return atomic_write_text(self.file(SCENARIO_FILE), toml_text)

    def open_ticks(self, agent_names: Sequence[str], n_targets: int) -> TickWriter:
        """Start ``ticks.csv`` (streams into ``ticks.csv.partial`` until closed)."""
        return TickWriter(self.file(TICKS_FILE), agent_names, n_targets)

    def write_metrics(self, metrics: Mapping[str, Any]) -> Path:
        """Write ``metrics.json`` (sorted keys), atomically."""
        return atomic_write_text(self.file(METRICS_FILE), metrics_json(metrics))

    def write_text(self, name: str, text: str) -> Path:
        """Write any text file into the folder, atomically."""
        return atomic_write_text(self.file(name), text)


def tick_time_s(tick: int, planner_hz: float) -> float:
    """End of planner tick ``tick`` [s]: ``(tick + 1) / planner_hz``, rounded once.

    The time of ``ticks.csv``: the double nearest to the exact tick time, whose ``repr``
    is the short decimal (``0.6``, where ``3 * 0.2`` gives ``0.6000000000000001``).
    """
    return (tick + 1) / planner_hz


def write_ticks(path: str | Path, result: RunRecord) -> Path:
    """Write a mission's ``ticks.csv`` (through ``ticks.csv.partial``, then renamed).

    Row ``n`` is tick ``n``; its ``t_s`` is :func:`tick_time_s` (the recorded time
    without the round-off of ``(n + 1) * dt``).
    """
    ticks = result.ticks
    n_targets = ticks.targets_xy.shape[1]
    planner_hz = result.scenario.timing.planner_hz
    with TickWriter(path, result.agent_names, n_targets) as writer:
        for n in range(len(ticks)):
            agents = [
                AgentRecord(
                    position_xyz=ticks.positions[n, k],
                    velocity_xyz=ticks.velocities[n, k],
                    rpy=ticks.rpy[n, k],
                    waypoint_xy=ticks.waypoints[n, k],
                    fmin_xy=ticks.argmin_xy[n, k],
                    fmin=float(ticks.argmin_f[n, k]),
                    energy_wh=float(ticks.energy_wh[n, k]),
                )
                for k in range(len(result.agent_names))
            ]
            targets = [
                TargetRecord(
                    None if not np.all(np.isfinite(xy)) else (float(xy[0]), float(xy[1])),
                    bool(ticks.detected[n, j]),
                )
                for j, xy in enumerate(ticks.targets_xy[n])
            ]
            t_s = tick_time_s(n, planner_hz)
            if abs(t_s - float(ticks.t_s[n])) > 1e-9 * max(1.0, t_s):
                raise ValueError(f"ticks: row {n} is at {ticks.t_s[n]!r} s, not tick {n}")
            writer.write(t_s, agents, targets)
    return Path(path)


def figure_style(output: Any) -> Any:
    """The :class:`~uavsim.output.figures.FigureStyle` of a scenario's ``[output]``."""
    from uavsim.output.figures import FigureStyle

    return FigureStyle(dpi=output.dpi, formats=output.formats, columns=output.columns)


def write_figures(folder: RunFolder, result: RunRecord, *, fork: bool | None = None) -> None:
    """The paper's figures at the end of the run, and at every kept snapshot (``fork``:
    as in :func:`~uavsim.output.figures.write_all_figures`)."""
    from uavsim.output.figures import ProgressSeries, Tracks, write_all_figures

    scenario = result.scenario
    grid = scenario.grid
    ticks = result.ticks
    names = result.agent_names
    style = figure_style(scenario.output)
    occluders = np.array(
        [
            (o.center_xy[0], o.center_xy[1], o.size_xyz[0], o.size_xyz[1])
            for o in scenario.occluders
        ],
        dtype=float,
    ).reshape(-1, 4)
    t_s, coverage, idleness, detected = result.progress
    for snap, prefix in [
        *((s, f"t{s.t_s:06.1f}s_") for s in result.snapshots),
        (result.final, ""),
    ]:
        n = snap.ticks
        tracks = Tracks(
            agents={name: ticks.positions[:n, k] for k, name in enumerate(names)},
            targets=[ticks.targets_xy[:n, j] for j in range(ticks.targets_xy.shape[1])],
            waypoints={name: ticks.waypoints[:n, k] for k, name in enumerate(names)},
            argmin_xy=snap.argmin_xy,
            occluders=occluders,
            footprints={
                name: (
                    float(snap.footprints[k, 0]),
                    float(snap.footprints[k, 1]),
                    float(snap.footprints[k, 2]),
                )
                for k, name in enumerate(names)
                if k < len(snap.footprints) and snap.footprints[k, 2] > 0
            },
        )
        progress = None
        if n >= 2:
            progress = ProgressSeries(t_s[:n], coverage[:n], idleness[:n], detected[:n])
        write_all_figures(
            folder.path,
            snap.fields,
            tracks,
            extent_m=(grid.width_m, grid.height_m),
            time_s=snap.t_s,
            prefix=prefix,
            style=style,
            progress=progress,
            fork=fork,
        )


def write_run(folder: RunFolder, result: RunRecord, *, figures: bool = True) -> None:
    """Everything of a run folder: its data first, ``metrics.json`` last of them (its
    presence marks a finished run), then the figures.

    The data are all or nothing: if writing them stops half-way (Ctrl-C, a full disk),
    the run files written so far are removed again before the exception goes on, so an
    unfinished run never leaves a ``scenario.toml`` or ``ticks.csv`` that looks like a
    finished run's. The figures are drawn from the data once the data are complete:
    stopped while they are drawn (Ctrl-C, a failing figure), the run keeps its data and
    the figures finished so far (each written whole, never a partial file), and the
    exception goes on.
    """
    try:
        folder.write_scenario(result.scenario.to_toml())
        write_ticks(folder.file(TICKS_FILE), result)
        if result.replay is not None:
            result.replay.save(folder.path)
        folder.write_metrics(result.metrics)
    except BaseException:
        folder.remove_run_files()
        raise
    if figures:
        write_figures(folder, result)
    if result.replay is not None and result.scenario.output.replay:
        from uavsim.output.replay import write_replay

        write_replay(folder.path, style=figure_style(result.scenario.output))


def read_ticks(path: str | Path) -> tuple[list[str], NDArray[np.float64]]:
    """Read a ``ticks.csv`` back: header and a ``(rows, columns)`` float array."""
    with open(path, encoding="utf-8") as fh:
        header = fh.readline().rstrip("\n").split(",")
        rows = [[float(v) for v in line.split(",")] for line in fh if line.strip()]
    data = np.array(rows, dtype=np.float64).reshape(len(rows), len(header))
    return header, data
