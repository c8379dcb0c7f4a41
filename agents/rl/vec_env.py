"""``MultiCarVecEnv``: ``dsbp_env.vector_env`` as an SB3 ``VecEnv``, one sample per car.

One policy is shared by all cars: ``n_envs`` worlds with ``n`` cars each give
``num_envs = n_envs * n`` samples per step (slot ``k * n + i`` is car ``i`` of world ``k``).
Every world steps in one call of the batched vector env (``autoreset_mode="same_step"``); the
adapter only reshapes its ``(B, N, ...)`` arrays to ``(B * N, ...)`` and writes the per-slot
infos SB3 needs.

Agent death is handled with *black death* padding (as SuperSuit's ``black_death_v3``): when a
car terminates or is truncated, its slot reports ``done=True`` once, with the real final
observation in ``info["terminal_observation"]`` and ``info["TimeLimit.truncated"]`` set for
time-limit truncations (so SB3 bootstraps them). Until the whole world's episode ends, the
slot then sees all-zero observations and zero rewards (``info["padding"] = True``), and its
actions are ignored. When the world's last car is done, the world resets (a new procedural
scenario with ``scenario="procedural"``), and every padded slot reports ``done=True`` with a
zero terminal observation, so no padding step is ever bootstrapped into a real episode.

Own adapter rather than SuperSuit's ``pettingzoo_env_to_vec_env_v1`` + ``concat_vec_envs_v1``:
SuperSuit's ``ConcatVecEnv`` has no ``seed`` (so ``PPO(seed=...)`` fails on it), and its
episode statistics count padding as episodes. Here ``VecEnv.seed`` seeds world ``k`` with
``seed + k * n`` at the next reset, and ``info["episode"]`` (``r`` raw return, ``l`` length,
``t`` wall time) is reported once per *car* episode, as SB3's ``Monitor`` would, together with
``info["is_success"]`` (goal reached) and ``info["collision"]`` (``None``, ``"obstacle"``,
``"vehicle"`` or ``"boundary"``). Rewards are multiplied by ``reward_scale`` for the learner;
the reported returns are unscaled. With ``monitor_path`` every car episode is appended to a
CSV in SB3's monitor format (``#{json}`` line, then ``r,l,t,...``).

``get_attr`` / ``set_attr`` / ``env_method`` act on the one vector env behind every slot
(``env_method`` calls the method once and returns its result for each requested slot).
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, TextIO

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env import VecEnv
from stable_baselines3.common.vec_env.base_vec_env import VecEnvIndices, VecEnvStepReturn

from dsbp_env.envs.config import EnvConfig
from dsbp_env.envs.infos import NO_COLLISION, collision_name
from dsbp_env.envs.parallel import DSBPParallelEnv
from dsbp_env.envs.scenario_source import ScenarioLike
from dsbp_env.envs.vector import DSBPVectorEnv, vector_env

MONITOR_FIELDS: tuple[str, ...] = (
    "r",
    "l",
    "t",
    "success",
    "collision",
    "total_steps",
    "env_index",
    "car",
)


def make_batched_env(scenario: ScenarioLike, n_envs: int, cfg: Mapping[str, Any]) -> DSBPVectorEnv:
    """The batched env behind the adapter: ``n_envs`` worlds, same-step autoreset."""
    return vector_env(scenario, num_envs=n_envs, autoreset_mode="same_step", **cfg)


class MultiCarVecEnv(VecEnv):
    """``n_envs`` worlds of ``dsbp_env.vector_env`` flattened into per-car SB3 samples.

    Args:
        scenario: anything ``vector_env`` accepts; ``"procedural"`` draws a new scenario with
            ``env_config["n_vehicles"]`` cars per world reset.
        n_envs: number of worlds (>= 1), stepped together in this process.
        env_config: ``EnvConfig`` keys; ``action_type`` is forced to ``"normalized"``.
        reward_scale: factor applied to the rewards the learner sees (> 0).
        monitor_path: optional CSV file receiving one row per car episode.
    """

    def __init__(
        self,
        scenario: ScenarioLike = "procedural",
        n_envs: int = 1,
        env_config: Mapping[str, Any] | None = None,
        reward_scale: float = 1.0,
        monitor_path: str | os.PathLike[str] | None = None,
    ) -> None:
        if isinstance(n_envs, bool) or not isinstance(n_envs, int) or n_envs < 1:
            raise ValueError(f"n_envs must be an int >= 1, got {n_envs!r}")
        if not (
            isinstance(reward_scale, int | float) and np.isfinite(reward_scale) and reward_scale > 0
        ):
            raise ValueError(f"reward_scale must be a finite number > 0, got {reward_scale!r}")
        cfg = dict(env_config or {})
        if cfg.get("action_type", "normalized") != "normalized":
            raise ValueError(
                "MultiCarVecEnv trains on normalized actions; drop env_config['action_type'] "
                f"(got {cfg['action_type']!r})"
            )
        cfg["action_type"] = "normalized"
        self.env_config: dict[str, Any] = cfg
        self.vec = make_batched_env(scenario, n_envs, cfg)
        self.n_worlds = n_envs
        self.n_cars = self.vec.n_agents
        self.agent_names: list[str] = list(self.vec.possible_agents)
        obs_space = self.vec.single_observation_space
        act_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        super().__init__(n_envs * self.n_cars, obs_space, act_space)
        self.reward_scale = float(reward_scale)
        self._dim = int(np.prod(obs_space.shape))
        self._ep_return = np.zeros(self.num_envs)
        self._ep_length = np.zeros(self.num_envs, dtype=np.int64)
        self._actions = np.zeros((self.num_envs, 2), dtype=np.float32)
        self._zero_obs = np.zeros(self._dim, dtype=np.float32)
        self.total_steps = 0  # samples produced (including padding)
        self._t_start = time.time()
        self._monitor: TextIO | None = None
        if monitor_path is not None:
            self._open_monitor(Path(monitor_path))

    # ------------------------------------------------------------------ VecEnv API
    def reset(self) -> np.ndarray:
        """Reset every world (with the seeds given to ``seed`` if any); ``(num_envs, D)``."""
        seeds = [self._seeds[k * self.n_cars] for k in range(self.n_worlds)]
        obs, _ = self.vec.reset(seed=None if any(s is None for s in seeds) else seeds)
        self._ep_return[:] = 0.0
        self._ep_length[:] = 0
        self._reset_seeds()
        self._reset_options()
        return obs.reshape(self.num_envs, self._dim)

    def step_async(self, actions: np.ndarray) -> None:
        """Store the ``(num_envs, 2)`` normalized actions for ``step_wait``."""
        arr = np.asarray(actions, dtype=np.float32)
        if arr.shape != (self.num_envs, 2):
            raise ValueError(f"actions must have shape ({self.num_envs}, 2), got {arr.shape}")
        self._actions = arr

    def step_wait(self) -> VecEnvStepReturn:
        """Step every world once; black-death padding for cars that are done (module doc)."""
        s = self.num_envs
        obs3, rew2, term2, trunc2, inf = self.vec.step_arrays(
            self._actions.reshape(self.n_worlds, self.n_cars, 2)
        )
        self.total_steps += s
        # The vector env's arrays are new in every step: they are ours to reshape and edit.
        obs = obs3.reshape(s, self._dim)
        rew = rew2.reshape(s)
        real = inf["active"].reshape(s)  # slot held a live car during this step
        # Rows that are not active are neither terminated nor truncated (vector env), so
        # these are the cars whose episode ended in this step.
        dones = inf["done"].reshape(s)
        self._ep_return += rew  # zero for padded slots
        self._ep_length += real
        # A new dict per slot (callers such as VecMonitor or VecNormalize edit them).
        infos: list[dict[str, Any]] = [{} if r else {"padding": True} for r in real.tolist()]
        if "collision" in inf:  # a car is done in this step (a done slot is not padding)
            self._close_car_episodes(obs, dones, term2.reshape(s), trunc2.reshape(s), inf, infos)
        if "final_obs" in inf:  # a world ended and was reset
            self._close_worlds(inf["_final_obs"], dones, infos)
        rewards = (rew if self.reward_scale == 1.0 else rew * self.reward_scale).astype(np.float32)
        return obs, rewards, dones, infos

    def _close_car_episodes(
        self,
        obs: np.ndarray,
        car_done: np.ndarray,
        term: np.ndarray,
        trunc: np.ndarray,
        inf: dict[str, np.ndarray],
        infos: list[dict[str, Any]],
    ) -> None:
        """The episode infos of the cars done in this step; their slots are padded from the
        next step on (zero observation) unless their world was reset."""
        if "final_obs" in inf:
            ended_world = inf["_final_obs"]
            final_obs = inf["final_obs"].reshape(self.num_envs, self._dim)
        else:
            ended_world = np.zeros(self.n_worlds, dtype=bool)
            final_obs = obs
        collision = inf["collision"].reshape(self.num_envs)
        goal = inf["goal_reached"].reshape(self.num_envs)
        for j in np.flatnonzero(car_done).tolist():
            ended = ended_world[j // self.n_cars]
            code = int(collision[j])
            infos[j] = self._episode_info(
                j,
                final_obs[j] if ended else obs[j],
                bool(goal[j]),
                None if code == NO_COLLISION else collision_name(code),
                bool(trunc[j] and not term[j]),
            )
            if not ended:
                obs[j] = 0.0  # padding from the next step on

    def _close_worlds(
        self, ended_world: np.ndarray, dones: np.ndarray, infos: list[dict[str, Any]]
    ) -> None:
        """Worlds that ended and were reset: their padded slots close with a zero terminal
        observation, and every slot's episode statistics restart."""
        for k in np.flatnonzero(ended_world).tolist():
            for j in range(k * self.n_cars, (k + 1) * self.n_cars):
                if not dones[j]:  # a padded slot closes with a zero terminal observation
                    dones[j] = True
                    infos[j]["terminal_observation"] = self._zero_obs.copy()
                    infos[j]["TimeLimit.truncated"] = False
                self._ep_return[j] = 0.0
                self._ep_length[j] = 0

    def close(self) -> None:
        """Close the vector env and the monitor file."""
        self.vec.close()
        if self._monitor is not None:
            self._monitor.close()
            self._monitor = None

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """The vector env's attribute, once per requested slot."""
        value = getattr(self.vec, attr_name)
        return [value for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Set an attribute on the vector env (shared by every slot)."""
        setattr(self.vec, attr_name, value)

    def env_method(
        self,
        method_name: str,
        *method_args: Any,
        indices: VecEnvIndices = None,
        **method_kwargs: Any,
    ) -> list[Any]:
        """Call a method of the vector env once; its result for each requested slot."""
        result = getattr(self.vec, method_name)(*method_args, **method_kwargs)
        return [result for _ in self._get_indices(indices)]

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None
    ) -> list[bool]:
        """Always False: the worlds are not Gymnasium envs behind wrappers."""
        return [False for _ in self._get_indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        """No rendering during training."""
        return [None for _ in range(self.num_envs)]

    # ------------------------------------------------------------------ helpers
    @property
    def config(self) -> EnvConfig:
        """The ``EnvConfig`` of every world (all its keys, defaults included)."""
        return self.vec.config

    @property
    def alive(self) -> np.ndarray:
        """``(num_envs,)`` which slots hold a live car (False: padding), a copy."""
        return self.vec.alive.reshape(self.num_envs)

    def _episode_info(
        self, j: int, final_obs: np.ndarray, success: bool, collision: str | None, truncated: bool
    ) -> dict[str, Any]:
        ep = {
            "r": round(float(self._ep_return[j]), 6),
            "l": int(self._ep_length[j]),
            "t": round(time.time() - self._t_start, 6),
        }
        if self._monitor is not None:
            k, i = divmod(j, self.n_cars)
            row = [
                ep["r"],
                ep["l"],
                ep["t"],
                int(success),
                collision or "",
                self.total_steps,
                k,
                self.agent_names[i],
            ]
            self._monitor.write(",".join(str(x) for x in row) + "\n")
            self._monitor.flush()
        return {
            "terminal_observation": np.array(final_obs, dtype=np.float32),
            "TimeLimit.truncated": truncated,
            "episode": ep,
            "is_success": success,
            "collision": collision,
        }

    def _open_monitor(self, path: Path) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        self._monitor = path.open("w", encoding="utf-8")
        header = {
            "t_start": self._t_start,
            "env_id": DSBPParallelEnv.metadata["name"],
            "n_cars": self.n_cars,
            "n_envs": self.n_worlds,
        }
        self._monitor.write("#" + json.dumps(header) + "\n")
        self._monitor.write(",".join(MONITOR_FIELDS) + "\n")
        self._monitor.flush()
