r"""An expected-free-energy planner, ``efe`` (issue 5; our variant, not the paper's).

The paper's agent moves toward the cell of least *variational* free energy inside its
current footprint (Section 8): it looks only at what it sees now. An active-inference
agent that plans chooses the policy of least *expected* free energy ``G`` of the
observations it would make. Here a policy is one of ``K`` candidate headings ``h_k``
(default 16); flying it puts the nadir at ``x_k = x + step h_k`` (clipped to the map)
at the next waypoint, and the sensor would then observe the predicted footprint
``D_k``: the cells within the sensor radius ``r`` of ``x_k``.

Derivation
----------
Per cell ``c`` the hidden state is ``theta_c in {T, F}`` (a target / empty) and the
outcome is ``o_c in {1, 0}`` (detected / not). The agent's belief is its generative
model, the fused evidence map: the pignistic probability ``p_c = q_t = (1 + m_t - m_f)
/ 2`` (eq. 25). The sensor model is the score profile of the footprint: a target at
ground distance ``d`` from the nadir is detected with probability
``w(d) = exp(-d^2 / (2 r^2))`` (the shape of the scores, ``sigma = r``; no false
detections, so ``P(o=1 | F) = 0``). Cells are independent given the policy, so ``G``
is a sum over cells. With a preference ``p~(o)`` over outcomes, the standard
decomposition (Friston et al. 2015; Parr & Friston 2019) is

.. math::

    G_k = \sum_{c \in D_k} \Big(
          - \underbrace{E_{q(o_c|\pi_k)}\, D_{KL}[q(\theta_c|o_c) \,\|\, q(\theta_c)]}
            _{\text{epistemic value } = I(\theta_c; o_c)}
          - \underbrace{E_{q(o_c|\pi_k)} \ln \tilde p(o_c)}_{\text{pragmatic value}}
          \Big).

The expected KL divergence between posterior and prior beliefs is the mutual
information between state and outcome. With ``P(o=1) = p w``,

.. math::

    I(\theta_c; o_c) = H_b(p_c w) - p_c H_b(w), \qquad
    H_b(x) = -x \ln x - (1-x) \ln(1-x),

since ``H(o | F) = 0`` and ``H(o | T) = H_b(w)``. It is largest (``ln 2`` at
``w = 1``) where the map is vacuous (``p = 1/2``) and falls where repeated negative
evidence has driven ``m_f`` up, so it pulls the agent to unexplored land and to land
whose evidence has faded by diffusion; it is the information-gain part of ``G``.

The preference for seeing targets is ``ln p~(o=1) - ln p~(o=0) = c`` nats
(``target_preference``). Its expectation needs the probability of a detection; using
the pignistic ``p`` would make unexplored land (``p = 1/2``) as attractive as a
confirmed target, so we take the evidence-backed lower probability, the belief
``Bel(T) = m_t``: the pragmatic value is ``c * sum_c m_t,c w_c`` (up to a constant), the
expected number of confirmed detections weighted by ``c``. The default ``c = 4`` nats
makes a confirmed target cell worth about six vacuous cells (``ln 2`` each); it was set
before the evaluation sweep, not tuned on it. Hence

.. math::

    G_k = -\sum_{c \in D_k} \big[H_b(p_c w_{kc}) - p_c H_b(w_{kc})\big]
          - c \sum_{c \in D_k} m_{t,c}\, w_{kc},

and the agent flies one step along ``argmin_k G_k``. Ties (e.g. a vacuous map) go to
the heading closest to the current one.

Several agents share the map, so ``G`` is that of the team's joint policy. Outcomes of
one cell seen by several agents are independent given the state, so a target there is
detected with ``W = 1 - prod_a (1 - w_a)``. Agents choose in turn (agent order, each
tick): agent ``k`` scores its headings by their *marginal* contribution to the team's
``G``, the others being where they have just chosen to go (agents before ``k``) or
where they are (agents after ``k``), with combined detection probability ``w_o``:
epistemic ``I(p, 1 - (1 - w_o)(1 - w)) - I(p, w_o)`` and pragmatic
``c m_t [(1 - (1 - w_o)(1 - w)) - w_o] = c m_t w (1 - w_o)``. Land and targets that a
team-mate will see anyway are worth little, which spreads the team out. With one agent
(``w_o = 0``) this is the single-agent ``G`` above.

A policy whose straight step passes within ``params.min_separation_m``
of another agent's current position is ruled out (``G = +inf``; an impossible outcome
has infinite surprise), so agents do not fly through each other. Waypoint
deconfliction alone keeps the *waypoints* apart, not the paths to them, and the swarm's
vehicles collide in mid-air without this. When every heading is ruled out, the agent
takes the one that keeps farthest from the others.

Numerics: the epistemic sum runs on a lattice of about a tenth of ``r`` (each sample
standing for the cells around it, so both sums are in nats per cell); the pragmatic sum
runs at full resolution but only over the few cells with ``m_t > 1e-4`` (the map is
sparse in ``m_t``). Cost per agent and tick: ``O((K + n_agents) (r / lattice)^2 + K n_{m_t})``.

Pure numpy; no PyBullet.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from models.grid import Grid
from planner.aif import (
    ActiveInferencePlanner,
    AgentObservation,
    PlannerParams,
    TickResult,
    WaypointSource,
)

__all__ = ["EfePlanner", "binary_entropy", "information_gain"]

#: m_t below which a cell is left out of the pragmatic sum [-].
_MT_FLOOR = 1e-4


def binary_entropy(x: np.ndarray) -> np.ndarray:
    """``H_b(x) = -x ln x - (1-x) ln(1-x)`` [nats], elementwise, 0 at 0 and 1."""
    x = np.clip(np.asarray(x, dtype=float), 0.0, 1.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        h = -x * np.log(x) - (1.0 - x) * np.log1p(-x)
    return np.nan_to_num(h, nan=0.0)


def information_gain(p: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Mutual information ``I(theta; o) = H_b(p w) - p H_b(w)`` [nats], elementwise.

    Parameters
    ----------
    p : ndarray
        Probability of a target in the cell [-].
    w : ndarray
        Detection probability of a target there [-] (no false detections).
    """
    p = np.asarray(p, dtype=float)
    w = np.asarray(w, dtype=float)
    return binary_entropy(p * w) - p * binary_entropy(w)


