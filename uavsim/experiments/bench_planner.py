"""``uavsim bench planner``: median milliseconds per planner tick, paper configuration.

The paper (Section 8, eq. 28) reports 0.12 s per step in MATLAB on a laptop i7 for a
580 x 380 grid of 1 m cells, ten agents, six points of interest and a sensing radius of
100 cells. This benchmark builds that configuration with kinematic agents (they move
straight to their waypoints at cruise speed, no physics) and idealised detections, and
times the planner tick (diffusion, fusion, generative process, free energy, waypoints)
separately from building the sensor scores.

Phases (medians, ms): ``diffusion`` (eq. 12-13, :meth:`EvidenceMap.start_diffusion`),
``fusion_and_f`` (the rest of :meth:`EvidenceMap.update`: fusion, Bayes, free energy,
argmin F per footprint) and ``waypoints`` (:func:`uavsim.planner.routing.team_view` and
``team_waypoints``: routes, the planner, clipping, deconfliction). With ``threads = 1``
(one core) the three run in order and the tick is their sum. With ``threads >= 2`` (the default of
``uavsim bench planner``, as of ``uavsim run``) the next tick's diffusion is started
right after the waypoints, in worker threads, and overlaps the building of the next
tick's scores, as it overlaps the physics in a mission: ``diffusion`` is then only the
hand-over, and ``fusion_and_f`` includes any wait for the workers.

The reference: :func:`uavsim.experiments.reference_tick.reference_tick` (the
straightforward full-grid numpy tick) runs in the same process, in blocks alternating
with the planner's ticks, and ``reference_ratio`` is its median over the planner's
median: this machine's speed drifts too much for absolute times to compare across runs.

The planner is the paper's (``aif``) unless another registered one is named. Several
planners compare in one run with :func:`run_planner_cases` (``uavsim bench planner
--planners efe,ergodic --rounds 3``): each round times every planner's case in turn, on
the same configuration and seed, and a planner's figure is the median of its rounds'
medians, so that the machine's drift during the run spreads over all of them.
"""

from __future__ import annotations

import platform
import time
from dataclasses import dataclass

import numpy as np

from uavsim.errors import ConfigError
from uavsim.experiments.reference_tick import ReferenceState, run_reference
from uavsim.experiments.stats import spread
from uavsim.models.grid import Grid
from uavsim.models.sensor import SensorParams, footprint_radius, observation_scores, position_sigma
from uavsim.planner.evidence_map import EvidenceMap, Likelihood
from uavsim.planner.registry import PLANNERS, UnknownNameError, make_planner
from uavsim.planner.routing import PreprogrammedRoutes, TeamRules, team_view, team_waypoints

#: Blocks of reference and planner ticks (the reference is timed in between).
_ROUNDS = 3


@dataclass(frozen=True)
class PlannerBenchResult:
    """Timings of the planner benchmark [ms].

    ``ms_per_tick_median`` / ``ms_per_tick_p90``: the planner tick (map update and
    waypoints); ``ms_scores_median``: building the ten sensors' score arrays;
    ``phases_ms``: medians of ``diffusion``, ``fusion_and_f`` and ``waypoints`` (see
    the module docstring); ``reference_ms_median``: the reference tick timed in the same
    run (``None`` without one), ``reference_ratio`` the ratio of the two medians.
    """

    grid: tuple[int, int]
    agents: int
    targets: int
    radius_cells: float
    ticks: int
    warmup: int
    ms_per_tick_median: float
    ms_per_tick_p90: float
    ms_scores_median: float
    likelihood: str
    threads: int
    machine: str
    phases_ms: dict[str, float]
    reference_ticks: int = 0
    reference_ms_median: float | None = None
    planner: str = "aif"

    @property
    def reference_ratio(self) -> float | None:
        """Reference tick median over the planner tick median (``None`` without one)."""
        if self.reference_ms_median is None or self.ms_per_tick_median <= 0:
            return None
        return self.reference_ms_median / self.ms_per_tick_median

    def as_dict(self) -> dict[str, object]:
        """JSON-ready dictionary."""
        return {
            "planner": self.planner,
            "phases_ms": dict(self.phases_ms),
            "pipelined": self.threads > 1,
            "reference_ticks": self.reference_ticks,
            "reference_ms_median": self.reference_ms_median,
            "reference_ratio": self.reference_ratio,
            "grid": list(self.grid),
            "agents": self.agents,
            "targets": self.targets,
            "radius_cells": self.radius_cells,
            "ticks": self.ticks,
            "warmup": self.warmup,
            "ms_per_tick_median": self.ms_per_tick_median,
            "ms_per_tick_p90": self.ms_per_tick_p90,
            "ms_scores_median": self.ms_scores_median,
            "likelihood": self.likelihood,
            "threads": self.threads,
            "machine": self.machine,
        }


