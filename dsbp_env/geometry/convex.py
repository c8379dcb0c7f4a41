"""Convex partition of simple polygons (ear clipping, then Hertel-Mehlhorn merging).

Used once per scenario so that exact collision tests can run the separating-axis theorem on
convex pieces only. Pure Python over the vertices (construction time, not a hot path).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def _cross(o: NDArray[np.float64], a: NDArray[np.float64], b: NDArray[np.float64]) -> float:
    """z of (a - o) x (b - o)."""
    return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))


def is_convex(polygon: NDArray[np.float64]) -> bool:
    """Whether a counter-clockwise polygon ``(M, 2)`` is convex (straight angles allowed)."""
    nxt = np.roll(polygon, -1, axis=0)
    nxt2 = np.roll(polygon, -2, axis=0)
    e1 = nxt - polygon
    e2 = nxt2 - nxt
    return bool((e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0] >= 0.0).all())


def _in_triangle(
    p: NDArray[np.float64], a: NDArray[np.float64], b: NDArray[np.float64], c: NDArray[np.float64]
) -> bool:
    """Closed point-in-triangle test for a counter-clockwise triangle."""
    return _cross(a, b, p) >= 0.0 and _cross(b, c, p) >= 0.0 and _cross(c, a, p) >= 0.0


def _ear_clip(poly: NDArray[np.float64], name: str) -> list[list[int]]:
    """Triangles (vertex index triples, counter-clockwise) of a simple CCW polygon."""
    idx = list(range(len(poly)))
    tris: list[list[int]] = []
    while len(idx) > 3:
        n = len(idx)
        for k in range(n):
            i0, i1, i2 = idx[k - 1], idx[k], idx[(k + 1) % n]
            turn = _cross(poly[i0], poly[i1], poly[i2])
            if turn == 0.0:  # straight angle: drop the vertex, the boundary is unchanged
                del idx[k]
                break
            if turn < 0.0:
                continue
            others = (j for j in idx if j not in (i0, i1, i2))
            if any(
                _in_triangle(poly[j], poly[i0], poly[i1], poly[i2])
                and not (np.array_equal(poly[j], poly[i0]) or np.array_equal(poly[j], poly[i2]))
                for j in others
            ):
                continue
            tris.append([i0, i1, i2])
            del idx[k]
            break
        else:
            raise ValueError(f"{name} is not a simple polygon (it could not be triangulated)")
    if _cross(poly[idx[0]], poly[idx[1]], poly[idx[2]]) > 0.0:
        tris.append(idx)
    return tris


def _merge(a: list[int], b: list[int], u: int, v: int) -> list[int]:
    """Union of two CCW pieces sharing the edge u->v (in ``a``) / v->u (in ``b``)."""
    ia = a.index(v)
    path_a = [a[(ia + k) % len(a)] for k in range(len(a))]  # v ... u
    ib = b.index(u)
    path_b = [b[(ib + k) % len(b)] for k in range(len(b))]  # u ... v
    return path_a[: path_a.index(u) + 1] + path_b[1 : path_b.index(v)]


def convex_pieces(polygon: NDArray[np.float64], name: str = "polygon") -> list[NDArray[np.float64]]:
    """Split a simple counter-clockwise polygon ``(M, 2)`` into convex CCW pieces.

    A convex polygon is returned as is; otherwise the ear-clipping triangles are merged
    greedily across diagonals while the union stays convex (Hertel-Mehlhorn: at most four
    times the minimum number of pieces). Raises ``ValueError`` naming ``name`` if the polygon
    is not simple.
    """
    if is_convex(polygon):
        return [polygon]
    pieces = _ear_clip(polygon, name)
    merged = True
    while merged:
        merged = False
        edges: dict[tuple[int, int], int] = {}
        for pi, piece in enumerate(pieces):
            for k in range(len(piece)):
                edges[(piece[k], piece[(k + 1) % len(piece)])] = pi
        for (u, v), pa in edges.items():
            pb = edges.get((v, u))
            if pb is None or pb == pa:
                continue
            cand = _merge(pieces[pa], pieces[pb], u, v)
            if is_convex(polygon[cand]):
                pieces[pa] = cand
                del pieces[pb]
                merged = True
                break
    return [polygon[p] for p in pieces]
