r"""The idleness budget: the knob's priority held only while the land is as fresh as a
patrol would keep it.

The priority knob ``rho`` trades coverage for target hold at a fixed rate; where that
rate is worth paying differs from mission to mission (on a wide map with few targets
holding them costs little idleness, on a strip of fast movers it costs much). With a
budget ``beta`` (``idleness_budget``) the planner pays for holding only while the team's
land is within ``beta`` times what a patrol would leave it at: at each tick ``n`` (time
``t = n dt``) it compares the map's *current* mean idleness, from the belief's last-seen
ticks ``l_c`` (0 for a cell never seen, so that it ages from the mission's start, as the
metric counts it),

.. math::

    I_t = \frac{dt}{|C|} \sum_{c \in C} (n - l_c),

with ``I_ref``, the mean idleness the cyclic patrol (:mod:`uavsim.planner.patrol`) would
have at that time, from a shadow patrol flown beside the mission: the patrol's tour
through the map's footprint lattice (lanes ``1.6 r`` apart, ``r`` the team's least sensor
radius), the team's agents evenly spaced along it (from its start), each following it by
the patrols' own rule (:func:`uavsim.planner.patrol.follow_tour`: its place the nearest
point of the tour within two waypoint steps ahead, its aim one step beyond, so it cuts the
corners as the patrol does) and moving toward that aim at the speed ``v`` the team has
shown, each seeing every cell within its sensor radius but those under a declared occluder
(which no one sees), on a lattice of the map's cells about ``r / 8`` apart; ``I_ref`` is
the mean over that lattice of the same ages. (A closed form, ``t (1 - t / 2P)`` until the
tour's period ``P = L / (m v)`` and ``P / 2`` after, ``L`` the tour's length and ``m`` the
team's size, was tried first: it is 1.2-1.4 times what the patrol flies, by how much its
lanes' footprints overlap. A shadow moving along the tour itself, corners and all, was
1.06 times on `paper-random`'s tuning missions, where one agent cuts each corner by up to
its 50 m waypoint step between lanes 160 m apart.)

The priority of the tick is ``rho s_t`` with

.. math::

    s_t = \mathrm{clip}\Big(\frac{(\beta + \delta) I^{\mathrm{ref}}_t - I_t}
    {\delta I^{\mathrm{ref}}_t}, 0, 1\Big), \qquad \delta = 0.1:

the whole priority while ``I_t <= beta I_ref``, none (coverage alone) from ``(beta +
delta) I_ref``, linear between (so the weights do not jump from one tick to the next).
The expected free energy keeps its terms; the budget sets the precision of the
preference for targets against the information gain, tick by tick, from an outcome the
agent observes (its map's staleness): an adaptation of the weights, not a term of ``G``.

The speed ``v`` is what the team has shown it can fly: the largest, over the ticks so
far, of the team's median ground speed between two views (the planner is not told the
vehicles' speed; a largest rather than a mean, so that agents holding targets, slow, do
not lower ``v`` and so raise the budget that lets them hold). The shadow leaves out the
patrol's way to its slots and its turns. Until a sensor radius is known the budget does
not bind (``s_t = 1``).
"""

from __future__ import annotations

import numpy as np

from uavsim.models.scene import footprint_mask
from uavsim.planner.baselines import carrot
from uavsim.planner.patrol import PatrolOptions, Tour, follow_tour, lattice_tour
from uavsim.planner.protocol import PlannerView

__all__ = ["PATROL_SPACING", "RAMP", "IdlenessBudget"]

#: The shadow patrol's lane spacing in sensor radii [-], the patrols' default.
PATROL_SPACING = PatrolOptions().spacing_factor
#: ``delta``: the budget's ramp from the whole priority to none, in ``I_ref`` [-].
RAMP = 0.1


