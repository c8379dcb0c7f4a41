"""Run one episode of a policy in an env and measure it (optionally recording a video)."""

from __future__ import annotations

import os
from collections.abc import Generator, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from agents.evaluation.metrics import EpisodeMetrics, EpisodeRecorder
from agents.policies.protocol import Policy, policy_overlays
from dsbp_env.episode import EpisodeHook, EpisodeStats
from dsbp_env.episode import episode_frames as env_episode_frames
from dsbp_env.episode import run_episode as dsbp_run_episode
from dsbp_env.render.video import write_video

Frames = Generator[np.ndarray, None, EpisodeMetrics]


class MetricsHook(EpisodeHook):
    """Feeds an :class:`EpisodeRecorder` from the episode loop (``dsbp_env.episode``)."""

    def __init__(self) -> None:
        self.recorder = EpisodeRecorder()

    def on_reset(self, env: Any, observations: Mapping[str, Any], infos: Mapping[str, Any]) -> None:
        """Remember the cars and their start poses."""
        self.recorder.start(env)

    def on_step(
        self,
        env: Any,
        actions: Mapping[str, Any],
        rewards: Mapping[str, float],
        terminations: Mapping[str, bool],
        truncations: Mapping[str, bool],
        infos: Mapping[str, Any],
    ) -> None:
        """Account for one step."""
        self.recorder.record_step(
            env, dict(rewards), dict(terminations), dict(truncations), dict(infos)
        )

    def metrics(
        self,
        env: Any,
        policy: Policy,
        stats: EpisodeStats,
        *,
        group: str,
        scenario_index: int,
        episode: int,
        label: str | None,
    ) -> EpisodeMetrics:
        """The episode's metrics, with the loop's timing and the policy's episode info."""
        rec = self.recorder
        rec.reset_seconds, rec.act_seconds = stats.reset_seconds, stats.act_seconds
        rec.decisions = stats.decisions
        extra_fn = getattr(policy, "episode_info", None)
        extra_stats = getattr(policy, "stats", None)  # e.g. the expert's replans
        extra = (
            dict(extra_fn())
            if callable(extra_fn)
            else dict(extra_stats)
            if isinstance(extra_stats, dict)
            else {}
        )
        name = label or str(getattr(policy, "name", type(policy).__name__))
        return rec.finish(
            env,
            group=group,
            scenario_index=scenario_index,
            policy=name,
            episode=episode,
            seed=stats.seed if stats.seed is not None else 0,
            wall_s=stats.wall_seconds,
            extra=_jsonable(extra),
        )


def episode_frames(
    env: Any,
    policy: Policy,
    seed: int,
    *,
    render: bool,
    group: str = "",
    scenario_index: int = 0,
    episode: int = 0,
    label: str | None = None,
) -> Frames:
    """Drive ``env`` with ``policy`` from ``env.reset(seed=seed)`` until no car is left.

    A generator: with ``render=True`` (the env must have ``render_mode="rgb_array"``) it yields
    the start frame and one frame per control step, the policy's overlays drawn; it RETURNS the
    ``EpisodeMetrics`` (``StopIteration.value``; see ``run_episode``). ``policy.reset(env,
    seed)`` is called right after the env reset with the same seed, so an episode is a pure
    function of (scenario, env config, policy, seed). ``label`` names the policy in the metrics
    (default: ``policy.name``). The policy's ``episode_info()`` (or its ``stats`` dict) after
    the episode goes to ``EpisodeMetrics.extra`` (JSON scalars only). The loop is
    :func:`dsbp_env.episode.iter_episode` with a :class:`MetricsHook`.
    """
    hook = MetricsHook()
    if render:
        stats = yield from env_episode_frames(
            env, policy, seed, hooks=[hook], draw=lambda e: _draw_overlays(e, policy)
        )
    else:
        stats = dsbp_run_episode(env, policy, seed, hooks=[hook])
    return hook.metrics(
        env, policy, stats, group=group, scenario_index=scenario_index, episode=episode, label=label
    )


def run_episode(env: Any, policy: Policy, seed: int, **kwargs: Any) -> EpisodeMetrics:
    """One measured episode without frames (arguments as ``episode_frames``)."""
    gen = episode_frames(env, policy, seed, render=False, **kwargs)
    while True:
        try:
            next(gen)
        except StopIteration as stop:
            return stop.value


def run_episode_video(
    env: Any, policy: Policy, seed: int, path: str | os.PathLike[str], **kwargs: Any
) -> EpisodeMetrics:
    """One measured episode streamed to an MP4/GIF at ``path`` (atomic; fps = 1 / period).

    ``env`` must have ``render_mode="rgb_array"``. The metrics equal ``run_episode``'s.
    """
    if getattr(env, "render_mode", None) != "rgb_array":
        raise ValueError("run_episode_video needs an env made with render_mode='rgb_array'")
    holder: dict[str, EpisodeMetrics] = {}

    def frames() -> Generator[np.ndarray, None, None]:
        holder["metrics"] = yield from episode_frames(env, policy, seed, render=True, **kwargs)

    write_video(frames(), Path(path), fps=1.0 / float(env.config.control_period))
    return holder["metrics"]


def _draw_overlays(env: Any, policy: Policy) -> None:
    overlays = policy_overlays(policy)
    if overlays:
        env.set_overlays(overlays)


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
