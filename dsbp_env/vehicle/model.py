"""The one compiled bicycle model: parameter rows, held-input coefficients, right-hand side.

Every user of the vehicle model (the environment's batched core, ``bicycle_dynamics`` and so
the planners' propagator and the integrator study) evaluates these numba kernels; the
equations are those of ``dsbp_env.vehicle.dynamics`` (its docstring is the specification).

Per car the steer angle ``delta`` and the acceleration are held over a substep, so everything
that depends only on ``delta`` is folded once into a coefficient row (``set_coefficients``):
the lateral dynamics read ``d(v_y, r)/dt = A (v_y, r) / v + b - (v_x r, 0)`` with ``A = (a11,
a12; a21, a22)`` and ``b = (b1, b2)``, plus the kinematic curvature ``tan(delta) / L``.
Above ``kinematic_speed_high`` the evaluation is exactly the dynamic bicycle; below it, the
kinematic right-hand side is blended in with the smoothstep weight.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from dsbp_env.jit import jit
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
    return np.array([
        p.mass, p.yaw_inertia, p.lf, p.lr, p.cornering_stiffness_front,
        p.cornering_stiffness_rear, 1.0 / p.wheelbase, p.kinematic_speed_low,
        p.kinematic_speed_high, 1.0 / (p.kinematic_speed_high - p.kinematic_speed_low),
        1.0 / p.kinematic_relaxation_time,
    ])


@jit
def set_coefficients(steer: float, prm: NDArray[np.float64], co: NDArray[np.float64]) -> None:
    """Fill ``co`` (``N_COEFFS``,) with the held-steer coefficients of one car."""
    m, iz, lf, lr, cr = prm[P_MASS], prm[P_IZ], prm[P_LF], prm[P_LR], prm[P_CR]
    cfc = prm[P_CF] * math.cos(steer)  # C_af cos(delta)
    co[C_A11] = cfc * (-1.0 / m) - cr / m
    co[C_A12] = cfc * (-lf / m) + cr * lr / m
    co[C_A21] = cfc * (-lf / iz) + cr * lr / iz
    co[C_A22] = cfc * (-lf * lf / iz) - cr * lr * lr / iz
    cfd = cfc * steer
    co[C_B1] = cfd * (1.0 / m)
    co[C_B2] = cfd * (lf / iz)
    co[C_CURV] = math.tan(steer) * prm[P_INV_L]


@jit
def rhs(x: NDArray[np.float64], co: NDArray[np.float64], accel: float,
        prm: NDArray[np.float64], out: NDArray[np.float64]) -> None:
    """``out = dx/dt`` (6,) of one car's state ``x`` (6,) under held coefficients ``co``."""
    theta, vx, vy, r = x[2], x[3], x[4], x[5]
    lo, hi = prm[P_LO], prm[P_HI]
    dynamic_only = vx >= hi
    inv_v = 1.0 / vx if dynamic_only else 1.0 / max(vx, lo)
    dvy = (co[C_A11] * vy + co[C_A12] * r) * inv_v + co[C_B1] - vx * r
    dr = (co[C_A21] * vy + co[C_A22] * r) * inv_v + co[C_B2]
    if not dynamic_only:
        u = min(max((vx - lo) * prm[P_INV_SPAN], 0.0), 1.0)
        w = u * u * (3.0 - 2.0 * u)
        curv = co[C_CURV]
        curv_a = curv * accel
        r_kin = vx * curv
        inv_tau = prm[P_INV_TAU]
        dr_kin = (r_kin - r) * inv_tau + curv_a
        dvy_kin = (prm[P_LR] * r_kin - vy) * inv_tau + prm[P_LR] * curv_a
        dvy = w * dvy + (1.0 - w) * dvy_kin
        dr = w * dr + (1.0 - w) * dr_kin
    c, s = math.cos(theta), math.sin(theta)
    out[0] = vx * c - vy * s
    out[1] = vx * s + vy * c
    out[2] = r
    out[3] = accel
    out[4] = dvy
    out[5] = dr


@jit
def batch_coefficients(steer: NDArray[np.float64], prm: NDArray[np.float64]
                       ) -> NDArray[np.float64]:
    """Coefficient rows ``(n, N_COEFFS)`` of ``n`` cars with parameter rows ``prm (n, P)``."""
    n = steer.shape[0]
    co = np.empty((n, N_COEFFS))
    for i in range(n):
        set_coefficients(steer[i], prm[i], co[i])
    return co


@jit
def batch_rhs(x: NDArray[np.float64], co: NDArray[np.float64], accel: NDArray[np.float64],
              prm: NDArray[np.float64]) -> NDArray[np.float64]:
    """``dx/dt`` ``(n, 6)`` of states ``x (n, 6)`` (coefficients ``co``, accelerations)."""
    n = x.shape[0]
    out = np.empty((n, 6))
    for i in range(n):
        rhs(x[i], co[i], accel[i], prm[i], out[i])
    return out


@jit
def uniform_rhs(x: NDArray[np.float64], steer: NDArray[np.float64],
                accel: NDArray[np.float64], prm: NDArray[np.float64]) -> NDArray[np.float64]:
    """``dx/dt`` ``(n, 6)`` of ``n`` cars sharing one parameter row ``prm`` (P,);
    ``steer`` and ``accel`` are ``(n,)`` or ``(1,)`` (one value for every car)."""
    n = x.shape[0]
    out = np.empty((n, 6))
    co = np.empty(N_COEFFS)
    one_steer = steer.shape[0] == 1
    one_accel = accel.shape[0] == 1
    if one_steer:
        set_coefficients(steer[0], prm, co)
    for i in range(n):
        if not one_steer:
            set_coefficients(steer[i], prm, co)
        rhs(x[i], co, accel[0] if one_accel else accel[i], prm, out[i])
    return out
