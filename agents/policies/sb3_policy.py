"""``SB3Policy``: a stable-baselines3 model zip (PPO or SAC, trained by ``dsbp train``)."""

from __future__ import annotations

import hashlib
import os
from pathlib import Path
from typing import Any

import numpy as np

from agents.policies.actions import agent_indices, normalized_to_env
from agents.policies.protocol import Actions, BasePolicy, Observations, live_agents
from dsbp_env.envs.parallel import DSBPParallelEnv

SB3_ALGOS: tuple[str, ...] = ("PPO", "SAC")
# EnvConfig keys that change what an observation or an action means, or the time between two
# decisions: a model only fits an env with the same values (recorded in NAME.json).
OBSERVATION_KEYS: tuple[str, ...] = (
    "observations",
    "lidar_beams",
    "lidar_fov",
    "lidar_range",
    "k_nearest",
    "normalize_observations",
)
ACTION_KEYS: tuple[str, ...] = ("action_type",)  # the model's: "normalized" (the policy
# converts its actions to the env's action type, so the env may use either)
TIMING_KEYS: tuple[str, ...] = ("control_period", "substep", "integrator")
MODEL_ENV_KEYS: tuple[str, ...] = OBSERVATION_KEYS + ACTION_KEYS + TIMING_KEYS


class MissingModelError(FileNotFoundError, ValueError):
    """A model file that does not exist (both a FileNotFoundError and a ValueError)."""


class SB3Policy(BasePolicy):
    """Drive every live car with one SB3 model (shared policy, normalized actions).

    The config JSON written beside the zip by ``dsbp train`` (``NAME.json``) names the
    algorithm and, in ``env_config``, the observation, action and timing settings the model was
    trained with (``MODEL_ENV_KEYS``; a JSON without all of them is refused);
    ``env_overrides()`` returns those settings so that the evaluation builds a matching env,
    and ``reset`` checks the env against every one of them. Without the JSON, ``algo`` must be
    given and only the spaces are checked.

    Args:
        path: the model zip.
        algo: ``"PPO"`` or ``"SAC"`` (default: from the config JSON).
        deterministic: act with the mean action (default) instead of sampling.
        name: label in tables (default: the file's stem).
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        algo: str | None = None,
        deterministic: bool = True,
        name: str | None = None,
    ) -> None:
        from agents.rl.artifacts import read_model_config

        self.path = model_file(path)
        self.config = read_model_config(self.path) or {}
        self._trained_env = recorded_settings(self.path, self.config)
        algo_name = (algo or self.config.get("sb3_algo") or "").upper()
        if algo_name not in SB3_ALGOS:
            raise ValueError(
                f"{self.path}: cannot tell the SB3 algorithm ({algo!r}); pass algo='PPO' or "
                f"'SAC' (spec 'ppo=PATH' / 'sac=PATH') or keep the config JSON beside the zip"
            )
        self.algo = algo_name
        self.model = _load(self.path, algo_name)
        self.deterministic = bool(deterministic)
        self.name = name or self.path.stem
        self._checked: int | None = None

    @property
    def observation_shape(self) -> tuple[int, ...]:
        """The observation shape the model expects."""
        return tuple(self.model.observation_space.shape or ())

    def env_overrides(self) -> dict[str, Any]:
        """The observation, action and timing settings (``EnvConfig`` keys) of the training."""
        return dict(self._trained_env)

    def fingerprint(self) -> dict[str, Any]:
        """What decides this policy's actions: the model file, its config and the settings."""
        digest = hashlib.sha256(self.path.read_bytes()).hexdigest()
        return {
            "type": "SB3Policy",
            "algo": self.algo,
            "deterministic": self.deterministic,
            "model_sha256": digest,
            "env": self.env_overrides(),
        }

    def check_env(self, env: DSBPParallelEnv) -> None:
        """Raise a ValueError if ``env``'s spaces or observation settings differ from the model."""
        check_model_env(
            self.path,
            self.observation_shape,
            tuple(self.model.action_space.shape or ()),
            self.env_overrides(),
            env,
        )

    def reset(self, env: DSBPParallelEnv, seed: int | None = None) -> None:
        """Check the env (once per env object); seed the model's sampling if not deterministic."""
        if self._checked != id(env):
            self.check_env(env)
            self._checked = id(env)
        if seed is not None and not self.deterministic:
            import torch

            torch.manual_seed(seed)

    def act(self, observations: Observations, env: DSBPParallelEnv) -> Actions:
        """One batched ``model.predict`` over the live cars, converted to the env's actions."""
        agents = live_agents(observations, env)
        if not agents:
            return {}
        batch = np.stack([np.asarray(observations[a], dtype=np.float32) for a in agents])
        if batch.shape[1:] != self.observation_shape:
            raise ValueError(
                f"model {self.path} expects observations of shape {self.observation_shape}, "
                f"got {batch.shape[1:]}"
            )
        actions, _ = self.model.predict(batch, deterministic=self.deterministic)
        idx = agent_indices(env, agents)
        return dict(zip(agents, normalized_to_env(env, idx, actions), strict=True))


