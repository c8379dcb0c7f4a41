"""Physics core of the environment: batched cars, actuators, collisions and goals."""

from dsbp_env.core.world import (
    BOUNDARY,
    COLLISION_NAMES,
    NO_COLLISION,
    OBSTACLE,
    VEHICLE,
    WRECK_POLICIES,
    World,
)

__all__ = [
    "BOUNDARY",
    "COLLISION_NAMES",
    "NO_COLLISION",
    "OBSTACLE",
    "VEHICLE",
    "WRECK_POLICIES",
    "World",
]
