"""``uavsim bench figures``: what drawing a run's figures costs.

In one call, three kinds of fresh process, interleaved ``repeats`` times so that a
change in the machine's load falls on all of them alike:

- ``uavsim run SCENARIO`` (the figures drawn at the end of the run) and
  ``uavsim run SCENARIO --no-figures``: the difference of their wall-clock medians is
  what the figures cost a run, everything included (importing matplotlib, drawing,
  encoding, writing);
- a process that flies the same mission as ``uavsim run`` does, then imports the
  figures (:mod:`uavsim.output.figures`, and matplotlib with it) and writes them
  through the run folder's :func:`uavsim.output.run_folder.write_figures` (which builds
  the inputs of :func:`~uavsim.output.figures.write_all_figures`, a millisecond, and
  calls it): the time of each of the two steps, timed inside that process;
- the same process drawing every figure itself (``fork=False``): the reference that the
  speed-up of drawing in two processes is measured against, in the same rounds (the
  two kinds take turns going first).

Each process starts cold, as a run does: nothing of matplotlib is imported or cached in
memory (its font list is read from its cache file, its mathtext grammar built at the
first title). Every time is given as wall-clock and as CPU time (user and system, of the
process and of the child it forks to draw half of the figures): this machine is shared,
and on a busy moment the wall-clock times grow while the CPU times stay close to what an
idle machine gives. The medians are reported with every run and the 1-minute load
average before and after (:func:`~uavsim.experiments.bench_startup.machine_load`). The
figures of a ``quick`` run are held to :data:`FIGURES_LIMIT_S` (import and drawing
together).
"""

from __future__ import annotations

import json
import statistics
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from uavsim.experiments.bench_startup import launcher, machine_load, run_timed

__all__ = ["FIGURES_LIMIT_S", "FiguresBenchResult", "Timing", "run_figures_bench", "time_figures"]

#: The longest the figures of a ``quick`` run may take, import and drawing [s].
FIGURES_LIMIT_S = 2.0


@dataclass(frozen=True)
class Timing:
    """Repeated times of one thing."""

    #: Median wall-clock time [s].
    wall_s: float
    #: Median CPU time [s].
    cpu_s: float
    #: Every wall-clock time [s].
    runs_s: tuple[float, ...]

    @classmethod
    def of(cls, wall_s: Sequence[float], cpu_s: Sequence[float]) -> Timing:
        """The medians of ``wall_s`` and ``cpu_s`` (non-empty), and ``wall_s``."""
        return cls(statistics.median(wall_s), statistics.median(cpu_s), tuple(wall_s))

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {"wall_s": self.wall_s, "cpu_s": self.cpu_s, "runs_s": list(self.runs_s)}


