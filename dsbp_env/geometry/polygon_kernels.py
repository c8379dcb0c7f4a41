"""Compiled (numba) construction of obstacle tables: polygon checks and convex partition.

One call of :func:`build_tables` turns a scenario's padded obstacle table into everything the
collision checks, the lidar and the tunnelling rule need, so that a new map per reset costs
well under a millisecond (``benchmarks/procedural_maps.py``). Polygons are ``(P, V, 2)`` with
vertex counts ``(P,)``; every output table is padded too.

Per polygon (:func:`prepare_polygon`): consecutive repeated vertices are dropped (the closing
vertex included), then it needs at least 3 vertices, finite coordinates and a non-zero area
relative to its size squared (``|area| > 1e-12 size^2``), and it is put in counter-clockwise
order (reversed if clockwise). :func:`simple_certified` then proves that no two edges touch
or cross unless they are adjacent (and that adjacent edges do not fold back onto each
other) with a relative margin; a polygon it cannot certify is handed back to the caller, which
asks GEOS (``dsbp_env.geometry.segments.check_simple``) for the verdict and its reason.

Convex partition (:func:`convex_partition`): a convex polygon is one piece; otherwise ear
clipping (the first ear in vertex order, straight angles dropped) and then Hertel-Mehlhorn
merging (greedily across diagonals, in piece and edge order, while the union stays convex:
at most four times the minimum number of pieces).
"""

from __future__ import annotations

import math

import numpy as np

from dsbp_env.jit import empty, jit, max_of, min_of

# prepare_polygon's codes
POLY_OK, POLY_FEW_VERTICES, POLY_NOT_FINITE, POLY_ZERO_AREA, POLY_NOT_TRIANGULATED = range(5)


@jit
def _cross(ax: float, ay: float, bx: float, by: float, cx: float, cy: float) -> float:
    """z of (b - a) x (c - a)."""
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


@jit
def signed_area2(p: np.ndarray, m: int) -> float:
    """Twice the signed area of ring ``p[:m]`` (positive: counter-clockwise)."""
    s = 0.0
    for k in range(m):
        k1 = (k + 1) % m
        s += p[k, 0] * p[k1, 1] - p[k1, 0] * p[k, 1]
    return s


@jit
def _has_area(p: np.ndarray, m: int) -> bool:
    """``|area| > 1e-12 size^2`` (size: the largest coordinate offset from the mean)."""
    mx, my = 0.0, 0.0
    for k in range(m):
        mx += p[k, 0]
        my += p[k, 1]
    mx /= m
    my /= m
    scale = 0.0
    for k in range(m):
        scale = max_of(scale, abs(p[k, 0] - mx), abs(p[k, 1] - my))
    return abs(0.5 * signed_area2(p, m)) > 1e-12 * max_of(scale * scale, 1e-300)


