"""NumPy reference implementations of the geometry, kept as test oracles only.

The product computes all of this with the compiled kernels (``dsbp_env.geometry.kernels``,
``dsbp_env.geometry.polygon_kernels``); these are the previous NumPy / plain-Python
implementations, against which the kernels are checked.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numpy.typing import NDArray

from dsbp_env.geometry import ObstacleSet

_TWO_PI = 2.0 * math.pi
_NEXT = np.array([1, 2, 3, 0])
_ARANGE4 = np.arange(4)
_TINY = 1e-150  # guards divisions by cross products that are zero only through rounding


def _segment_table(obstacles: ObstacleSet, cc: NDArray[np.float64] | None) -> NDArray[np.float64]:
    """``(S, 6)`` rows ``(ax, ay, bx, by, ex, ey)``: static segments, then car edges.

    The ends ``b`` are stored (not recomputed as ``a + e``) so that two edges sharing a vertex
    see it at bitwise the same angle, which leaves no gap between their wedges.
    """
    static = obstacles.lidar_table
    if cc is None:
        return static
    nxt = cc[:, _NEXT]
    cars = np.concatenate((cc, nxt, nxt - cc), axis=2).reshape(-1, 6)
    return np.concatenate((static, cars), axis=0)


@functools.lru_cache(maxsize=64)
def _row_starts(n: int, n_static: int, s_tot: int) -> NDArray[np.intp]:
    """``(N, 1)`` flat index of each row's first car edge in an ``(N, S)`` array."""
    out = (np.arange(n) * s_tot + n_static)[:, None]
    out.setflags(write=False)
    return out


def _own_columns(si: NDArray[np.intp], n_static: int, s_tot: int) -> NDArray[np.intp]:
    """Flat indices into an ``(N, S)`` array of each origin's own car edges."""
    flat = _row_starts(si.size, n_static, s_tot) + (4 * si[:, None] + _ARANGE4)
    return flat[si >= 0].ravel() if si.min() < 0 else flat.ravel()


def _scan_sparse(
    o: NDArray[np.float64],
    h: NDArray[np.float64],
    n_beams: int,
    r: float,
    seg: NDArray[np.float64],
    own: NDArray[np.intp] | None,
) -> NDArray[np.float64]:
    """Full-circle scan: each segment is intersected only with the beams inside its wedge.

    Per (origin, segment) the wedge the segment subtends is turned into a contiguous run of
    beam indices; the (origin, segment, beam) triples are then expanded with ``np.repeat``
    and reduced into the scan with ``np.minimum.at``.
    """
    n, s_tot = o.shape[0], seg.shape[0]
    ex = seg[:, 4]
    ey = seg[:, 5]
    wax = seg[:, 0] - o[:, 0:1]  # (N, S) segment start relative to the origin
    way = seg[:, 1] - o[:, 1:2]
    wbx = seg[:, 2] - o[:, 0:1]  # and its end
    wby = seg[:, 3] - o[:, 1:2]
    tn = wax * wby - way * wbx  # < 0 iff the origin is on the segment's free (right) side
    th_a = np.arctan2(way, wax)
    th_b = np.arctan2(wby, wbx)
    scale = n_beams / _TWO_PI
    h_mod = np.mod(h, _TWO_PI)
    # Seen from its free side, the segment spans the wedge from B counter-clockwise to A.
    f0 = (th_b - h_mod[:, None]) * scale  # wedge [f0, f0 + width] in beam units
    width = th_a - th_b
    width += _TWO_PI * (width < 0.0)
    k0 = np.ceil(f0)
    count = (np.floor(f0 + width * scale) - k0).astype(np.intp) + 1
    # Back faces (and segments seen edge-on) are never the first hit: skip them.
    count *= tn < 0.0
    count = count.ravel()
    if own is not None:
        count[own] = 0
    out = np.full(n * n_beams, r)
    total = int(count.sum())
    if total == 0:
        return out.reshape(n, n_beams)
    pair = np.repeat(np.arange(n * s_tot), count)  # (K,) flat (origin, segment) index
    before = np.cumsum(count) - count
    beam = np.repeat(k0.ravel().astype(np.intp) - before, count) + np.arange(total)
    i, j = np.divmod(pair, s_tot)  # origin and segment of each triple
    ib = i * n_beams + beam % n_beams
    ang = (h_mod[:, None] + np.arange(n_beams) * (1.0 / scale)).ravel()
    # cross(beam, segment) < 0 on a front face; the clamp only guards rounding.
    cross = np.minimum(np.cos(ang)[ib] * ey[j] - np.sin(ang)[ib] * ex[j], -_TINY)
    dist = tn.ravel()[pair] / cross
    np.minimum.at(out, ib, dist)
    return out.reshape(n, n_beams)


