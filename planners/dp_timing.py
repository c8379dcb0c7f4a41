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
from planners.vt_kernels import dp_advance, dp_backtrack, lattice_constants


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
    search = DPSearch(lattice, max_time)
    search.advance()
    return search.result()


class DPSearch:
    """The DP of :func:`earliest_arrival`, resumable: ``advance(limit)`` expands about
    ``limit`` more states (whole stages), ``done`` tells when it has ended, ``result()``.

    Same stages, same states, same result as one uninterrupted run.
    """

    def __init__(self, lattice: TimingLattice, max_time: float | None = None) -> None:
        self.seconds = 0.0  # time spent in advance() [s]
        self.lattice = lattice
        v_top = lattice.c_max * lattice.dv
        if max_time is None:
            max_time = (
                lattice.grid.t_clear
                + lattice.grid.path_length / v_top
                + v_top / (lattice.dv / lattice.step * lattice.q)
                + 10.0
            )
        self.n_stages = max(1, math.ceil(max_time / lattice.step))
        # (the message's bound; park_clear <= t_clear, so it never changes the stages)
        self.max_time = max(max_time, lattice.park_clear + 10.0)
        self.early = ""
        if not lattice.start_free():
            self.early = "the start (t = 0, s = 0) lies in X_obs"
        elif not math.isfinite(lattice.park_clear):
            self.early = (
                "the path end lies in a parked higher-priority car's footprint (the "
                "car could never park there)"
            )
        self.fc, self.ic = lattice_constants(lattice)
        n_lev = lattice.c_max - lattice.c_min + 1
        size = (math.ceil(lattice.goal_units) + 1) * n_lev
        self.prog = np.array([0, 0, 1, 2 if self.early else 0], np.int64)
        self.best = np.array([math.inf, -1.0, -1.0])
        self.cur = np.zeros(size, np.int64)
        self.cur[0] = lattice.c0 - lattice.c_min
        self.mark = np.zeros(size, np.bool_)
        self.parent_of = np.zeros(size, np.int64)
        self.touched = np.zeros(size, np.int64)
        self.hist = (np.zeros(1024, np.int64), np.zeros(1024, np.int64))
        self.starts = np.zeros(self.n_stages + 1, np.int64)

    @property
    def done(self) -> bool:
        """Whether the search has ended (arrival found, or proven impossible)."""
        return bool(self.prog[3] != 0)

    @property
    def arrived(self) -> bool:
        """Whether the search has found the earliest arrival."""
        return bool(self.prog[3] == 1)

    def advance(self, limit: int = -1) -> None:
        """Expand about ``limit`` more states (at least one stage; -1: until the end)."""
        if self.done:
            return
        t = time.perf_counter()
        grid = self.lattice.grid
        self.hist = dp_advance(
            limit,
            self.n_stages,
            self.fc,
            self.ic,
            grid._cum,
            grid._tail_cum,
            self.prog,
            self.best,
            self.cur,
            self.mark,
            self.parent_of,
            self.touched,
            *self.hist,
            self.starts,
        )
        self.seconds += time.perf_counter() - t

    def result(self) -> DPResult:
        """The outcome (the search must be ``done``)."""
        if not self.done:
            raise RuntimeError("DPSearch.result() before the search ended")
        lat = self.lattice
        i, expanded, _, outcome = (int(v) for v in self.prog)
        if self.early:
            return _infeasible(self.seconds, 0, self.early)
        if outcome == 1:
            flat, level, x = int(self.best[1]), int(self.best[2]), float(self.best[0])
            levels = np.append(
                dp_backtrack(
                    *self.hist, self.starts, i, flat, lat.c_max - lat.c_min + 1, lat.c_min
                ),
                level,
            )
            knots = timing_from_levels(lat, 0, 0, levels, x)
            return DPResult(
                True,
                (i + x) * lat.step,
                levels,
                x,
                knots,
                expanded,
                self.seconds,
                "earliest arrival found",
            )
        if outcome == 2:
            return _infeasible(
                self.seconds,
                expanded,
                f"every timing enters X_obs by t = {(i + 1) * lat.step:.2f} s",
            )
        return _infeasible(self.seconds, expanded, f"no arrival within {self.max_time:.1f} s")


def _infeasible(seconds: float, expanded: int, message: str) -> DPResult:
    empty = np.zeros(0)
    return DPResult(
        False,
        math.inf,
        np.zeros(0, np.int64),
        math.nan,
        (empty, empty, empty),
        expanded,
        seconds,
        message,
    )
