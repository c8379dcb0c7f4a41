"""2-D lidar: rays against static segments (obstacles, bounds) and other cars.

``lidar_scan`` is a thin wrapper over the compiled scan of the batched core
(:func:`dsbp_env.geometry.kernels.scan`).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dsbp_env.geometry import kernels
from dsbp_env.geometry.collision import ObstacleSet

_TWO_PI = 2.0 * math.pi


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
    _check_beams(n_beams, fov)
    n = o.shape[0]
    out = np.empty((n, int(n_beams)))
    if n == 0:
        return out
    offsets = beam_angles(n_beams, fov)
    cars = np.zeros((0, 4, 2)) if cc is None else np.ascontiguousarray(cc)
    own = np.full(n, -1, dtype=np.int64) if si is None else si.astype(np.int64)
    kernels.scan_origins(
        np.ascontiguousarray(o),
        np.ascontiguousarray(h),
        r,
        obstacles._lidar,
        cars,
        own,
        np.cos(offsets),
        np.sin(offsets),
        out,
    )
    return out
