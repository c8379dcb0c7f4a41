"""Per-episode metrics of a multi-car episode, computed from what an ``EpisodeRecorder`` saw.

Definitions (one episode; "car" = one agent of the scenario):

* ``success``: every car reached its goal disc (no collision, no timeout).
* ``per_car_success``: per car, whether it reached its goal; ``car_success_rate`` is their mean.
* ``outcomes``: per car ``"goal"``, ``"obstacle"``, ``"vehicle"``, ``"boundary"`` (the env's
  collision kinds) or ``"timeout"`` (truncated at ``max_steps``); ``collisions_<kind>`` counts
  the cars that crashed that way.
* ``makespan_s``: for a successful episode, the time [s] at which the LAST car reached its
  goal (the env's substep-exact event time); ``None`` otherwise.
* ``path_length_m``: per car, the length [m] of the polyline through its centre at every control
  step while it drove (its final pose is where it stopped); ``mean_path_length_m`` averages the
  cars that reached their goal (``None`` if none did).
* ``min_separation_m``: the least EXACT distance [m] between the footprints (oriented
  length × width rectangles, ``shapely.distance``) of two cars that were both still driving at
  the start of a control step, sampled at the start pose and after every control step (a car
  that stopped in that step is taken at the pose where it stopped, so a car-car collision gives
  0). Wrecks left on the road and cars that left at their goal do not count. ``None`` with fewer
  than two cars. Sampling every control period (0.1 s) can miss a closer approach between
  samples by at most ``2 × speed × period / 2`` (about 1 m per car at 10 m/s); collisions are
  never missed (the env checks every substep and reports them as ``"vehicle"``).
* ``episode_return``: the sum over cars of their rewards; ``returns`` per car.
* ``compute_ms_per_decision``: wall time of ``policy.act`` [ms] divided by the number of
  ``act`` calls (one call decides for every live car); ``reset_ms`` is the time of
  ``policy.reset`` (the expert plans there). Timings depend on the machine and are the only
  fields that differ between two runs of the same episode.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
import shapely

from dsbp_env._util.types import BoolArray, FloatArray
from dsbp_env.envs.infos import collision_name
from dsbp_env.geometry import footprint_corners

COLLISION_KINDS: tuple[str, ...] = ("obstacle", "vehicle", "boundary")
OUTCOMES: tuple[str, ...] = ("goal", *COLLISION_KINDS, "timeout")
TIMING_FIELDS: tuple[str, ...] = ("compute_ms_per_decision", "reset_ms", "wall_s")


@dataclass(frozen=True)
class EpisodeMetrics:
    """Everything measured in one episode of (scenario, policy, seed); JSON-friendly."""

    group: str  # table row: the --scenario argument's name (a procedural set is one group)
    scenario: str  # the scenario actually driven
    scenario_index: int  # index of the scenario inside its group
    policy: str  # policy label (table column)
    episode: int  # episode index within (group, scenario_index)
    seed: int  # env and policy seed of the episode
    n_cars: int
    success: bool
    per_car_success: tuple[bool, ...]
    outcomes: tuple[str, ...]  # per car, one of OUTCOMES
    collisions_obstacle: int  # cars that hit an obstacle
    collisions_vehicle: int  # cars that hit another car (or a wreck)
    collisions_boundary: int  # cars that left the bounds
    timeouts: int  # cars truncated at max_steps
    makespan_s: float | None  # time the last car reached its goal [s] (successful episodes)
    arrival_times_s: tuple[float | None, ...]  # per car, time it reached its goal [s]
    path_length_m: tuple[float, ...]  # per car, distance driven [m]
    mean_path_length_m: float | None  # mean over the cars that reached their goal [m]
    min_separation_m: float | None  # least footprint distance of two driving cars [m]
    episode_return: float  # sum of every car's rewards
    returns: tuple[float, ...]  # per car
    steps: int  # control steps
    sim_time_s: float  # simulated time [s]
    decisions: int  # policy.act calls
    compute_ms_per_decision: float  # mean wall time of one policy.act call [ms]
    reset_ms: float  # wall time of policy.reset [ms]
    wall_s: float = 0.0  # wall time of the whole episode [s]
    extra: dict[str, Any] = field(default_factory=dict)  # policy-specific (e.g. replans)

    @property
    def car_success_rate(self) -> float:
        """Fraction of the cars that reached their goal."""
        return sum(self.per_car_success) / self.n_cars

    @property
    def key(self) -> tuple[str, int, str, int]:
        """Identity of the episode in an evaluation: (group, scenario_index, policy, episode)."""
        return (self.group, self.scenario_index, self.policy, self.episode)

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (lists instead of tuples), JSON-serialisable without NaN."""
        d = asdict(self)
        for k, v in d.items():
            if isinstance(v, tuple):
                d[k] = list(v)
        return d

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> EpisodeMetrics:
        """Inverse of ``to_dict``; unknown or missing keys raise a ValueError."""
        names = {f for f in cls.__dataclass_fields__}
        unknown = sorted(set(data) - names)
        if unknown:
            raise ValueError(f"episode record: unknown key(s) {unknown}")
        values = {k: tuple(v) if isinstance(v, list) else v for k, v in data.items()}
        try:
            return cls(**values)
        except TypeError as exc:
            raise ValueError(f"episode record: {exc}") from None

    def deterministic_dict(self) -> dict[str, Any]:
        """``to_dict`` without the wall-clock timings (equal for equal episodes): the
        ``TIMING_FIELDS`` and the ``extra`` entries named ``*seconds``, ``*_s`` or ``*_ms``."""
        d = self.to_dict()
        for k in TIMING_FIELDS:
            d.pop(k, None)
        d["extra"] = {k: v for k, v in d["extra"].items() if not _is_timing(k)}
        return d


