"""Compiled inner loop of velocity tuning (:mod:`planners.vt`): the same iterations, faster.

One call of :func:`run_iterations` makes up to ``n_iter`` VT iterations with the uniform
draws ``u`` that NumPy's ``Generator`` would have made for them (``uniform(a, b)`` is
``a + (b - a) * random()``), so the tree, the timing and the iteration count are those of
the NumPy formulation, operation for operation: sampling, nearest earlier-in-time node in the
scaled space, the level profile closest to the chord, the X_obs check of every lattice step
until the path end, F2 = g2 + H2, the least F2 not already in the tree (ties: the earlier
sample). The caller (``VTPlanner``) checks the budget and runs the DP feasibility check
between calls.

Constants travel in two arrays:

- ``fc`` (float64): ``tau, horizon, big_l, unit, t_scale, goal_units, park_clear, ds``;
- ``ic`` (int64): ``k, k_line, n_max, q, c_min, c_max, substeps, n_rows, n_cols, line_max,
  key_b, key_c`` (``key_b``, ``key_c``: sizes of the position and level parts of a node key).

Tree storage (grown by the caller so that one call can add a node per iteration): ``ni, nb,
nc`` (step, position units, level), ``npar`` (parent), ``ng`` (g2), ``elev``/``elen`` (the
levels of the edge into each node and their count) and ``table``, an open-addressing hash set
of node keys (-1 = empty) that replaces the set of seen (step, units, level) states.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from dsbp_env.jit import jit
from planners.timing_lattice import TimingLattice

IntArray = NDArray[np.int64]
FloatArray = NDArray[np.float64]
_SQRT2 = math.sqrt(2.0)
_HASH = 2654435761  # Knuth's multiplicative constant


def lattice_constants(
    lat: TimingLattice,
    *,
    k: int = 1,
    n_max: int = 1,
    line_max: bool = False,
    horizon: float = 0.0,
    v_max: float = 1.0,
) -> tuple[FloatArray, IntArray]:
    """``(fc, ic)`` of a lattice, with the VT sampling settings (unused by the DP); the speed
    caps (``TimingLattice.caps``, rows ``s_lo, s_hi, highest level``) follow in ``fc[8:]``."""
    big_l = lat.grid.path_length
    fc = np.array(
        [
            lat.step,
            horizon,
            big_l,
            lat.unit,
            v_max / big_l,
            lat.goal_units,
            lat.park_clear,
            lat.grid.ds,
            *(() if lat.caps is None else lat.caps.ravel()),
        ]
    )
    ic = np.array(
        [
            k,
            (k + 1) // 2,
            n_max,
            lat.q,
            lat.c_min,
            lat.c_max,
            lat.substeps,
            lat.grid.n_rows,
            lat.grid.n_cols,
            int(line_max),
            math.ceil(lat.goal_units) + 2,
            lat.c_max - lat.c_min + 1,
            0 if lat.caps is None else lat.caps.shape[0],
        ],
        np.int64,
    )
    return fc, ic


@jit
def _slot(table: IntArray, key: int) -> int:
    """Index of ``key`` in ``table``, or of the empty slot where it would go."""
    mask = table.size - 1
    h = (key * _HASH) & mask
    while table[h] != -1 and table[h] != key:
        h = (h + 1) & mask
    return h


@jit
def table_add(table: IntArray, key: int) -> None:
    """Insert ``key`` into the hash set ``table``."""
    table[_slot(table, key)] = key


@jit
def table_rehash(old: IntArray, size: int) -> IntArray:
    """A hash set of ``size`` slots (a power of two) holding the keys of ``old``."""
    new = np.full(size, -1, np.int64)
    for key in old:
        if key != -1:
            table_add(new, key)
    return new


@jit
def _range_blocked(
    row: int,
    s_lo: float,
    s_hi: float,
    cum: NDArray[np.int32],
    tail_cum: IntArray,
    fc: FloatArray,
    ic: IntArray,
) -> bool:
    """``XObsGrid.range_blocked`` for one row and one arc-length range [m]."""
    ds, n_rows, n_cols = fc[7], ic[7], ic[8]
    lo = int(min(max(math.floor(s_lo / ds), 0.0), n_cols - 1.0))
    hi = int(min(max(math.ceil(s_hi / ds) - 1.0, 0.0), n_cols - 1.0))
    hi = max(hi, lo)
    if row >= n_rows:
        return tail_cum[hi + 1] - tail_cum[lo] > 0
    if row < 0:
        return False
    return cum[row, hi + 1] - cum[row, lo] > 0


@jit
def _step_free(
    i: int,
    b: int,
    c: int,
    c2: int,
    cum: NDArray[np.int32],
    tail_cum: IntArray,
    fc: FloatArray,
    ic: IntArray,
) -> bool:
    """``TimingLattice.step_free`` of one step: (step i, units b, level c) to level c2."""
    big_l, unit, m = fc[2], fc[3], ic[6]
    bf, cf, c2f = float(b), float(c), float(c2)
    prev = (bf + 2.0 * cf * 0.0 + (c2f - cf) * 0.0 * 0.0) * unit
    for j in range(m):
        x = (j + 1) / m
        pos = (bf + 2.0 * cf * x + (c2f - cf) * x * x) * unit
        lo, hi = prev, min(pos, big_l)
        prev = pos
        if lo < big_l - 1e-12 and _range_blocked(
            i * m + j, min(lo, big_l), hi, cum, tail_cum, fc, ic
        ):
            return False
    return _within_caps(bf * unit, min(prev, big_l), max(cf, c2f), fc, ic)


@jit
def _within_caps(s0: float, s1: float, top: float, fc: FloatArray, ic: IntArray) -> bool:
    """``TimingLattice._within_caps``: no cap whose s range meets [s0, s1] [m] is below the
    step's highest level ``top``."""
    for k in range(ic[12]):
        lo, hi, cap = fc[8 + 3 * k], fc[9 + 3 * k], fc[10 + 3 * k]
        if s0 <= hi + 1e-9 and s1 >= lo - 1e-9 and top > cap + 1e-9:
            return False
    return True


