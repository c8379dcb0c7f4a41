"""Physics of the dynamic bicycle model: steady cornering, symmetry, straight line, low speed."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dsbp_env.integrators import integrate
from dsbp_env.vehicle import (
    VehicleParams,
    bicycle_dynamics,
    lateral_jacobian,
    steady_state_yaw_rate,
)

P = VehicleParams()


def _state(vx: float, x: float = 0.0, y: float = 0.0, theta: float = 0.0) -> np.ndarray:
    return np.array([[x, y, theta, vx, 0.0, 0.0]])


@pytest.mark.parametrize("vx", [5.0, 10.0, 15.0, 25.0])
def test_steady_state_yaw_rate_matches_understeer_gradient(vx: float) -> None:
    delta = 0.02
    x = integrate("rk4", _state(vx), delta, 0.005, 1600)  # 8 s: the transient has decayed
    expected = steady_state_yaw_rate(vx, delta, P)
    assert x[0, 5] == pytest.approx(expected, rel=2e-3)
    # the default car understeers: less yaw than the kinematic (neutral) value v delta / L
    assert P.understeer_gradient > 0
    assert x[0, 5] < vx * delta / P.wheelbase


def test_steady_state_is_equilibrium_of_linear_lateral_model() -> None:
    vx, delta = 15.0, 0.01
    a = lateral_jacobian(vx, delta, P)
    b = bicycle_dynamics(_state(vx), delta, P)[0, 4:6]
    _vy, r = -np.linalg.solve(a, b)
    assert r == pytest.approx(steady_state_yaw_rate(vx, delta, P), rel=1e-3)
    # the Jacobian is the exact linearisation of the right-hand side above the blend speed
    z = np.array([[0.0, 0.0, 0.0, vx, 0.3, -0.2]])
    lin = a @ z[0, 4:6] + b
    np.testing.assert_allclose(bicycle_dynamics(z, delta, P)[0, 4:6], lin, rtol=1e-12, atol=1e-9)
    assert np.all(np.linalg.eigvals(a).real < 0)  # stable straight-line/cornering dynamics


def test_zero_steer_goes_straight() -> None:
    theta0 = 0.7
    traj = integrate(
        "rk4", _state(12.0, 1.0, -2.0, theta0), 0.0, 0.01, 300, return_trajectory=True
    )[:, 0]
    t = np.arange(301) * 0.01
    np.testing.assert_allclose(traj[:, 4:6], 0.0, atol=1e-14)
    np.testing.assert_allclose(traj[:, 2], theta0, atol=1e-14)
    np.testing.assert_allclose(traj[:, 0], 1.0 + 12.0 * t * math.cos(theta0), atol=1e-9)
    np.testing.assert_allclose(traj[:, 1], -2.0 + 12.0 * t * math.sin(theta0), atol=1e-9)


@pytest.mark.parametrize("vx", [0.5, 2.0, 15.0])
def test_mirroring_steer_mirrors_y(vx: float) -> None:
    mirror = np.array([1.0, -1.0, -1.0, 1.0, -1.0, -1.0])  # Y, theta, v_y, r flip sign
    x0 = np.array([[0.0, 0.0, 0.0, vx, 0.0, 0.0]])
    left = integrate("rk4", x0, 0.3, 0.01, 200, return_trajectory=True)
    right = integrate("rk4", x0, -0.3, 0.01, 200, return_trajectory=True)
    np.testing.assert_allclose(right, left * mirror, rtol=1e-12, atol=1e-12)
    assert left[-1, 0, 1] > 0 > right[-1, 0, 1]  # a left turn for positive steer
    # the right-hand side itself is equivariant for arbitrary states
    rng = np.random.default_rng(1)
    z = rng.normal(size=(20, 6)) + np.array([0, 0, 0, vx, 0, 0])
    d = rng.uniform(-0.5, 0.5, 20)
    np.testing.assert_allclose(
        bicycle_dynamics(z * mirror, -d, P), bicycle_dynamics(z, d, P) * mirror, atol=1e-9
    )


@pytest.mark.parametrize("delta", [0.1, 0.4])
def test_low_speed_limit_is_kinematic_bicycle(delta: float) -> None:
    """Below the blend speed, r -> v tan(delta)/L, v_y -> L_r r: a rolling, non-slipping car."""
    vx = 0.5
    x = integrate("rk4", _state(vx), delta, 0.005, 400)[0]  # 2 s, relaxation tau = 0.05 s
    r_kin = vx * math.tan(delta) / P.wheelbase
    assert x[5] == pytest.approx(r_kin, rel=1e-9)
    assert x[4] == pytest.approx(P.lr * r_kin, rel=1e-9)
    # the path is the kinematic circle through the CG: radius L / (tan(delta) cos(beta))
    beta = math.atan(P.lr * math.tan(delta) / P.wheelbase)
    radius = P.wheelbase / (math.tan(delta) * math.cos(beta))
    traj = integrate("rk4", _state(vx), delta, 0.005, 2000, return_trajectory=True)[:, 0]
    late = traj[400:]
    centre = np.array([-radius * math.sin(beta), radius * math.cos(beta)])
    dist = np.hypot(late[:, 0] - centre[0], late[:, 1] - centre[1])
    assert np.max(np.abs(dist - radius)) < 0.01 * radius


def test_dynamic_model_tends_to_kinematic_at_low_speed() -> None:
    """Just above the blend the linear-tire model's steady yaw rate is close to kinematic."""
    delta = 0.05
    speeds = np.array([3.5, 8.0, 20.0])
    x0 = np.column_stack([np.zeros((3, 3)), speeds, np.zeros((3, 2))])
    x = integrate("rk4", x0, delta, 0.004, 1500)  # one batch, 6 s
    ratios = x[:, 5] / (speeds * math.tan(delta) / P.wheelbase)
    assert abs(ratios[0] - 1.0) < 0.02
    assert ratios[0] > ratios[1] > ratios[2]  # understeer grows with speed


def test_blend_is_continuous_in_speed() -> None:
    speeds = np.linspace(0.0, 5.0, 501)
    z = np.column_stack([np.zeros((501, 3)), speeds, np.full(501, 0.1), np.full(501, 0.05)])
    f = bicycle_dynamics(z, 0.2, P)
    assert np.all(np.isfinite(f))
    assert np.max(np.abs(np.diff(f[:, 4:6], axis=0))) < 0.5  # no jump across 1 and 3 m/s
