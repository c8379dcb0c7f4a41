"""Exact 2-D geometry for the environment: car footprints, collisions and lidar.

The functions are thin wrappers (input checks, then one compiled call) over the numba kernels
the batched core runs (``kernels``, ``polygon_kernels``), in float64. Contact counts as
collision everywhere (obstacles, other cars and the bounds are closed sets).
"""

from __future__ import annotations

from dsbp_env.geometry.collision import ObstacleSet, rect_pairs_overlap
from dsbp_env.geometry.footprint import footprint_corners
from dsbp_env.geometry.lidar import beam_angles, lidar_endpoints, lidar_scan
from dsbp_env.geometry.segments import points_in_polygon, segments_intersect

__all__ = [
    "ObstacleSet",
    "beam_angles",
    "footprint_corners",
    "lidar_endpoints",
    "lidar_scan",
    "points_in_polygon",
    "rect_pairs_overlap",
    "segments_intersect",
]
