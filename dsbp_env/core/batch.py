"""``BatchWorld``: B worlds × N cars stepped by the compiled core (``dsbp_env.core.physics``).

Every world holds the cars of one ``Scenario`` (all worlds have ``N`` cars; the scenarios may
differ per world). Arrays (views are live; assign through indexing):

* ``states (B, N, 6)`` ordered ``(X, Y, theta, v_x, v_y, r)``, ``steer (B, N)`` steer
  actuator angles [rad], ``steer_command`` / ``speed_command (B, N)`` held commands;
* ``alive`` / ``finished`` / ``crashed (B, N)`` masks, ``collision (B, N)`` kind codes
  (``NO_COLLISION``, ``OBSTACLE``, ``VEHICLE``, ``BOUNDARY``), ``collided_with (B, N)`` the
  other car's index (-1: none), ``event_time (B, N)`` [s] (NaN until an event),
  ``substeps (B,)`` substeps done since the world's reset;
* per-world obstacle tables padded to the largest world (grown when a larger one arrives).

Integrators: the explicit Runge-Kutta methods (``euler``, ``rk3``, ``rk4``, ``rk6``,
``dopri5``) and ``ab4`` run compiled (ab4 keeps a per-world history, restarted when the world
is reset, restored, or a car of it stops). The implicit ``backward_euler`` and ``trapezoidal``
run their NumPy Newton iteration per world around the compiled right-hand side and checks (a
Newton loop with a finite-difference Jacobian and a batch-wide convergence test does not
compile into the per-car loop; they are for the integrator study, not for training).
"""

from __future__ import annotations

import math

import numpy as np

from dsbp_env._util.types import BoolArray, FloatArray
from dsbp_env.core import physics as ph
from dsbp_env.core.safety import NONPHYSICAL_SPEED_FACTOR
from dsbp_env.errors import NonPhysicalStateError
from dsbp_env.geometry import ObstacleSet
from dsbp_env.integrators import get_integrator
from dsbp_env.integrators.explicit import ExplicitRungeKutta
from dsbp_env.integrators.multistep import AdamsBashforth4
from dsbp_env.scenarios.scenario import Scenario
from dsbp_env.vehicle.model import (
    N_PARAMS,
    batch_coefficients,
    batch_rhs,
    heading_trig,
    param_row,
)

WRECK_POLICIES: tuple[str, ...] = ("remain", "remove")
GOAL_POLICIES: tuple[str, ...] = ("leave", "park")


class WorldTables:
    """The constant tables of one scenario (built once per scenario, copied into a slot).

    The envs check the settings with ``dsbp_env.core.safety.check_world_settings`` (an
    unstable integrator/substep, or a substep at which a car could tunnel, is a ConfigError)
    when they build the tables of a scenario.
    """

    def __init__(
        self, scenario: Scenario, substep: float, obstacles: ObstacleSet | None = None
    ) -> None:
        self.scenario = scenario
        self.obstacles = obstacles or ObstacleSet(scenario.obstacle_arrays(), scenario.bounds)
        specs = scenario.vehicles
        n = len(specs)
        self.prm = np.array([param_row(v.params) for v in specs]).reshape(n, N_PARAMS)
        car = np.empty((n, ph.N_CAR))
        for i, v in enumerate(specs):
            p = v.params
            car[i] = (
                p.length,
                p.width,
                p.max_steer_rate * substep,
                p.max_accel,
                p.max_brake,
                v.goal[0],
                v.goal[1],
                v.goal_radius**2,
                0.5 * math.hypot(p.length, p.width),
                NONPHYSICAL_SPEED_FACTOR * p.max_speed,
            )
        self.car = car
        obs = self.obstacles
        self.nq = obs.n_pieces
        self.w = obs.pv.shape[1]
        self.pv, self.pn, self.pbox = obs.pv, obs.pn, obs.pbox
        self.seg = np.ascontiguousarray(self.obstacles.lidar_table)
        self.bounds = np.array(self.obstacles.bounds, dtype=np.float64)


