"""Adams-Bashforth 4: explicit four-step method, started with classic RK4."""

from __future__ import annotations

from collections import deque

import numpy as np

from dsbp_env._util.types import FloatArray
from dsbp_env.integrators.base import RHS, Integrator, JacobianFn

_AB4_WEIGHTS = np.array([55.0, -59.0, 37.0, -9.0]) / 24.0  # for f_n, f_{n-1}, f_{n-2}, f_{n-3}


class AdamsBashforth4(Integrator):
    """``x_{n+1} = x_n + h/24 (55 f_n - 59 f_{n-1} + 37 f_{n-2} - 9 f_{n-3})``, fourth order.

    Keeps the last four right-hand-side values. The first three steps after construction or
    :meth:`reset` are classic RK4 steps (whose first stage is the ``f_n`` kept for history), so a
    trajectory costs one evaluation per step after start-up. The history is dropped (and RK4
    restarts) automatically when ``h``, the batch shape or the incoming state differ from the
    previous step's output; call :meth:`reset` yourself when the right-hand side changes (for
    example new steer inputs) but the state continues.
    """

    name = "ab4"
    order = 4

    def __init__(self) -> None:
        self._history: deque[FloatArray] = deque(maxlen=4)
        self._h: float | None = None
        self._last: FloatArray | None = None

    def reset(self) -> None:
        """Clear the history; the next three steps are RK4 start-up steps."""
        self._history.clear()
        self._h = None
        self._last = None

    def _continues(self, x: FloatArray, h: float) -> bool:
        last = self._last
        return (
            last is not None and self._h == h and last.shape == x.shape and np.array_equal(last, x)
        )

    def step(self, f: RHS, x: FloatArray, h: float, jac: JacobianFn | None = None) -> FloatArray:
        """One AB4 step (or an RK4 start-up step while fewer than 3 past values are known)."""
        x = np.asarray(x, dtype=np.float64)
        if not self._continues(x, h):
            self.reset()
        fx = self._call(f, x)
        self._history.appendleft(fx)
        if len(self._history) < 4:
            # RK4 start-up step reusing fx as its first stage.
            k1 = fx
            k2 = self._call(f, x + (0.5 * h) * k1)
            k3 = self._call(f, x + (0.5 * h) * k2)
            k4 = self._call(f, x + h * k3)
            out = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        else:
            w = _AB4_WEIGHTS
            h0, h1, h2, h3 = self._history
            out = x + h * (w[0] * h0 + w[1] * h1 + w[2] * h2 + w[3] * h3)
        self._h = h
        self._last = out.copy()
        return out
