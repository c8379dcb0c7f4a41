"""Compiled (numba) geometry for the procedural generator: polygon drawing and exact checks.

All predicates are exact for the polygons they are given (float64, closed sets: touching
counts as intersecting). Polygons are ``(M, 2)`` vertex arrays with a vertex count ``m`` (the
arrays are padded to ``MAX_VERTICES`` rows).

:func:`next_obstacle` scans a block of random candidate parameters (drawn by the caller with
NumPy from the generator's one ``np.random.Generator``) and returns the first candidate that
passes every check, so a map needs one compiled call per obstacle instead of one shapely
round trip per rejected candidate.
"""

from __future__ import annotations

import math

import numpy as np

from dsbp_env.jit import empty, jit, max_of, min_of

MAX_VERTICES = 9  # candidates have 5..9 vertices
MIN_VERTICES = 5


@jit
def _cross(ox: float, oy: float, ax: float, ay: float, bx: float, by: float) -> float:
    return (ax - ox) * (by - oy) - (ay - oy) * (bx - ox)


@jit
def point_segment_distance(
    px: float, py: float, ax: float, ay: float, bx: float, by: float
) -> float:
    """Euclidean distance from point p to the closed segment ab [m]."""
    dx, dy = bx - ax, by - ay
    den = dx * dx + dy * dy
    t = 0.0 if den == 0.0 else ((px - ax) * dx + (py - ay) * dy) / den
    t = min_of(1.0, max_of(0.0, t))
    ex, ey = ax + t * dx - px, ay + t * dy - py
    return math.sqrt(ex * ex + ey * ey)


@jit
def segment_distance(
    ax: float, ay: float, bx: float, by: float, cx: float, cy: float, dx: float, dy: float
) -> float:
    """Distance between the closed segments ab and cd (0 if they cross or touch) [m]."""
    d1 = _cross(cx, cy, dx, dy, ax, ay)
    d2 = _cross(cx, cy, dx, dy, bx, by)
    d3 = _cross(ax, ay, bx, by, cx, cy)
    d4 = _cross(ax, ay, bx, by, dx, dy)
    if ((d1 > 0.0 and d2 < 0.0) or (d1 < 0.0 and d2 > 0.0)) and (
        (d3 > 0.0 and d4 < 0.0) or (d3 < 0.0 and d4 > 0.0)
    ):
        return 0.0
    return min_of(
        min_of(
            point_segment_distance(ax, ay, cx, cy, dx, dy),
            point_segment_distance(bx, by, cx, cy, dx, dy),
        ),
        min_of(
            point_segment_distance(cx, cy, ax, ay, bx, by),
            point_segment_distance(dx, dy, ax, ay, bx, by),
        ),
    )


@jit
def point_in_polygon(px: float, py: float, poly: np.ndarray, m: int) -> bool:
    """Even-odd rule (points on the boundary may go either way; callers also check edges)."""
    inside = False
    j = m - 1
    for i in range(m):
        xi, yi = poly[i, 0], poly[i, 1]
        xj, yj = poly[j, 0], poly[j, 1]
        if (yi > py) != (yj > py) and px < (xj - xi) * (py - yi) / (yj - yi) + xi:
            inside = not inside
        j = i
    return inside


@jit
def point_polygon_distance(px: float, py: float, poly: np.ndarray, m: int) -> float:
    """Distance from a point to a closed polygon (0 inside) [m]."""
    if point_in_polygon(px, py, poly, m):
        return 0.0
    best = math.inf
    for i in range(m):
        j = (i + 1) % m
        best = min_of(
            best, point_segment_distance(px, py, poly[i, 0], poly[i, 1], poly[j, 0], poly[j, 1])
        )
    return best


@jit
def polygons_closer(p: np.ndarray, m: int, q: np.ndarray, k: int, gap: float) -> bool:
    """Whether two closed simple polygons are less than ``gap`` [m] apart (True if they
    intersect or nest). Edge pairs whose bounding boxes are ``gap`` or more apart are skipped
    (they are at least that far apart)."""
    for i in range(m):
        i2 = (i + 1) % m
        ax, ay, bx, by = p[i, 0], p[i, 1], p[i2, 0], p[i2, 1]
        for j in range(k):
            j2 = (j + 1) % k
            cx, cy, dx, dy = q[j, 0], q[j, 1], q[j2, 0], q[j2, 1]
            if (
                min_of(cx, dx) - max_of(ax, bx) >= gap
                or min_of(ax, bx) - max_of(cx, dx) >= gap
                or min_of(cy, dy) - max_of(ay, by) >= gap
                or min_of(ay, by) - max_of(cy, dy) >= gap
            ):
                continue
            if segment_distance(ax, ay, bx, by, cx, cy, dx, dy) < gap:
                return True
    return point_in_polygon(p[0, 0], p[0, 1], q, k) or point_in_polygon(q[0, 0], q[0, 1], p, m)


