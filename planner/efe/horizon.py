"""The horizon term of ``G``: the value of the best footprint beyond the next one.

Per candidate goal ``g`` of a coarse lattice (spacing ``r / 4``), the staleness of the land
a footprint at ``g`` would see, ``V(g) = sum_c (1 - exp(-tau_c / T_h))`` (``1`` for land
never seen), times this agent's share of it (a soft nearest-agent split over the team),
discounted by the distance from the policy's nadir ``exp(-d(x_u, g) / L)``; the term is
``max_g`` of that (module docstring of :mod:`uavsim.planner.efe`, "Horizon").

With ``horizon_density`` (on by default) a goal is worth instead the *mean* staleness of
the map's land its footprint would see, times a whole footprint's samples: ``V(g) N /
N_g``, ``N_g`` the lattice samples of ``g``'s disc that lie on the map and ``N`` those of a
disc wholly on it. Summed, a footprint over the map's edge or corner sees fewer cells and is
worth less than one inside over land as stale, so the edge is the land left longest: in the
flights by the sum (the default until the density's pilot within the budget) of tuning
mission 1001 of ``paper-random``, ``urban`` and ``strip``, 95-100 % of the land never seen
(17 %, 14 % and 8 % of the map) lies within half a radius of the map's edge. By density the
edge's land is worth going to as soon as it is the stalest; what a look there gathers (fewer
cells) is still the first move's information gain, unchanged.

:func:`future_value_numpy` is the oracle of :func:`future_value_compiled`.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from uavsim.planner.efe.compiled import load_kernels
from uavsim.planner.efe.context import TickContext
from uavsim.planner.efe.terms import retention
from uavsim.planner.stencil import disc_sum

__all__ = [
    "future_value",
    "future_value_compiled",
    "future_value_numpy",
    "value_field",
    "whole_disc_scale",
]


def value_field(ctx: TickContext, radius_m: float, now: int) -> tuple[np.ndarray, np.ndarray]:
    """Candidate far goals on a coarse lattice: centres ``(m, 2)`` [m] and the value of a
    footprint at each [nats].

    The field depends on the radius only through the lattice's stride and the disc's
    reach (integers), so it is cached by those and the tick (and forgotten with the
    view): agents whose radii differ by micrometres share it. It is also found again by
    the exact radius, without working out the integers (each depth of an agent's
    search asks for it).
    """
    # an agent asks again for the same radius at every depth of its search
    exact = ("field of radius", now, radius_m)
    cached = ctx.cache.get(exact)
    if cached is not None:
        return cached
    evidence = ctx.evidence
    options = ctx.options
    grid = evidence.grid
    stride = max(1, round(0.25 * radius_m / grid.cell_m))
    reach = int(radius_m // (stride * grid.cell_m))
    key = ("field", now, stride, reach)
    cached = ctx.cache.get(key)
    if cached is not None:
        ctx.cache[exact] = cached
        return cached
    rows = np.arange(stride // 2, grid.rows, stride)
    cols = np.arange(stride // 2, grid.cols, stride)
    sub = np.ix_(rows, cols)
    last = evidence.last_seen[sub]
    horizon_ticks = options.horizon_memory_s * ctx.rate_hz
    # staleness: the probability that the cell changed since it was last seen (1 for
    # land never seen), under a state-transition model of time constant horizon_memory_s
    value = np.where(last > 0, 1.0 - retention(now - last, horizon_ticks), 1.0)
    value = value * float(stride * stride)
    if options.occlusion:
        value = value * ctx.visibility.values[sub]
    # the value a footprint centred on each sample would see
    disc = disc_sum(value, reach)
    if options.horizon_density:
        # a footprint over the map's edge sees fewer samples: scale its sum to a whole disc's
        disc = disc * whole_disc_scale(value.shape, reach)
    gx, gy = np.meshgrid((cols + 0.5) * grid.cell_m, (rows + 0.5) * grid.cell_m)
    out = (np.column_stack([gx.ravel(), gy.ravel()]), disc.ravel())
    ctx.cache[key] = ctx.cache[exact] = out
    return out


@lru_cache(maxsize=16)
def whole_disc_scale(shape: tuple[int, int], reach: int) -> np.ndarray:
    """``N / N_g`` of every goal of a lattice of ``shape``: the samples of a whole disc (the
    most any goal's disc of radius ``reach`` samples holds on the lattice) over those of the
    goal's disc on it, shape ``shape`` [-] (read-only; cached: it depends on the map's
    geometry alone, not on the tick)."""
    inside = disc_sum(np.ones(shape), reach)
    # a map narrower than the lattice's first row or column has no goal to scale
    scale = inside.max() / inside if inside.size else inside
    scale.flags.writeable = False
    return scale


def future_value(
    ctx: TickContext, nadirs: np.ndarray, radius_m: float, position_xy: np.ndarray, now: int
) -> np.ndarray:
    """The horizon term of every policy [nats], shape (P,).

    Parameters
    ----------
    ctx : TickContext
        The tick's map, team and options.
    nadirs : ndarray, shape (P, 2)
        Each policy's next nadir [m].
    radius_m : float
        Sensor radius [m].
    position_xy : ndarray, shape (2,)
        The agent's position [m] (its share of each goal).
    now : int
        The tick of the policies' observation.
    """
    nadirs = np.asarray(nadirs, dtype=float).reshape(-1, 2)
    position_xy = np.asarray(position_xy, dtype=float)
    if ctx.compiled:
        return future_value_compiled(ctx, nadirs, radius_m, position_xy, now)
    return future_value_numpy(ctx, nadirs, radius_m, position_xy, now)


def _team_split(ctx: TickContext, goals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The distances from every goal to every team member [m], shape (G, n), and the
    nearest of them per goal [m] (cached per view)."""
    key = ("split", id(goals))  # goals: an array the per-view cache holds
    cached = ctx.cache.get(key)
    if cached is not None:
        return cached
    team = ctx.team()
    d_all = np.hypot(goals[:, None, 0] - team[None, :, 0], goals[:, None, 1] - team[None, :, 1])
    cached = ctx.cache[key] = (np.ascontiguousarray(d_all), d_all.min(axis=1))
    return cached


