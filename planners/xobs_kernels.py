"""Compiled coarse-to-fine prefilter of X_obs (:mod:`planners.xobs`): the near (row, column) pairs.

A pair (obstacle row ``a``, path column ``b``) is *near* when the centre distance is at most
the sum of the two circumradii, ``dx^2 + dy^2 <= (rad_o + rad_s)^2``: only near pairs can
overlap, and only they get the exact rectangle test. Coarse step: rows and columns are grouped
in blocks of ``block`` consecutive cells, each block bounded by the circle about its first
centre that holds every circle of the block. Two blocks whose circles are apart cannot hold a
near pair (triangle inequality), so their pairs are skipped; the bound is widened by
``SLACK`` [m] against rounding, so the set of near pairs is exactly the brute-force one.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from dsbp_env.jit import jit

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
SLACK = 1e-6  # [m]


@jit
def block_circles(xy: FloatArray, rad: FloatArray, block: int) -> FloatArray:
    """(ceil(n / block), 3): centre x, y and radius of each block's bounding circle."""
    n = xy.shape[0]
    nb = (n + block - 1) // block
    out = np.zeros((nb, 3))
    for k in range(nb):
        i0 = k * block
        cx, cy = xy[i0, 0], xy[i0, 1]
        r = 0.0
        for i in range(i0, min(i0 + block, n)):
            r = max(r, math.hypot(xy[i, 0] - cx, xy[i, 1] - cy) + rad[i])
        out[k, 0], out[k, 1], out[k, 2] = cx, cy, r
    return out


@jit
def _near_in_blocks(
    xy_o: FloatArray,
    rad_o: FloatArray,
    xy_s: FloatArray,
    rad_s: FloatArray,
    a0: int,
    a1: int,
    b0: int,
    b1: int,
    ia: IntArray,
    ib: IntArray,
    m: int,
) -> int:
    """Append the near pairs of rows a0..a1-1 x columns b0..b1-1; returns the new count."""
    for a in range(a0, a1):
        for b in range(b0, b1):
            dx = xy_o[a, 0] - xy_s[b, 0]
            dy = xy_o[a, 1] - xy_s[b, 1]
            reach = rad_o[a] + rad_s[b]
            if dx * dx + dy * dy <= reach * reach:
                if m == ia.size:
                    return -1
                ia[m], ib[m] = a, b
                m += 1
    return m


@jit
def near_pairs(
    xy_o: FloatArray,
    rad_o: FloatArray,
    xy_s: FloatArray,
    rad_s: FloatArray,
    block: int,
    ia: IntArray,
    ib: IntArray,
) -> int:
    """Fill ``ia``/``ib`` with the near pairs (row-block major); returns their count, or -1
    when the output arrays are too small (call again with larger ones)."""
    circ_o = block_circles(xy_o, rad_o, block)
    circ_s = block_circles(xy_s, rad_s, block)
    n_o, n_s = xy_o.shape[0], xy_s.shape[0]
    m = 0
    for ka in range(circ_o.shape[0]):
        for kb in range(circ_s.shape[0]):
            gap = math.hypot(circ_o[ka, 0] - circ_s[kb, 0], circ_o[ka, 1] - circ_s[kb, 1])
            if gap > circ_o[ka, 2] + circ_s[kb, 2] + SLACK:
                continue
            m = _near_in_blocks(
                xy_o,
                rad_o,
                xy_s,
                rad_s,
                ka * block,
                min((ka + 1) * block, n_o),
                kb * block,
                min((kb + 1) * block, n_s),
                ia,
                ib,
                m,
            )
            if m < 0:
                return -1
    return m
