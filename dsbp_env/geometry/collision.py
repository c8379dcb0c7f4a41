"""Exact collision checks of oriented rectangles against polygons, bounds and each other.

Contact counts as collision: a rectangle that touches an obstacle, another rectangle or the
boundary line collides (up to float64 rounding for non-axis-aligned contacts).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dsbp_env.geometry.convex import convex_pieces
from dsbp_env.geometry.segments import check_points, obstacle_polygon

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


def _outside(key: NDArray[np.float64], bounds_key: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Per box key ``(N, 4)``: not strictly inside the bounds key (touching is outside)."""
    inside = np.ascontiguousarray(key < bounds_key)  # (N, 4) bool
    return inside.view(np.uint32)[:, 0] != _ALL4


def rects_out_of_bounds(corners: ArrayLike, bounds: ArrayLike) -> NDArray[np.bool_]:
    """``(N,)`` bool: whether any corner of each rectangle is on or outside ``bounds``.

    The boundary rule shared by the environment (a crash) and scenario validation (an invalid
    start): touching the boundary line counts as outside.
    """
    x_min, y_min, x_max, y_max = _check_bounds(bounds)
    return _outside(_box_key(check_corners(corners)), np.array([-x_min, -y_min, x_max, y_max]))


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


def _padded_edges(
    polygons: Sequence[NDArray[np.float64]], width: int
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Edge start and end points ``(P, width, 2)`` of closed polygons, padded to ``width``.

    Edge j of polygon i runs from vertex j to vertex j + 1 (the last one back to vertex 0);
    padding edges are the degenerate point vertex 0 -> vertex 0.
    """
    start = np.empty((len(polygons), width, 2))
    end = np.empty((len(polygons), width, 2))
    for i, p in enumerate(polygons):
        m = len(p)
        start[i, :m] = p
        start[i, m:] = p[0]
        end[i, : m - 1] = p[1:]
        end[i, m - 1 :] = p[0]
    return start, end


def _counter_clockwise(poly: NDArray[np.float64]) -> NDArray[np.float64]:
    """``poly`` with its vertices in counter-clockwise order (positive signed area)."""
    nxt = np.roll(poly, -1, axis=0)
    area2 = float(np.sum(poly[:, 0] * nxt[:, 1] - nxt[:, 0] * poly[:, 1]))
    return poly if area2 > 0.0 else poly[::-1].copy()


class ObstacleSet:
    """Static polygon obstacles (convex or not) inside rectangular bounds, built once per scenario.

    Each polygon is split once into convex pieces (ear clipping + Hertel-Mehlhorn merging);
    a rectangle hits a polygon iff it meets one of its pieces, which the separating-axis
    theorem decides exactly (edge crossings, touching and containment either way included).
    An axis-aligned bounding-box prefilter on the pieces keeps only nearby (car, piece) pairs,
    so the cost stays small with many obstacles. Rectangles are given by their corners
    ``(N, 4, 2)``, counter-clockwise (as ``footprint_corners`` returns them).

    Args:
        polygons: sequence of ``(M_i, 2)`` vertex arrays (``M_i >= 3``, simple, not closed,
            either orientation; ``polygons`` stores them counter-clockwise, without repeated
            vertices).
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
            _counter_clockwise(obstacle_polygon(p, f"polygons[{i}]"))
            for i, p in enumerate(polygons)
        )
        for p in polys:
            p.setflags(write=False)
        self.polygons: tuple[NDArray[np.float64], ...] = polys
        n_poly = len(polys)
        n_vert = max((len(p) for p in polys), default=1)

        # Convex pieces (SAT is exact on convex sets): (Q, W) padded tables; a padding vertex
        # repeats vertex 0 (harmless for the vertex tests) and a padding edge has the constant
        # orientation +1 (it never separates).
        pieces: list[NDArray[np.float64]] = []
        owner: list[int] = []
        for i, p in enumerate(polys):
            for piece in convex_pieces(p, f"polygons[{i}]"):
                pieces.append(piece)
                owner.append(i)
        n_piece = len(pieces)
        self.pieces: tuple[NDArray[np.float64], ...] = tuple(pieces)  # convex, CCW
        v0, v1 = _padded_edges(pieces, max((len(p) for p in pieces), default=1))
        ve = v1 - v0
        # Orientation of piece vertex j w.r.t. rectangle edge i: [rex, rey] @ vertex_mat + c.
        self._vertex_mat = np.stack((v0[..., 1], -v0[..., 0]), axis=1)  # (Q, 2, W)
        # Orientation of rectangle corner i w.r.t. piece edge j: [rx, ry] @ rows 0-1 + row 2.
        self._edge_mat = np.stack(
            (-ve[..., 1], ve[..., 0], ve[..., 1] * v0[..., 0] - ve[..., 0] * v0[..., 1]), axis=1
        )  # (Q, 3, W)
        for k, p in enumerate(pieces):
            self._edge_mat[k, :, len(p) :] = np.array([[0.0], [0.0], [1.0]])
        self.piece_polygon: NDArray[np.intp] = np.array(owner, dtype=np.intp)
        self.n_pieces: int = n_piece
        if n_piece:
            lo = np.array([p.min(axis=0) for p in pieces])
            hi = np.array([p.max(axis=0) for p in pieces])
        else:
            lo = hi = np.zeros((0, 2))
        # Piece AABBs stored as (-x_max, -y_max, x_min, y_min) so that a rectangle box
        # (-x_min, -y_min, x_max, y_max) overlaps iff it is >= componentwise.
        self._aabb_key = np.concatenate((-hi, lo), axis=1)

        # Padded polygon tables (P, V) for the crossing number of points_in_obstacles.
        q0, q1 = _padded_edges(polys, n_vert)
        qe = q1 - q0
        # Crossing-number tables for points_in_obstacles, (P, V).
        self._x0 = q0[..., 0].copy()
        self._y0 = q0[..., 1].copy()
        self._y1 = q1[..., 1].copy()
        self._ex = qe[..., 0].copy()
        self._ey = qe[..., 1].copy()
        if n_poly:
            self.aabbs: NDArray[np.float64] = np.concatenate(
                (
                    np.array([p.min(axis=0) for p in polys]),
                    np.array([p.max(axis=0) for p in polys]),
                ),
                axis=1,
            )  # (P, 4): x_min, y_min, x_max, y_max
        else:
            self.aabbs = np.zeros((0, 4))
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
        # (S, 6) rows (ax, ay, bx, by, ex, ey) for the lidar.
        self.lidar_table: NDArray[np.float64] = np.concatenate(
            (self.segments.reshape(-1, 4), self.segments[:, 1] - self.segments[:, 0]), axis=1
        )
        for arr in (
            self.aabbs,
            self.piece_polygon,
            self.segments,
            self.segment_polygon,
            self.lidar_table,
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
        """(car, piece) index pairs whose bounding boxes overlap, sorted by car then piece.

        ``key`` is ``(N, 4)``: each rectangle's ``(-x_min, -y_min, x_max, y_max)``.
        """
        ge = key[:, None, :] >= self._aabb_key[None, :, :]  # (N, Q, 4) bool, C-contiguous
        # All four comparisons true <=> the 4 bytes read as one uint32 equal 0x01010101.
        overlap = ge.view(np.uint32)[..., 0] == _ALL4
        return np.nonzero(overlap)

    def _pairs_hit(
        self, corners: NDArray[np.float64], cars: NDArray[np.intp], pieces: NDArray[np.intp]
    ) -> NDArray[np.bool_]:
        """Exact rectangle/convex-piece test (separating axes) for K pairs -> ``(K,)`` bool.

        Two convex sets are disjoint iff a line separates them strictly, and for polygons one
        of their edge lines does: either all piece vertices lie strictly outside a rectangle
        edge, or all rectangle corners lie strictly outside a piece edge. Contact is a hit.
        """
        r = corners[cars]  # (K, 4, 2)
        re = r[:, _NEXT] - r  # rectangle edge vectors
        c = re[..., 1] * r[..., 0] - re[..., 0] * r[..., 1]  # cross(corner, edge)
        if (c.sum(axis=1) <= 0.0).any():  # the shoelace sum is twice the signed area
            raise ValueError(
                "corners must be counter-clockwise rectangles with positive area "
                "(as footprint_corners returns them)"
            )
        # Orientation of every piece vertex w.r.t. every rectangle edge (> 0: inner side).
        d_rect = re @ self._vertex_mat[pieces] + c[..., None]  # (K, 4, W)
        separated = (d_rect < 0.0).all(axis=2).any(axis=1)
        if separated.all():
            return ~separated
        # Orientation of every rectangle corner w.r.t. every piece edge (> 0: inner side).
        table = self._edge_mat[pieces]  # (K, 3, W)
        d_piece = r @ table[:, 0:2] + table[:, 2:3]  # (K, 4, W)
        separated |= (d_piece < 0.0).all(axis=1).any(axis=1)
        return ~separated

    def _obstacle_index(
        self, corners: NDArray[np.float64], key: NDArray[np.float64]
    ) -> NDArray[np.intp]:
        out = np.full(corners.shape[0], -1, dtype=np.intp)
        if not self.n_pieces or corners.shape[0] == 0:
            return out
        cars, pieces = self._candidates(key)
        if cars.size == 0:
            return out
        hit = self._pairs_hit(corners, cars, pieces)
        if hit.any():
            # Pieces are numbered polygon by polygon, so the first hit piece of each car
            # belongs to its lowest-index hit polygon.
            hc = cars[hit]
            hp = self.piece_polygon[pieces[hit]]
            first = np.ones(hc.size, dtype=bool)
            first[1:] = hc[1:] != hc[:-1]
            out[hc[first]] = hp[first]
        return out

    def _out_of_bounds(self, key: NDArray[np.float64]) -> NDArray[np.bool_]:
        return _outside(key, self._bounds_key)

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
        pts = check_points(points)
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
