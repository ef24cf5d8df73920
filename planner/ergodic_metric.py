"""Mathew and Mezic's metric of ergodicity on the map, and its feedback law.

Source: G. Mathew and I. Mezic, "Metrics for ergodicity and design of ergodic dynamics
for multi-agent systems", Physica D 240(4-5), 432-442 (2011),
doi:10.1016/j.physd.2010.10.010. The one implementation of the metric: the ``ergodic``
planner (:mod:`uavsim.planner.ergodic`) steers by it and ``metrics.json`` scores every
planner with it (``ergodicity``, :mod:`uavsim.mission.metrics`).

The equations as implemented, on the map rectangle ``[0, L1] x [0, L2]`` (the grid's
extent; ``x1`` east, ``x2`` north):

- the cosine (Neumann) basis, ``K`` modes per axis (``k_i = 0 .. K-1``)::

      f_k(x) = cos(k1 pi x1 / L1) cos(k2 pi x2 / L2) / h_k,
      h_k = sqrt(L1 L2 a(k1) a(k2)),  a(0) = 1, a(k > 0) = 1/2,

  ``h_k`` the norm of the product of cosines, so that ``||f_k||_2 = 1`` on the rectangle;
- the coefficients of the team's time-averaged tracks ``x_j(s)``, ``j = 1 .. N``, and of
  a density ``mu`` (a probability density on the rectangle)::

      c_k(t) = 1/(N t) sum_j int_0^t f_k(x_j(s)) ds,    mu_k = <mu, f_k>;

- the metric, with the Sobolev weights of index ``s = (n + 1)/2 = 3/2`` (``n = 2``)::

      phi(t) = sum_k Lambda_k |c_k(t) - mu_k|^2,   Lambda_k = (1 + |k|^2)^(-3/2),

  the squared ``H^-s`` norm of the difference between the tracks' time-average
  distribution and ``mu`` (truncated at ``K`` modes per axis);
- the feedback law of first-order agents (the limit of a receding-horizon control that
  makes ``phi`` fall fastest at top speed ``u_max``)::

      S_k(t) = N t (c_k(t) - mu_k),   B_j = sum_k Lambda_k S_k grad f_k(x_j(t)),
      u_j = -u_max B_j / |B_j|.

Adaptations (each in one place here):

- the time integral is the sum over the planner ticks' positions, each weighing the
  planner period (the rectangle rule; samples equally spaced in time);
- ``mu_k`` of a density constant on each grid cell is computed with the exact integrals
  of the cosines over the cells (products of one-axis integrals), so the uniform density
  on the whole map has ``mu_k = 0`` for every ``k != 0`` to rounding;
- positions beyond the map's edge (a vehicle overshooting a turn by a few metres) are
  clipped onto it;
- :func:`ergodicity` reports ``phi`` times the map's area ``L1 L2``: the metric of the
  same tracks on the map scaled to unit area (``f_k`` scales as one over the square root
  of the area), a pure number that compares maps of every size.

Pure numpy; no PyBullet.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from uavsim.models.grid import Grid
from uavsim.models.scene import OccluderSpec, building_mask

__all__ = [
    "DEFAULT_MODES",
    "CosineBasis",
    "ergodicity",
    "feedback",
    "ground_density",
    "track_ergodicity",
]

#: Modes per axis of the ``ergodicity`` metric: the shortest wavelength,
#: ``2 L / (K - 1)``, is then 101 m along ``patrol-wide``'s 960 m (chosen when it was the
#: widest family map, against the smallest footprint diameter then, 2 x 50 m on
#: ``urban``), 168 m along ``high-coarse``'s 1600 m: finer modes measure how the track
#: itself is laid out rather than what a footprint around it covers. (On ``town-low``,
#: footprints 60-90 m across, a 400 m side resolves 42 m.)
DEFAULT_MODES = 20


class CosineBasis:
    """The cosine basis on a rectangle, ``K`` modes per axis (see the module docstring).

    Coefficient arrays have shape ``(K, K)``, indexed ``[k2, k1]`` (north, east), like
    the grid's ``[row, col]``.

    Parameters
    ----------
    width_m, height_m : float
        ``L1`` and ``L2`` [m], ``> 0``.
    n_modes : int
        ``K``, ``>= 1``.

    Attributes
    ----------
    wave_x, wave_y : ndarray, shape (K,)
        ``k pi / L`` along each axis [1/m].
    norm : ndarray, shape (K, K)
        ``h_k`` [m].
    weights : ndarray, shape (K, K)
        ``Lambda_k`` [-].
    """

    def __init__(self, width_m: float, height_m: float, n_modes: int) -> None:
        if not (width_m > 0 and height_m > 0):
            raise ValueError(f"width_m, height_m: must be > 0, got {width_m!r}, {height_m!r}")
        if int(n_modes) != n_modes or n_modes < 1:
            raise ValueError(f"n_modes: must be an integer >= 1, got {n_modes!r}")
        self.width_m = float(width_m)
        self.height_m = float(height_m)
        self.n_modes = int(n_modes)
        k = np.arange(self.n_modes, dtype=float)
        self.wave_x = k * np.pi / self.width_m
        self.wave_y = k * np.pi / self.height_m
        half = np.where(k > 0, 0.5, 1.0)
        self.norm = np.sqrt(self.width_m * self.height_m * half[:, None] * half[None, :])
        self.weights = (1.0 + k[:, None] ** 2 + k[None, :] ** 2) ** -1.5

    @classmethod
    def of_grid(cls, grid: Grid, n_modes: int) -> CosineBasis:
        """The basis on the grid's extent."""
        return cls(grid.width_m, grid.height_m, n_modes)

    @property
    def area_m2(self) -> float:
        """``L1 L2`` [m^2]."""
        return self.width_m * self.height_m

    def _clip(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        pts = np.asarray(xy, dtype=float).reshape(-1, 2)
        x = np.clip(pts[:, 0], 0.0, self.width_m)
        y = np.clip(pts[:, 1], 0.0, self.height_m)
        return x, y

    def values(self, xy: np.ndarray) -> np.ndarray:
        """``f_k`` at each point, shape (m, K, K).

        Parameters
        ----------
        xy : array_like, shape (m, 2)
            Points [m] (clipped onto the rectangle).
        """
        x, y = self._clip(xy)
        cx = np.cos(x[:, None] * self.wave_x[None, :])
        cy = np.cos(y[:, None] * self.wave_y[None, :])
        return cy[:, :, None] * cx[:, None, :] / self.norm[None, :, :]

    def coefficients(self, xy: np.ndarray) -> np.ndarray:
        """``c_k`` of equally weighted samples of the tracks (their mean of ``f_k``),
        shape (K, K).

        Parameters
        ----------
        xy : array_like, shape (m, 2)
            The samples [m], ``m >= 1`` (every agent at every sample time).
        """
        x, y = self._clip(xy)
        if x.size == 0:
            raise ValueError("xy: need at least one sample")
        cx = np.cos(x[:, None] * self.wave_x[None, :])
        cy = np.cos(y[:, None] * self.wave_y[None, :])
        return (cy.T @ cx) / (x.size * self.norm)

    def cell_integrals(self, grid: Grid) -> tuple[np.ndarray, np.ndarray]:
        """Integrals of the cosines over each cell's extent along each axis.

        Returns
        -------
        rows : ndarray, shape (K, rows)
            ``int cos(k2 pi x2 / L2) dx2`` over each row's span [m].
        cols : ndarray, shape (K, cols)
            ``int cos(k1 pi x1 / L1) dx1`` over each column's span [m].
        """
        return (
            _interval_integrals(self.wave_y, grid.rows, grid.cell_m),
            _interval_integrals(self.wave_x, grid.cols, grid.cell_m),
        )

    def density_coefficients(self, grid: Grid, density: np.ndarray) -> np.ndarray:
        """``mu_k`` of a density constant on each cell, normalised to unit mass.

        Parameters
        ----------
        grid : Grid
            The map (its extent should be the basis's).
        density : ndarray, shape (rows, cols)
            Non-negative weights, not all zero (any scale: normalised here).

        Returns
        -------
        ndarray, shape (K, K)
        """
        rho = np.asarray(density, dtype=float)
        if rho.shape != grid.shape:
            raise ValueError(f"density: expected shape {grid.shape}, got {rho.shape}")
        if rho.min() < 0:
            raise ValueError("density: must be >= 0")
        mass = float(rho.sum()) * grid.cell_m * grid.cell_m
        if not mass > 0:
            raise ValueError("density: must have a positive sum")
        iy, ix = self.cell_integrals(grid)
        return (iy @ rho @ ix.T) / (mass * self.norm)

    def gradients(self, xy: np.ndarray) -> np.ndarray:
        """``grad f_k`` at each point, shape (m, 2, K, K) [1/m^2] (east, north)."""
        x, y = self._clip(xy)
        cx = np.cos(x[:, None] * self.wave_x[None, :])
        sx = np.sin(x[:, None] * self.wave_x[None, :])
        cy = np.cos(y[:, None] * self.wave_y[None, :])
        sy = np.sin(y[:, None] * self.wave_y[None, :])
        gx = -cy[:, :, None] * (self.wave_x * sx)[:, None, :]
        gy = -(self.wave_y * sy)[:, :, None] * cx[:, None, :]
        return np.stack([gx, gy], axis=1) / self.norm[None, None, :, :]


def _interval_integrals(wave: np.ndarray, n: int, cell_m: float) -> np.ndarray:
    """``int_{a}^{b} cos(w x) dx`` over the cells ``[i c, (i + 1) c)``, shape (K, n)."""
    edges = np.arange(n + 1, dtype=float) * cell_m
    out = np.empty((wave.size, n))
    out[0] = cell_m if wave[0] == 0 else np.diff(np.sin(wave[0] * edges)) / wave[0]
    if wave.size > 1:
        s = np.sin(wave[1:, None] * edges[None, :])
        out[1:] = np.diff(s, axis=1) / wave[1:, None]
    return out


def ergodicity(basis: CosineBasis, c_k: np.ndarray, mu_k: np.ndarray) -> float:
    """The metric ``sum_k Lambda_k |c_k - mu_k|^2`` times the rectangle's area [-].

    Parameters
    ----------
    basis : CosineBasis
        The basis both coefficient arrays belong to.
    c_k, mu_k : ndarray, shape (K, K)
        Coefficients of the tracks and of the density.
    """
    diff = np.asarray(c_k, dtype=float) - np.asarray(mu_k, dtype=float)
    return float(np.sum(basis.weights * diff * diff)) * basis.area_m2


def feedback(basis: CosineBasis, s_k: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """``B_j = sum_k Lambda_k S_k grad f_k(x_j)`` for each agent, shape (m, 2).

    Parameters
    ----------
    basis : CosineBasis
        The basis.
    s_k : ndarray, shape (K, K)
        ``S_k = N t (c_k - mu_k)`` [s].
    xy : array_like, shape (m, 2)
        Agents' positions [m].

    Returns
    -------
    ndarray, shape (m, 2)
        ``B_j``; each agent's control is ``-u_max B_j / |B_j|``.
    """
    grads = basis.gradients(xy)
    return np.einsum("ab,jdab->jd", basis.weights * np.asarray(s_k, dtype=float), grads)


def ground_density(grid: Grid, occluders: Sequence[OccluderSpec] = ()) -> np.ndarray:
    """The uniform density on the unbuilt ground: 1 on every cell not under a building,
    0 under one (:func:`uavsim.models.scene.building_mask`), shape (rows, cols).

    Falls back to every cell when the buildings cover the whole map.
    """
    ground = (~building_mask(grid, occluders)).astype(float)
    return ground if ground.any() else np.ones(grid.shape)


def track_ergodicity(
    positions_xy: np.ndarray,
    grid: Grid,
    occluders: Sequence[OccluderSpec] = (),
    n_modes: int = DEFAULT_MODES,
) -> float | None:
    """The metric of every agent's ground track against the uniform density on the
    unbuilt ground (``metrics.json``'s ``ergodicity``).

    Parameters
    ----------
    positions_xy : array_like, shape (ticks, n_agents, 2) or (m, 2)
        Horizontal positions, one row per agent per planner tick [m]; rows with NaN are
        left out.
    grid : Grid
        The map.
    occluders : sequence of OccluderSpec
        The scene's occluders (the buildings among them are not ground).
    n_modes : int
        Modes per axis.

    Returns
    -------
    float or None
        :func:`ergodicity` of the tracks [-]; ``None`` without a finite sample.
    """
    pts = np.asarray(positions_xy, dtype=float).reshape(-1, 2)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if len(pts) == 0:
        return None
    basis = CosineBasis.of_grid(grid, n_modes)
    mu = basis.density_coefficients(grid, ground_density(grid, occluders))
    return ergodicity(basis, basis.coefficients(pts), mu)
