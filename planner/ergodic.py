"""``ergodic``: spectral multiscale coverage (SMC), the classic of ergodic multi-agent coverage.

Source: G. Mathew and I. Mezic, "Metrics for ergodicity and design of ergodic dynamics
for multi-agent systems", Physica D 240(4-5), 432-442 (2011),
doi:10.1016/j.physd.2010.10.010.

The team's tracks should spend time in every part of the map in proportion to a density
``mu``: the agents are steered so that the metric of ergodicity ``phi(t) = sum_k Lambda_k
|c_k(t) - mu_k|^2`` of their time-averaged tracks falls as fast as it can. The basis, the
coefficients, the metric and the feedback law are those of
:mod:`uavsim.planner.ergodic_metric` (one implementation, also the one that scores every
planner in ``metrics.json``)::

    S_k(t) = N t (c_k(t) - mu_k),   B_j = sum_k Lambda_k S_k grad f_k(x_j(t)),
    u_j = -u_max B_j / |B_j|,

summed over the whole team (every agent's track enters ``c_k``; the law is centralised,
as in the paper).

Density ``mu`` (option ``density``):

``"uniform"`` (default)
    uniform on the unbuilt ground: every cell not under a building the scene declares
    (:func:`uavsim.planner.ergodic_metric.ground_density`; canopy is ground), the density
    of ``metrics.json``'s ``ergodicity``;
``"evidence"``
    an extension, not in the paper: the current belief that a target is present, the
    evidence map's pignistic probability ``q_t`` (eq. 25) on the unbuilt ground,
    renormalised to unit mass at every tick (land seen empty weighs a little less than
    land never seen, a detection a lot more). ``S_k`` then compares the past tracks with
    the present density.

Adaptations to our setting (all here):

- first-order agents at a fixed altitude: ``u_j`` is a direction only, and the waypoint
  is one ``agent.step_m`` along it (:attr:`uavsim.planner.protocol.AgentView.step_m`), so
  the controller flies toward it at its cruise speed, as for every planner (``u_max`` is
  the vehicle's speed, not an option);
- the time integral ``c_k`` takes every agent's position at every planner tick, the
  ticks flown on pre-programmed waypoints included, each weighing one planner period;
- the map's bounds: the basis lives on the map rectangle (its Neumann cosines have no
  normal gradient at the edges), and a step beyond the edge is clipped onto the map;
- buildings: their cells carry no density (``mu`` is zero there), and a waypoint that
  would lie on a building's footprint turns, 15 degrees at a time, to the nearest heading
  whose step ends off it (:meth:`uavsim.planner.ground.Ground.step`);
- ``B_j = 0`` (possible only on a symmetry line of the residual): the agent keeps the
  heading it flew last (or holds its position before it has one);
- the number of modes ``K`` per axis is an option; the paper's own numerical examples
  were not available to us to take a value from. The default, 10, was tuned on the
  families' tuning missions (seeds 1001-1010 of ``tuning.toml``; 5, 10, 20 and 40
  tried): against the metric's 20 (:data:`uavsim.planner.ergodic_metric.DEFAULT_MODES`)
  it idles 0.8 s less on ``paper-random`` in 9 of 10 missions and scores lower on the
  20-mode metric itself (the low modes carry most of its weight), the same on the
  other two families; 5 idles more on ``patrol-wide``. Any team size and map size or
  cell size (the basis is on the grid's extent).

Pure numpy; no PyBullet.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uavsim.models.grid import Grid
from uavsim.models.options import check_choice
from uavsim.planner.ergodic_metric import CosineBasis, feedback, ground_density
from uavsim.planner.ground import Ground, GroundPlanner
from uavsim.planner.protocol import PlannerView

__all__ = ["DENSITIES", "ErgodicOptions", "ErgodicPlanner"]

#: The densities the ``ergodic`` planner can cover (see the module docstring).
DENSITIES = ("uniform", "evidence")


@dataclass(frozen=True)
class ErgodicOptions:
    """Options of the ``ergodic`` planner."""

    #: ``K``, the cosine modes per axis [-], ``>= 2``.
    n_modes: int = 10
    #: ``"uniform"``: the uniform density on the unbuilt ground (the paper's uniform coverage);
    #: ``"evidence"``: the evidence map's belief of a target, renormalised at every tick (an
    #: extension).
    density: str = "uniform"

    def __post_init__(self) -> None:
        if isinstance(self.n_modes, bool) or not (
            int(self.n_modes) == self.n_modes and self.n_modes >= 2
        ):
            raise ValueError(f"n_modes: must be an integer >= 2, got {self.n_modes!r}")
        check_choice(self, "density", DENSITIES)


class ErgodicPlanner(GroundPlanner[ErgodicOptions]):
    """Spectral multiscale coverage: each agent a step along ``-B_j`` (module docstring);
    built as :class:`~uavsim.planner.ground.GroundPlanner` says."""

    Options = ErgodicOptions

    def _start_state(self) -> None:
        self._basis: CosineBasis | None = None
        self._sum = np.zeros((0, 0))
        self._samples = 0
        self._uniform: tuple[Ground, np.ndarray] | None = None
        self._headings: list[np.ndarray | None] = []

    def reset(self, grid: Grid, n_agents: int, rng: np.random.Generator) -> None:
        """Forget the tracks; a new mission on ``grid`` begins."""
        k = self.options.n_modes
        self._basis = CosineBasis.of_grid(grid, k)
        self._sum = np.zeros((k, k))
        self._samples = 0
        self._uniform = None
        self._headings = [None] * n_agents

    @property
    def basis(self) -> CosineBasis:
        """The cosine basis of the mission (after :meth:`reset`)."""
        if self._basis is None:
            raise RuntimeError("reset() must be called before plan()")
        return self._basis

    def target_coefficients(self, view: PlannerView, ground: Ground) -> np.ndarray:
        """``mu_k`` of the density covered at this tick, shape (K, K)."""
        basis = self.basis
        grid = view.grid
        if self.options.density == "evidence":
            weight = ground_density(grid, ground.occluders)
            return basis.density_coefficients(grid, view.map.q_t * weight)
        if self._uniform is None or self._uniform[0] is not ground:
            mu = basis.density_coefficients(grid, ground_density(grid, ground.occluders))
            self._uniform = (ground, mu)
        return self._uniform[1]

    def residual(self, view: PlannerView, ground: Ground) -> np.ndarray:
        """``S_k = N t (c_k - mu_k)`` after adding this tick's positions [s], (K, K)."""
        basis = self.basis
        xy = view.positions()
        self._sum += basis.values(xy).sum(axis=0)
        self._samples += len(xy)
        mu = self.target_coefficients(view, ground)
        return view.dt_s * (self._sum - self._samples * mu)

    def plan(self, view: PlannerView) -> np.ndarray:
        """One step along ``-B_j / |B_j|`` for every planned agent."""
        ground = self._ground.get(view.grid, view.occluders)
        s_k = self.residual(view, ground)
        xy = view.positions()
        b = feedback(self.basis, s_k, xy)
        waypoints = xy.copy()
        for agent in view.agents:
            k = agent.index
            norm = float(np.hypot(*b[k]))
            if norm > 0:
                self._headings[k] = -b[k] / norm
            elif not agent.planned and agent.route_heading is not None:
                self._headings[k] = agent.route_heading
            heading = self._headings[k]
            if agent.planned and heading is not None:
                waypoints[k] = ground.step(agent.position_xy, heading, agent.step_m)
        return ground.settle(waypoints, view.min_separation_m)
