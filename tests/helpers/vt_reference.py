"""The NumPy formulation of VT's iterations (before they were compiled), as a test reference.

``ReferenceVTPlanner`` is a ``VTPlanner`` whose search runs these vectorized NumPy steps one
iteration at a time, drawing ``rng.uniform`` per iteration. Equal F2 are taken in sample order
(``argsort(kind="stable")``), as the compiled loop does.
"""

from __future__ import annotations

import math
import time

import numpy as np
from numpy.typing import NDArray

from planners.dp_timing import DPResult, earliest_arrival
from planners.result import Budget, PlannerStatus, PlanStats, Tree
from planners.timed_trajectory import TimedTrajectory
from planners.timing_lattice import TimingLattice, timing_from_levels
from planners.trajectory import Trajectory
from planners.vt import VTPlanner, VTResult
from planners.vt_search import level_tables

_SQRT2 = math.sqrt(2.0)


def _backtrack(
    history: list[tuple[NDArray[np.int64], NDArray[np.int64]]], flat: int, n_lev: int, c_lo: int
) -> NDArray[np.int64]:
    """Levels at the step boundaries from the start to the state ``flat`` of the last stage."""
    levels = [flat % n_lev + c_lo]
    for states, parents in reversed(history):
        k = int(np.searchsorted(states, flat))
        flat = int(parents[k])
        levels.append(flat % n_lev + c_lo)
    return np.asarray(levels[::-1], dtype=np.int64)


def _infeasible(t0: float, expanded: int, message: str) -> DPResult:
    empty = np.zeros(0)
    return DPResult(
        False,
        math.inf,
        np.zeros(0, np.int64),
        math.nan,
        (empty, empty, empty),
        expanded,
        time.perf_counter() - t0,
        message,
    )


def reference_earliest_arrival(lattice: TimingLattice, max_time: float | None = None) -> DPResult:
    """The NumPy DP (one vectorized stage at a time)."""
    t0 = time.perf_counter()
    q, c_lo, c_hi = lattice.q, lattice.c_min, lattice.c_max
    n_lev = c_hi - c_lo + 1
    goal = lattice.goal_units
    n_units = math.ceil(goal) + 1
    if max_time is None:
        v_top = c_hi * lattice.dv
        max_time = (
            lattice.grid.t_clear
            + lattice.grid.path_length / v_top
            + v_top / (lattice.dv / lattice.step * q)
            + 10.0
        )
    n_stages = max(1, math.ceil(max_time / lattice.step))
    if not lattice.start_free():
        return _infeasible(t0, 0, "the start (t = 0, s = 0) lies in X_obs")
    if not math.isfinite(lattice.park_clear):
        return _infeasible(
            t0,
            0,
            "the path end lies in a parked higher-priority car's "
            "footprint (the car could never park there)",
        )
    max_time = max(max_time, lattice.park_clear + 10.0)
    b = np.zeros(1, np.int64)
    c = np.array([lattice.c0], np.int64)
    history: list[tuple[NDArray[np.int64], NDArray[np.int64]]] = []  # (flat states, parents)
    dc = np.arange(-q, q + 1)
    expanded = 0
    mark = np.zeros(n_units * n_lev, dtype=bool)
    parent_of = np.zeros(n_units * n_lev, dtype=np.int64)
    for i in range(n_stages):
        expanded += b.size
        flat_prev = b * n_lev + (c - c_lo)
        bb = np.repeat(b, dc.size)
        cc = np.repeat(c, dc.size)
        c2 = cc + np.tile(dc, b.size)
        pp = np.repeat(flat_prev, dc.size)
        keep = (c2 >= c_lo) & (c2 <= c_hi)
        bb, cc, c2, pp = bb[keep], cc[keep], c2[keep], pp[keep]
        free = lattice.step_free(np.full(bb.shape, i), bb, cc, c2)
        frac = lattice.arrival_fraction(bb, cc, c2)
        arrive = (
            free
            & np.isfinite(frac)
            & ((i + np.nan_to_num(frac)) * lattice.step >= lattice.park_clear - 1e-9)
        )
        if np.any(arrive):
            idx = np.flatnonzero(arrive)
            best = idx[np.argmin(frac[idx])]
            levels = _backtrack(history, int(pp[best]), n_lev, c_lo)
            levels = np.append(levels, c2[best])
            x = float(frac[best])
            knots = timing_from_levels(lattice, 0, 0, levels, x)
            return DPResult(
                True,
                (i + x) * lattice.step,
                levels,
                x,
                knots,
                expanded,
                time.perf_counter() - t0,
                "earliest arrival found",
            )
        go = free & ~np.isfinite(frac)
        nb = bb[go] + cc[go] + c2[go]
        flat = nb * n_lev + (c2[go] - c_lo)
        mark[flat] = True
        parent_of[flat] = pp[go]
        new = np.flatnonzero(mark)
        mark[new] = False
        if new.size == 0:
            return _infeasible(
                t0, expanded, f"every timing enters X_obs by t = {(i + 1) * lattice.step:.2f} s"
            )
        history.append((new, parent_of[new].copy()))
        b, c = new // n_lev, new % n_lev + c_lo
    return _infeasible(t0, expanded, f"no arrival within {max_time:.1f} s")