def run_planner_bench(
    ticks: int = 60,
    warmup: int = 10,
    agents: int = 10,
    targets: int = 6,
    likelihood: Likelihood = Likelihood.PIGNISTIC,
    seed: int = 0,
    threads: int = 1,
    reference_ticks: int = 12,
    planner: str = "aif",
) -> PlannerBenchResult:
    """Time ``ticks`` planner ticks after ``warmup`` untimed ones.

    Parameters
    ----------
    ticks, warmup : int
        Timed and untimed ticks.
    agents, targets : int
        Team size and number of (stationary) targets.
    likelihood : Likelihood
        Likelihood option.
    seed : int
        Seed of the target layout and the position noise.
    threads : int
        Evidence-map threads (1: one core, the benchmark's reference setting; N >= 2:
        the diffusion pipelined into N - 1 worker threads, see the module docstring).
    reference_ticks : int
        Reference ticks timed in the same run (0: none), after two untimed ones.
    planner : str
        A registered planner, with its default options (its own map likelihood, if it
        has one, replaces ``likelihood``, as in a mission).

    Returns
    -------
    PlannerBenchResult
    """
    if ticks < 1:
        raise ConfigError(f"--ticks: must be >= 1, got {ticks}")
    if warmup < 0:
        raise ConfigError(f"--warmup: must be >= 0, got {warmup}")
    if threads < 1:
        raise ConfigError(f"--threads: must be >= 1, got {threads}")
    if agents < 1:
        raise ConfigError(f"--agents: must be >= 1, got {agents}")
    if reference_ticks < 0:
        raise ConfigError(f"--reference-ticks: must be >= 0, got {reference_ticks}")
    try:
        rule = make_planner(planner)
    except UnknownNameError as exc:
        raise ConfigError(f"--planners: {exc}") from None
    own = getattr(rule, "map_likelihood", None)
    if own is not None:  # a planner that brings its own map likelihood, as in a mission
        likelihood = own
    rng = np.random.default_rng(seed)
    grid = Grid.from_extent(580.0, 380.0, 1.0)
    sensor = SensorParams()
    altitude = 100.0
    radius = footprint_radius(altitude, sensor)
    sigma_pos = position_sigma(altitude, sensor)
    cols_agents = int(np.ceil(agents / 2))
    xs = (np.arange(agents) % cols_agents + 0.5) * grid.width_m / cols_agents
    ys = (np.arange(agents) // cols_agents + 0.5) * grid.height_m / 2
    positions = np.column_stack([xs, ys])
    target_xy = rng.uniform([20.0, 20.0], [560.0, 360.0], size=(targets, 2))
    evidence = EvidenceMap(
        grid, likelihood=likelihood, assumed_targets=float(targets), threads=threads
    )
    rule.reset(grid, agents, np.random.default_rng(seed))
    routes = PreprogrammedRoutes(grid, [[] for _ in range(agents)], 5.0)
    rules = TeamRules(dt_s=0.2, rate_hz=5.0, min_separation_m=50.0)
    speed_per_tick = 12.0 / 5.0  # 12 m/s cruise, 5 ticks per second
    pipelined = threads > 1
    tick_ms: list[float] = []
    score_ms: list[float] = []
    phases: dict[str, list[float]] = {"diffusion": [], "fusion_and_f": [], "waypoints": []}
    reference_ms: list[float] = []
    reference = None
    if reference_ticks:
        reference = ReferenceState(
            rows=grid.rows, cols=grid.cols, n_agents=agents, n_targets=targets,
            radius=radius / grid.cell_m, seed=seed,
        )  # fmt: skip
        run_reference(reference, 2)  # untimed, as the reference script does
    # the timed ticks in _ROUNDS blocks, each after a block of reference ticks
    blocks = {warmup + (ticks * r) // _ROUNDS: r for r in range(_ROUNDS)}
    try:
        for tick in range(warmup + ticks):
            if reference is not None and tick in blocks:
                r = blocks[tick]
                share = reference_ticks * (r + 1) // _ROUNDS - reference_ticks * r // _ROUNDS
                reference_ms.extend(run_reference(reference, share))
            t0 = time.perf_counter()
            observations = []
            for k in range(agents):
                seen = np.hypot(*(target_xy - positions[k]).T) <= radius
                noise = rng.normal(0.0, sigma_pos, size=(int(seen.sum()), 2))
                observations.append(
                    observation_scores(
                        grid, sensor, positions[k], altitude, target_xy[seen] + noise
                    )
                )
            t1 = time.perf_counter()
            evidence.start_diffusion()  # a no-op when pipelined (started last tick)
            t2 = time.perf_counter()
            evidence.update(observations)
            t3 = time.perf_counter()
            view, route = team_view(
                evidence, observations, positions, routes, rules, time_s=tick / 5.0
            )
            waypoints = team_waypoints(rule, view, route)
            if pipelined:
                evidence.start_diffusion()  # overlaps the next tick's scores
            t4 = time.perf_counter()
            if tick >= warmup:
                score_ms.append((t1 - t0) * 1e3)
                tick_ms.append((t4 - t1) * 1e3)
                phases["diffusion"].append((t2 - t1) * 1e3)
                phases["fusion_and_f"].append((t3 - t2) * 1e3)
                phases["waypoints"].append((t4 - t3) * 1e3)
            step = waypoints - positions
            dist = np.hypot(step[:, 0], step[:, 1])
            scale = np.minimum(1.0, speed_per_tick / np.maximum(dist, 1e-9))
            positions = positions + step * scale[:, None]
    finally:
        evidence.close()
    return PlannerBenchResult(
        grid=grid.shape,
        agents=agents,
        targets=targets,
        radius_cells=radius / grid.cell_m,
        ticks=ticks,
        warmup=warmup,
        ms_per_tick_median=spread(tick_ms).median,
        ms_per_tick_p90=float(np.percentile(tick_ms, 90)),
        ms_scores_median=spread(score_ms).median,
        likelihood=likelihood.value,
        threads=threads,
        machine=f"{platform.machine()} {platform.processor() or platform.node()}",
        phases_ms={k: spread(v).median for k, v in phases.items()},
        reference_ticks=len(reference_ms),
        reference_ms_median=spread(reference_ms).median if reference_ms else None,
        planner=planner,
    )


@dataclass(frozen=True)
class PlannerCase:
    """One planner's figures in :func:`run_planner_cases`."""

    #: The planner's name.
    planner: str
    #: Median over the rounds of each round's median tick [ms].
    ms_per_tick_median: float
    #: Each round's median tick [ms], in round order.
    rounds_ms: tuple[float, ...]
    #: Median over the rounds of the ``waypoints`` phase [ms].
    waypoints_ms_median: float
    #: ``ms_per_tick_median`` over the first planner's [-].
    ratio: float

    def as_dict(self) -> dict[str, object]:
        """JSON-ready dictionary."""
        return {
            "planner": self.planner,
            "ms_per_tick_median": self.ms_per_tick_median,
            "rounds_ms": list(self.rounds_ms),
            "waypoints_ms_median": self.waypoints_ms_median,
            "ratio": self.ratio,
        }


def run_planner_cases(
    planners: list[str], rounds: int = 3, **options: object
) -> list[PlannerCase]:
    """Time several planners' cases in one run, ``rounds`` rounds of each in turn.

    Parameters
    ----------
    planners : list of str
        Registered planner names, at least one; ratios are to the first.
    rounds : int
        Rounds, ``>= 1``.
    **options
        The other arguments of :func:`run_planner_bench` (``reference_ticks`` is 0).

    Returns
    -------
    list of PlannerCase
        In the order of ``planners``.
    """
    if not planners:
        raise ConfigError("--planners: name at least one planner")
    unknown = [p for p in planners if p not in PLANNERS]
    if unknown:
        known = ", ".join(PLANNERS.names())
        raise ConfigError(f"--planners: unknown planner {unknown[0]!r} (known: {known})")
    if rounds < 1:
        raise ConfigError(f"--rounds: must be >= 1, got {rounds}")
    ticks: dict[str, list[float]] = {p: [] for p in planners}
    plans: dict[str, list[float]] = {p: [] for p in planners}
    for _ in range(rounds):
        for name in planners:
            result = run_planner_bench(planner=name, reference_ticks=0, **options)  # type: ignore[arg-type]
            ticks[name].append(result.ms_per_tick_median)
            plans[name].append(result.phases_ms["waypoints"])
    base = float(np.median(ticks[planners[0]]))
    return [
        PlannerCase(
            planner=name,
            ms_per_tick_median=float(np.median(ticks[name])),
            rounds_ms=tuple(ticks[name]),
            waypoints_ms_median=float(np.median(plans[name])),
            ratio=float(np.median(ticks[name])) / base if base > 0 else float("nan"),
        )
        for name in planners
    ]
