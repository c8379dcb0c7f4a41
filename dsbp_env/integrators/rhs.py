"""The bicycle-model right-hand side as the integrators' ``f(x)`` with inputs held."""

from __future__ import annotations

from collections.abc import Callable

from dsbp_env.integrators.base import FloatArray
from dsbp_env.vehicle.dynamics import bicycle_dynamics
from dsbp_env.vehicle.params import VehicleParams


def vehicle_rhs(
    steer: FloatArray, params: VehicleParams, accel: FloatArray | None = None
) -> Callable[[FloatArray], FloatArray]:
    """The bicycle-model right-hand side with ``steer`` (and ``accel``) held over a step."""

    def f(x: FloatArray) -> FloatArray:
        return bicycle_dynamics(x, steer, params, accel)

    return f
