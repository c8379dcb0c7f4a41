"""Empirical convergence order of every integrator on the bicycle model (vs scipy DOP853)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from dsbp_env.integrators import INTEGRATORS, get_integrator, integrate
from dsbp_env.vehicle import bicycle_dynamics

STEER = math.pi / 4
HORIZON = 1.0  # [s]
X0 = np.array([[0.0, 0.0, 0.0, 15.0, 0.0, 0.0]])

# (expected order, steps): ranges where the asymptotic order shows, above round-off and the
# reference's own error, and below each method's stability limit (AB4: 0.038 s here).
CASES = {
    "euler": (1, [0.01, 0.005, 0.0025, 0.00125]),
    "backward_euler": (1, [0.01, 0.005, 0.0025, 0.00125]),
    "trapezoidal": (2, [0.04, 0.02, 0.01, 0.005]),
    "rk3": (3, [0.04, 0.02, 0.01, 0.005]),
    "rk4": (4, [0.04, 0.02, 0.01, 0.005]),
    "rk6": (6, [0.05, 0.025, 0.0125]),
    "dopri5": (5, [0.05, 0.025, 0.0125]),
    "ab4": (4, [0.01, 0.005, 0.0025, 0.00125]),
}


@pytest.fixture(scope="module")
def reference() -> np.ndarray:
    sol = solve_ivp(
        lambda _t, y: bicycle_dynamics(y[None], STEER)[0],
        (0.0, HORIZON),
        X0[0],
        method="DOP853",
        rtol=1e-12,
        atol=1e-12,
    )
    assert sol.success
    return sol.y[:, -1]


def test_cases_cover_every_method() -> None:
    assert set(CASES) == set(INTEGRATORS)


@pytest.mark.parametrize("method", INTEGRATORS)
def test_convergence_order(method: str, reference: np.ndarray) -> None:
    """Slope of log(error) vs log(h) of the lateral states (v_y, r) at the horizon.

    The lateral states carry the method's full order; positions of the high-order methods show
    a pre-asymptotic super-convergence over reachable step ranges (see the study).
    """
    expected, steps = CASES[method]
    errors = []
    for h in steps:
        n = round(HORIZON / h)
        x = integrate(method, X0, STEER, h, n)[0]
        errors.append(np.max(np.abs(x - reference)[4:6]))
    errors = np.array(errors)
    assert np.all(errors > 1e-12), f"{method}: errors hit round-off {errors}"
    slope = np.polyfit(np.log(steps), np.log(errors), 1)[0]
    assert abs(slope - expected) < 0.35, f"{method}: order {slope:.2f}, expected {expected}"
    assert get_integrator(method).order == expected


def test_rk6_reaches_round_off(reference: np.ndarray) -> None:
    """Below ~0.005 s rk6 is at round-off: errors stop decreasing near 1e-12."""
    errs = [
        np.max(np.abs(integrate("rk6", X0, STEER, h, round(HORIZON / h))[0] - reference))
        for h in (0.005, 0.0025)
    ]
    assert max(errs) < 1e-10