@jit
def _arrival_fraction(b: int, c: int, c2: int, goal: float) -> float:
    """``TimingLattice.arrival_fraction`` of one step (NaN if the end is not reached)."""
    rem = max(goal - b, 0.0)
    disc = math.sqrt(max(4.0 * c * c + 4.0 * (c2 - c) * rem, 0.0))
    den = 2.0 * c + disc
    x = 2.0 * rem / den if den > 0.0 else 0.0
    if b + c + c2 >= goal - 1e-9:
        return min(max(x, 0.0), 1.0)
    return math.nan


@jit
def _nearest(i_r: int, s_r: float, ni: IntArray, nb: IntArray, n_nodes: int, fc: FloatArray) -> int:
    """The node nearest (i_r, s_r) among those strictly earlier in time (first of ties)."""
    tau, big_l, unit, t_scale = fc[0], fc[2], fc[3], fc[4]
    dt_unit = tau * t_scale
    best, best_d = 0, math.inf
    for j in range(n_nodes):
        if ni[j] >= i_r:
            continue
        dt_s = (i_r - ni[j]) * dt_unit
        ds_s = (s_r - nb[j] * unit) / big_l
        d2 = dt_s * dt_s + ds_s * ds_s
        if d2 < best_d:
            best, best_d = j, d2
    return best


@jit
def _best_offset(
    c0: int, n: int, target: float, offsets: IntArray, off_pos: IntArray, ic: IntArray
) -> int:
    """Row of the level-change tables whose n-step advance is closest to ``target`` units."""
    q, c_min, c_max = ic[3], ic[4], ic[5]
    best, best_e = 0, math.inf
    for j in range(offsets.size):
        off = offsets[j]
        if c0 + off < c_min or c0 + off > c_max or abs(off) > q * n:
            continue
        e = abs((2 * c0 * n + off_pos[j, n]) - target)
        if e < best_e:
            best, best_e = j, e
    return best


@jit
def _first_arrival(
    b0: int, c0: int, jb: int, n: int, off_lev: IntArray, off_pos: IntArray, goal: float
) -> int:
    """First step (< n) whose end reaches the path end, or ``n_max`` if none."""
    n_max = off_lev.shape[1] - 1
    for kk in range(n):
        sb = b0 + 2 * c0 * kk + off_pos[jb, kk]
        if sb + (c0 + off_lev[jb, kk]) + (c0 + off_lev[jb, kk + 1]) >= goal - 1e-9:
            return kk
    return n_max


