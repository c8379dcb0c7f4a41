"""Batched 2-D lidar: rays against static segments (obstacles, bounds) and other cars."""

from __future__ import annotations

import functools
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dsbp_env.geometry.collision import ObstacleSet

_TWO_PI = 2.0 * math.pi
_NEXT = np.array([1, 2, 3, 0])
_ARANGE4 = np.arange(4)
_TINY = 1e-150  # guards divisions by cross products that are zero only through rounding


def _check_beams(n_beams: int, fov: float) -> bool:
    """Validate ``n_beams`` and ``fov``; return whether the scan is a full circle."""
    if isinstance(n_beams, bool) or not isinstance(n_beams, int | np.integer) or n_beams < 1:
        raise ValueError(f"n_beams must be an integer >= 1, got {n_beams!r}")
    fov = float(fov)
    if not (math.isfinite(fov) and 0.0 < fov <= _TWO_PI + 1e-9):
        raise ValueError(f"fov must be in (0, 2 pi] rad, got {fov!r}")
    return fov >= _TWO_PI - 1e-9


def beam_angles(n_beams: int, fov: float = _TWO_PI) -> NDArray[np.float64]:
    """Beam directions [rad] relative to the heading, counter-clockwise, ``(n_beams,)``.

    With the full circle (``fov = 2 pi``) beam 0 points along the heading and beam ``k`` at
    ``2 pi k / n_beams``. A narrower ``fov`` spreads the beams evenly over
    ``[-fov / 2, fov / 2]`` (so the sensor is symmetric about the heading).
    """
    if _check_beams(n_beams, fov):
        return np.arange(n_beams) * (_TWO_PI / n_beams)
    if n_beams == 1:
        return np.zeros(1)
    return np.linspace(-0.5 * fov, 0.5 * fov, n_beams)


def lidar_endpoints(
    origins: ArrayLike, headings: ArrayLike, distances: ArrayLike, fov: float = _TWO_PI
) -> NDArray[np.float64]:
    """Hit points ``(N, B, 2)`` of a scan ``distances (N, B)`` (for drawing the rays)."""
    o = np.asarray(origins, dtype=np.float64)
    h = np.asarray(headings, dtype=np.float64)
    d = np.asarray(distances, dtype=np.float64)
    if d.ndim != 2 or o.shape != (d.shape[0], 2) or h.shape != (d.shape[0],):
        raise ValueError(
            f"need origins (N, 2), headings (N,), distances (N, B); got {o.shape}, {h.shape}, "
            f"{d.shape}"
        )
    ang = h[:, None] + beam_angles(d.shape[1], fov)[None, :]
    return o[:, None, :] + d[..., None] * np.stack((np.cos(ang), np.sin(ang)), axis=-1)


def _check_inputs(
    origins: ArrayLike,
    headings: ArrayLike,
    max_range: float,
    obstacles: ObstacleSet,
    car_corners: ArrayLike | None,
    self_index: ArrayLike | None,
) -> tuple[
    NDArray[np.float64],
    NDArray[np.float64],
    float,
    NDArray[np.float64] | None,
    NDArray[np.intp] | None,
]:
    o = np.asarray(origins, dtype=np.float64)
    if o.ndim != 2 or o.shape[1] != 2:
        raise ValueError(f"origins must have shape (N, 2), got shape {o.shape}")
    n = o.shape[0]
    h = np.asarray(headings, dtype=np.float64)
    if h.shape != (n,):
        raise ValueError(f"headings must have shape ({n},) to match origins, got {h.shape}")
    if not (math.isfinite(float(o.sum())) and math.isfinite(float(h.sum()))):
        raise ValueError("origins/headings contain NaN or inf; every pose must be finite")
    r = float(max_range)
    if not (math.isfinite(r) and r > 0.0):
        raise ValueError(f"max_range must be finite and > 0 [m], got {max_range!r}")
    if not isinstance(obstacles, ObstacleSet):
        raise TypeError(f"obstacles must be an ObstacleSet, got {type(obstacles).__name__}")
    cc: NDArray[np.float64] | None = None
    if car_corners is not None:
        cc = np.asarray(car_corners, dtype=np.float64)
        if cc.ndim != 3 or cc.shape[1:] != (4, 2):
            raise ValueError(f"car_corners must have shape (M, 4, 2), got shape {cc.shape}")
        if not math.isfinite(float(cc.sum())):
            raise ValueError("car_corners contain NaN or inf")
        if cc.shape[0] == 0:
            cc = None
    m = 0 if cc is None else cc.shape[0]
    si: NDArray[np.intp] | None = None
    if self_index is not None:
        si_raw = np.asarray(self_index)
        if si_raw.shape != (n,) or si_raw.dtype.kind not in "iu":
            raise ValueError(
                f"self_index must be an integer array of shape ({n},), got {si_raw.dtype} "
                f"{si_raw.shape}"
            )
        if n:
            lo, hi = int(si_raw.min()), int(si_raw.max())
            if lo < -1 or hi >= m:
                raise ValueError(f"self_index values must be in [-1, {m}) (rows of car_corners)")
            if hi >= 0:
                si = si_raw.astype(np.intp, copy=False)
    return o, h, r, cc, si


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


def lidar_scan(
    origins: ArrayLike,
    headings: ArrayLike,
    n_beams: int,
    max_range: float,
    obstacles: ObstacleSet,
    car_corners: ArrayLike | None = None,
    self_index: ArrayLike | None = None,
    fov: float = _TWO_PI,
) -> NDArray[np.float64]:
    """Distances [m] ``(N, n_beams)`` from each origin to the first obstacle edge, boundary
    edge or other car's edge along each beam, ``max_range`` if nothing is hit in range.

    Args:
        origins: ``(N, 2)`` ray origins [m] (usually the cars' centres).
        headings: ``(N,)`` headings [rad]; beam 0 points along the heading, beams go CCW
            (see ``beam_angles``).
        n_beams: beams per origin.
        max_range: sensor range [m].
        obstacles: the scenario's ``ObstacleSet`` (its ``segments`` include the bounds).
        car_corners: ``(M, 4, 2)`` footprints of the cars the lidar can see, or ``None``.
        self_index: ``(N,)`` row of ``car_corners`` that is origin ``i``'s own car (its edges
            are ignored), ``-1`` for none.
        fov: field of view [rad], ``2 pi`` for a full circle.

    Edges are one-sided, as a lidar sees surfaces: obstacles and other cars from outside,
    the bounds from inside (an origin inside an obstacle or car sees through it; this also
    hides the own car from an origin inside it). A beam that exactly grazes a silhouette
    vertex may or may not count as a hit (rounding); a segment seen exactly edge-on is seen
    through its neighbours' shared endpoints. Car corners must be counter-clockwise (as
    ``footprint_corners`` returns them). Never returns NaN.
    """
    o, h, r, cc, si = _check_inputs(
        origins, headings, max_range, obstacles, car_corners, self_index
    )
    full_circle = _check_beams(n_beams, fov)
    n = o.shape[0]
    if n == 0:
        return np.zeros((0, int(n_beams)))
    seg = _segment_table(obstacles, cc)
    own = None if si is None else _own_columns(si, len(obstacles.lidar_table), len(seg))
    if full_circle:
        return _scan_sparse(o, h, int(n_beams), r, seg, own)
    return _scan_dense(o, h, beam_angles(n_beams, fov), r, seg, own)
