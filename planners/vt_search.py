"""The state of one VT search (:mod:`planners.vt`): level-change tables, tree storage, steps.

``VTSearch.start(config, lattice, v_max)`` sets up the sampling horizon, the level-change
tables and the tree (the root at (0, 0) at the start level); ``advance(rng, n)`` makes up to
``n`` iterations in the compiled loop of :mod:`planners.vt_kernels` with exactly the draws the
NumPy formulation makes (the generator is left where n sequential iterations would leave it,
so a search split into calls draws the same numbers as one call); ``tree()`` and
``timing_knots()`` read the result.

Level-change tables: a profile of ``n`` steps toward the end level ``c0 + offsets[j]`` moves
at most ``q`` levels per step; its levels are ``c0 + off_lev[j, :n + 1]`` and its positions
``2 c0 k + off_pos[j, k]`` units after ``k`` steps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planners.result import Tree
from planners.timing_lattice import TimingLattice, timing_from_levels
from planners.vt_kernels import lattice_constants, run_iterations, table_add, table_rehash

IntArray = NDArray[np.int64]


def level_tables(q: int, n_max: int) -> tuple[IntArray, IntArray, IntArray]:
    """``(offsets (J,), off_lev (J, n_max + 1), off_pos (J, n_max + 1))``, J = 2 q n_max + 1."""
    offsets = np.arange(-q * n_max, q * n_max + 1)
    ks = np.arange(n_max + 1)
    off_lev = np.clip(offsets[:, None], -q * ks[None, :], q * ks[None, :])
    off_pos = np.concatenate(
        [
            np.zeros((offsets.size, 1), np.int64),
            np.cumsum(off_lev[:, :-1] + off_lev[:, 1:], axis=1),
        ],
        axis=1,
    )
    return offsets, off_lev, off_pos


@dataclass
class VTSearch:
    """Tables, constants and the growing tree of one VT search."""

    lattice: TimingLattice
    fc: NDArray[np.float64]  # float constants (see planners.vt_kernels)
    ic: IntArray  # int constants (see planners.vt_kernels)
    tables: tuple[IntArray, IntArray, IntArray]  # offsets, off_lev, off_pos
    nodes: dict[str, NDArray]  # ni, nb, nc, npar, ng, elev, elen, table
    n_nodes: int = 1
    goal: tuple[int, float, float] = (-1, math.nan, math.nan)  # node, fraction, time [s]

    @classmethod
    def start(
        cls,
        k: int,
        max_edge_time: float,
        line_max: bool,
        lat: TimingLattice,
        horizon: float,
        v_max: float,
    ) -> VTSearch:
        """A search with ``k`` samples per iteration, edges of at most ``max_edge_time`` [s]."""
        n_max = max(1, round(max_edge_time / lat.step))
        fc, ic = lattice_constants(
            lat, k=k, n_max=n_max, line_max=line_max, horizon=horizon, v_max=v_max
        )
        search = cls(lat, fc, ic, level_tables(lat.q, n_max), _empty_nodes(n_max, 256))
        root = search.nodes
        root["nc"][0] = lat.c0
        root["elev"][0, 0], root["elen"][0] = lat.c0, 1
        table_add(root["table"], (lat.c0 - lat.c_min))  # key of (step 0, units 0, level c0)
        return search

    @property
    def n_max(self) -> int:
        """Most lattice steps per extension."""
        return int(self.ic[2])

    @property
    def reached(self) -> bool:
        """Whether the search has reached s = 1."""
        return self.goal[0] >= 0

    def advance(self, rng: np.random.Generator, n: int) -> int:
        """Up to ``n`` iterations (fewer when s = 1 is reached); returns how many were made."""
        k, k_line = int(self.ic[0]), int(self.ic[1])
        width = 2 * k - k_line
        state = rng.bit_generator.state
        u = rng.random((n, width))
        self._reserve(n)
        nd = self.nodes
        goal = np.array([-1.0, math.nan, math.nan])
        made, self.n_nodes = run_iterations(
            u,
            self.fc,
            self.ic,
            *self.tables,
            self.lattice.grid._cum,
            self.lattice.grid._tail_cum,
            nd["ni"],
            nd["nb"],
            nd["nc"],
            nd["npar"],
            nd["ng"],
            nd["elev"],
            nd["elen"],
            nd["table"],
            self.n_nodes,
            goal,
        )
        if made < n:  # leave the generator where `made` iterations leave it
            rng.bit_generator.state = state
            rng.random((made, width))
        if goal[0] >= 0:
            self.goal = (int(goal[0]), float(goal[1]), float(goal[2]))
        return int(made)

    def _reserve(self, n: int) -> None:
        """Room for ``n`` more nodes (one per iteration at most) and a sparse hash set."""
        nd = self.nodes
        need = self.n_nodes + n
        cap = nd["ni"].size
        if need > cap:
            cap = max(2 * cap, need)
            for name in ("ni", "nb", "nc", "npar", "ng", "elen"):
                nd[name] = np.resize(nd[name], cap)
            elev = np.zeros((cap, nd["elev"].shape[1]), np.int64)
            elev[: self.n_nodes] = nd["elev"][: self.n_nodes]
            nd["elev"] = elev
        if 2 * need > nd["table"].size:
            nd["table"] = table_rehash(nd["table"], 1 << (4 * need - 1).bit_length())

    def edge_levels(self, node: int) -> IntArray:
        """The speed levels of the edge that reaches ``node`` (at its lattice steps)."""
        return self.nodes["elev"][node, : self.nodes["elen"][node]]

    def chain(self) -> list[int]:
        """Nodes from the root to the goal node."""
        npar = self.nodes["npar"]
        nodes = [self.goal[0]]
        while npar[nodes[-1]] >= 0:
            nodes.append(int(npar[nodes[-1]]))
        return nodes[::-1]

    def timing_knots(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Knots (t [s], s [m], v [m/s]) of the timing from the root to the goal node."""
        lat, nd = self.lattice, self.nodes
        all_t, all_s, all_v = [np.zeros(1)], [np.zeros(1)], [np.array([lat.c0 * lat.dv])]
        for node in self.chain()[1:]:
            par = int(nd["npar"][node])
            fr = self.goal[1] if node == self.goal[0] else math.nan
            t_k, s_k, v_k = timing_from_levels(
                lat, int(nd["ni"][par]), int(nd["nb"][par]), self.edge_levels(node), fr
            )
            all_t.append(t_k[1:])
            all_s.append(s_k[1:])
            all_v.append(v_k[1:])
        return np.concatenate(all_t), np.concatenate(all_s), np.concatenate(all_v)

    def tree(self) -> Tree:
        """The tree in (t [s], s / L), each edge sampled at its lattice steps."""
        lat, nd, n = self.lattice, self.nodes, self.n_nodes
        big_l, n_max = lat.grid.path_length, self.n_max
        ni, nb, npar = nd["ni"][:n], nd["nb"][:n], nd["npar"][:n]
        pos = np.column_stack([ni * lat.step, nb * lat.unit / big_l])
        edges = np.repeat(pos[:, None, :], n_max + 2, axis=1)
        if n > 1:
            _fill_edges(edges, pos, lat, nd, n)
        if self.reached:
            node = self.goal[0]
            par = int(npar[node])
            t_k, s_k, _ = timing_from_levels(
                lat, int(ni[par]), int(nb[par]), self.edge_levels(node), self.goal[1]
            )
            m = t_k.size
            edges[node, :m, 0], edges[node, :m, 1] = t_k, s_k / big_l
            edges[node, m:] = edges[node, m - 1]
            pos[node] = edges[node, m - 1]
        return Tree(pos, npar.copy(), edges=edges)


