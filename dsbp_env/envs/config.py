"""``EnvConfig``: the environment's typed, frozen configuration (units in comments)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

from dsbp_env._util.config_dict import checked_config_dict
from dsbp_env._util.fields import (
    choice,
    field_ranges,
    flag,
    integer,
    items,
    real,
    text,
    validate_fields,
)
from dsbp_env.errors import ConfigError, short_repr

ACTION_TYPES: tuple[str, ...] = ("physical", "normalized")
WRECK_POLICIES: tuple[str, ...] = ("remain", "remove")
GOAL_POLICIES: tuple[str, ...] = ("leave", "park")
OBSERVATION_PART_NAMES: tuple[str, ...] = ("ego", "goal", "lidar", "neighbors")
# parts that are never in the default observation (dsbp_env.envs.observations)
OPTIONAL_OBSERVATION_PART_NAMES: tuple[str, ...] = ("neighbor_ttca", "neighbor_goals")
ALL_OBSERVATION_PART_NAMES = OBSERVATION_PART_NAMES + OPTIONAL_OBSERVATION_PART_NAMES
START_SPEEDS: tuple[str, ...] = ("nominal", "zero")


MAX_SUBSTEPS = 10_000  # substeps per control step

# The two sizes of procedural maps (cars, obstacles): the env's own default, and the smaller
# maps the RL baselines train on and ``dsbp evaluate`` / ``dsbp rollout`` use for their
# procedural sets (``TrainConfig``, ``agents.evaluation.scenarios``).
ENV_PROCEDURAL_SIZE: tuple[int, int] = (4, 20)
TRAINING_PROCEDURAL_SIZE: tuple[int, int] = (2, 10)


def _parts(where: str, value: Any) -> str:
    if value not in ALL_OBSERVATION_PART_NAMES:
        raise ConfigError(
            f"{where}: unknown part {short_repr(value)}; valid: {ALL_OBSERVATION_PART_NAMES}"
        )
    return value


# Every numeric field has an accepted range [lo, hi] (units as in the field comments); the
# minimums keep time steps away from denormals, the maximums bound memory and work.
@dataclass(frozen=True)
class EnvConfig:
    """Configuration of ``DSBPParallelEnv`` / ``SingleCarEnv``; ``from_dict`` rejects unknown keys.

    The control period must be a whole multiple of the simulation substep: the action is held
    for ``control_period / substep`` substeps, and collisions and goals are checked after every
    substep. Every numeric field must lie in its ``CONFIG_RANGES`` interval; a bad value of any
    field raises :class:`~dsbp_env.errors.ConfigError` naming it.
    """

    # --- time and integration -------------------------------------------------------------
    control_period: float = real(0.1, 1e-3, 60.0)  # time between actions [s]
    substep: float = real(0.05, 1e-4, 60.0)  # integration step and collision-check period [s]
    integrator: str = text("rk4")  # a name from dsbp_env.INTEGRATORS
    max_steps: int = integer(500, 1, 10**7)  # control steps before every remaining car is
    # truncated (alias: max_cycles, PettingZoo's name, accepted by from_dict)
    # --- actions and collisions -----------------------------------------------------------
    action_type: str = choice("normalized", ACTION_TYPES)  # "normalized" [-1, 1]^2, or
    # "physical" (steer [rad], speed [m/s])
    strict_actions: bool = flag(False)  # raise on an action for a car that has finished (else
    # ignored)
    wreck_policy: str = choice("remain", WRECK_POLICIES)  # crashed car stays as a static
    # obstacle, or "remove"
    goal_policy: str = choice("leave", GOAL_POLICIES)  # a car at its goal leaves the world, or
    # "park": it stays there at rest as a static obstacle (as DSBPConfig.goal_policy)
    start_speed: str = choice("nominal", START_SPEEDS)  # initial v_x: the scenario's nominal
    # speed, or "zero"
    start_jitter_xy: float = real(0.0, 0.0, 1e3)  # uniform start-position jitter half-width [m]
    start_jitter_heading: float = real(0.0, 0.0, 2.0 * math.pi)  # uniform start-heading jitter
    # half-width [rad]
    # --- observations ---------------------------------------------------------------------
    observations: tuple[str, ...] = items(
        OBSERVATION_PART_NAMES, _parts, f"part names from {ALL_OBSERVATION_PART_NAMES}"
    )  # parts,
    # in this order
    lidar_beams: int = integer(32, 1, 4096)  # number of beams
    lidar_fov: float = real(2.0 * math.pi, 1e-3, 2.0 * math.pi)  # field of view, centred on
    # the heading [rad]
    lidar_range: float = real(50.0, 1e-2, 1e6)  # maximum beam length [m]
    k_nearest: int = integer(3, 0, 1000)  # other cars in the "neighbors" part
    normalize_observations: bool = flag(False)  # divide each entry by its documented scale
    # --- rewards --------------------------------------------------------------------------
    reward_progress: float = real(1.0, -1e9, 1e9)  # per metre of goal distance gained [1/m]
    reward_goal: float = real(50.0, -1e9, 1e9)  # bonus on reaching the goal
    reward_collision: float = real(50.0, -1e9, 1e9)  # penalty (subtracted) on crashing
    reward_time: float = real(0.1, -1e9, 1e9)  # penalty (subtracted) per second of driving
    # [1/s]
    # --- procedural / callable scenarios --------------------------------------------------
    # cars per procedural scenario (fixed: possible_agents never change)
    n_vehicles: int = integer(ENV_PROCEDURAL_SIZE[0], 1, 1000)
    n_obstacles: int = integer(ENV_PROCEDURAL_SIZE[1], 0, 2000)  # obstacles per scenario
    # --- rendering ------------------------------------------------------------------------
    render_width: int = integer(600, 1, 8192)  # [px]
    render_height: int = integer(600, 1, 8192)  # [px]
    render_lidar: bool = flag(False)  # draw the lidar rays
    trail_length: int = integer(200, 1, 10**6)  # control steps of trail drawn per car

    def __post_init__(self) -> None:
        validate_fields(self)
        ratio = self.control_period / self.substep
        if ratio > MAX_SUBSTEPS + 0.5:
            raise ConfigError(
                f"EnvConfig.substep ({self.substep} s) gives more than {MAX_SUBSTEPS} substeps "
                f"per control period ({self.control_period} s)"
            )
        if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio) or round(ratio) < 1:
            raise ConfigError(
                f"EnvConfig.control_period ({self.control_period} s) must be a whole multiple of "
                f"EnvConfig.substep ({self.substep} s)"
            )
        if len(set(self.observations)) != len(self.observations):
            raise ConfigError(
                "EnvConfig.observations must name at least one part, each once, got "
                f"{short_repr(self.observations)}"
            )

    @property
    def n_substeps(self) -> int:
        """Substeps per control step."""
        return round(self.control_period / self.substep)

    def to_dict(self) -> dict[str, Any]:
        """Plain-dict form (JSON friendly)."""
        d = asdict(self)
        d["observations"] = list(self.observations)
        return d

    def replace(self, **changes: Any) -> EnvConfig:
        """A copy with ``changes`` applied (unknown keys raise a ConfigError)."""
        base = asdict(self)
        if "max_cycles" in changes:
            del base["max_steps"]
        return EnvConfig.from_dict({**base, **changes})

    @classmethod
    def from_dict(cls, data: dict[str, Any], *, where: str = "EnvConfig") -> EnvConfig:
        """Build from a dict; an unknown key raises a ConfigError naming it and the valid keys.

        ``max_cycles`` (PettingZoo's name) is an alias of ``max_steps``; giving both with
        different values raises a ConfigError.
        """
        data = _resolve_alias(data, "max_cycles", "max_steps", where)
        return cls(**checked_config_dict(cls, data, where))


def _resolve_alias(data: dict[str, Any], alias: str, name: str, where: str) -> dict[str, Any]:
    if not isinstance(data, Mapping) or alias not in data:
        return data
    data = dict(data)
    value = data.pop(alias)
    if name in data and data[name] != value:
        raise ConfigError(
            f"{where}: {alias!r} is an alias of {name!r}, but both are given with different "
            f"values ({alias}={short_repr(value)}, {name}={short_repr(data[name])})"
        )
    data[name] = value
    return data


CONFIG_RANGES: dict[str, tuple[float, float]] = field_ranges(EnvConfig)
