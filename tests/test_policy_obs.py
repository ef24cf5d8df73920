"""The learned policy's observation (uavsim.planner.policy_obs): hand-worked values, the
compiled kernels against numpy, and sizes that depend on neither map nor team."""

from __future__ import annotations

import numpy as np
import pytest

from uavsim.models.grid import Grid
from uavsim.models.scene import OccluderSpec
from uavsim.planner.policy_obs import (
    PolicyObservation,
    PolicyObsParams,
    monitorable_mask,
    staleness,
    unmonitored_share,
)

LP = 3 * 3 * 3  # local values of a 3 x 3 window


def test_staleness_is_the_capped_time_since_last_seen() -> None:
    seen = np.array([[0, 5], [10, 9]])
    # ages 10, 5, 0, 1 ticks of 0.2 s over 1 s, capped at 1
    assert staleness(seen, 10, 0.2, 1.0) == pytest.approx(np.array([[1.0, 1.0], [0.0, 0.2]]))


def test_the_unmonitored_share_averages_the_monitorable_cells() -> None:
    stale = np.array([[1.0, 0.5], [0.0, 0.3]])
    mask = np.array([[True, True], [False, True]])
    assert unmonitored_share(stale, mask) == pytest.approx(1.8 / 3)
    assert unmonitored_share(stale, np.zeros_like(mask)) == 0.0


def test_an_occluder_hides_the_cells_whose_centre_it_covers() -> None:
    grid = Grid(10, 10, 1.0)
    box = OccluderSpec(center_xy=(2.5, 3.5), size_xyz=(2.0, 2.0, 5.0))
    mask = monitorable_mask(grid, [box])
    # x in [1.5, 3.5]: columns 1-3; y in [2.5, 4.5]: rows 2-4
    hidden = np.argwhere(~mask)
    assert {tuple(c) for c in hidden} == {(i, j) for i in (2, 3, 4) for j in (1, 2, 3)}


def _builder(grid: Grid, compiled: bool, mask: np.ndarray | None = None, **params):
    mask = np.ones(grid.shape, dtype=bool) if mask is None else mask
    return PolicyObservation(grid, mask, PolicyObsParams(**params), compiled=compiled)


@pytest.mark.parametrize("compiled", [False, True])
def test_the_local_window_by_hand(compiled: bool) -> None:
    # 1 m cells; radius 1 m, 1.5 radii each side, 3 pixels: one cell per pixel
    grid = Grid(20, 20, 1.0)
    obs = _builder(grid, compiled, local_px=3, local_radii=1.5, global_px=2, stale_s=1.0)
    seen = np.zeros(grid.shape, dtype=np.int64)
    seen[11, 9] = 50  # north-west of the agent's cell (10, 10), seen now
    share = obs.set_seen(seen, 50, 1.0)
    assert share == pytest.approx(399 / 400)
    team = np.array([[10.5, 10.5], [11.6, 9.2]])  # the mate south-east, in the window
    vector = obs.build(0, team, np.array([[3.0, -1.5], [0.0, 0.0]]), 1.0)
    local = vector[:LP].reshape(3, 3, 3)
    expected = np.ones((3, 3))
    expected[0, 0] = 0.0  # row 0 is north
    assert local[0] == pytest.approx(expected)
    assert local[1] == pytest.approx(np.ones((3, 3)))
    mates = np.zeros((3, 3))
    mates[2, 2] = 1.0
    assert local[2] == pytest.approx(mates)
    glob = vector[LP : LP + 16].reshape(4, 2, 2)
    # four 10 x 10 blocks (rows 10-19 are the north ones); the seen cell is north-west
    assert glob[0] == pytest.approx(np.array([[0.99, 1.0], [1.0, 1.0]]))
    assert glob[1] == pytest.approx(np.ones((2, 2)))
    assert glob[2] == pytest.approx(np.array([[0.0, 1.0], [0.0, 0.0]]))  # cell (10, 10): NE
    assert glob[3] == pytest.approx(np.array([[0.0, 0.0], [0.0, 1.0]]))  # cell (9, 11): SE
    # x, y over the map, velocity over 15 m/s, the radius over the map's sides
    assert vector[LP + 16 :] == pytest.approx([0.05, 0.05, 0.2, -0.1, 0.05, 0.05])