@jit
def convex_hull(pts: np.ndarray, m: int, out: np.ndarray) -> int:
    """Counter-clockwise convex hull of ``pts[:m]`` (m <= MAX_VERTICES) into ``out``; returns
    its vertex count. Andrew's monotone chain; collinear points are dropped."""
    order = empty(MAX_VERTICES, np.int64)
    for i in range(m):  # insertion sort by (x, y)
        j = i
        while j > 0 and (
            pts[order[j - 1], 0] > pts[i, 0]
            or (pts[order[j - 1], 0] == pts[i, 0] and pts[order[j - 1], 1] > pts[i, 1])
        ):
            order[j] = order[j - 1]
            j -= 1
        order[j] = i
    work = empty((2 * MAX_VERTICES, 2), np.float64)
    n, lower = 0, 2
    for idx in range(2 * m - 1):  # lower chain, then upper chain back to the first point
        o = order[idx] if idx < m else order[2 * m - 2 - idx]
        x, y = pts[o, 0], pts[o, 1]
        floor = 2 if idx < m else lower
        while (
            n >= floor
            and _cross(work[n - 2, 0], work[n - 2, 1], work[n - 1, 0], work[n - 1, 1], x, y) <= 0.0
        ):
            n -= 1
        work[n, 0], work[n, 1] = x, y
        n += 1
        if idx == m - 1:
            lower = n + 1
    n -= 1  # the last point repeats the first
    _copy_rows(work, out, n)
    return n


@jit
def _copy_rows(src: np.ndarray, dst: np.ndarray, n: int) -> None:
    """``dst[:n] = src[:n]`` for (M, 2) arrays, as a loop (a slice assignment costs numba
    seconds of compile time)."""
    for i in range(n):
        dst[i, 0], dst[i, 1] = src[i, 0], src[i, 1]


@jit
def draw_polygon(
    cx: float,
    cy: float,
    radius: float,
    n: int,
    jitter: np.ndarray,
    rotation: float,
    unit: np.ndarray,
    convex: bool,
    out: np.ndarray,
    scratch: np.ndarray,
) -> int:
    """A convex or star-shaped polygon of size ``radius`` around (cx, cy), vertices rounded
    to 1 mm; returns its vertex count (``out`` holds the vertices, counter-clockwise).

    Angles are evenly spread (``2πi/n``) with a jitter of ``jitter[i] · π/n`` (|jitter| <= 0.3)
    plus ``rotation``. Convex: radii ``radius · (0.75 + 0.25 u)`` and the convex hull of the
    points. Star-shaped (non-convex): alternating outer ``radius · (0.8 + 0.2 u)`` and inner
    ``radius · (0.35 + 0.25 u)`` radii; strictly increasing angles make it simple.
    """
    for i in range(n):
        a = 2.0 * math.pi * i / n + jitter[i] * (math.pi / n) + rotation
        if convex:
            r = radius * (0.75 + 0.25 * unit[i])
        elif i % 2 == 0:
            r = radius * (0.8 + 0.2 * unit[i])
        else:
            r = radius * (0.35 + 0.25 * unit[i])
        scratch[i, 0] = round((cx + r * math.cos(a)) * 1000.0) / 1000.0  # half to even
        scratch[i, 1] = round((cy + r * math.sin(a)) * 1000.0) / 1000.0
    if convex:
        return convex_hull(scratch, n, out)
    _copy_rows(scratch, out, n)
    return n


@jit
def _clear_of_discs(
    poly: np.ndarray,
    m: int,
    hull: np.ndarray,
    h: int,
    cx: float,
    cy: float,
    rad: float,
    discs: np.ndarray,
    hull_clearance: float,
) -> bool:
    """Every closed disc (x, y, r) misses the polygon (distance > r), and its centre is farther
    than ``hull_clearance`` from the polygon's convex hull (skipped if negative). The polygon
    lies within ``rad`` of (cx, cy), which skips the exact test for far discs."""
    for d in range(discs.shape[0]):
        x, y, r = discs[d, 0], discs[d, 1], discs[d, 2]
        far = math.hypot(x - cx, y - cy) - rad
        if far > r and far > hull_clearance:
            continue
        if point_polygon_distance(x, y, poly, m) <= r:
            return False
        if hull_clearance >= 0.0 and point_polygon_distance(x, y, hull, h) <= hull_clearance:
            return False
    return True


@jit
def _clear_of_obstacles(
    poly: np.ndarray,
    m: int,
    hull: np.ndarray,
    h: int,
    cx: float,
    cy: float,
    rad: float,
    placed: np.ndarray,
    placed_n: np.ndarray,
    hulls: np.ndarray,
    hulls_n: np.ndarray,
    circles: np.ndarray,
    n_placed: int,
    min_gap: float,
    hull_gap: float,
) -> bool:
    """At least ``min_gap`` to every placed obstacle, and hulls at least ``hull_gap`` apart
    (skipped if negative). Bounding circles skip the exact test for far obstacles."""
    for j in range(n_placed):
        dc = math.hypot(cx - circles[j, 0], cy - circles[j, 1]) - rad - circles[j, 2]
        if dc >= min_gap and dc >= hull_gap:
            continue
        if polygons_closer(poly, m, placed[j], placed_n[j], min_gap):
            return False
        if hull_gap >= 0.0 and polygons_closer(hull, h, hulls[j], hulls_n[j], hull_gap):
            return False
    return True


