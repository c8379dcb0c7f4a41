"""The speed-range stability rule against brute-force integration of the bicycle model."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from dsbp_env.integrators import INTEGRATORS, integrate
from dsbp_env.integrators.speed_range import (
    bounded_minimum,
    lateral_matrix,
    max_stable_substep,
    speed_range_limit,
)
from dsbp_env.vehicle import DEFAULT_PARAMS, VehicleParams, bicycle_dynamics

EXPLICIT = [m for m in INTEGRATORS if m not in ("backward_euler", "trapezoidal")]
SPEEDS = (0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 5.0, 10.0, 20.0)


def _lateral_growth(method: str, vx, steer, h: float, n: int = 1200) -> np.ndarray:
    """Per car: max |(v_y, r) - steady state| over n steps from a 0.1 perturbation, / 0.1."""
    vx, steer = np.broadcast_arrays(np.atleast_1d(vx).astype(float), np.atleast_1d(steer))
    x0 = np.zeros((vx.size, 6))
    x0[:, 3] = vx
    steady = integrate("backward_euler", x0, steer, 0.5, 200)  # A-stable: converges
    start = steady.copy()
    start[:, 4:] += 0.1
    with np.errstate(all="ignore"):
        traj = integrate(method, start, steer, h, n, return_trajectory=True)[..., 4:]
        dev = np.abs(traj - steady[:, 4:]).max(axis=(0, 2)) / 0.1
    return np.where(np.isfinite(dev), dev, np.inf)


def test_lateral_matrix_is_the_models_jacobian() -> None:
    for vx in SPEEDS:
        x = np.array([0.0, 0.0, 0.3, vx, 0.2, 0.1])
        eps = 1e-6
        cols = []
        for k in (4, 5):
            dx = np.zeros(6)
            dx[k] = eps
            diff = bicycle_dynamics(x + dx, 0.2) - bicycle_dynamics(x - dx, 0.2)
            cols.append(diff[4:] / (2 * eps))
        np.testing.assert_allclose(np.array(cols).T, lateral_matrix(vx, 0.2), rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("method", EXPLICIT)
def test_diverges_just_above_and_bounded_just_below_at_every_speed(method: str) -> None:
    lim = speed_range_limit(method)
    assert 0 < lim.substep < 1
    assert _lateral_growth(method, lim.speed, lim.steer, 1.03 * lim.substep)[0] > 1e3
    vx, steer = np.meshgrid([*SPEEDS, lim.speed], [0.0, DEFAULT_PARAMS.max_steer])
    growth = _lateral_growth(method, vx.ravel(), steer.ravel(), 0.97 * lim.substep)
    assert np.all(growth < 10), growth


def test_binding_speed_is_in_the_blend_band() -> None:
    # eigenvalues grow like C_alpha / (m v) as the speed falls, until the kinematic blend takes
    # over: the binding speed is neither 0 nor the top speed
    lim = speed_range_limit("rk4")
    p = DEFAULT_PARAMS
    assert p.kinematic_speed_low < lim.speed < p.kinematic_speed_high
    assert (
        lim.substep
        < max_stable_substep("rk4", v_max=0.5)
        == pytest.approx(2.785293563 * p.kinematic_relaxation_time, rel=1e-6)
    )  # RK4 real interval x tau


def test_default_limits() -> None:
    # the README's figures
    quoted = {
        "euler": 0.0411,
        "rk3": 0.0517,
        "rk4": 0.0573,
        "rk6": 0.0587,
        "dopri5": 0.0680,
        "ab4": 0.0062,
    }
    for method, value in quoted.items():
        assert max_stable_substep(method) == pytest.approx(value, abs=6e-5), method
    assert speed_range_limit("rk4").speed == pytest.approx(2.51, abs=0.01)
    assert max_stable_substep("rk4", VehicleParams(mass=900.0)) == pytest.approx(0.0425, abs=1e-4)
    assert max_stable_substep("rk4") > 0.05  # the default substep is stable


@pytest.mark.parametrize("method", ["backward_euler", "trapezoidal"])
def test_a_stable_methods_have_no_limit(method: str) -> None:
    assert max_stable_substep(method) == math.inf


def test_limit_shrinks_with_stiffer_tyres_and_is_cached() -> None:
    stiff = VehicleParams(cornering_stiffness_front=160_000.0, cornering_stiffness_rear=160_000.0)
    assert max_stable_substep("rk4", stiff) < max_stable_substep("rk4")
    before = speed_range_limit.cache_info().hits
    for _ in range(3):
        max_stable_substep("ab4", stiff, 15.0)
    assert speed_range_limit.cache_info().hits >= before + 2


def test_bounded_minimum_finds_interior_and_end_minima() -> None:
    from scipy.optimize import minimize_scalar

    cases = [
        (lambda x: (x - 1.3) ** 2 + 0.5, 0.0, 5.0, 1.3),
        (lambda x: abs(x - 0.7), 0.0, 1.0, 0.7),  # a kink: golden-section steps only
        (lambda x: math.cos(x), 2.0, 5.0, math.pi),
        (lambda x: x, 2.0, 3.0, 2.0),  # minimum at an end
        (lambda x: -x * x, -1.0, 0.5, -1.0),
    ]
    for f, a, b, x_min in cases:
        x, fx = bounded_minimum(f, a, b, xatol=1e-6)
        assert a <= x <= b
        assert abs(x - x_min) < 1e-5
        assert fx == f(x)
        ref = minimize_scalar(f, bounds=(a, b), method="bounded", options={"xatol": 1e-6})
        assert abs(x - ref.x) < 1e-5 and fx <= ref.fun + 1e-9


def test_bounded_minimum_refuses_a_bad_interval() -> None:
    for a, b in [(1.0, 0.0), (0.0, math.inf), (math.nan, 1.0)]:
        with pytest.raises(ValueError, match="bounded_minimum"):
            bounded_minimum(lambda x: x, a, b)


def test_refinement_matches_the_former_scipy_values() -> None:
    # (method, params, v_max) -> (substep, binding speed) from scipy's bounded minimize_scalar
    # (xatol 1e-6), which the refinement used before bounded_minimum replaced it
    stiff = VehicleParams(cornering_stiffness_front=160_000.0, cornering_stiffness_rear=160_000.0)
    old = [
        ("euler", DEFAULT_PARAMS, None, 0.04112011347997625, 2.5075493795323767),
        ("rk3", DEFAULT_PARAMS, None, 0.05166218648839952, 2.507549379530787),
        ("rk4", DEFAULT_PARAMS, None, 0.05726579370112131, 2.507549379542255),
        ("rk6", DEFAULT_PARAMS, None, 0.05872176265699143, 2.50754937952661),
        ("dopri5", DEFAULT_PARAMS, None, 0.06798322348717464, 2.5075493795434007),
        ("ab4", DEFAULT_PARAMS, None, 0.006168017022002614, 2.507549379606661),
        ("rk4", VehicleParams(mass=900.0), None, 0.04245780254417674, 2.5931361347021347),
        ("ab4", stiff, 15.0, 0.00313107875893151, 2.6449415138757097),
    ]
    for method, params, v_max, substep, speed in old:
        lim = speed_range_limit(method, params, v_max)
        assert lim.substep == pytest.approx(substep, rel=1e-12, abs=0.0), method
        assert lim.speed == pytest.approx(speed, abs=1e-6), method


def test_import_dsbp_env_does_not_import_scipy_optimize() -> None:
    code = "import sys, dsbp_env; print('scipy.optimize' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
