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
expected number of confirmed detections weighted by ``c``. Hence

.. math::

    G_k = -\sum_{c \in D_k} \big[H_b(p_c w_{kc}) - p_c H_b(w_{kc})\big]
          - c \sum_{c \in D_k} m_{t,c}\, w_{kc},

and the agent flies one step along ``argmin_k G_k``. Ties (e.g. a vacuous map) go to
the heading closest to the current one.

Numerics: the epistemic sum runs on a lattice of about a tenth of ``r`` (each sample
standing for the cells around it, so both sums are in nats per cell); the pragmatic sum
runs at full resolution but only over the few cells with ``m_t > 1e-4`` (the map is
sparse in ``m_t``). Cost per agent and tick: ``O(K (r / lattice)^2 + K n_{m_t})``.

Pure numpy; no PyBullet.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from models.grid import Grid
from planner.aif import ActiveInferencePlanner, AgentObservation, PlannerParams, WaypointSource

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

    def expected_free_energy(
        self, position_xy: np.ndarray, radius_m: float, step_m: float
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
        epistemic = information_gain(p[None, :], w).sum(axis=1) * float(stride * stride)
        if self.target_preference > 0:
            block = self.m_t[win.slices]
            ii, jj = np.nonzero(block > _MT_FLOOR)
            if ii.size:
                mt = block[ii, jj]
                cx = (win.j0 + jj + 0.5) * grid.cell_m
                cy = (win.i0 + ii + 0.5) * grid.cell_m
                e2 = (cx[None, :] - nadirs[:, 0:1]) ** 2 + (cy[None, :] - nadirs[:, 1:2]) ** 2
                we = np.where(e2 <= r2, np.exp(-e2 * inv), 0.0)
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
        g, _, _ = self.expected_free_energy(position_xy, observation.scores.radius_m, step)
        heading = self.heading_of(agent)
        # ties (to 1e-9 relative) go to the heading closest to the current one
        scale = max(1.0, float(np.max(np.abs(g))))
        best = g <= g.min() + 1e-9 * scale
        if heading is not None:
            align = self.headings @ heading
            k = int(np.argmax(np.where(best, align, -np.inf)))
        else:
            k = int(np.argmax(best))
        self.set_heading(agent, self.headings[k].copy())
        return position_xy + step * self.headings[k], WaypointSource.FREE_ENERGY