@jit
def _profile_free(
    i0: int,
    b0: int,
    c0: int,
    jb: int,
    last: int,
    off_lev: IntArray,
    off_pos: IntArray,
    cum: NDArray[np.int32],
    tail_cum: IntArray,
    fc: FloatArray,
    ic: IntArray,
) -> bool:
    """Whether steps 0..last of the profile (tables row ``jb``) from (i0, b0, c0) avoid X_obs."""
    for kk in range(last + 1):
        sb = b0 + 2 * c0 * kk + off_pos[jb, kk]
        if not _step_free(
            i0 + kk, sb, c0 + off_lev[jb, kk], c0 + off_lev[jb, kk + 1], cum, tail_cum, fc, ic
        ):
            return False
    return True


@jit
def _candidate(
    r: int,
    i_r: int,
    s_r: float,
    near: int,
    ni: IntArray,
    nb: IntArray,
    nc: IntArray,
    ng: FloatArray,
    offsets: IntArray,
    off_lev: IntArray,
    off_pos: IntArray,
    cum: NDArray[np.int32],
    tail_cum: IntArray,
    fc: FloatArray,
    ic: IntArray,
    out_i: IntArray,
    out_f: FloatArray,
) -> None:
    """Extension of sample r from node ``near``: ``out_i[r] = (row, n_used, end_b, end_c,
    arrived)``, ``out_f[r] = (f2, seg, frac, t_end)``; f2 = inf when it enters X_obs."""
    tau, big_l, unit, t_scale, goal, park_clear = fc[0], fc[2], fc[3], fc[4], fc[5], fc[6]
    n_max = ic[2]
    i0, b0, c0 = ni[near], nb[near], nc[near]
    gap = i_r - i0
    n = min(gap, n_max)
    target = (s_r - b0 * unit) * n / gap / unit
    if ic[9] and r < ic[1]:
        target = 1e12
    jb = _best_offset(c0, n, target, offsets, off_pos, ic)
    first = _first_arrival(b0, c0, jb, n, off_lev, off_pos, goal)
    arrived = first < n_max
    fa = min(first, n_max - 1)
    fr = 0.0
    valid = _profile_free(
        i0, b0, c0, jb, min(first, n - 1), off_lev, off_pos, cum, tail_cum, fc, ic
    )
    if arrived:
        sb = b0 + 2 * c0 * fa + off_pos[jb, fa]
        fr = _arrival_fraction(sb, c0 + off_lev[jb, fa], c0 + off_lev[jb, fa + 1], goal)
        valid = valid and (i0 + fa + fr) * tau >= park_clear - 1e-9
    n_used = first + 1 if arrived else n
    end_b = b0 + 2 * c0 * n_used + off_pos[jb, n_used]
    t_end = (i0 + fa + fr) * tau if arrived else (i0 + n_used) * tau
    s_end = big_l if arrived else end_b * unit
    seg = math.hypot((t_end - i0 * tau) * t_scale, (s_end - b0 * unit) / big_l)
    f2 = ng[near] + seg + _SQRT2 * (1.0 - s_end / big_l)
    out_i[r, 0], out_i[r, 1], out_i[r, 2] = jb, n_used, end_b
    out_i[r, 3], out_i[r, 4] = c0 + off_lev[jb, n_used], 1 if arrived else 0
    out_f[r, 0] = f2 if valid else math.inf
    out_f[r, 1], out_f[r, 2], out_f[r, 3] = seg, fr, t_end


@jit
def _node_key(i: int, b: int, c: int, ic: IntArray) -> int:
    return (i * ic[10] + b) * ic[11] + (c - ic[4])


