"""``TrainConfig``: the typed, frozen configuration of ``dsbp train`` (saved beside the model)."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

from dsbp_env._util.config_dict import checked_config_dict
from dsbp_env._util.fields import (
    Int,
    choice,
    integer,
    items,
    mapping,
    real,
    text,
    validate_fields,
)
from dsbp_env.envs.config import TRAINING_PROCEDURAL_SIZE
from dsbp_env.errors import ConfigError

ALGOS: tuple[str, ...] = ("ppo", "sac", "bc")
TEACHERS: tuple[str, ...] = ("dsbp", "naive")
BC_TARGETS: tuple[str, ...] = ("ppo", "sac")

# Environment settings of the RL baselines: normalized observations (every entry O(1)) and a
# shorter time limit than the env default. Models are evaluated with the same observation keys.
DEFAULT_TRAIN_ENV: dict[str, Any] = {"normalize_observations": True, "max_steps": 300}


@dataclass(frozen=True)
class TrainConfig:
    """Everything that defines a training run; ``from_dict`` rejects unknown keys."""

    algo: str = choice("ppo", ALGOS)  # "ppo", "sac" or "bc" (behaviour cloning)
    # learner samples (one per car per step, padding included)
    timesteps: int = integer(200_000, lo=1)
    seed: int = integer(0, lo=0)  # seeds torch, the policy and the env copies
    n_cars: int = integer(TRAINING_PROCEDURAL_SIZE[0], lo=1)  # cars per procedural scenario
    n_obstacles: int = integer(TRAINING_PROCEDURAL_SIZE[1], lo=0)  # obstacles per scenario
    n_envs: int = integer(4, lo=1)  # env copies (samples per step = n_envs * n_cars)
    reward_scale: float = real(0.1, lo=0.0, lo_open=True)  # factor on the rewards the learner sees
    # hidden layers of actor and critic
    net_arch: tuple[int, ...] = items((128, 128), Int(lo=1), "layer widths")
    learning_rate: float = real(3e-4, lo=0.0, lo_open=True)
    gamma: float = real(0.99, 0.0, 1.0, lo_open=True)
    checkpoint_every: int = integer(50_000, lo=0)  # timesteps between checkpoints (0: none)
    # EnvConfig keys
    env: dict[str, Any] = mapping(lambda: dict(DEFAULT_TRAIN_ENV), "a dict of EnvConfig keys")
    # --- PPO ------------------------------------------------------------------------------
    # rollout length per slot (rollout = n_steps * n_envs * n_cars)
    n_steps: int = integer(256, lo=2)
    batch_size: int = integer(256, lo=2)
    n_epochs: int = integer(10, lo=1)
    gae_lambda: float = real(0.95)
    clip_range: float = real(0.2)
    ent_coef: float = real(0.0)
    log_std_init: float = real(-0.5)  # initial log std of the Gaussian policy (normalized actions)
    init_bc: str | None = text(None, optional=True)  # a BC model zip to initialise PPO from
    # --- SAC ------------------------------------------------------------------------------
    buffer_size: int = integer(200_000, lo=1)
    learning_starts: int = integer(2_000, lo=0)
    sac_batch_size: int = integer(256, lo=2)
    train_freq: int = integer(1, lo=1)  # env steps (of all slots) between updates
    gradient_steps: int = integer(1, lo=1)
    # --- behaviour cloning ----------------------------------------------------------------
    teacher: str = choice("naive", TEACHERS)  # "dsbp" (the DSBP expert) or "naive"
    # network that is fitted: PPO's ActorCritic or SAC's actor
    bc_into: str = choice("ppo", BC_TARGETS)
    demo_episodes: int = integer(50, lo=1)  # teacher episodes collected
    bc_epochs: int = integer(100, lo=1)
    bc_batch_size: int = integer(128, lo=2)
    # floor of the fitted log std (keeps PPO fine-tuning exploring)
    bc_min_log_std: float = real(-1.5)
    # DAgger rounds after plain BC (learner drives, teacher labels)
    dagger_rounds: int = integer(0, lo=0)
    dagger_episodes: int = integer(50, lo=1)  # episodes per DAgger round
    # round i executes the teacher's action with probability beta^(i+1)
    dagger_beta: float = real(0.5, 0.0, 1.0)

    def __post_init__(self) -> None:
        validate_fields(self)
        if self.init_bc is not None and self.algo == "bc":
            raise ConfigError("TrainConfig.init_bc initialises PPO or SAC from a BC model; "
                              "algo 'bc' fits a network to demonstrations")
        for bad in ("action_type", "n_vehicles", "n_obstacles"):
            if bad in self.env:
                raise ConfigError(f"TrainConfig.env must not set {bad!r}: actions are normalized "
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