def _norm(value: Any) -> Any:
    return list(value) if isinstance(value, tuple | list) else value


def check_model_env(
    path: Path,
    observation_shape: tuple[int, ...],
    action_shape: tuple[int, ...],
    trained_env: dict[str, Any],
    env: DSBPParallelEnv,
) -> None:
    """Raise a ValueError if ``env``'s spaces or settings differ from those of the model at
    ``path`` (its observation and action shapes and its recorded ``trained_env`` settings)."""
    agent = env.possible_agents[0]
    env_obs = tuple(env.observation_space(agent).shape or ())
    if env_obs != observation_shape:
        raise ValueError(
            f"model {path} expects observations of shape {observation_shape}, "
            f"but the env of scenario {env.scenario.name!r} gives {env_obs}; build the env "
            f"with the model's settings: {trained_env or 'see its config JSON'}"
        )
    env_act = tuple(env.action_space(agent).shape or ())
    if action_shape != env_act:
        raise ValueError(
            f"model {path} outputs actions of shape {action_shape}, but the env of "
            f"scenario {env.scenario.name!r} takes {env_act}"
        )
    trained = {k: v for k, v in trained_env.items() if k not in ACTION_KEYS}
    wrong = mismatched_settings(trained, env.config.to_dict())
    if wrong:
        detail = ", ".join(f"{k}: model {m!r} vs env {e!r}" for k, (m, e) in wrong.items())
        raise ValueError(
            f"model {path} was trained with other settings than the env of scenario "
            f"{env.scenario.name!r} (mismatching keys {sorted(wrong)}: {detail}); build "
            "the env with policy.env_overrides()"
        )


def mismatched_settings(
    trained: dict[str, Any], env_cfg: dict[str, Any]
) -> dict[str, tuple[Any, Any]]:
    """``{key: (trained value, env value)}`` of the keys whose values differ (or are missing)."""
    return {
        k: (v, env_cfg.get(k, "<missing>"))
        for k, v in trained.items()
        if k not in env_cfg or _norm(env_cfg[k]) != _norm(v)
    }


def model_file(path: str | os.PathLike[str]) -> Path:
    """The model zip of ``path`` (``.zip`` appended when that file exists); a missing path
    raises ``MissingModelError``, a directory or a FIFO a ValueError naming it."""
    file = Path(path)
    if file.suffix != ".zip" and not file.exists():
        file = file.with_suffix(".zip")
    if not file.exists():
        raise MissingModelError(
            f"model file not found: {file} (train one with `dsbp train --algo ppo "
            "--out models/NAME` or use a shipped model from agents/models/)"
        )
    if not file.is_file():
        kind = "a directory" if file.is_dir() else "not a regular file (a FIFO or a device?)"
        raise ValueError(f"model path {file} is {kind}; give a model zip")
    return file


def recorded_settings(path: Path, config: dict[str, Any]) -> dict[str, Any]:
    """The ``MODEL_ENV_KEYS`` recorded in the model's config JSON (none without a JSON)."""
    if not config:
        return {}
    env_cfg = config.get("env_config")
    if not isinstance(env_cfg, dict):
        raise ValueError(
            f"model config of {path}: 'env_config' must be an object of the "
            "EnvConfig settings the model was trained with"
        )
    missing = [k for k in MODEL_ENV_KEYS if k not in env_cfg]
    if missing:
        raise ValueError(
            f"model config of {path}: env_config does not record {missing}; add the values "
            "the model was trained with (every observation, action and timing setting)"
        )
    if env_cfg["action_type"] != "normalized":
        raise ValueError(
            f"model config of {path}: action_type {env_cfg['action_type']!r} is "
            "not supported (SB3 models act in normalized [-1, 1] actions)"
        )
    return {k: env_cfg[k] for k in MODEL_ENV_KEYS}


def _load(path: Path, algo: str) -> Any:
    from stable_baselines3 import PPO, SAC

    cls = {"PPO": PPO, "SAC": SAC}[algo]
    try:
        return cls.load(path, device="cpu")
    except Exception as exc:  # a corrupt zip or one of another algorithm
        raise ValueError(f"cannot load {path} as an SB3 {algo} model: {exc}") from exc
