"""``decay-coverage``: coverage control with information decay (Hubel et al. 2008).

Source: N. Hubel, S. Hirche, A. Gusrialdi, T. Hatanaka, M. Fujita and O. Sawodny,
"Coverage control with information decay in dynamic environments", IFAC Proceedings
Volumes 41(2), 4180-4185 (2008), doi:10.3182/20080706-5-KR-1001.00703 (reference [7] of
the active-inference paper). What we could read of it is its abstract and the account of
the paper we reproduce: an information map that the sensors raise where they look and
that decays over time, so that the robots must come back; a gradient-based control of a
coverage cost that therefore never settles but keeps the team moving within a bounded
set; a time-varying density for moving points of interest. The cost, its gradient and
the way out of a local minimum are those of the effective-coverage framework that paper
builds on (I. I. Hussein and D. M. Stipanovic, "Effective coverage control for mobile
sensor networks with guaranteed collision avoidance", IEEE Transactions on Control
Systems Technology 15(4), 2007); the paper's own constants were not available to us, so
every constant below is ours. ``decay_s`` and ``desired_s`` were tuned on the families'
tuning missions (seeds 1001-1010 of ``tuning.toml``): from a first guess of 60 s and
3 s, a desired level of 1, 10 or 30 s and a decay of 15, 30 or 120 s were tried; 30 s
and 10 s hold targets longer and idle less than the first guess on all three families
(paired on the same missions); a desired level of 30 s holds targets much longer still
(about 0.2 to 0.3 of the time) but idles 1.5-5 s more than 10 s, a trade rather than a
gain. The density's constants, the lattice and ``stuck_fraction`` are untuned first
choices.

The equations as implemented, on a lattice of the map (spacing ``lattice_fraction``
sensor radii, at least a cell), each lattice point ``q`` standing for its share of the
map:

- information, in seconds of observation at the footprint's centre::

      I(q) <- I(q) exp(-dt / T_d) + dt sum_i S_i(q),
      S_i(q) = exp(-|q - p_i|^2 / (2 r^2))  on the cells agent i observed this tick,

  ``S_i`` the sensing function: our sensor's footprint (the cells inside the disc of
  radius ``r`` and visible, as the sensor reports them) with the fall-off of its scores
  (``sigma = r``, :mod:`uavsim.models.sensor`); ``T_d`` is ``decay_s``;
- the density of points of interest, 1 on the unbuilt ground (0 under a building)
  raised where targets were detected (:func:`uavsim.planner.sightings.sightings`)::

      phi(q) = ground(q) (1 + sum_b A exp(-a_b / T_p) exp(-|q - c_b|^2 / (2 s_b^2))),
      s_b = s_0 + v a_b,

  one bump per point of interest ``b`` at its last sighting ``c_b``, ``a_b`` seconds
  ago: weight ``A`` (``poi_weight``) that decays with ``T_p`` (``poi_memory_s``) while
  the bump spreads at the speed ``v`` a target may have driven since (``poi_speed_m_s``;
  ``s_0`` the lattice spacing). A sighting within ``3 s_b`` of a bump moves it there and
  restarts its clock; one farther off starts a new bump;
- the coverage error and its rate (Hussein and Stipanovic's cubic penalty of the
  shortfall below the desired level ``C*``, ``desired_s``)::

      e = sum_q h(C* - I(q)) phi(q),  h(x) = max(0, x)^3,
      W(q) = h'(C* - I(q)) phi(q) v(q) = 3 max(0, C* - I(q))^2 phi(q) v(q),
      G_i(p) = sum_q W(q) S(p, q) dA,    -de/dt = sum_i G_i(p_i) - (decay),

  ``v(q) = 0`` under every occluder the scene declares (buildings and canopy: the camera
  never sees the ground there, so flying over it gains nothing), 1 elsewhere;
- the control: ``u_i = k grad G_i(p_i)``, the gradient of the rate at which agent ``i``
  removes error (the steepest descent of ``e``); ``grad G`` by central differences one
  lattice spacing apart (which also counts the disc's edge, where our sensing function
  is cut off).

How a gradient step becomes a waypoint: the waypoint is one ``agent.step_m`` along
``grad G_i`` (the controller flies toward it at its cruise speed, as for every planner),
so the gain ``k`` only sets what counts as a local minimum. Local minimum: when a step
along the gradient would raise ``G_i`` by less than ``stuck_fraction`` of the rate of a
footprint over fully deficient open ground (``3 C*^2 2 pi r^2 (1 - e^-1/2)``), the agent
is stuck (everything near it covered, or a flat deficient plain); as Hussein and
Stipanovic do, it then flies straight to a point that is still deficient: the nearest
lattice point beyond its footprint whose ``W`` is at least half the largest on the map
(of those within a spacing of the nearest, the one best aligned with its heading), until
the gradient frees it again or it gets there.

Adaptations: fixed altitude (the sensing function is the footprint at the agent's own
altitude); waypoints at the planner's rate as above; buildings and canopy through
``v`` and ``phi`` (declared occluders only; ground hidden behind a building is counted
as the sensor reports it), and waypoints turned off building footprints
(:class:`uavsim.planner.ground.Ground`); the map's bounds: the lattice covers the map
and steps are clipped onto it; any team size (each agent's gradient is that of its own
rate; the team shares one information map), map size and cell size (the lattice is in
sensor radii, at least a cell).

Pure numpy; no PyBullet.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uavsim.models.grid import Grid
from uavsim.models.options import check_bounds
from uavsim.models.scene import footprint_mask
from uavsim.planner.ground import Ground, GroundPlanner
from uavsim.planner.protocol import AgentView, PlannerView
from uavsim.planner.sightings import sightings

__all__ = ["DecayCoverageOptions", "DecayCoveragePlanner", "InformationLattice"]

#: A bump whose weight has decayed below this is forgotten [-].
_BUMP_FLOOR = 1e-3


@dataclass(frozen=True)
class DecayCoverageOptions:
    """Options of the ``decay-coverage`` planner."""

    #: ``T_d``, the time constant of the information decay [s], ``> 0``.
    decay_s: float = 30.0
    #: ``C*``, the desired information, in seconds of observation at a footprint's centre [s],
    #: ``> 0``.
    desired_s: float = 10.0
    #: ``A``, the density of a fresh sighting over that of open ground [-], ``>= 0``.
    poi_weight: float = 20.0
    #: ``T_p``, the time constant of a point of interest's weight [s], ``> 0``.
    poi_memory_s: float = 30.0
    #: ``v``, the speed at which a point of interest's density spreads [m/s], ``>= 0``.
    poi_speed_m_s: float = 1.5
    #: Spacing of the information lattice in sensor radii (at least one cell) [-], ``> 0``.
    lattice_fraction: float = 0.1
    #: A step along the gradient that gains less than this share of a fully deficient footprint's
    #: rate counts as a local minimum [-], ``>= 0``.
    stuck_fraction: float = 0.02

    def __post_init__(self) -> None:
        positive, non_negative = "finite > 0", "finite >= 0"
        check_bounds(
            self,
            decay_s=positive,
            desired_s=positive,
            poi_memory_s=positive,
            lattice_fraction=positive,
            poi_weight=non_negative,
            poi_speed_m_s=non_negative,
            stuck_fraction=non_negative,
        )


class InformationLattice:
    """The information map ``I``, the ground and the visibility on a lattice of the map.

    Parameters
    ----------
    grid : Grid
        The map.
    stride : int
        Lattice spacing in cells, ``>= 1``; lattice points sit at the centres of the
        cells ``stride // 2 + n stride`` of each axis.
    ground, visible : ndarray of bool, shape (rows, cols)
        Cells not under a building, and cells not under any declared occluder.
    """

    def __init__(self, grid: Grid, stride: int, ground: np.ndarray, visible: np.ndarray) -> None:
        self.grid = grid
        self.stride = int(stride)
        self.rows = np.arange(self.stride // 2, grid.rows, self.stride)
        self.cols = np.arange(self.stride // 2, grid.cols, self.stride)
        self.x = (self.cols + 0.5) * grid.cell_m
        self.y = (self.rows + 0.5) * grid.cell_m
        sub = np.ix_(self.rows, self.cols)
        self.ground = np.asarray(ground, dtype=bool)[sub]
        self.visible = np.asarray(visible, dtype=bool)[sub]
        self.info = np.zeros((self.rows.size, self.cols.size))

    @property
    def spacing_m(self) -> float:
        """Lattice spacing [m]."""
        return self.stride * self.grid.cell_m

    @property
    def sample_area_m2(self) -> float:
        """Map area each lattice point stands for [m^2]."""
        return self.spacing_m**2

    def block(self, i0: int, i1: int, j0: int, j1: int) -> tuple[slice, slice]:
        """Lattice index ranges of the points whose cells lie in ``[i0, i1) x [j0, j1)``."""
        s, off = self.stride, self.stride // 2
        a = max(0, -(-(i0 - off) // s))
        b = max(a, -(-(i1 - off) // s))
        c = max(0, -(-(j0 - off) // s))
        d = max(c, -(-(j1 - off) // s))
        return slice(a, min(b, self.rows.size)), slice(c, min(d, self.cols.size))

    def decay(self, dt_s: float, decay_s: float) -> None:
        """``I <- I exp(-dt / T_d)``."""
        self.info *= math.exp(-dt_s / decay_s)

    def sense(self, agent: AgentView, dt_s: float) -> None:
        """``I += dt S_i`` on the lattice points the agent observed this tick."""
        sw = agent.scores
        win = sw.window
        if win.is_empty or not sw.radius_m > 0:
            return
        bi, bj = self.block(win.i0, win.i1, win.j0, win.j1)
        rows, cols = self.rows[bi], self.cols[bj]
        if rows.size == 0 or cols.size == 0:
            return
        seen = sw.observed[np.ix_(rows - win.i0, cols - win.j0)]
        nadir = sw.nadir_xy
        dx = self.x[bj] - nadir[0]
        dy = self.y[bi] - nadir[1]
        gain = np.exp(-(dy[:, None] ** 2 + dx[None, :] ** 2) / (2.0 * sw.radius_m**2))
        self.info[bi, bj] += dt_s * np.where(seen, gain, 0.0)


class DecayCoveragePlanner(GroundPlanner[DecayCoverageOptions]):
    """Gradient of the decayed-information coverage error, per agent (module docstring);
    built as :class:`~uavsim.planner.ground.GroundPlanner` says."""

    Options = DecayCoverageOptions

    def _start_state(self) -> None:
        self.lattice: InformationLattice | None = None
        #: points of interest: [x, y, time of the last sighting]
        self.bumps: list[list[float]] = []
        self._goals: list[np.ndarray | None] = []
        self._headings: list[np.ndarray | None] = []

    def reset(self, grid: Grid, n_agents: int, rng: np.random.Generator) -> None:
        """Forget the information, the points of interest and the goals."""
        self.lattice = None
        self.bumps = []
        self._goals = [None] * n_agents
        self._headings = [None] * n_agents

    # ------------------------------------------------------------------ fields
    def _lattice(self, view: PlannerView, ground: Ground) -> InformationLattice | None:
        lat = self.lattice
        if lat is not None:
            return lat
        radii = [a.radius_m for a in view.agents if a.radius_m > 0]
        if not radii:
            return None
        grid = view.grid
        stride = max(1, int(self.options.lattice_fraction * min(radii) / grid.cell_m))
        visible = ~footprint_mask(grid, ground.occluders)
        self.lattice = InformationLattice(grid, stride, ~ground.built, visible)
        return self.lattice

    def see_targets(self, view: PlannerView, spacing_m: float) -> None:
        """Move or add the points of interest at this tick's sightings."""
        now = view.time_s
        o = self.options
        for agent in view.agents:
            for xy in sightings(agent.scores, view.grid):
                best, best_d = -1, math.inf
                for n, (bx, by, t0) in enumerate(self.bumps):
                    d = math.hypot(xy[0] - bx, xy[1] - by)
                    if d <= 3.0 * (spacing_m + o.poi_speed_m_s * (now - t0)) and d < best_d:
                        best, best_d = n, d
                if best >= 0:
                    self.bumps[best] = [float(xy[0]), float(xy[1]), now]
                else:
                    self.bumps.append([float(xy[0]), float(xy[1]), now])
        keep = o.poi_weight * np.exp(
            -(now - np.array([b[2] for b in self.bumps])) / o.poi_memory_s
        )
        self.bumps = [b for b, w in zip(self.bumps, keep, strict=True) if w >= _BUMP_FLOOR]

    def density(self, lat: InformationLattice, time_s: float) -> np.ndarray:
        """``phi`` on the lattice at ``time_s`` [-], shape of the lattice."""
        o = self.options
        phi = np.ones(lat.info.shape)
        for bx, by, t0 in self.bumps:
            age = time_s - t0
            spread = lat.spacing_m + o.poi_speed_m_s * age
            gx = np.exp(-((lat.x - bx) ** 2) / (2.0 * spread**2))
            gy = np.exp(-((lat.y - by) ** 2) / (2.0 * spread**2))
            phi += o.poi_weight * math.exp(-age / o.poi_memory_s) * np.outer(gy, gx)
        return np.where(lat.ground, phi, 0.0)

    def weight(self, lat: InformationLattice, time_s: float) -> np.ndarray:
        """``W = 3 max(0, C* - I)^2 phi v`` on the lattice [s^2]."""
        short = np.maximum(0.0, self.options.desired_s - lat.info)
        return 3.0 * short * short * self.density(lat, time_s) * lat.visible

    @staticmethod
    def rates(
        lat: InformationLattice, w: np.ndarray, points: np.ndarray, radius_m: float
    ) -> np.ndarray:
        """``G(p) = sum_q W(q) S(p, q) dA`` at each of ``points`` [s^2 m^2], shape (m,)."""
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        grid = lat.grid
        lo, hi = pts.min(axis=0) - radius_m, pts.max(axis=0) + radius_m
        win = grid.window(0.5 * (lo + hi), 0.5 * float(np.max(hi - lo)))
        bi, bj = lat.block(win.i0, win.i1, win.j0, win.j1)
        sub = w[bi, bj]
        dx = lat.x[bj][None, None, :] - pts[:, 0, None, None]
        dy = lat.y[bi][None, :, None] - pts[:, 1, None, None]
        d2 = dx * dx + dy * dy
        s = np.where(d2 <= radius_m * radius_m, np.exp(-d2 / (2.0 * radius_m**2)), 0.0)
        return np.einsum("mij,ij->m", s, sub) * lat.sample_area_m2

    def gradient(
        self, lat: InformationLattice, w: np.ndarray, xy: np.ndarray, radius_m: float
    ) -> np.ndarray:
        """``grad G`` at ``xy`` by central differences one lattice spacing apart [s^2 m]."""
        h = lat.spacing_m
        p = np.asarray(xy, dtype=float)
        offsets = np.array([[h, 0.0], [-h, 0.0], [0.0, h], [0.0, -h]])
        pts = p[None, :] + offsets
        g = self.rates(lat, w, pts, radius_m)
        return np.array([g[0] - g[1], g[2] - g[3]]) / (2.0 * h)

    def full_rate(self, radius_m: float) -> float:
        """``G`` of a footprint over fully deficient open ground [s^2 m^2]."""
        c = self.options.desired_s
        return 3.0 * c * c * 2.0 * math.pi * radius_m**2 * (1.0 - math.exp(-0.5))

    # ------------------------------------------------------------------ plan
    def _escape(
        self, lat: InformationLattice, w: np.ndarray, agent: AgentView, heading: np.ndarray | None
    ) -> np.ndarray | None:
        """The nearest deficient lattice point beyond the footprint (module docstring)."""
        top = float(w.max(initial=0.0))
        if not top > 0:
            return None
        ii, jj = np.nonzero(w >= 0.5 * top)
        vx = lat.x[jj] - agent.position_xy[0]
        vy = lat.y[ii] - agent.position_xy[1]
        d = np.hypot(vx, vy)
        far = d > agent.radius_m
        if not far.any():
            far = d > 0
            if not far.any():
                return None
        ii, jj, vx, vy, d = ii[far], jj[far], vx[far], vy[far], d[far]
        near = d <= d.min() + lat.spacing_m
        ii, jj, vx, vy, d = ii[near], jj[near], vx[near], vy[near], d[near]
        align = (vx * heading[0] + vy * heading[1]) / d if heading is not None else -d
        k = int(np.argmax(align))
        return np.array([lat.x[jj[k]], lat.y[ii[k]]])

    def _step(
        self, lat: InformationLattice, w: np.ndarray, agent: AgentView, ground: Ground
    ) -> np.ndarray:
        k = agent.index
        r = agent.radius_m
        grad = self.gradient(lat, w, agent.position_xy, r)
        norm = float(np.hypot(*grad))
        stuck = agent.step_m * norm < self.options.stuck_fraction * self.full_rate(r)
        goal = self._goals[k]
        if not stuck:
            self._goals[k] = None
            self._headings[k] = grad / norm
        else:
            if goal is not None:
                gi = int(np.argmin(np.abs(lat.y - goal[1])))
                gj = int(np.argmin(np.abs(lat.x - goal[0])))
                reached = float(np.hypot(*(goal - agent.position_xy))) <= agent.step_m
                if reached or w[gi, gj] < 0.5 * float(w.max(initial=0.0)):
                    goal = None
            if goal is None:
                goal = self._escape(lat, w, agent, self._headings[k])
            self._goals[k] = goal
            if goal is not None:
                vec = goal - agent.position_xy
                dist = float(np.hypot(*vec))
                if dist > 0:
                    self._headings[k] = vec / dist
        heading = self._headings[k]
        if heading is None:
            return agent.position_xy.copy()
        return ground.step(agent.position_xy, heading, agent.step_m)

    def plan(self, view: PlannerView) -> np.ndarray:
        """Update the information and the density; one step per planned agent."""
        ground = self._ground.get(view.grid, view.occluders)
        waypoints = view.positions()
        lat = self._lattice(view, ground)
        if lat is None:
            return waypoints
        lat.decay(view.dt_s, self.options.decay_s)
        for agent in view.agents:
            lat.sense(agent, view.dt_s)
        self.see_targets(view, lat.spacing_m)
        w = self.weight(lat, view.time_s)
        for agent in view.agents:
            if not agent.planned:
                if agent.route_heading is not None:
                    self._headings[agent.index] = agent.route_heading
                continue
            if agent.radius_m > 0:
                waypoints[agent.index] = self._step(lat, w, agent, ground)
        return ground.settle(waypoints, view.min_separation_m)
