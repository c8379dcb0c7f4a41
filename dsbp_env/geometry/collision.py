"""Exact collision checks of oriented rectangles against polygons, bounds and each other.

Contact counts as collision: a rectangle that touches an obstacle, another rectangle or the
boundary line collides (up to float64 rounding for non-axis-aligned contacts).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dsbp_env.geometry.segments import validate_polygon

_NEXT = np.array([1, 2, 3, 0])
_ALL4 = 0x01010101  # four True bytes read as one uint32 (any byte order)


def _box_key(c: NDArray[np.float64]) -> NDArray[np.float64]:
    """Bounding boxes of rectangles ``(N, 4, 2)`` as ``(N, 4)``: (-x_min, -y_min, x_max, y_max)."""
    return np.concatenate((-c, c), axis=2).max(axis=1)


def check_corners(corners: ArrayLike, name: str = "corners") -> NDArray[np.float64]:
    """Return ``corners`` as a finite float64 ``(N, 4, 2)`` array or raise ``ValueError``."""
    c = np.asarray(corners, dtype=np.float64)
    if c.ndim != 3 or c.shape[1:] != (4, 2):
        raise ValueError(
            f"{name} must have shape (N, 4, 2) (use footprint_corners), got shape {c.shape}"
        )
    if not math.isfinite(float(c.sum())):
        raise ValueError(f"{name} contain NaN or inf; every corner must be finite")
    return c


def _check_bounds(bounds: ArrayLike) -> tuple[float, float, float, float]:
    try:
        b = np.asarray(bounds, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"bounds must be (x_min, y_min, x_max, y_max): {exc}") from exc
    if b.shape != (4,):
        raise ValueError(f"bounds must be (x_min, y_min, x_max, y_max), got shape {b.shape}")
    if not np.isfinite(b).all():
        raise ValueError(f"bounds must be finite, got {b.tolist()}")
    x_min, y_min, x_max, y_max = (float(v) for v in b)
    if not (x_max > x_min and y_max > y_min):
        raise ValueError(f"bounds need x_max > x_min and y_max > y_min, got {b.tolist()}")
    return x_min, y_min, x_max, y_max


def _counter_clockwise(poly: NDArray[np.float64]) -> NDArray[np.float64]:
    """``poly`` with its vertices in counter-clockwise order (positive signed area)."""
    nxt = np.roll(poly, -1, axis=0)
    area2 = float(np.sum(poly[:, 0] * nxt[:, 1] - nxt[:, 0] * poly[:, 1]))
    return poly if area2 > 0.0 else poly[::-1].copy()


class ObstacleSet:
    """Static polygon obstacles (convex or not) inside rectangular bounds, built once per scenario.

    A rectangle hits a polygon iff one of its edges intersects a polygon edge (touching
    counts), or a rectangle corner lies inside the polygon (crossing number), or a polygon
    vertex lies inside the rectangle. An axis-aligned bounding-box prefilter keeps only nearby
    (car, polygon) pairs, and two cheap separating-line tests settle most near misses before
    the full test, so the cost stays small with many obstacles. Rectangles are given by their
    corners ``(N, 4, 2)``, counter-clockwise (as ``footprint_corners`` returns them).

    Args:
        polygons: sequence of ``(M_i, 2)`` vertex arrays (``M_i >= 3``, simple, not closed,
            either orientation; ``polygons`` stores them counter-clockwise).
        bounds: ``(x_min, y_min, x_max, y_max)`` [m].

    Attributes ``segments (S, 2, 2)`` (obstacle edges, then the 4 boundary edges, each with
    the free side on its right), ``segment_polygon (S,)`` (polygon index, -1 for the bounds)
    and ``aabbs (P, 4)`` are read-only arrays.
    """

    def __init__(self, polygons: Sequence[ArrayLike], bounds: ArrayLike) -> None:
        if isinstance(polygons, np.ndarray) and polygons.ndim == 2:
            raise ValueError("polygons must be a sequence of (M, 2) arrays, not a single array")
        self.bounds: tuple[float, float, float, float] = _check_bounds(bounds)
        polys = tuple(
            _counter_clockwise(validate_polygon(p, f"polygons[{i}]"))
            for i, p in enumerate(polygons)
        )
        for p in polys:
            p.setflags(write=False)
        self.polygons: tuple[NDArray[np.float64], ...] = polys
        n_poly = len(polys)
        n_vert = max((len(p) for p in polys), default=1)
        self._n_vert = n_vert

        # Padded vertex/edge tables (P, V): padding repeats vertex 0 (zero-length edges, which
        # never intersect anything and never cross a ray).
        q0 = np.empty((n_poly, n_vert, 2))
        q1 = np.empty((n_poly, n_vert, 2))
        for i, p in enumerate(polys):
            m = len(p)
            q0[i, :m] = p
            q0[i, m:] = p[0]
            q1[i, : m - 1] = p[1:]
            q1[i, m - 1 :] = p[0]
        qe = q1 - q0
        # d3/d4 (rectangle edge vs polygon vertex) = [rex, rey] @ mat34 + c, shape (P, 2, 2V).
        self._mat34 = np.concatenate(
            (np.stack((q0[..., 1], -q0[..., 0]), axis=1), np.stack((q1[..., 1], -q1[..., 0]), 1)),
            axis=2,
        )
        # Per-edge table (P, 5, V): rows 0-1 give d1 (polygon edge vs rectangle corner)
        # = [rx, ry] @ rows[0:2] + row 2; rows 3-4 are y0, y1 for the crossing number.
        self._edge_table = np.stack(
            (
                -qe[..., 1],
                qe[..., 0],
                qe[..., 1] * q0[..., 0] - qe[..., 0] * q0[..., 1],
                q0[..., 1],
                q1[..., 1],
            ),
            axis=1,
        )
        # Edges on the polygon's convex hull (all vertices on their inner side) are separating
        # axes; padding edges are not.
        self._hull_edge = np.zeros((n_poly, n_vert), dtype=bool)
        for i, p in enumerate(polys):
            e = np.roll(p, -1, axis=0) - p
            side = e[:, None, 0] * (p[None, :, 1] - p[:, None, 1]) - e[:, None, 1] * (
                p[None, :, 0] - p[:, None, 0]
            )
            self._hull_edge[i, : len(p)] = (side >= 0.0).all(axis=1) & (np.abs(e).sum(1) > 0)
        # Crossing-number tables for points_in_obstacles, (P, V).
        self._x0 = q0[..., 0].copy()
        self._y0 = q0[..., 1].copy()
        self._y1 = q1[..., 1].copy()
        self._ex = qe[..., 0].copy()
        self._ey = qe[..., 1].copy()
        # AABBs stored as (-x_max, -y_max, x_min, y_min) so that a rectangle box
        # (-x_min, -y_min, x_max, y_max) overlaps iff it is >= componentwise.
        if n_poly:
            lo = np.array([p.min(axis=0) for p in polys])
            hi = np.array([p.max(axis=0) for p in polys])
        else:
            lo = hi = np.zeros((0, 2))
        self.aabbs: NDArray[np.float64] = np.concatenate((lo, hi), axis=1)  # (P, 4)
        self._aabb_key = np.concatenate((-hi, lo), axis=1)
        x_min, y_min, x_max, y_max = self.bounds
        self._bounds_key = np.array([-x_min, -y_min, x_max, y_max])

        # Static segments for the lidar: every polygon edge (counter-clockwise), then the 4
        # boundary edges (clockwise), so that the free side of every segment is on its right.
        x_min, y_min, x_max, y_max = self.bounds
        box = np.array([[x_min, y_min], [x_min, y_max], [x_max, y_max], [x_max, y_min]])
        edges = [np.stack((p, np.roll(p, -1, axis=0)), axis=1) for p in polys]
        edges.append(np.stack((box, np.roll(box, -1, axis=0)), axis=1))
        self.segments: NDArray[np.float64] = np.concatenate(edges, axis=0)  # (S, 2, 2)
        self.segment_polygon: NDArray[np.intp] = np.concatenate(
            [np.full(len(p), i, dtype=np.intp) for i, p in enumerate(polys)]
            + [np.full(4, -1, dtype=np.intp)]
        )
        self.segment_starts: NDArray[np.float64] = self.segments[:, 0].copy()  # (S, 2)
        self.segment_vectors: NDArray[np.float64] = self.segments[:, 1] - self.segments[:, 0]
        for arr in (
            self.aabbs,
            self.segments,
            self.segment_polygon,
            self.segment_starts,
            self.segment_vectors,
        ):
            arr.setflags(write=False)

    @property
    def n_polygons(self) -> int:
        """Number of obstacle polygons."""
        return len(self.polygons)

    def __repr__(self) -> str:
        return f"ObstacleSet(n_polygons={self.n_polygons}, bounds={self.bounds})"

    # ---- narrow phase -------------------------------------------------------------------
    def _candidates(self, key: NDArray[np.float64]) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
        """(car, polygon) index pairs whose bounding boxes overlap, sorted by car then polygon.

        ``key`` is ``(N, 4)``: each rectangle's ``(-x_min, -y_min, x_max, y_max)``.
        """
        ge = key[:, None, :] >= self._aabb_key[None, :, :]  # (N, P, 4) bool, C-contiguous
        # All four comparisons true <=> the 4 bytes read as one uint32 equal 0x01010101.
        overlap = ge.view(np.uint32)[..., 0] == _ALL4
        return np.nonzero(overlap)

    def _pairs_hit(
        self, corners: NDArray[np.float64], cars: NDArray[np.intp], polys: NDArray[np.intp]
    ) -> NDArray[np.bool_]:
        """Exact rectangle/polygon test for K candidate pairs -> ``(K,)`` bool."""
        r = corners[cars]  # (K, 4, 2)
        re = r[:, _NEXT] - r  # rectangle edge vectors
        if (re[:, 0, 0] * re[:, 1, 1] - re[:, 0, 1] * re[:, 1, 0] <= 0.0).any():
            raise ValueError(
                "corners must be counter-clockwise rectangles with positive area "
                "(as footprint_corners returns them)"
            )
        n_vert = self._n_vert
        # d3, d4: orientation of each polygon edge's endpoints w.r.t. each rectangle edge
        # (> 0: on the rectangle's inner side).
        c = re[..., 1] * r[..., 0] - re[..., 0] * r[..., 1]
        d34 = re @ self._mat34[polys] + c[..., None]  # (K, 4, 2V)
        d3 = d34[..., :n_vert]
        d4 = d34[..., n_vert:]
        # Early exits, the common case for near misses: every pair has a separating line,
        # either a rectangle edge with all polygon vertices strictly outside it, or (below) a
        # convex-hull edge of the polygon with all rectangle corners strictly outside it.
        # (d4 holds the same vertices as d3, so d34 can be tested as a whole.)
        separated = (d34 < 0.0).all(axis=2).any(axis=1)
        if separated.all():
            return np.zeros(cars.size, dtype=bool)
        # d1, d2: orientation of each rectangle edge's endpoints w.r.t. each polygon edge
        # (> 0: on the polygon's inner side).
        table = self._edge_table[polys]  # (K, 5, V)
        d1 = r @ table[:, 0:2] + table[:, 2:3]  # (K, 4, V)
        separated |= ((d1 < 0.0).all(axis=1) & self._hull_edge[polys]).any(axis=1)
        if separated.all():
            return np.zeros(cars.size, dtype=bool)
        d2 = d1[:, _NEXT]
        # Proper or touching crossing; d1 != d2 drops collinear pairs (and zero-length
        # padding), whose contacts are always also seen by a non-collinear neighbour pair.
        crossing = (d1 * d2 <= 0.0) & (d1 != d2) & (d3 * d4 <= 0.0)
        hit = crossing.reshape(crossing.shape[0], -1).any(axis=1)
        # Polygon vertex 0 inside the (convex) rectangle: inner side of all four edges.
        hit |= (d3[..., 0] >= 0.0).all(axis=1)
        # Rectangle corner 0 inside the polygon: crossing number of a ray towards +x; the
        # orientation d1[:, 0] of corner 0 w.r.t. edge j tells on which side the edge passes.
        py = r[:, 0, 1:2]
        straddle = (table[:, 3] > py) != (table[:, 4] > py)
        crosses = straddle & (d1[:, 0] * self._ey[polys] > 0.0)
        hit |= np.logical_xor.reduce(crosses, axis=1)
        return hit

    def _obstacle_index(
        self, corners: NDArray[np.float64], key: NDArray[np.float64]
    ) -> NDArray[np.intp]:
        out = np.full(corners.shape[0], -1, dtype=np.intp)
        if not self.polygons or corners.shape[0] == 0:
            return out
        cars, polys = self._candidates(key)
        if cars.size == 0:
            return out
        hit = self._pairs_hit(corners, cars, polys)
        if hit.any():
            hc = cars[hit]
            hp = polys[hit]
            first = np.ones(hc.size, dtype=bool)
            first[1:] = hc[1:] != hc[:-1]
            out[hc[first]] = hp[first]
        return out

    def _out_of_bounds(self, key: NDArray[np.float64]) -> NDArray[np.bool_]:
        inside = key < self._bounds_key  # (N, 4) bool, C-contiguous
        return inside.view(np.uint32)[:, 0] != _ALL4

    # ---- public API ---------------------------------------------------------------------
    def obstacle_index(self, corners: ArrayLike) -> NDArray[np.intp]:
        """Index of the first (lowest-index) polygon each rectangle hits, ``-1`` if none.

        Args:
            corners: ``(N, 4, 2)`` rectangle corners, counter-clockwise (see
                ``footprint_corners``).
        """
        c = check_corners(corners)
        return self._obstacle_index(c, _box_key(c))

    def rects_hit_obstacles(self, corners: ArrayLike) -> NDArray[np.bool_]:
        """``(N,)`` bool: whether each rectangle ``(N, 4, 2)`` touches or overlaps any polygon."""
        return self.obstacle_index(corners) >= 0

    def rects_out_of_bounds(self, corners: ArrayLike) -> NDArray[np.bool_]:
        """``(N,)`` bool: whether any corner of each rectangle is on or outside the bounds."""
        return self._out_of_bounds(_box_key(check_corners(corners)))

    def check(self, corners: ArrayLike) -> tuple[NDArray[np.intp], NDArray[np.bool_]]:
        """Both checks in one pass: ``(obstacle_index (N,), out_of_bounds (N,))``."""
        c = check_corners(corners)
        key = _box_key(c)
        return self._obstacle_index(c, key), self._out_of_bounds(key)

    def points_in_obstacles(self, points: ArrayLike) -> NDArray[np.bool_]:
        """``(N,)`` bool: whether each point ``(N, 2)`` lies inside any polygon (crossing
        number; points exactly on an edge may go either way)."""
        pts = np.asarray(points, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 2:
            raise ValueError(f"points must have shape (N, 2), got shape {pts.shape}")
        if not math.isfinite(float(pts.sum())):
            raise ValueError("points contain NaN or inf")
        if not self.polygons:
            return np.zeros(pts.shape[0], dtype=bool)
        px = pts[:, 0, None, None]
        py = pts[:, 1, None, None]
        straddle = (self._y0 > py) != (self._y1 > py)
        side = self._ex * (py - self._y0) - (px - self._x0) * self._ey
        return np.logical_xor.reduce(straddle & (side * self._ey > 0.0), axis=2).any(axis=1)


def rect_pairs_overlap(corners: ArrayLike) -> NDArray[np.bool_]:
    """Exact pairwise overlap of rectangles by the separating-axis theorem.

    Args:
        corners: ``(N, 4, 2)`` rectangle corners (or ``(T, N, 4, 2)`` for a batch of T
            independent sets).

    Returns:
        ``(N, N)`` (or ``(T, N, N)``) bool, symmetric, ``False`` on the diagonal; touching
        rectangles overlap.
    """
    c = np.asarray(corners, dtype=np.float64)
    if c.ndim not in (3, 4) or c.shape[-2:] != (4, 2):
        raise ValueError(f"corners must have shape (N, 4, 2) or (T, N, 4, 2), got {c.shape}")
    if not math.isfinite(float(c.sum())):
        raise ValueError("corners contain NaN or inf; every corner must be finite")
    n = c.shape[-3]
    e0 = c[..., 1, :] - c[..., 0, :]
    e1 = c[..., 2, :] - c[..., 1, :]
    # Edge normals of every rectangle: (..., 2, 2N) (the rectangles' edges are perpendicular,
    # so the two edge directions are also the normals).
    axes = np.concatenate((e0, e1), axis=-2)  # (..., 2N, 2)
    flat = c.reshape(*c.shape[:-3], 4 * n, 2)
    proj = (flat @ np.swapaxes(axes, -1, -2)).reshape(*c.shape[:-3], n, 4, 2 * n)
    lo = proj.min(axis=-2)  # (..., N, 2N)
    hi = proj.max(axis=-2)
    separated = (hi[..., :, None, :] < lo[..., None, :, :]) | (
        hi[..., None, :, :] < lo[..., :, None, :]
    )
    out = ~separated.any(axis=-1)
    idx = np.arange(n)
    out[..., idx, idx] = False
    return out
