"""The integrator registry and `integrate`: contract, vectorisation and bad-input errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

import dsbp_env
from dsbp_env.integrators import (
    INTEGRATORS,
    ConvergenceError,
    Integrator,
    get_integrator,
    integrate,
    integrate_to,
    step_sequence,
    vehicle_rhs,
)
from dsbp_env.vehicle import VehicleParams

X0 = np.array([[0.0, 0.0, 0.0, 15.0, 0.0, 0.0]])


def test_names_and_public_exports() -> None:
    assert INTEGRATORS == (
        "euler",
        "backward_euler",
        "trapezoidal",
        "rk3",
        "rk4",
        "rk6",
        "dopri5",
        "ab4",
    )
    assert dsbp_env.INTEGRATORS is INTEGRATORS
    assert dsbp_env.integrate is integrate


@pytest.mark.parametrize("name", INTEGRATORS)
def test_get_integrator_fresh_instances(name: str) -> None:
    a, b = get_integrator(name), get_integrator(name)
    assert isinstance(a, Integrator) and a is not b
    assert a.name == name and a.order >= 1


def test_unknown_name_lists_valid_ones() -> None:
    with pytest.raises(ValueError, match=r"unknown integrator 'rk5'.*euler.*ab4"):
        get_integrator("rk5")
    with pytest.raises(ValueError, match="valid names"):
        integrate("RK4", X0, 0.1, 0.01, 3)


@pytest.mark.parametrize("name", INTEGRATORS)
def test_batch_matches_rows_and_shapes(name: str) -> None:
    """Vectorised over N: a batch equals its rows integrated one by one."""
    rng = np.random.default_rng(0)
    n = 5
    states = np.column_stack(
        [
            rng.uniform(-10, 10, n),
            rng.uniform(-10, 10, n),
            rng.uniform(-3, 3, n),
            rng.uniform(4, 20, n),
            rng.uniform(-0.5, 0.5, n),
            rng.uniform(-0.3, 0.3, n),
        ]
    )
    steer = rng.uniform(-0.5, 0.5, n)
    batch = integrate(name, states, steer, 0.02, 20)
    assert batch.shape == (n, 6)
    for i in range(n):
        single = integrate(name, states[i : i + 1], steer[i], 0.02, 20)
        np.testing.assert_allclose(batch[i], single[0], rtol=1e-9, atol=1e-9)
    traj = integrate(name, states, steer, 0.02, 20, return_trajectory=True)
    assert traj.shape == (21, n, 6)
    np.testing.assert_array_equal(traj[0], states)
    np.testing.assert_allclose(traj[-1], batch, rtol=1e-12, atol=1e-12)


def test_zero_steps_and_inputs_not_mutated() -> None:
    x = X0.copy()
    out = integrate("rk4", x, 0.1, 0.01, 0)
    np.testing.assert_array_equal(out, X0)
    integrate("rk4", x, 0.1, 0.01, 5)
    np.testing.assert_array_equal(x, X0)


def test_accel_changes_speed() -> None:
    out = integrate("rk4", X0, 0.0, 0.01, 100, accel=2.0)
    assert out[0, 3] == pytest.approx(17.0)
    assert out[0, 0] == pytest.approx(15.0 + 1.0)  # 15 t + a t^2 / 2


@pytest.mark.parametrize(
    ("kwargs", "exc", "match"),
    [
        ({"h": -0.1}, ValueError, "h must be finite and > 0"),
        ({"h": 0.0}, ValueError, "h must be finite and > 0"),
        ({"h": math.nan}, ValueError, "h must be finite"),
        ({"h": math.inf}, ValueError, "h must be finite"),
        ({"h": "0.1"}, TypeError, "h must be a real number"),
        ({"n_steps": -1}, ValueError, "n_steps must be >= 0"),
        ({"n_steps": 2.5}, TypeError, "n_steps must be an int"),
        ({"n_steps": True}, TypeError, "n_steps must be an int"),
        ({"states": np.zeros(6)}, ValueError, r"shape \(N, 6\).*states\[None\]"),
        ({"states": np.zeros((3, 5))}, ValueError, r"shape \(N, 6\)"),
        ({"states": np.array([[0, 0, 0, 15, np.nan, 0]])}, ValueError, "NaN or inf in rows"),
        ({"states": np.array([[0, 0, 0, np.inf, 0, 0]])}, ValueError, "NaN or inf"),
        ({"steer": np.nan}, ValueError, "steer contains NaN"),
        ({"steer": np.zeros(3)}, ValueError, r"steer must be a scalar or have shape \(1,\)"),
        ({"accel": np.inf}, ValueError, "accel contains NaN"),
        ({"params": {"mass": 1.0}}, TypeError, "params must be a VehicleParams"),
        ({"method": 4}, TypeError, "integrator name must be a str"),
    ],
)
def test_bad_input(kwargs: dict, exc: type[Exception], match: str) -> None:
    args = {"method": "rk4", "states": X0, "steer": 0.1, "h": 0.01, "n_steps": 3}
    args.update(kwargs)
    with pytest.raises(exc, match=match):
        integrate(**args)


def test_ab4_history_and_reset() -> None:
    f = vehicle_rhs(np.array([0.3]), VehicleParams())
    ab4, rk4 = get_integrator("ab4"), get_integrator("rk4")
    x = X0.copy()
    for _ in range(3):  # start-up steps are RK4 steps
        y_ab, y_rk = ab4.step(f, x, 0.01), rk4.step(f, x, 0.01)
        np.testing.assert_allclose(y_ab, y_rk, rtol=1e-14, atol=1e-15)
        x = y_ab
    fourth = ab4.step(f, x, 0.01)
    assert np.max(np.abs(fourth - rk4.step(f, x, 0.01))) > 1e-12  # now a true AB4 step
    ab4.reset()
    np.testing.assert_allclose(ab4.step(f, x, 0.01), rk4.step(f, x, 0.01), rtol=1e-14, atol=1e-15)
    # a state that does not continue the history restarts with RK4 on its own
    ab4b = get_integrator("ab4")
    for _ in range(4):
        ab4b.step(f, X0, 0.01)
    np.testing.assert_allclose(
        ab4b.step(f, X0, 0.01), rk4.step(f, X0, 0.01), rtol=1e-14, atol=1e-15
    )


def test_ab4_restart_on_step_change_keeps_accuracy() -> None:
    _, fine = integrate_to("rk4", X0, 0.3, 0.001, 1.0)
    t, traj = integrate_to("ab4", X0, 0.3, 0.015, 1.0)  # 66 steps + a 0.01 s RK4 step
    assert t[-1] == pytest.approx(1.0) and len(t) == 68
    np.testing.assert_allclose(traj[-1], fine[-1], atol=1e-4)


def test_step_sequence_partial_last_step() -> None:
    assert step_sequence(0.1, 3.0) == [0.1] * 30
    s = step_sequence(0.4, 3.0)
    assert len(s) == 8 and s[-1] == pytest.approx(0.2) and sum(s) == pytest.approx(3.0)


def test_newton_non_convergence_is_reported() -> None:
    f = vehicle_rhs(np.array([0.6]), VehicleParams())
    be = get_integrator("backward_euler")
    be.max_iter = 1  # one iteration cannot meet 1e-10 on the nonlinear heading terms
    be.reuse_jacobian = False
    with pytest.raises(ConvergenceError, match="did not converge in 1 iterations"):
        be.step(f, X0, 0.5)


def test_newton_accepts_exact_jacobian_and_counts_iterations() -> None:
    from dsbp_env.integrators import finite_difference_jacobian

    f = vehicle_rhs(np.array([0.2]), VehicleParams())
    calls = []

    def jac(y: np.ndarray) -> np.ndarray:
        calls.append(1)
        return finite_difference_jacobian(f, y)

    tr = get_integrator("trapezoidal")
    y1 = tr.step(f, X0, 0.1, jac=jac)
    y2 = get_integrator("trapezoidal").step(f, X0, 0.1)
    np.testing.assert_allclose(y1, y2, atol=1e-9)
    assert calls and 1 <= tr.last_iterations <= 5
    # the implicit equation is solved to the stated tolerance
    np.testing.assert_allclose(y1, X0 + 0.05 * (f(X0) + f(y1)), atol=1e-8)