def _goal_xy(ctx: TickContext, goals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The goals' x and y as contiguous vectors [m] (cached with the field)."""
    key = ("goal_xy", id(goals))  # goals: an array the per-view cache holds
    cached = ctx.cache.get(key)
    if cached is None:
        cached = np.ascontiguousarray(goals[:, 0]), np.ascontiguousarray(goals[:, 1])
        ctx.cache[key] = cached
    return cached


def future_value_compiled(
    ctx: TickContext, nadirs: np.ndarray, radius_m: float, position_xy: np.ndarray, now: int
) -> np.ndarray:
    """:func:`future_value` by :func:`uavsim.planner.efe.kernels.horizon`."""
    goals, value = value_field(ctx, radius_m, now)
    gx, gy = _goal_xy(ctx, goals)
    length = float(ctx.options.horizon_fraction * radius_m)
    val, lnv = _goal_values(ctx, goals, value, gx, gy, length, position_xy)
    out = np.empty(len(nadirs))
    load_kernels().horizon(
        np.ascontiguousarray(nadirs[:, 0]), np.ascontiguousarray(nadirs[:, 1]),
        gx, gy, val, lnv, length, out,
    )  # fmt: skip
    return out


def _goal_values(
    ctx: TickContext,
    goals: np.ndarray,
    value: np.ndarray,
    gx: np.ndarray,
    gy: np.ndarray,
    length: float,
    position_xy: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """An agent's (shared) value of every goal and its logarithm, shape (G,) each
    (``gx, gy``: the goals' coordinates, :func:`_goal_xy`; cached per view by the goals,
    ``L`` and the agent's position: every depth of its search asks again; the share's
    denominators are cached by the goals and ``L`` alone)."""
    px, py = float(position_xy[0]), float(position_xy[1])
    key = ("goal values", id(goals), length, px, py)  # goals: an array the cache holds
    cached = ctx.cache.get(key)
    if cached is not None:
        return cached
    kernels = load_kernels()
    share = len(ctx.team()) > 1
    if share:
        d_all, nearest = _team_split(ctx, goals)
        den_key = ("share denominators", id(goals), length)
        den = ctx.cache.get(den_key)
        if den is None:
            den = ctx.cache[den_key] = np.empty(value.size)
            kernels.share_denominators(d_all, nearest, length, den)
    else:
        den = nearest = value  # read only where shared
    val, lnv = np.empty(value.size), np.empty(value.size)
    kernels.goal_values(gx, gy, value, den, nearest, share, px, py, length, val, lnv)
    cached = ctx.cache[key] = (val, lnv)
    return cached


def future_value_numpy(
    ctx: TickContext, nadirs: np.ndarray, radius_m: float, position_xy: np.ndarray, now: int
) -> np.ndarray:
    """:func:`future_value` in plain numpy (the oracle)."""
    goals, value = value_field(ctx, radius_m, now)
    if not value.size:  # a map narrower than the lattice's first row or column: no goal
        return np.zeros(len(nadirs))
    length = ctx.options.horizon_fraction * radius_m
    team = ctx.team()
    d_self = np.hypot(*(goals - position_xy).T)
    if len(team) > 1:
        # the share of each goal that is this agent's: a soft nearest-agent split
        d_all = np.hypot(
            goals[:, None, 0] - team[None, :, 0], goals[:, None, 1] - team[None, :, 1]
        )
        nearest = d_all.min(axis=1)
        value = value * (
            np.exp(-(d_self - nearest) / length)
            / np.exp(-(d_all - nearest[:, None]) / length).sum(axis=1)
        )
    d = np.hypot(nadirs[:, None, 0] - goals[None, :, 0], nadirs[:, None, 1] - goals[None, :, 1])
    # the best goal as seen from each policy's nadir, discounted by its distance
    return np.max(value[None, :] * np.exp(-d / length), axis=1)
