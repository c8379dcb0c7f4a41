"""``ExpertConfig``: the settings of the DSBP expert (typed, frozen, units in comments)."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

from dsbp_env.config_dict import checked_config_dict

STEERING_LAWS: tuple[str, ...] = ("pure_pursuit", "stanley")


@dataclass(frozen=True)
class ExpertConfig:
    """Planning, tracking and replanning settings of ``DSBPExpert``.

    ``from_dict`` rejects unknown keys. The planner margins are the safety margins that the
    tracker must stay within: ``obstacle_margin`` is IRRT's guaranteed clearance of every
    footprint from obstacles and bounds, ``vehicle_margin`` VT's inflation of every footprint
    (two cars keep ``2 * vehicle_margin`` apart in the plan). With ``verify`` (default) every
    plan is first driven in a copy of the env's physics with footprints grown by
    ``verify_clearance``, and a replan is triggered when a car drifts from that verified
    prediction by ``replan_fraction * verify_clearance``; without it, when its error from the
    plan uses up ``replan_fraction`` of the planner margins.
    """

    # --- planning ---------------------------------------------------------------------------
    path_planner: str = "irrt"  # "irrt" or "rrt" (DSBP's path stage)
    obstacle_margin: float = 0.5  # IRRT clearance of the footprint from obstacles/bounds [m]
    vehicle_margin: float = 0.6  # VT inflation of every car's footprint [m]
    plan_iterations: int = 4000  # iteration budget of every sub-planner (deterministic)
    plan_seconds: float = 20.0  # wall-clock cap of one DSBP call [s] (a safety net)
    plan_attempts: int = 6  # DSBP calls (new seeds, adapted margins) before giving up
    # --- lateral tracking -------------------------------------------------------------------
    steering: str = "pure_pursuit"  # "pure_pursuit" or "stanley"
    lookahead_time: float = 0.5  # pure-pursuit look-ahead per unit speed [s]
    lookahead_min: float = 3.0  # shortest look-ahead [m]
    stanley_gain: float = 1.5  # Stanley cross-track gain [1/s]
    steer_preview: float = 0.25  # feed-forward curvature preview (steer-rate lag) [s]
    # --- longitudinal tracking --------------------------------------------------------------
    progress_gain: float = 1.0  # speed feedback on the arc-length lag s_ref - s [1/s]
    speed_preview: float = 0.1  # the speed profile is read this far ahead [s]
    end_speed: float = 5.0  # lowest speed once the timing has ended and the goal is ahead [m/s]
    # --- verification -----------------------------------------------------------------------
    verify: bool = True  # drive each plan in a copy of the env's physics before using it
    verify_clearance: float = 0.25  # footprint growth of that check [m] (cars 2x apart)
    end_horizon: float = 10.0  # the check drives on this long after the last timing ends [s]
    # --- replanning -------------------------------------------------------------------------
    replan: bool = True  # replan when the tracking error threatens the margins
    replan_fraction: float = 0.8  # share of a margin the error may use before a replan
    max_heading_error: float = 0.35  # heading error that triggers a replan [rad]
    replan_cooldown: float = 1.0  # least time between two replans [s]
    max_replans: int = 20  # replans per episode
    # --- drawing ----------------------------------------------------------------------------
    draw_trees: bool = False  # overlays() also returns the IRRT trees
    seed: int = 0  # default seed of the expert's generator (``reset(env, seed)`` overrides)

    def __post_init__(self) -> None:
        if self.path_planner not in ("irrt", "rrt"):
            raise ValueError(
                f"ExpertConfig.path_planner must be 'irrt' or 'rrt', got {self.path_planner!r}"
            )
        if self.steering not in STEERING_LAWS:
            raise ValueError(
                f"ExpertConfig.steering must be one of {STEERING_LAWS}, got {self.steering!r}"
            )
        for name in ("obstacle_margin", "vehicle_margin", "verify_clearance", "end_horizon",
                     "steer_preview", "speed_preview", "progress_gain", "end_speed",
                     "replan_cooldown"):
            _check_number(name, getattr(self, name), allow_zero=True)
        for name in ("plan_seconds", "lookahead_time", "lookahead_min", "stanley_gain",
                     "replan_fraction", "max_heading_error"):
            _check_number(name, getattr(self, name), allow_zero=False)
        for name, minimum in (("plan_iterations", 1), ("plan_attempts", 1), ("max_replans", 0),
                              ("seed", 0)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
                raise ValueError(f"ExpertConfig.{name} must be an int >= {minimum}, got {value!r}")
        for name in ("verify", "replan", "draw_trees"):
            if not isinstance(getattr(self, name), bool):
                raise TypeError(f"ExpertConfig.{name} must be a bool, got {getattr(self, name)!r}")

    def to_dict(self) -> dict[str, Any]:
        """Plain-dict form (JSON friendly)."""
        return asdict(self)

    def replace(self, **changes: Any) -> ExpertConfig:
        """A copy with ``changes`` applied (unknown keys raise a ValueError)."""
        return ExpertConfig.from_dict({**asdict(self), **changes})

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ExpertConfig:
        """Build from a dict; an unknown key raises a ValueError naming it and the valid keys."""
        return cls(**checked_config_dict(cls, data))


def _check_number(name: str, value: Any, *, allow_zero: bool) -> None:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise TypeError(f"ExpertConfig.{name} must be a number, got {value!r}")
    if not math.isfinite(value) or value < 0 or (value == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"ExpertConfig.{name} must be finite and {bound}, got {value!r}")
