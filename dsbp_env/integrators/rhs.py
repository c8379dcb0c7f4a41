"""The bicycle-model right-hand side as the integrators' ``f(x)`` with inputs held."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from dsbp_env._util.types import FloatArray
from dsbp_env.vehicle.dynamics import bicycle_dynamics
from dsbp_env.vehicle.model import (
    N_PARAMS,
    batch_coefficients,
    batch_rhs,
    heading_trig,
    param_row,
)
from dsbp_env.vehicle.params import VehicleParams


def vehicle_rhs(
    steer: FloatArray, params: VehicleParams, accel: FloatArray | None = None
) -> Callable[[FloatArray], FloatArray]:
    """The bicycle-model right-hand side with ``steer`` (and ``accel``) held over a step.

    For ``(N,)`` inputs the held-steer coefficients are folded once (``dsbp_env.vehicle.
    model``) and every call evaluates the compiled kernel on states ``(N, 6)``; other shapes
    go through ``bicycle_dynamics`` (same model).
    """
    d = np.asarray(steer, dtype=np.float64)
    if d.ndim != 1 or (accel is not None and np.shape(accel) != d.shape):

        def f_any(x: FloatArray) -> FloatArray:
            return bicycle_dynamics(x, steer, params, accel)

        return f_any
    n = d.shape[0]
    prm = np.ascontiguousarray(np.broadcast_to(param_row(params), (n, N_PARAMS)))
    co = batch_coefficients(np.ascontiguousarray(d), prm)
    acc = np.zeros(n) if accel is None else np.ascontiguousarray(accel, dtype=np.float64)

    def f(x: FloatArray) -> FloatArray:
        x = np.ascontiguousarray(x, dtype=np.float64)
        if x.shape != (n, 6):
            return bicycle_dynamics(x, d, params, accel)
        return batch_rhs(x, *heading_trig(x), co, acc, prm)

    return f
