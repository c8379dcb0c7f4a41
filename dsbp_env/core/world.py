"""``World``: the batched multi-car physics core of the environment (no PettingZoo here).

One ``World`` simulates the cars of one ``Scenario``:

* states ``(N, 6)`` ordered ``(X, Y, theta, v_x, v_y, r)`` (see ``dsbp_env.vehicle.dynamics``),
  steer actuator states ``(N,)`` and the held commands;
* per substep: actuators (steer-rate limit, speed control toward the command under
  ``max_accel`` / ``max_brake``, see ``dsbp_env.core.actuators``), one step of the chosen
  integrator per group of cars sharing ``VehicleParams``, then exact collision checks (car vs
  obstacle polygons, car vs bounds, car vs car through ``dsbp_env.geometry``) and goal checks;
* status masks: ``alive`` (still driving), ``finished`` (reached its goal disc: it LEAVES the
  world, is not seen and does not collide any more), ``crashed`` (its wreck stays as a static
  obstacle when ``wreck_policy="remain"``, and disappears with ``"remove"``).

Collision precedence when a car hits several things in one substep: ``vehicle`` (the
lowest-index other car), then ``obstacle``, then ``boundary``. A collision in the same substep
as reaching the goal counts as a collision.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from dsbp_env.core.actuators import rate_limited_steer, speed_control_accel
from dsbp_env.core.group_dynamics import GroupDynamics
from dsbp_env.core.safety import check_world_settings, raise_if_nonphysical
from dsbp_env.geometry import (
    ObstacleSet,
    footprint_corners,
    lidar_endpoints,
    lidar_scan,
    rect_pairs_overlap,
)
from dsbp_env.integrators import get_integrator
from dsbp_env.scenarios.scenario import Scenario
from dsbp_env.vehicle.params import VehicleParams

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.int64]

NO_COLLISION, OBSTACLE, VEHICLE, BOUNDARY = 0, 1, 2, 3
COLLISION_NAMES: tuple[str | None, ...] = (None, "obstacle", "vehicle", "boundary")
"""``COLLISION_NAMES[world.collision[i]]`` is the collision kind of car ``i`` (None: none)."""
WRECK_POLICIES: tuple[str, ...] = ("remain", "remove")


class World:
    """Cars of ``scenario`` driven by held (steer, speed) commands, checked every substep.

    Args:
        scenario: bounds, obstacle polygons and the cars (start, goal disc, params).
        substep: integration step and collision-check period ``h`` [s].
        integrator: a name from ``dsbp_env.INTEGRATORS``; unknown names raise a ValueError.
            An integrator/substep combination that is unstable for some car, or a substep at
            which a car could pass through an obstacle or another car between two collision
            checks, raises a ``ConfigError`` (see ``dsbp_env.core.safety``).
        wreck_policy: ``"remain"`` (a crashed car stays as an obstacle) or ``"remove"``.
        trail_length: positions per car kept in ``trail`` (one per ``record_trail`` call).
    """

    def __init__(
        self,
        scenario: Scenario,
        *,
        substep: float = 0.05,
        integrator: str = "rk4",
        wreck_policy: str = "remain",
        trail_length: int = 200,
    ) -> None:
        if not isinstance(scenario, Scenario):
            raise TypeError(f"scenario must be a dsbp_env.Scenario, got {type(scenario).__name__}")
        if scenario.n_vehicles < 1:
            raise ValueError(f"scenario {scenario.name!r} has no vehicles")
        if wreck_policy not in WRECK_POLICIES:
            raise ValueError(f"wreck_policy must be one of {WRECK_POLICIES}, got {wreck_policy!r}")
        if not (isinstance(substep, int | float) and np.isfinite(substep) and substep > 0):
            raise ValueError(f"substep must be a finite number > 0 [s], got {substep!r}")
        self.scenario = scenario
        self.n = n = scenario.n_vehicles
        self.h = float(substep)
        self.integrator_name = integrator
        self.wreck_policy = wreck_policy
        self._wrecks_remain = wreck_policy == "remain"
        self.obstacles = ObstacleSet(scenario.obstacle_arrays(), scenario.bounds)
        check_world_settings(scenario, self.h, integrator, self.obstacles.polygons)

        specs = scenario.vehicles
        params: list[VehicleParams] = [v.params for v in specs]
        self.params = tuple(params)
        self.length = np.array([p.length for p in params])
        self.width = np.array([p.width for p in params])
        self.max_steer = np.array([p.max_steer for p in params])
        self.max_speed = np.array([p.max_speed for p in params])
        self._steer_step = np.array([p.max_steer_rate for p in params]) * self.h
        self._max_accel = np.array([p.max_accel for p in params])
        self._max_brake = np.array([p.max_brake for p in params])
        self._neg_steer_step = -self._steer_step
        self._neg_max_brake = -self._max_brake
        self.goal = np.array([v.goal for v in specs], dtype=np.float64).reshape(n, 2)
        self.goal_radius = np.array([v.goal_radius for v in specs], dtype=np.float64)
        self._goal_r2 = self.goal_radius**2
        self.goal_complex = self.goal[:, 0] + 1j * self.goal[:, 1]  # goal centres x + i y [m]
        self.start_poses = np.array([v.start for v in specs], dtype=np.float64).reshape(n, 3)
        self.nominal_speed = np.array([v.speed for v in specs], dtype=np.float64)
        self._same_size = bool(np.all(self.length == self.length[0])
                               and np.all(self.width == self.width[0]))

        # Groups of cars that share VehicleParams (integrated together); a single group uses a
        # full slice so that the common case does no fancy indexing.
        unique: dict[VehicleParams, list[int]] = {}
        for i, p in enumerate(params):
            unique.setdefault(p, []).append(i)
        self._groups: list[tuple[slice | IntArray, GroupDynamics]] = [
            (slice(None) if len(unique) == 1 else np.array(idx), GroupDynamics(p, self.h))
            for p, idx in unique.items()
        ]
        self._integrators = [get_integrator(integrator) for _ in self._groups]
        radius = 0.5 * np.hypot(self.length, self.width)
        near = (radius[:, None] + radius[None, :]) ** 2
        np.fill_diagonal(near, -1.0)
        self._near_r2 = near  # (N, N) squared sum of circumradii, -1 on the diagonal
        self.trail: deque[FloatArray] = deque(maxlen=int(trail_length))
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(
        self, start_poses: FloatArray | None = None, start_speeds: FloatArray | None = None
    ) -> None:
        """Put every car at its start pose (default: the scenario's) with speed ``start_speeds``.

        ``start_speeds`` [m/s] defaults to the scenario's nominal speeds; lateral velocity, yaw
        rate and steer angle start at 0; the held command is (0 rad, start speed).
        """
        n = self.n
        poses = self.start_poses if start_poses is None else np.asarray(start_poses, float)
        speeds = self.nominal_speed if start_speeds is None else np.asarray(start_speeds, float)
        if poses.shape != (n, 3) or speeds.shape != (n,):
            raise ValueError(
                f"start_poses must be ({n}, 3) and start_speeds ({n},), got {poses.shape} and "
                f"{speeds.shape}"
            )
        self.states = np.zeros((n, 6))
        self.states[:, :3] = poses
        self.states[:, 3] = speeds
        self.steer = np.zeros(n)
        self.steer_command = np.zeros(n)
        self.speed_command = speeds.copy()
        self.alive = np.ones(n, dtype=bool)
        self.finished = np.zeros(n, dtype=bool)
        self.crashed = np.zeros(n, dtype=bool)
        self.collision = np.zeros(n, dtype=np.int64)  # NO_COLLISION / OBSTACLE / ...
        self.collided_with = np.full(n, -1, dtype=np.int64)  # other car's index, -1 if none
        self.event_time = np.full(n, np.nan)  # time [s] of reaching the goal / crashing
        self.time = 0.0
        self._substeps_done = 0
        for integ in self._integrators:
            integ.reset()
        self.corners = self._corners(self.states)
        self.trail.clear()
        self.record_trail()

    _STATE_FIELDS: tuple[str, ...] = (
        "states", "steer", "steer_command", "speed_command", "alive", "finished", "crashed",
        "collision", "collided_with", "event_time",
    )

    def snapshot(self) -> dict[str, object]:
        """Copies of everything that evolves (states, actuators, commands, masks, events,
        time); ``restore`` puts them back, also into another World of the same cars (e.g. a
        planner's look-ahead copy)."""
        snap: dict[str, object] = {k: getattr(self, k).copy() for k in self._STATE_FIELDS}
        snap["substeps_done"] = self._substeps_done
        return snap

    def restore(self, snap: dict[str, object]) -> None:
        """Load a ``snapshot`` (of this World or one with the same number of cars)."""
        states = np.asarray(snap["states"])
        if states.shape != (self.n, 6):
            raise ValueError(f"snapshot has states {states.shape}, this world needs ({self.n}, 6)")
        for k in self._STATE_FIELDS:
            setattr(self, k, np.array(snap[k], copy=True))
        self._substeps_done = int(snap["substeps_done"])  # type: ignore[call-overload]
        self.time = self._substeps_done * self.h
        self.corners = self._corners(self.states)
        for integ in self._integrators:
            integ.reset()

    @property
    def present(self) -> BoolArray:
        """Cars that occupy space: alive ones, plus wrecks under ``wreck_policy="remain"``."""
        if self._wrecks_remain:
            return self.alive | self.crashed
        return self.alive.copy()

    @property
    def poses(self) -> FloatArray:
        """``(N, 3)`` poses (x [m], y [m], theta [rad]) (a copy)."""
        return self.states[:, :3].copy()

    def position_complex(self, indices: IntArray | None = None) -> NDArray[np.complex128]:
        """Positions ``x + i y`` [m] of all cars, or of ``indices``."""
        z = self.states[:, 0:2].view(np.complex128)[:, 0]
        return z if indices is None else z[indices]

    def goal_distance(self) -> FloatArray:
        """Distance [m] of each car's centre to its goal centre ``(N,)``."""
        d = self.states[:, :2] - self.goal
        return np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1])

    def record_trail(self) -> None:
        """Append the current positions to ``trail`` (called once per control step)."""
        self.trail.append(self.states[:, :2].copy())

    def trails(self) -> list[FloatArray]:
        """Per car, its recorded positions ``(M, 2)`` (oldest first)."""
        stacked = np.stack(tuple(self.trail))
        return [stacked[:, i] for i in range(self.n)]

    # ------------------------------------------------------------------ stepping
    def set_commands(self, steer: FloatArray, speed: FloatArray, mask: BoolArray | None = None
                     ) -> None:
        """Set held commands (steer [rad], speed [m/s]) of all cars, or of ``mask`` only.

        The caller clips them to the actuator limits (the env does).
        """
        if mask is None:
            self.steer_command = np.asarray(steer, dtype=np.float64).copy()
            self.speed_command = np.asarray(speed, dtype=np.float64).copy()
        else:
            self.steer_command[mask] = steer
            self.speed_command[mask] = speed

    def step(self, n_substeps: int = 1) -> BoolArray:
        """Advance ``n_substeps`` substeps under the held commands; returns the cars whose status
        changed (reached the goal or crashed) ``(N,)``.

        After each substep the alive cars are checked for collisions and goals; a car that
        stops being alive freezes where it was at the end of that substep. For speed, all
        substeps are first integrated and checked in one batch (a car's motion does not depend
        on the others); only if some event occurred are the substeps replayed one by one, with
        the cars that stopped frozen (so wrecks are met where they stopped).
        """
        n, k_sub = self.n, int(n_substeps)
        alive0 = self.alive
        if k_sub < 1 or not alive0.any():
            return np.zeros(n, dtype=bool)
        h, inv_h = self.h, 1.0 / self.h
        old_states, old_steer = self.states, self.steer
        traj = np.empty((k_sub, n, 6))
        steer_traj = np.empty((k_sub, n))
        x, steer = old_states, old_steer
        single = len(self._groups) == 1
        for k in range(k_sub):
            steer = rate_limited_steer(steer, self.steer_command, self._steer_step,
                                       self._neg_steer_step)
            accel = speed_control_accel(
                x[:, 3], self.speed_command, inv_h, self._neg_max_brake, self._max_accel
            )
            if single:
                dyn = self._groups[0][1]
                dyn.set_inputs(steer, accel, x[:, 3])
                x = self._integrators[0].step(dyn, x, h)
            else:
                new = np.empty_like(x)
                for (idx, dyn), integ in zip(self._groups, self._integrators, strict=True):
                    dyn.set_inputs(steer[idx], accel[idx], x[idx, 3])
                    new[idx] = integ.step(dyn, x[idx], h)
                x = new
            traj[k] = x
            steer_traj[k] = steer
        if not alive0.all():  # cars that stopped earlier stay frozen
            traj = np.where(alive0[None, :, None], traj, old_states[None])
            steer_traj = np.where(alive0[None, :], steer_traj, old_steer[None])
        raise_if_nonphysical(self, traj, alive0)  # never score a diverged state
        corners = self._corners(traj.reshape(k_sub * n, 6)).reshape(k_sub, n, 4, 2)
        obstacle_index, out_of_bounds = self.obstacles.check(corners.reshape(k_sub * n, 4, 2))
        hit_obstacle = (obstacle_index >= 0).reshape(k_sub, n)
        out_of_bounds = out_of_bounds.reshape(k_sub, n)
        d = traj[..., :2] - self.goal
        reached = d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1] <= self._goal_r2
        present0 = self.present
        overlap = self._car_overlaps(traj, corners, present0)
        event = hit_obstacle | out_of_bounds | reached
        if overlap is not None:
            event |= overlap.any(axis=2)
        self._substeps_done += k_sub
        self.time = self._substeps_done * h
        if not (event & alive0).any():
            self.states, self.steer, self.corners = traj[-1], steer_traj[-1], corners[-1]
            return np.zeros(n, dtype=bool)
        return self._replay(traj, steer_traj, corners, hit_obstacle, out_of_bounds, reached,
                            overlap)

    def _car_overlaps(
        self, traj: FloatArray, corners: FloatArray, present: BoolArray
    ) -> BoolArray | None:
        """``(K, N, N)`` car-car overlaps (columns limited to ``present`` cars), or None if no
        pair is within the sum of its circumradii at any substep (bounding-circle prefilter);
        the exact test runs only on the cars that belong to some near pair."""
        if self.n < 2:
            return None
        pos = traj[..., :2]
        diff = pos[:, :, None, :] - pos[:, None, :, :]
        near = diff[..., 0] * diff[..., 0] + diff[..., 1] * diff[..., 1] <= self._near_r2
        near &= present[None, None, :]
        if not near.any():
            return None
        involved = near.any(axis=(0, 2))
        involved |= near.any(axis=(0, 1))
        if involved.all():
            return rect_pairs_overlap(corners) & near
        sub = np.flatnonzero(involved)  # exact test only among cars in some near pair
        overlap = np.zeros_like(near)
        overlap[:, sub[:, None], sub[None, :]] = rect_pairs_overlap(corners[:, sub])
        return overlap & near

    def _replay(
        self,
        traj: FloatArray,
        steer_traj: FloatArray,
        corners: FloatArray,
        hit_obstacle: BoolArray,
        out_of_bounds: BoolArray,
        reached: BoolArray,
        overlap: BoolArray | None,
    ) -> BoolArray:
        """Resolve the events of the batched substeps one substep at a time (rare path)."""
        k_sub, n = reached.shape
        t0 = (self._substeps_done - k_sub) * self.h
        changed = np.zeros(n, dtype=bool)
        stale = False  # a car stopped during this step: later overlaps need recomputing
        for k in range(k_sub):
            alive = self.alive
            present = self.present
            if self.n > 1:
                if stale:
                    ov = rect_pairs_overlap(corners[k])
                elif overlap is not None:
                    ov = overlap[k]
                else:
                    ov = np.zeros((n, n), dtype=bool)
                ov = ov & present[None, :]
                hit_car = ov.any(axis=1)
            else:
                ov, hit_car = None, np.zeros(n, dtype=bool)
            crashed_now = alive & (hit_obstacle[k] | out_of_bounds[k] | hit_car)
            reached_now = alive & ~crashed_now & reached[k]
            now = crashed_now | reached_now
            if not now.any():
                continue
            if crashed_now.any():
                kind = np.where(out_of_bounds[k], BOUNDARY, NO_COLLISION)
                kind = np.where(hit_obstacle[k], OBSTACLE, kind)
                kind = np.where(hit_car, VEHICLE, kind)
                self.collision = np.where(crashed_now, kind, self.collision)
                if ov is not None:
                    other = np.where(hit_car, np.argmax(ov, axis=1), -1)
                    self.collided_with = np.where(crashed_now, other, self.collided_with)
                self.crashed = self.crashed | crashed_now
            self.finished = self.finished | reached_now
            self.alive = alive & ~now
            self.event_time[now] = t0 + (k + 1) * self.h
            changed |= now
            if k + 1 < k_sub:  # freeze the cars that stopped at their substep-k state
                traj[k + 1:, now] = traj[k, now]
                steer_traj[k + 1:, now] = steer_traj[k, now]
                corners[k + 1:, now] = corners[k, now]
                stale = True
        self.states, self.steer, self.corners = traj[-1], steer_traj[-1], corners[-1]
        return changed

    def _corners(self, states: FloatArray) -> FloatArray:
        """Footprint corners ``(M, 4, 2)`` of ``M = k N`` stacked car states ``(M, 6)``."""
        if self._same_size:
            return footprint_corners(states[:, :3], self.length[0], self.width[0])
        reps = states.shape[0] // self.n
        return footprint_corners(
            states[:, :3], np.tile(self.length, reps), np.tile(self.width, reps)
        )

    # ------------------------------------------------------------------ sensing
    def collision_report(self) -> tuple[BoolArray, BoolArray, BoolArray]:
        """Masks ``(hit_obstacle, out_of_bounds, hit_car)`` of the current poses (no update)."""
        corners = self._corners(self.states)
        hit_car = (rect_pairs_overlap(corners) & self.present[None, :]).any(axis=1)
        return (
            self.obstacles.rects_hit_obstacles(corners),
            self.obstacles.rects_out_of_bounds(corners),
            hit_car,
        )

    def lidar(
        self, indices: IntArray, n_beams: int, max_range: float, fov: float = 2.0 * np.pi
    ) -> FloatArray:
        """Lidar distances [m] ``(len(indices), n_beams)`` from cars ``indices``.

        Beams hit obstacles, bounds and the other present cars (alive ones and remaining
        wrecks); beam 0 points along the heading and the beams go counter-clockwise over
        ``fov``.
        """
        present = self.present
        states = self.states[indices]
        # Edges are one-sided (seen from outside), so a car's own footprint, which contains
        # the beam origin, is invisible to it: no self_index needed.
        car_corners = self.corners[present] if present.any() else None
        return lidar_scan(
            states[:, :2], states[:, 2], n_beams, max_range, self.obstacles, car_corners,
            None, fov=fov,
        )

    def lidar_endpoints(self, distances: FloatArray, indices: IntArray, fov: float) -> FloatArray:
        """World coordinates ``(len(indices), B, 2)`` of the lidar beam ends (for drawing)."""
        states = self.states[indices]
        return lidar_endpoints(states[:, :2], states[:, 2], distances, fov)


__all__: Sequence[str] = [
    "BOUNDARY",
    "COLLISION_NAMES",
    "NO_COLLISION",
    "OBSTACLE",
    "VEHICLE",
    "World",
]
