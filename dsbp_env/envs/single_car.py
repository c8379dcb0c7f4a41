"""dsbp_env/SingleCar-v0: one dynamic-bicycle car drives to its goal among polygon obstacles.

| Import             | ``gymnasium.make("dsbp_env/SingleCar-v0", scenario="slalom")``           |
|--------------------|---------------------------------------------------------------------------|
| Actions            | Continuous, ``Box(-1, 1, (2,))``: steer angle, speed command (normalized) |
| Observation Shape  | (6 + 3 + lidar_beams,) = (41,) by default (no other cars)                 |
| Observation Values | float32, see ``SingleCarEnv``                                             |
| Scenarios          | single-car ones: ``open_field``, ``slalom``, ``bug_trap``, ``maze``,      |
|                    | ``corridor``, or any one-car ``Scenario`` / JSON file / factory           |
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium
import numpy as np

from dsbp_env.envs.action_types import ActionType
from dsbp_env.envs.config import EnvConfig
from dsbp_env.envs.infos import collision_name
from dsbp_env.envs.parallel import DSBPParallelEnv
from dsbp_env.envs.scenario_source import ScenarioLike
from dsbp_env.envs.seeds import checked_seed

AGENT = "car_0"


class SingleCarEnv(gymnasium.Env[np.ndarray, np.ndarray]):
    """The single-vehicle version of ``DSBPParallelEnv`` as a Gymnasium env.

    Same physics, actions, observations, rewards and episode ends as ``DSBPParallelEnv``
    (see its docstring for the full tables); this summary lists the single-car view.

    ## Action Space

    ``Box(2,)`` float32; ``action_type="normalized"`` (default): both in ``[-1, 1]``, mapped
    linearly onto the physical ranges; ``action_type="physical"``:

    | index | action        | unit | min        | max        |
    |-------|---------------|------|------------|------------|
    | 0     | steer angle δ | rad  | -max_steer | max_steer  |
    | 1     | speed command | m/s  | 0          | max_speed  |

    Out-of-range actions are CLIPPED; a NaN
    or inf action raises a ValueError. The steer angle is rate-limited (``max_steer_rate``)
    and ``v_x`` follows the command under ``max_accel`` / ``max_brake``.

    ## Observation Space

    ``Box`` float32 in the car's ego frame; by default the ``neighbors`` part is dropped
    (there are no other cars), giving ``(6 + 3 + lidar_beams,)``:

    | index   | observation                                  | unit  | min  | max   |
    |---------|----------------------------------------------|-------|------|-------|
    | 0       | v_x, longitudinal velocity                   | m/s   | -2 V | 2 V   |
    | 1       | v_y, lateral velocity                        | m/s   | -2 V | 2 V   |
    | 2       | r, yaw rate                                  | rad/s | -10  | 10    |
    | 3, 4    | cos θ, sin θ                                 | -     | -1   | 1     |
    | 5       | δ, current steer angle                       | rad   | -π/2 | π/2   |
    | 6       | distance to the goal centre                  | m     | 0    | D     |
    | 7, 8    | cos, sin of the goal bearing                 | -     | -1   | 1     |
    | 9 … 8+B | lidar distance of beam k (beam 0 ahead, CCW) | m     | 0    | range |

    V = ``max_speed`` (20 m/s), D = diagonal of the scenario bounds; values are clipped to the
    bounds.

    ## Rewards

    ``reward_progress`` × metres gained toward the goal + ``reward_goal`` on arrival −
    ``reward_collision`` on a crash − ``reward_time`` × ``control_period``; the terms are in
    ``info["reward_progress"]``, ``"reward_goal"``, ``"reward_collision"``, ``"reward_time"``.

    ## Info

    The numeric info of ``DSBPParallelEnv`` (same keys and types at reset and every step):
    ``collision`` code (0 none, 1 obstacle, 3 boundary; ``dsbp_env.collision_name``),
    ``collided_with`` (-1), ``goal_reached``, ``distance_to_goal`` [m], ``reward_<term>``.

    ## Starting State

    The scenario's start pose (optionally jittered by ``start_jitter_xy`` [m] /
    ``start_jitter_heading`` [rad] from ``np_random``) at the nominal speed (or at rest with
    ``start_speed="zero"``), ``v_y = r = δ = 0``. ``scenario="procedural"`` with
    ``n_vehicles=1`` draws a new map per reset.

    ## Episode End

    1. Termination: the car reaches its goal disc (``info["goal_reached"] = True``).
    2. Termination: the car collides (``info["collision"]`` is 1, obstacle, or 3, boundary).
    3. Truncation: ``max_steps`` control steps have passed. The registered spec also has
       ``max_episode_steps=500`` (the default ``max_steps``), so ``gymnasium.make`` adds a
       ``TimeLimit``; with ``max_steps`` above 500 pass the same ``max_episode_steps`` (or -1)
       to ``gymnasium.make``.

    The env pickles before and after ``render()`` (see ``DSBPParallelEnv``), and Gymnasium's
    ``RecordVideo`` works with the ``video`` extra (moviepy).

    ## Arguments

    ``gymnasium.make("dsbp_env/SingleCar-v0", scenario="open_field", render_mode=None,
    config=None, **config_kwargs)`` with the same ``scenario`` forms and ``EnvConfig`` keys as
    ``dsbp_env.parallel_env``; the scenario must have exactly one car.
    """

    metadata: dict[str, Any] = {  # noqa: RUF012 - Gymnasium's convention
        "render_modes": ["human", "rgb_array"],
        "render_fps": 10,
    }

    def __init__(
        self,
        scenario: ScenarioLike = "open_field",
        render_mode: str | None = None,
        config: EnvConfig | Mapping[str, Any] | None = None,
        **config_kwargs: Any,
    ) -> None:
        if "n_vehicles" not in config_kwargs and not (
            isinstance(config, Mapping) and "n_vehicles" in config
        ):
            config_kwargs["n_vehicles"] = 1
        explicit_parts = "observations" in config_kwargs or (
            isinstance(config, EnvConfig | Mapping) and _has_parts(config)
        )
        if not explicit_parts:
            config_kwargs["observations"] = ("ego", "goal", "lidar")
        self._env = DSBPParallelEnv(scenario, render_mode, config, **config_kwargs)
        n = len(self._env.possible_agents)
        if n != 1:
            raise ValueError(
                f"SingleCarEnv needs a single-car scenario, but {self._env.scenario.name!r} has "
                f"{n} cars; use dsbp_env.parallel_env for several cars"
            )
        self.config = self._env.config
        self.render_mode = render_mode
        self.metadata = {**type(self).metadata, "render_fps": self._env.metadata["render_fps"]}
        self.observation_space = self._env.observation_space(AGENT)
        self.action_space = self._env.action_space(AGENT)

    @property
    def parallel(self) -> DSBPParallelEnv:
        """The underlying one-agent ``DSBPParallelEnv`` (world, overlays, state)."""
        return self._env

    @property
    def action_type(self) -> ActionType:
        """The ``ActionType`` of the car (``to_physical`` / ``from_physical``; see
        ``DSBPParallelEnv.action_type``)."""
        return self._env.action_type

    @staticmethod
    def collision_name(code: int) -> str:
        """The name of an ``info["collision"]`` code (see ``dsbp_env.collision_name``)."""
        return collision_name(code)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode; ``seed`` re-seeds ``np_random`` (shared with the inner env)."""
        super().reset(seed=checked_seed(seed))  # NumPy integers too
        self._env.np_random = self.np_random  # one generator for the whole env
        obs, infos = self._env.reset(options=options)
        return obs[AGENT], infos[AGENT]

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Apply ``action`` for one control period."""
        obs, rewards, terms, truncs, infos = self._env.step({AGENT: action})
        return obs[AGENT], rewards[AGENT], terms[AGENT], truncs[AGENT], infos[AGENT]

    def set_overlays(self, overlays: Any) -> None:
        """Drawings (planned path, tree) for the following renders (see DSBPParallelEnv)."""
        self._env.set_overlays(overlays)

    def render(self) -> np.ndarray | None:
        """rgb_array: the frame (H, W, 3) uint8; human: show it; None without render_mode."""
        if self.render_mode is None:
            gymnasium.logger.warn(
                "You are calling render method without specifying any render mode. You can "
                "specify the render_mode at initialization, e.g. gymnasium.make("
                f'"{self.spec.id if self.spec else "dsbp_env/SingleCar-v0"}", '
                'render_mode="rgb_array")'
            )
            return None
        return self._env.render()

    def close(self) -> None:
        """Close the render window (if any)."""
        self._env.close()


def _has_parts(config: EnvConfig | Mapping[str, Any]) -> bool:
    if isinstance(config, EnvConfig):
        return config.observations != EnvConfig().observations
    return "observations" in config
