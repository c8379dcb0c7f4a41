"""Compiled geometry kernels of the batched core: footprints, exact SAT collisions, lidar.

Same predicates as the NumPy routines of ``dsbp_env.geometry`` (contact counts as collision;
separating axes on the convex pieces of every obstacle polygon; one-sided lidar segments) for
ONE world, called per world by ``dsbp_env.core`` inside its compiled loops.

Obstacle tables of one world (``dsbp_env.core.tables``):

* ``pv (Q, W, 2)``, ``pn (Q,)``: vertices of the convex pieces (counter-clockwise) and their
  counts, ``pbox (Q, 4)`` their boxes ``(x_min, y_min, x_max, y_max)``, ``nq`` pieces used;
* ``bounds (4,)``: ``(x_min, y_min, x_max, y_max)``;
* ``seg (S, 6)``, ``ns``: lidar segments ``(ax, ay, bx, by, ex, ey)`` (free side on the
  right), obstacle edges then the 4 boundary edges.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from dsbp_env._util.types import FloatArray
from dsbp_env.jit import empty, jit, max_of, min_of

TWO_PI = 2.0 * math.pi
TINY = 1e-150


@jit
def car_corners(
    x: float, y: float, theta: float, length: float, width: float, out: FloatArray, j: int
) -> None:
    """Corners ``out[j] (4, 2)`` of a footprint, counter-clockwise from rear-right."""
    c, s = math.cos(theta), math.sin(theta)
    hl, hw = 0.5 * length, 0.5 * width
    lx = (-hl, hl, hl, -hl)
    ly = (-hw, -hw, hw, hw)
    for k in range(4):
        out[j, k, 0] = lx[k] * c + ly[k] * (-s) + x
        out[j, k, 1] = lx[k] * s + ly[k] * c + y


@jit
def out_of_bounds(cc: FloatArray, i: int, bounds: FloatArray, b: int) -> bool:
    """Whether rectangle ``cc[i] (4, 2)`` touches or leaves world ``b``'s bounds."""
    for k in range(4):
        if not (
            bounds[b, 0] < cc[i, k, 0] < bounds[b, 2] and bounds[b, 1] < cc[i, k, 1] < bounds[b, 3]
        ):
            return True
    return False


@jit
def rect_hits_piece(cc: FloatArray, i: int, pv: FloatArray, b: int, q: int, nv: int) -> bool:
    """Exact rectangle ``cc[i]`` vs convex CCW piece ``pv[b, q, :nv]`` (contact is a hit)."""
    for e in range(4):  # all piece vertices strictly outside a rectangle edge?
        e1 = (e + 1) % 4
        ex, ey = cc[i, e1, 0] - cc[i, e, 0], cc[i, e1, 1] - cc[i, e, 1]
        c = ey * cc[i, e, 0] - ex * cc[i, e, 1]
        separated = True
        for m in range(nv):
            if ex * pv[b, q, m, 1] + ey * (-pv[b, q, m, 0]) + c >= 0.0:
                separated = False
                break
        if separated:
            return False
    for m in range(nv):  # all rectangle corners strictly outside a piece edge?
        m1 = (m + 1) % nv
        vx, vy = pv[b, q, m1, 0] - pv[b, q, m, 0], pv[b, q, m1, 1] - pv[b, q, m, 1]
        c = vy * pv[b, q, m, 0] - vx * pv[b, q, m, 1]
        separated = True
        for k in range(4):
            if cc[i, k, 0] * (-vy) + cc[i, k, 1] * vx + c >= 0.0:
                separated = False
                break
        if separated:
            return False
    return True


@jit
def first_piece_hit(
    cc: FloatArray,
    i: int,
    pv: FloatArray,
    pn: NDArray[np.int64],
    pbox: FloatArray,
    nq: NDArray[np.int64],
    b: int,
) -> int:
    """Index of the first convex piece of world ``b`` that rectangle ``cc[i]`` touches (-1:
    none). Pieces are numbered polygon by polygon, so it belongs to the lowest-index hit
    polygon."""
    x0 = min_of(cc[i, 0, 0], cc[i, 1, 0], cc[i, 2, 0], cc[i, 3, 0])
    x1 = max_of(cc[i, 0, 0], cc[i, 1, 0], cc[i, 2, 0], cc[i, 3, 0])
    y0 = min_of(cc[i, 0, 1], cc[i, 1, 1], cc[i, 2, 1], cc[i, 3, 1])
    y1 = max_of(cc[i, 0, 1], cc[i, 1, 1], cc[i, 2, 1], cc[i, 3, 1])
    for q in range(nq[b]):
        if (
            x0 <= pbox[b, q, 2]
            and y0 <= pbox[b, q, 3]
            and x1 >= pbox[b, q, 0]
            and y1 >= pbox[b, q, 1]
            and rect_hits_piece(cc, i, pv, b, q, pn[b, q])
        ):
            return q
    return -1


