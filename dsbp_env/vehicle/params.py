"""Vehicle parameters of the dynamic bicycle model (frozen, with units)."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

from dsbp_env._util.config_dict import checked_config_dict
from dsbp_env._util.fields import field_ranges, real, validate_fields
from dsbp_env.errors import ConfigError


# Every field has an accepted range [lo, hi] in its unit (``PARAM_RANGES``): physical sanity
# limits that also keep the model's arithmetic away from underflow and overflow (max_steer
# stays below pi/2).
@dataclass(frozen=True)
class VehicleParams:
    """Physical and actuator parameters of one car (defaults: a mid-size saloon).

    The dynamic model uses ``mass`` … ``cornering_stiffness_rear``; the footprint is the
    ``length`` × ``width`` rectangle centred on the centre of gravity; the actuator limits are
    used by the environment (the planner holds ``v_x`` constant, ``-max_reverse_speed`` in
    reverse). Every field must lie in its
    ``PARAM_RANGES`` interval; a bad value raises :class:`~dsbp_env.errors.ConfigError`.
    """

    mass: float = real(1500.0, 1.0, 1e6)  # m [kg]
    yaw_inertia: float = real(2500.0, 1e-2, 1e8)  # I_z [kg m^2]
    lf: float = real(1.2, 1e-2, 100.0)  # L_f, centre of gravity to front axle [m]
    lr: float = real(1.6, 1e-2, 100.0)  # L_r, centre of gravity to rear axle [m]
    cornering_stiffness_front: float = real(80_000.0, 1.0, 1e8)  # C_alpha_f [N/rad]
    cornering_stiffness_rear: float = real(80_000.0, 1.0, 1e8)  # C_alpha_r [N/rad]
    length: float = real(4.5, 1e-2, 100.0)  # footprint length [m]
    width: float = real(1.8, 1e-2, 100.0)  # footprint width [m]
    max_steer: float = real(0.6, 1e-3, 1.5)  # |delta| limit [rad]
    max_steer_rate: float = real(1.0, 1e-3, 100.0)  # |d delta / dt| limit [rad/s] (environment
    # actuator)
    max_accel: float = real(3.0, 1e-3, 100.0)  # longitudinal acceleration limit [m/s^2]
    # (environment actuator)
    max_brake: float = real(6.0, 1e-3, 100.0)  # longitudinal deceleration limit [m/s^2]
    # (environment actuator)
    max_speed: float = real(20.0, 1e-2, 200.0)  # speed command limit [m/s]
    # Reverse gear: speed commands go down to -max_reverse_speed (0: no reverse). Backwards the
    # lateral dynamics are the kinematic bicycle (the blend weight is 0 for v_x < 0, see
    # dsbp_env.vehicle.dynamics), a low-speed model, so this is at most kinematic_speed_high
    # (and max_speed).
    max_reverse_speed: float = real(0.0, 0.0, 100.0)  # [m/s]
    # Below ``kinematic_speed_low`` the lateral dynamics are those of the kinematic bicycle;
    # above ``kinematic_speed_high`` they are the dynamic (linear-tire) bicycle; in between the
    # two right-hand sides are blended with a C1 smoothstep weight.
    kinematic_speed_low: float = real(1.0, 1e-3, 100.0)  # [m/s]
    kinematic_speed_high: float = real(3.0, 1e-3, 100.0)  # [m/s]
    # In the kinematic regime v_y and r relax to their kinematic values with this time constant.
    kinematic_relaxation_time: float = real(0.05, 1e-3, 10.0)  # [s]

    def __post_init__(self) -> None:
        validate_fields(self)
        if self.kinematic_speed_high <= self.kinematic_speed_low:
            raise ConfigError(
                "VehicleParams.kinematic_speed_high must exceed kinematic_speed_low, got "
                f"{self.kinematic_speed_high} <= {self.kinematic_speed_low}"
            )
        if self.max_reverse_speed > min(self.kinematic_speed_high, self.max_speed):
            raise ConfigError(
                "VehicleParams.max_reverse_speed must be at most kinematic_speed_high and "
                f"max_speed (reverse is a low-speed kinematic regime), got "
                f"{self.max_reverse_speed} > {min(self.kinematic_speed_high, self.max_speed)}"
            )

    @property
    def wheelbase(self) -> float:
        """L = L_f + L_r [m]."""
        return self.lf + self.lr

    @property
    def understeer_gradient(self) -> float:
        """K_us = m (L_r / C_af - L_f / C_ar) / L [rad s^2 / m] (> 0: understeer)."""
        m, L = self.mass, self.wheelbase
        return (
            m
            * (self.lr / self.cornering_stiffness_front - self.lf / self.cornering_stiffness_rear)
            / L
        )

    @property
    def circumradius(self) -> float:
        """Half the footprint diagonal [m]: a disc of this radius covers the car."""
        return 0.5 * math.hypot(self.length, self.width)

    def to_dict(self) -> dict[str, float]:
        """Plain-dict form (JSON friendly)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any], *, where: str = "params") -> VehicleParams:
        """Build from a dict; unknown keys raise a ConfigError naming them and ``where``."""
        data = checked_config_dict(cls, data, where, noun="vehicle parameter")
        try:
            return cls(**data)
        except ConfigError as exc:
            raise ConfigError(f"{where}: {exc}") from None


PARAM_RANGES: dict[str, tuple[float, float]] = field_ranges(VehicleParams)
DEFAULT_PARAMS = VehicleParams()
