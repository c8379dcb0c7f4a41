"""Vehicle model: parameters and the dynamic bicycle right-hand side (compiled at its first
call)."""

from dsbp_env.vehicle.dynamics import (
    STATE_DIM,
    STATE_NAMES,
    bicycle_dynamics,
    lateral_jacobian,
    steady_state_yaw_rate,
)
from dsbp_env.vehicle.params import DEFAULT_PARAMS, VehicleParams

__all__ = [
    "DEFAULT_PARAMS",
    "STATE_DIM",
    "STATE_NAMES",
    "VehicleParams",
    "bicycle_dynamics",
    "lateral_jacobian",
    "steady_state_yaw_rate",
]
