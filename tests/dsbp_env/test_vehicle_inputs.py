"""The vehicle model at v_x = 0 and under bad input."""

from __future__ import annotations

import numpy as np
import pytest

from dsbp_env.errors import ConfigError
from dsbp_env.integrators import integrate
from dsbp_env.vehicle import VehicleParams, bicycle_dynamics


def test_zero_speed_is_finite_and_at_rest() -> None:
    rng = np.random.default_rng(0)
    z = rng.normal(size=(50, 6))
    z[:, 3] = 0.0
    f = bicycle_dynamics(z, rng.uniform(-0.6, 0.6, 50))
    assert np.all(np.isfinite(f))
    x = integrate("rk4", np.array([[3.0, 4.0, 0.5, 0.0, 0.0, 0.0]]), 0.5, 0.01, 100)
    np.testing.assert_allclose(x, [[3.0, 4.0, 0.5, 0.0, 0.0, 0.0]], atol=1e-15)
    # lateral motion left over at standstill dies out; nothing divides by zero
    moving = integrate("rk4", np.array([[0.0, 0.0, 0.0, 0.0, 0.2, 0.3]]), 0.5, 0.01, 200)
    assert np.all(np.isfinite(moving)) and np.max(np.abs(moving[0, 4:6])) < 1e-6


def test_negative_and_tiny_speeds_are_finite() -> None:
    z = np.array([[0, 0, 0, v, 0.1, 0.1] for v in (-2.0, -1e-12, 1e-300, 1e-9)], dtype=float)
    assert np.all(np.isfinite(bicycle_dynamics(z, 0.3)))


def test_shapes() -> None:
    z = np.zeros((4, 6))
    z[:, 3] = 10.0
    assert bicycle_dynamics(z, 0.1).shape == (4, 6)
    assert bicycle_dynamics(z, np.array([0.1, 0.2, 0.0, -0.1])).shape == (4, 6)
    assert bicycle_dynamics(z[0], 0.1).shape == (6,)


@pytest.mark.parametrize("shape", [(4, 5), (6, 4), ()])
def test_wrong_state_shape(shape: tuple[int, ...]) -> None:
    with pytest.raises(ValueError, match=r"states must have shape \(N, 6\)"):
        bicycle_dynamics(np.zeros(shape), 0.1)


@pytest.mark.parametrize(
    ("data", "exc", "match"),
    [
        ({"mass": -1.0}, ConfigError, r"mass must be finite, in \[1, 1e\+06\]"),
        ({"lf": float("nan")}, ConfigError, "lf must be finite"),
        ({"max_steer": 2.0}, ConfigError, r"max_steer must be finite, in \[0.001, 1.5\]"),
        ({"mass": "heavy"}, ConfigError, "mass must be a number"),
        ({"masss": 1.0}, ConfigError, "unknown vehicle parameter"),
        ({"kinematic_speed_high": 0.5}, ConfigError, "must exceed kinematic_speed_low"),
        ({"width": 1e-320}, ConfigError, "width must be finite, in"),
        ({"max_speed": 1e300}, ConfigError, "max_speed must be finite, in"),
    ],
)
def test_bad_params(data: dict, exc: type[Exception], match: str) -> None:
    with pytest.raises(exc, match=match):
        VehicleParams.from_dict(data)


def test_params_are_frozen_with_documented_defaults() -> None:
    p = VehicleParams()
    assert (p.mass, p.yaw_inertia, p.lf, p.lr) == (1500.0, 2500.0, 1.2, 1.6)
    assert p.cornering_stiffness_front == p.cornering_stiffness_rear == 80_000.0
    assert (p.length, p.width, p.max_steer) == (4.5, 1.8, 0.6)
    assert p.wheelbase == pytest.approx(2.8)
    with pytest.raises(AttributeError):
        p.mass = 1.0  # type: ignore[misc]
    assert VehicleParams.from_dict(p.to_dict()) == p
