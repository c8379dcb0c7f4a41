"""``TrainConfig``: the typed, frozen configuration of ``dsbp train`` (saved beside the model).

The settings every run shares are ``TrainConfig``'s own fields; each algorithm has its own
sub-config, as Stable-Baselines3 gives each algorithm its own arguments: ``ppo``
(:class:`PPOConfig`), ``sac`` (:class:`SACConfig`) and ``bc`` (:class:`BCConfig`, behaviour
cloning and DAgger). ``from_dict`` also reads the flat form of earlier versions (``n_steps``,
``sac_batch_size``, ``bc_epochs``, ... at the top level, as in the shipped models' JSON).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from typing import Any

from dsbp_env._util.config_dict import checked_config_dict
from dsbp_env._util.fields import (
    Int,
    choice,
    instance,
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


class _FromDict:
    """``from_dict`` with the strict key check, for the sub-configs."""

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Any:
        """Build from a dict; an unknown key raises a ConfigError naming it."""
        return cls(**checked_config_dict(cls, data))


@dataclass(frozen=True)
class PPOConfig(_FromDict):
    """PPO's own settings (SB3 ``PPO`` arguments)."""

    # rollout length per slot (rollout = n_steps * n_envs * n_cars)
    n_steps: int = integer(256, lo=2)
    batch_size: int = integer(256, lo=2)
    n_epochs: int = integer(10, lo=1)
    gae_lambda: float = real(0.95)
    clip_range: float = real(0.2)
    ent_coef: float = real(0.0)
    log_std_init: float = real(-0.5)  # initial log std of the Gaussian policy (normalized actions)

    def __post_init__(self) -> None:
        validate_fields(self)


@dataclass(frozen=True)
class SACConfig(_FromDict):
    """SAC's own settings (SB3 ``SAC`` arguments)."""

    buffer_size: int = integer(200_000, lo=1)
    learning_starts: int = integer(2_000, lo=0)
    batch_size: int = integer(256, lo=2)
    train_freq: int = integer(1, lo=1)  # env steps (of all slots) between updates
    gradient_steps: int = integer(1, lo=1)

    def __post_init__(self) -> None:
        validate_fields(self)


@dataclass(frozen=True)
class BCConfig(_FromDict):
    """Behaviour cloning (and DAgger) settings."""

    teacher: str = choice("naive", TEACHERS)  # "dsbp" (the DSBP expert) or "naive"
    into: str = choice("ppo", BC_TARGETS)  # network fitted: PPO's ActorCritic or SAC's actor
    demo_episodes: int = integer(50, lo=1)  # teacher episodes collected
    epochs: int = integer(100, lo=1)
    batch_size: int = integer(128, lo=2)
    # floor of the fitted log std (keeps PPO fine-tuning exploring)
    min_log_std: float = real(-1.5)
    # DAgger rounds after plain BC (learner drives, teacher labels)
    dagger_rounds: int = integer(0, lo=0)
    dagger_episodes: int = integer(50, lo=1)  # episodes per DAgger round
    # round i executes the teacher's action with probability beta^(i+1)
    dagger_beta: float = real(0.5, 0.0, 1.0)

    def __post_init__(self) -> None:
        validate_fields(self)


# The flat keys of earlier versions: {flat key: (sub-config, field)}.
LEGACY_KEYS: dict[str, tuple[str, str]] = {
    **{f.name: ("ppo", f.name) for f in fields(PPOConfig)},
    **{f.name: ("sac", f.name) for f in fields(SACConfig) if f.name != "batch_size"},
    "sac_batch_size": ("sac", "batch_size"),
    "teacher": ("bc", "teacher"),
    "bc_into": ("bc", "into"),
    "demo_episodes": ("bc", "demo_episodes"),
    "bc_epochs": ("bc", "epochs"),
    "bc_batch_size": ("bc", "batch_size"),
    "bc_min_log_std": ("bc", "min_log_std"),
    "dagger_rounds": ("bc", "dagger_rounds"),
    "dagger_episodes": ("bc", "dagger_episodes"),
    "dagger_beta": ("bc", "dagger_beta"),
}
_SUB_CONFIGS = {"ppo": PPOConfig, "sac": SACConfig, "bc": BCConfig}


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
    env: dict[str, Any] = mapping(lambda: dict(DEFAULT_TRAIN_ENV), "a dict of EnvConfig keys")
    init_bc: str | None = text(None, optional=True)  # a BC model zip to initialise PPO/SAC from
    ppo: PPOConfig = instance(PPOConfig, PPOConfig)
    sac: SACConfig = instance(SACConfig, SACConfig)
    bc: BCConfig = instance(BCConfig, BCConfig)

    def __post_init__(self) -> None:
        validate_fields(self)
        if self.init_bc is not None and self.algo == "bc":
            raise ConfigError(
                "TrainConfig.init_bc initialises PPO or SAC from a BC model; "
                "algo 'bc' fits a network to demonstrations"
            )
        for bad in ("action_type", "n_vehicles", "n_obstacles"):
            if bad in self.env:
                raise ConfigError(
                    f"TrainConfig.env must not set {bad!r}: actions are normalized "
                    "and the cars/obstacles come from n_cars / n_obstacles"
                )

    @property
    def env_config(self) -> dict[str, Any]:
        """The ``EnvConfig`` keys of the training env (normalized actions, procedural sizes)."""
        return {
            **self.env,
            "n_vehicles": self.n_cars,
            "n_obstacles": self.n_obstacles,
            "action_type": "normalized",
        }

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly dict, the sub-configs nested (``from_dict`` inverts it)."""
        d = asdict(self)
        d["net_arch"] = list(self.net_arch)
        return d

    def replace(self, **changes: Any) -> TrainConfig:
        """A copy with ``changes`` (nested or flat keys; unknown keys raise a ConfigError)."""
        return TrainConfig.from_dict({**self.to_dict(), **changes})

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> TrainConfig:
        """Build from a dict (nested sub-configs, or the flat keys of ``LEGACY_KEYS``); an
        unknown key raises a ConfigError naming it and the valid keys."""
        d = _nested(data)
        d = checked_config_dict(cls, d)
        if "net_arch" in d:
            d["net_arch"] = tuple(d["net_arch"])
        if "env" in d:
            d["env"] = dict(d["env"])
        for name, sub in _SUB_CONFIGS.items():
            if name in d and isinstance(d[name], dict):
                d[name] = sub.from_dict(d[name])
        return cls(**d)


def _nested(data: Any) -> Any:
    """``data`` with the flat keys of earlier versions moved into their sub-config dicts."""
    if not isinstance(data, dict) or not any(k in LEGACY_KEYS for k in data):
        return data
    out = {k: v for k, v in data.items() if k not in LEGACY_KEYS}
    for key, (sub, name) in LEGACY_KEYS.items():
        if key in data:
            nested = out.get(sub)
            base = (
                dict(nested)
                if isinstance(nested, dict)
                else asdict(nested)
                if (nested is not None)
                else {}
            )
            out[sub] = {**base, name: data[key]}
    return out
