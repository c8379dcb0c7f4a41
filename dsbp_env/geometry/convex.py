"""Convex partition of simple polygons (ear clipping, then Hertel-Mehlhorn merging).

Used once per scenario so that exact collision tests can run the separating-axis theorem on
convex pieces only. Plain Python over the vertices (construction time, not a hot path).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Point = tuple[float, float]


def _cross(o: Point, a: Point, b: Point) -> float:
    """z of (a - o) x (b - o)."""
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def _convex(pts: list[Point]) -> bool:
    """Whether the counter-clockwise ring ``pts`` is convex (straight angles allowed)."""
    n = len(pts)
    return all(_cross(pts[k - 1], pts[k], pts[(k + 1) % n]) >= 0.0 for k in range(n))


def is_convex(polygon: NDArray[np.float64]) -> bool:
    """Whether a counter-clockwise polygon ``(M, 2)`` is convex (straight angles allowed)."""
    return _convex([(float(x), float(y)) for x, y in polygon])


def _in_triangle(p: Point, a: Point, b: Point, c: Point) -> bool:
    """Closed point-in-triangle test for a counter-clockwise triangle."""
    return _cross(a, b, p) >= 0.0 and _cross(b, c, p) >= 0.0 and _cross(c, a, p) >= 0.0


def _ear_clip(pts: list[Point], name: str) -> list[list[int]]:
    """Triangles (vertex index triples, counter-clockwise) of a simple CCW ring."""
    idx = list(range(len(pts)))
    tris: list[list[int]] = []
    while len(idx) > 3:
        n = len(idx)
        for k in range(n):
            i0, i1, i2 = idx[k - 1], idx[k], idx[(k + 1) % n]
            a, b, c = pts[i0], pts[i1], pts[i2]
            turn = _cross(a, b, c)
            if turn == 0.0:  # straight angle: drop the vertex, the boundary is unchanged
                del idx[k]
                break
            if turn < 0.0:
                continue
            if any(
                j not in (i0, i1, i2) and pts[j] not in (a, c) and _in_triangle(pts[j], a, b, c)
                for j in idx
            ):
                continue
            tris.append([i0, i1, i2])
            del idx[k]
            break
        else:
            raise ValueError(f"{name} is not a simple polygon (it could not be triangulated)")
    if _cross(pts[idx[0]], pts[idx[1]], pts[idx[2]]) > 0.0:
        tris.append(idx)
    return tris


def _merge(a: list[int], b: list[int], u: int, v: int) -> list[int]:
    """Union of two CCW pieces sharing the edge u->v (in ``a``) / v->u (in ``b``)."""
    ia = a.index(v)
    path_a = a[ia:] + a[:ia]  # v ... u
    ib = b.index(u)
    path_b = b[ib:] + b[:ib]  # u ... v
    return path_a[: path_a.index(u) + 1] + path_b[1 : path_b.index(v)]


def convex_pieces(polygon: NDArray[np.float64], name: str = "polygon") -> list[NDArray[np.float64]]:
    """Split a simple counter-clockwise polygon ``(M, 2)`` into convex CCW pieces.

    A convex polygon is returned as is; otherwise the ear-clipping triangles are merged
    greedily across diagonals while the union stays convex (Hertel-Mehlhorn: at most four
    times the minimum number of pieces). Raises ``ValueError`` naming ``name`` if the polygon
    is not simple.
    """
    pts = [(float(x), float(y)) for x, y in polygon]
    if _convex(pts):
        return [polygon]
    pieces = _ear_clip(pts, name)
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
            if _convex([pts[i] for i in cand]):
                pieces[pa] = cand
                del pieces[pb]
                merged = True
                break
    return [polygon[p] for p in pieces]
