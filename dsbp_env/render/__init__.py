"""Rendering: an offscreen pygame renderer, overlays and MP4/GIF writing (pygame, imageio are
imported lazily, on first draw / first write)."""

from dsbp_env.render.colors import PALETTE, vehicle_color
from dsbp_env.render.overlays import Overlay, PathOverlay, TreeOverlay
from dsbp_env.render.renderer import Renderer, car_corners
from dsbp_env.render.video import record_episode, write_video

__all__ = [
    "PALETTE",
    "Overlay",
    "PathOverlay",
    "Renderer",
    "TreeOverlay",
    "car_corners",
    "record_episode",
    "vehicle_color",
    "write_video",
]