def _scan_dense(
    o: NDArray[np.float64],
    h: NDArray[np.float64],
    offsets: NDArray[np.float64],
    r: float,
    seg: NDArray[np.float64],
    own: NDArray[np.intp] | None,
) -> NDArray[np.float64]:
    """Any field of view: every beam against every segment, ``(N, B, S)`` at once."""
    n, s_tot = o.shape[0], seg.shape[0]
    wa = seg[None, :, 0:2] - o[:, None, :]
    wb = seg[None, :, 2:4] - o[:, None, :]
    tn = wa[..., 0] * wb[..., 1] - wa[..., 1] * wb[..., 0]
    # Only front faces (origin on the free side, tn < 0) count; seen from there the segment
    # runs counter-clockwise from pa = B to pb = A.
    pa = wb
    pb = wa
    inv_tn = (tn < 0.0) / np.maximum(-tn, _TINY)
    if own is not None:
        inv_tn.ravel()[own] = 0.0
    # For beam direction d: u = cross(pa, d) >= 0 and w = cross(d, pb) >= 0 iff d lies in the
    # wedge the segment subtends; then the hit distance is |tn| / (u + w).
    mat = np.empty((n, 2, 2 * s_tot))
    mat[:, 0, :s_tot] = -pa[..., 1]
    mat[:, 1, :s_tot] = pa[..., 0]
    mat[:, 0, s_tot:] = pb[..., 1]
    mat[:, 1, s_tot:] = -pb[..., 0]
    ang = h[:, None] + offsets[None, :]
    dirs = np.stack((np.cos(ang), np.sin(ang)), axis=-1)  # (N, B, 2)
    uw = dirs @ mat  # (N, B, 2S)
    u = uw[..., :s_tot]
    w = uw[..., s_tot:]
    inv_dist = (u + w) * inv_tn[:, None, :]
    inv_dist *= np.minimum(u, w) >= 0.0
    return 1.0 / np.maximum(inv_dist.max(axis=2), 1.0 / r)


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


def lidar_scan_numpy(
    origins: np.ndarray,
    headings: np.ndarray,
    n_beams: int,
    max_range: float,
    obstacles: ObstacleSet,
    car_corners: np.ndarray | None = None,
    self_index: np.ndarray | None = None,
    fov: float = _TWO_PI,
) -> np.ndarray:
    """The previous NumPy ``lidar_scan`` (sparse wedge expansion for a full circle, dense
    otherwise), same arguments, no input checks."""
    from dsbp_env.geometry import beam_angles

    o = np.asarray(origins, dtype=np.float64)
    h = np.asarray(headings, dtype=np.float64)
    cc = (
        None
        if car_corners is None or len(car_corners) == 0
        else np.asarray(car_corners, dtype=np.float64)
    )
    seg = _segment_table(obstacles, cc)
    si = None if self_index is None or cc is None else np.asarray(self_index, dtype=np.intp)
    if si is not None and si.max() < 0:
        si = None
    own = None if si is None else _own_columns(si, len(obstacles.lidar_table), len(seg))
    if fov >= _TWO_PI - 1e-9:
        return _scan_sparse(o, h, int(n_beams), float(max_range), seg, own)
    return _scan_dense(o, h, beam_angles(n_beams, fov), float(max_range), seg, own)
