"""Input checks shared by the integration entry points (clear errors naming the problem)."""

from __future__ import annotations

import math
import numbers

import numpy as np
from numpy.typing import ArrayLike

from dsbp_env._util.types import FloatArray
from dsbp_env.vehicle.dynamics import STATE_DIM, STATE_NAMES
from dsbp_env.vehicle.params import VehicleParams


def check_step(h: object, name: str = "h") -> float:
    """A finite step size > 0 [s] as a float."""
    if isinstance(h, bool) or not isinstance(h, numbers.Real):
        raise TypeError(f"{name} must be a real number of seconds, got {type(h).__name__} {h!r}")
    value = float(h)
    if not math.isfinite(value) or value <= 0.0:
        raise ValueError(f"{name} must be finite and > 0 seconds, got {h!r}")
    return value


def check_n_steps(n_steps: object) -> int:
    """A step count: an integer >= 0."""
    if isinstance(n_steps, bool) or not isinstance(n_steps, numbers.Integral):
        raise TypeError(f"n_steps must be an int >= 0, got {type(n_steps).__name__} {n_steps!r}")
    if int(n_steps) < 0:
        raise ValueError(f"n_steps must be >= 0, got {n_steps}")
    return int(n_steps)


def check_states(states: ArrayLike) -> FloatArray:
    """A finite ``(N, 6)`` float array of states (copied)."""
    try:
        arr = np.array(states, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"states must be a numeric (N, {STATE_DIM}) array: {exc}") from None
    if arr.ndim != 2 or arr.shape[1] != STATE_DIM:
        hint = " (use states[None] for a single car)" if arr.shape == (STATE_DIM,) else ""
        raise ValueError(
            f"states must have shape (N, {STATE_DIM}) ordered {STATE_NAMES}, got shape "
            f"{arr.shape}{hint}"
        )
    if not np.all(np.isfinite(arr)):
        rows = np.flatnonzero(~np.all(np.isfinite(arr), axis=1))
        raise ValueError(f"states contain NaN or inf in rows {rows[:10].tolist()}")
    return arr


def check_input(value: ArrayLike | None, n: int, name: str) -> FloatArray | None:
    """A finite scalar or ``(N,)`` input broadcast to ``(N,)`` (``None`` passes through)."""
    if value is None:
        return None
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be a number or an (N,) array: {exc}") from None
    if arr.ndim > 1 or (arr.ndim == 1 and arr.shape[0] != n):
        raise ValueError(f"{name} must be a scalar or have shape ({n},), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or inf")
    return np.broadcast_to(arr, (n,)).copy()


def check_params(params: object) -> VehicleParams:
    """A :class:`VehicleParams` instance."""
    if not isinstance(params, VehicleParams):
        raise TypeError(f"params must be a VehicleParams, got {type(params).__name__}")
    return params
