"""Vehicle model: parameters and the dynamic bicycle right-hand side.

The model's names are resolved lazily, so that importing the parameters does not load numba.
"""

from dsbp_env.lazy_names import lazy_attributes
from dsbp_env.vehicle.params import DEFAULT_PARAMS, VehicleParams

_LAZY: dict[str, str] = {
    "STATE_DIM": "dsbp_env.vehicle.dynamics",
    "STATE_NAMES": "dsbp_env.vehicle.dynamics",
    "bicycle_dynamics": "dsbp_env.vehicle.dynamics",
    "lateral_jacobian": "dsbp_env.vehicle.dynamics",
    "steady_state_yaw_rate": "dsbp_env.vehicle.dynamics",
}

__all__ = ["DEFAULT_PARAMS", "VehicleParams", *sorted(_LAZY)]

__getattr__, __dir__ = lazy_attributes("dsbp_env.vehicle", _LAZY, globals())