@jit
def _add_best(
    nears: IntArray,
    out_i: IntArray,
    out_f: FloatArray,
    off_lev: IntArray,
    ni: IntArray,
    nb: IntArray,
    nc: IntArray,
    npar: IntArray,
    ng: FloatArray,
    elev: IntArray,
    elen: IntArray,
    table: IntArray,
    n_nodes: int,
    ic: IntArray,
) -> int:
    """Add, as node ``n_nodes``, the least-F2 extension that is valid and new (an arrival
    is always new); returns its sample index, or -1 when none is added."""
    order = np.argsort(out_f[:, 0], kind="mergesort")
    for idx in order:
        if not math.isfinite(out_f[idx, 0]):
            return -1
        near, jb, n_used = nears[idx], out_i[idx, 0], out_i[idx, 1]
        arrived = out_i[idx, 4] == 1
        i_end, end_b, end_c = ni[near] + n_used, out_i[idx, 2], out_i[idx, 3]
        key = _node_key(i_end, end_b, end_c, ic)
        if not arrived and table[_slot(table, key)] == key:
            continue
        ni[n_nodes], nb[n_nodes], nc[n_nodes] = i_end, end_b, end_c
        npar[n_nodes] = near
        ng[n_nodes] = ng[near] + out_f[idx, 1]
        for kk in range(n_used + 1):
            elev[n_nodes, kk] = nc[near] + off_lev[jb, kk]
        elen[n_nodes] = n_used + 1
        if not arrived:
            table_add(table, key)
        return idx
    return -1


@jit
def run_iterations(
    u: FloatArray,
    fc: FloatArray,
    ic: IntArray,
    offsets: IntArray,
    off_lev: IntArray,
    off_pos: IntArray,
    cum: NDArray[np.int32],
    tail_cum: IntArray,
    ni: IntArray,
    nb: IntArray,
    nc: IntArray,
    npar: IntArray,
    ng: FloatArray,
    elev: IntArray,
    elen: IntArray,
    table: IntArray,
    n_nodes: int,
    goal: FloatArray,
) -> tuple[int, int]:
    """Up to ``len(u)`` iterations; returns (iterations made, node count).

    On reaching s = 1 the iterations stop and ``goal`` holds (goal node, arrival fraction,
    arrival time [s]); otherwise ``goal`` is left as it is.
    """
    tau, horizon, big_l = fc[0], fc[1], fc[2]
    k, k_line = ic[0], ic[1]
    nears = np.zeros(k, np.int64)
    out_i = np.zeros((k, 5), np.int64)
    out_f = np.zeros((k, 4))
    for it in range(u.shape[0]):
        for r in range(k):
            t_r = tau + (horizon - tau) * u[it, r]
            s_r = big_l if r < k_line else 0.0 + (big_l - 0.0) * u[it, k + r - k_line]
            i_r = max(1, int(np.rint(t_r / tau)))
            nears[r] = _nearest(i_r, s_r, ni, nb, n_nodes, fc)
            _candidate(
                r,
                i_r,
                s_r,
                nears[r],
                ni,
                nb,
                nc,
                ng,
                offsets,
                off_lev,
                off_pos,
                cum,
                tail_cum,
                fc,
                ic,
                out_i,
                out_f,
            )
        idx = _add_best(
            nears, out_i, out_f, off_lev, ni, nb, nc, npar, ng, elev, elen, table, n_nodes, ic
        )
        if idx < 0:
            continue
        n_nodes += 1
        if out_i[idx, 4] == 1:
            goal[0], goal[1], goal[2] = n_nodes - 1, out_f[idx, 2], out_f[idx, 3]
            return it + 1, n_nodes
    return u.shape[0], n_nodes


@jit
def _dp_stage(
    i: int,
    states: IntArray,
    n_lev: int,
    dc_max: int,
    cum: NDArray[np.int32],
    tail_cum: IntArray,
    fc: FloatArray,
    ic: IntArray,
    mark: NDArray[np.bool_],
    parent_of: IntArray,
    touched: IntArray,
    best: FloatArray,
) -> int:
    """Expand the states of stage ``i`` (flat ``b * n_lev + c - c_min``, ascending; levels
    change by -q..q, in that order). An arrival sets ``best = (fraction, parent, level)`` (the
    first of the least fraction); otherwise the next states are marked (the last parent
    written wins) and listed in ``touched``. Returns the number listed."""
    tau, goal, park_clear, c_min, c_max = fc[0], fc[5], fc[6], ic[4], ic[5]
    n_touched = 0
    for flat in states:
        b, c = flat // n_lev, flat % n_lev + c_min
        for dc in range(-dc_max, dc_max + 1):
            c2 = c + dc
            if c2 < c_min or c2 > c_max or not _step_free(i, b, c, c2, cum, tail_cum, fc, ic):
                continue
            frac = _arrival_fraction(b, c, c2, goal)
            if math.isfinite(frac):
                if (i + frac) * tau >= park_clear - 1e-9 and frac < best[0]:
                    best[0], best[1], best[2] = frac, flat, c2
                continue
            nxt = (b + c + c2) * n_lev + (c2 - c_min)
            if not mark[nxt]:
                mark[nxt] = True
                touched[n_touched] = nxt
                n_touched += 1
            parent_of[nxt] = flat
    return n_touched


