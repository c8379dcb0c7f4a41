"""The bicycle right-hand side specialised for one group of cars sharing ``VehicleParams``.

``GroupDynamics`` evaluates exactly the equations of ``dsbp_env.vehicle.dynamics.bicycle_dynamics``
(dynamic linear-tire bicycle, blended to the kinematic bicycle at low speed), rearranged for the
environment's hot loop: everything that depends only on the inputs held over a substep (steer
angle and acceleration) is computed once per substep by ``set_inputs``, so one evaluation costs a
few NumPy calls. The lateral dynamics are written as ``d(v_y, r)/dt = A (v_y, r) / v + b - (v_x r,
0)`` with ``A`` and ``b`` per car. The kinematic branch is only evaluated when some car is below
``kinematic_speed_high`` (above it the blend weight is exactly 1). The tests check the result
against ``bicycle_dynamics`` to round-off.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from dsbp_env.vehicle.params import VehicleParams

FloatArray = NDArray[np.float64]


class GroupDynamics:
    """Callable ``f(x (n, 6)) -> dx/dt (n, 6)`` for ``n`` cars with the same ``params``.

    ``substep`` [s] is the step length used by the optional low-speed check of ``set_inputs``.
    """

    def __init__(self, params: VehicleParams, substep: float = 0.05) -> None:
        self.params = params
        self._h_hint = float(substep)  # substep [s] assumed by the set_inputs(vx=...) check
        self._steer_key = b""
        self._dynamic_only: bool | None = None
        p = params
        self._m, self._iz = p.mass, p.yaw_inertia
        self._lf, self._lr = p.lf, p.lr
        self._cf, self._cr = p.cornering_stiffness_front, p.cornering_stiffness_rear
        self._inv_l = 1.0 / p.wheelbase
        self._lo, self._hi = p.kinematic_speed_low, p.kinematic_speed_high
        self._inv_span = 1.0 / (p.kinematic_speed_high - p.kinematic_speed_low)
        self._inv_tau = 1.0 / p.kinematic_relaxation_time
        zero = np.zeros(0)
        self._accel = self._a11 = self._a12 = self._a21 = self._a22 = zero
        self._b1 = self._b2 = self._curv = self._curv_a = zero

    def set_inputs(self, steer: FloatArray, accel: FloatArray, vx: FloatArray | None = None
                   ) -> None:
        """Hold steer angles ``delta`` [rad] and accelerations [m/s^2] ``(n,)`` for a substep.

        ``vx`` (the speeds at the start of the substep), if given, lets the evaluation skip
        the kinematic blend when every car stays above ``kinematic_speed_high`` over the
        substep (``v_x`` changes linearly, at ``accel``); without it the check runs per call.
        """
        key = steer.tobytes()
        if key != self._steer_key:  # steer-only coefficients, reused while the steer holds
            self._steer_key = key
            m, iz, lf, lr, cr = self._m, self._iz, self._lf, self._lr, self._cr
            cfc = self._cf * np.cos(steer)  # C_af cos(delta)
            self._a11 = cfc * (-1.0 / m) - cr / m
            self._a12 = cfc * (-lf / m) + cr * lr / m
            self._a21 = cfc * (-lf / iz) + cr * lr / iz
            self._a22 = cfc * (-lf * lf / iz) - cr * lr * lr / iz
            cfd = cfc * steer
            self._b1 = cfd * (1.0 / m)
            self._b2 = cfd * (lf / iz)
            self._curv = np.tan(steer) * self._inv_l
        self._curv_a = self._curv * accel
        self._accel = accel
        if vx is None:
            self._dynamic_only = None
        else:
            v_end = vx + accel * self._h_hint
            self._dynamic_only = bool(min(vx.min(), v_end.min()) >= self._hi + 1e-6)

    def __call__(self, x: FloatArray) -> FloatArray:
        """Time derivative of the states ``x`` ``(n, 6)`` under the held inputs."""
        theta, vx, vy, r = x[:, 2], x[:, 3], x[:, 4], x[:, 5]
        c, s = np.cos(theta), np.sin(theta)
        dynamic_only = self._dynamic_only
        if dynamic_only is None:
            dynamic_only = bool(vx.min() >= self._hi)
        # v_x >= kinematic_speed_high > kinematic_speed_low needs no floor (same values)
        inv_v = 1.0 / vx if dynamic_only else 1.0 / np.maximum(vx, self._lo)
        dvy = (self._a11 * vy + self._a12 * r) * inv_v + self._b1 - vx * r
        dr = (self._a21 * vy + self._a22 * r) * inv_v + self._b2
        if not dynamic_only:
            u = np.clip((vx - self._lo) * self._inv_span, 0.0, 1.0)
            w = u * u * (3.0 - 2.0 * u)
            r_kin = vx * self._curv
            dr_kin = (r_kin - r) * self._inv_tau + self._curv_a
            dvy_kin = (self._lr * r_kin - vy) * self._inv_tau + self._lr * self._curv_a
            dvy = w * dvy + (1.0 - w) * dvy_kin
            dr = w * dr + (1.0 - w) * dr_kin
        # (6, n) built in one call, returned as its (n, 6) transpose (a view).
        return np.array((vx * c - vy * s, vx * s + vy * c, r, self._accel, dvy, dr)).T
