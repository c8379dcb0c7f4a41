"""Explicit Runge-Kutta steps driven by a Butcher tableau."""

from __future__ import annotations

import numpy as np

from dsbp_env._util.types import FloatArray
from dsbp_env.integrators.base import RHS, Integrator, JacobianFn
from dsbp_env.integrators.tableaus import ButcherTableau


class ExplicitRungeKutta(Integrator):
    """Fixed-step explicit Runge-Kutta method given by ``tableau`` (vectorised over the batch).

    Trailing stages with zero weight (Dormand-Prince's first-same-as-last stage) are skipped, so
    a fixed ``dopri5`` step costs six right-hand-side evaluations.
    """

    def __init__(self, tableau: ButcherTableau) -> None:
        self.tableau = tableau
        self.name = tableau.name
        self.order = tableau.order
        used = np.flatnonzero(tableau.b)
        self._n_stages = int(used[-1]) + 1
        # Non-zero coefficients as Python floats, looked up once (the env and the planners
        # call ``step`` on tiny batches, where per-call overhead matters).
        self._stage_terms = [
            [(j, float(tableau.a[i, j])) for j in range(i) if tableau.a[i, j] != 0.0]
            for i in range(self._n_stages)
        ]
        self._weights = [(i, float(tableau.b[i])) for i in range(self._n_stages) if tableau.b[i]]

    def step(self, f: RHS, x: FloatArray, h: float, jac: JacobianFn | None = None) -> FloatArray:
        """One explicit step of size ``h`` for the batch ``x`` ``(N, d)``."""
        ks: list[FloatArray] = []
        for terms in self._stage_terms:
            xi = x
            for j, aij in terms:
                xi = xi + (h * aij) * ks[j]
            ks.append(self._call(f, xi))
        out = x
        for i, bi in self._weights:
            out = out + (h * bi) * ks[i]
        return np.asarray(out, dtype=np.float64)