class EfePlanner(ActiveInferencePlanner):
    """Expected-free-energy heading selection (see the module docstring).

    Parameters
    ----------
    grid, n_agents, params, preprogrammed, rng
        As :class:`~planner.aif.ActiveInferencePlanner`.
    n_headings : int
        Number of candidate headings ``K`` [-].
    target_preference : float
        ``c``, the preference for a detection over none [nats].
    lattice_fraction : float
        Epistemic lattice spacing in sensor radii [-] (at least one cell).
    """

    def __init__(
        self,
        grid: Grid,
        n_agents: int,
        params: PlannerParams | None = None,
        preprogrammed: Sequence[np.ndarray | Sequence[Sequence[float]]] | None = None,
        rng: np.random.Generator | None = None,
        *,
        n_headings: int = 16,
        target_preference: float = 4.0,
        lattice_fraction: float = 0.1,
    ) -> None:
        super().__init__(grid, n_agents, params, preprogrammed=preprogrammed, rng=rng)
        if int(n_headings) != n_headings or n_headings < 2:
            raise ValueError(f"n_headings: must be an integer >= 2, got {n_headings!r}")
        if not target_preference >= 0:
            raise ValueError(f"target_preference: must be >= 0, got {target_preference!r}")
        if not lattice_fraction > 0:
            raise ValueError(f"lattice_fraction: must be > 0, got {lattice_fraction!r}")
        self.target_preference = float(target_preference)
        self.lattice_fraction = float(lattice_fraction)
        angles = 2.0 * math.pi * np.arange(int(n_headings)) / int(n_headings)
        self.headings = np.column_stack([np.cos(angles), np.sin(angles)])
        self._positions = np.full((self.n_agents, 2), np.nan)
        self._next_nadir = np.full((self.n_agents, 2), np.nan)

    def tick(self, observations: Sequence[AgentObservation]) -> TickResult:
        """As the base class; also notes every agent's position for the separation rule."""
        if len(observations) == self.n_agents:
            for k, obs in enumerate(observations):
                self._positions[k] = np.asarray(obs.position_xy, dtype=float)[:2]
                blind = not obs.scores.radius_m > 0
                self._next_nadir[k] = np.nan if blind else self._positions[k]
        return super().tick(observations)

    def clearance(self, agent: int, position_xy: np.ndarray, step_m: float) -> np.ndarray:
        """Per heading, the least distance from its step to another agent [m], shape (K,).

        ``+inf`` when the agent is alone (or the others' positions are unknown).
        """
        others = np.delete(self._positions, agent, axis=0)
        others = others[np.all(np.isfinite(others), axis=1)]
        if others.size == 0:
            return np.full(len(self.headings), np.inf)
        rel = others - position_xy  # (m, 2)
        along = np.clip(rel @ self.headings.T, 0.0, step_m)  # (m, K) projection on step
        closest = along[..., None] * self.headings[None, :, :]  # (m, K, 2)
        dist = np.linalg.norm(rel[:, None, :] - closest, axis=-1)
        return dist.min(axis=0)

    def expected_free_energy(
        self,
        position_xy: np.ndarray,
        radius_m: float,
        step_m: float,
        others_xy: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``G`` of every candidate heading, with its two parts.

        Parameters
        ----------
        position_xy : ndarray, shape (2,)
            Agent position [m].
        radius_m : float
            Sensor radius ``r`` [m].
        step_m : float
            Waypoint step [m].
        others_xy : ndarray, shape (m, 2), optional
            Nadirs of the team-mates' next observations [m] (same radius assumed);
            ``G`` is then this agent's marginal contribution to the team's.

        Returns
        -------
        G : ndarray, shape (K,)
            Expected free energy of each heading [nats].
        epistemic : ndarray, shape (K,)
            Expected information gain over the predicted footprint [nats].
        pragmatic : ndarray, shape (K,)
            ``c * sum m_t w`` [nats].
        """
        grid = self.grid
        nadirs = grid.clip_xy(position_xy + step_m * self.headings)
        win = grid.window(position_xy, step_m + radius_m)
        k = len(self.headings)
        epistemic = np.zeros(k)
        pragmatic = np.zeros(k)
        if win.is_empty:
            return -(epistemic + pragmatic), epistemic, pragmatic
        inv = 1.0 / (2.0 * radius_m * radius_m)
        r2 = radius_m * radius_m
        stride = max(1, int(self.lattice_fraction * radius_m / grid.cell_m))
        rows = np.arange(win.i0, win.i1, stride)
        cols = np.arange(win.j0, win.j1, stride)
        sub = np.ix_(rows, cols)
        p = (0.5 * (1.0 + self.m_t[sub] - self.m_f[sub])).ravel()
        xs = np.broadcast_to((cols + 0.5) * grid.cell_m, (len(rows), len(cols))).ravel()
        ys = np.broadcast_to(((rows + 0.5) * grid.cell_m)[:, None], (len(rows), len(cols)))
        ys = ys.ravel()
        d2 = (xs[None, :] - nadirs[:, 0:1]) ** 2 + (ys[None, :] - nadirs[:, 1:2]) ** 2
        w = np.where(d2 <= r2, np.exp(-d2 * inv), 0.0)
        others = (
            np.zeros((0, 2)) if others_xy is None else np.asarray(others_xy, float).reshape(-1, 2)
        )

        def team_miss(x: np.ndarray, y: np.ndarray) -> np.ndarray:
            """``prod (1 - w_o)`` of the team-mates at points ``(x, y)``."""
            miss = np.ones(x.shape)
            for ox, oy in others:
                o2 = (x - ox) ** 2 + (y - oy) ** 2
                miss *= 1.0 - np.where(o2 <= r2, np.exp(-o2 * inv), 0.0)
            return miss

        if len(others):
            miss = team_miss(xs, ys)[None, :]
            joint = 1.0 - miss * (1.0 - w)
            gain = information_gain(p[None, :], joint) - information_gain(p, 1.0 - miss)
        else:
            gain = information_gain(p[None, :], w)
        epistemic = gain.sum(axis=1) * float(stride * stride)
        if self.target_preference > 0:
            block = self.m_t[win.slices]
            ii, jj = np.nonzero(block > _MT_FLOOR)
            if ii.size:
                mt = block[ii, jj]
                cx = (win.j0 + jj + 0.5) * grid.cell_m
                cy = (win.i0 + ii + 0.5) * grid.cell_m
                e2 = (cx[None, :] - nadirs[:, 0:1]) ** 2 + (cy[None, :] - nadirs[:, 1:2]) ** 2
                we = np.where(e2 <= r2, np.exp(-e2 * inv), 0.0)
                if len(others):
                    mt = mt * team_miss(cx, cy)
                pragmatic = self.target_preference * (we * mt[None, :]).sum(axis=1)
        return -(epistemic + pragmatic), epistemic, pragmatic

    def select_waypoint(
        self,
        agent: int,
        observation: AgentObservation,
        position_xy: np.ndarray,
        argmin_xy: np.ndarray,
        argmin_f: float,
    ) -> tuple[np.ndarray, WaypointSource]:
        """One step along the heading of least expected free energy."""
        step = self.step_for(observation.scores)
        if not observation.scores.radius_m > 0:  # a blind sensor: nothing to expect
            return position_xy.copy(), WaypointSource.HOLD
        others = np.delete(self._next_nadir, agent, axis=0)
        others = others[np.all(np.isfinite(others), axis=1)]
        g, _, _ = self.expected_free_energy(position_xy, observation.scores.radius_m, step, others)
        separation = self.params.min_separation_m
        if separation > 0 and self.n_agents > 1:
            clear = self.clearance(agent, position_xy, step)
            if np.any(clear >= separation):
                g = np.where(clear >= separation, g, np.inf)
            else:  # boxed in: keep farthest from the others
                g = np.where(clear >= clear.max() - 1e-9, g, np.inf)
        heading = self.heading_of(agent)
        # ties (to 1e-9 relative) go to the heading closest to the current one
        scale = max(1.0, float(np.max(np.abs(g[np.isfinite(g)]))))
        best = g <= g.min() + 1e-9 * scale
        if heading is not None:
            align = self.headings @ heading
            k = int(np.argmax(np.where(best, align, -np.inf)))
        else:
            k = int(np.argmax(best))
        self.set_heading(agent, self.headings[k].copy())
        waypoint = position_xy + step * self.headings[k]
        self._next_nadir[agent] = self.grid.clip_xy(waypoint)
        return waypoint, WaypointSource.FREE_ENERGY
