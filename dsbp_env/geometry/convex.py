"""Convex partition of simple polygons (ear clipping, then Hertel-Mehlhorn merging).

Thin wrappers over the compiled kernels (:mod:`dsbp_env.geometry.polygon_kernels`) that
``ObstacleSet`` uses once per scenario, so that exact collision tests can run the
separating-axis theorem on convex pieces only.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from dsbp_env.geometry import polygon_kernels as pk


def is_convex(polygon: NDArray[np.float64]) -> bool:
    """Whether a counter-clockwise polygon ``(M, 2)`` is convex (straight angles allowed)."""
    p = np.ascontiguousarray(polygon, dtype=np.float64)
    return bool(pk.ring_convex(p, len(p)))


def convex_pieces(polygon: NDArray[np.float64], name: str = "polygon") -> list[NDArray[np.float64]]:
    """Split a simple counter-clockwise polygon ``(M, 2)`` into convex CCW pieces.

    A convex polygon is returned as is; otherwise the ear-clipping triangles are merged
    greedily across diagonals while the union stays convex (Hertel-Mehlhorn: at most four
    times the minimum number of pieces). Raises ``ValueError`` naming ``name`` if the polygon
    is not simple.
    """
    p = np.ascontiguousarray(polygon, dtype=np.float64)
    m = len(p)
    if pk.ring_convex(p, m):
        return [polygon]
    out = np.zeros((max(m - 2, 1), m, 2))
    out_n = np.zeros(len(out), dtype=np.int64)
    k = pk.convex_partition(p, m, out, out_n, 0)
    if k < 0:
        raise ValueError(f"{name} is not a simple polygon (it could not be triangulated)")
    return [out[i, :n].copy() for i, n in enumerate(out_n[:k].tolist())]
