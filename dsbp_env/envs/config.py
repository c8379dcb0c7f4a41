"""``EnvConfig``: the environment's typed, frozen configuration (units in comments)."""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

from dsbp_env.config_dict import checked_config_dict
from dsbp_env.errors import ConfigError, short_repr

ACTION_TYPES: tuple[str, ...] = ("physical", "normalized")
WRECK_POLICIES: tuple[str, ...] = ("remain", "remove")
OBSERVATION_PART_NAMES: tuple[str, ...] = ("ego", "goal", "lidar", "neighbors")
# parts that are never in the default observation (dsbp_env.envs.observations)
OPTIONAL_OBSERVATION_PART_NAMES: tuple[str, ...] = ("neighbor_ttca", "neighbor_goals")
START_SPEEDS: tuple[str, ...] = ("nominal", "zero")


# Accepted range [lo, hi] of every numeric field (units as in the field comments); the
# minimums keep time steps away from denormals, the maximums bound memory and work.
CONFIG_RANGES: dict[str, tuple[float, float]] = {
    "control_period": (1e-3, 60.0),
    "substep": (1e-4, 60.0),
    "max_steps": (1, 10**7),
    "start_jitter_xy": (0.0, 1e3),
    "start_jitter_heading": (0.0, 2.0 * math.pi),
    "lidar_beams": (1, 4096),
    "lidar_fov": (1e-3, 2.0 * math.pi),
    "lidar_range": (1e-2, 1e6),
    "k_nearest": (0, 1000),
    "reward_progress": (-1e9, 1e9),
    "reward_goal": (-1e9, 1e9),
    "reward_collision": (-1e9, 1e9),
    "reward_time": (-1e9, 1e9),
    "n_vehicles": (1, 1000),
    "n_obstacles": (0, 2000),
    "render_width": (1, 8192),
    "render_height": (1, 8192),
    "trail_length": (1, 10**6),
}
MAX_SUBSTEPS = 10_000  # substeps per control step