def _is_timing(key: str) -> bool:
    return key.endswith(("seconds", "_s", "_ms"))


def min_footprint_separation(
    poses: FloatArray, active: BoolArray, length: FloatArray, width: FloatArray
) -> float | None:
    """Least exact footprint distance [m] over samples and pairs of active cars.

    Args:
        poses: ``(T, N, 3)`` poses (x [m], y [m], theta [rad]) of the N cars at T samples.
        active: ``(T, N)`` which cars count at each sample.
        length: ``(N,)`` car lengths [m].
        width: ``(N,)`` car widths [m].

    Returns ``None`` if no sample has two active cars; 0.0 if two footprints overlap.
    """
    poses = np.asarray(poses, dtype=np.float64)
    active = np.asarray(active, dtype=bool)
    t, n = active.shape
    if poses.shape != (t, n, 3):
        raise ValueError(f"poses must be (T, N, 3) = ({t}, {n}, 3), got {poses.shape}")
    if n < 2:
        return None
    i, j = np.triu_indices(n, k=1)
    both = active[:, i] & active[:, j]  # (T, P)
    if not both.any():
        return None
    rows = np.flatnonzero(both.any(axis=1))
    sub = poses[rows].reshape(-1, 3)
    corners = footprint_corners(
        sub,
        np.tile(np.asarray(length, float), rows.size),
        np.tile(np.asarray(width, float), rows.size),
    )
    polys = shapely.polygons(corners).reshape(rows.size, n)
    mask = both[rows]
    dist = shapely.distance(polys[:, i][mask], polys[:, j][mask])
    return float(np.min(dist))


def path_lengths(positions: FloatArray) -> FloatArray:
    """Per car, the length [m] of the polyline through ``positions`` ``(T, N, 2)``."""
    positions = np.asarray(positions, dtype=np.float64)
    if positions.shape[0] < 2:
        return np.zeros(positions.shape[1])
    step = np.diff(positions, axis=0)
    return np.sqrt((step * step).sum(axis=2)).sum(axis=0)


def _finite_or_none(x: float | None) -> float | None:
    if x is None or not math.isfinite(x):
        return None
    return float(x)


def _arrival_times(event: Any, reached: tuple[bool, ...]) -> list[float | None]:
    """Per car, the time [s] it reached its goal (``event``: the world's event times), or
    None (not reached, or no finite event time)."""
    arrivals: list[float | None] = []
    for k, at_goal in enumerate(reached):
        if at_goal and event is not None and math.isfinite(float(event[k])):
            arrivals.append(round(float(event[k]), 9))
        else:
            arrivals.append(None)
    return arrivals


