"""``TrainConfig``: the typed, frozen configuration of ``dsbp train`` (saved beside the model)."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

from dsbp_env.config_dict import checked_config_dict

ALGOS: tuple[str, ...] = ("ppo", "sac", "bc")
TEACHERS: tuple[str, ...] = ("dsbp", "naive")
BC_TARGETS: tuple[str, ...] = ("ppo", "sac")

# Environment settings of the RL baselines: normalized observations (every entry O(1)) and a
# shorter time limit than the env default. Models are evaluated with the same observation keys.
DEFAULT_TRAIN_ENV: dict[str, Any] = {"normalize_observations": True, "max_steps": 300}


@dataclass(frozen=True)
class TrainConfig:
    """Everything that defines a training run; ``from_dict`` rejects unknown keys."""

    algo: str = "ppo"  # "ppo", "sac" or "bc" (behaviour cloning)
    timesteps: int = 200_000  # learner samples (one per car per step, padding included)
    seed: int = 0  # seeds torch, the policy and the env copies
    n_cars: int = 2  # cars per procedural scenario
    n_obstacles: int = 10  # obstacles per procedural scenario
    n_envs: int = 4  # env copies (samples per step = n_envs * n_cars)
    reward_scale: float = 0.1  # factor on the rewards the learner sees
    net_arch: tuple[int, ...] = (128, 128)  # hidden layers of actor and critic
    learning_rate: float = 3e-4
    gamma: float = 0.99
    checkpoint_every: int = 50_000  # timesteps between checkpoints (0: none)
    env: dict[str, Any] = field(default_factory=lambda: dict(DEFAULT_TRAIN_ENV))  # EnvConfig keys
    # --- PPO ------------------------------------------------------------------------------
    n_steps: int = 256  # rollout length per slot (rollout = n_steps * n_envs * n_cars)
    batch_size: int = 256
    n_epochs: int = 10
    gae_lambda: float = 0.95
    clip_range: float = 0.2
    ent_coef: float = 0.0
    log_std_init: float = -0.5  # initial log std of the Gaussian policy (normalized actions)
    init_bc: str | None = None  # a BC model zip to initialise PPO from
    # --- SAC ------------------------------------------------------------------------------
    buffer_size: int = 200_000
    learning_starts: int = 2_000
    sac_batch_size: int = 256
    train_freq: int = 1  # env steps (of all slots) between updates
    gradient_steps: int = 1
    # --- behaviour cloning ----------------------------------------------------------------
    teacher: str = "naive"  # "dsbp" (the DSBP expert) or "naive"
    bc_into: str = "ppo"  # network that is fitted: PPO's ActorCritic or SAC's actor
    demo_episodes: int = 50  # teacher episodes collected
    bc_epochs: int = 100
    bc_batch_size: int = 128
    bc_min_log_std: float = -1.5  # floor of the fitted log std (keeps PPO fine-tuning exploring)
    dagger_rounds: int = 0  # DAgger rounds after plain BC (learner drives, teacher labels)
    dagger_episodes: int = 50  # episodes per DAgger round
    dagger_beta: float = 0.5  # round i executes the teacher's action with probability beta^(i+1)

    def __post_init__(self) -> None:
        for name, choices in (("algo", ALGOS), ("teacher", TEACHERS), ("bc_into", BC_TARGETS)):
            if getattr(self, name) not in choices:
                raise ValueError(f"TrainConfig.{name} must be one of {choices}, "
                                 f"got {getattr(self, name)!r}")
        for name, low in (("timesteps", 1), ("seed", 0), ("n_cars", 1), ("n_obstacles", 0),
                          ("n_envs", 1), ("checkpoint_every", 0), ("n_steps", 2),
                          ("batch_size", 2), ("n_epochs", 1), ("buffer_size", 1),
                          ("learning_starts", 0), ("sac_batch_size", 2), ("train_freq", 1),
                          ("gradient_steps", 1), ("demo_episodes", 1), ("bc_epochs", 1),
                          ("bc_batch_size", 2), ("dagger_rounds", 0), ("dagger_episodes", 1)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise ValueError(f"TrainConfig.{name} must be an int >= {low}, got {value!r}")
        for name in ("reward_scale", "learning_rate", "gamma", "gae_lambda", "clip_range",
                     "ent_coef", "log_std_init", "bc_min_log_std", "dagger_beta"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(
                value
            ):
                raise ValueError(f"TrainConfig.{name} must be a finite number, got {value!r}")
            object.__setattr__(self, name, float(value))
        if self.reward_scale <= 0 or self.learning_rate <= 0 or not 0 < self.gamma <= 1:
            raise ValueError("TrainConfig: reward_scale and learning_rate must be > 0 and gamma "
                             f"in (0, 1], got {self.reward_scale}, {self.learning_rate}, "
                             f"{self.gamma}")
        arch = tuple(self.net_arch)
        if not arch or any(isinstance(h, bool) or not isinstance(h, int) or h < 1 for h in arch):
            raise ValueError(f"TrainConfig.net_arch must be positive ints, got {self.net_arch!r}")
        object.__setattr__(self, "net_arch", arch)
        if not 0.0 <= self.dagger_beta <= 1.0:
            raise ValueError(f"TrainConfig.dagger_beta must be in [0, 1], got {self.dagger_beta}")
        if not isinstance(self.env, dict):
            raise TypeError(f"TrainConfig.env must be a dict of EnvConfig keys, got {self.env!r}")
        for bad in ("action_type", "n_vehicles", "n_obstacles"):
            if bad in self.env:
                raise ValueError(f"TrainConfig.env must not set {bad!r}: actions are normalized "
                                 "and the cars/obstacles come from n_cars / n_obstacles")

    @property
    def env_config(self) -> dict[str, Any]:
        """The ``EnvConfig`` keys of the training env (normalized actions, procedural sizes)."""
        return {**self.env, "n_vehicles": self.n_cars, "n_obstacles": self.n_obstacles,
                "action_type": "normalized"}

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly dict (``from_dict`` inverts it)."""
        d = asdict(self)
        d["net_arch"] = list(self.net_arch)
        return d

    def replace(self, **changes: Any) -> TrainConfig:
        """A copy with ``changes`` (unknown keys raise a ValueError)."""
        return TrainConfig.from_dict({**self.to_dict(), **changes})

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> TrainConfig:
        """Build from a dict; an unknown key raises a ValueError naming it and the valid keys."""
        d = checked_config_dict(cls, data)
        if "net_arch" in d:
            d["net_arch"] = tuple(d["net_arch"])
        if "env" in d:
            d["env"] = dict(d["env"])
        return cls(**d)
