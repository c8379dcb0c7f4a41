"""Compiled action mapping (the one implementation behind ``dsbp_env.envs.action_types``) and
the vector env's per-step command bookkeeping (one call instead of a dozen small NumPy
operations per step).

``command`` maps one coordinate: ``CLIP`` clips into ``[lo, hi]``; ``DENORMALIZE`` clips into
``[-1, 1]`` and maps linearly onto ``[lo, hi]`` (``lo + 0.5 (u + 1) (hi - lo)``). A NaN stays
NaN (as with ``np.minimum(np.maximum(x, lo), hi)``).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from dsbp_env._util.types import BoolArray, FloatArray
from dsbp_env.jit import jit

CLIP = 0
DENORMALIZE = 1


@jit
def command(kind: int, x: float, lo: float, hi: float) -> float:
    """One coordinate of an action mapped by ``kind`` (module docstring)."""
    if kind == DENORMALIZE:
        if x < -1.0:
            x = -1.0
        elif x > 1.0:
            x = 1.0
        return lo + 0.5 * (x + 1.0) * (hi - lo)
    if x < lo:
        x = lo
    elif x > hi:
        x = hi
    return x


@jit
def map_actions(
    kind: int, actions: FloatArray, lo: FloatArray, hi: FloatArray, out: FloatArray
) -> None:
    """``out[r] = command(actions[r])`` for the ``(M, 2)`` rows, with the bounds of row
    ``r % K`` of ``lo`` / ``hi (K, 2)``."""
    k = lo.shape[0]
    for r in range(actions.shape[0]):
        c = r % k
        for j in range(2):
            out[r, j] = command(kind, actions[r, j], lo[c, j], hi[c, j])


@jit
def hold_commands(
    kind: int,
    actions: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    acting: BoolArray,
    steer_command: FloatArray,
    speed_command: FloatArray,
    steps: NDArray[np.int64],
    stepping: BoolArray,
) -> int:
    """Hold the commands of the ``acting (B, N)`` cars, their ``actions (B, N, 2)`` mapped
    by ``kind`` with the per-car bounds ``lo`` / ``hi (N, 2)``, and count a step of the
    ``stepping (B,)`` worlds. Returns ``w * N + i`` of the first acting car whose action is
    not finite, and then changes nothing; else -1."""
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
                steer_command[w, i] = command(kind, actions[w, i, 0], lo[i, 0], hi[i, 0])
                speed_command[w, i] = command(kind, actions[w, i, 1], lo[i, 1], hi[i, 1])
        if stepping[w]:
            steps[w] += 1
    return -1
