"""Shared vectorized predicates on segments and polygons (float64, broadcasting).

Conventions: segments are closed (touching endpoints intersect), polygons are ``(M, 2)``
vertex arrays, not closed (the last vertex is not repeated), either orientation.
"""

from __future__ import annotations

import math

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray

from dsbp_env.errors import ScenarioError
from dsbp_env.geometry.kernels import points_in_rings

MAX_OBSTACLE_VERTICES = 1000  # per obstacle: the convex partition is quadratic in it


def cross2(u: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
    """z-component of the cross product of ``(..., 2)`` vectors."""
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def segments_intersect(
    p0: ArrayLike, p1: ArrayLike, q0: ArrayLike, q1: ArrayLike
) -> NDArray[np.bool_]:
    """Whether closed segments ``p0-p1`` and ``q0-q1`` intersect (touching and collinear overlap
    count); arguments are ``(..., 2)`` arrays that broadcast together."""
    a0, a1, b0, b1 = (np.asarray(x, dtype=np.float64) for x in (p0, p1, q0, q1))
    d1 = cross2(b1 - b0, a0 - b0)
    d2 = cross2(b1 - b0, a1 - b0)
    d3 = cross2(a1 - a0, b0 - a0)
    d4 = cross2(a1 - a0, b1 - a0)
    lo_a, hi_a = np.minimum(a0, a1), np.maximum(a0, a1)
    lo_b, hi_b = np.minimum(b0, b1), np.maximum(b0, b1)
    boxes = ((lo_a <= hi_b) & (lo_b <= hi_a)).all(axis=-1)
    return (d1 * d2 <= 0.0) & (d3 * d4 <= 0.0) & boxes


def _vertex_array(polygon: ArrayLike, name: str) -> NDArray[np.float64]:
    """A finite ``(M, 2)`` array, ``M >= 3``, without consecutive repeated vertices."""
    try:
        poly = np.array(polygon, dtype=np.float64)
    except (TypeError, ValueError, OverflowError) as exc:
        raise ScenarioError(f"{name} must be an (M, 2) array of (x, y) vertices: {exc}") from None
    if poly.ndim != 2 or poly.shape[1] != 2:
        raise ScenarioError(f"{name} must have shape (M, 2) (x, y vertices), got {poly.shape}")
    if poly.shape[0] > 1:
        poly = poly[(poly != np.roll(poly, 1, axis=0)).any(axis=1)]
    if poly.shape[0] < 3:
        raise ScenarioError(f"{name} needs at least 3 vertices, got {poly.shape[0]}")
    if not np.isfinite(poly).all():
        raise ScenarioError(f"{name} has NaN or inf coordinates")
    return poly


def has_area(poly: NDArray[np.float64]) -> bool:
    """Whether the signed area of ``poly (M, 2)`` is non-zero relative to its size squared.

    The test the environment applies (``|area| > 1e-12 size^2``): a sliver whose area is
    zero to rounding fails it.
    """
    nxt = np.roll(poly, -1, axis=0)
    area = 0.5 * float(np.sum(poly[:, 0] * nxt[:, 1] - nxt[:, 0] * poly[:, 1]))
    scale = float(np.abs(poly - poly.mean(axis=0)).max()) ** 2
    return abs(area) > 1e-12 * max(scale, 1e-300)


def _zero_area(name: str) -> ScenarioError:
    return ScenarioError(
        f"{name}: polygon has zero area (all vertices collinear or repeated, to rounding)"
    )


def validate_polygon(polygon: ArrayLike, name: str) -> NDArray[np.float64]:
    """Return ``polygon`` as a finite ``(M, 2)`` float array with ``M >= 3`` and non-zero area.

    Consecutive repeated vertices (including a closing vertex equal to the first one) are
    dropped. Raises :class:`ScenarioError` (a ``ValueError``) naming ``name``.
    """
    poly = _vertex_array(polygon, name)
    if not has_area(poly):
        raise _zero_area(name)
    return poly


def check_simple(polygon: NDArray[np.float64], name: str) -> None:
    """Raise :class:`ScenarioError` naming ``name`` if two non-adjacent edges of ``polygon``
    touch or cross (a self-intersecting or self-touching polygon).

    Uses GEOS (shapely ``is_valid`` and ring ``is_simple``): O(n log n) time and O(n) memory.
    """
    if polygon.shape[0] < 4:
        return
    ring = shapely.LinearRing(polygon)
    if not ring.is_simple or not shapely.is_valid(shapely.Polygon(ring)):
        reason = shapely.is_valid_reason(shapely.Polygon(ring))
        raise ScenarioError(
            f"{name}: polygon is not simple ({reason}); list the vertices in order around the "
            "boundary without crossing or touching edges"
        )


def obstacle_polygon(polygon: ArrayLike, name: str) -> NDArray[np.float64]:
    """The obstacle predicate shared by scenario validation and the environment.

    Returns ``polygon`` as a finite ``(M, 2)`` array (consecutive repeated vertices dropped)
    with ``3 <= M <= MAX_OBSTACLE_VERTICES``, non-zero area (:func:`validate_polygon`'s
    relative test) and no touching or crossing edges; raises :class:`ScenarioError` naming
    ``name`` otherwise.
    """
    n = np.shape(polygon)[0] if np.ndim(polygon) >= 1 else 0
    if n > MAX_OBSTACLE_VERTICES:
        raise ScenarioError(
            f"{name}: polygon has {n} vertices; at most {MAX_OBSTACLE_VERTICES} are allowed "
            "(simplify the polygon or split it into several obstacles)"
        )
    poly = _vertex_array(polygon, name)
    if not has_area(poly):
        if shapely.MultiPoint(poly).convex_hull.area > 0.0:
            check_simple(poly, name)  # e.g. a bow tie: a crossing ring whose areas cancel
        raise _zero_area(name)
    check_simple(poly, name)
    return poly


def check_points(points: ArrayLike, name: str = "points") -> NDArray[np.float64]:
    """Return ``points`` as a finite float64 ``(N, 2)`` array or raise ``ValueError``."""
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"{name} must have shape (N, 2), got shape {pts.shape}")
    if not math.isfinite(float(pts.sum())):
        raise ValueError(f"{name} contain NaN or inf")
    return pts


def points_in_polygon(points: ArrayLike, polygon: ArrayLike) -> NDArray[np.bool_]:
    """Crossing-number test: which of ``points (N, 2)`` lie inside ``polygon (M, 2)``.

    Works for non-convex simple polygons; points exactly on the boundary may go either way
    (the compiled crossing-number kernel ``dsbp_env.geometry.kernels.point_in_ring``).
    """
    pts = np.array(check_points(points), order="C")
    poly = np.array(validate_polygon(polygon, "polygon"), order="C")
    out = np.empty(pts.shape[0], dtype=bool)
    points_in_rings(pts, poly[None], np.array([len(poly)], dtype=np.int64), out)
    return out
