"""The map grid's windows (uavsim/models/grid.py)."""

from __future__ import annotations

import numpy as np

from uavsim.models.grid import Grid, bounding_window


def test_bounding_window_of_many_centres_is_that_of_their_windows() -> None:
    grid = Grid(rows=38, cols=58, cell_m=10.0)
    rng = np.random.default_rng(7)
    for _ in range(200):
        n = int(rng.integers(1, 9))
        # centres on the map, beyond its edges and on cell boundaries; radii from a
        # fraction of a cell (empty windows) to a quarter of the map
        centres = rng.uniform(-60.0, 640.0, size=(n, 2))
        snap = rng.random(n) < 0.3  # on a cell's centre or edge (multiples of 5 m)
        centres[snap] = np.round(centres[snap] / 5.0) * 5.0
        radius = float(rng.choice([0.2, 3.0, 5.0, 40.0, 150.0]))
        expected = bounding_window([grid.window(c, radius) for c in centres])
        assert grid.bounding_window_of(centres, radius) == expected
    # every window empty: the empty window, as bounding_window gives
    assert grid.bounding_window_of(np.array([[-500.0, -500.0]]), 1.0) == bounding_window([])