class EpisodeRecorder:
    """Collects what the metrics need while an episode runs (poses, outcomes, rewards, timing).

    Call ``start(env)`` after ``env.reset``; ``record_step(env, rewards, terminations,
    truncations, infos)`` after every ``env.step``; ``timed_act`` / ``timed_reset`` wrap the
    policy calls; ``finish(...)`` returns the ``EpisodeMetrics``.
    """

    def __init__(self) -> None:
        self._poses: list[FloatArray] = []
        self._active: list[BoolArray] = []
        self.act_seconds = 0.0
        self.decisions = 0
        self.reset_seconds = 0.0

    def start(self, env: Any) -> None:
        """Remember the cars and their start poses."""
        self.agents: list[str] = list(env.possible_agents)
        self._index = {a: k for k, a in enumerate(self.agents)}
        n = len(self.agents)
        world = env.world
        self.length = np.asarray(world.length, dtype=np.float64)
        self.width = np.asarray(world.width, dtype=np.float64)
        self.outcomes: list[str | None] = [None] * n
        self.returns = np.zeros(n)
        self.steps = 0
        self.period = float(env.config.control_period)
        self._poses = [world.states[:, :3].copy()]
        self._active = [np.ones(n, dtype=bool)]
        self._driving = np.ones(n, dtype=bool)

    def record_step(
        self,
        env: Any,
        rewards: dict[str, float],
        terminations: dict[str, bool],
        truncations: dict[str, bool],
        infos: dict[str, dict[str, Any]],
    ) -> None:
        """Account for one ``env.step``: poses after it, rewards, and the cars that stopped."""
        self.steps += 1
        self._poses.append(env.world.states[:, :3].copy())
        self._active.append(self._driving.copy())  # driving at the start of this step
        for agent, r in rewards.items():
            self.returns[self._index[agent]] += float(r)
        for agent in set(terminations) | set(truncations):
            k = self._index[agent]
            if self.outcomes[k] is not None:
                continue
            info = infos.get(agent, {})
            if terminations.get(agent, False):
                if info.get("goal_reached"):
                    self.outcomes[k] = "goal"
                elif collision_name(info.get("collision", 0)) in COLLISION_KINDS:
                    self.outcomes[k] = collision_name(info["collision"])
                else:  # terminated for a reason the env does not name
                    self.outcomes[k] = "timeout"
                self._driving[k] = False
            elif truncations.get(agent, False):
                self.outcomes[k] = "timeout"
                self._driving[k] = False

    def finish(
        self,
        env: Any,
        *,
        group: str,
        scenario_index: int,
        policy: str,
        episode: int,
        seed: int,
        wall_s: float = 0.0,
        extra: dict[str, Any] | None = None,
    ) -> EpisodeMetrics:
        """The metrics of the finished episode (cars still driving count as timeouts)."""
        outcomes = tuple(o if o is not None else "timeout" for o in self.outcomes)
        n = len(outcomes)
        reached = tuple(o == "goal" for o in outcomes)
        world = env.world
        arrivals = _arrival_times(getattr(world, "event_time", None), reached)
        success = all(reached)
        done_times = [a for a in arrivals if a is not None]
        makespan = max(done_times) if success and len(done_times) == n else None
        poses = np.stack(self._poses)
        lengths = path_lengths(poses[:, :, :2])
        goal_lengths = [float(lengths[k]) for k in range(n) if reached[k]]
        sep = min_footprint_separation(poses, np.stack(self._active), self.length, self.width)
        decisions = self.decisions
        return EpisodeMetrics(
            group=group,
            scenario=str(world.scenario.name),
            scenario_index=int(scenario_index),
            policy=policy,
            episode=int(episode),
            seed=int(seed),
            n_cars=n,
            success=success,
            per_car_success=reached,
            outcomes=outcomes,
            collisions_obstacle=outcomes.count("obstacle"),
            collisions_vehicle=outcomes.count("vehicle"),
            collisions_boundary=outcomes.count("boundary"),
            timeouts=outcomes.count("timeout"),
            makespan_s=makespan,
            arrival_times_s=tuple(arrivals),
            path_length_m=tuple(round(float(x), 6) for x in lengths),
            mean_path_length_m=(round(float(np.mean(goal_lengths)), 6) if goal_lengths else None),
            min_separation_m=_finite_or_none(None if sep is None else round(sep, 6)),
            episode_return=round(float(self.returns.sum()), 9),
            returns=tuple(round(float(r), 9) for r in self.returns),
            steps=self.steps,
            sim_time_s=round(self.steps * self.period, 9),
            decisions=decisions,
            compute_ms_per_decision=1e3 * self.act_seconds / decisions if decisions else 0.0,
            reset_ms=1e3 * self.reset_seconds,
            wall_s=float(wall_s),
            extra=dict(extra or {}),
        )
