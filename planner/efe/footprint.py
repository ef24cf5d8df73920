"""The one-step terms of ``G``: a predicted footprint's epistemic and pragmatic values.

For each policy's nadir, the expected information gain of the footprint (sampled on a
square lattice through the nadir, so every policy is scored on the same disc of
samples) and the expected confirmed detections (the cells above the ``m_t`` floor),
both as this agent's marginal contribution given the team-mates' nadirs (module
docstring of :mod:`uavsim.planner.efe`). :func:`one_step_numpy` is the statement of the
equations and the oracle of :func:`one_step_compiled`
(:mod:`uavsim.planner.efe.kernels`).
"""

from __future__ import annotations

import numpy as np

from uavsim.models.grid import Window
from uavsim.planner.efe.compiled import load_kernels
from uavsim.planner.efe.context import MT_FLOOR, TickContext
from uavsim.planner.efe.terms import information_gain, retention

__all__ = ["FootprintLattice", "one_step", "one_step_compiled", "one_step_numpy"]


class FootprintLattice:
    """The epistemic samples of a footprint: a square lattice through the nadir.

    Parameters
    ----------
    lattice_fraction : float
        Lattice spacing in sensor radii (at least one cell) [-].
    cell_m : float
        The map's cell size [m].
    """

    def __init__(self, lattice_fraction: float, cell_m: float) -> None:
        self.lattice_fraction = float(lattice_fraction)
        self.cell_m = float(cell_m)
        self._cache: dict[tuple[int, int], tuple[int, np.ndarray, np.ndarray, np.ndarray]] = {}

    def __len__(self) -> int:
        """Geometries cached."""
        return len(self._cache)

    def clear(self) -> None:
        """Forget the cached geometries."""
        self._cache.clear()

    def geometry(self, radius_m: float) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
        """The integer geometry of a footprint lattice: spacing [cells], the row/column
        offsets ``k`` [m] and the square's ``(dx, dy)`` [m], shape (2n+1, 2n+1).

        Cached by ``(spacing, n)``, never by the radius itself: under PyBullet the sensor
        radius wavers by micrometres from tick to tick, and a cache keyed by the exact
        radius grew by one entry per agent and tick. What depends on the exact radius
        (which samples fall inside the disc, their ``w``) is recomputed at every call,
        so the results are exactly those of that radius.
        """
        spacing = max(1, int(self.lattice_fraction * radius_m / self.cell_m))
        spacing_m = spacing * self.cell_m
        n = int(radius_m // spacing_m)
        cached = self._cache.get((spacing, n))
        if cached is None:
            k = np.arange(-n, n + 1) * spacing_m
            dx, dy = np.meshgrid(k, k)
            cached = (spacing, k, dx, dy)
            self._cache[(spacing, n)] = cached
        return cached

    def samples(self, radius_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """Offsets ``(dx, dy)`` [m] of the samples inside the disc, their ``w`` and the
        cells each stands for (``spacing^2`` of map area)."""
        spacing, _, dx, dy = self.geometry(radius_m)
        inside = dx * dx + dy * dy <= radius_m * radius_m
        dx, dy = dx[inside], dy[inside]
        w = np.exp(-(dx * dx + dy * dy) / (2.0 * radius_m * radius_m))
        return dx, dy, w, float(spacing * spacing)


def one_step(
    ctx: TickContext,
    lattice: FootprintLattice,
    nadirs: np.ndarray,
    win: Window,
    radius_m: float,
    memory: float,
    now: int,
    others: np.ndarray,
    seen: np.ndarray | None = None,
    target_mates: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The epistemic and pragmatic terms of every policy, shape (P,) each [nats].

    Parameters
    ----------
    ctx : TickContext
        The tick's map, visibility and options.
    lattice : FootprintLattice
        The footprint's samples.
    nadirs : ndarray, shape (P, 2)
        Each policy's next nadir [m].
    win : Window
        The cells any of the policies' footprints can reach.
    radius_m : float
        Sensor radius [m].
    memory : float
        ``T``, the state-transition time constant [ticks].
    now : int
        The tick of the policies' observation.
    others : ndarray, shape (m, 2)
        The nadirs of the earlier looks within reach that see with the footprint's
        profile ``w`` (the team-mates') [m]: the epistemic and (unless
        ``target_mates``) the pragmatic terms are this agent's marginal contribution.
    seen : ndarray, shape (P, s, 2), optional
        Per policy, the nadirs of earlier looks that resolve every visible cell of their
        disc (the agent's own earlier plan steps: it looks at every tick on its way) [m],
        for the epistemic term.
    target_mates : ndarray, shape (t, 2), optional
        The looks the pragmatic term is marginal to, if not ``others`` (the team-mates'
        looks at the same time: a detection is an outcome of its time, so a target seen
        before is worth seeing again) [m].
    """
    scorer = one_step_compiled if ctx.compiled else one_step_numpy
    if seen is None:
        seen = np.zeros((len(nadirs), 0, 2))
    seen = np.asarray(seen, dtype=float).reshape(len(nadirs), -1, 2)
    target_mates = others if target_mates is None else target_mates
    return scorer(ctx, lattice, nadirs, win, radius_m, memory, now, others, seen, target_mates)


# The same signature as one_step_numpy on purpose: two implementations of one contract,
# the numpy one the oracle of this one.
def one_step_compiled(
    ctx: TickContext,
    lattice: FootprintLattice,
    nadirs: np.ndarray,
    win: Window,
    radius_m: float,
    memory: float,
    now: int,
    others: np.ndarray,
    seen: np.ndarray,
    target_mates: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`one_step` by the kernels of :mod:`uavsim.planner.efe.kernels`."""
    kernels = load_kernels()
    evidence = ctx.evidence
    options = ctx.options
    grid = evidence.grid
    n_pol = len(nadirs)
    epistemic = np.zeros(n_pol)
    pragmatic = np.zeros(n_pol)
    nx = np.ascontiguousarray(nadirs[:, 0])
    ny = np.ascontiguousarray(nadirs[:, 1])
    alpha = ctx.alpha_table(now, memory)
    mates = np.ascontiguousarray(others)
    resolved = np.ascontiguousarray(seen)
    spacing, kvec, _, _ = lattice.geometry(radius_m)
    # with every cell fully visible (no occluder declared, none hidden yet) v = 1
    # changes nothing, and the kernels skip reading it
    use_vis = bool(options.occlusion) and ctx.visibility.partial
    vis = ctx.visibility.values
    radius = float(radius_m)
    cell = float(grid.cell_m)
    m_t, _, last_seen = ctx.grids()
    kernels.epistemic(
        nx, ny, kvec, radius, cell, ctx.predictive_table(now, memory), vis, use_vis, mates,
        resolved, float(spacing * spacing), epistemic,
    )  # fmt: skip
    if options.target_preference > 0:
        kernels.pragmatic(
            nx, ny, radius, cell, m_t, last_seen, vis, use_vis, alpha, now,
            np.ascontiguousarray(target_mates), ctx.cells_above_floor(), win.i0, win.i1,
            win.j0, win.j1, pragmatic,
        )  # fmt: skip
        pragmatic *= options.target_preference
    return epistemic, pragmatic


def one_step_numpy(
    ctx: TickContext,
    lattice: FootprintLattice,
    nadirs: np.ndarray,
    win: Window,
    radius_m: float,
    memory: float,
    now: int,
    others: np.ndarray,
    seen: np.ndarray,
    target_mates: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`one_step` in plain numpy: the statement of the equations and the compiled
    kernels' oracle."""
    evidence = ctx.evidence
    options = ctx.options
    visibility = ctx.visibility.values
    grid = evidence.grid
    n_pol = len(nadirs)
    pragmatic = np.zeros(n_pol)
    inv = 1.0 / (2.0 * radius_m * radius_m)
    r2 = radius_m * radius_m
    # the footprint sampled on a lattice centred on each nadir, so that every policy
    # sees the same disc (no lattice bias between policies)
    ox, oy, w, per_sample = lattice.samples(radius_m)
    cell = grid.cell_m
    px = nadirs[:, 0:1] + ox[None, :]  # (P, N)
    py = nadirs[:, 1:2] + oy[None, :]
    jj = np.floor(px / cell).astype(np.int64)
    ii = np.floor(py / cell).astype(np.int64)
    on_map = (ii >= 0) & (ii < grid.rows) & (jj >= 0) & (jj < grid.cols)
    # everything as flat (policy, sample) vectors and 1-D gathers, which cost several
    # times less than 2-D fancy indexing
    n_smp = ox.size
    pol = np.repeat(np.arange(n_pol), n_smp)
    flat = (ii * grid.cols + jj).ravel()
    sx, sy, w = px.ravel(), py.ravel(), np.tile(w, n_pol)
    if not on_map.all():  # footprints reaching over the map's edges
        keep = np.flatnonzero(on_map.ravel())
        pol, flat, sx, sy, w = pol[keep], flat[keep], sx[keep], sy[keep], w[keep]
    if options.occlusion:
        vis = np.take(visibility.ravel(), flat)
        w = w * vis
    else:
        vis = np.ones(flat.shape)
    alpha = retention(now - np.take(evidence.last_seen.ravel(), flat), memory)
    m_diff = np.take(evidence.m_t.ravel(), flat) - np.take(evidence.m_f.ravel(), flat)
    p = 0.5 * (1.0 + alpha * m_diff)

    def team_miss(
        x: np.ndarray, y: np.ndarray, v: np.ndarray, looks: np.ndarray, resolved: np.ndarray
    ) -> np.ndarray:
        """``prod (1 - v w_o)`` of the earlier ``looks`` and ``prod (1 - v)`` of the
        ``resolved`` ones (per point, shape (n, s, 2)) at points ``(x, y)`` of
        visibility ``v``."""
        miss = np.ones(x.shape)
        for ox_, oy_ in looks:
            o2 = (x - ox_) ** 2 + (y - oy_) ** 2
            inside = o2 <= r2  # outside a mate's disc w_o = 0
            miss[inside] *= 1.0 - v[inside] * np.exp(-o2[inside] * inv)
        for m in range(resolved.shape[1]):
            inside = (x - resolved[:, m, 0]) ** 2 + (y - resolved[:, m, 1]) ** 2 <= r2
            miss[inside] *= 1.0 - v[inside]
        return miss

    if len(others) or seen.shape[1]:
        miss = team_miss(sx, sy, vis, others, seen[pol])
        gain = information_gain(p, 1.0 - miss * (1.0 - w)) - information_gain(p, 1.0 - miss)
    else:
        gain = information_gain(p, w)
    epistemic = np.bincount(pol, weights=gain, minlength=n_pol) * per_sample
    if options.target_preference > 0:
        block = evidence.m_t[win.slices]
        # flatnonzero + divmod: the same indices, several times cheaper than a 2-D
        # nonzero on a window that is dense in m_t
        ii, jj = np.divmod(np.flatnonzero(block > MT_FLOOR), block.shape[1])
        if ii.size:
            mt = block[ii, jj] * retention(
                now - evidence.last_seen[win.i0 + ii, win.j0 + jj], memory
            )
            cx = (win.j0 + jj + 0.5) * grid.cell_m
            cy = (win.i0 + ii + 0.5) * grid.cell_m
            e2 = (cx[None, :] - nadirs[:, 0:1]) ** 2 + (cy[None, :] - nadirs[:, 1:2]) ** 2
            we = np.where(e2 <= r2, np.exp(-e2 * inv), 0.0)
            if options.occlusion:
                v_cells = visibility[win.i0 + ii, win.j0 + jj]
                we = we * v_cells[None, :]
            else:
                v_cells = np.ones(ii.shape)
            if len(target_mates):
                mt = mt * team_miss(cx, cy, v_cells, target_mates, np.zeros((len(cx), 0, 2)))
            pragmatic = options.target_preference * (we * mt[None, :]).sum(axis=1)
    return epistemic, pragmatic