def _backtrack(
    history: list[tuple[NDArray[np.int64], NDArray[np.int64]]], flat: int, n_lev: int, c_lo: int
) -> NDArray[np.int64]:
    """Levels at the step boundaries from the start to the state ``flat`` of the last stage."""
    levels = [flat % n_lev + c_lo]
    for states, parents in reversed(history):
        k = int(np.searchsorted(states, flat))
        flat = int(parents[k])
        levels.append(flat % n_lev + c_lo)
    return np.asarray(levels[::-1], dtype=np.int64)


class _State:
    def __init__(self, lat: TimingLattice, n_max: int) -> None:
        self.ni, self.nb, self.nc = [0], [0], [lat.c0]
        self.npar, self.ng = [-1], [0.0]
        self.levels = [np.array([lat.c0])]
        self.seen = {(0, 0, lat.c0)}
        self.n_max = n_max
        self.goal = (-1, math.nan, math.nan)


def _extensions(
    st: _State, lat: TimingLattice, t_r, s_r, k_line: int, line_max: bool, t_scale: float
):
    """The candidate extensions of one iteration (vectorized over the samples)."""
    tau, unit, q, big_l, n_max = lat.step, lat.unit, lat.q, lat.grid.path_length, st.n_max
    offsets, off_lev, off_pos = level_tables(q, n_max)
    ni, nb, nc = np.array(st.ni), np.array(st.nb), np.array(st.nc)
    i_r = np.maximum(1, np.rint(t_r / tau).astype(np.int64))
    d2 = ((i_r[:, None] - ni[None, :]) * (tau * t_scale)) ** 2 + (
        (s_r[:, None] - nb[None, :] * unit) / big_l
    ) ** 2
    d2[ni[None, :] >= i_r[:, None]] = np.inf
    near = np.argmin(d2, axis=1)
    i0, b0, c0 = ni[near], nb[near], nc[near]
    gap = i_r - i0
    n = np.minimum(gap, n_max)
    target = (s_r - b0 * unit) * n / gap / unit
    if line_max:
        target[:k_line] = 1e12
    ok = (
        (c0[:, None] + offsets[None, :] >= lat.c_min)
        & (c0[:, None] + offsets[None, :] <= lat.c_max)
        & (np.abs(offsets)[None, :] <= q * n[:, None])
    )
    err = np.where(
        ok, np.abs(2 * c0[:, None] * n[:, None] + off_pos[:, n].T - target[:, None]), np.inf
    )
    j_best = np.argmin(err, axis=1)
    ks = np.arange(n_max + 1)
    levels = c0[:, None] + off_lev[j_best]
    steps_pos = 2 * c0[:, None] * ks[None, :] + off_pos[j_best]
    return near, i0, b0, n, levels, steps_pos


def _iteration(
    st: _State,
    lat: TimingLattice,
    rng: np.random.Generator,
    k: int,
    horizon: float,
    line_max: bool,
    v_max: float,
) -> None:
    tau, unit, big_l, n_max = lat.step, lat.unit, lat.grid.path_length, st.n_max
    k_line = (k + 1) // 2
    t_scale = v_max / big_l
    t_r = rng.uniform(tau, horizon, k)
    s_r = np.empty(k)
    s_r[:k_line] = big_l
    s_r[k_line:] = rng.uniform(0.0, big_l, k - k_line)
    near, i0, b0, n, levels, steps_pos = _extensions(st, lat, t_r, s_r, k_line, line_max, t_scale)
    kk = np.arange(n_max)[None, :]
    rows = np.arange(k)
    sb = b0[:, None] + steps_pos[:, :-1]
    lv0, lv1 = levels[:, :-1], levels[:, 1:]
    active = kk < n[:, None]
    arrive = active & (sb + lv0 + lv1 >= lat.goal_units - 1e-9)
    arrived = arrive.any(axis=1)
    first = np.where(arrived, np.argmax(arrive, axis=1), n_max)
    used = active & (kk <= first[:, None])
    valid = np.all(lat.step_free(i0[:, None] + kk, sb, lv0, lv1) | ~used, axis=1)
    fa = np.minimum(first, n_max - 1)
    fr = np.where(arrived, lat.arrival_fraction(sb[rows, fa], lv0[rows, fa], lv1[rows, fa]), 0.0)
    valid &= ~arrived | ((i0 + fa + fr) * tau >= lat.park_clear - 1e-9)
    n_used = np.where(arrived, first + 1, n)
    end_b = b0 + steps_pos[rows, n_used]
    end_c = levels[rows, n_used]
    t_end = np.where(arrived, (i0 + fa + fr) * tau, (i0 + n_used) * tau)
    s_end = np.where(arrived, big_l, end_b * unit)
    seg = np.hypot((t_end - i0 * tau) * t_scale, (s_end - b0 * unit) / big_l)
    f2 = np.where(valid, np.array(st.ng)[near] + seg + _SQRT2 * (1.0 - s_end / big_l), np.inf)
    for idx in np.argsort(f2, kind="stable"):
        if not np.isfinite(f2[idx]):
            return
        key = (int(i0[idx] + n_used[idx]), int(end_b[idx]), int(end_c[idx]))
        if not arrived[idx] and key in st.seen:
            continue
        for lst, val in zip((st.ni, st.nb, st.nc), key, strict=True):
            lst.append(val)
        st.npar.append(int(near[idx]))
        st.ng.append(st.ng[near[idx]] + seg[idx])
        st.levels.append(levels[idx, : n_used[idx] + 1].copy())
        st.seen.add(key)
        if arrived[idx]:
            st.goal = (len(st.ni) - 1, float(fr[idx]), float(t_end[idx]))
        return