class BatchWorld:
    """``n_worlds`` worlds of ``n_cars`` cars (see the module docstring for the arrays).

    Args:
        n_worlds: ``B``.
        n_cars: ``N``, the cars of every world's scenario.
        substep: integration step and check period ``h`` [s].
        integrator: a name from ``dsbp_env.INTEGRATORS``.
        wreck_policy: ``"remain"`` or ``"remove"``.
        goal_policy: ``"leave"`` (a car that reaches its goal leaves the world) or ``"park"``
            (it stays there at rest, as a static obstacle that the others collide with and
            see).
        on_nonphysical: ``"raise"`` (a ``NonPhysicalStateError`` naming the world and car) or
            ``"flag"`` (the step marks the world in ``nonphysical (B,)``, stops its cars and
            goes on with the other worlds).
    """

    def __init__(
        self,
        n_worlds: int,
        n_cars: int,
        *,
        substep: float = 0.05,
        integrator: str = "rk4",
        wreck_policy: str = "remain",
        on_nonphysical: str = "raise",
        goal_policy: str = "leave",
    ) -> None:
        if wreck_policy not in WRECK_POLICIES:
            raise ValueError(f"wreck_policy must be one of {WRECK_POLICIES}, got {wreck_policy!r}")
        if goal_policy not in GOAL_POLICIES:
            raise ValueError(f"goal_policy must be one of {GOAL_POLICIES}, got {goal_policy!r}")
        if on_nonphysical not in ("raise", "flag"):
            raise ValueError(f"on_nonphysical must be 'raise' or 'flag', got {on_nonphysical!r}")
        self.on_nonphysical = on_nonphysical
        if not (isinstance(substep, int | float) and np.isfinite(substep) and substep > 0):
            raise ValueError(f"substep must be a finite number > 0 [s], got {substep!r}")
        b, n = int(n_worlds), int(n_cars)
        self.n_worlds, self.n = b, n
        self.h = float(substep)
        self.integrator_name = integrator
        self.wreck_policy = wreck_policy
        self.remain = wreck_policy == "remain"
        self.goal_policy = goal_policy
        self.park = goal_policy == "park"
        self._set_method(integrator)
        self.tables: list[WorldTables | None] = [None] * b
        self.prm = np.zeros((b, n, N_PARAMS))
        self.car = np.zeros((b, n, ph.N_CAR))
        self.states = np.zeros((b, n, 6))
        self.steer = np.zeros((b, n))
        self.steer_command = np.zeros((b, n))
        self.speed_command = np.zeros((b, n))
        self.alive = np.zeros((b, n), dtype=bool)
        self.finished = np.zeros((b, n), dtype=bool)
        self.crashed = np.zeros((b, n), dtype=bool)
        self.collision = np.zeros((b, n), dtype=np.int64)
        self.collided_with = np.full((b, n), -1, dtype=np.int64)
        self.event_time = np.full((b, n), np.nan)
        self.substeps = np.zeros(b, dtype=np.int64)
        self.nonphysical = np.zeros(b, dtype=bool)  # worlds that diverged in the last step
        self.hist = np.zeros((b, 4, n, 6))
        self.hist_n = np.zeros(b, dtype=np.int64)
        self._all = np.ones(b, dtype=bool)
        self._alloc_obstacles(1, 1, 4)

    def _set_method(self, name: str) -> None:
        integ = get_integrator(name)
        self._python_integrators: list | None = None
        if isinstance(integ, ExplicitRungeKutta):
            self.method = ph.METHOD_RK
            self.rk_a = np.ascontiguousarray(integ.tableau.a)
            self.rk_b = np.ascontiguousarray(integ.tableau.b)
            self.n_stages = int(np.flatnonzero(integ.tableau.b)[-1]) + 1
        elif isinstance(integ, AdamsBashforth4):
            self.method = ph.METHOD_AB4
            self.rk_a, self.rk_b, self.n_stages = np.zeros((4, 4)), np.zeros(4), 4
        else:  # implicit: NumPy Newton per world around the compiled kernels
            self.method = -1
            self.rk_a, self.rk_b, self.n_stages = np.zeros((1, 1)), np.zeros(1), 1

    # ------------------------------------------------------------------ tables
    def _alloc_obstacles(self, q: int, w: int, s: int) -> None:
        b = self.n_worlds
        self.pv = np.zeros((b, q, w, 2))
        self.pn = np.zeros((b, q), dtype=np.int64)
        self.pbox = np.zeros((b, q, 4))
        self.nq = np.zeros(b, dtype=np.int64)
        self.seg = np.zeros((b, s, 6))
        self.ns = np.zeros(b, dtype=np.int64)
        self.bounds = np.tile(np.array([0.0, 0.0, 1.0, 1.0]), (b, 1))

    def set_tables(self, b: int, tables: WorldTables) -> None:
        """Put the scenario of ``tables`` into world ``b`` (grows the padded tables)."""
        if tables.car.shape[0] != self.n:
            raise ValueError(
                f"scenario {tables.scenario.name!r} has {tables.car.shape[0]} cars, "
                f"this batch has {self.n} per world"
            )
        q, w, s = self.pv.shape[1], self.pv.shape[2], self.seg.shape[1]
        if tables.nq > q or tables.w > w or tables.seg.shape[0] > s:
            old = [t for t in self.tables]
            self._alloc_obstacles(max(q, tables.nq), max(w, tables.w), max(s, tables.seg.shape[0]))
            self.tables = [None] * self.n_worlds
            for k, t in enumerate(old):
                if t is not None:
                    self.set_tables(k, t)
        self.tables[b] = tables
        self.prm[b] = tables.prm
        self.car[b] = tables.car
        self.pv[b] = 0.0
        self.pv[b, : tables.nq, : tables.w] = tables.pv
        self.pn[b] = 0
        self.pn[b, : tables.nq] = tables.pn
        self.pbox[b, : tables.nq] = tables.pbox
        self.nq[b] = tables.nq
        self.seg[b, : tables.seg.shape[0]] = tables.seg
        self.ns[b] = tables.seg.shape[0]
        self.bounds[b] = tables.bounds

    # ------------------------------------------------------------------ state
    def reset_world(self, b: int, poses: FloatArray, speeds: FloatArray) -> None:
        """Put world ``b``'s cars at ``poses (N, 3)`` with speeds ``(N,)``, commands held at
        (0 rad, speed), every car alive, the time and the integrator history at 0."""
        self.states[b] = 0.0
        self.states[b, :, :3] = poses
        self.states[b, :, 3] = speeds
        self.steer[b] = 0.0
        self.steer_command[b] = 0.0
        self.speed_command[b] = speeds
        self.alive[b] = True
        self.finished[b] = False
        self.crashed[b] = False
        self.collision[b] = ph.NO_COLLISION
        self.collided_with[b] = -1
        self.event_time[b] = np.nan
        self.substeps[b] = 0
        self.restart_history(b)

    def restart_history(self, b: int) -> None:
        """Forget world ``b``'s multistep history (its next steps start with RK4)."""
        self.hist_n[b] = 0
        if self._python_integrators is not None:
            self._python_integrators[b].reset()

    def present(self) -> BoolArray:
        """``(B, N)`` cars that occupy space: alive ones, wrecks if they remain, and parked
        cars under ``goal_policy="park"``."""
        present = self.alive | self.crashed if self.remain else self.alive.copy()
        if self.park:
            present |= self.finished
        return present

    # ------------------------------------------------------------------ stepping
    def step(self, n_substeps: int = 1, active: BoolArray | None = None) -> BoolArray:
        """Advance the ``active`` worlds (default: all) by ``n_substeps`` substeps; returns
        the cars whose status changed ``(B, N)``. A world with no alive car does not advance."""
        act = self._all if active is None else np.asarray(active, dtype=bool)
        bad = np.zeros((self.n_worlds, self.n), dtype=bool)
        n_sub = int(n_substeps)
        if self.method < 0:
            changed = self._step_python(n_sub, act, bad)
        else:
            changed = ph.step_worlds(
                n_sub,
                self.h,
                self.method,
                self.rk_a,
                self.rk_b,
                self.n_stages,
                self.remain,
                self.park,
                act,
                self.prm,
                self.car,
                self.states,
                self.steer,
                self.steer_command,
                self.speed_command,
                self.alive,
                self.finished,
                self.crashed,
                self.collision,
                self.collided_with,
                self.event_time,
                self.substeps,
                self.hist,
                self.hist_n,
                self.pv,
                self.pn,
                self.pbox,
                self.nq,
                self.bounds,
                bad,
            )
        # ``count_nonzero`` is the cheap test (a step almost never diverges).
        if not np.count_nonzero(bad):
            self.nonphysical = np.zeros(self.n_worlds, dtype=bool)
            return changed
        self.nonphysical = bad.any(axis=1)
        if self.on_nonphysical == "raise":
            # Every world with a flagged car was stepped: its step began n_sub substeps ago.
            self._raise_nonphysical(bad, n_sub, (self.substeps - n_sub) * self.h)
        self.alive[self.nonphysical] = False  # the world cannot go on from there
        return changed

    def _raise_nonphysical(self, bad: BoolArray, n_sub: int, t0: FloatArray) -> None:
        """Refuse to go on from a diverged state (checked at every substep, before it is
        checked for collisions or scored)."""
        w = int(np.flatnonzero(bad.any(axis=1))[0])
        idx = [int(i) for i in np.flatnonzero(bad[w])]
        where = f"world {w}: " if self.n_worlds > 1 else ""
        raise NonPhysicalStateError(
            f"{where}non-physical state within {n_sub} substep(s) after t = {t0[w]:.3f} s for "
            f"car(s) {idx}: speed above {NONPHYSICAL_SPEED_FACTOR:g} x max_speed "
            f"({self.car[w, idx, ph.CAR_SPEED_LIMIT] / NONPHYSICAL_SPEED_FACTOR} m/s) or "
            f"non-finite values; integrator {self.integrator_name!r} at substep {self.h:g} s "
            "is unsuitable here"
        )

    def _step_python(self, n_sub: int, act: BoolArray, bad: BoolArray) -> BoolArray:
        """Implicit integrators: NumPy Newton per world, compiled actuators and checks."""
        if self._python_integrators is None:
            self._python_integrators = [
                get_integrator(self.integrator_name) for _ in range(self.n_worlds)
            ]
        changed = np.zeros((self.n_worlds, self.n), dtype=bool)
        accel = np.zeros(self.n)
        for b in np.flatnonzero(act & self.alive.any(axis=1)):
            event = False
            for k in range(n_sub):
                ph.actuate_world(
                    b,
                    self.h,
                    self.car,
                    self.states,
                    self.steer,
                    self.steer_command,
                    self.speed_command,
                    self.alive,
                    accel,
                )
                live = np.flatnonzero(self.alive[b])
                prm = np.ascontiguousarray(self.prm[b, live])
                co = batch_coefficients(np.ascontiguousarray(self.steer[b, live]), prm)
                acc = np.ascontiguousarray(accel[live])

                def f(
                    x: FloatArray, co: FloatArray = co, acc: FloatArray = acc, prm: FloatArray = prm
                ) -> FloatArray:
                    x = np.ascontiguousarray(x)
                    return batch_rhs(x, *heading_trig(x), co, acc, prm)

                with np.errstate(over="ignore", invalid="ignore"):
                    self.states[b, live] = self._python_integrators[b].step(
                        f, self.states[b, live], self.h
                    )
                if ph.flag_nonphysical(b, self.car, self.states, self.alive, bad):
                    break
                event |= ph.check_world(
                    b,
                    k,
                    self.h,
                    self.remain,
                    self.park,
                    self.car,
                    self.states,
                    self.alive,
                    self.finished,
                    self.crashed,
                    self.collision,
                    self.collided_with,
                    self.event_time,
                    self.substeps,
                    self.pv,
                    self.pn,
                    self.pbox,
                    self.nq,
                    self.bounds,
                    changed,
                )
            self.substeps[b] += n_sub
            if event:
                self.restart_history(b)
        return changed

    # ------------------------------------------------------------------ sensing
    def collision_report(self, b: int) -> tuple[BoolArray, BoolArray, BoolArray]:
        """Masks ``(hit_obstacle, out_of_bounds, hit_car)`` of world ``b``'s current poses."""
        return ph.collision_masks(
            b,
            self.car,
            self.states,
            self.present()[b],
            self.pv,
            self.pn,
            self.pbox,
            self.nq,
            self.bounds,
        )

    def corners(self, b: int) -> FloatArray:
        """Footprint corners ``(N, 4, 2)`` of world ``b``'s cars (counter-clockwise)."""
        from dsbp_env.geometry import footprint_corners

        return footprint_corners(
            self.states[b, :, :3], self.car[b, :, ph.CAR_LENGTH], self.car[b, :, ph.CAR_WIDTH]
        )
