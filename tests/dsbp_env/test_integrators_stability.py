"""Stability at 15 m/s with steer pi/4 held, and the linear stability limits behind it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dsbp_env.integrators import INTEGRATORS, amplification, integrate, stability_limit
from dsbp_env.vehicle import lateral_jacobian

STEER = math.pi / 4
X0 = np.array([[0.0, 0.0, 0.0, 15.0, 0.0, 0.0]])
R_SS = 2.7  # steady yaw rate of this manoeuvre [rad/s] (about 2.69)
R_STEADY = float(integrate("rk4", X0, STEER, 0.01, 1000)[0, 5])  # 10 s: settled to ~1e-12


def _max_yaw_rate(method: str, h: float, horizon: float = 6.0) -> float:
    traj = integrate(method, X0, STEER, h, round(horizon / h), return_trajectory=True)
    r = traj[:, 0, 5]
    return float(np.max(np.abs(r))) if np.all(np.isfinite(r)) else math.inf


def test_euler_diverges_at_0_3() -> None:
    assert _max_yaw_rate("euler", 0.3) > 100 * R_SS


def test_rk4_bounded_at_0_25() -> None:
    assert _max_yaw_rate("rk4", 0.25) < 1.5 * R_SS
    final = integrate("rk4", X0, STEER, 0.25, 24)[0]
    assert abs(final[5] - R_STEADY) < 1e-3  # settles on the right steady state


@pytest.mark.parametrize("method", ["backward_euler", "trapezoidal"])
def test_implicit_bounded_at_0_5(method: str) -> None:
    assert _max_yaw_rate(method, 0.5) < 1.5 * R_SS
    x = integrate(method, X0, STEER, 0.5, 40)[0]  # 20 s
    assert abs(x[5] - R_STEADY) < 1e-6  # equilibria are preserved exactly


@pytest.fixture(scope="module")
def eigenvalue() -> complex:
    eig = np.linalg.eigvals(lateral_jacobian(15.0, STEER))
    assert np.all(eig.real < 0)
    return complex(eig[np.argmax(eig.imag)])


def test_euler_limit_closed_form(eigenvalue: complex) -> None:
    # |1 + h lam| = 1  <=>  h = -2 Re(lam) / |lam|^2
    expected = -2 * eigenvalue.real / abs(eigenvalue) ** 2
    assert stability_limit("euler", eigenvalue) == pytest.approx(expected, rel=1e-6)


def _late_over_early_deviation(method: str, h: float, n: int = 400) -> float:
    """Lateral transient size over the last 50 steps divided by that over steps 50-100."""
    r = integrate(method, X0, STEER, h, n, return_trajectory=True)[:, 0, 5]
    if not np.all(np.isfinite(r)):
        return math.inf
    dev = np.abs(r - R_STEADY)
    return float(np.max(dev[-50:]) / max(np.max(dev[50:100]), 1e-300))


@pytest.mark.parametrize("method", ["euler", "rk3", "rk4", "rk6", "dopri5", "ab4"])
def test_linear_limit_matches_simulation(method: str, eigenvalue: complex) -> None:
    """The transient decays just below the computed h_max and grows just above it."""
    h_max = stability_limit(method, eigenvalue)
    assert amplification(method, 0.95 * h_max * eigenvalue) <= 1.0
    assert amplification(method, 1.05 * h_max * eigenvalue) > 1.0
    assert _late_over_early_deviation(method, 0.95 * h_max) < 1.0
    assert _late_over_early_deviation(method, 1.05 * h_max) > 1.0


def test_paper_claim_at_0_3(eigenvalue: complex) -> None:
    """Euler, RK3 and AB4 unstable at h = 0.3 s; RK4 (and the implicit methods) stable."""
    unstable = {m for m in INTEGRATORS if amplification(m, 0.3 * eigenvalue) > 1.0}
    assert unstable == {"euler", "rk3", "ab4"}


@pytest.mark.parametrize("method", ["backward_euler", "trapezoidal"])
def test_implicit_methods_are_a_stable(method: str) -> None:
    zs = -np.logspace(-3, 3, 50)[:, None] * np.exp(1j * np.linspace(-1.5, 1.5, 7))[None]
    assert max(amplification(method, z) for z in zs.ravel()) <= 1.0
    assert stability_limit(method, -8 + 4j) == math.inf
