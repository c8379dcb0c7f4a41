"""Adaptive Dormand-Prince 5(4) with error control against scipy's DOP853."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from dsbp_env.integrators import integrate_adaptive, solve_dopri5_adaptive
from dsbp_env.vehicle import bicycle_dynamics

X0 = np.array([[0.0, 0.0, 0.0, 15.0, 0.0, 0.0]])
STEER = math.pi / 4


@pytest.fixture(scope="module")
def reference() -> np.ndarray:
    sol = solve_ivp(
        lambda _t, y: bicycle_dynamics(y[None], STEER)[0],
        (0.0, 3.0),
        X0[0],
        method="DOP853",
        rtol=1e-12,
        atol=1e-12,
    )
    return sol.y[:, -1]


def test_error_follows_tolerance(reference: np.ndarray) -> None:
    errors, steps = [], []
    for rtol in (1e-4, 1e-6, 1e-8):
        res = solve_dopri5_adaptive(X0, STEER, 3.0, rtol=rtol, atol=rtol * 1e-3)
        assert res.t[0] == 0.0 and res.t[-1] == 3.0 and np.all(np.diff(res.t) > 0)
        assert res.states.shape == (res.t.size, 1, 6)
        errors.append(np.max(np.abs(res.final[0] - reference)))
        steps.append(res.n_accepted)
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 1e-6
    assert steps[0] < steps[1] < steps[2]


def test_step_grows_once_transient_decays() -> None:
    res = solve_dopri5_adaptive(X0, STEER, 3.0, rtol=1e-6, atol=1e-9)
    dt = np.diff(res.t)
    assert dt[-5:-1].mean() > 3 * dt[:4].mean()
    assert res.n_rhs == 1 + 6 * (res.n_accepted + res.n_rejected)  # FSAL


def test_exponential_decay_exact_to_tolerance() -> None:
    lam = -np.array([1.0, 2.0, 5.0])
    res = integrate_adaptive(lambda x: x * lam, np.ones((1, 3)), 2.0, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(res.final[0], np.exp(2.0 * lam), rtol=1e-7)


def test_batch_shares_steps_and_matches_rows() -> None:
    states = np.repeat(X0, 3, axis=0)
    steer = np.array([0.1, -0.2, 0.4])
    res = solve_dopri5_adaptive(states, steer, 1.0, rtol=1e-9, atol=1e-12)
    for i in range(3):
        one = solve_dopri5_adaptive(states[i : i + 1], steer[i], 1.0, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(res.final[i], one.final[0], atol=1e-7)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"rtol": 0.0}, "rtol must be finite and > 0"),
        ({"atol": math.nan}, "atol must be finite"),
        ({"t_end": -1.0}, "t_end must be finite and > 0"),
    ],
)
def test_bad_input(kwargs: dict, match: str) -> None:
    args = {"states": X0, "steer": 0.1, "t_end": 1.0}
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        solve_dopri5_adaptive(**args)


def test_max_steps_is_reported() -> None:
    with pytest.raises(RuntimeError, match="more than 5 steps"):
        integrate_adaptive(
            lambda x: -x, np.ones((1, 1)), 100.0, rtol=1e-12, atol=1e-14, max_steps=5
        )