class IdlenessBudget:
    """``s_t``, the share of the priority a tick may spend on targets.

    Parameters
    ----------
    budget : float
        ``beta`` [-], ``> 0``: the mean idleness allowed, in a patrol's.
    """

    def __init__(self, budget: float) -> None:
        self.budget = float(budget)
        self.reset()

    def reset(self) -> None:
        """Forget the speed shown and the shadow patrol (a new mission)."""
        self._last_xy = np.zeros((0, 2))
        self._speed = 0.0
        self._tour: Tour | None = None
        self._arc = np.zeros(0)
        self._shadow_xy = np.zeros((0, 2))
        self._cells = np.zeros((0, 2))
        self._visible = np.zeros(0, dtype=bool)
        self._shadow_seen = np.zeros(0, dtype=np.int64)
        #: the last tick's ``I_t``, ``I_ref`` [s] and ``s_t`` [-] (read-outs)
        self.idleness_s = 0.0
        self.reference_s = 0.0
        self.share = 1.0

    @property
    def shadow_xy(self) -> np.ndarray:
        """Where the shadow patrol's agents are [m], shape (n, 2) (empty before the tour is
        laid out)."""
        return self._shadow_xy.copy()

    @property
    def speed_m_s(self) -> float:
        """``v``, the fastest median ground speed the team has shown so far [m/s]."""
        return self._speed

    def _lay_out(self, view: PlannerView, radius_m: float) -> None:
        grid = view.map.grid
        self._tour = Tour(
            lattice_tour((0.0, grid.width_m, 0.0, grid.height_m), PATROL_SPACING * radius_m)
        )
        n = len(view.agents)
        self._arc = self._tour.length_m * np.arange(n) / n
        self._shadow_xy = np.array([self._tour.point_at(float(a)) for a in self._arc])
        stride = max(1, int(radius_m / (8.0 * grid.cell_m)))
        xs, ys = grid.cell_centers_x[::stride], grid.cell_centers_y[::stride]
        gx, gy = np.meshgrid(xs, ys)
        self._cells = np.column_stack([gx.ravel(), gy.ravel()])
        blocked = footprint_mask(grid, view.occluders)[::stride, ::stride]
        self._visible = ~blocked.ravel()
        self._shadow_seen = np.zeros(len(self._cells), dtype=np.int64)

    def _fly_shadow(self, view: PlannerView, radii: np.ndarray) -> None:
        tour = self._tour
        assert tour is not None
        reach = self._speed * view.dt_s
        for k, (agent, r) in enumerate(zip(view.agents, radii, strict=True)):
            self._arc[k], aim = follow_tour(
                tour, self._shadow_xy[k], float(self._arc[k]), agent.step_m
            )
            self._shadow_xy[k] = carrot(self._shadow_xy[k], aim, reach)
            if not r > 0:
                continue
            d2 = np.sum((self._cells - self._shadow_xy[k]) ** 2, axis=1)
            self._shadow_seen[(d2 <= r * r) & self._visible] = view.tick

    def observe(self, view: PlannerView) -> float:
        """``s_t`` of this view (see the module docstring), in ``[0, 1]``."""
        xy = np.array([a.position_xy for a in view.agents], dtype=float).reshape(-1, 2)
        if self._last_xy.shape == xy.shape:
            steps = np.hypot(*(xy - self._last_xy).T) / view.dt_s
            self._speed = max(self._speed, float(np.median(steps)))
        self._last_xy = xy
        radii = np.array([a.radius_m for a in view.agents], dtype=float)
        last = np.asarray(view.map.last_seen)
        self.idleness_s = (view.tick - float(last.mean())) * view.dt_s
        if self._tour is None:
            if not np.any(radii > 0):
                self.reference_s, self.share = 0.0, 1.0
                return self.share
            self._lay_out(view, float(np.min(radii[radii > 0])))
        self._fly_shadow(view, radii)
        self.reference_s = (view.tick - float(self._shadow_seen.mean())) * view.dt_s
        if not self.reference_s > 0:
            self.share = 1.0
            return self.share
        room = ((self.budget + RAMP) * self.reference_s - self.idleness_s) / (
            RAMP * self.reference_s
        )
        self.share = float(np.clip(room, 0.0, 1.0))
        return self.share
