"""Verify a plan in the env's own dynamics: simulate the tracker from the cars' true states.

The planner's model is a constant-speed car whose steering angle may jump; the env's cars have
a steer-rate limit and acceleration limits. So before the expert commits to a DSBP plan it
drives it, closed loop, in a private copy of the env's physics (``dsbp_env.core.World`` with
the same substep, integrator and wreck policy) from the cars' TRUE current states (pose,
velocities, steer angle): the same tracker, the same commands, the same rounding to the env's
action space, so that without disturbances the prediction is what the env will do.

In the copy every footprint is grown by ``clearance`` on each side (``VehicleParams.length`` /
``width`` only set the footprint, not the dynamics), so a predicted episode without collision
keeps at least ``clearance`` from obstacles and bounds and ``2 * clearance`` between cars.
The predicted states at every control step are kept: the expert replans when a real car
drifts from its prediction (see ``agents.expert.expert``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from dsbp_env._util.types import BoolArray, FloatArray, IntArray
from dsbp_env.core.world import COLLISION_NAMES, World
from dsbp_env.scenarios.scenario import Scenario

CommandFn = Callable[[FloatArray, BoolArray, float], tuple[FloatArray, FloatArray]]
"""``(states (n, 6), alive (n,), plan time [s]) -> (steer, speed)`` (n,) for the live cars,
already rounded as the env would apply them."""


@dataclass(frozen=True)
class Prediction:
    """Predicted states of every world car at control steps ``0 .. K`` from the plan time."""

    states: FloatArray  # (K + 1, n, 6)
    alive: BoolArray  # (K + 1, n)
    finished: BoolArray  # (n,) reached the goal within the horizon
    crashed: BoolArray  # (n,) collided (with the grown footprints)
    planned: BoolArray  # (n,) cars that the plan had to bring home (alive at the start)
    clearance: float  # footprint growth of the check [m]
    collision: IntArray | None = None  # (n,) kind per car (dsbp_env.core.world codes, 0: none)

    def static_crashes(self) -> BoolArray:
        """(n,) planned cars that hit an obstacle or the bounds."""
        if self.collision is None:
            return np.zeros_like(self.crashed)
        kinds = (COLLISION_NAMES.index("obstacle"), COLLISION_NAMES.index("boundary"))
        return self.crashed & np.isin(self.collision, kinds)

    def collided(self, kind: str) -> bool:
        """Whether some planned car hit a ``kind`` ("obstacle", "vehicle", "boundary")."""
        if self.collision is None:
            return False
        code = COLLISION_NAMES.index(kind)
        return bool(np.any(self.crashed & (self.collision == code)))

    @property
    def success(self) -> bool:
        """Every planned car reaches its goal and none collides."""
        return bool(np.all(self.finished[self.planned]) and not np.any(self.crashed))

    @property
    def n_finished(self) -> int:
        """Planned cars predicted to reach their goals without a collision."""
        return int(np.sum(self.finished & self.planned & ~self.crashed))

    @property
    def steps(self) -> int:
        """K, the predicted control steps."""
        return int(self.states.shape[0] - 1)

    def at(self, k: int) -> tuple[FloatArray, BoolArray]:
        """States (n, 6) and alive flags (n,) at step ``k`` (clipped to the horizon)."""
        k = int(min(max(k, 0), self.steps))
        return self.states[k], self.alive[k]


def grown_scenario(scenario: Scenario, clearance: float) -> Scenario:
    """``scenario`` with every car's footprint grown by ``clearance`` [m] on each side."""
    vehicles = tuple(
        dataclasses.replace(
            v,
            params=dataclasses.replace(
                v.params,
                length=v.params.length + 2.0 * clearance,
                width=v.params.width + 2.0 * clearance,
            ),
        )
        for v in scenario.vehicles
    )
    return dataclasses.replace(scenario, vehicles=vehicles)


class Predictor:
    """Closed-loop rollouts in a copy of ``world``'s physics with grown footprints.

    Args:
        world: the env's world (its scenario, substep, integrator and wreck policy are used).
        n_substeps: substeps per control step (``EnvConfig.n_substeps``).
        clearance: footprint growth [m] (>= 0).
    """

    def __init__(self, world: World, n_substeps: int, clearance: float) -> None:
        self.clearance = float(clearance)
        self.n_substeps = int(n_substeps)
        self.control_period = world.h * self.n_substeps
        self.sim = World(
            grown_scenario(world.scenario, self.clearance),
            substep=world.h,
            integrator=world.integrator_name,
            wreck_policy=world.wreck_policy,
            trail_length=1,
            goal_policy=world.goal_policy,
        )
        self.scenario = world.scenario

    def matches(self, world: World) -> bool:
        """Whether this predictor was built for ``world``'s scenario and settings."""
        return (
            world.scenario is self.scenario
            and world.h == self.sim.h
            and world.integrator_name == self.sim.integrator_name
            and world.wreck_policy == self.sim.wreck_policy
            and world.goal_policy == self.sim.goal_policy
        )

    def run(self, world: World, commands: CommandFn, t_plan: float, max_steps: int) -> Prediction:
        """Drive the copy from ``world``'s current state for up to ``max_steps`` control steps
        (``commands`` as in ``CommandFn``; plan time starts at ``t_plan`` [s])."""
        sim = self.sim
        sim.reset(world.states[:, :3], world.states[:, 3])
        sim.states = world.states.copy()
        sim.steer = world.steer.copy()
        sim.steer_command = world.steer_command.copy()
        sim.speed_command = world.speed_command.copy()
        sim.alive = world.alive.copy()
        sim.finished = world.finished.copy()
        sim.crashed = world.crashed.copy()
        planned = world.alive.copy()
        states = [sim.states.copy()]
        alive = [sim.alive.copy()]
        for k in range(max(int(max_steps), 0)):
            live = sim.alive
            if not live.any():
                break
            steer, speed = commands(sim.states, live, t_plan + k * self.control_period)
            sim.set_commands(steer[live], speed[live], mask=live)
            sim.step(self.n_substeps)
            states.append(sim.states.copy())
            alive.append(sim.alive.copy())
        return Prediction(
            np.stack(states),
            np.stack(alive),
            sim.finished & planned,
            sim.crashed & planned,
            planned,
            self.clearance,
            sim.collision.copy(),
        )