@jit
def prepare_polygon(src: np.ndarray, n: int, out: np.ndarray) -> tuple[int, int]:
    """Checked counter-clockwise copy of ``src[:n]`` into ``out``: ``(vertices, code)``."""
    m = 0
    for k in range(n):
        kp = (k - 1) % n
        if n > 1 and src[k, 0] == src[kp, 0] and src[k, 1] == src[kp, 1]:
            continue
        out[m, 0] = src[k, 0]
        out[m, 1] = src[k, 1]
        m += 1
    if m < 3:
        return m, POLY_FEW_VERTICES
    for k in range(m):
        if not (math.isfinite(out[k, 0]) and math.isfinite(out[k, 1])):
            return m, POLY_NOT_FINITE
    if not _has_area(out, m):
        return m, POLY_ZERO_AREA
    if not signed_area2(out, m) > 0.0:
        for k in range(m // 2):
            for d in range(2):
                out[k, d], out[m - 1 - k, d] = out[m - 1 - k, d], out[k, d]
    return m, POLY_OK


@jit
def _edges_apart(p: np.ndarray, i: int, j: int, m: int, eps: float) -> bool:
    """Whether edges ``i`` and ``j`` (non-adjacent) are certainly disjoint."""
    i1, j1 = (i + 1) % m, (j + 1) % m
    ax, ay, bx, by = p[i, 0], p[i, 1], p[i1, 0], p[i1, 1]
    cx, cy, dx, dy = p[j, 0], p[j, 1], p[j1, 0], p[j1, 1]
    if (
        max_of(ax, bx) < min_of(cx, dx)
        or max_of(cx, dx) < min_of(ax, bx)
        or max_of(ay, by) < min_of(cy, dy)
        or max_of(cy, dy) < min_of(ay, by)
    ):
        return True
    d1, d2 = _cross(ax, ay, bx, by, cx, cy), _cross(ax, ay, bx, by, dx, dy)
    if (d1 > eps and d2 > eps) or (d1 < -eps and d2 < -eps):
        return True
    d3, d4 = _cross(cx, cy, dx, dy, ax, ay), _cross(cx, cy, dx, dy, bx, by)
    return (d3 > eps and d4 > eps) or (d3 < -eps and d4 < -eps)


@jit
def simple_certified(p: np.ndarray, m: int) -> bool:
    """Whether ring ``p[:m]`` is certainly simple (see the module doc; False: undecided)."""
    if m < 4:
        return True
    size = 0.0
    for k in range(m):
        size = max_of(size, abs(p[k, 0] - p[0, 0]), abs(p[k, 1] - p[0, 1]))
    eps = 1e-9 * size * size  # cross products are O(size^2): a relative margin
    for k in range(m):  # adjacent edges a->b->c must not fold back (collinear, reversed)
        a, c = (k - 1) % m, (k + 1) % m
        ux, uy = p[k, 0] - p[a, 0], p[k, 1] - p[a, 1]
        vx, vy = p[c, 0] - p[k, 0], p[c, 1] - p[k, 1]
        if abs(ux * vy - uy * vx) <= eps and ux * vx + uy * vy <= 0.0:
            return False
    for i in range(m):
        for j in range(i + 2, m):
            if i == 0 and j == m - 1:
                continue  # adjacent through the closing edge
            if not _edges_apart(p, i, j, m, eps):
                return False
    return True


@jit
def _tri_contains(p: np.ndarray, j: int, a: int, b: int, c: int) -> bool:
    """Closed point-in-triangle test of vertex ``j`` for the CCW triangle ``a, b, c``."""
    px, py = p[j, 0], p[j, 1]
    return (
        _cross(p[a, 0], p[a, 1], p[b, 0], p[b, 1], px, py) >= 0.0
        and _cross(p[b, 0], p[b, 1], p[c, 0], p[c, 1], px, py) >= 0.0
        and _cross(p[c, 0], p[c, 1], p[a, 0], p[a, 1], px, py) >= 0.0
    )


@jit
def _same_point(p: np.ndarray, j: int, k: int) -> bool:
    return p[j, 0] == p[k, 0] and p[j, 1] == p[k, 1]


@jit
def _is_ear(p: np.ndarray, idx: np.ndarray, n: int, i0: int, i1: int, i2: int) -> bool:
    """No remaining vertex (other than the corners, or equal to ``i0`` / ``i2``) lies in the
    closed triangle ``i0, i1, i2``."""
    for t in range(n):
        j = idx[t]
        if j == i0 or j == i1 or j == i2 or _same_point(p, j, i0) or _same_point(p, j, i2):
            continue
        if _tri_contains(p, j, i0, i1, i2):
            return False
    return True


@jit
def _clip_one(p: np.ndarray, idx: np.ndarray, n: int, tris: np.ndarray, nt: int) -> int:
    """Remove one vertex of ``idx[:n]`` (a straight angle, or an ear appended to ``tris``);
    returns the new triangle count, -1 if no vertex can go (not a simple polygon)."""
    for k in range(n):
        i0, i1, i2 = idx[(k - 1) % n], idx[k], idx[(k + 1) % n]
        turn = _cross(p[i0, 0], p[i0, 1], p[i1, 0], p[i1, 1], p[i2, 0], p[i2, 1])
        if turn < 0.0 or (turn > 0.0 and not _is_ear(p, idx, n, i0, i1, i2)):
            continue
        if turn > 0.0:
            tris[nt, 0], tris[nt, 1], tris[nt, 2] = i0, i1, i2
            nt += 1
        for t in range(k, n - 1):
            idx[t] = idx[t + 1]
        return nt
    return -1


@jit
def _ear_clip(p: np.ndarray, m: int, tris: np.ndarray) -> int:
    """Counter-clockwise triangles (vertex indices) of the simple CCW ring ``p[:m]``; their
    number, -1 if the ring could not be triangulated."""
    idx = empty(m, np.int64)
    for k in range(m):
        idx[k] = k
    n, nt = m, 0
    while n > 3:
        nt = _clip_one(p, idx, n, tris, nt)
        if nt < 0:
            return -1
        n -= 1
    if (
        _cross(p[idx[0], 0], p[idx[0], 1], p[idx[1], 0], p[idx[1], 1], p[idx[2], 0], p[idx[2], 1])
        > 0.0
    ):
        tris[nt, 0], tris[nt, 1], tris[nt, 2] = idx[0], idx[1], idx[2]
        nt += 1
    return nt


@jit
def ring_convex(p: np.ndarray, m: int) -> bool:
    """Whether the counter-clockwise ring ``p[:m]`` is convex (straight angles allowed)."""
    for k in range(m):
        a, c = (k - 1) % m, (k + 1) % m
        if _cross(p[a, 0], p[a, 1], p[k, 0], p[k, 1], p[c, 0], p[c, 1]) < 0.0:
            return False
    return True


@jit
def _ring_convex(p: np.ndarray, ring: np.ndarray, n: int) -> bool:
    """Whether the CCW ring of vertex indices ``ring[:n]`` is convex (straight angles
    allowed)."""
    for k in range(n):
        a, b, c = ring[(k - 1) % n], ring[k], ring[(k + 1) % n]
        if _cross(p[a, 0], p[a, 1], p[b, 0], p[b, 1], p[c, 0], p[c, 1]) < 0.0:
            return False
    return True


@jit
def _merged(
    pieces: np.ndarray, counts: np.ndarray, pa: int, ka: int, pb: int, out: np.ndarray
) -> int:
    """Union of pieces ``pa`` (edge ``u -> v`` at position ``ka``) and ``pb`` (edge
    ``v -> u``) into ``out``: ``pa`` from ``v`` around to ``u``, then ``pb``'s vertices
    strictly between ``u`` and ``v``. Returns its vertex count."""
    na, nb = counts[pa], counts[pb]
    u = pieces[pa, ka]
    n = 0
    for t in range(na):  # v ... u
        out[n] = pieces[pa, (ka + 1 + t) % na]
        n += 1
    ib = 0
    while pieces[pb, ib] != u:
        ib += 1
    for t in range(1, nb - 1):  # after u, up to (not including) v
        out[n] = pieces[pb, (ib + t) % nb]
        n += 1
    return n


@jit
def _owner_of_edge(
    pieces: np.ndarray, counts: np.ndarray, order: np.ndarray, n_pieces: int, u: int, v: int
) -> int:
    """Position in ``order`` of the piece holding the directed edge ``u -> v`` (-1: none)."""
    for s in range(n_pieces):
        q = order[s]
        c = counts[q]
        for k in range(c):
            if pieces[q, k] == u and pieces[q, (k + 1) % c] == v:
                return s
    return -1


@jit
def _merge_once(
    p: np.ndarray,
    pieces: np.ndarray,
    counts: np.ndarray,
    order: np.ndarray,
    n_pieces: int,
    cand: np.ndarray,
) -> bool:
    """Merge the first pair of pieces (in piece and edge order) whose union is convex."""
    for sa in range(n_pieces):
        pa = order[sa]
        for ka in range(counts[pa]):
            u, v = pieces[pa, ka], pieces[pa, (ka + 1) % counts[pa]]
            sb = _owner_of_edge(pieces, counts, order, n_pieces, v, u)
            if sb < 0 or sb == sa:
                continue
            n = _merged(pieces, counts, pa, ka, order[sb], cand)
            if _ring_convex(p, cand, n):
                for t in range(n):
                    pieces[pa, t] = cand[t]
                counts[pa] = n
                for s in range(sb, n_pieces - 1):
                    order[s] = order[s + 1]
                return True
    return False


@jit
def convex_partition(p: np.ndarray, m: int, out: np.ndarray, out_n: np.ndarray, q0: int) -> int:
    """Convex CCW pieces of the simple CCW polygon ``p[:m]``: piece ``k`` has the vertices
    ``out[q0 + k, :out_n[q0 + k]]`` (room for ``max(m - 2, 1)`` pieces of ``m`` vertices
    needed). Returns the number of pieces, -1 if the polygon could not be triangulated (not
    simple). Loops only (no slice assignments: they cost numba seconds of compile time)."""
    if ring_convex(p, m):
        for k in range(m):
            out[q0, k, 0], out[q0, k, 1] = p[k, 0], p[k, 1]
        out_n[q0] = m
        return 1
    tris = empty((max_of(m - 2, 1), 3), np.int64)
    nt = _ear_clip(p, m, tris)
    if nt < 0:
        return -1
    pieces = empty((nt, m), np.int64)
    counts = empty(nt, np.int64)
    order = empty(nt, np.int64)
    for t in range(nt):
        pieces[t, 0], pieces[t, 1], pieces[t, 2] = tris[t, 0], tris[t, 1], tris[t, 2]
        counts[t] = 3
        order[t] = t
    cand = empty(m, np.int64)
    n_pieces = nt
    while _merge_once(p, pieces, counts, order, n_pieces, cand):
        n_pieces -= 1
    for s in range(n_pieces):
        q = order[s]
        for k in range(counts[q]):
            v = pieces[q, k]
            out[q0 + s, k, 0], out[q0 + s, k, 1] = p[v, 0], p[v, 1]
        out_n[q0 + s] = counts[q]
    return n_pieces


@jit
def caliper_width(pv: np.ndarray, n: int) -> float:
    """Minimum width of the convex polygon ``pv[:n]``: min over edges of the farthest vertex
    from the edge's line."""
    best = np.inf
    for e in range(n):
        e1 = (e + 1) % n
        nx, ny = -(pv[e1, 1] - pv[e, 1]), pv[e1, 0] - pv[e, 0]
        norm = max_of(math.sqrt(nx * nx + ny * ny), 1e-300)
        nx, ny = nx / norm, ny / norm
        lo, hi = np.inf, -np.inf
        for k in range(n):
            d = pv[k, 0] * nx + pv[k, 1] * ny
            lo, hi = min_of(lo, d), max_of(hi, d)
        best = min_of(best, hi - lo)
    return best


@jit
def prepare_polygons(
    raw: np.ndarray, raw_n: np.ndarray, polys: np.ndarray, poly_n: np.ndarray, codes: np.ndarray
) -> int:
    """:func:`prepare_polygon` and :func:`simple_certified` for every polygon; ``codes``
    gets each one's code (``POLY_NOT_TRIANGULATED`` where simplicity is undecided). Returns
    the index of the first polygon that is not ``POLY_OK`` (-1: all are)."""
    first = -1
    for i in range(raw.shape[0]):
        m, code = prepare_polygon(raw[i], raw_n[i], polys[i])
        poly_n[i] = m
        if code == POLY_OK and not simple_certified(polys[i], m):
            code = POLY_NOT_TRIANGULATED
        codes[i] = code
        if code != POLY_OK and first < 0:
            first = i
    return first


@jit
def partition_polygons(
    polys: np.ndarray,
    poly_n: np.ndarray,
    pv: np.ndarray,
    pn: np.ndarray,
    owner: np.ndarray,
    pbox: np.ndarray,
    width: np.ndarray,
) -> int:
    """Convex pieces of every polygon, polygon by polygon, into ``pv (Q, W, 2)``, ``pn``,
    ``owner`` (polygon index), ``pbox`` ``(x_min, y_min, x_max, y_max)`` and ``width``
    (caliper width). ``Q`` must be at least ``sum(max(n - 2, 1))``. Returns the number of
    pieces, or ``-1 - i`` if polygon ``i`` could not be triangulated."""
    q = 0
    for i in range(polys.shape[0]):
        k = convex_partition(polys[i], poly_n[i], pv, pn, q)
        if k < 0:
            return -1 - i
        for s in range(q, q + k):
            owner[s] = i
            x0 = x1 = pv[s, 0, 0]
            y0 = y1 = pv[s, 0, 1]
            for t in range(1, pn[s]):
                x0, x1 = min_of(x0, pv[s, t, 0]), max_of(x1, pv[s, t, 0])
                y0, y1 = min_of(y0, pv[s, t, 1]), max_of(y1, pv[s, t, 1])
            pbox[s, 0], pbox[s, 1], pbox[s, 2], pbox[s, 3] = x0, y0, x1, y1
            width[s] = caliper_width(pv[s], pn[s])
            for t in range(pn[s], pv.shape[1]):  # padding repeats vertex 0
                pv[s, t, 0], pv[s, t, 1] = pv[s, 0, 0], pv[s, 0, 1]
        q += k
    return q


@jit
def edge_tables(
    polys: np.ndarray,
    poly_n: np.ndarray,
    bounds: np.ndarray,
    aabbs: np.ndarray,
    seg: np.ndarray,
    seg_owner: np.ndarray,
    lidar: np.ndarray,
) -> None:
    """Polygon boxes ``aabbs (P, 4)`` and the static segments: every polygon edge
    (counter-clockwise, polygon by polygon), then the 4 boundary edges (clockwise from
    ``(x_min, y_min)``), as ``seg (S, 2, 2)``, their polygon ``seg_owner (S,)`` (-1: bounds)
    and the lidar rows ``lidar (S, 6)`` ``(ax, ay, bx, by, bx - ax, by - ay)``."""
    s = 0
    for i in range(polys.shape[0]):
        m = poly_n[i]
        aabbs[i, 0], aabbs[i, 1] = polys[i, 0, 0], polys[i, 0, 1]
        aabbs[i, 2], aabbs[i, 3] = polys[i, 0, 0], polys[i, 0, 1]
        for k in range(m):
            k1 = (k + 1) % m
            aabbs[i, 0], aabbs[i, 1] = (
                min_of(aabbs[i, 0], polys[i, k, 0]),
                min_of(aabbs[i, 1], polys[i, k, 1]),
            )
            aabbs[i, 2], aabbs[i, 3] = (
                max_of(aabbs[i, 2], polys[i, k, 0]),
                max_of(aabbs[i, 3], polys[i, k, 1]),
            )
            seg[s, 0, 0], seg[s, 0, 1] = polys[i, k, 0], polys[i, k, 1]
            seg[s, 1, 0], seg[s, 1, 1] = polys[i, k1, 0], polys[i, k1, 1]
            seg_owner[s] = i
            s += 1
    x0, y0, x1, y1 = bounds[0], bounds[1], bounds[2], bounds[3]
    box_x = (x0, x0, x1, x1)
    box_y = (y0, y1, y1, y0)
    for k in range(4):
        k1 = (k + 1) % 4
        seg[s, 0, 0], seg[s, 0, 1] = box_x[k], box_y[k]
        seg[s, 1, 0], seg[s, 1, 1] = box_x[k1], box_y[k1]
        seg_owner[s] = -1
        s += 1
    for t in range(s):
        lidar[t, 0], lidar[t, 1] = seg[t, 0, 0], seg[t, 0, 1]
        lidar[t, 2], lidar[t, 3] = seg[t, 1, 0], seg[t, 1, 1]
        lidar[t, 4], lidar[t, 5] = seg[t, 1, 0] - seg[t, 0, 0], seg[t, 1, 1] - seg[t, 0, 1]
