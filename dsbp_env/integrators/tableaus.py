"""Butcher tableaus of the explicit Runge-Kutta methods (exact rational coefficients)."""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction as Fr

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class ButcherTableau:
    """Coefficients ``(A, b, c)`` of an explicit Runge-Kutta method.

    Stages ``k_i = f(x + h sum_j a_ij k_j)``, step ``x + h sum_i b_i k_i``, with ``c_i`` the
    stage times (``c = A 1``; unused for autonomous right-hand sides). ``b_err`` (optional) is
    the embedded lower-order weight vector used by adaptive error control.
    """

    name: str
    order: int
    a: NDArray[np.float64]  # (s, s) strictly lower triangular
    b: NDArray[np.float64]  # (s,)
    c: NDArray[np.float64]  # (s,)
    b_err: NDArray[np.float64] | None = None  # (s,) embedded weights

    @property
    def stages(self) -> int:
        """Number of stages ``s``."""
        return int(self.b.size)

    def stability_function(self, z: complex | NDArray[np.complex128]) -> NDArray[np.complex128]:
        """``R(z) = 1 + z b^T (I - z A)^{-1} 1``: growth factor of ``y' = lambda y`` per step."""
        zs = np.atleast_1d(np.asarray(z, dtype=np.complex128))
        s = self.stages
        eye = np.eye(s)
        mats = eye[None] - zs[:, None, None] * self.a[None]
        k = np.linalg.solve(mats, np.ones((zs.size, s, 1), dtype=np.complex128))[..., 0]
        return (1.0 + zs * (k @ self.b)).reshape(np.shape(z))


def _tableau(
    name: str,
    order: int,
    rows: list[list[Fr | int]],
    b: list[Fr | int],
    b_err: list[Fr | int] | None = None,
) -> ButcherTableau:
    s = len(b)
    a = np.zeros((s, s))
    for i, row in enumerate(rows):
        a[i, : len(row)] = [float(v) for v in row]
    c = np.array([float(sum(Fr(v) for v in row)) for row in rows])
    return ButcherTableau(
        name=name,
        order=order,
        a=a,
        b=np.array([float(v) for v in b]),
        c=c,
        b_err=None if b_err is None else np.array([float(v) for v in b_err]),
    )


EULER = _tableau("euler", 1, [[]], [1])

# Kutta (1901), third order.
KUTTA3 = _tableau("rk3", 3, [[], [Fr(1, 2)], [-1, 2]], [Fr(1, 6), Fr(2, 3), Fr(1, 6)])

# Classic fourth-order Runge-Kutta.
RK4 = _tableau(
    "rk4",
    4,
    [[], [Fr(1, 2)], [0, Fr(1, 2)], [0, 0, 1]],
    [Fr(1, 6), Fr(1, 3), Fr(1, 3), Fr(1, 6)],
)

# Butcher (1964), seven stages, sixth order (c = 0, 1/3, 2/3, 1/3, 1/2, 1/2, 1).
BUTCHER6 = _tableau(
    "rk6",
    6,
    [
        [],
        [Fr(1, 3)],
        [0, Fr(2, 3)],
        [Fr(1, 12), Fr(1, 3), Fr(-1, 12)],
        [Fr(-1, 16), Fr(9, 8), Fr(-3, 16), Fr(-3, 8)],
        [0, Fr(9, 8), Fr(-3, 8), Fr(-3, 4), Fr(1, 2)],
        [Fr(9, 44), Fr(-9, 11), Fr(63, 44), Fr(18, 11), 0, Fr(-16, 11)],
    ],
    [Fr(11, 120), 0, Fr(27, 40), Fr(27, 40), Fr(-4, 15), Fr(-4, 15), Fr(11, 120)],
)

# Dormand & Prince (1980) 5(4): b is the 5th-order solution, b_err the embedded 4th order.
# The 7th stage is f at the new point (first-same-as-last); b_7 = 0.
DOPRI5 = _tableau(
    "dopri5",
    5,
    [
        [],
        [Fr(1, 5)],
        [Fr(3, 40), Fr(9, 40)],
        [Fr(44, 45), Fr(-56, 15), Fr(32, 9)],
        [Fr(19372, 6561), Fr(-25360, 2187), Fr(64448, 6561), Fr(-212, 729)],
        [Fr(9017, 3168), Fr(-355, 33), Fr(46732, 5247), Fr(49, 176), Fr(-5103, 18656)],
        [Fr(35, 384), 0, Fr(500, 1113), Fr(125, 192), Fr(-2187, 6784), Fr(11, 84)],
    ],
    [Fr(35, 384), 0, Fr(500, 1113), Fr(125, 192), Fr(-2187, 6784), Fr(11, 84), 0],
    b_err=[
        Fr(5179, 57600),
        0,
        Fr(7571, 16695),
        Fr(393, 640),
        Fr(-92097, 339200),
        Fr(187, 2100),
        Fr(1, 40),
    ],
)

TABLEAUS: dict[str, ButcherTableau] = {t.name: t for t in (EULER, KUTTA3, RK4, BUTCHER6, DOPRI5)}
