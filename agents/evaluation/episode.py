"""Run one episode of a policy in an env and measure it (optionally recording a video)."""

from __future__ import annotations

import os
import time
from collections.abc import Generator
from pathlib import Path
from typing import Any

import numpy as np

from agents.evaluation.metrics import EpisodeMetrics, EpisodeRecorder
from agents.policies.protocol import Policy, policy_overlays

Frames = Generator[np.ndarray, None, EpisodeMetrics]


def episode_frames(env: Any, policy: Policy, seed: int, *, render: bool, group: str = "",
                   scenario_index: int = 0, episode: int = 0, label: str | None = None
                   ) -> Frames:
    """Drive ``env`` with ``policy`` from ``env.reset(seed=seed)`` until no car is left.

    A generator: with ``render=True`` (the env must have ``render_mode="rgb_array"``) it yields
    the start frame and one frame per control step, the policy's overlays drawn; it RETURNS the
    ``EpisodeMetrics`` (``StopIteration.value``; see ``run_episode``). ``policy.reset(env,
    seed)`` is called right after the env reset with the same seed, so an episode is a pure
    function of (scenario, env config, policy, seed). ``label`` names the policy in the metrics
    (default: ``policy.name``). The policy's ``episode_info()`` (or its ``stats`` dict) after
    the episode goes to ``EpisodeMetrics.extra`` (JSON scalars only).
    """
    t_episode = time.perf_counter()
    recorder = EpisodeRecorder()
    observations, _infos = env.reset(seed=seed)
    t0 = time.perf_counter()
    policy.reset(env, seed=seed)
    recorder.reset_seconds = time.perf_counter() - t0
    recorder.start(env)
    if render:
        yield _frame(env, policy)
    limit = int(env.config.max_steps) + 1  # the env truncates at max_steps; this is a guard
    while env.agents and recorder.steps < limit:
        t0 = time.perf_counter()
        actions = policy.act(observations, env)
        recorder.act_seconds += time.perf_counter() - t0
        recorder.decisions += 1
        observations, rewards, terminations, truncations, infos = env.step(actions)
        recorder.record_step(env, rewards, terminations, truncations, infos)
        if render:
            yield _frame(env, policy)
    extra_fn = getattr(policy, "episode_info", None)
    stats = getattr(policy, "stats", None)  # e.g. the expert's replans and planning time
    extra = dict(extra_fn()) if callable(extra_fn) else dict(stats) if isinstance(
        stats, dict) else {}
    return recorder.finish(env, group=group, scenario_index=scenario_index,
                           policy=label or str(getattr(policy, "name", type(policy).__name__)),
                           episode=episode, seed=seed, wall_s=time.perf_counter() - t_episode,
                           extra=_jsonable(extra))


def run_episode(env: Any, policy: Policy, seed: int, **kwargs: Any) -> EpisodeMetrics:
    """One measured episode without frames (arguments as ``episode_frames``)."""
    gen = episode_frames(env, policy, seed, render=False, **kwargs)
    while True:
        try:
            next(gen)
        except StopIteration as stop:
            return stop.value


def run_episode_video(env: Any, policy: Policy, seed: int, path: str | os.PathLike[str],
                      **kwargs: Any) -> EpisodeMetrics:
    """One measured episode streamed to an MP4/GIF at ``path`` (atomic; fps = 1 / period).

    ``env`` must have ``render_mode="rgb_array"``. The metrics equal ``run_episode``'s.
    """
    from dsbp_env.render.video import write_video

    if getattr(env, "render_mode", None) != "rgb_array":
        raise ValueError("run_episode_video needs an env made with render_mode='rgb_array'")
    holder: dict[str, EpisodeMetrics] = {}

    def frames() -> Generator[np.ndarray, None, None]:
        holder["metrics"] = yield from episode_frames(env, policy, seed, render=True, **kwargs)

    write_video(frames(), Path(path), fps=1.0 / float(env.config.control_period))
    return holder["metrics"]


def _frame(env: Any, policy: Policy) -> np.ndarray:
    overlays = policy_overlays(policy)
    if overlays:
        env.set_overlays(overlays)
    frame = env.render()
    if frame is None:
        raise ValueError("env.render() returned None; make the env with render_mode='rgb_array'")
    return np.asarray(frame)


def _jsonable(d: dict[str, Any]) -> dict[str, Any]:
    """Keep only the JSON-friendly scalar entries of a policy's episode info."""
    out: dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, np.generic):
            v = v.item()
        if isinstance(v, bool | int | str) or v is None:
            out[str(k)] = v
        elif isinstance(v, float) and np.isfinite(v):
            out[str(k)] = v
    return out
