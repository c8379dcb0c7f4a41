"""The compiled bookkeeping of ``DSBPVectorEnv.step`` around the core's kernels (one call
instead of a dozen small NumPy operations per step)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from dsbp_env._util.types import BoolArray, FloatArray
from dsbp_env.jit import jit


@jit
def hold_commands(
    actions: FloatArray,
    physical: FloatArray,
    acting: BoolArray,
    steer_command: FloatArray,
    speed_command: FloatArray,
    steps: NDArray[np.int64],
    stepping: BoolArray,
) -> int:
    """Hold the ``physical (B, N, 2)`` commands of the ``acting (B, N)`` cars and count a
    step of the ``stepping (B,)`` worlds. Returns ``w * N + i`` of the first acting car whose
    ``actions`` row is not finite, and then changes nothing; else -1."""
    b, n = acting.shape
    for w in range(b):
        for i in range(n):
            if acting[w, i] and not (
                math.isfinite(actions[w, i, 0]) and math.isfinite(actions[w, i, 1])
            ):
                return w * n + i
    for w in range(b):
        for i in range(n):
            if acting[w, i]:
                steer_command[w, i] = physical[w, i, 0]
                speed_command[w, i] = physical[w, i, 1]
        if stepping[w]:
            steps[w] += 1
    return -1
