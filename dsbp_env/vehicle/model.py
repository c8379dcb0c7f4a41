"""The one compiled bicycle model: parameter rows, held-input coefficients, right-hand side.

Every user of the vehicle model (the environment's batched core, ``bicycle_dynamics`` and so
the planners' propagator and the integrator study) evaluates these numba kernels; the
equations are those of ``dsbp_env.vehicle.dynamics`` (its docstring is the specification).

Per car the steer angle ``delta`` and the acceleration are held over a substep, so everything
that depends only on ``delta`` is folded once into a coefficient tuple (``coefficients``):
the lateral dynamics read ``d(v_y, r)/dt = A (v_y, r) / v + b - (v_x r, 0)`` with ``A = (a11,
a12; a21, a22)`` and ``b = (b1, b2)``, plus the kinematic curvature ``tan(delta) / L``.
Above ``kinematic_speed_high`` the evaluation is exactly the dynamic bicycle; below it, the
kinematic right-hand side is blended in with the smoothstep weight.

The kernels take and return scalars and tuples (no array views in the per-car loops, which
would cost a reference count each); ``derivative`` is the one place the equations are written.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from dsbp_env.jit import empty, jit, max_of, min_of
from dsbp_env.vehicle.params import VehicleParams

# Parameter row of one car (``param_row``).
P_MASS, P_IZ, P_LF, P_LR, P_CF, P_CR, P_INV_L, P_LO, P_HI, P_INV_SPAN, P_INV_TAU = range(11)
N_PARAMS = 11
# Coefficient row of one car under a held steer angle (``set_coefficients``).
C_A11, C_A12, C_A21, C_A22, C_B1, C_B2, C_CURV = range(7)
N_COEFFS = 7


def param_row(params: VehicleParams) -> NDArray[np.float64]:
    """The ``(N_PARAMS,)`` float64 row of ``params`` the kernels read."""
    p = params
    return np.array(
        [
            p.mass,
            p.yaw_inertia,
            p.lf,
            p.lr,
            p.cornering_stiffness_front,
            p.cornering_stiffness_rear,
            1.0 / p.wheelbase,
            p.kinematic_speed_low,
            p.kinematic_speed_high,
            1.0 / (p.kinematic_speed_high - p.kinematic_speed_low),
            1.0 / p.kinematic_relaxation_time,
        ]
    )


@jit
def coefficients(steer: float, prm: NDArray[np.float64], p: int) -> tuple[float, ...]:
    """The held-steer coefficients (``C_*`` order) of the car with parameter row ``prm[p]``."""
    m, iz, lf, lr, cr = prm[p, P_MASS], prm[p, P_IZ], prm[p, P_LF], prm[p, P_LR], prm[p, P_CR]
    cfc = prm[p, P_CF] * math.cos(steer)  # C_af cos(delta)
    cfd = cfc * steer
    return (
        cfc * (-1.0 / m) - cr / m,
        cfc * (-lf / m) + cr * lr / m,
        cfc * (-lf / iz) + cr * lr / iz,
        cfc * (-lf * lf / iz) - cr * lr * lr / iz,
        cfd * (1.0 / m),
        cfd * (lf / iz),
        math.tan(steer) * prm[p, P_INV_L],
    )


@jit
def blend_params(prm: NDArray[np.float64], p: int) -> tuple[float, float, float, float, float]:
    """``(kinematic_speed_low, kinematic_speed_high, 1 / span, 1 / tau, L_r)`` of row ``p``."""
    return (prm[p, P_LO], prm[p, P_HI], prm[p, P_INV_SPAN], prm[p, P_INV_TAU], prm[p, P_LR])


@jit
def derivative(
    vx: float,
    vy: float,
    r: float,
    c: float,
    s: float,
    accel: float,
    co: tuple[float, ...],
    bp: tuple[float, float, float, float, float],
) -> tuple[float, float, float, float, float, float]:
    """``dx/dt`` of one car: speeds ``vx, vy`` [m/s], yaw rate ``r``, heading ``cos``/``sin``,
    acceleration, held-steer coefficients ``co`` and ``bp = blend_params(...)``."""
    lo, hi, inv_span, inv_tau, lr = bp
    dynamic_only = vx >= hi
    inv_v = 1.0 / vx if dynamic_only else 1.0 / max_of(vx, lo)
    dvy = (co[C_A11] * vy + co[C_A12] * r) * inv_v + co[C_B1] - vx * r
    dr = (co[C_A21] * vy + co[C_A22] * r) * inv_v + co[C_B2]
    if not dynamic_only:
        u = min_of(max_of((vx - lo) * inv_span, 0.0), 1.0)
        w = u * u * (3.0 - 2.0 * u)
        curv = co[C_CURV]
        curv_a = curv * accel
        r_kin = vx * curv
        dr_kin = (r_kin - r) * inv_tau + curv_a
        dvy_kin = (lr * r_kin - vy) * inv_tau + lr * curv_a
        dvy = w * dvy + (1.0 - w) * dvy_kin
        dr = w * dr + (1.0 - w) * dr_kin
    return (vx * c - vy * s, vx * s + vy * c, r, accel, dvy, dr)


@jit
def batch_coefficients(steer: NDArray[np.float64], prm: NDArray[np.float64]) -> NDArray[np.float64]:
    """Coefficient rows ``(n, N_COEFFS)`` of ``n`` cars with parameter rows ``prm (n, P)``."""
    n = steer.shape[0]
    co = empty((n, N_COEFFS), np.float64)
    for i in range(n):
        row = coefficients(steer[i], prm, i)
        for k in range(N_COEFFS):
            co[i, k] = row[k]
    return co


@jit
def batch_rhs(
    x: NDArray[np.float64],
    cos_th: NDArray[np.float64],
    sin_th: NDArray[np.float64],
    co: NDArray[np.float64],
    accel: NDArray[np.float64],
    prm: NDArray[np.float64],
) -> NDArray[np.float64]:
    """``dx/dt`` ``(n, 6)`` of states ``x (n, 6)`` (heading trig ``(n,)``, coefficient rows
    ``co``, accelerations ``(n,)``, parameter rows ``prm (n, P)``)."""
    n = x.shape[0]
    out = empty((n, 6), np.float64)
    for i in range(n):
        ci = (co[i, 0], co[i, 1], co[i, 2], co[i, 3], co[i, 4], co[i, 5], co[i, 6])
        d = derivative(
            x[i, 3], x[i, 4], x[i, 5], cos_th[i], sin_th[i], accel[i], ci, blend_params(prm, i)
        )
        for k in range(6):
            out[i, k] = d[k]
    return out


@jit
def uniform_rhs(
    x: NDArray[np.float64],
    cos_th: NDArray[np.float64],
    sin_th: NDArray[np.float64],
    steer: NDArray[np.float64],
    accel: NDArray[np.float64],
    prm: NDArray[np.float64],
) -> NDArray[np.float64]:
    """``dx/dt`` ``(n, 6)`` of ``n`` cars sharing one parameter row ``prm (1, P)``;
    ``steer`` and ``accel`` are ``(n,)`` or ``(1,)`` (one value for every car)."""
    n = x.shape[0]
    out = empty((n, 6), np.float64)
    one_steer = steer.shape[0] == 1
    one_accel = accel.shape[0] == 1
    bp = blend_params(prm, 0)
    co = coefficients(steer[0], prm, 0)
    for i in range(n):
        if not one_steer:
            co = coefficients(steer[i], prm, 0)
        d = derivative(
            x[i, 3],
            x[i, 4],
            x[i, 5],
            cos_th[i],
            sin_th[i],
            accel[0] if one_accel else accel[i],
            co,
            bp,
        )
        for k in range(6):
            out[i, k] = d[k]
    return out


def heading_trig(x: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``cos``, ``sin`` ``(n,)`` of the headings of states ``x (n, 6)`` (NumPy, vectorised)."""
    theta = x[:, 2]
    return np.cos(theta), np.sin(theta)
