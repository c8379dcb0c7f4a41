"""Helpers of the evaluation tests: hand-made scenarios and picklable test policies.

The policy factories are top-level functions (or ``functools.partial`` of them) so that the
runner's spawned worker processes can unpickle them (they import this module by name, from
the ``sys.path`` they inherit).
"""

from __future__ import annotations

import math

import numpy as np

from agents.policies.naive_policy import NaivePolicy
from agents.policies.protocol import Actions, BasePolicy, Observations, live_agents
from dsbp_env.envs.parallel import DSBPParallelEnv
from dsbp_env.scenarios.scenario import Scenario, VehicleSpec

LANE_GAP = 20.0  # [m] between the two parallel lanes of parallel_lanes()


def parallel_lanes() -> Scenario:
    """Two cars drive side by side in +x, LANE_GAP apart, 50 m to their goals (no obstacles)."""
    return Scenario(
        name="parallel_lanes",
        bounds=(0.0, 0.0, 100.0, 100.0),
        obstacles=(),
        vehicles=(
            VehicleSpec(start=(10.0, 40.0, 0.0), goal=(60.0, 40.0), goal_radius=3.0, speed=10.0),
            VehicleSpec(
                start=(10.0, 40.0 + LANE_GAP, 0.0),
                goal=(60.0, 40.0 + LANE_GAP),
                goal_radius=3.0,
                speed=10.0,
            ),
        ),
    )


def wall_ahead() -> Scenario:
    """car_0 faces the left boundary 8 m away; car_1 faces an obstacle block 10 m ahead."""
    block = ((40.0, 10.0), (50.0, 10.0), (50.0, 30.0), (40.0, 30.0))
    return Scenario(
        name="wall_ahead",
        bounds=(0.0, 0.0, 100.0, 100.0),
        obstacles=(block,),
        vehicles=(
            VehicleSpec(start=(8.0, 80.0, math.pi), goal=(60.0, 80.0)),
            VehicleSpec(start=(27.0, 20.0, 0.0), goal=(80.0, 20.0)),
        ),
    )


class StraightPolicy(BasePolicy):
    """Steer 0 at the nominal speed (drives straight along the start heading)."""

    name = "straight"

    def act(self, observations: Observations, env: DSBPParallelEnv) -> Actions:
        """Zero steer and the nominal speed for every live car."""
        from agents.policies.actions import agent_indices, physical_to_env

        agents = live_agents(observations, env)
        idx = agent_indices(env, agents)
        physical = np.column_stack((np.zeros(len(agents)), env.world.nominal_speed[idx]))
        return dict(zip(agents, physical_to_env(env, idx, physical), strict=True))


class FlakyPolicy(NaivePolicy):
    """The naive policy, but ``reset`` raises for one episode seed (a simulated crash)."""

    def __init__(self, bad_seed: int, name: str = "flaky") -> None:
        super().__init__()
        self.bad_seed = int(bad_seed)
        self.name = name

    def reset(self, env: DSBPParallelEnv, seed: int | None = None) -> None:
        """Raise a RuntimeError on the bad seed."""
        if seed == self.bad_seed:
            raise RuntimeError(f"simulated policy failure on seed {seed}")


def make_straight() -> StraightPolicy:
    """Factory of ``StraightPolicy``."""
    return StraightPolicy()


def make_flaky(bad_seed: int, name: str = "flaky") -> FlakyPolicy:
    """Factory of ``FlakyPolicy`` (use with ``functools.partial``)."""
    return FlakyPolicy(bad_seed, name)


def make_named_naive(name: str = "flaky") -> NaivePolicy:
    """A naive policy labelled ``name`` (the healthy twin of ``FlakyPolicy``)."""
    policy = NaivePolicy()
    policy.name = name
    return policy


class DyingPolicy(NaivePolicy):
    """The naive policy, but its process exits on one episode seed, once (a crashed worker).

    ``marker`` is a file that records the crash, so the retried episode runs normally; with
    ``marker=""`` the process exits every time.
    """

    def __init__(self, bad_seed: int, marker: str, name: str = "dying") -> None:
        super().__init__()
        self.bad_seed = int(bad_seed)
        self.marker = marker
        self.name = name

    def reset(self, env: DSBPParallelEnv, seed: int | None = None) -> None:
        """Kill this process (no cleanup, like a segfault or an OOM kill) the first time."""
        import os

        if seed == self.bad_seed and not (self.marker and os.path.exists(self.marker)):
            if self.marker:
                with open(self.marker, "w") as fh:
                    fh.write(str(os.getpid()))
            os._exit(1)
        super().reset(env, seed)


def make_dying(bad_seed: int, marker: str, name: str = "dying") -> DyingPolicy:
    """Factory of ``DyingPolicy`` (use with ``functools.partial``)."""
    return DyingPolicy(bad_seed, marker, name)
