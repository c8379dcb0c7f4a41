"""``ExpertConfig``: the settings of the DSBP expert (typed, frozen, units in comments)."""

from __future__ import annotations

import warnings
from dataclasses import InitVar, asdict, dataclass, replace
from typing import Any

from dsbp_env._util.config_dict import checked_config_dict
from dsbp_env._util.fields import choice, flag, instance, integer, real, validate_fields
from dsbp_env.errors import ConfigError
from planners.dsbp import DSBPConfig
from planners.rrt import IRRTConfig
from planners.vt import VTConfig

STEERING_LAWS: tuple[str, ...] = ("pure_pursuit", "stanley")
PATH_PLANNERS: tuple[str, ...] = ("irrt", "rrt")
# Keys that only restate the planner config (deprecated: set ``planner`` instead).
DEPRECATED_KEYS: tuple[str, ...] = ("path_planner", "obstacle_margin", "vehicle_margin")


def default_planner() -> DSBPConfig:
    """The expert's planner: DSBP with a 0.5 m IRRT margin and a 0.6 m VT margin."""
    return DSBPConfig(path_options=IRRTConfig(margin=0.5), vt=VTConfig(margin=0.6))


@dataclass(frozen=True)
class ExpertConfig:
    """Planning, tracking and replanning settings of ``DSBPExpert``.

    ``from_dict`` rejects unknown keys. ``planner`` is the DSBP configuration the expert plans
    with; its margins are the safety margins that the tracker must stay within, read as
    ``obstacle_margin`` (``planner.path_options.margin``: the path planner's guaranteed
    clearance of every footprint from obstacles and bounds) and ``vehicle_margin``
    (``planner.vt.margin``: VT's inflation of every footprint, two cars keep
    ``2 * vehicle_margin`` apart in the plan); ``path_planner`` is ``planner.path_planner``.
    Passing ``path_planner``, ``obstacle_margin`` or ``vehicle_margin`` to the constructor or
    ``from_dict`` still works (it sets them in ``planner``) but is deprecated.

    With ``verify`` (default) every plan is first driven in a copy of the env's physics with
    footprints grown by ``verify_clearance``, and a replan is triggered when a car drifts from
    that verified prediction by ``replan_fraction * verify_clearance``; without it, when its
    error from the plan uses up ``replan_fraction`` of the planner margins.
    """

    # --- planning ---------------------------------------------------------------------------
    # deprecated keys, folded into ``planner`` (see DEPRECATED_KEYS)
    path_planner: InitVar[str | None] = None
    obstacle_margin: InitVar[float | None] = None  # [m]
    vehicle_margin: InitVar[float | None] = None  # [m]
    # iteration budget of every sub-planner (deterministic)
    plan_iterations: int = integer(4000, lo=1)
    # wall-clock cap of one DSBP call [s] (a safety net)
    plan_seconds: float = real(20.0, lo=0.0, lo_open=True)
    # DSBP calls (new seeds, adapted margins) before giving up
    plan_attempts: int = integer(6, lo=1)
    # --- lateral tracking -------------------------------------------------------------------
    steering: str = choice("pure_pursuit", STEERING_LAWS)  # "pure_pursuit" or "stanley"
    # pure-pursuit look-ahead per unit speed [s]
    lookahead_time: float = real(0.5, lo=0.0, lo_open=True)
    lookahead_min: float = real(3.0, lo=0.0, lo_open=True)  # shortest look-ahead [m]
    stanley_gain: float = real(1.5, lo=0.0, lo_open=True)  # Stanley cross-track gain [1/s]
    steer_preview: float = real(0.25, lo=0.0)  # feed-forward curvature preview (steer-rate lag) [s]
    # --- longitudinal tracking --------------------------------------------------------------
    progress_gain: float = real(1.0, lo=0.0)  # speed feedback on the arc-length lag s_ref - s [1/s]
    speed_preview: float = real(0.1, lo=0.0)  # the speed profile is read this far ahead [s]
    # lowest speed once the timing has ended and the goal is ahead [m/s]
    end_speed: float = real(5.0, lo=0.0)
    # --- verification -----------------------------------------------------------------------
    verify: bool = flag(True)  # drive each plan in a copy of the env's physics before using it
    # footprint growth of that check [m] (cars 2x apart)
    verify_clearance: float = real(0.25, lo=0.0)
    # the check drives on this long after the last timing ends [s]
    end_horizon: float = real(10.0, lo=0.0)
    # --- replanning -------------------------------------------------------------------------
    replan: bool = flag(True)  # replan when the tracking error threatens the margins
    # share of a margin the error may use before a replan
    replan_fraction: float = real(0.8, lo=0.0, lo_open=True)
    # heading error that triggers a replan [rad]
    max_heading_error: float = real(0.35, lo=0.0, lo_open=True)
    replan_cooldown: float = real(1.0, lo=0.0)  # least time between two replans [s]
    max_replans: int = integer(20, lo=0)  # replans per episode
    # --- drawing ----------------------------------------------------------------------------
    draw_trees: bool = flag(False)  # overlays() also returns the IRRT trees
    # default seed of the expert's generator (``reset(env, seed)`` overrides)
    seed: int = integer(0, lo=0)
    # --- planner ----------------------------------------------------------------------------
    # DSBP settings, margins included (iterations and seconds come from plan_*); a dict in
    # ``from_dict`` names only what differs from ``default_planner()``
    planner: DSBPConfig = instance(DSBPConfig, default_planner)

    def __post_init__(
        self, path_planner: str | None, obstacle_margin: float | None, vehicle_margin: float | None
    ) -> None:
        validate_fields(self)
        given = {
            k: v
            for k, v in zip(
                DEPRECATED_KEYS, (path_planner, obstacle_margin, vehicle_margin), strict=True
            )
            if v is not None
        }
        if given:
            warnings.warn(
                f"ExpertConfig({', '.join(given)}=...) is deprecated; set them in "
                "ExpertConfig.planner (a DSBPConfig)",
                DeprecationWarning,
                stacklevel=3,
            )
            object.__setattr__(self, "planner", _with_deprecated(self.planner, given))

    def to_dict(self) -> dict[str, Any]:
        """Plain-dict form (JSON friendly)."""
        return asdict(self)

    def replace(self, **changes: Any) -> ExpertConfig:
        """A copy with ``changes`` applied (unknown keys raise a ValueError)."""
        return ExpertConfig.from_dict({**asdict(self), **changes})

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ExpertConfig:
        """Build from a dict; an unknown key raises a ValueError naming it and the valid keys."""
        if not isinstance(data, dict):
            return cls(**checked_config_dict(cls, data))
        old = {k: data[k] for k in DEPRECATED_KEYS if k in data}
        rest = {k: v for k, v in data.items() if k not in DEPRECATED_KEYS}
        if isinstance(rest.get("planner"), dict):
            rest["planner"] = _planner_dict(rest["planner"])
        return cls(**checked_config_dict(cls, rest), **old)


