"""Renderer throughput: rgb_array frames/s at 600x600 with trails and lidar rays.

Run: ``python benchmarks/render_throughput.py [--seconds 2] [--beams 32] [--trail 151]``.

For 2, 4 and 8 cars (procedural scenarios with 10 obstacles) it times ``Renderer.draw`` in
steady state: every car has a trail of ``--trail`` points (default 151, the trail after 150
control steps: 15 s of driving at 10 m/s, 1 m apart on an arc across the map) and ``--beams``
lidar rays, cars moving every frame; it prints frames/s, then the same with an RRT-like tree
overlay of 400 edges of about 3 m.
Single process, one thread (pinned to one core when the OS allows it).
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

import numpy as np

from dsbp_env._util.machine_info import machine_summary
from dsbp_env.render import Renderer, TreeOverlay
from dsbp_env.scenarios.procedural import procedural_scenario

STEADY_TRAIL = 151  # trail points after 150 control steps (the default of --trail)


def steady_trail(pose: np.ndarray, points: int, spacing: float = 1.0) -> np.ndarray:
    """A trail of ``points`` positions ``spacing`` m apart ending at ``pose``: an arc of radius
    40 m behind the car (what 0.1 s control steps at 10 m/s leave)."""
    phi = spacing * np.arange(points)[::-1] / 40.0  # arc angle behind the car [rad]
    back = pose[2] + np.pi
    centre = pose[:2] + 40.0 * np.array([np.cos(back + np.pi / 2), np.sin(back + np.pi / 2)])
    ang = back - np.pi / 2 + phi
    return centre + 40.0 * np.stack([np.cos(ang), np.sin(ang)], axis=1)


def bench(n_cars: int, beams: int, trail: int, seconds: float, tree: bool) -> float:
    """Frames per second of ``Renderer.draw`` for one configuration."""
    scenario = procedural_scenario(n_cars, 10, seed=0)
    renderer = Renderer(scenario, 600, 600)
    rng = np.random.default_rng(0)
    start = np.array([v.start for v in scenario.vehicles])
    angles = np.linspace(0.0, 2.0 * np.pi, beams, endpoint=False)
    overlays = []
    if tree:  # an RRT-like tree: each node 3 m from a random earlier node
        pts = np.zeros((401, 2))
        pts[0] = (50.0, 50.0)
        for i in range(1, 401):
            step = rng.normal(size=2)
            pts[i] = np.clip(pts[rng.integers(i)] + 3.0 * step / np.linalg.norm(step), 0, 100)
        parents = [int(np.argmin(np.linalg.norm(pts[:i] - pts[i], axis=1))) for i in range(1, 401)]
        overlays = [TreeOverlay(np.stack([pts[1:], pts[parents]], axis=1), vehicle=0)]
    frames, t0 = 0, time.perf_counter()
    while True:
        t = 0.1 * frames
        poses = start + np.array(
            [np.cos(start[:, 2]), np.sin(start[:, 2]), 0 * start[:, 2]]
        ).T * min(t, 30.0)
        trails = [steady_trail(poses[k], trail) for k in range(n_cars)]
        ranges = rng.uniform(5.0, 50.0, (n_cars, beams))
        ang = poses[:, 2:3] + angles
        ends = poses[:, None, :2] + ranges[..., None] * np.stack([np.cos(ang), np.sin(ang)], -1)
        frame = renderer.draw(
            poses, trails=trails, lidar_endpoints=ends, overlays=overlays, caption=f"t = {t:.1f} s"
        )
        assert frame.shape == (600, 600, 3)
        frames += 1
        if time.perf_counter() - t0 >= seconds:
            break
    renderer.close()
    return frames / (time.perf_counter() - t0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=2.0, help="time per configuration")
    parser.add_argument("--beams", type=int, default=32, help="lidar rays per car")
    parser.add_argument(
        "--trail",
        type=int,
        default=STEADY_TRAIL,
        help="trail points per car (default 151: after 150 control steps)",
    )
    args = parser.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    import pygame

    print(f"machine: {machine_summary({'pygame': pygame.version.ver})}")
    print(
        f"Renderer.draw -> 600x600 rgb_array, {args.beams} rays and {args.trail}-point "
        "trails per car, 10 obstacles"
    )
    print(f"{'cars':>5} {'frames/s':>10} {'+ 400-edge tree':>16}")
    for n in (2, 4, 8):
        plain = bench(n, args.beams, args.trail, args.seconds, tree=False)
        with_tree = bench(n, args.beams, args.trail, args.seconds, tree=True)
        print(f"{n:>5} {plain:>10.0f} {with_tree:>16.0f}")
    print("target: >= 200 frames/s")


if __name__ == "__main__":
    main()
