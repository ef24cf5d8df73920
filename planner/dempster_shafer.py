"""The paper's Dempster-Shafer belief equations in plain numpy: diffusion (eq. 12-13),
Dempster fusion of positive and negative evidence (eq. 14-17), the pignistic transform
(eq. 25). The evidence map of a team, which runs them every tick, is
:class:`uavsim.planner.evidence_map.EvidenceMap`.

Each cell holds basic beliefs ``m_t = m(theta=T)`` (at least one target) and
``m_f = m(theta=F)`` (no target), with ``m_t, m_f >= 0`` and ``m_t + m_f <= 1``; the rest,
``1 - m_t - m_f``, is uncommitted (uncertainty). All functions take float64 arrays,
return new arrays and never modify their inputs.
"""

from __future__ import annotations

import numpy as np

from uavsim.planner._checks import check_masses, check_score, check_topology
from uavsim.planner.blocked_diffusion import Scratch, diffuse_into
from uavsim.planner.stencil import Stencil, get_stencil


def _diffuse_kernel(
    m_t: np.ndarray, m_f: np.ndarray, stencil: Stencil
) -> tuple[np.ndarray, np.ndarray]:
    """Diffusion without validation into new arrays; inputs are read only."""
    out_t = np.empty_like(m_t)
    out_f = np.empty_like(m_f)
    diffuse_into(m_t, m_f, stencil, out_t, out_f, Scratch(m_t.shape[1]))
    return out_t, out_f


def diffuse(
    m_t: np.ndarray, m_f: np.ndarray, topology: str = "square"
) -> tuple[np.ndarray, np.ndarray]:
    """One diffusion step of the evidence map, eq. (12)-(13).

    ``m_t' = 1 - prod_k (1 - m_t[k] / (N + 1))`` and ``m_f' = prod_k m_f[k] ** (1/(N + 1))``,
    the products running over the cell and its in-map neighbours, ``N`` being the number
    of in-map neighbours of the cell itself (8 inside a square grid, 6 inside an odd-r
    hex grid, fewer on the edges). ``m_t`` spreads outwards by one cell per call and
    ``m_f`` contracts; ``m_t' + m_f' <= 1`` holds because the geometric mean of ``m_f`` is
    at most its arithmetic mean, which is at most ``1 - mean(m_t) <= 1 - m_t'``.

    Parameters
    ----------
    m_t, m_f : ndarray, shape (rows, cols)
        Basic beliefs in ``[0, 1]`` with ``m_t + m_f <= 1``.
    topology : {"square", "hex"}
        Grid topology (README, "The planner": frames and grid).

    Returns
    -------
    m_t, m_f : ndarray, shape (rows, cols)
        New arrays after diffusion.

    Raises
    ------
    ValueError
        Naming ``m_t``, ``m_f`` or ``topology`` on bad input.
    """
    topology = check_topology(topology)
    mt, mf = check_masses(m_t, m_f, ndim=2)
    if mt.size == 0:
        raise ValueError("m_t: the grid must hold at least one cell")
    return _diffuse_kernel(mt, mf, get_stencil(mt.shape, topology))


def _fuse_positive_kernel(
    m_t: np.ndarray, m_f: np.ndarray, s_t: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    uncommitted = 1.0 - m_t - m_f
    denom = 1.0 - s_t * m_f
    new_t = (m_t + s_t * uncommitted) / denom
    new_f = (1.0 - s_t) * m_f / denom
    return new_t, new_f


def _fuse_negative_kernel(
    m_t: np.ndarray, m_f: np.ndarray, s_f: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    uncommitted = 1.0 - m_t - m_f
    denom = 1.0 - m_t * s_f
    new_t = m_t * (1.0 - s_f) / denom
    new_f = (m_f + s_f * uncommitted) / denom
    return new_t, new_f


def fuse_positive(
    m_t: np.ndarray, m_f: np.ndarray, s_t: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Dempster combination with a positive observation ``(s_t, 0)``, eq. (14)-(15).

    ``m_t* = (m_t + s_t (1 - m_t - m_f)) / (1 - s_t m_f)`` and
    ``m_f* = (1 - s_t) m_f / (1 - s_t m_f)``. A zero score leaves the cell unchanged.

    Parameters
    ----------
    m_t, m_f : ndarray
        Basic beliefs (any equal shape).
    s_t : ndarray, same shape
        Positive scores in ``[0, 1)``.

    Returns
    -------
    m_t, m_f : ndarray
        New arrays.
    """
    mt, mf = check_masses(m_t, m_f)
    st = check_score("s_t", s_t, mt.shape)
    return _fuse_positive_kernel(mt, mf, st)


def fuse_negative(
    m_t: np.ndarray, m_f: np.ndarray, s_f: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Dempster combination with a negative observation ``(0, s_f)``, eq. (16)-(17).

    ``m_t* = m_t (1 - s_f) / (1 - m_t s_f)`` and
    ``m_f* = (m_f + s_f (1 - m_t - m_f)) / (1 - m_t s_f)``: the mirror of
    :func:`fuse_positive`, with the same arguments and results but the negative scores
    ``s_f`` in ``[0, 1)`` in place of the positive ones. A zero score leaves the cell
    unchanged.
    """
    mt, mf = check_masses(m_t, m_f)
    sf = check_score("s_f", s_f, mt.shape)
    return _fuse_negative_kernel(mt, mf, sf)


def pignistic(m_t: np.ndarray, m_f: np.ndarray) -> np.ndarray:
    """Pignistic probability of a target, eq. (25): ``q_t = (1 + m_t - m_f) / 2``.

    The uncommitted mass is split evenly between T and F; ``q_f = 1 - q_t`` (eq. 26).
    """
    mt, mf = check_masses(m_t, m_f)
    return 0.5 * (1.0 + mt - mf)
