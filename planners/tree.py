"""Growable node storage of the kinodynamic RRT/IRRT tree (preallocated arrays, doubling).

Each node stores its full state, its parent, its cost-to-come ``g`` (travelled distance [m]),
its time index ``step`` (time = ``step * dt`` from the start), and the motion that reached it:
its integrated states (one row per step) and the steering angle held over each step.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from planners.result import Tree
from planners.trajectory import Trajectory


class TreeBuffer:
    """Node arrays with amortised O(1) insertion and vectorised nearest/ancestor queries."""

    def __init__(self, root: NDArray[np.float64], capacity: int = 256) -> None:
        self.n = 0
        self.capacity = 0
        self.edges: list[NDArray[np.float64]] = []
        self.edge_steer: list[NDArray[np.float64]] = []
        self._grow(max(int(capacity), 2))
        self.add(
            root[None],
            np.array([-1]),
            np.zeros(1),
            np.zeros(1, np.int64),
            [np.zeros((0, 6))],
            [np.zeros(0)],
        )

    def _grow(self, cap: int) -> None:
        n = self.n

        def grow(name: str, shape: tuple[int, ...], dtype: type) -> None:
            new = np.zeros((cap, *shape), dtype=dtype)
            if n:
                new[:n] = getattr(self, name)[:n]
            setattr(self, name, new)

        grow("xy", (2,), np.float64)
        grow("states", (6,), np.float64)
        grow("parent", (), np.int64)
        grow("g", (), np.float64)
        grow("step", (), np.int64)
        self.capacity = cap

    def add(
        self,
        states: NDArray[np.float64],
        parents: NDArray[np.int64],
        g: NDArray[np.float64],
        step: NDArray[np.int64],
        edges: list[NDArray[np.float64]],
        edge_steer: list[NDArray[np.float64]],
    ) -> NDArray[np.int64]:
        """Append B nodes: states (B, 6), …, edges B arrays (n_i, 6), steer B arrays (n_i,)."""
        b = states.shape[0]
        while self.n + b > self.capacity:
            self._grow(2 * self.capacity)
        ids = np.arange(self.n, self.n + b)
        self.xy[ids] = states[:, :2]
        self.states[ids] = states
        self.parent[ids] = parents
        self.g[ids] = g
        self.step[ids] = step
        self.edges.extend(edges)
        self.edge_steer.extend(edge_steer)
        self.n += b
        return ids

    def nearest(self, points: NDArray[np.float64]) -> NDArray[np.intp]:
        """(B,) index of the node nearest each point (B, 2), Euclidean position distance."""
        xy = self.xy[: self.n]
        dx = xy[:, 0, None] - points[None, :, 0]
        dy = xy[:, 1, None] - points[None, :, 1]
        return np.argmin(dx * dx + dy * dy, axis=0)

    def k_nearest_vectors(self, nodes: NDArray[np.intp], k: int) -> NDArray[np.int64]:
        """(B, k) K-nearest vectors: node, parent, k - 2 further ancestors; -1 past the root."""
        out = np.full((nodes.shape[0], k), -1, dtype=np.int64)
        out[:, 0] = nodes
        for j in range(1, k):
            prev = out[:, j - 1]
            out[:, j] = np.where(prev >= 0, self.parent[np.maximum(prev, 0)], -1)
        return out

    def lineage(self, node: int) -> list[int]:
        """Node ids from the root to ``node``."""
        out = [int(node)]
        while self.parent[out[-1]] >= 0:
            out.append(int(self.parent[out[-1]]))
        return out[::-1]

    def trajectory_to(self, node: int, dt: float) -> Trajectory:
        """The timed path root→``node``: states every ``dt`` and the held steering angles."""
        ids = self.lineage(node)
        parts = [self.states[ids[0]][None]]
        inputs = []
        for i in ids[1:]:
            parts.append(self.edges[i])
            inputs.append(self.edge_steer[i])
        states = np.concatenate(parts, axis=0)
        last = inputs[-1][-1:] if inputs else np.zeros(1)
        steer = np.concatenate([*inputs, last])
        t = (self.step[ids[0]] + np.arange(states.shape[0])) * dt
        return Trajectory(t, states, steer)

    def to_tree(self) -> Tree:
        """Immutable ``Tree`` with the sampled curved edges (n, S, 2) for drawing."""
        n = self.n
        lens = np.array([e.shape[0] for e in self.edges[:n]], dtype=np.int64)
        s = int(lens.max(initial=0)) + 1
        buf = np.empty((n, s, 2))
        par = self.parent[:n]
        buf[:, 0] = np.where((par >= 0)[:, None], self.xy[np.maximum(par, 0)], self.xy[:n])
        if lens.sum():
            flat = np.concatenate([e[:, :2] for e in self.edges[:n]], axis=0)
            rows = np.repeat(np.arange(n), lens)
            starts = np.repeat(np.cumsum(lens) - lens, lens)
            buf[rows, np.arange(flat.shape[0]) - starts + 1] = flat
        idx = np.minimum(np.arange(s)[None, :], lens[:, None])
        edges = buf[np.arange(n)[:, None], idx]
        return Tree(self.xy[:n].copy(), par.copy(), self.states[:n].copy(), edges)
