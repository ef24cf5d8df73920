"""The active-inference route planner for a whole mission (SPEC.md, "The planner").

One :meth:`ActiveInferencePlanner.tick` does, in this order:

1. diffusion of the evidence map, eq. (12)-(13);
2. the sensor scores of every agent for this tick (passed in as
   :class:`AgentObservation`, built by :func:`models.sensor.observation_scores`);
3. Dempster fusion, eq. (14)-(17): all positive scores, then all negative scores. The
   observations of several agents are fused in the same tick; Dempster's rule is
   commutative and associative, so they are first combined into one soft observation
   per cell (``S_t = 1 - prod(1 - s_t)``, ``S_f = 1 - prod(1 - s_f)``), which is exactly
   the same as fusing them one after the other;
4. the pignistic transform, eq. (25);
5. the generative process, eq. (18)-(23), on the cells observed this tick (inside a
   visible footprint, or given a positive score); elsewhere the posterior equals the
   prior. The likelihood ``p(phi|T)`` is chosen by :class:`Likelihood`. With several
   agents, the likelihood comes from the tick's combined observation
   ``(S_t, 0) + (0, S_f)`` (Dempster), which reduces to the agent's own scores when one
   agent sees the cell;
6. the free energy, eq. (27), on the observed cells; ``+inf`` elsewhere (``p(phi) = 0``);
7. waypoints, Section 8: each agent takes ``argmin F`` inside its own footprint and the
   next waypoint lies ``step_m`` along the vector to it (half the sensor radius by
   default). Where the vector is shorter than half a cell the previous heading is kept
   (an agent with no heading yet holds its position). Waypoints are clipped to the map
   and then deconflicted so agents keep ``min_separation_m`` apart (the ``N_agents^2``
   term of eq. (28)). Agents with pre-programmed waypoints fly those first, each until
   they are within ``reach_radius_m`` of it, while the map is still updated.

Diffusion spreads belief by one cell per tick, so the fastest target the map can follow
moves one cell per tick: ``cell_m * tick_rate`` (1 m cells at 5 ticks/s: 5 m/s).

Pure numpy; no PyBullet.
"""

from __future__ import annotations

from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from models.grid import Grid, Window, bounding_window
from models.sensor import ScoreWindow
from planner._checks import check_topology
from planner.evidence import _fuse_negative_kernel, _fuse_positive_kernel
from planner.generative import PROB_CLIP
from planner.kernels import (
    Scratch,
    block_rows,
    diffuse_f_region,
    diffuse_t_region,
    fuse_infer_negative,
)
from planner.stencil import get_stencil


class Likelihood(StrEnum):
    """How the sensor's soft scores become the likelihood ``p(phi | T)`` (SPEC step 5).

    ``LITERAL``
        The paper's eq. (22) as written: ``p(phi|T) = s_t``, the positive score. It is 0
        on negatively observed cells, so their posterior drops to 0 and stays there.
    ``PIGNISTIC``
        The pignistic reading of the soft observation ``(s_t, s_f)``:
        ``p(phi|T) = (1 + s_t - s_f) / 2``. A negative observation lowers the posterior
        gradually, a positive one raises it, and a vacuous one (0, 0) leaves it alone.
    """

    LITERAL = "literal"
    PIGNISTIC = "pignistic"


class WaypointSource(StrEnum):
    """Where an agent's waypoint came from at a tick."""

    PREPROGRAMMED = "preprogrammed"
    FREE_ENERGY = "free_energy"
    HOLD = "hold"


