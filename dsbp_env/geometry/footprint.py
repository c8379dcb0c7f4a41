"""Oriented-rectangle footprints of cars (a wrapper over the compiled core's
``dsbp_env.geometry.kernels.car_corners``)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dsbp_env.geometry.kernels import footprints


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
    # Writable contiguous copies: the kernel is compiled for one array type.
    length_m = np.array(np.broadcast_to(_dimension(length, "length", n), (n,)))
    width_m = np.array(np.broadcast_to(_dimension(width, "width", n), (n,)))
    out = np.empty((n, 4, 2))
    footprints(np.array(p, order="C"), length_m, width_m, out)
    return out