@jit
def rect_hits_obstacles(
    cc: FloatArray,
    i: int,
    pv: FloatArray,
    pn: NDArray[np.int64],
    pbox: FloatArray,
    nq: NDArray[np.int64],
    b: int,
) -> bool:
    """Whether rectangle ``cc[i]`` touches any convex piece of world ``b``."""
    return first_piece_hit(cc, i, pv, pn, pbox, nq, b) >= 0


@jit
def rect_area2(cc: FloatArray, i: int) -> float:
    """Twice the signed area of rectangle ``cc[i]`` (positive: counter-clockwise)."""
    s = 0.0
    for k in range(4):
        k1 = (k + 1) % 4
        s += cc[i, k, 0] * cc[i, k1, 1] - cc[i, k1, 0] * cc[i, k, 1]
    return s


@jit
def obstacle_indices(
    cc: FloatArray,
    pv: FloatArray,
    pn: NDArray[np.int64],
    pbox: FloatArray,
    nq: NDArray[np.int64],
    owner: NDArray[np.int64],
    out: NDArray[np.int64],
) -> int:
    """``out[i]``: the lowest-index polygon (``owner`` of its pieces) rectangle ``cc[i]``
    touches in world 0, -1 if none. Returns the first rectangle that is not
    counter-clockwise with positive area (-1: all are)."""
    for i in range(cc.shape[0]):
        if not rect_area2(cc, i) > 0.0:
            return i
        q = first_piece_hit(cc, i, pv, pn, pbox, nq, 0)
        out[i] = -1 if q < 0 else owner[q]
    return -1


@jit
def rects_out_of_bounds(cc: FloatArray, bounds: FloatArray, out: NDArray[np.bool_]) -> None:
    """``out[i]``: rectangle ``cc[i]`` touches or leaves ``bounds[0]``."""
    for i in range(cc.shape[0]):
        out[i] = out_of_bounds(cc, i, bounds, 0)


@jit
def pairs_overlap(cc: FloatArray, out: NDArray[np.bool_]) -> None:
    """``out[t, i, j]``: rectangles ``cc[t, i]`` and ``cc[t, j]`` overlap (``i != j``)."""
    n = cc.shape[1]
    for t in range(cc.shape[0]):
        for i in range(n):
            out[t, i, i] = False
            for j in range(i + 1, n):
                out[t, i, j] = out[t, j, i] = rects_overlap(cc[t], i, j)


@jit
def point_in_ring(px: float, py: float, poly: FloatArray, m: int) -> bool:
    """Even-odd (crossing-number) rule for ring ``poly[:m]``; points exactly on the boundary
    may go either way."""
    inside = False
    for k in range(m):
        k1 = (k + 1) % m
        x0, y0, y1 = poly[k, 0], poly[k, 1], poly[k1, 1]
        ex, ey = poly[k1, 0] - x0, y1 - y0
        if (y0 > py) != (y1 > py) and (ex * (py - y0) - (px - x0) * ey) * ey > 0.0:
            inside = not inside
    return inside


@jit
def points_in_rings(
    pts: FloatArray, polys: FloatArray, poly_n: NDArray[np.int64], out: NDArray[np.bool_]
) -> None:
    """``out[i]``: point ``pts[i]`` lies inside any ring ``polys[k, :poly_n[k]]``."""
    for i in range(pts.shape[0]):
        out[i] = False
        for k in range(polys.shape[0]):
            if point_in_ring(pts[i, 0], pts[i, 1], polys[k], poly_n[k]):
                out[i] = True
                break


@jit
def footprints(poses: FloatArray, length: FloatArray, width: FloatArray, out: FloatArray) -> None:
    """Corners ``out (N, 4, 2)`` of footprints ``poses (N, 3)`` with per-car dimensions."""
    for j in range(poses.shape[0]):
        car_corners(poses[j, 0], poses[j, 1], poses[j, 2], length[j], width[j], out, j)


@jit
def rects_overlap(cc: FloatArray, i: int, j: int) -> bool:
    """Exact overlap of rectangles ``cc[i]`` and ``cc[j]`` by separating axes (contact
    overlaps)."""
    for r in (i, j):
        for e in range(2):
            ax, ay = cc[r, e + 1, 0] - cc[r, e, 0], cc[r, e + 1, 1] - cc[r, e, 1]
            lo_a = hi_a = cc[i, 0, 0] * ax + cc[i, 0, 1] * ay
            lo_b = hi_b = cc[j, 0, 0] * ax + cc[j, 0, 1] * ay
            for k in range(1, 4):
                pa = cc[i, k, 0] * ax + cc[i, k, 1] * ay
                pb = cc[j, k, 0] * ax + cc[j, k, 1] * ay
                lo_a, hi_a = min_of(lo_a, pa), max_of(hi_a, pa)
                lo_b, hi_b = min_of(lo_b, pb), max_of(hi_b, pb)
            if hi_a < lo_b or hi_b < lo_a:
                return False
    return True