@dataclass(frozen=True)
class PlannerParams:
    """Options of the active-inference planner.

    Attributes
    ----------
    topology : str
        ``"square"`` or ``"hex"`` grid topology.
    likelihood : Likelihood
        Likelihood option of SPEC step 5.
    step_m : float or None
        Waypoint step [m]; ``None`` uses half of each agent's sensor radius.
    assumed_targets : float
        Number of targets assumed in the area [-]; the initial prior is
        ``eps = assumed_targets / cells`` (eq. 19).
    min_separation_m : float
        Minimum distance kept between agents' waypoints [m]; 0 disables deconfliction.
    reach_radius_m : float
        Distance at which a pre-programmed waypoint counts as visited [m].
    threads : int
        Worker threads for the grid kernels (numpy releases the GIL inside them); the
        results do not depend on it. 1 runs everything on the calling thread.
    """

    topology: str = "square"
    likelihood: Likelihood = Likelihood.PIGNISTIC
    step_m: float | None = None
    assumed_targets: float = 1.0
    min_separation_m: float = 0.0
    reach_radius_m: float = 5.0
    threads: int = 1

    def __post_init__(self) -> None:
        check_topology(self.topology)
        object.__setattr__(self, "likelihood", Likelihood(self.likelihood))
        if self.step_m is not None and not self.step_m > 0:
            raise ValueError(f"step_m: must be > 0 or None, got {self.step_m!r}")
        if not self.assumed_targets > 0:
            raise ValueError(f"assumed_targets: must be > 0, got {self.assumed_targets!r}")
        if not self.min_separation_m >= 0:
            raise ValueError(f"min_separation_m: must be >= 0, got {self.min_separation_m!r}")
        if int(self.threads) != self.threads or self.threads < 1:
            raise ValueError(f"threads: must be a positive integer, got {self.threads!r}")
        if not self.reach_radius_m > 0:
            raise ValueError(f"reach_radius_m: must be > 0, got {self.reach_radius_m!r}")


@dataclass(frozen=True)
class AgentObservation:
    """What one agent contributes to a tick.

    Attributes
    ----------
    position_xy : ndarray, shape (2,)
        The agent's current horizontal position [m].
    scores : ScoreWindow
        Its sensor scores for this tick.
    """

    position_xy: np.ndarray
    scores: ScoreWindow


@dataclass(frozen=True)
class TickResult:
    """Outcome of one planner tick.

    Attributes
    ----------
    tick : int
        Tick counter, starting at 1.
    waypoints : ndarray, shape (n_agents, 2)
        Next horizontal waypoint of each agent [m].
    argmin_xy : ndarray, shape (n_agents, 2)
        Centre of each agent's ``argmin F`` cell [m]; NaN when its footprint held no
        observed cell.
    argmin_f : ndarray, shape (n_agents,)
        ``F`` at that cell [nats]; ``inf`` when there was none.
    sources : tuple of WaypointSource
        Where each waypoint came from.
    """

    tick: int
    waypoints: np.ndarray
    argmin_xy: np.ndarray
    argmin_f: np.ndarray
    sources: tuple[WaypointSource, ...]


@dataclass
class _AgentPlan:
    queue: list[np.ndarray] = field(default_factory=list)
    heading: np.ndarray | None = None


#: Ticks between recomputations of the tight block of non-zero m_f (it only shrinks
#: under diffusion, so a stale, larger block is merely slower, never wrong).
_TIGHTEN_EVERY = 25


def _grow(window: Window, cells: int, grid: Grid) -> Window:
    if window.is_empty:
        return window
    return Window(
        max(0, window.i0 - cells),
        min(grid.rows, window.i1 + cells),
        max(0, window.j0 - cells),
        min(grid.cols, window.j1 + cells),
    )


def _contains(outer: Window, inner: Window) -> bool:
    return inner.is_empty or (
        outer.i0 <= inner.i0
        and inner.i1 <= outer.i1
        and outer.j0 <= inner.j0
        and inner.j1 <= outer.j1
    )


def _clear_outside(buffer: np.ndarray, stale: Window, region: Window) -> None:
    """Zero ``buffer`` where it may be non-zero (``stale``) unless ``region`` covers it."""
    if not _contains(region, stale):
        buffer[stale.slices] = 0.0


def _tight_box(values: np.ndarray, box: Window) -> Window:
    """Smallest block inside ``box`` holding every non-zero of ``values``."""
    if box.is_empty:
        return box
    nonzero = values[box.slices] != 0.0
    rows = np.flatnonzero(nonzero.any(axis=1))
    if rows.size == 0:
        return Window(0, 0, 0, 0)
    cols = np.flatnonzero(nonzero.any(axis=0))
    return Window(
        box.i0 + int(rows[0]),
        box.i0 + int(rows[-1]) + 1,
        box.j0 + int(cols[0]),
        box.j0 + int(cols[-1]) + 1,
    )


