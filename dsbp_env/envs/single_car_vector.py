"""dsbp_env/SingleCar-v0 batched: ``num_envs`` single-car worlds as one Gymnasium ``VectorEnv``.

| Import        | ``gymnasium.make_vec("dsbp_env/SingleCar-v0", num_envs=8,``                 |
|               | ``vectorization_mode="vector_entry_point", scenario="slalom")``             |
| Actions       | ``Box((B, 2))`` float32, per world as in ``SingleCarEnv``                   |
| Observations  | ``Box((B, D))`` float32, per world as in ``SingleCarEnv``                   |
| Rewards       | ``(B,)`` float64; terminations, truncations ``(B,)`` bool                  |
| Autoreset     | ``AutoresetMode.NEXT_STEP`` (default) or ``SAME_STEP``                      |
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numpy.typing import NDArray

from dsbp_env.envs.config import EnvConfig
from dsbp_env.envs.parallel import _make_config
from dsbp_env.envs.scenario_source import ScenarioLike
from dsbp_env.envs.vector import DSBPVectorEnv

SINGLE_CAR_OBSERVATIONS: tuple[str, ...] = ("ego", "goal", "lidar")


def single_car_config_kwargs(
    config: EnvConfig | Mapping[str, Any] | None, config_kwargs: dict[str, Any]
) -> dict[str, Any]:
    """``SingleCarEnv``'s defaults on top of the user's keys: one car, and no ``neighbors``
    observation part unless ``observations`` is given."""
    kwargs = dict(config_kwargs)
    if "n_vehicles" not in kwargs and not (isinstance(config, Mapping) and "n_vehicles" in config):
        kwargs["n_vehicles"] = 1
    explicit = "observations" in kwargs or (
        config.observations != EnvConfig().observations
        if isinstance(config, EnvConfig)
        else isinstance(config, Mapping) and "observations" in config
    )
    if not explicit:
        kwargs["observations"] = SINGLE_CAR_OBSERVATIONS
    return kwargs


class SingleCarVectorEnv(VectorEnv):
    """``num_envs`` worlds of ``SingleCarEnv``, stepped as one by ``dsbp_env.vector_env``.

    World ``b`` is exactly ``gymnasium.make("dsbp_env/SingleCar-v0", ...)`` reset with seed
    ``seed + b`` (``SyncVectorEnv``'s convention; later episodes continue its own
    ``np_random``) and driven by ``actions[b]``; the tests check it against a
    ``SyncVectorEnv`` step for step, over autoresets.

    ## Autoreset

    ``autoreset_mode="next_step"`` (Gymnasium's default): the step after an episode ends
    resets that world (its action is ignored) and returns the first observation with reward
    0, not terminated, not truncated. ``"same_step"``: the world resets in the step that ends
    it; ``obs[b]`` is the new episode's first observation and the final one is in
    ``infos["final_obs"]`` (valid where ``infos["_final_obs"]``).

    ## Infos

    A dict of ``(B,)`` arrays, each key ``k`` with its mask ``"_k"`` (Gymnasium's vector
    convention; a row is valid where the world's car was alive at the start of the step, or
    the world was reset in this call): ``collision`` int (0 none, 1 obstacle, 3 boundary),
    ``goal_reached`` bool, ``distance_to_goal`` float [m], ``reward_<term>`` float (the
    reward terms), plus ``reset`` (world reset in this call). With ``same_step`` they describe
    the step that ended the episode.

    ## Arguments

    ``SingleCarVectorEnv(num_envs=1, scenario="open_field", render_mode=None,
    autoreset_mode="next_step", config=None, max_episode_steps=None, **config_kwargs)``: the
    arguments of ``SingleCarEnv``; the scenario must have exactly one car.
    ``max_episode_steps`` (which ``gymnasium.make_vec`` passes from the registered spec) caps
    ``max_steps``, as the ``TimeLimit`` wrapper of ``gymnasium.make`` does: episodes are
    truncated after ``min(max_steps, max_episode_steps)`` steps (-1 or None: no cap).
    ``render()`` returns a tuple of the worlds' frames (``render_mode="rgb_array"``).
    """

    metadata: dict[str, Any] = {  # noqa: RUF012 - Gymnasium's convention
        "render_modes": ["rgb_array"],
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }

    def __init__(
        self,
        num_envs: int = 1,
        scenario: ScenarioLike = "open_field",
        render_mode: str | None = None,
        autoreset_mode: str | AutoresetMode = "next_step",
        config: EnvConfig | Mapping[str, Any] | None = None,
        max_episode_steps: int | None = None,
        **config_kwargs: Any,
    ) -> None:
        cfg = _make_config(config, single_car_config_kwargs(config, config_kwargs))
        if max_episode_steps is not None and max_episode_steps != -1:
            if (
                isinstance(max_episode_steps, bool)
                or not isinstance(max_episode_steps, int | np.integer)
                or max_episode_steps < 1
            ):
                raise ValueError(
                    f"max_episode_steps must be an int >= 1, -1 or None, got {max_episode_steps!r}"
                )
            cfg = cfg.replace(max_steps=min(cfg.max_steps, int(max_episode_steps)))
        self._vec = DSBPVectorEnv(
            scenario,
            num_envs=num_envs,
            render_mode=render_mode,
            autoreset_mode=autoreset_mode,
            config=cfg,
        )
        if self._vec.n_agents != 1:
            raise ValueError(
                f"SingleCarVectorEnv needs a single-car scenario, but it has "
                f"{self._vec.n_agents} cars; use dsbp_env.vector_env for several cars"
            )
        self.num_envs = self._vec.num_envs
        self.config = self._vec.config
        self.render_mode = render_mode
        self.metadata = {
            **type(self).metadata,
            "autoreset_mode": self._vec.metadata["autoreset_mode"],
        }
        self.single_observation_space = self._vec.single_observation_space
        self.single_action_space = spaces.Box(
            self._vec.action_low[0], self._vec.action_high[0], dtype=np.float32
        )
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)

    @property
    def batched(self) -> DSBPVectorEnv:
        """The underlying one-car ``DSBPVectorEnv``."""
        return self._vec

    def reset(
        self, *, seed: int | Sequence[int] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        """Reset every world; world b gets seed ``seed + b`` (or ``seed[b]``)."""
        obs, infos = self._vec.reset(seed=seed, options=options)  # checks the seed
        super().reset(seed=int(seed) if isinstance(seed, int | np.integer) else None)
        return obs[:, 0], self._infos(infos)

    def step(
        self, actions: Any
    ) -> tuple[
        NDArray[np.float32],
        NDArray[np.float64],
        NDArray[np.bool_],
        NDArray[np.bool_],
        dict[str, Any],
    ]:
        """Step every world one control period (or reset it, see Autoreset)."""
        act = np.asarray(actions, dtype=np.float64)
        if act.shape != (self.num_envs, 2):
            raise ValueError(f"actions must have shape ({self.num_envs}, 2), got {act.shape}")
        obs, rew, term, trunc, infos = self._vec.step(act[:, None, :])
        return obs[:, 0], rew[:, 0], term[:, 0], trunc[:, 0], self._infos(infos)

    def render(self) -> tuple[np.ndarray, ...] | None:
        """The frame of every world (``render_mode="rgb_array"``), else None."""
        if self.render_mode is None:
            return None
        return tuple(self._vec.render(world=b) for b in range(self.num_envs))

    def close_extras(self, **kwargs: Any) -> None:
        """Release the renderers (if any)."""
        self._vec.close()

    def _infos(self, infos: Mapping[str, np.ndarray]) -> dict[str, Any]:
        valid = infos["active"][:, 0]
        out: dict[str, Any] = {}
        for key, value in infos.items():
            if key in ("alive", "active", "collided_with", "reset", "nonphysical") or (
                key.startswith("_")
            ):
                continue
            if key == "final_obs":
                out[key], out["_final_obs"] = value[:, 0], infos["_final_obs"]
                continue
            out[key], out[f"_{key}"] = value[:, 0], valid.copy()
        every = np.ones(self.num_envs, dtype=bool)
        out["reset"], out["_reset"] = infos["reset"], every
        out["nonphysical"], out["_nonphysical"] = infos["nonphysical"], every.copy()
        return out
