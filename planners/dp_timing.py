"""Exact dynamic programming over the VT lattice: the earliest feasible arrival at s = 1.

The search runs forward in time over the states (position units, speed level) of
:class:`planners.timing_lattice.TimingLattice`, one lattice step per stage, with the same speed
and acceleration limits and the same X_obs step check as VT. The first stage in which some
collision-free step reaches the path end holds the earliest arrival (within that stage the
exact crossing times are compared), so the result is the optimum over every lattice timing,
including every timing VT can return: ``VT arrival / DP arrival >= 1``.

The state set per stage is deduplicated through a dense (units x levels) mask, so one stage
costs O(units x levels) at worst; rows after the last higher-priority car has left are free,
so a surviving state always reaches the end and the loop terminates (``max_time`` bounds it
too).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planners.timing_lattice import TimingLattice, timing_from_levels
from planners.vt_kernels import dp_backtrack, dp_search, lattice_constants


@dataclass(frozen=True)
class DPResult:
    """Earliest arrival over the lattice, with the optimal speed-level profile."""

    feasible: bool
    arrival_time: float  # [s], inf when infeasible
    levels: NDArray[np.int64]  # speed level at every step boundary of the optimum
    arrival_fraction: float  # fraction of the last step at which s = 1 is reached
    knots: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]  # (t, s, v)
    states_expanded: int  # states expanded over all stages
    seconds: float  # wall-clock time [s]
    message: str = ""


def earliest_arrival(lattice: TimingLattice, max_time: float | None = None) -> DPResult:
    """Earliest time [s] at which the car can reach its path end on ``lattice``."""
    t0 = time.perf_counter()
    q, c_lo, c_hi = lattice.q, lattice.c_min, lattice.c_max
    n_lev = c_hi - c_lo + 1
    n_units = math.ceil(lattice.goal_units) + 1
    if max_time is None:
        v_top = c_hi * lattice.dv
        max_time = lattice.grid.t_clear + lattice.grid.path_length / v_top + v_top / (
            lattice.dv / lattice.step * q) + 10.0
    n_stages = max(1, math.ceil(max_time / lattice.step))
    if not lattice.start_free():
        return _infeasible(t0, 0, "the start (t = 0, s = 0) lies in X_obs")
    if not math.isfinite(lattice.park_clear):
        return _infeasible(t0, 0, "the path end lies in a parked higher-priority car's "
                                  "footprint (the car could never park there)")
    max_time = max(max_time, lattice.park_clear + 10.0)  # (park_clear <= t_clear: no effect)
    fc, ic = lattice_constants(lattice)
    grid = lattice.grid
    i, expanded, best, states, parents, starts = dp_search(
        n_stages, n_units, fc, ic, grid._cum, grid._tail_cum, lattice.c0)
    if math.isfinite(best[0]):
        levels = np.append(dp_backtrack(states, parents, starts, i, int(best[1]), n_lev, c_lo),
                           int(best[2]))
        x = float(best[0])
        knots = timing_from_levels(lattice, 0, 0, levels, x)
        return DPResult(True, (i + x) * lattice.step, levels, x, knots, expanded,
                        time.perf_counter() - t0, "earliest arrival found")
    if i < n_stages:
        return _infeasible(t0, expanded,
                           f"every timing enters X_obs by t = {(i + 1) * lattice.step:.2f} s")
    return _infeasible(t0, expanded, f"no arrival within {max_time:.1f} s")


def _infeasible(t0: float, expanded: int, message: str) -> DPResult:
    empty = np.zeros(0)
    return DPResult(False, math.inf, np.zeros(0, np.int64), math.nan, (empty, empty, empty),
                    expanded, time.perf_counter() - t0, message)
