"""Exact collision checks of oriented rectangles against polygons, bounds and each other.

Contact counts as collision: a rectangle that touches an obstacle, another rectangle or the
boundary line collides (up to float64 rounding for non-axis-aligned contacts). The checks
are thin wrappers over the compiled kernels of the batched core
(:mod:`dsbp_env.geometry.kernels`); the tables are built by
:mod:`dsbp_env.geometry.polygon_kernels`.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dsbp_env.geometry import kernels
from dsbp_env.geometry import polygon_kernels as pk
from dsbp_env.geometry.segments import (
    MAX_OBSTACLE_VERTICES,
    check_points,
    check_simple,
    obstacle_polygon,
)


def check_corners(corners: ArrayLike, name: str = "corners") -> NDArray[np.float64]:
    """Return ``corners`` as a finite float64 ``(N, 4, 2)`` array or raise ``ValueError``."""
    c = np.ascontiguousarray(corners, dtype=np.float64)
    if c.ndim != 3 or c.shape[1:] != (4, 2):
        raise ValueError(
            f"{name} must have shape (N, 4, 2) (use footprint_corners), got shape {c.shape}"
        )
    if not math.isfinite(float(c.sum())):
        raise ValueError(f"{name} contain NaN or inf; every corner must be finite")
    return c


def rects_out_of_bounds(corners: ArrayLike, bounds: ArrayLike) -> NDArray[np.bool_]:
    """``(N,)`` bool: whether any corner of each rectangle is on or outside ``bounds``.

    The boundary rule shared by the environment (a crash) and scenario validation (an invalid
    start): touching the boundary line counts as outside.
    """
    c = check_corners(corners)
    out = np.empty(c.shape[0], dtype=bool)
    kernels.rects_out_of_bounds(c, np.array([_check_bounds(bounds)]), out)
    return out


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
    return poly if pk.signed_area2(poly, len(poly)) > 0.0 else poly[::-1].copy()


def _raw_table(
    polygons: Sequence[ArrayLike],
) -> tuple[list[NDArray[np.float64]], NDArray[np.float64], NDArray[np.int64]]:
    """The input polygons as ``(M_i, 2)`` arrays and one padded ``(P, V, 2)`` table with the
    counts; malformed input raises the validator's error naming ``polygons[i]``."""
    if isinstance(polygons, np.ndarray) and polygons.ndim == 2:
        raise ValueError("polygons must be a sequence of (M, 2) arrays, not a single array")
    arrays = []
    for i, p in enumerate(polygons):
        try:
            a = np.asarray(p, dtype=np.float64)
        except (TypeError, ValueError, OverflowError):
            a = None
        if a is None or a.ndim != 2 or a.shape[1] != 2 or not 1 <= len(a) <= MAX_OBSTACLE_VERTICES:
            a = obstacle_polygon(p, f"polygons[{i}]")  # raises the validator's error
        arrays.append(a)
    raw = np.zeros((len(arrays), max((len(a) for a in arrays), default=1), 2))
    counts = np.zeros(len(arrays), dtype=np.int64)
    for i, a in enumerate(arrays):
        raw[i, : len(a)] = a
        counts[i] = len(a)
    return arrays, raw, counts