@pytest.mark.parametrize("compiled", [False, True])
def test_beyond_the_edge_nothing_is_monitorable(compiled: bool) -> None:
    grid = Grid(20, 20, 1.0)
    obs = _builder(grid, compiled, local_px=3, local_radii=1.5, global_px=2, stale_s=1.0)
    obs.set_seen(np.zeros(grid.shape, dtype=np.int64), 5, 1.0)
    local = obs.build(0, np.array([[0.5, 0.5]]), np.zeros((1, 2)), 1.0)[:LP].reshape(3, 3, 3)
    # pixels cover columns -1, 0, 1 and rows 1, 0, -1 (north first)
    on_map = np.array([[0, 1, 1], [0, 1, 1], [0, 0, 0]], dtype=float)
    assert local[1] == pytest.approx(on_map)
    assert local[0] == pytest.approx(on_map)  # every cell on the map is stale


def test_a_pixel_averages_its_cells_and_skips_occluded_ones() -> None:
    grid = Grid(8, 8, 1.0)
    mask = np.ones(grid.shape, dtype=bool)
    mask[4, 4] = False
    obs = _builder(grid, True, mask, local_px=3, local_radii=3.0, global_px=2, stale_s=10.0)
    seen = np.full(grid.shape, 10, dtype=np.int64)
    seen[3, 3] = 5  # staleness 0.5
    seen[4, 4] = 0  # occluded: never counted
    obs.set_seen(seen, 10, 1.0)
    # radius 1 m, 3 radii each side: pixels of 2 x 2 cells, the centre one rows/cols 3-4
    local = obs.build(0, np.array([[4.0, 4.0]]), np.zeros((1, 2)), 1.0)[:LP].reshape(3, 3, 3)
    assert local[0, 1, 1] == pytest.approx(0.5 / 3)
    assert local[1, 1, 1] == pytest.approx(0.75)


def test_the_kernels_equal_numpy_on_random_maps_teams_and_occluders() -> None:
    rng = np.random.default_rng(3)
    for rows, cols, cell in ((38, 58, 10.0), (64, 96, 10.0), (7, 5, 2.0), (200, 300, 2.0)):
        grid = Grid(rows, cols, cell)
        mask = rng.random(grid.shape) > 0.1
        fast = _builder(grid, True, mask)
        slow = _builder(grid, False, mask)
        tick = 400
        seen = rng.integers(0, tick + 1, size=grid.shape)
        assert fast.set_seen(seen, tick, 0.2) == pytest.approx(slow.set_seen(seen, tick, 0.2))
        n = int(rng.integers(1, 5))
        span = np.array([grid.width_m, grid.height_m])
        team = rng.uniform(-0.1, 1.1, size=(n, 2)) * span
        moved = rng.normal(0, 5, size=(n, 2))
        for k in range(n):
            radius = float(rng.uniform(20, 120))
            a = fast.build(k, team, moved, radius)
            b = slow.build(k, team, moved, radius)
            np.testing.assert_allclose(a, b, atol=1e-6)


def test_the_size_depends_on_neither_the_map_nor_the_team() -> None:
    params = PolicyObsParams()
    sizes = set()
    for grid, n in ((Grid(38, 58, 10.0), 1), (Grid(320, 480, 2.0), 4), (Grid(3, 3, 1.0), 2)):
        obs = PolicyObservation(grid, np.ones(grid.shape, dtype=bool), params)
        obs.set_seen(np.zeros(grid.shape, dtype=np.int64), 1, 0.2)
        team = np.tile([[1.0, 1.0]], (n, 1))
        sizes.add(obs.build(0, team, np.zeros((n, 2)), 50.0).size)
        sizes.add(obs.size)
    assert sizes == {PolicyObservation.size_for(params)} == {3 * 121 + 4 * 64 + 6}


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("local_px", 4, "local_px: must be an odd integer >= 3"),
        ("global_px", 1, "global_px: must be an integer >= 2"),
        ("stale_s", 0.0, "stale_s: must be a finite number > 0"),
    ],
)
def test_bad_sizes_name_the_field(field: str, value: object, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        PolicyObsParams(**{field: value})
