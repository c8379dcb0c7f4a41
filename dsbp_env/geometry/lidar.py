"""Batched 2-D lidar: rays against static segments (obstacles, bounds) and other cars."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dsbp_env.geometry.collision import ObstacleSet

_TWO_PI = 2.0 * math.pi
_NEXT = np.array([1, 2, 3, 0])
_TINY = 1e-150  # floor of the origin/segment cross product (origin on a segment's line)


def beam_angles(n_beams: int, fov: float = _TWO_PI) -> NDArray[np.float64]:
    """Beam directions [rad] relative to the heading, counter-clockwise, ``(n_beams,)``.

    With the full circle (``fov = 2 pi``) beam 0 points along the heading and beam ``k`` at
    ``2 pi k / n_beams``. A narrower ``fov`` spreads the beams evenly over
    ``[-fov / 2, fov / 2]`` (so the sensor is symmetric about the heading).
    """
    if isinstance(n_beams, bool) or not isinstance(n_beams, int | np.integer) or n_beams < 1:
        raise ValueError(f"n_beams must be an integer >= 1, got {n_beams!r}")
    fov = float(fov)
    if not (math.isfinite(fov) and 0.0 < fov <= _TWO_PI + 1e-9):
        raise ValueError(f"fov must be in (0, 2 pi] rad, got {fov!r}")
    if fov >= _TWO_PI - 1e-9:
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
    NDArray[np.float64], NDArray[np.float64], float, NDArray[np.float64] | None, NDArray[np.intp]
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
    if self_index is None:
        si = np.full(n, -1, dtype=np.intp)
    else:
        si_raw = np.asarray(self_index)
        if si_raw.shape != (n,) or not np.issubdtype(si_raw.dtype, np.integer):
            raise ValueError(
                f"self_index must be an integer array of shape ({n},), got {si_raw.dtype} "
                f"{si_raw.shape}"
            )
        si = si_raw.astype(np.intp, copy=False)
        if n and (si.min() < -1 or si.max() >= m):
            raise ValueError(f"self_index values must be in [-1, {m}) (rows of car_corners)")
    return o, h, r, cc, si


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

    A beam that grazes a vertex counts as a hit; a beam running exactly along a segment sees
    that segment only through its neighbours' shared endpoints. Never returns NaN.
    """
    o, h, r, cc, si = _check_inputs(
        origins, headings, max_range, obstacles, car_corners, self_index
    )
    offsets = beam_angles(n_beams, fov)
    n = o.shape[0]
    if n == 0:
        return np.zeros((0, offsets.size))
    seg = obstacles.segments
    a = seg[:, 0, :]
    b = seg[:, 1, :]
    n_static = a.shape[0]
    if cc is not None:
        a = np.concatenate((a, cc.reshape(-1, 2)), axis=0)
        b = np.concatenate((b, cc[:, _NEXT].reshape(-1, 2)), axis=0)
    # Endpoints relative to each origin, (N, S, 2); orient every segment so that the origin
    # sees it counter-clockwise from A to B (cross(wa, wb) >= 0).
    wa = a[None, :, :] - o[:, None, :]
    wb = b[None, :, :] - o[:, None, :]
    tn = wa[..., 0] * wb[..., 1] - wa[..., 1] * wb[..., 0]
    flip = (tn < 0.0)[..., None]
    pa = np.where(flip, wb, wa)
    pb = np.where(flip, wa, wb)
    inv_tn = 1.0 / np.maximum(np.abs(tn), _TINY)
    if cc is not None:
        rows = np.nonzero(si >= 0)[0]
        if rows.size:
            cols = n_static + 4 * si[rows, None] + np.arange(4)
            inv_tn[rows[:, None], cols] = 0.0
    s_tot = a.shape[0]
    # For beam direction d: u = cross(pa, d) >= 0 and w = cross(d, pb) >= 0 iff d lies in the
    # wedge the segment subtends; then the hit distance is tn / (u + w).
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
    best = np.max(inv_dist, axis=2, where=np.minimum(u, w) >= 0.0, initial=0.0)
    return 1.0 / np.maximum(best, 1.0 / r)