@jit
def next_obstacle(
    centres: np.ndarray,
    sizes: np.ndarray,
    counts: np.ndarray,
    jitters: np.ndarray,
    rotations: np.ndarray,
    units: np.ndarray,
    convex: np.ndarray,
    start: int,
    attempt: int,
    max_tries: int,
    inner: np.ndarray,
    discs: np.ndarray,
    hull_clearance: float,
    placed: np.ndarray,
    placed_n: np.ndarray,
    hulls: np.ndarray,
    hulls_n: np.ndarray,
    circles: np.ndarray,
    n_placed: int,
    min_gap: float,
    hull_gap: float,
    out: np.ndarray,
    out_hull: np.ndarray,
    out_info: np.ndarray,
) -> tuple[int, int]:
    """Scan candidates ``start, start + 1, ...`` of a block for the next obstacle.

    Candidate ``c`` has the base centre ``centres[c]`` and size ``sizes[c]``, shrunk with the
    attempt number ``a`` (``max(0.25, 1 - 1.5 a / max_tries)``). It is accepted if its
    vertices lie in the box ``inner`` = (x0, y0, x1, y1), it is clear of ``discs`` and of the
    placed obstacles (see the two helpers). Returns ``(c, attempt)`` of the accepted candidate
    (its polygon in ``out``/``out_hull``, ``out_info`` = (m, h, cx, cy, circumradius)),
    ``(len, attempt)`` when the block ran out, or ``(-1, attempt)`` after ``max_tries``
    attempts.
    """
    scratch = empty((MAX_VERTICES, 2), np.float64)
    for c in range(start, sizes.shape[0]):
        if attempt >= max_tries:
            return -1, attempt
        shrink = max_of(0.25, 1.0 - 1.5 * attempt / max_tries)
        attempt += 1
        cx, cy = centres[c, 0], centres[c, 1]
        n = counts[c]
        m = draw_polygon(
            cx,
            cy,
            shrink * sizes[c],
            n,
            jitters[c],
            rotations[c],
            units[c],
            convex[c],
            out,
            scratch,
        )
        ok = True
        rad = 0.0
        for i in range(m):
            x, y = out[i, 0], out[i, 1]
            rad = max_of(rad, math.hypot(x - cx, y - cy))
            if x < inner[0] or x > inner[2] or y < inner[1] or y > inner[3]:
                ok = False
        if not ok:
            continue
        h = m if convex[c] else convex_hull(out, m, out_hull)
        if convex[c]:
            _copy_rows(out, out_hull, m)
        if not _clear_of_discs(out, m, out_hull, h, cx, cy, rad, discs, hull_clearance):
            continue
        if not _clear_of_obstacles(
            out,
            m,
            out_hull,
            h,
            cx,
            cy,
            rad,
            placed,
            placed_n,
            hulls,
            hulls_n,
            circles,
            n_placed,
            min_gap,
            hull_gap,
        ):
            continue
        out_info[0], out_info[1], out_info[2], out_info[3], out_info[4] = m, h, cx, cy, rad
        return c, attempt
    return sizes.shape[0], attempt


@jit
def place_obstacles(
    centres: np.ndarray,
    sizes: np.ndarray,
    counts: np.ndarray,
    jitters: np.ndarray,
    rotations: np.ndarray,
    units: np.ndarray,
    convex: np.ndarray,
    start: int,
    attempt: int,
    max_tries: int,
    inner: np.ndarray,
    discs: np.ndarray,
    hull_clearance: float,
    placed: np.ndarray,
    placed_n: np.ndarray,
    hulls: np.ndarray,
    hulls_n: np.ndarray,
    circles: np.ndarray,
    n_placed: int,
    min_gap: float,
    hull_gap: float,
    out: np.ndarray,
    out_hull: np.ndarray,
    out_info: np.ndarray,
) -> tuple[int, int, int]:
    """:func:`next_obstacle` repeatedly, committing every accepted candidate to the placed
    tables, until all ``placed.shape[0]`` obstacles are placed or the block runs out (when
    no other acceptance check is needed). Returns ``(placed, next candidate, attempt)``; the
    candidate is the block length when the block ran out, -1 after ``max_tries``."""
    k, c = n_placed, start
    while k < placed.shape[0]:
        c, attempt = next_obstacle(
            centres,
            sizes,
            counts,
            jitters,
            rotations,
            units,
            convex,
            c,
            attempt,
            max_tries,
            inner,
            discs,
            hull_clearance,
            placed,
            placed_n,
            hulls,
            hulls_n,
            circles,
            k,
            min_gap,
            hull_gap,
            out,
            out_hull,
            out_info,
        )
        if c < 0 or c == sizes.shape[0]:
            return k, c, attempt
        m, h = int(out_info[0]), int(out_info[1])
        _copy_rows(out, placed[k], m)
        _copy_rows(out_hull, hulls[k], h)
        placed_n[k], hulls_n[k] = m, h
        circles[k, 0], circles[k, 1], circles[k, 2] = out_info[2], out_info[3], out_info[4]
        k += 1
        c += 1
        attempt = 0
    return k, c, attempt
