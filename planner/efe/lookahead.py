r"""The team horizon: the expected free energy of a sequence of moves, by a pruned tree search.

A policy of depth ``H`` is a sequence of moves ``u_1 .. u_H``; flying it puts the nadir at
``x_1 = x + u_1``, ``x_2 = x_1 + u_2``, ... and the sensor observes the footprints
``D(x_1) .. D(x_H)`` in turn. Its expected free energy is the sum of the expected free
energies of those observations, each computed on the belief *predicted* after the
earlier ones (sophisticated inference: Friston, Da Costa, Hafner, Hesp, Parr,
"Sophisticated inference", Neural Computation 33(3), 713-763 (2021),
doi:10.1162/neco_a_01351, where each future action is valued on the beliefs the
earlier outcomes would produce):

.. math::

    G(u_{1:H}) = \sum_{d=1}^{H} a_d G_d, \qquad
    G_d = -w_E\, E_d - w_P\, P_d, \qquad
    a_d = \gamma^{d-1} / \textstyle\sum_{j=1}^{H} \gamma^{j-1},

with ``E_d`` the epistemic and ``P_d`` the pragmatic value of the footprint ``D(x_d)``
*at the margin* of every look that comes before it: this agent's own looks
``x_1 .. x_{d-1}`` and the team-mates' planned looks up to depth ``d``. For a cell seen
earlier with detection probability ``w_j`` (no false detections), a look with ``w`` adds
the information ``I(p, 1 - q (1 - w)) - I(p, 1 - q)``, ``q = prod_j (1 - w_j)`` the
probability that the earlier looks all missed a target there, and the confirmed
detections ``c alpha m_t w q``: exactly the marginal terms the one-step score already
uses for team-mates (:mod:`uavsim.planner.efe.footprint`), with the earlier looks as the
"mates". So an agent counts what it will see on its way, and two agents do not plan to
look at the same ground twice. The horizon term (:mod:`uavsim.planner.efe.horizon`) is
taken at the last nadir ``x_H``: the value of the best footprint after the plan. The
steps' weights ``a_d`` (``gamma`` = ``discount``) sum to 1, so a plan's value is on the
scale of the one-step value, against which the horizon weight and the target preference
were set; ``H = 1`` is the one-step rule.

Search. The first move is any of the ``P`` one-step policies (scored on the full
lattice); the ``beam`` best first moves are kept, and each later depth extends every kept
branch by a full step along one of ``K'`` headings or by staying (scored on a lattice
twice as coarse), keeping the ``beam`` best branches: a beam search, the pruning of the
tree of ``P (K' + 1)^{H-1}`` policies to ``P + beam (K' + 1) (H - 1)`` footprint scores.
Branches are ranked by their value so far plus the horizon term from their last nadir
(the estimate of what lies beyond, as in a best-first search): ranked by their value
alone, the first moves toward far, long-unseen land were pruned for their smaller first
steps (on the tuning missions that alone cost 10-20 % of mean idleness). The agent flies
the first move of the best branch; next tick it plans again (receding horizon).

The weights are the planner's one priority knob ``rho`` (``priority``): ``w_E = 2(1 - rho)``
on the epistemic and horizon values (coverage), ``w_P = 2 rho`` on the pragmatic value
(targets); ``rho = 1/2`` is the unweighted sum, and the default ``rho = 0.9`` (chosen on
the tuning missions with the idleness budget, :mod:`uavsim.planner.efe.budget`, which
scales it tick by tick: :class:`~uavsim.planner.efe.EfeOptions`) leans to the targets.

Adaptations. Every later footprint is taken at the current belief's ages (the few
seconds a step takes are not added to ``tau``: the planner does not know the vehicles'
speed); later moves are full steps along ``K'`` headings or staying (the short moves
matter only for the first); a branch leaving the map is clipped to it like a waypoint;
team-mates that have not planned yet this tick are taken to stay where they are.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uavsim.models.grid import Grid, Window
from uavsim.planner.efe.compiled import load_kernels
from uavsim.planner.efe.context import TickContext
from uavsim.planner.efe.footprint import FootprintLattice, one_step
from uavsim.planner.efe.horizon import future_value

__all__ = [
    "Branches",
    "Weights",
    "branch_moves_compiled",
    "branch_moves_numpy",
    "extend",
    "horizon_ahead",
    "team_looks",
]


@dataclass(frozen=True)
class Weights:
    """How the terms of ``G`` are weighted by the priority ``rho`` in [0, 1]."""

    #: ``w_E = 2 (1 - rho)``, on the information gain [-].
    epistemic: float
    #: ``w_P = 2 rho``, on the expected confirmed detections (already times the target preference)
    #: [-].
    pragmatic: float
    #: ``w_E lambda``, on the horizon term [-].
    horizon: float

    def scaled(self, factor: float) -> Weights:
        """Every weight times ``factor`` (a later step's discount)."""
        return Weights(self.epistemic * factor, self.pragmatic * factor, self.horizon * factor)

    @classmethod
    def of(cls, priority: float, horizon_weight: float) -> Weights:
        """The weights of priority ``rho`` and horizon weight ``lambda``."""
        w_e = 2.0 * (1.0 - priority)
        return cls(w_e, 2.0 * priority, w_e * horizon_weight)


@dataclass
class Branches:
    """The kept branches of one agent's search."""

    #: The first-move policy of each branch; an array of int, shape ``(B,)``.
    first: np.ndarray
    #: The nadirs of each branch so far [m]; an array, shape ``(B, d, 2)``.
    nadirs: np.ndarray
    #: ``-G`` of each branch so far [nats]; an array, shape ``(B,)``.
    value: np.ndarray
    #: The weighted horizon term from each branch's last nadir [nats]: the estimate of what lies
    #: beyond it, by which the search ranks and prunes branches (a branch toward far, long-unseen
    #: land is not pruned for its first steps' smaller value); an array, shape ``(B,)``.
    ahead: np.ndarray

    @property
    def score(self) -> np.ndarray:
        """``value + ahead``: what a branch is ranked by [nats]."""
        return self.value + self.ahead

    @classmethod
    def start(
        cls,
        nadirs: np.ndarray,
        value: np.ndarray,
        ahead: np.ndarray,
        beam: int,
        preference: np.ndarray,
    ) -> Branches:
        """The ``beam`` best first moves.

        Parameters
        ----------
        nadirs : ndarray, shape (P, 2)
            Every first move's nadir [m].
        value : ndarray, shape (P,)
            ``-G_1`` of every first move (``-inf`` for a ruled-out move) [nats].
        ahead : ndarray, shape (P,)
            The weighted horizon term from every first move's nadir [nats].
        beam : int
            Branches kept.
        preference : ndarray of int, shape (P,)
            The order in which moves of equal score (to 1e-9 relative of the best) are
            kept: lower first. A vacuous map makes every first move equal; the pruning
            then keeps the preferred ones rather than the first policy indices.
        """
        score = value + ahead
        allowed = np.flatnonzero(np.isfinite(score))
        if not allowed.size:
            return cls(allowed, np.zeros((0, 1, 2)), np.zeros(0), np.zeros(0))
        top = float(score[allowed].max())
        tied = score[allowed] >= top - 1e-9 * max(1.0, abs(top))
        # tied moves first, in preference order; then the rest by score
        keys = (preference[allowed], np.where(tied, 0.0, -score[allowed]), ~tied)
        order = allowed[np.lexsort(keys)][:beam]
        return cls(order, nadirs[order][:, None, :].copy(), value[order].copy(), ahead[order])

    def best(self) -> int:
        """The first move of the best branch (ties to the first kept)."""
        return int(self.first[int(np.argmax(self.score))])


def team_looks(
    plans: list[np.ndarray | None], skip: int, depth: int
) -> tuple[np.ndarray, np.ndarray]:
    """The team-mates' planned nadirs up to ``depth`` (1-based), shape (m, 2), and those
    at ``depth`` itself, shape (t, 2) [m].

    Parameters
    ----------
    plans : list of (ndarray of shape (H_j, 2) or None)
        Every agent's plan (``None``: none known; a plan shorter than ``depth`` is taken
        to hover at its last nadir).
    skip : int
        The planning agent (its own plan is not a team-mate's).
    depth : int
        Looks at depths ``1 .. depth`` are returned, and apart the looks at ``depth``.
    """
    upto, at = [], []
    for j, plan in enumerate(plans):
        if j == skip or plan is None or len(plan) == 0:
            continue
        looks = plan[: min(depth, len(plan))]
        upto.append(looks)
        at.append(looks[-1:])
    if not upto:
        return np.zeros((0, 2)), np.zeros((0, 2))
    return np.concatenate(upto), np.concatenate(at)


def _within(looks: np.ndarray, heres: np.ndarray, distance_m: float) -> np.ndarray:
    """The looks whose nadirs are closer than ``distance_m`` to one of ``heres`` [m]."""
    if not len(looks):
        return looks
    d2 = ((looks[:, None, :] - heres[None, :, :]) ** 2).sum(axis=2)
    return looks[np.any(d2 < distance_m * distance_m, axis=1)]


def _writable(xy: np.ndarray) -> np.ndarray:
    """``xy`` as a writable C-contiguous float array (a copy only when it is not one):
    one argument type for the kernel."""
    xy = np.ascontiguousarray(xy, dtype=float)
    return xy if xy.flags.writeable else xy.copy()


def branch_moves_numpy(
    grid: Grid,
    here: np.ndarray,
    moves: np.ndarray,
    radius_m: float,
    reach: float,
    team: np.ndarray,
    team_now: np.ndarray,
) -> tuple[np.ndarray, Window, np.ndarray, np.ndarray]:
    """Where every kept branch goes by every move, and what its footprints can meet.

    Parameters
    ----------
    grid : Grid
        The map.
    here : ndarray, shape (B, 2)
        The branches' last nadirs [m].
    moves : ndarray, shape (K', 2)
        The later moves [m].
    radius_m : float
        Sensor radius [m].
    reach : float
        The longest move [m].
    team, team_now : ndarray, shape (m, 2) and (t, 2)
        The team-mates' looks up to this depth and at it [m].

    Returns
    -------
    nadirs : ndarray, shape (B K', 2)
        Branch ``b``'s move ``k`` at row ``b K' + k``, clipped to the map [m].
    window : Window
        One window for all the branches: the block of every ``here``'s
        :meth:`~uavsim.models.grid.Grid.window` of ``reach + radius_m``.
    mates, mates_now : ndarray, shape (m', 2) and (t', 2)
        The looks of ``team`` and ``team_now`` (in their order) closer than ``2 radius_m +
        reach`` to one of ``here``: those a new footprint can overlap.
    """
    nadirs = grid.clip_xy((here[:, None, :] + moves[None, :, :]).reshape(-1, 2))
    win = grid.bounding_window_of(here, reach + radius_m)
    reachable = 2.0 * radius_m + reach
    mates, mates_now = (_within(looks, here, reachable) for looks in (team, team_now))
    return nadirs, win, mates, mates_now


# The same signature as branch_moves_numpy on purpose: two implementations of one
# contract, the numpy one the oracle of this one.
def branch_moves_compiled(
    grid: Grid,
    here: np.ndarray,
    moves: np.ndarray,
    radius_m: float,
    reach: float,
    team: np.ndarray,
    team_now: np.ndarray,
) -> tuple[np.ndarray, Window, np.ndarray, np.ndarray]:
    """:func:`branch_moves_numpy` in one call of
    :func:`uavsim.planner.efe.kernels.branch_moves` (the same floating-point operations,
    so the same nadirs, window and looks)."""
    nadirs = np.empty((len(here) * len(moves), 2))
    near = np.empty(len(team), dtype=np.bool_)
    near_now = np.empty(len(team_now), dtype=np.bool_)
    bounds = np.empty(4, dtype=np.int64)
    half = 0.5 * grid.cell_m
    reachable = 2.0 * radius_m + reach
    load_kernels().branch_moves(
        _writable(here), _writable(moves),
        half, grid.width_m - half, grid.height_m - half, float(grid.cell_m), grid.rows,
        grid.cols, reach + radius_m, _writable(team), _writable(team_now),
        reachable * reachable,
        nadirs, near, near_now, bounds,
    )  # fmt: skip
    i0, i1, j0, j1 = bounds.tolist()
    return nadirs, Window(i0, i1, j0, j1), team[near], team_now[near_now]


def extend(
    ctx: TickContext,
    lattice: FootprintLattice,
    branches: Branches,
    moves: np.ndarray,
    radius_m: float,
    memory: float,
    now: int,
    team: np.ndarray,
    team_now: np.ndarray,
    weights: Weights,
    beam: int,
    position_xy: np.ndarray,
    horizon: float,
) -> Branches:
    """Every kept branch extended by every move, the ``beam`` best kept.

    Parameters
    ----------
    ctx : TickContext
        The tick's map, visibility and options.
    lattice : FootprintLattice
        The lattice of the later footprints.
    branches : Branches
        The branches of depth ``d - 1``.
    moves : ndarray, shape (K', 2)
        The later moves [m].
    radius_m : float
        Sensor radius [m].
    memory : float
        ``T`` [ticks].
    now : int
        The tick of the belief the footprints are scored on.
    team : ndarray, shape (m, 2)
        The team-mates' looks up to depth ``d`` [m].
    team_now : ndarray, shape (t, 2)
        The team-mates' looks at depth ``d`` [m] (what the pragmatic term is marginal to).
    weights : Weights
        The terms' weights at this depth.
    beam : int
        Branches kept.
    position_xy : ndarray, shape (2,)
        The agent's position [m] (its share of the horizon's goals).
    horizon : float
        The weight of the horizon term from the new nadirs [-].

    Returns
    -------
    Branches
        Of depth ``d``.
    """
    grid = ctx.evidence.grid
    n_b, n_m = len(branches.first), len(moves)
    if not n_b:
        return branches
    reach = float(np.max(np.hypot(*moves.T))) if n_m else 0.0
    here = branches.nadirs[:, -1, :]  # (B, 2)
    moved = branch_moves_compiled if ctx.compiled else branch_moves_numpy
    nadirs, win, mates, mates_now = moved(grid, here, moves, radius_m, reach, team, team_now)
    # every candidate's own earlier looks: its branch's nadirs so far
    own = np.repeat(branches.nadirs, n_m, axis=0)  # (B K, d - 1, 2)
    if win.is_empty:
        gain = np.zeros(n_b * n_m)
    else:
        epistemic, pragmatic = one_step(
            ctx, lattice, nadirs, win, radius_m, memory, now, mates, own, mates_now
        )
        gain = weights.epistemic * epistemic + weights.pragmatic * pragmatic
    first = np.repeat(branches.first, n_m)
    paths = np.concatenate([own, nadirs[:, None, :]], axis=1)
    value = np.repeat(branches.value, n_m) + gain
    ahead = horizon_ahead(ctx, nadirs, radius_m, position_xy, now, horizon)
    order = np.argsort(-(value + ahead), kind="stable")[:beam]
    return Branches(first[order], paths[order], value[order], ahead[order])


def horizon_ahead(
    ctx: TickContext,
    nadirs: np.ndarray,
    radius_m: float,
    position_xy: np.ndarray,
    now: int,
    weight: float,
) -> np.ndarray:
    """The weighted horizon term from every nadir [nats], shape (n,) (zeros at weight 0)."""
    if weight <= 0 or not len(nadirs):
        return np.zeros(len(nadirs))
    return weight * future_value(ctx, nadirs, radius_m, position_xy, now)
