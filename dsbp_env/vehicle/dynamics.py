"""Dynamic bicycle model with linear tire forces, blended to the kinematic bicycle at low speed.

State order (the last axis of every state array): ``(X, Y, theta, v_x, v_y, r)``
— position of the centre of gravity [m], heading [rad], longitudinal and lateral body
velocity [m/s], yaw rate [rad/s].

With no longitudinal tire force (``F_xf = F_xr = 0``: the paper holds ``v_x`` constant) the
model is::

    Xdot   = v_x cos(theta) - v_y sin(theta)
    Ydot   = v_x sin(theta) + v_y cos(theta)
    thdot  = r
    v_xdot = a                                   (0 in the paper; the env's acceleration input)
    v_ydot = (F_yf cos(delta) + F_yr) / m - v_x r
    rdot   = (L_f F_yf cos(delta) - L_r F_yr) / I_z
    F_yf = -C_af alpha_f,  F_yr = -C_ar alpha_r
    alpha_f = (v_y + L_f r) / v_x - delta,  alpha_r = (v_y - L_r r) / v_x

Corrections to the seed paper's equations (its LaTeX draft has typos):

1. ``alpha_r``'s denominator is ``v_x``, not ``v_y``, and its yaw term uses ``L_r``, not ``L_f``.
2. The reduced ``rdot`` equation lost a closing parenthesis and its ``- F_xf sin(delta)`` term;
   with ``F_xf = 0`` it reads ``(L_f F_yf cos(delta) - L_r F_yr) / I_z`` as above.
3. The reduced ``v_ydot`` keeps the ``- F_xf sin(delta) / m`` term of the full model in the
   paper; it is zero here because ``F_xf = 0``.

Low speed. The slip angles divide by ``v_x``. Below ``params.kinematic_speed_low`` the lateral
states follow the kinematic bicycle instead: ``r -> v_x tan(delta) / L`` and
``v_y -> L_r r`` (the velocity of the centre of gravity of a car whose rear axle does not slip),
reached by first-order relaxation with time constant ``params.kinematic_relaxation_time`` plus
the exact derivative of those values under acceleration. Between ``kinematic_speed_low`` and
``kinematic_speed_high`` the two right-hand sides are blended with a C1 smoothstep weight; above
it the model is exactly the dynamic bicycle. The dynamic branch divides by
``max(v_x, kinematic_speed_low)``, so ``v_x = 0`` is valid and never produces NaN.

Reverse (``v_x < 0``, only with ``params.max_reverse_speed > 0``). The blend weight is 0 below
``kinematic_speed_low``, so backwards the model is the kinematic bicycle: ``r -> v_x tan(delta)
/ L`` (a positive steer turns the car clockwise while it backs up) and ``v_y -> L_r r``. Its
lateral matrix is ``-I / kinematic_relaxation_time``, the same as at rest, so the stability
rule over ``0 .. max_speed`` (``dsbp_env.integrators.speed_range``) covers reverse too.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dsbp_env.vehicle.model import heading_trig, param_row, uniform_rhs
from dsbp_env.vehicle.params import DEFAULT_PARAMS, VehicleParams

STATE_DIM = 6
STATE_NAMES = ("X", "Y", "theta", "v_x", "v_y", "r")
X, Y, THETA, VX, VY, R = range(STATE_DIM)


def _check_states(states: ArrayLike) -> NDArray[np.float64]:
    arr = np.asarray(states, dtype=np.float64)
    if arr.ndim == 0 or arr.shape[-1] != STATE_DIM:
        raise ValueError(
            f"states must have shape (N, {STATE_DIM}) ordered {STATE_NAMES}, got shape {arr.shape}"
        )
    return arr


def dynamic_weight(vx: NDArray[np.float64], params: VehicleParams) -> NDArray[np.float64]:
    """Weight of the dynamic model in the blend: 0 below the low threshold, 1 above the high."""
    lo, hi = params.kinematic_speed_low, params.kinematic_speed_high
    u = (vx - lo) / (hi - lo)
    u = np.clip(u, 0.0, 1.0)
    return u * u * (3.0 - 2.0 * u)


@lru_cache(maxsize=64)
def _param_row(params: VehicleParams) -> NDArray[np.float64]:
    row = param_row(params)[None]  # (1, P)
    row.setflags(write=False)
    return row


def bicycle_dynamics(
    states: ArrayLike,
    steer: ArrayLike,
    params: VehicleParams = DEFAULT_PARAMS,
    accel: ArrayLike | None = None,
) -> NDArray[np.float64]:
    """Time derivatives of a batch of states ``(N, 6)`` under steer angles ``delta`` [rad].

    ``steer`` (and the optional longitudinal acceleration ``accel`` [m/s^2]; default 0, the
    paper's constant-speed model) broadcast against ``states[..., 0]``. Returns an array with
    the shape of the broadcast. Evaluated by the compiled kernel of ``dsbp_env.vehicle.model``
    (the one implementation of the model, shared with the environment's core).
    """
    x = _check_states(states)
    delta = np.asarray(steer, dtype=np.float64)
    acc = _ZERO if accel is None else np.asarray(accel, dtype=np.float64)
    n = x.shape[0] if x.ndim == 2 else -1
    if n >= 0 and delta.shape in ((), (n,)) and acc.shape in ((), (n,)):  # the common case
        xc = np.ascontiguousarray(x)
        return uniform_rhs(
            xc, *heading_trig(xc), delta.reshape(-1), acc.reshape(-1), _param_row(params)
        )
    lead = np.broadcast_shapes(x.shape[:-1], delta.shape, acc.shape)
    flat = np.ascontiguousarray(np.broadcast_to(x, (*lead, STATE_DIM))).reshape(-1, STATE_DIM)
    m = flat.shape[0]
    d = np.ascontiguousarray(np.broadcast_to(delta, lead)).reshape(m)
    a = np.ascontiguousarray(np.broadcast_to(acc, lead)).reshape(m)
    return uniform_rhs(flat, *heading_trig(flat), d, a, _param_row(params)).reshape(
        *lead, STATE_DIM
    )


_ZERO = np.zeros(())


def steady_state_yaw_rate(vx: float, steer: float, params: VehicleParams = DEFAULT_PARAMS) -> float:
    """Linear understeer-gradient steady yaw rate ``r = v delta / (L + K_us v^2)`` [rad/s]."""
    return vx * steer / (params.wheelbase + params.understeer_gradient * vx * vx)


def lateral_jacobian(
    vx: float, steer: float = 0.0, params: VehicleParams = DEFAULT_PARAMS
) -> NDArray[np.float64]:
    """2x2 matrix A of the lateral dynamics d(v_y, r)/dt = A (v_y, r) + b(delta) at speed vx.

    The front stiffness enters as ``C_af cos(delta)``. Above ``kinematic_speed_high`` the lateral
    subsystem is exactly linear, so A's eigenvalues decide explicit-integrator stability (the
    integrator study quotes them).
    """
    p = params
    cf = p.cornering_stiffness_front * np.cos(steer)
    cr, m, iz = p.cornering_stiffness_rear, p.mass, p.yaw_inertia
    v = max(float(vx), p.kinematic_speed_low)
    return np.array(
        [
            [-(cf + cr) / (m * v), -(p.lf * cf - p.lr * cr) / (m * v) - v],
            [-(p.lf * cf - p.lr * cr) / (iz * v), -(p.lf**2 * cf + p.lr**2 * cr) / (iz * v)],
        ]
    )
