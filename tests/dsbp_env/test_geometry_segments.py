"""check_simple (compiled) against the vectorized segments_intersect predicate."""

from __future__ import annotations

import numpy as np
import pytest

from dsbp_env.geometry.segments import check_simple, segments_intersect


def _oracle(p: np.ndarray) -> tuple[int, int] | None:
    m = len(p)
    for i in range(m):
        for j in range(i + 2, m):
            if i == 0 and j == m - 1:
                continue
            if segments_intersect(p[i], p[(i + 1) % m], p[j], p[(j + 1) % m]):
                return i, j
    return None


def test_check_simple_matches_segments_intersect_on_random_polygons() -> None:
    rng = np.random.default_rng(0)
    n_bad = 0
    for _ in range(400):
        m = int(rng.integers(4, 10))
        p = rng.integers(-3, 4, (m, 2)).astype(float)  # a coarse grid: many touching cases
        expected = _oracle(p)
        if expected is None:
            check_simple(p, "poly")
        else:
            n_bad += 1
            with pytest.raises(ValueError, match=rf"poly is not simple: edges {expected[0]} "
                                                 rf"and {expected[1]} intersect"):
                check_simple(p, "poly")
    assert 50 < n_bad < 400


def test_simple_shapes_pass_and_a_bow_tie_fails() -> None:
    check_simple(np.array([[0, 0], [4, 0], [4, 4], [2, 1], [0, 4]], float), "u")
    with pytest.raises(ValueError, match="edges 0 and 2"):
        check_simple(np.array([[0, 0], [2, 2], [2, 0], [0, 2]], float), "bow")