def _tree(st: _State, lat: TimingLattice) -> Tree:
    big_l = lat.grid.path_length
    pos = np.column_stack([np.array(st.ni) * lat.step, np.array(st.nb) * lat.unit / big_l])
    edges = np.repeat(pos[:, None, :], st.n_max + 2, axis=1)
    for node in range(1, len(st.ni)):
        par = st.npar[node]
        fr = st.goal[1] if node == st.goal[0] else math.nan
        t_k, s_k, _ = timing_from_levels(lat, st.ni[par], st.nb[par], st.levels[node], fr)
        m = t_k.size
        edges[node, :m, 0], edges[node, :m, 1] = t_k, s_k / big_l
        edges[node, m:] = edges[node, m - 1]
        pos[node] = edges[node, m - 1]
    return Tree(pos, np.array(st.npar), edges=edges)


def _timing(st: _State, lat: TimingLattice):
    chain = [st.goal[0]]
    while st.npar[chain[-1]] >= 0:
        chain.append(st.npar[chain[-1]])
    ts, ss, vs = [np.zeros(1)], [np.zeros(1)], [np.array([lat.c0 * lat.dv])]
    for node in chain[::-1][1:]:
        par = st.npar[node]
        fr = st.goal[1] if node == st.goal[0] else math.nan
        t_k, s_k, v_k = timing_from_levels(lat, st.ni[par], st.nb[par], st.levels[node], fr)
        ts.append(t_k[1:])
        ss.append(s_k[1:])
        vs.append(v_k[1:])
    return np.concatenate(ts), np.concatenate(ss), np.concatenate(vs)


class ReferenceVTPlanner(VTPlanner):
    """VT with the NumPy iterations (no DP fallback)."""

    def _search(
        self,
        path: Trajectory,
        lat: TimingLattice,
        budget: Budget,
        t0: float,
        v_max: float,
        length: float,
        width: float,
        vehicle: int,
    ) -> VTResult:
        cfg = self.config
        horizon = lat.grid.t_clear + path.length / v_max + v_max / cfg.a_max + 2.0
        st = _State(lat, max(1, round(cfg.max_edge_time / lat.step)))
        iterations, proof = 0, ""
        while not budget.exhausted(iterations, 0.0) and st.goal[0] < 0:
            iterations += 1
            if iterations == cfg.feasibility_check_after:
                dp = earliest_arrival(lat)
                if not dp.feasible:
                    proof = dp.message
                    break
            _iteration(st, lat, self.rng, cfg.k, horizon, cfg.line_sample_speed == "max", v_max)
        stats = PlanStats(iterations, len(st.ni), time.perf_counter() - t0)
        tree = _tree(st, lat)
        if st.goal[0] < 0:
            status = PlannerStatus.INFEASIBLE if proof else PlannerStatus.TIMEOUT
            return VTResult(status, None, tree, stats, lat.grid, lat, math.nan, proof)
        t_k, s_k, v_k = _timing(st, lat)
        timing = TimedTrajectory(
            path,
            t_k,
            s_k,
            v_k,
            length=length,
            width=width,
            vehicle=vehicle,
            parks=cfg.goal_policy == "park",
        )
        return VTResult(PlannerStatus.EXACT, timing, tree, stats, lat.grid, lat, st.goal[2])