def _checked_polygons(
    polygons: Sequence[ArrayLike],
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Validated counter-clockwise polygons ``(P, V, 2)`` (padding repeats vertex 0) and their
    vertex counts: compiled checks, and the GEOS-backed validator
    (``segments.obstacle_polygon``) for any polygon they do not certify (it raises the error
    naming ``polygons[i]``, or accepts it)."""
    arrays, raw, raw_n = _raw_table(polygons)
    polys, poly_n = np.zeros_like(raw), np.zeros_like(raw_n)
    codes = np.zeros_like(raw_n)
    if pk.prepare_polygons(raw, raw_n, polys, poly_n, codes) >= 0:
        for i in np.flatnonzero(codes != pk.POLY_OK):
            name = f"polygons[{i}]"
            if codes[i] == pk.POLY_NOT_TRIANGULATED:
                check_simple(polys[i, : poly_n[i]], name)
            else:
                poly = _counter_clockwise(obstacle_polygon(arrays[i], name))
                polys[i, : len(poly)], poly_n[i] = poly, len(poly)
    for i, m in enumerate(poly_n.tolist()):
        polys[i, m:] = polys[i, 0]
    return polys, poly_n


def _read_only(a: NDArray) -> NDArray:
    """A read-only view of ``a``."""
    v = a.view()
    v.setflags(write=False)
    return v


class ObstacleSet:
    """Static polygon obstacles (convex or not) inside rectangular bounds, built once per scenario.

    Each polygon is split once into convex pieces (ear clipping + Hertel-Mehlhorn merging,
    compiled: :mod:`dsbp_env.geometry.polygon_kernels`); a rectangle hits a polygon iff it
    meets one of its pieces, which the separating-axis theorem decides exactly (edge
    crossings, touching and containment either way included). A bounding-box prefilter on the
    pieces keeps only nearby (car, piece) pairs, so the cost stays small with many obstacles.
    Rectangles are given by their corners ``(N, 4, 2)``, counter-clockwise (as
    ``footprint_corners`` returns them).

    Args:
        polygons: sequence of ``(M_i, 2)`` vertex arrays (``M_i >= 3``, simple, not closed,
            either orientation; ``polygons`` stores them counter-clockwise, without repeated
            vertices).
        bounds: ``(x_min, y_min, x_max, y_max)`` [m].

    Attributes ``segments (S, 2, 2)`` (obstacle edges, then the 4 boundary edges, each with
    the free side on its right), ``segment_polygon (S,)`` (polygon index, -1 for the bounds),
    ``aabbs (P, 4)``, the padded piece tables of the compiled core ``pv (Q, W, 2)``, ``pn``,
    ``pbox (Q, 4)`` and ``piece_width (Q,)`` (caliper widths [m]) are read-only arrays.
    """

    def __init__(self, polygons: Sequence[ArrayLike], bounds: ArrayLike) -> None:
        self.bounds: tuple[float, float, float, float] = _check_bounds(bounds)
        polys, poly_n = _checked_polygons(polygons)
        self._polys, self._poly_n = polys, poly_n
        self._set_pieces(polys, poly_n)
        self._set_segments(polys, poly_n)
        # The kernels get the writable tables (one compiled signature); the attributes are
        # read-only views.
        for name in (
            "aabbs",
            "pv",
            "pn",
            "pbox",
            "piece_width",
            "piece_polygon",
            "segments",
            "segment_polygon",
            "lidar_table",
        ):
            setattr(self, name, _read_only(getattr(self, name)))

    @functools.cached_property
    def polygons(self) -> tuple[NDArray[np.float64], ...]:
        """The polygons ``(M_i, 2)``, counter-clockwise, without repeated vertices
        (read-only views of the padded table)."""
        return tuple(_read_only(self._polys[i, :m]) for i, m in enumerate(self._poly_n.tolist()))

    @functools.cached_property
    def pieces(self) -> tuple[NDArray[np.float64], ...]:
        """The convex counter-clockwise pieces ``(M_k, 2)``, polygon by polygon (read-only
        views of ``pv``)."""
        return tuple(self.pv[k, :m] for k, m in enumerate(self.pn.tolist()))

    def _set_pieces(self, polys: NDArray[np.float64], poly_n: NDArray[np.int64]) -> None:
        """The convex partition as padded tables (one compiled call)."""
        cap = int(np.maximum(poly_n - 2, 1).sum())
        pv = np.zeros((cap, polys.shape[1], 2))
        pn, owner = np.zeros(cap, dtype=np.int64), np.zeros(cap, dtype=np.int64)
        pbox, width = np.zeros((cap, 4)), np.zeros(cap)
        q = pk.partition_polygons(polys, poly_n, pv, pn, owner, pbox, width)
        if q < 0:
            raise ValueError(
                f"polygons[{-1 - q}] is not a simple polygon (it could not be triangulated)"
            )
        self._pv, self._pn, self._pbox = pv[None, :q], pn[None, :q], pbox[None, :q]
        self._owner = owner[:q]
        self.pv, self.pn, self.pbox = self._pv[0], self._pn[0], self._pbox[0]
        self.piece_width: NDArray[np.float64] = width[:q]
        self.piece_polygon: NDArray[np.int64] = self._owner
        self.n_pieces: int = q
        self._nq = np.array([q], dtype=np.int64)

    def _set_segments(self, polys: NDArray[np.float64], poly_n: NDArray[np.int64]) -> None:
        """Polygon boxes and the lidar's static segments: every polygon edge
        (counter-clockwise), then the 4 boundary edges (clockwise), so that the free side of
        every segment is on its right (one compiled call)."""
        n_seg = int(poly_n.sum()) + 4
        self.aabbs: NDArray[np.float64] = np.empty((len(poly_n), 4))  # x/y min, x/y max
        self.segments: NDArray[np.float64] = np.empty((n_seg, 2, 2))
        self.segment_polygon: NDArray[np.intp] = np.empty(n_seg, dtype=np.intp)
        self._lidar = np.empty((n_seg, 6))  # rows (ax, ay, bx, by, ex, ey) for the lidar
        pk.edge_tables(
            polys,
            poly_n,
            np.array(self.bounds),
            self.aabbs,
            self.segments,
            self.segment_polygon,
            self._lidar,
        )
        self.lidar_table: NDArray[np.float64] = self._lidar

    @property
    def n_polygons(self) -> int:
        """Number of obstacle polygons."""
        return len(self._poly_n)

    @property
    def thinnest_width(self) -> float:
        """The smallest caliper width [m] over the convex pieces (inf without obstacles)."""
        return float(self.piece_width.min()) if self.n_pieces else math.inf

    def __repr__(self) -> str:
        return f"ObstacleSet(n_polygons={self.n_polygons}, bounds={self.bounds})"

    # ---- public API ---------------------------------------------------------------------
    def obstacle_index(self, corners: ArrayLike) -> NDArray[np.intp]:
        """Index of the first (lowest-index) polygon each rectangle hits, ``-1`` if none.

        Args:
            corners: ``(N, 4, 2)`` rectangle corners, counter-clockwise (see
                ``footprint_corners``).
        """
        c = check_corners(corners)
        out = np.empty(c.shape[0], dtype=np.int64)
        if (
            kernels.obstacle_indices(c, self._pv, self._pn, self._pbox, self._nq, self._owner, out)
            >= 0
        ):
            raise ValueError(
                "corners must be counter-clockwise rectangles with positive area "
                "(as footprint_corners returns them)"
            )
        return out.astype(np.intp, copy=False)

    def rects_hit_obstacles(self, corners: ArrayLike) -> NDArray[np.bool_]:
        """``(N,)`` bool: whether each rectangle ``(N, 4, 2)`` touches or overlaps any polygon."""
        return self.obstacle_index(corners) >= 0

    def rects_out_of_bounds(self, corners: ArrayLike) -> NDArray[np.bool_]:
        """``(N,)`` bool: whether any corner of each rectangle is on or outside the bounds."""
        return rects_out_of_bounds(corners, self.bounds)

    def check(self, corners: ArrayLike) -> tuple[NDArray[np.intp], NDArray[np.bool_]]:
        """Both checks in one pass: ``(obstacle_index (N,), out_of_bounds (N,))``."""
        c = check_corners(corners)
        return self.obstacle_index(c), self.rects_out_of_bounds(c)

    def points_in_obstacles(self, points: ArrayLike) -> NDArray[np.bool_]:
        """``(N,)`` bool: whether each point ``(N, 2)`` lies inside any polygon (crossing
        number; points exactly on an edge may go either way)."""
        pts = np.ascontiguousarray(check_points(points))
        out = np.empty(pts.shape[0], dtype=bool)
        kernels.points_in_rings(pts, self._polys, self._poly_n, out)
        return out


def rect_pairs_overlap(corners: ArrayLike) -> NDArray[np.bool_]:
    """Exact pairwise overlap of rectangles by the separating-axis theorem.

    Args:
        corners: ``(N, 4, 2)`` rectangle corners (or ``(T, N, 4, 2)`` for a batch of T
            independent sets).

    Returns:
        ``(N, N)`` (or ``(T, N, N)``) bool, symmetric, ``False`` on the diagonal; touching
        rectangles overlap.
    """
    c = np.ascontiguousarray(corners, dtype=np.float64)
    if c.ndim not in (3, 4) or c.shape[-2:] != (4, 2):
        raise ValueError(f"corners must have shape (N, 4, 2) or (T, N, 4, 2), got {c.shape}")
    if not math.isfinite(float(c.sum())):
        raise ValueError("corners contain NaN or inf; every corner must be finite")
    batch = c if c.ndim == 4 else c[None]
    out = np.empty((batch.shape[0], c.shape[-3], c.shape[-3]), dtype=bool)
    kernels.pairs_overlap(batch, out)
    return out if c.ndim == 4 else out[0]
