"""Oriented-rectangle footprints of cars."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

# Unit corners in the body frame (x forward, y left), counter-clockwise from rear-right.
_UNIT = np.array([[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]])


def _dimension(value: ArrayLike, name: str, n: int) -> NDArray[np.float64] | float:
    """Validate a scalar or ``(n,)`` positive finite dimension."""
    if isinstance(value, float | int) and not isinstance(value, bool):
        v = float(value)
        if not (math.isfinite(v) and v > 0.0):
            raise ValueError(f"{name} must be finite and > 0 [m], got {v!r}")
        return v
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 0:
        return _dimension(float(arr), name, n)
    if arr.shape != (n,):
        raise ValueError(f"{name} must be a scalar or have shape ({n},), got shape {arr.shape}")
    if not (np.isfinite(arr).all() and (arr > 0.0).all()):
        raise ValueError(f"{name} must be finite and > 0 [m] for every car")
    return arr


def footprint_corners(poses: ArrayLike, length: ArrayLike, width: ArrayLike) -> NDArray[np.float64]:
    """Corners ``(N, 4, 2)`` of rectangles centred on ``(x, y)`` with the long axis on the heading.

    Args:
        poses: ``(N, 3)`` array of ``(x [m], y [m], theta [rad])``.
        length: footprint length [m] along the heading, scalar or ``(N,)``.
        width: footprint width [m], scalar or ``(N,)``.

    Returns:
        Corners counter-clockwise: rear-right, front-right, front-left, rear-left.
    """
    p = np.asarray(poses, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"poses must have shape (N, 3) (x, y, theta), got shape {p.shape}")
    if not math.isfinite(float(p.sum())):
        raise ValueError("poses contain NaN or inf; every pose must be finite")
    n = p.shape[0]
    length_m = _dimension(length, "length", n)
    width_m = _dimension(width, "width", n)
    if isinstance(length_m, float) and isinstance(width_m, float):
        local: NDArray[np.float64] = _UNIT * np.array([length_m, width_m])  # (4, 2)
    else:
        dims = np.empty((n, 1, 2))
        dims[:, 0, 0] = length_m
        dims[:, 0, 1] = width_m
        local = _UNIT * dims  # (N, 4, 2)
    c = np.cos(p[:, 2:3])
    s = np.sin(p[:, 2:3])
    # Rows of each rotation: the body x axis (c, s) and y axis (-s, c) in the world frame.
    rot = np.concatenate((c, s, -s, c), axis=1).reshape(n, 2, 2)
    return local @ rot + p[:, None, :2]
