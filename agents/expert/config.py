"""``ExpertConfig``: the settings of the DSBP expert (typed, frozen, units in comments)."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

from dsbp_env._util.config_dict import checked_config_dict
from dsbp_env._util.fields import choice, flag, integer, real, validate_fields

STEERING_LAWS: tuple[str, ...] = ("pure_pursuit", "stanley")
PATH_PLANNERS: tuple[str, ...] = ("irrt", "rrt")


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
    path_planner: str = choice("irrt", PATH_PLANNERS)  # "irrt" or "rrt" (DSBP's path stage)
    # IRRT clearance of the footprint from obstacles/bounds [m]
    obstacle_margin: float = real(0.5, lo=0.0)
    vehicle_margin: float = real(0.6, lo=0.0)  # VT inflation of every car's footprint [m]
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

    def __post_init__(self) -> None:
        validate_fields(self)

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

