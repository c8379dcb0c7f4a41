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
from dsbp_env.jit import jit

TWO_PI = 2.0 * math.pi
TINY = 1e-150


@jit
def car_corners(x: float, y: float, theta: float, length: float, width: float,
                out: FloatArray, j: int) -> None:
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
        if not (bounds[b, 0] < cc[i, k, 0] < bounds[b, 2]
                and bounds[b, 1] < cc[i, k, 1] < bounds[b, 3]):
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
def rect_hits_obstacles(cc: FloatArray, i: int, pv: FloatArray, pn: NDArray[np.int64],
                        pbox: FloatArray, nq: NDArray[np.int64], b: int) -> bool:
    """Whether rectangle ``cc[i]`` touches any convex piece of world ``b``."""
    x0 = min(cc[i, 0, 0], cc[i, 1, 0], cc[i, 2, 0], cc[i, 3, 0])
    x1 = max(cc[i, 0, 0], cc[i, 1, 0], cc[i, 2, 0], cc[i, 3, 0])
    y0 = min(cc[i, 0, 1], cc[i, 1, 1], cc[i, 2, 1], cc[i, 3, 1])
    y1 = max(cc[i, 0, 1], cc[i, 1, 1], cc[i, 2, 1], cc[i, 3, 1])
    for q in range(nq[b]):
        if (x0 <= pbox[b, q, 2] and y0 <= pbox[b, q, 3] and x1 >= pbox[b, q, 0]
                and y1 >= pbox[b, q, 1] and rect_hits_piece(cc, i, pv, b, q, pn[b, q])):
            return True
    return False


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
                lo_a, hi_a = min(lo_a, pa), max(hi_a, pa)
                lo_b, hi_b = min(lo_b, pb), max(hi_b, pb)
            if hi_a < lo_b or hi_b < lo_a:
                return False
    return True


@jit
def _segment_hits(ox: float, oy: float, r: float, ax: float, ay: float, bx: float, by: float,
                  ex: float, ey: float, cos_b: FloatArray, sin_b: FloatArray, out: FloatArray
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
    dx = max(min(ax, bx) - ox, 0.0, ox - max(ax, bx))
    dy = max(min(ay, by) - oy, 0.0, oy - max(ay, by))
    if dx * dx + dy * dy > r * r * (1.0 + 1e-9):  # out of range
        return
    for k in range(cos_b.shape[0]):
        c, s = cos_b[k], sin_b[k]
        u = wbx * s - wby * c
        w = c * way - s * wax
        dist = tn / min(c * ey - s * ex, -TINY)
        out[k] = min(out[k], dist if (u >= 0.0) & (w >= 0.0) else np.inf)


@jit
def scan(ox: float, oy: float, heading: float, r: float, seg: FloatArray, ns: int,
         cars: FloatArray, n_cars: int, cos_k: FloatArray, sin_k: FloatArray, out: FloatArray
         ) -> None:
    """Lidar ``out (n_beams,)`` [m] from ``(ox, oy)`` against ``seg[:ns]`` and the
    footprints ``cars[:n_cars] (M, 4, 2)`` (as ``dsbp_env.geometry.lidar_scan``).

    Beam ``k`` points at ``heading + offset_k``; ``cos_k``, ``sin_k`` are the cos and sin
    of the offsets (``beam_angles``), rotated here by the heading (angle addition: the
    distances match the NumPy scan to about 1e-14 relative).
    """
    n_beams = cos_k.shape[0]
    ch, sh = math.cos(heading), math.sin(heading)
    cos_b = np.empty(n_beams)
    sin_b = np.empty(n_beams)
    for k in range(n_beams):
        cos_b[k] = ch * cos_k[k] - sh * sin_k[k]
        sin_b[k] = sh * cos_k[k] + ch * sin_k[k]
        out[k] = r
    for s in range(ns):
        _segment_hits(ox, oy, r, seg[s, 0], seg[s, 1], seg[s, 2], seg[s, 3], seg[s, 4],
                      seg[s, 5], cos_b, sin_b, out)
    for c in range(n_cars):
        for k in range(4):
            k1 = (k + 1) % 4
            ax, ay, bx, by = cars[c, k, 0], cars[c, k, 1], cars[c, k1, 0], cars[c, k1, 1]
            _segment_hits(ox, oy, r, ax, ay, bx, by, bx - ax, by - ay, cos_b, sin_b, out)
