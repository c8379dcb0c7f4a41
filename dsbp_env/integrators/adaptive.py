"""Adaptive Dormand-Prince 5(4) with error control (one common step for the whole batch)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dsbp_env._util.types import FloatArray
from dsbp_env.integrators.base import RHS
from dsbp_env.integrators.rhs import vehicle_rhs
from dsbp_env.integrators.tableaus import DOPRI5
from dsbp_env.integrators.validation import check_input, check_params, check_states, check_step
from dsbp_env.vehicle.params import DEFAULT_PARAMS, VehicleParams


@dataclass(frozen=True)
class AdaptiveResult:
    """Output of :func:`integrate_adaptive`: accepted times and states plus cost counters."""

    t: FloatArray  # (M,) accepted times [s], t[0] = 0, t[-1] = t_end
    states: FloatArray  # (M, N, d) states at those times
    n_accepted: int  # accepted steps
    n_rejected: int  # rejected step attempts
    n_rhs: int  # right-hand-side evaluations

    @property
    def final(self) -> FloatArray:
        """States at ``t_end``, ``(N, d)``."""
        return self.states[-1]


def _error_norm(
    err: FloatArray, x: FloatArray, x_new: FloatArray, rtol: float, atol: float
) -> float:
    scale = atol + rtol * np.maximum(np.abs(x), np.abs(x_new))
    per_row = np.sqrt(np.mean((err / scale) ** 2, axis=1))
    return float(np.max(per_row)) if per_row.size else 0.0


def _checked_start(x0: ArrayLike, rtol: float, atol: float) -> NDArray[np.float64]:
    x = np.array(x0, dtype=np.float64)
    if x.ndim != 2:
        raise ValueError(f"x0 must have shape (N, d), got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError("x0 contains NaN or inf")
    for name, tol in (("rtol", rtol), ("atol", atol)):
        if not (math.isfinite(tol) and tol > 0.0):
            raise ValueError(f"{name} must be finite and > 0, got {tol!r}")
    return x


def _first_step(
    x: NDArray[np.float64],
    k1: NDArray[np.float64],
    t_end: float,
    rtol: float,
    atol: float,
    h0: float | None,
) -> float:
    """``h0``, or the Hairer-Norsett-Wanner starting step from the first derivative scale."""
    if h0 is not None:
        return min(check_step(h0, "h0"), t_end)
    sc = atol + rtol * np.abs(x)
    d0 = float(np.sqrt(np.mean((x / sc) ** 2)))
    d1 = float(np.sqrt(np.mean((k1 / sc) ** 2)))
    h = 0.01 * d0 / d1 if d0 > 1e-5 and d1 > 1e-5 else 1e-6
    return min(h, t_end)


def _dopri5_step(
    f: RHS, x: NDArray[np.float64], k1: NDArray[np.float64], h: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], list[NDArray[np.float64]]]:
    """One Dormand-Prince step: the 5th-order point, the error estimate and the stages."""
    assert DOPRI5.b_err is not None
    a, e = DOPRI5.a, DOPRI5.b - DOPRI5.b_err
    ks = [k1]
    for i in range(1, 7):
        xi = x + h * sum(a[i, j] * ks[j] for j in range(i) if a[i, j] != 0.0)
        ks.append(f(xi))
    # row 7 of A equals b (FSAL), so the last stage point is the 5th-order step
    err = h * sum(e[i] * ks[i] for i in range(7) if e[i] != 0.0)
    return xi, err, ks


def integrate_adaptive(
    f: RHS,
    x0: ArrayLike,
    t_end: float,
    rtol: float = 1e-6,
    atol: float = 1e-9,
    h0: float | None = None,
    max_steps: int = 100_000,
) -> AdaptiveResult:
    """Integrate ``dx/dt = f(x)`` from ``t = 0`` to ``t_end`` with Dormand-Prince 5(4).

    Local extrapolation (the 5th-order solution is kept); the embedded 4th-order solution gives
    the error estimate, measured as the RMS over components of ``err / (atol + rtol |x|)`` and
    the maximum over the batch, so all rows share one step. The step is accepted when that norm
    is <= 1 and changed by ``0.9 norm^(-1/5)`` clipped to [0.2, 5]. The last stage is reused
    as the next step's first (FSAL). Raises RuntimeError if ``max_steps`` is exceeded or the
    step underflows, ValueError for bad tolerances or a non-finite start.
    """
    x = _checked_start(x0, rtol, atol)
    t_end = check_step(t_end, "t_end")
    k1 = f(x)
    n_rhs = 1
    h = _first_step(x, k1, t_end, rtol, atol, h0)
    ts, xs = [0.0], [x.copy()]
    t, n_acc, n_rej = 0.0, 0, 0
    while t < t_end:
        if n_acc + n_rej >= max_steps:
            raise RuntimeError(f"integrate_adaptive: more than {max_steps} steps before t_end")
        if t + h > t_end or t_end - (t + h) < 1e-12 * t_end:
            h = t_end - t
        x_new, err, ks = _dopri5_step(f, x, k1, h)
        n_rhs += 6
        norm = _error_norm(err, x, x_new, rtol, atol) if np.all(np.isfinite(x_new)) else np.inf
        if norm <= 1.0:
            t = t_end if h == t_end - t else t + h
            x, k1 = x_new, ks[6]
            ts.append(t)
            xs.append(x.copy())
            n_acc += 1
            factor = 5.0 if norm == 0.0 else min(5.0, max(0.2, 0.9 * norm**-0.2))
        else:
            n_rej += 1
            factor = 0.2 if not np.isfinite(norm) else max(0.2, 0.9 * norm**-0.2)
        h *= factor
        if h < 1e-14 * max(1.0, t_end):
            raise RuntimeError(f"integrate_adaptive: step size underflow at t={t:.6g}")
    return AdaptiveResult(np.array(ts), np.stack(xs), n_acc, n_rej, n_rhs)


def solve_dopri5_adaptive(
    states: ArrayLike,
    steer: ArrayLike,
    t_end: float,
    params: VehicleParams = DEFAULT_PARAMS,
    accel: ArrayLike | None = None,
    rtol: float = 1e-6,
    atol: float = 1e-9,
) -> AdaptiveResult:
    """Adaptive Dormand-Prince 5(4) on the bicycle model with inputs held, to ``t_end`` [s]."""
    x = check_states(states)
    delta = check_input(steer, x.shape[0], "steer")
    assert delta is not None
    f = vehicle_rhs(delta, check_params(params), check_input(accel, x.shape[0], "accel"))
    return integrate_adaptive(f, x, t_end, rtol=rtol, atol=atol)