@dataclass(frozen=True)
class FiguresBenchResult:
    """What a run's figures cost.

    Attributes
    ----------
    run, no_figures : Timing
        ``uavsim run`` with and without figures, the whole process.
    """

    #: The scenario flown.
    scenario: str
    #: Its duration when overridden [s]; ``None``: the scenario's own.
    duration_s: float | None
    #: Fresh processes of each kind [-].
    repeats: int
    run: Timing
    no_figures: Timing
    #: Importing the figures package (and matplotlib) in a fresh process that has flown the
    #: mission.
    imported: Timing
    #: Writing the figures there, after the import (in two processes where the machine
    #: allows: :mod:`uavsim.output.figures.parallel`).
    written: Timing
    #: The reference: writing them in that process alone (``fork=False``), in another fresh
    #: process of each round.
    written_alone: Timing
    #: Per round, ``written_alone`` over ``written`` [-].
    round_speedups: tuple[float, ...]
    #: Figure files one such process wrote [-].
    files: int
    #: One-minute load average before and after [-].
    load: tuple[float | None, float | None]

    @property
    def difference_s(self) -> tuple[float, float]:
        """What the figures add to a run, wall-clock and CPU [s]."""
        return (
            self.run.wall_s - self.no_figures.wall_s,
            self.run.cpu_s - self.no_figures.cpu_s,
        )

    @property
    def speedup(self) -> float:
        """The median of :attr:`round_speedups` [-]: how much faster the figures are
        written than in one process, on the same machine in the same minutes."""
        return statistics.median(self.round_speedups)

    @property
    def figures_s(self) -> tuple[float, float]:
        """The figures' own time in a run's process, import and writing, wall-clock and
        CPU [s]."""
        return (
            self.imported.wall_s + self.written.wall_s,
            self.imported.cpu_s + self.written.cpu_s,
        )

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready form (the properties included)."""
        return {
            "scenario": self.scenario,
            "duration_s": self.duration_s,
            "repeats": self.repeats,
            "run": self.run.as_dict(),
            "no_figures": self.no_figures.as_dict(),
            "import": self.imported.as_dict(),
            "write_all_figures": self.written.as_dict(),
            "write_all_figures_one_process": self.written_alone.as_dict(),
            "round_speedups": list(self.round_speedups),
            "speedup": self.speedup,
            "difference_s": dict(zip(("wall", "cpu"), self.difference_s, strict=True)),
            "figures_s": dict(zip(("wall", "cpu"), self.figures_s, strict=True)),
            "files": self.files,
            "limit_s": FIGURES_LIMIT_S,
            "load": list(self.load),
        }


def _cpu_s() -> float:
    """CPU time of this process and of its ended children (the figures' forked one) [s]."""
    try:
        import resource
    except ImportError:  # no such module off Unix, where nothing is forked either
        return time.process_time()
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.process_time() + children.ru_utime + children.ru_stime


def time_figures(
    scenario: str, duration_s: float | None, out_dir: str | Path, *, fork: bool | None = None
) -> dict[str, Any]:
    """Fly ``scenario`` as ``uavsim run`` does, then import the figures and write them
    into ``out_dir``, timing the two steps (call it in a fresh process: what it times
    is a cold start); ``fork`` as in
    :func:`~uavsim.output.figures.write_all_figures` (``False``: in this process alone).

    Returns
    -------
    dict
        ``import_s``, ``import_cpu_s``, ``write_s``, ``write_cpu_s`` [s] and ``files``
        (the figure files written).
    """
    import uavsim.sim._pybullet  # first, as in uavsim run (PyBullet without its banner)
    from uavsim.mission.loop import Mission
    from uavsim.output.run_folder import RunFolder, write_figures
    from uavsim.scenario import load_scenario, with_overrides

    flown = with_overrides(load_scenario(scenario), duration_s=duration_s)
    # uavsim run's mission: two threads, field snapshots kept for the figures
    with Mission(flown, threads=2, snapshots=True) as mission:
        result = mission.run(progress=False)
    folder = RunFolder(out_dir, overwrite=True)
    marks = [(time.perf_counter(), _cpu_s())]
    import uavsim.output.figures  # noqa: F401

    marks.append((time.perf_counter(), _cpu_s()))
    write_figures(folder, result, fork=fork)
    marks.append((time.perf_counter(), _cpu_s()))
    (w0, c0), (w1, c1), (w2, c2) = marks
    files = [p for p in Path(out_dir).iterdir() if p.name.startswith("fig")]
    return {
        "import_s": w1 - w0,
        "import_cpu_s": c1 - c0,
        "write_s": w2 - w1,
        "write_cpu_s": c2 - c1,
        "files": len(files),
    }


def run_figures_bench(
    *, repeats: int = 3, scenario: str = "quick", duration_s: float | None = None
) -> FiguresBenchResult:
    """Time ``scenario``'s run with and without figures, and its figures alone.

    Parameters
    ----------
    repeats : int
        Fresh processes of each kind, ``>= 1``.
    scenario : str
        A built-in scenario name or a scenario file.
    duration_s : float, optional
        Override of the scenario's duration [s], ``> 0``.

    Returns
    -------
    FiguresBenchResult

    Raises
    ------
    ValueError
        ``repeats`` or ``duration_s`` out of range.
    RuntimeError
        A process failed (the message gives its last line of stderr).
    """
    if isinstance(repeats, bool) or not isinstance(repeats, int) or repeats < 1:
        raise ValueError(f"repeats: must be an integer >= 1, got {repeats!r}")
    if duration_s is not None and not duration_s > 0:
        raise ValueError(f"duration_s: must be > 0, got {duration_s!r}")
    load_before = machine_load()
    extra = [] if duration_s is None else ["--duration", f"{duration_s!r}"]
    runs: dict[str, list[Any]] = {"figures": [], "none": [], "inside": [], "alone": []}
    with tempfile.TemporaryDirectory(prefix="uavsim-bench-figures-") as tmp:
        run = [*launcher(), "run", scenario, *extra, "--overwrite", "--quiet", "--out"]
        inside = [sys.executable, "-m", __name__, scenario, repr(duration_s), f"{tmp}/inside"]
        for k in range(repeats):  # interleaved: a change of load falls on all four
            runs["figures"].append(run_timed([*run, f"{tmp}/figures"]))
            runs["none"].append(run_timed([*run, f"{tmp}/none", "--no-figures"]))
            pair = [("inside", inside), ("alone", [*inside, "alone"])]
            for kind, words in pair if k % 2 == 0 else pair[::-1]:  # neither always first
                out = run_timed(words, capture=True).stdout
                runs[kind].append(json.loads(out.strip().splitlines()[-1]))
    inner, alone = runs["inside"], runs["alone"]
    return FiguresBenchResult(
        scenario=scenario,
        duration_s=duration_s,
        repeats=repeats,
        run=Timing.of([r.wall_s for r in runs["figures"]], [r.cpu_s for r in runs["figures"]]),
        no_figures=Timing.of([r.wall_s for r in runs["none"]], [r.cpu_s for r in runs["none"]]),
        imported=Timing.of([r["import_s"] for r in inner], [r["import_cpu_s"] for r in inner]),
        written=Timing.of([r["write_s"] for r in inner], [r["write_cpu_s"] for r in inner]),
        written_alone=Timing.of([r["write_s"] for r in alone], [r["write_cpu_s"] for r in alone]),
        round_speedups=tuple(
            a["write_s"] / r["write_s"] for a, r in zip(alone, inner, strict=True)
        ),
        files=int(inner[-1]["files"]),
        load=(load_before, machine_load()),
    )


if __name__ == "__main__":  # the fresh process of run_figures_bench
    name, duration, out_dir = sys.argv[1:4]
    fork = False if sys.argv[4:] == ["alone"] else None
    duration_s = None if duration == "None" else float(duration)
    print(json.dumps(time_figures(name, duration_s, out_dir, fork=fork)))