def _empty_nodes(n_max: int, cap: int) -> dict[str, NDArray]:
    return {
        "ni": np.zeros(cap, np.int64),
        "nb": np.zeros(cap, np.int64),
        "nc": np.zeros(cap, np.int64),
        "npar": np.full(cap, -1, np.int64),
        "ng": np.zeros(cap),
        "elev": np.zeros((cap, n_max + 1), np.int64),
        "elen": np.zeros(cap, np.int64),
        "table": np.full(1024, -1, np.int64),
    }


def _fill_edges(
    edges: NDArray[np.float64],
    pos: NDArray[np.float64],
    lat: TimingLattice,
    nd: dict[str, NDArray],
    n: int,
) -> None:
    """Edges of nodes 1..n-1 (no arrival fraction; the goal edge is redone by the caller)."""
    big_l = lat.grid.path_length
    par = nd["npar"][1:n]
    lv = nd["elev"][1:n].astype(np.float64)
    length = nd["elen"][1:n]
    cols = lv.shape[1]
    steps = np.concatenate(
        [np.zeros((n - 1, 1)), np.cumsum(lv[:, :-1] + lv[:, 1:], axis=1)], axis=1
    )
    t = (nd["ni"][par][:, None] + np.arange(cols)[None, :]) * lat.step
    s = (nd["nb"][par][:, None] + steps) * lat.unit
    last = np.minimum(np.arange(cols)[None, :], length[:, None] - 1)  # pad with the end
    rows = np.arange(n - 1)[:, None]
    edges[1:n, :cols, 0] = t[rows, last]
    edges[1:n, :cols, 1] = s[rows, last] / big_l
    edges[1:n, cols:] = edges[1:n, cols - 1 : cols]
    pos[1:n] = edges[1:n, cols - 1]
