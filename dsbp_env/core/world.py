"""``World``: the cars of one ``Scenario``, the B = 1 view of the batched core.

One ``World`` simulates the cars of one ``Scenario`` with ``dsbp_env.core.BatchWorld`` (one
world), i.e. the same compiled code as ``dsbp_env.vector_env``:

* states ``(N, 6)`` ordered ``(X, Y, theta, v_x, v_y, r)`` (see ``dsbp_env.vehicle.dynamics``),
  steer actuator states ``(N,)`` and the held commands;
* per substep: actuators (steer-rate limit, speed control toward the command under
  ``max_accel`` / ``max_brake``, see ``dsbp_env.core.physics``), one step of the chosen
  integrator, then exact collision checks (car vs obstacle polygons through their convex
  pieces, car vs bounds, car vs car, by separating axes) and goal checks;
* status masks: ``alive`` (still driving), ``finished`` (reached its goal disc: under
  ``goal_policy="leave"`` it LEAVES the world, is not seen and does not collide any more;
  under ``"park"`` it stops there, at rest (``v_x = v_y = r = 0``), and stays as a static
  obstacle: the others collide with it, ``collided_with`` naming it, and see it), ``crashed``
  (its wreck stays as a static obstacle when ``wreck_policy="remain"``, and disappears with
  ``"remove"``).

Collision precedence when a car hits several things in one substep: ``vehicle`` (the
lowest-index other car), then ``obstacle``, then ``boundary``. A collision in the same substep
as reaching the goal counts as a collision.

The state arrays (``states``, ``steer``, ``alive``, ...) are views of the core's; assigning one
(``world.states = x``) copies into the core.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from dsbp_env._util.types import BoolArray, FloatArray, IntArray
from dsbp_env.core import physics as ph
from dsbp_env.core.batch import GOAL_POLICIES, WRECK_POLICIES, BatchWorld, WorldTables
from dsbp_env.core.observe import lidar_world, present_corners
from dsbp_env.core.safety import check_world_settings
from dsbp_env.geometry import lidar_endpoints
from dsbp_env.geometry.lidar import _check_beams, beam_angles
from dsbp_env.scenarios.scenario import Scenario
from dsbp_env.vehicle.params import VehicleParams

NO_COLLISION, OBSTACLE, VEHICLE, BOUNDARY = (ph.NO_COLLISION, ph.OBSTACLE, ph.VEHICLE, ph.BOUNDARY)
COLLISION_NAMES: tuple[str | None, ...] = (None, "obstacle", "vehicle", "boundary")
"""``COLLISION_NAMES[world.collision[i]]`` is the collision kind of car ``i`` (None: none)."""

_STATE_FIELDS: tuple[str, ...] = (
    "states",
    "steer",
    "steer_command",
    "speed_command",
    "alive",
    "finished",
    "crashed",
    "collision",
    "collided_with",
    "event_time",
)


def _field(name: str, doc: str) -> property:
    def get(self: World) -> np.ndarray:
        return getattr(self._core, name)[0]

    def put(self: World, value: np.ndarray) -> None:
        getattr(self._core, name)[0] = value
        if name == "states":
            self._core.restart_history(0)  # an external state is a new trajectory

    return property(get, put, doc=doc)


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
        goal_policy: ``"leave"`` (a car at its goal leaves the world) or ``"park"`` (it stays
            there at rest as a static obstacle).
        trail_length: positions per car kept in ``trail`` (one per ``record_trail`` call).
    """

    states = _field("states", "(N, 6) car states")
    steer = _field("steer", "(N,) steer actuator angles [rad]")
    steer_command = _field("steer_command", "(N,) held steer commands [rad]")
    speed_command = _field("speed_command", "(N,) held speed commands [m/s]")
    alive = _field("alive", "(N,) cars still driving")
    finished = _field("finished", "(N,) cars that reached their goal")
    crashed = _field("crashed", "(N,) cars that crashed")
    collision = _field("collision", "(N,) collision kind codes (COLLISION_NAMES)")
    collided_with = _field("collided_with", "(N,) other car's index, -1 if none")
    event_time = _field("event_time", "(N,) time [s] of reaching the goal / crashing")

    def __init__(
        self,
        scenario: Scenario,
        *,
        substep: float = 0.05,
        integrator: str = "rk4",
        wreck_policy: str = "remain",
        trail_length: int = 200,
        tables: WorldTables | None = None,
        goal_policy: str = "leave",
    ) -> None:
        if not isinstance(scenario, Scenario):
            raise TypeError(f"scenario must be a dsbp_env.Scenario, got {type(scenario).__name__}")
        if scenario.n_vehicles < 1:
            raise ValueError(f"scenario {scenario.name!r} has no vehicles")
        if wreck_policy not in WRECK_POLICIES:
            raise ValueError(f"wreck_policy must be one of {WRECK_POLICIES}, got {wreck_policy!r}")
        if goal_policy not in GOAL_POLICIES:
            raise ValueError(f"goal_policy must be one of {GOAL_POLICIES}, got {goal_policy!r}")
        self.scenario = scenario
        self.n = n = scenario.n_vehicles
        self._core = BatchWorld(
            1,
            n,
            substep=substep,
            integrator=integrator,
            wreck_policy=wreck_policy,
            goal_policy=goal_policy,
        )
        self.h = self._core.h
        self.integrator_name = integrator
        self.wreck_policy = wreck_policy
        self.goal_policy = goal_policy
        self._tables = tables if tables is not None else WorldTables(scenario, self.h)
        check_world_settings(scenario, self.h, integrator, self._tables.obstacles)
        self._core.set_tables(0, self._tables)
        self.obstacles = self._tables.obstacles

        specs = scenario.vehicles
        params: list[VehicleParams] = [v.params for v in specs]
        self.params = tuple(params)
        self.length = np.array([p.length for p in params])
        self.width = np.array([p.width for p in params])
        self.max_steer = np.array([p.max_steer for p in params])
        self.max_speed = np.array([p.max_speed for p in params])
        self.goal = np.array([v.goal for v in specs], dtype=np.float64).reshape(n, 2)
        self.goal_radius = np.array([v.goal_radius for v in specs], dtype=np.float64)
        self.goal_complex = self.goal[:, 0] + 1j * self.goal[:, 1]  # goal centres x + i y [m]
        self.start_poses = np.array([v.start for v in specs], dtype=np.float64).reshape(n, 3)
        self.nominal_speed = np.array([v.speed for v in specs], dtype=np.float64)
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
        self._core.reset_world(0, poses, speeds)
        self.trail.clear()
        self.record_trail()

    def snapshot(self) -> dict[str, object]:
        """Copies of everything that evolves (states, actuators, commands, masks, events,
        time); ``restore`` puts them back, also into another World of the same cars (e.g. a
        planner's look-ahead copy)."""
        snap: dict[str, object] = {k: getattr(self, k).copy() for k in _STATE_FIELDS}
        snap["substeps_done"] = int(self._core.substeps[0])
        return snap

    def restore(self, snap: dict[str, object]) -> None:
        """Load a ``snapshot`` (of this World or one with the same number of cars)."""
        states = np.asarray(snap["states"])
        if states.shape != (self.n, 6):
            raise ValueError(f"snapshot has states {states.shape}, this world needs ({self.n}, 6)")
        for k in _STATE_FIELDS:
            setattr(self, k, np.array(snap[k], copy=True))
        self._core.substeps[0] = int(snap["substeps_done"])  # type: ignore[call-overload]
        self._core.restart_history(0)

    @property
    def time(self) -> float:
        """Simulated time [s] since the reset."""
        return float(self._core.substeps[0] * self.h)

    @property
    def corners(self) -> FloatArray:
        """``(N, 4, 2)`` footprint corners of the current poses (counter-clockwise)."""
        return self._core.corners(0)

    @property
    def present(self) -> BoolArray:
        """Cars that occupy space: alive ones, plus wrecks under ``wreck_policy="remain"`` and
        parked cars under ``goal_policy="park"``."""
        return self._core.present()[0]

    @property
    def poses(self) -> FloatArray:
        """``(N, 3)`` poses (x [m], y [m], theta [rad]) (a copy)."""
        return self.states[:, :3].copy()

    def position_complex(self, indices: IntArray | None = None) -> NDArray[np.complex128]:
        """Positions ``x + i y`` [m] of all cars, or of ``indices``."""
        z = self.states[:, 0] + 1j * self.states[:, 1]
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
    def set_commands(
        self, steer: FloatArray, speed: FloatArray, mask: BoolArray | None = None
    ) -> None:
        """Set held commands (steer [rad], speed [m/s]) of all cars, or of ``mask`` only.

        The caller clips them to the actuator limits (the env does).
        """
        if mask is None:
            self.steer_command = np.asarray(steer, dtype=np.float64)
            self.speed_command = np.asarray(speed, dtype=np.float64)
        else:
            self.steer_command[mask] = steer
            self.speed_command[mask] = speed

    def step(self, n_substeps: int = 1) -> BoolArray:
        """Advance ``n_substeps`` substeps under the held commands; returns the cars whose status
        changed (reached the goal or crashed) ``(N,)``.

        After each substep the alive cars are checked for collisions and goals; a car that
        stops being alive freezes where it was at the end of that substep.
        """
        if int(n_substeps) < 1:
            return np.zeros(self.n, dtype=bool)
        return self._core.step(int(n_substeps))[0]

    # ------------------------------------------------------------------ sensing
    def collision_report(self) -> tuple[BoolArray, BoolArray, BoolArray]:
        """Masks ``(hit_obstacle, out_of_bounds, hit_car)`` of the current poses (no update)."""
        return self._core.collision_report(0)

    def lidar(
        self, indices: IntArray, n_beams: int, max_range: float, fov: float = 2.0 * np.pi
    ) -> FloatArray:
        """Lidar distances [m] ``(len(indices), n_beams)`` from cars ``indices``.

        Beams hit obstacles, bounds and the other present cars (alive ones, remaining wrecks
        and parked cars); beam 0 points along the heading and the beams go counter-clockwise over
        ``fov``.
        """
        _check_beams(n_beams, fov)
        core = self._core
        cc = np.empty((self.n, 4, 2))
        m = present_corners(0, core.car, core.states, core.present(), cc)
        offsets = beam_angles(n_beams, fov)
        cos_k, sin_k = np.cos(offsets), np.sin(offsets)
        idx = np.asarray(indices, dtype=np.int64).reshape(-1)
        out = np.empty((idx.size, int(n_beams)))
        for row, i in enumerate(idx):
            lidar_world(
                0,
                int(i),
                float(max_range),
                core.states,
                core.seg,
                core.ns,
                cc,
                m,
                cos_k,
                sin_k,
                out[row],
            )
        return out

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