def _split_rows(box: Window, parts: int) -> list[Window]:
    """Split a block into up to ``parts`` row bands, each a whole number of kernel blocks."""
    rows = box.i1 - box.i0
    per = -(-rows // parts)
    band = block_rows(box.j1 - box.j0)
    per = -(-per // band) * band
    return [Window(i0, min(box.i1, i0 + per), box.j0, box.j1) for i0 in range(box.i0, box.i1, per)]


def _overlaps(a: Window, b: Window) -> bool:
    return a.i0 < b.i1 and b.i0 < a.i1 and a.j0 < b.j1 and b.j0 < a.j1


def _merge_windows(windows: Sequence[Window]) -> list[Window]:
    """Merge overlapping windows until the remaining ones are pairwise disjoint."""
    merged = [w for w in windows if not w.is_empty]
    changed = True
    while changed:
        changed = False
        out: list[Window] = []
        for w in merged:
            for k, other in enumerate(out):
                if _overlaps(w, other):
                    out[k] = bounding_window([w, other])
                    changed = True
                    break
            else:
                out.append(w)
        merged = out
    return merged


class ActiveInferencePlanner:
    """Evidence map, generative process and waypoint selection for a team of agents.

    Parameters
    ----------
    grid : Grid
        The map grid (cell size and map size in metres).
    n_agents : int
        Number of agents sharing the map.
    params : PlannerParams, optional
        Planner options.
    preprogrammed : sequence of array_like, optional
        Per agent, a ``(k, 2)`` list of waypoints [m] to visit first.
    rng : numpy.random.Generator, optional
        Randomness for planners that need it (kept as ``self.rng``; this one does not).

    Attributes
    ----------
    m_t, m_f : ndarray, shape (rows, cols)
        Fused basic beliefs after the last tick.
    posterior_t : ndarray, shape (rows, cols)
        Posterior ``p(T | phi)`` after the last tick (the next tick's prior).
    """

    def __init__(
        self,
        grid: Grid,
        n_agents: int,
        params: PlannerParams | None = None,
        preprogrammed: Sequence[np.ndarray | Sequence[Sequence[float]]] | None = None,
        rng: np.random.Generator | None = None,
    ) -> None:
        if int(n_agents) != n_agents or n_agents < 1:
            raise ValueError(f"n_agents: must be a positive integer, got {n_agents!r}")
        self.grid = grid
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.n_agents = int(n_agents)
        self.params = params if params is not None else PlannerParams()
        self._stencil = get_stencil(grid.shape, self.params.topology)
        shape = grid.shape
        self.m_t = np.zeros(shape)
        self.m_f = np.zeros(shape)
        eps = self.params.assumed_targets / (grid.rows * grid.cols)
        if not 0.0 < eps < 1.0:
            raise ValueError(
                f"assumed_targets: must be fewer than the {grid.rows * grid.cols} cells, "
                f"got {self.params.assumed_targets!r}"
            )
        self.posterior_t = np.full(shape, eps)
        self._p_obs = np.zeros(shape)
        self._free_energy = np.full(shape, np.inf)
        self._observed = np.zeros(shape, dtype=bool)
        self._last_box = Window(0, 0, 0, 0)
        self._spare_t = np.zeros(shape)
        self._spare_f = np.zeros(shape)
        self._keep = np.ones(shape)
        self._s_f = np.zeros(shape)
        self._scratch = Scratch(grid.cols)
        self._lone_cell = grid.rows * grid.cols == 1
        self._pool: ThreadPoolExecutor | None = None
        if self.params.threads > 1:
            self._pool = ThreadPoolExecutor(max_workers=self.params.threads)
            self._scratches = [Scratch(grid.cols) for _ in range(self.params.threads)]
        empty = Window(0, 0, 0, 0)
        # blocks that may hold non-zero m_t / m_f (state and spare buffers)
        self._box_t = empty
        self._box_f = empty
        self._spare_box_t = empty
        self._spare_box_f = empty
        self.tick_count = 0
        self._plans = [_AgentPlan() for _ in range(self.n_agents)]
        if preprogrammed is not None:
            if len(preprogrammed) != self.n_agents:
                raise ValueError(
                    f"preprogrammed: expected {self.n_agents} lists (one per agent), "
                    f"got {len(preprogrammed)}"
                )
            for k, points in enumerate(preprogrammed):
                arr = np.asarray(points, dtype=float).reshape(-1, 2) if len(points) else None
                if arr is not None:
                    if not np.all(np.isfinite(arr)):
                        raise ValueError(f"preprogrammed[{k}]: waypoints must be finite")
                    self._plans[k].queue = [grid.clip_xy(p) for p in arr]

    def close(self) -> None:
        """Stop the worker threads (a planner with ``threads > 1``); idempotent."""
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None

    # ------------------------------------------------------------------ fields
    @property
    def q_t(self) -> np.ndarray:
        """Pignistic probability of a target, eq. (25), shape (rows, cols)."""
        return 0.5 * (1.0 + self.m_t - self.m_f)

    @property
    def p_obs(self) -> np.ndarray:
        """``p(phi)`` of the last tick; 0 on cells it did not observe."""
        return np.where(self._observed, self._p_obs, 0.0)

    @property
    def observed(self) -> np.ndarray:
        """Cells observed at the last tick, bool array of shape (rows, cols)."""
        return self._observed.copy()

    @property
    def free_energy(self) -> np.ndarray:
        """``F`` of the last tick [nats]; ``+inf`` where it did not observe."""
        return np.where(self._observed, self._free_energy, np.inf)

    @property
    def kl(self) -> np.ndarray:
        """KL term of eq. (27) of the last tick; NaN where it did not observe."""
        q = np.clip(self.q_t, PROB_CLIP, 1.0 - PROB_CLIP)
        post = np.clip(self.posterior_t, PROB_CLIP, 1.0 - PROB_CLIP)
        value = q * np.log(q / post) + (1.0 - q) * np.log((1.0 - q) / (1.0 - post))
        return np.where(self._observed, value, np.nan)

    @property
    def surprisal(self) -> np.ndarray:
        """``-ln p(phi)`` of the last tick; NaN where it did not observe (``+inf`` there)."""
        p = np.clip(self._p_obs, PROB_CLIP, 1.0 - PROB_CLIP)
        return np.where(self._observed, -np.log(p), np.nan)

    @property
    def uncertainty(self) -> np.ndarray:
        """Uncommitted mass ``1 - m_t - m_f``."""
        return 1.0 - self.m_t - self.m_f

    # ------------------------------------------------------------------- tick
    def tick(self, observations: Sequence[AgentObservation]) -> TickResult:
        """Advance the map by one tick with every agent's observation; plan waypoints.

        Parameters
        ----------
        observations : sequence of AgentObservation
            One per agent, in agent order.

        Returns
        -------
        TickResult
        """
        if len(observations) != self.n_agents:
            raise ValueError(
                f"observations: expected {self.n_agents} (one per agent), got {len(observations)}"
            )
        for k, obs in enumerate(observations):
            w = obs.scores.window
            if w.i1 > self.grid.rows or w.j1 > self.grid.cols or w.i0 < 0 or w.j0 < 0:
                raise ValueError(f"observations[{k}]: score window {w} lies outside the grid")
        # 1. diffusion into the spare buffers, then swap. Only the blocks that can hold
        #    non-zero masses are computed: zeros stay exactly zero under eq. (12)-(13).
        region_t = _grow(self._box_t, 1, self.grid)
        region_f = self._box_f
        _clear_outside(self._spare_t, self._spare_box_t, region_t)
        _clear_outside(self._spare_f, self._spare_box_f, region_f)
        if self._pool is None:
            diffuse_t_region(self.m_t, self._stencil, self._spare_t, self._scratch, region_t)
            diffuse_f_region(self.m_f, self._stencil, self._spare_f, self._scratch, region_f)
        else:
            jobs = [
                self._pool.submit(
                    diffuse_t_region,
                    self.m_t,
                    self._stencil,
                    self._spare_t,
                    self._scratches[0],
                    region_t,
                ),
                self._pool.submit(
                    diffuse_f_region,
                    self.m_f,
                    self._stencil,
                    self._spare_f,
                    self._scratches[1],
                    region_f,
                ),
            ]
            for job in jobs:
                job.result()
        self.m_t, self._spare_t = self._spare_t, self.m_t
        self.m_f, self._spare_f = self._spare_f, self.m_f
        self._spare_box_t, self._box_t = self._box_t, region_t
        self._spare_box_f, self._box_f = self._box_f, region_f

        # 2. this tick's scores, combined over agents on their bounding box
        box = bounding_window([o.scores.window for o in observations])
        prev = self._last_box
        if not prev.is_empty:
            self._observed[prev.slices] = False
        self._last_box = box
        if not box.is_empty:
            self._fuse_and_infer(box, observations)
        self.tick_count += 1
        if self.tick_count % _TIGHTEN_EVERY == 0:
            self._box_f = _tight_box(self.m_f, self._box_f)
        return self._plan(observations)

    def _fuse_and_infer(self, box: Window, observations: Sequence[AgentObservation]) -> None:
        keep = self._keep[box.slices]  # prod over agents of (1 - s_f)
        keep.fill(1.0)
        observed = self._observed[box.slices]
        positive: list[Window] = []
        for obs in observations:
            sw = obs.scores
            w = sw.window
            if w.is_empty:
                continue
            sub = (slice(w.i0 - box.i0, w.i1 - box.i0), slice(w.j0 - box.j0, w.j1 - box.j0))
            region = keep[sub]
            region -= region * sw.s_f
            observed[sub] |= sw.observed
            positive.extend(sw.positive_windows)
        s_f = self._s_f[box.slices]
        np.subtract(1.0, keep, out=s_f)
        regions = _merge_windows(positive)
        self._box_f = bounding_window([self._box_f, box])
        self._box_t = bounding_window([self._box_t, *regions])
        saved = [
            (
                r,
                self.m_t[r.slices].copy(),
                self.m_f[r.slices].copy(),
                self.posterior_t[r.slices].copy(),
            )
            for r in regions
        ]
        # 3-6 on every cell as if no score were positive ...
        pignistic = self.params.likelihood is Likelihood.PIGNISTIC
        parts = _split_rows(box, 1 if self._pool is None else self.params.threads)
        args = [
            (
                self.m_t[part.slices],
                self.m_f[part.slices],
                self.posterior_t[part.slices],
                self._s_f[part.slices],
                self._keep[part.slices],
                self._observed[part.slices],
                pignistic,
                self._p_obs[part.slices],
                self._free_energy[part.slices],
            )
            for part in parts
        ]
        if self._pool is None or len(parts) == 1:
            for a in args:
                fuse_infer_negative(*a, self._scratch, lone_cell=self._lone_cell)
        else:
            jobs = [
                self._pool.submit(fuse_infer_negative, *a, scratch, self._lone_cell)
                for a, scratch in zip(args, self._scratches, strict=False)
            ]
            for job in jobs:
                job.result()
        # ... then redo the few cells near detections with the general equations.
        for region, mt0, mf0, prior0 in saved:
            self._general_region(region, mt0, mf0, prior0, observations)

    def _general_region(
        self,
        region: Window,
        mt0: np.ndarray,
        mf0: np.ndarray,
        prior0: np.ndarray,
        observations: Sequence[AgentObservation],
    ) -> None:
        """Eq. (14)-(27) on a block that holds positive scores, from pre-fusion values."""
        pos_keep = np.ones(region.shape)
        for obs in observations:
            sw = obs.scores
            w = sw.window
            i0, i1 = max(w.i0, region.i0), min(w.i1, region.i1)
            j0, j1 = max(w.j0, region.j0), min(w.j1, region.j1)
            if i0 >= i1 or j0 >= j1:
                continue
            src = sw.s_t[i0 - w.i0 : i1 - w.i0, j0 - w.j0 : j1 - w.j0]
            pos_keep[i0 - region.i0 : i1 - region.i0, j0 - region.j0 : j1 - region.j0] *= 1.0 - src
        s_t = 1.0 - pos_keep
        s_f = self._s_f[region.slices]
        keep = self._keep[region.slices]
        observed = self._observed[region.slices]
        mt, mf = _fuse_positive_kernel(mt0, mf0, s_t)
        mt, mf = _fuse_negative_kernel(mt, mf, s_f)
        conflict = 1.0 - s_t * s_f
        obs_t = s_t * keep / conflict
        obs_f = s_f * pos_keep / conflict
        if self.params.likelihood is Likelihood.PIGNISTIC:
            lik = 0.5 * (1.0 + obs_t - obs_f)
        else:
            lik = obs_t
        joint_t = lik * prior0
        p_obs = joint_t + (1.0 - lik) * (1.0 - prior0)
        with np.errstate(divide="ignore", invalid="ignore"):
            post = joint_t / p_obs
        np.copyto(post, prior0, where=~observed | ~(p_obs > 0.0))
        qc = np.clip(0.5 * (1.0 + mt - mf), PROB_CLIP, 1.0 - PROB_CLIP)
        pc = np.clip(post, PROB_CLIP, 1.0 - PROB_CLIP)
        oc = np.clip(p_obs, PROB_CLIP, 1.0 - PROB_CLIP)
        f_val = qc * np.log(qc / (pc * oc)) + (1.0 - qc) * np.log((1.0 - qc) / ((1.0 - pc) * oc))
        self.m_t[region.slices] = mt
        self.m_f[region.slices] = mf
        self.posterior_t[region.slices] = post
        self._p_obs[region.slices] = p_obs
        self._free_energy[region.slices] = f_val

    # --------------------------------------------------------------- waypoints
    def step_for(self, scores: ScoreWindow) -> float:
        """Waypoint step of an agent [m]: ``params.step_m`` or half its sensor radius."""
        return self.params.step_m if self.params.step_m is not None else 0.5 * scores.radius_m

    def heading_of(self, agent: int) -> np.ndarray | None:
        """Unit vector of an agent's last heading, or ``None`` before it has one."""
        return self._plans[agent].heading

    def set_heading(self, agent: int, heading: np.ndarray | None) -> None:
        """Replace an agent's remembered heading (unit vector or ``None``)."""
        self._plans[agent].heading = heading

    def head_toward(
        self,
        agent: int,
        position_xy: np.ndarray,
        goal_xy: np.ndarray,
        min_distance_m: float = 0.0,
    ) -> np.ndarray | None:
        """Turn an agent's heading toward ``goal_xy`` unless the goal is too close.

        The heading changes only when the goal lies at least ``min_distance_m`` (and more
        than 0) away; otherwise the previous one is kept. Returns the heading now held
        (``None`` if the agent never had one).
        """
        vec = np.asarray(goal_xy, dtype=float) - position_xy
        norm = float(np.hypot(*vec))
        if norm > 0.0 and norm >= min_distance_m:
            self._plans[agent].heading = vec / norm
        return self._plans[agent].heading

    def select_waypoint(
        self,
        agent: int,
        observation: AgentObservation,
        position_xy: np.ndarray,
        argmin_xy: np.ndarray,
        argmin_f: float,
    ) -> tuple[np.ndarray, WaypointSource]:
        """The active-inference waypoint rule of Section 8 (override in other planners).

        Called once per agent and tick, after the map update and once the agent's
        pre-programmed waypoints are done. Returns the (unclipped) waypoint [m] and its
        source. Here: one step toward ``argmin F``, keeping the previous heading when
        the vector is shorter than half a cell, holding position before any heading.
        """
        heading = self.heading_of(agent)
        if np.isfinite(argmin_f):
            heading = self.head_toward(agent, position_xy, argmin_xy, 0.5 * self.grid.cell_m)
        if heading is None:
            return position_xy.copy(), WaypointSource.HOLD
        return position_xy + self.step_for(observation.scores) * heading, (
            WaypointSource.FREE_ENERGY
        )

    def _plan(self, observations: Sequence[AgentObservation]) -> TickResult:
        grid = self.grid
        n = self.n_agents
        waypoints = np.empty((n, 2))
        argmin_xy = np.full((n, 2), np.nan)
        argmin_f = np.full(n, np.inf)
        sources: list[WaypointSource] = []
        for k, obs in enumerate(observations):
            pos = np.asarray(obs.position_xy, dtype=float)[:2]
            sw = obs.scores
            w = sw.window
            if not w.is_empty:
                f_win = self._free_energy[w.slices]
                mask = sw.footprint & self._observed[w.slices]
                if mask.any():
                    masked = np.where(mask, f_win, np.inf)
                    flat = int(np.argmin(masked))
                    i, j = divmod(flat, w.shape[1])
                    argmin_f[k] = masked.flat[flat]
                    argmin_xy[k] = grid.center_of(w.i0 + i, w.j0 + j)
            plan = self._plans[k]
            while plan.queue and float(np.hypot(*(plan.queue[0] - pos))) <= (
                self.params.reach_radius_m
            ):
                plan.queue.pop(0)
            if plan.queue:
                target = plan.queue[0]
                sources.append(WaypointSource.PREPROGRAMMED)
                waypoints[k] = target
                self.head_toward(k, pos, target)
                continue
            waypoints[k], source = self.select_waypoint(k, obs, pos, argmin_xy[k], argmin_f[k])
            sources.append(source)
        waypoints = grid.clip_xy(waypoints)
        if self.params.min_separation_m > 0 and n > 1:
            waypoints = deconflict(waypoints, self.params.min_separation_m, grid)
        return TickResult(
            tick=self.tick_count,
            waypoints=waypoints,
            argmin_xy=argmin_xy,
            argmin_f=argmin_f,
            sources=tuple(sources),
        )


def deconflict(
    waypoints: np.ndarray, min_separation_m: float, grid: Grid, iterations: int = 100
) -> np.ndarray:
    """Push waypoints apart until every pair is ``min_separation_m`` apart (or give up).

    Each pass looks at every pair at once (the ``O(N_agents^2)`` term of eq. 28) and
    moves both points of every pair that is too close by half its shortfall along the
    line joining them (east for coincident points), then clips to the map. Passes
    repeat until no pair is short by more than a micrometre or ``iterations`` run out
    (which can happen only when the map is too small for the team).

    Parameters
    ----------
    waypoints : ndarray, shape (n, 2)
        Tentative waypoints [m].
    min_separation_m : float
        Required separation [m].
    grid : Grid
        Map, to clip to.
    iterations : int
        Maximum number of passes.

    Returns
    -------
    ndarray, shape (n, 2)
        Deconflicted waypoints.
    """
    pts = np.array(waypoints, dtype=float)
    n = pts.shape[0]
    # Points as complex numbers x + iy: a pass is then a handful of numpy calls on
    # (n, n) arrays, which is what a pass costs for a team of ten.
    z = pts[:, 0] + 1j * pts[:, 1]
    upper = np.triu(np.ones((n, n), dtype=bool), k=1)
    lo_x, hi_x = 0.5 * grid.cell_m, grid.width_m - 0.5 * grid.cell_m
    lo_y, hi_y = 0.5 * grid.cell_m, grid.height_m - 0.5 * grid.cell_m
    for _ in range(iterations):
        delta = z[None, :] - z[:, None]  # [a, b] = z[b] - z[a]
        dist = np.abs(delta)
        short = dist < min_separation_m - 1e-6
        short &= upper
        if not short.any():
            break
        a, b = np.nonzero(short)
        gap = dist[a, b]
        apart = gap > 1e-9
        direction = np.where(apart, delta[a, b] / np.where(apart, gap, 1.0), 1.0)  # east
        # overshoot the half-shortfall slightly so that pairs settle in few passes
        push = (0.5 * (min_separation_m - gap) + 1e-6) * direction
        moves = np.zeros(n, dtype=complex)
        np.add.at(moves, a, -push)
        np.add.at(moves, b, push)
        z = z + moves
        z = np.clip(z.real, lo_x, hi_x) + 1j * np.clip(z.imag, lo_y, hi_y)
    return np.column_stack([z.real, z.imag])