@jit
def _segment_hits(
    ox: float,
    oy: float,
    r: float,
    ax: float,
    ay: float,
    bx: float,
    by: float,
    ex: float,
    ey: float,
    cos_b: FloatArray,
    sin_b: FloatArray,
    out: FloatArray,
) -> None:
    """Lidar update of ``out`` by one one-sided segment ``a -> b`` (edge ``e = b - a``).

    Only a front face (origin on the free, right side: ``tn < 0``) within range can be hit.
    Beam ``d`` lies in the wedge the segment subtends (from ``b`` counter-clockwise to
    ``a``) iff ``cross(b - o, d) >= 0`` and ``cross(d, a - o) >= 0``; a vertex shared by two
    edges gives exactly opposite values in the two tests, so no beam slips between them.
    The hit distance is ``tn / cross(d, e)``. The beam loop is branch-free (vectorised).
    """
    wax, way, wbx, wby = ax - ox, ay - oy, bx - ox, by - oy
    tn = wax * wby - way * wbx
    if not tn < 0.0:  # back face or edge-on: never the first hit
        return
    dx = max_of(min_of(ax, bx) - ox, 0.0, ox - max_of(ax, bx))
    dy = max_of(min_of(ay, by) - oy, 0.0, oy - max_of(ay, by))
    if dx * dx + dy * dy > r * r * (1.0 + 1e-9):  # out of range
        return
    for k in range(cos_b.shape[0]):
        c, s = cos_b[k], sin_b[k]
        u = wbx * s - wby * c
        w = c * way - s * wax
        dist = tn / min_of(c * ey - s * ex, -TINY)
        out[k] = min_of(out[k], dist if (u >= 0.0) & (w >= 0.0) else np.inf)


@jit
def scan(
    ox: float,
    oy: float,
    heading: float,
    r: float,
    seg: FloatArray,
    ns: int,
    cars: FloatArray,
    n_cars: int,
    cos_k: FloatArray,
    sin_k: FloatArray,
    out: FloatArray,
) -> None:
    """Lidar ``out (n_beams,)`` [m] from ``(ox, oy)`` against ``seg[:ns]`` and the
    footprints ``cars[:n_cars] (M, 4, 2)`` (as ``dsbp_env.geometry.lidar_scan``).

    Beam ``k`` points at ``heading + offset_k``; ``cos_k``, ``sin_k`` are the cos and sin
    of the offsets (``beam_angles``), rotated here by the heading (angle addition: the
    distances match the NumPy scan to about 1e-14 relative).
    """
    n_beams = cos_k.shape[0]
    ch, sh = math.cos(heading), math.sin(heading)
    cos_b = empty(n_beams, np.float64)
    sin_b = empty(n_beams, np.float64)
    for k in range(n_beams):
        cos_b[k] = ch * cos_k[k] - sh * sin_k[k]
        sin_b[k] = sh * cos_k[k] + ch * sin_k[k]
        out[k] = r
    for s in range(ns):
        _segment_hits(
            ox,
            oy,
            r,
            seg[s, 0],
            seg[s, 1],
            seg[s, 2],
            seg[s, 3],
            seg[s, 4],
            seg[s, 5],
            cos_b,
            sin_b,
            out,
        )
    for c in range(n_cars):
        for k in range(4):
            k1 = (k + 1) % 4
            ax, ay, bx, by = cars[c, k, 0], cars[c, k, 1], cars[c, k1, 0], cars[c, k1, 1]
            _segment_hits(ox, oy, r, ax, ay, bx, by, bx - ax, by - ay, cos_b, sin_b, out)


@jit
def scan_origins(
    o: FloatArray,
    h: FloatArray,
    r: float,
    seg: FloatArray,
    cars: FloatArray,
    own: NDArray[np.int64],
    cos_k: FloatArray,
    sin_k: FloatArray,
    out: FloatArray,
) -> None:
    """Lidar ``out[i] (n_beams,)`` of origin ``o[i]`` with heading ``h[i]`` (as :func:`scan`)
    against ``seg`` and every footprint of ``cars (M, 4, 2)`` except row ``own[i]``."""
    m = cars.shape[0]
    others = empty((max_of(m, 1), 4, 2), np.float64)
    for i in range(o.shape[0]):
        n_cars = 0
        for c in range(m):
            if c != own[i]:
                for k in range(4):
                    others[n_cars, k, 0], others[n_cars, k, 1] = cars[c, k, 0], cars[c, k, 1]
                n_cars += 1
        scan(o[i, 0], o[i, 1], h[i], r, seg, seg.shape[0], others, n_cars, cos_k, sin_k, out[i])
