"""The (t, s, v) lattice shared by velocity tuning (VT) and its dynamic-programming reference.

Time advances in steps of ``step`` [s] (default 0.2 s, a whole number ``substeps`` of X_obs
rows). Speed takes levels ``c * dv`` [m/s]; within one step the acceleration is constant and the
level changes by at most ``q`` (``dv = a_max * step / q``, lowered slightly so that the start
speed is a level). Positions are then whole multiples of ``unit = dv * step / 2`` [m]: one step
from level ``c`` to ``c2`` advances ``c + c2`` units. Speeds stay in ``[c_min, c_max]`` levels,
so ``v_min <= v(t) <= v_max`` and ``|dv/dt| <= a_max`` hold everywhere (``v`` is piecewise
linear and continuous).

A step is collision-free when every X_obs cell its s(t) curve passes through is free (the
swept range of s in each X_obs row it spans), up to the moment the car reaches the path end,
where it leaves, or, if it parks there, from which the end column must stay free for ever
(an arrival is valid only at or after ``park_clear``), and when it respects the path's speed
caps (:func:`planners.gears.speed_caps`: a step whose s range meets a capped interval may not
be faster there than the cap, and a cusp, capped at standstill, is crossed at one level at
most). VT and the DP use this same check, so
a VT timing is always a DP candidate and ``VT arrival / DP arrival >= 1``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planners.xobs import XObsGrid


@dataclass(frozen=True)
class TimingLattice:
    """Discrete timing space of one car: steps, speed levels and the X_obs step check."""

    grid: XObsGrid  # obstacle region of this car
    step: float  # lattice time step [s]
    substeps: int  # X_obs rows per step
    dv: float  # speed level [m/s]
    q: int  # largest level change per step
    c_min: int  # lowest speed level (v_min)
    c_max: int  # highest speed level (v_max)
    c0: int  # start level (start speed)
    park_clear: float = 0.0  # earliest arrival [s] (parking: the path end is free from then on)
    caps: NDArray[np.float64] | None = None  # (K, 3) s_lo [m], s_hi [m], highest level

    @classmethod
    def build(
        cls,
        grid: XObsGrid,
        *,
        step: float,
        v_min: float,
        v_max: float,
        a_max: float,
        start_speed: float,
        q: int = 1,
        parks: bool = False,
        speed_caps: NDArray[np.float64] | None = None,
    ) -> TimingLattice:
        """Lattice for ``grid`` with the speed limits [m/s], a_max [m/s^2] and start speed.

        ``parks``: the car stays at its path end once there (goal policy ``"park"``), so it may
        only arrive once the end column of X_obs is free for ever (``park_clear``).
        ``speed_caps``: ``(K, 3)`` rows ``(s_lo, s_hi, cap [m/s])`` (reverse runs and cusps of
        the path, :func:`planners.gears.speed_caps`); each cap becomes the highest level
        allowed there, at least one level (so a cusp is crossed at the slowest level).
        """
        m = round(step / grid.dt)
        if m < 1 or abs(m * grid.dt - step) > 1e-9 * max(1.0, step):
            raise ValueError(
                f"VT time step {step} s must be a whole multiple of the X_obs row {grid.dt} s"
            )
        base = a_max * step / q
        if start_speed >= 0.5 * base:
            # The start speed is a level: dv = start_speed / n <= base (so |a| <= a_max) and
            # dv > base / 2, which keeps the number of levels and position units small.
            n = max(1, math.ceil(start_speed / base - 1e-9))
            dv = start_speed / n
            c0 = n
        else:
            # A start speed below half a level (a_max * step / 2q, 0.3 m/s by default) is taken
            # as rest: a smaller level would blow the lattice up (levels ~ v_max / start_speed).
            dv, c0 = base, 0
        c_max = math.floor(v_max / dv + 1e-9)
        c_min = math.ceil(v_min / dv - 1e-9)
        if not c_min <= c0 <= c_max:
            raise ValueError(
                f"VT start speed {start_speed} m/s must lie in [v_min, v_max] = [{v_min}, {v_max}]"
            )
        if c_max < 1:
            raise ValueError(f"VT v_max {v_max} m/s is below one speed level ({dv:.3g} m/s)")
        caps = None
        if speed_caps is not None and len(speed_caps):
            caps = np.array(speed_caps, dtype=np.float64).reshape(-1, 3)
            caps[:, 2] = np.maximum(np.floor(caps[:, 2] / dv + 1e-9), 1.0)
        return cls(
            grid=grid,
            step=float(step),
            substeps=int(m),
            dv=float(dv),
            q=int(q),
            c_min=int(c_min),
            c_max=int(c_max),
            c0=int(c0),
            park_clear=grid.end_clear_time() if parks else 0.0,
            caps=caps,
        )

    @property
    def unit(self) -> float:
        """Position quantum [m]."""
        return 0.5 * self.dv * self.step

    @property
    def goal_units(self) -> float:
        """Path length in position units."""
        return self.grid.path_length / self.unit

    def arrival_fraction(
        self, b: NDArray[np.int64], c: NDArray[np.int64], c2: NDArray[np.int64]
    ) -> NDArray[np.float64]:
        """Fraction of the step at which the path end is reached (NaN if not within it)."""
        goal = self.goal_units
        end = b + c + c2
        rem = np.maximum(goal - b, 0.0)
        disc = np.sqrt(np.maximum(4.0 * c * c + 4.0 * (c2 - c) * rem, 0.0))
        den = 2.0 * c + disc
        x = np.where(den > 0.0, 2.0 * rem / np.where(den > 0.0, den, 1.0), 0.0)
        return np.where(end >= goal - 1e-9, np.clip(x, 0.0, 1.0), np.nan)

    def step_free(
        self,
        i: NDArray[np.int64],
        b: NDArray[np.int64],
        c: NDArray[np.int64],
        c2: NDArray[np.int64],
    ) -> NDArray[np.bool_]:
        """Whether the step from (step i, units b, level c) to level c2 avoids X_obs."""
        m = self.substeps
        x = np.arange(m + 1) / m  # (m+1,)
        bb, cc, c22 = (np.asarray(v, dtype=np.float64)[..., None] for v in (b, c, c2))
        pos = (bb + 2.0 * cc * x + (c22 - cc) * x * x) * self.unit  # (..., m+1) [m]
        big_l = self.grid.path_length
        lo, hi = pos[..., :-1], np.minimum(pos[..., 1:], big_l)
        rows = np.asarray(i, dtype=np.int64)[..., None] * m + np.arange(m)
        relevant = lo < big_l - 1e-12
        blocked = self.grid.range_blocked(rows, np.minimum(lo, big_l), hi) & relevant
        free = ~np.any(blocked, axis=-1)
        if self.caps is not None:
            free &= self._within_caps(
                pos[..., 0], np.minimum(pos[..., -1], big_l), np.maximum(cc[..., 0], c22[..., 0])
            )
        return free

    def _within_caps(
        self, s0: NDArray[np.float64], s1: NDArray[np.float64], top: NDArray[np.float64]
    ) -> NDArray[np.bool_]:
        """Whether steps over ``[s0, s1]`` [m] with highest level ``top`` respect the caps."""
        caps = self.caps
        assert caps is not None
        tol = 1e-9
        meets = (s0[..., None] <= caps[:, 1] + tol) & (s1[..., None] >= caps[:, 0] - tol)
        return ~np.any(meets & (top[..., None] > caps[:, 2] + 1e-9), axis=-1)

    def start_free(self) -> bool:
        """Whether the start (t = 0, s = 0) is outside X_obs."""
        return not bool(self.grid.range_blocked(np.array([0]), np.array([0.0]), np.array([0.0]))[0])


def timing_from_levels(
    lattice: TimingLattice,
    i0: int,
    b0: int,
    levels: NDArray[np.int64],
    arrival_fraction: float = math.nan,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Knots (t, s, v) of a lattice profile: ``levels[k]`` at step ``i0 + k`` from units ``b0``.

    With a finite ``arrival_fraction`` the last step ends where the path end is reached.
    """
    lv = np.asarray(levels, dtype=np.float64)
    pos = b0 + np.concatenate([[0.0], np.cumsum(lv[:-1] + lv[1:])])
    t = (i0 + np.arange(lv.size)) * lattice.step
    s = pos * lattice.unit
    v = lv * lattice.dv
    if math.isfinite(arrival_fraction) and lv.size >= 2:
        x = arrival_fraction
        c, c2 = lv[-2], lv[-1]
        t[-1] = t[-2] + x * lattice.step
        s[-1] = lattice.grid.path_length
        v[-1] = (c + (c2 - c) * x) * lattice.dv
        if x <= 1e-12:  # reached exactly at the step start: drop the empty step
            t, s, v = t[:-1], s[:-1], v[:-1]
            s[-1] = lattice.grid.path_length
    return t, s, v
