"""What a planner returns: status, budget, statistics, the tree and the result record.

Statuses (``PlannerStatus``):

- ``EXACT``: the path ends inside the goal region.
- ``APPROXIMATE``: the budget ran out; the path leads to the tree node nearest the goal, and that
  node is strictly nearer the goal than the start is (some progress was made).
- ``TIMEOUT``: the budget ran out with no progress toward the goal; the path is empty.
- ``INVALID_START``: the start pose is out of bounds or in collision (with the margin).
- ``INVALID_GOAL``: the goal centre is out of bounds or no footprint could be valid there.
- ``INFEASIBLE``: proven unsolvable before searching (e.g. the goal is not connected to the start
  in the free space of the configuration-space distance field).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from enum import Enum
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dsbp_env._util.config_dict import checked_config_dict
from dsbp_env._util.fields import integer, real, validate_fields
from dsbp_env.errors import ConfigError
from planners.trajectory import Trajectory


class PlannerStatus(Enum):
    """Outcome of ``solve``; only ``EXACT`` counts as success."""

    EXACT = "exact"
    APPROXIMATE = "approximate"
    TIMEOUT = "timeout"
    INVALID_START = "invalid_start"
    INVALID_GOAL = "invalid_goal"
    INFEASIBLE = "infeasible"


@dataclass(frozen=True)
class Budget:
    """Planning budget: stop after ``max_iterations`` iterations and/or ``max_seconds`` [s].

    At least one limit must be set; whichever is reached first stops the planner.
    """

    max_iterations: int | None = integer(None, lo=1, optional=True)  # iterations (samples
    # drawn)
    max_seconds: float | None = real(5.0, lo=0.0, lo_open=True, optional=True)  # wall-clock
    # seconds [s]

    def __post_init__(self) -> None:
        if self.max_iterations is None and self.max_seconds is None:
            raise ConfigError("Budget needs max_iterations or max_seconds (both are None)")
        validate_fields(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Budget:
        """Build from a dict; unknown keys raise a ValueError naming them."""
        return cls(**checked_config_dict(cls, data))

    def exhausted(self, iterations: int, seconds: float) -> bool:
        """True once either limit is reached."""
        if self.max_iterations is not None and iterations >= self.max_iterations:
            return True
        return self.max_seconds is not None and seconds >= self.max_seconds


class DeadlinePassed(TimeoutError):
    """A phase stopped at its deadline (``time.perf_counter()`` seconds) before it ended.

    Raised between bounded chunks of work (no half-built result escapes); the planner that set
    the deadline reports ``TIMEOUT``.
    """


def check_deadline(deadline: float, phase: str) -> None:
    """Raise :class:`DeadlinePassed` (naming ``phase``) once ``time.perf_counter()`` has
    reached ``deadline``."""
    if time.perf_counter() >= deadline:
        raise DeadlinePassed(f"{phase} stopped at its deadline")


@dataclass(frozen=True)
class PlanStats:
    """Counters of one ``solve`` call."""

    iterations: int  # samples drawn
    nodes: int  # tree size including the root
    seconds: float  # wall-clock time of solve [s]


@dataclass(frozen=True)
class Tree:
    """A search tree: node positions, parent indices (-1 for the root) and optional states.

    ``edges`` (optional, (n, S, 2)) holds the sampled positions of the motion that reaches each
    node from its parent (row 0, the root, is ignored); with it ``segments()`` draws the true
    curved edges instead of straight chords.
    """

    positions: NDArray[np.float64]  # (n, 2) [m]
    parents: NDArray[np.int64]  # (n,) parent index, -1 for the root
    states: NDArray[np.float64] | None = None  # (n, 6) full states, optional
    edges: NDArray[np.float64] | None = field(default=None, repr=False)  # (n, S, 2) optional

    def __post_init__(self) -> None:
        pos = np.asarray(self.positions, dtype=np.float64).reshape(-1, 2)
        par = np.asarray(self.parents, dtype=np.int64).reshape(-1)
        if par.shape[0] != pos.shape[0]:
            raise ValueError(
                f"Tree.parents has {par.shape[0]} entries but positions has {pos.shape[0]}"
            )
        if np.any(par >= pos.shape[0]) or np.any(par < -1):
            raise ValueError("Tree.parents must be -1 or a valid node index")
        object.__setattr__(self, "positions", pos)
        object.__setattr__(self, "parents", par)
        if self.states is not None:
            st = np.asarray(self.states, dtype=np.float64)
            if st.shape != (pos.shape[0], 6):
                raise ValueError(f"Tree.states must have shape ({pos.shape[0]}, 6), got {st.shape}")
            object.__setattr__(self, "states", st)
        if self.edges is not None:
            ed = np.asarray(self.edges, dtype=np.float64)
            if ed.ndim != 3 or ed.shape[0] != pos.shape[0] or ed.shape[2] != 2:
                raise ValueError(
                    f"Tree.edges must have shape ({pos.shape[0]}, S, 2), got {ed.shape}"
                )
            object.__setattr__(self, "edges", ed)

    @classmethod
    def empty(cls) -> Tree:
        """A tree with no nodes."""
        return cls(np.zeros((0, 2)), np.zeros(0, dtype=np.int64))

    @property
    def n_nodes(self) -> int:
        """Number of nodes."""
        return int(self.positions.shape[0])

    def segments(self) -> NDArray[np.float64]:
        """(E, 2, 2) line segments for drawing (parent→child chords, or the sampled edges)."""
        child = np.flatnonzero(self.parents >= 0)
        if child.size == 0:
            return np.zeros((0, 2, 2))
        if self.edges is None:
            return np.stack([self.positions[self.parents[child]], self.positions[child]], axis=1)
        pts = self.edges[child]  # (c, S, 2)
        return np.stack([pts[:, :-1], pts[:, 1:]], axis=2).reshape(-1, 2, 2)


class PlannerResult:
    """What every planner's ``solve`` returns: ``status``, ``stats`` and ``message``.

    The base of :class:`PlanResult` (IRRT/RRT), ``planners.vt.VTResult`` and
    ``planners.dsbp.DSBPResult``; each adds its own outcome (path, timing, per-car plans).
    """

    status: PlannerStatus
    stats: PlanStats
    message: str

    @property
    def success(self) -> bool:
        """True iff the status is ``EXACT``."""
        return self.status is PlannerStatus.EXACT


@dataclass(frozen=True)
class PlanResult(PlannerResult):
    """Status, path (never None; empty on failure), tree and stats of one ``solve`` call."""

    status: PlannerStatus
    path: Trajectory
    tree: Tree
    stats: PlanStats
    message: str = ""  # human-readable reason (why it failed, or which goal check passed)
