"""Physics core of the environment: batched worlds of cars, actuators, collisions and goals."""

from dsbp_env.core.batch import WRECK_POLICIES, BatchWorld, WorldTables
from dsbp_env.core.world import (
    BOUNDARY,
    COLLISION_NAMES,
    NO_COLLISION,
    OBSTACLE,
    VEHICLE,
    World,
)

__all__ = [
    "BOUNDARY",
    "COLLISION_NAMES",
    "NO_COLLISION",
    "OBSTACLE",
    "VEHICLE",
    "WRECK_POLICIES",
    "BatchWorld",
    "World",
    "WorldTables",
]
