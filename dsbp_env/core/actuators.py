"""Actuator models of the environment's cars (vectorised over the batch).

* Steering: the steer angle ``delta`` moves toward the commanded angle at most
  ``max_steer_rate * h`` per substep of length ``h`` and is held over the substep.
* Speed: a dead-beat speed controller picks the acceleration that would reach the commanded
  speed within the substep, clipped to ``[-max_brake, max_accel]``; it is held over the substep,
  so ``v_x`` approaches the command at the actuator limit and never overshoots it.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def rate_limited_steer(
    steer: FloatArray, command: FloatArray, max_step: FloatArray, min_step: FloatArray
) -> FloatArray:
    """Steer angles [rad] after one substep: ``steer`` moved toward ``command`` by at most
    ``max_step`` (``min_step = -max_step``, passed precomputed)."""
    return steer + np.minimum(np.maximum(command - steer, min_step), max_step)


def speed_control_accel(
    vx: FloatArray,
    command: FloatArray,
    inv_h: float,
    min_accel: FloatArray,
    max_accel: FloatArray,
) -> FloatArray:
    """Acceleration [m/s^2] driving ``vx`` toward ``command`` within ``[min_accel, max_accel]``
    (``min_accel = -max_brake``), held for the substep ``h = 1 / inv_h``."""
    return np.minimum(np.maximum((command - vx) * inv_h, min_accel), max_accel)
