"""The previous ``MultiCarVecEnv`` (a Python loop over one parallel env per copy), kept only as
the baseline of ``benchmarks/rl_throughput.py``. Not part of the package.

Original description follows.

``MultiCarVecEnv``: the PettingZoo parallel env as an SB3 ``VecEnv``, one sample per car.

One policy is shared by all cars: ``n_envs`` copies of the env with ``n`` cars each give
``num_envs = n_envs * n`` samples per step (slot ``k * n + i`` is car ``i`` of copy ``k``).

Agent death is handled with *black death* padding (as SuperSuit's ``black_death_v3``): when a
car terminates or is truncated, its slot reports ``done=True`` once, with the real final
observation in ``info["terminal_observation"]`` and ``info["TimeLimit.truncated"]`` set for
time-limit truncations (so SB3 bootstraps them). Until the whole copy's episode ends, the slot
then sees all-zero observations and zero rewards (``info["padding"] = True``), and its actions
are ignored. When the copy's last car is done, the copy resets (a new procedural scenario with
``scenario="procedural"``), and every padded slot reports ``done=True`` with a zero terminal
observation, so no padding step is ever bootstrapped into a real episode.

Own adapter rather than SuperSuit's ``pettingzoo_env_to_vec_env_v1`` + ``concat_vec_envs_v1``:
SuperSuit's ``ConcatVecEnv`` has no ``seed`` (so ``PPO(seed=...)`` fails on it), and its
episode statistics count padding as episodes. Here ``VecEnv.seed`` seeds copy ``k`` with
``seed + k * n`` at the next reset, and ``info["episode"]`` (``r`` raw return, ``l`` length,
``t`` wall time) is reported once per *car* episode, as SB3's ``Monitor`` would, together with
``info["is_success"]`` (goal reached). Rewards are multiplied by ``reward_scale`` for the learner;
the reported returns are unscaled. With ``monitor_path`` every car episode is appended to a
CSV in SB3's monitor format (``#{json}`` line, then ``r,l,t,...``).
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

from dsbp_env.envs.parallel import DSBPParallelEnv, parallel_env
from dsbp_env.envs.scenario_source import ScenarioLike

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


class LoopMultiCarVecEnv(VecEnv):
    """``n_envs`` copies of ``dsbp_env.parallel_env`` flattened into per-car SB3 samples.

    Args:
        scenario: anything ``parallel_env`` accepts; ``"procedural"`` draws a new scenario with
            ``env_config["n_vehicles"]`` cars per reset.
        n_envs: number of env copies (>= 1), stepped in this process.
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
        self.envs: list[DSBPParallelEnv] = [parallel_env(scenario, **cfg) for _ in range(n_envs)]
        first = self.envs[0]
        self.n_cars = len(first.possible_agents)
        self.agent_names: list[str] = list(first.possible_agents)
        self._index = {a: i for i, a in enumerate(self.agent_names)}
        obs_space = first.observation_space(self.agent_names[0])
        act_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        super().__init__(n_envs * self.n_cars, obs_space, act_space)
        self.reward_scale = float(reward_scale)
        dim = int(np.prod(obs_space.shape))
        self._obs = np.zeros((self.num_envs, dim), dtype=np.float32)
        self._alive = np.zeros(self.num_envs, dtype=bool)
        self._ep_return = np.zeros(self.num_envs)
        self._ep_length = np.zeros(self.num_envs, dtype=np.int64)
        self._actions = np.zeros((self.num_envs, 2), dtype=np.float32)
        self.total_steps = 0  # samples produced (including padding)
        self._t_start = time.time()
        self._monitor: TextIO | None = None
        if monitor_path is not None:
            self._open_monitor(Path(monitor_path))

    # ------------------------------------------------------------------ VecEnv API
    def reset(self) -> np.ndarray:
        """Reset every copy (with the seeds given to ``seed`` if any); returns ``(num_envs, D)``."""
        for k in range(len(self.envs)):
            self._reset_copy(k, self._seeds[k * self.n_cars])
        self._reset_seeds()
        self._reset_options()
        return self._obs.copy()

    def step_async(self, actions: np.ndarray) -> None:
        """Store the ``(num_envs, 2)`` normalized actions for ``step_wait``."""
        arr = np.asarray(actions, dtype=np.float32)
        if arr.shape != (self.num_envs, 2):
            raise ValueError(f"actions must have shape ({self.num_envs}, 2), got {arr.shape}")
        self._actions = arr

    def step_wait(self) -> VecEnvStepReturn:
        """Step every copy once; black-death padding for cars that are done (module docstring)."""
        n = self.n_cars
        rewards = np.zeros(self.num_envs, dtype=np.float32)
        dones = np.zeros(self.num_envs, dtype=bool)
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        self.total_steps += self.num_envs
        for k, env in enumerate(self.envs):
            base = k * n
            acts = {a: self._actions[base + self._index[a]] for a in env.agents}
            obs, rew, term, trunc, info = env.step(acts)
            for a, o in obs.items():
                j = base + self._index[a]
                r = float(rew[a])
                self._ep_return[j] += r
                self._ep_length[j] += 1
                rewards[j] = r * self.reward_scale
                if term[a] or trunc[a]:
                    dones[j] = True
                    self._alive[j] = False
                    self._obs[j] = 0.0
                    infos[j] = self._episode_info(k, a, o, info[a], bool(trunc[a] and not term[a]))
                else:
                    self._obs[j] = o
            for j in range(base, base + n):
                if not self._alive[j] and not dones[j]:
                    infos[j]["padding"] = True
            if not env.agents:
                for j in range(base, base + n):
                    if not dones[j]:
                        dones[j] = True
                        infos[j]["terminal_observation"] = np.zeros_like(self._obs[j])
                        infos[j]["TimeLimit.truncated"] = False
                self._reset_copy(k, None)
        return self._obs.copy(), rewards, dones, infos

    def close(self) -> None:
        """Close the env copies and the monitor file."""
        for env in self.envs:
            env.close()
        if self._monitor is not None:
            self._monitor.close()
            self._monitor = None

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """Attribute of the env copy behind each requested slot."""
        return [getattr(self.envs[j // self.n_cars], attr_name) for j in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Set an attribute on the env copies behind the requested slots."""
        for k in sorted({j // self.n_cars for j in self._get_indices(indices)}):
            setattr(self.envs[k], attr_name, value)

    def env_method(
        self,
        method_name: str,
        *method_args: Any,
        indices: VecEnvIndices = None,
        **method_kwargs: Any,
    ) -> list[Any]:
        """Call a method of the env copy behind each requested slot."""
        return [
            getattr(self.envs[j // self.n_cars], method_name)(*method_args, **method_kwargs)
            for j in self._get_indices(indices)
        ]

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None
    ) -> list[bool]:
        """Always False: the copies are PettingZoo envs, not Gymnasium wrappers."""
        return [False for _ in self._get_indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        """No rendering during training."""
        return [None for _ in range(self.num_envs)]

    # ------------------------------------------------------------------ helpers
    @property
    def alive(self) -> np.ndarray:
        """``(num_envs,)`` which slots hold a live car (False: padding)."""
        return self._alive.copy()

    def _reset_copy(self, k: int, seed: int | None) -> None:
        n = self.n_cars
        obs, _ = self.envs[k].reset(seed=seed)
        for a, o in obs.items():
            j = k * n + self._index[a]
            self._obs[j] = o
        sl = slice(k * n, (k + 1) * n)
        self._alive[sl] = True
        self._ep_return[sl] = 0.0
        self._ep_length[sl] = 0

    def _episode_info(
        self,
        k: int,
        agent: str,
        final_obs: np.ndarray,
        env_info: Mapping[str, Any],
        truncated: bool,
    ) -> dict[str, Any]:
        j = k * self.n_cars + self._index[agent]
        ep = {
            "r": round(float(self._ep_return[j]), 6),
            "l": int(self._ep_length[j]),
            "t": round(time.time() - self._t_start, 6),
        }
        success = bool(env_info.get("goal_reached", False))
        collision = env_info.get("collision")
        if self._monitor is not None:
            row = [
                ep["r"],
                ep["l"],
                ep["t"],
                int(success),
                collision or "",
                self.total_steps,
                k,
                agent,
            ]
            self._monitor.write(",".join(str(x) for x in row) + "\n")
            self._monitor.flush()
        return {
            "terminal_observation": np.asarray(final_obs, dtype=np.float32),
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
            "env_id": "dsbp_v0",
            "n_cars": self.n_cars,
            "n_envs": len(self.envs),
        }
        self._monitor.write("#" + json.dumps(header) + "\n")
        self._monitor.write(",".join(MONITOR_FIELDS) + "\n")
        self._monitor.flush()
