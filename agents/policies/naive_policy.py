"""``NaivePolicy``: straight to the goal at nominal speed, blind to the other cars.

It shows why timing matters: on the crossing scenarios the cars meet in the middle and collide.
"""

from __future__ import annotations

import numpy as np

from agents.policies.actions import agent_indices, physical_to_env
from agents.policies.protocol import Actions, BasePolicy, Observations, live_agents
from dsbp_env.envs.parallel import DSBPParallelEnv


class NaivePolicy(BasePolicy):
    """Steer toward the goal centre with a proportional law; command the nominal speed.

    ``steer = clip(gain * heading_error, -max_steer, max_steer)``, where ``heading_error`` is
    the angle [rad] from the car's heading to the straight line to its goal centre; the speed
    command is the car's nominal scenario speed [m/s]. It reads the true car states from
    ``env.world`` (no lidar, no other cars, no obstacles).

    Args:
        gain: proportional steering gain [rad of steer per rad of heading error].
    """

    name = "naive"

    def __init__(self, gain: float = 1.5) -> None:
        if not (isinstance(gain, int | float) and np.isfinite(gain) and gain > 0):
            raise ValueError(f"NaivePolicy gain must be a finite number > 0, got {gain!r}")
        self.gain = float(gain)

    def act(self, observations: Observations, env: DSBPParallelEnv) -> Actions:
        """Proportional steering toward the goal and nominal speed for every car (vectorized)."""
        agents = live_agents(observations, env)
        if not agents:
            return {}
        world = env.world
        if world is None:
            raise RuntimeError("NaivePolicy.act: call env.reset() first")
        idx = agent_indices(env, agents)
        states = world.states[idx]
        to_goal = world.goal[idx] - states[:, :2]
        bearing = np.arctan2(to_goal[:, 1], to_goal[:, 0])
        error = np.angle(np.exp(1j * (bearing - states[:, 2])))
        steer = self.gain * error
        physical = np.column_stack((steer, world.nominal_speed[idx]))
        return dict(zip(agents, physical_to_env(env, idx, physical), strict=True))
