"""``GroupDynamics``: the bicycle right-hand side of cars sharing ``VehicleParams``, inputs held.

A thin callable over the compiled model of ``dsbp_env.vehicle.model`` (the one implementation
of the equations of ``dsbp_env.vehicle.dynamics``): ``set_inputs`` folds the held steer angles
into coefficient rows once, each call evaluates the kernel.
"""

from __future__ import annotations

import numpy as np

from dsbp_env._util.types import FloatArray
from dsbp_env.vehicle.model import batch_coefficients, batch_rhs, heading_trig, param_row
from dsbp_env.vehicle.params import VehicleParams


class GroupDynamics:
    """Callable ``f(x (n, 6)) -> dx/dt (n, 6)`` for ``n`` cars with the same ``params``.

    ``substep`` [s] is kept for API compatibility (the kernel needs no hint).
    """

    def __init__(self, params: VehicleParams, substep: float = 0.05) -> None:
        self.params = params
        self._row = param_row(params)
        self._prm = self._row[None]
        self._co = np.zeros((0, 7))
        self._accel = np.zeros(0)

    def set_inputs(
        self, steer: FloatArray, accel: FloatArray, vx: FloatArray | None = None
    ) -> None:
        """Hold steer angles ``delta`` [rad] and accelerations [m/s^2] ``(n,)`` for a substep."""
        steer = np.ascontiguousarray(steer, dtype=np.float64)
        self._prm = np.ascontiguousarray(np.broadcast_to(self._row, (steer.shape[0], 11)))
        self._co = batch_coefficients(steer, self._prm)
        self._accel = np.ascontiguousarray(accel, dtype=np.float64)

    def __call__(self, x: FloatArray) -> FloatArray:
        """Time derivative of the states ``x`` ``(n, 6)`` under the held inputs."""
        x = np.ascontiguousarray(x, dtype=np.float64)
        return batch_rhs(x, *heading_trig(x), self._co, self._accel, self._prm)