def _planner_dict(changes: dict[str, Any]) -> dict[str, Any]:
    """:func:`default_planner` as a dict with ``changes`` applied (nested dicts key by key).

    A ``planner`` dict thus only names what differs from the expert's planner; ``path_planner``
    "rrt" implies ``path_options.k`` = 1 unless given.
    """
    merged = asdict(default_planner())
    for key, value in changes.items():
        base = merged.get(key)
        merged[key] = (
            {**base, **value} if isinstance(base, dict) and isinstance(value, dict) else value
        )
    options = changes.get("path_options")
    if (
        merged.get("path_planner") == "rrt"
        and isinstance(merged.get("path_options"), dict)
        and (not isinstance(options, dict) or "k" not in options)
    ):
        merged["path_options"]["k"] = 1
    return merged


def _with_deprecated(planner: DSBPConfig, given: dict[str, Any]) -> DSBPConfig:
    """``planner`` with the deprecated keys ``given`` applied (an error names the key)."""
    for key, value in given.items():
        try:
            planner = _SETTERS[key](planner, value)
        except (ConfigError, TypeError) as exc:
            raise type(exc)(f"ExpertConfig.{key}: {exc}") from None
    return planner


def _set_path_planner(planner: DSBPConfig, name: str) -> DSBPConfig:
    options = planner.path_options or IRRTConfig()
    k = 1 if name == "rrt" else IRRTConfig.k
    return replace(planner, path_planner=name, path_options=replace(options, k=k))


def _set_obstacle_margin(planner: DSBPConfig, margin: float) -> DSBPConfig:
    options = planner.path_options or IRRTConfig()
    return replace(planner, path_options=replace(options, margin=margin))


def _set_vehicle_margin(planner: DSBPConfig, margin: float) -> DSBPConfig:
    return replace(planner, vt=replace(planner.vt, margin=margin))


_SETTERS = {
    "path_planner": _set_path_planner,
    "obstacle_margin": _set_obstacle_margin,
    "vehicle_margin": _set_vehicle_margin,
}


def _planner_property(doc: str, get: Any) -> property:
    return property(get, doc=doc)


# The deprecated keys read from ``planner`` (set after the dataclass so that they stay InitVars).
ExpertConfig.path_planner = _planner_property(  # type: ignore[assignment]
    "The path planner (``planner.path_planner``): 'irrt' or 'rrt'.",
    lambda self: self.planner.path_planner,
)
ExpertConfig.obstacle_margin = _planner_property(  # type: ignore[assignment]
    "The path planner's clearance from obstacles/bounds [m] (``planner.path_options.margin``).",
    lambda self: (self.planner.path_options or IRRTConfig()).margin,
)
ExpertConfig.vehicle_margin = _planner_property(  # type: ignore[assignment]
    "VT's inflation of every car's footprint [m] (``planner.vt.margin``).",
    lambda self: self.planner.vt.margin,
)