@jit
def dp_backtrack(
    hist_states: IntArray,
    hist_parents: IntArray,
    starts: IntArray,
    n_stages: int,
    flat: int,
    n_lev: int,
    c_min: int,
) -> IntArray:
    """Levels at the step boundaries from the start to state ``flat`` of stage ``n_stages``."""
    levels = np.empty(n_stages + 1, np.int64)
    levels[n_stages] = flat % n_lev + c_min
    for s in range(n_stages - 1, -1, -1):
        lo, hi = starts[s], starts[s + 1]
        k = lo + np.searchsorted(hist_states[lo:hi], flat)
        flat = hist_parents[k]
        levels[s] = flat % n_lev + c_min
    return levels


@jit
def _grown(a: IntArray, size: int) -> IntArray:
    """``a`` with room for at least ``size`` entries (doubling)."""
    if size <= a.size:
        return a
    out = np.zeros(max(size, 2 * a.size), np.int64)
    out[: a.size] = a
    return out


@jit
def _store_stage(
    i: int,
    m: int,
    touched: IntArray,
    mark: NDArray[np.bool_],
    parent_of: IntArray,
    cur: IntArray,
    hist_s: IntArray,
    hist_p: IntArray,
    starts: IntArray,
) -> tuple[IntArray, IntArray]:
    """Make the ``m`` touched states the current ones (ascending) and store them with their
    parents as stage ``i + 1``; returns the (possibly grown) history arrays."""
    states = np.sort(touched[:m])
    mark[states] = False
    cur[:m] = states
    end = starts[i] + m
    hist_s, hist_p = _grown(hist_s, end), _grown(hist_p, end)
    hist_s[starts[i] : end] = states
    hist_p[starts[i] : end] = parent_of[states]
    starts[i + 1] = end
    return hist_s, hist_p


@jit
def dp_advance(
    limit: int,
    n_stages: int,
    fc: FloatArray,
    ic: IntArray,
    cum: NDArray[np.int32],
    tail_cum: IntArray,
    prog: IntArray,
    best: FloatArray,
    cur: IntArray,
    mark: NDArray[np.bool_],
    parent_of: IntArray,
    touched: IntArray,
    hist_s: IntArray,
    hist_p: IntArray,
    starts: IntArray,
) -> tuple[IntArray, IntArray]:
    """Advance the forward DP by whole stages until ``limit`` more states are expanded (-1:
    no limit) or it ends; returns the (possibly grown) history of states and parents.

    ``prog = (stage, states expanded, current states, outcome)``; outcome 0: running,
    1: an arrival (``best = (fraction, parent, level)``, the first of the least fraction),
    2: no state survives, 3: ``n_stages`` made. States are flat ``b * n_lev + c - c_min``.
    """
    n_lev = ic[5] - ic[4] + 1
    first = prog[1]
    while prog[3] == 0 and (limit < 0 or prog[1] - first < limit):
        i, n_cur = prog[0], prog[2]
        prog[1] += n_cur
        m = _dp_stage(
            i, cur[:n_cur], n_lev, ic[3], cum, tail_cum, fc, ic, mark, parent_of, touched, best
        )
        if math.isfinite(best[0]):
            prog[3] = 1
        elif m == 0:
            prog[3] = 2
        else:
            hist_s, hist_p = _store_stage(
                i, m, touched, mark, parent_of, cur, hist_s, hist_p, starts
            )
            prog[0], prog[2] = i + 1, m
            if i + 1 >= n_stages:
                prog[3] = 3
    return hist_s, hist_p