@dataclass(frozen=True)
class EnvConfig:
    """Configuration of ``DSBPParallelEnv`` / ``SingleCarEnv``; ``from_dict`` rejects unknown keys.

    The control period must be a whole multiple of the simulation substep: the action is held
    for ``control_period / substep`` substeps, and collisions and goals are checked after every
    substep. Every numeric field must lie in its ``CONFIG_RANGES`` interval; a bad value of any
    field raises :class:`~dsbp_env.errors.ConfigError` naming it.
    """

    # --- time and integration -------------------------------------------------------------
    control_period: float = 0.1  # time between actions [s]
    substep: float = 0.05  # integration step and collision-check period [s]
    integrator: str = "rk4"  # a name from dsbp_env.INTEGRATORS
    max_steps: int = 500  # control steps before every remaining car is truncated (alias:
    # max_cycles, PettingZoo's name, accepted by from_dict)
    # --- actions and collisions -----------------------------------------------------------
    action_type: str = "normalized"  # "normalized" [-1, 1]^2, or "physical" (steer [rad],
    # speed [m/s])
    strict_actions: bool = False  # raise on an action for a car that has finished (else ignored)
    wreck_policy: str = "remain"  # crashed car stays as a static obstacle, or "remove"
    start_speed: str = "nominal"  # initial v_x: the scenario's nominal speed, or "zero"
    start_jitter_xy: float = 0.0  # uniform start-position jitter half-width [m]
    start_jitter_heading: float = 0.0  # uniform start-heading jitter half-width [rad]
    # --- observations ---------------------------------------------------------------------
    observations: tuple[str, ...] = OBSERVATION_PART_NAMES  # parts, in this order
    lidar_beams: int = 32  # number of beams
    lidar_fov: float = 2.0 * math.pi  # field of view, centred on the heading [rad]
    lidar_range: float = 50.0  # maximum beam length [m]
    k_nearest: int = 3  # other cars in the "neighbors" part
    normalize_observations: bool = False  # divide each entry by its documented scale
    # --- rewards --------------------------------------------------------------------------
    reward_progress: float = 1.0  # per metre of goal distance gained [1/m]
    reward_goal: float = 50.0  # bonus on reaching the goal
    reward_collision: float = 50.0  # penalty (subtracted) on crashing
    reward_time: float = 0.1  # penalty (subtracted) per second of driving [1/s]
    # --- procedural / callable scenarios --------------------------------------------------
    n_vehicles: int = 4  # cars per procedural scenario (fixed: possible_agents never change)
    n_obstacles: int = 20  # obstacles per procedural scenario
    # --- rendering ------------------------------------------------------------------------
    render_width: int = 600  # [px]
    render_height: int = 600  # [px]
    render_lidar: bool = False  # draw the lidar rays
    trail_length: int = 200  # control steps of trail drawn per car

    def __post_init__(self) -> None:
        for name in ("control_period", "substep", "lidar_fov", "lidar_range"):
            _check_positive_float(self, name)
        for name in ("start_jitter_xy", "start_jitter_heading", "reward_progress",
                     "reward_goal", "reward_collision", "reward_time"):
            _check_float(self, name, nonnegative=name.startswith("start_"))
        for name in ("max_steps", "lidar_beams", "n_vehicles", "render_width", "render_height",
                     "trail_length"):
            _check_int(self, name, minimum=1)
        _check_int(self, "k_nearest", minimum=0)
        _check_int(self, "n_obstacles", minimum=0)
        for name in ("normalize_observations", "render_lidar", "strict_actions"):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(
                    f"EnvConfig.{name} must be a bool, got {short_repr(getattr(self, name))}"
                )
        _check_ranges(self)
        _check_choice(self, "action_type", ACTION_TYPES)
        _check_choice(self, "wreck_policy", WRECK_POLICIES)
        _check_choice(self, "start_speed", START_SPEEDS)
        if not isinstance(self.integrator, str):
            raise ConfigError(
                f"EnvConfig.integrator must be a str, got {short_repr(self.integrator)}"
            )
        ratio = self.control_period / self.substep
        if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio) or round(ratio) < 1:
            raise ConfigError(
                f"EnvConfig.control_period ({self.control_period} s) must be a whole multiple of "
                f"EnvConfig.substep ({self.substep} s)"
            )
        parts = self.observations
        if isinstance(parts, str) or not isinstance(parts, tuple | list):
            raise ConfigError(
                f"EnvConfig.observations must be a tuple of part names from "
                f"{OBSERVATION_PART_NAMES}, got {short_repr(parts)}"
            )
        object.__setattr__(self, "observations", tuple(parts))
        valid = OBSERVATION_PART_NAMES + OPTIONAL_OBSERVATION_PART_NAMES
        bad = [p for p in parts if p not in valid]
        if bad:
            raise ConfigError(
                f"EnvConfig.observations: unknown part(s) {short_repr(bad)}; valid: {valid}"
            )
        if not parts or len(set(parts)) != len(parts):
            raise ConfigError(
                "EnvConfig.observations must name at least one part, each once, got "
                f"{short_repr(parts)}"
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


def _check_ranges(cfg: EnvConfig) -> None:
    for name, (lo, hi) in CONFIG_RANGES.items():
        value = getattr(cfg, name)
        if not lo <= value <= hi:
            raise ConfigError(
                f"EnvConfig.{name} must be in [{lo:g}, {hi:g}], got {short_repr(value)}"
            )
    if cfg.control_period / cfg.substep > MAX_SUBSTEPS + 0.5:
        raise ConfigError(
            f"EnvConfig.substep ({cfg.substep} s) gives more than {MAX_SUBSTEPS} substeps per "
            f"control period ({cfg.control_period} s)"
        )


def _check_float(cfg: EnvConfig, name: str, *, nonnegative: bool = False) -> None:
    value = getattr(cfg, name)
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ConfigError(f"EnvConfig.{name} must be a number, got {short_repr(value)}")
    try:
        as_float = float(value)
    except OverflowError:  # an int beyond the float range
        as_float = math.inf
    if not math.isfinite(as_float) or (nonnegative and as_float < 0):
        raise ConfigError(f"EnvConfig.{name} must be finite{' and >= 0' if nonnegative else ''}, "
                          f"got {short_repr(value)}")
    object.__setattr__(cfg, name, as_float)


def _check_positive_float(cfg: EnvConfig, name: str) -> None:
    _check_float(cfg, name)
    if getattr(cfg, name) <= 0:
        raise ConfigError(f"EnvConfig.{name} must be > 0, got {getattr(cfg, name)!r}")


def _check_int(cfg: EnvConfig, name: str, *, minimum: int) -> None:
    value = getattr(cfg, name)
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ConfigError(f"EnvConfig.{name} must be an int, got {short_repr(value)}")
    if value < minimum:
        raise ConfigError(f"EnvConfig.{name} must be >= {minimum}, got {value}")
    object.__setattr__(cfg, name, int(value))


def _check_choice(cfg: EnvConfig, name: str, choices: tuple[str, ...]) -> None:
    value = getattr(cfg, name)
    if value not in choices:
        raise ConfigError(f"EnvConfig.{name} must be one of {choices}, got {short_repr(value)}")
