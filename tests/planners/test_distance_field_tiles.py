"""Tiles sliced from a cached whole field equal the tiles built from their own windows."""

from __future__ import annotations

import numpy as np
import pytest

import dsbp_env
from planners import distance_field as df


@pytest.mark.parametrize(("seed", "side"), [(0, 120.0), (1, 97.3)])
def test_tiles_from_the_whole_field_equal_tiles_from_their_windows(seed: int, side: float) -> None:
    sc = dsbp_env.procedural_scenario(4, 10, seed, side)
    obstacles = tuple(np.asarray(o, dtype=np.float64) for o in sc.obstacle_arrays())
    df._WHOLE_CACHE.clear()
    own = df.TiledDistanceField(sc.bounds, obstacles, 0.1, 4.0)
    n_tiles = own.kernel_arrays()[0].size
    for key in range(n_tiles):
        own.build_tile(key)
    df.whole_field(sc.bounds, obstacles, 0.1)  # cached: later tiles are slices of it
    sliced = df.TiledDistanceField(sc.bounds, obstacles, 0.1, 4.0)
    for key in range(n_tiles):
        sliced.build_tile(key)
    np.testing.assert_array_equal(own.kernel_arrays()[1], sliced.kernel_arrays()[1])
    df._WHOLE_CACHE.clear()
