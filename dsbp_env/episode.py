"""The one episode loop: drive a PettingZoo ``ParallelEnv`` with a policy, with hooks.

``run_episode(env, policy, seed, hooks=[...])`` resets ``env`` with ``seed``, resets the policy
with the same seed, and steps until no agent is left (or ``max_steps``), in the manner of
Stable-Baselines3's ``evaluate_policy`` (one loop, callbacks for the rest). ``policy`` is an
object with ``act(observations, env) -> actions`` and, optionally, ``reset(env, seed)``, or a
plain callable ``(observations, env) -> actions``; ``observations`` holds the live agents
``env.agents``. The loop times the policy (``EpisodeStats``); everything else is a hook:

- :class:`RecordFrames` renders the start and every step (videos);
- ``agents.rl.bc`` collects demonstrations, ``agents.evaluation`` measures the metrics, with
  their own :class:`EpisodeHook` subclasses.

A hook's ``on_actions`` may replace the actions before they are applied (DAgger's mixing).
:func:`iter_episode` is the same loop as a generator that yields after the reset and after
every step, and :func:`episode_frames` the one that yields the frames (to stream them into a
video writer); both return the ``EpisodeStats``.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Generator, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

Actions = Mapping[str, Any]


@dataclass
class EpisodeStats:
    """What the loop itself measured."""

    seed: int | None
    steps: int = 0  # env.step calls
    decisions: int = 0  # policy act calls
    reset_seconds: float = 0.0  # wall-clock time of the policy's reset [s]
    act_seconds: float = 0.0  # wall-clock time inside act [s]
    wall_seconds: float = 0.0  # the whole episode, env and hooks included [s]
    returns: dict[str, float] = field(default_factory=dict)  # summed reward per agent
    final_infos: dict[str, Any] = field(default_factory=dict)  # the last info of every agent


class EpisodeHook:
    """Called by the episode loop; every method does nothing by default."""

    def on_reset(self, env: Any, observations: Mapping[str, Any], infos: Mapping[str, Any]) -> None:
        """After ``env.reset`` and the policy's reset."""

    def before_act(self, env: Any, step: int) -> None:
        """Before the policy's ``act`` at control step ``step`` (0-based)."""

    def on_actions(self, env: Any, observations: Mapping[str, Any], actions: Actions) -> Actions:
        """The actions the env will apply (return ``actions`` to keep the policy's)."""
        del env, observations
        return actions

    def on_step(
        self,
        env: Any,
        actions: Actions,
        rewards: Mapping[str, float],
        terminations: Mapping[str, bool],
        truncations: Mapping[str, bool],
        infos: Mapping[str, Any],
    ) -> None:
        """After every ``env.step``."""

    def on_end(self, env: Any, stats: EpisodeStats) -> None:
        """When no agent is left or the step limit is reached."""


class RecordFrames(EpisodeHook):
    """Render the start and every step: ``frames`` holds them, or ``sink(frame)`` gets each.

    ``draw(env)``, if given, runs before each render (e.g. to set a policy's overlays). The env
    must have ``render_mode="rgb_array"``.
    """

    def __init__(
        self,
        sink: Callable[[NDArray[np.uint8]], None] | None = None,
        draw: Callable[[Any], None] | None = None,
    ) -> None:
        self.frames: list[NDArray[np.uint8]] = []
        self._sink = sink if sink is not None else self.frames.append
        self._draw = draw

    def _record(self, env: Any) -> None:
        if self._draw is not None:
            self._draw(env)
        frame = env.render()
        if frame is None:
            raise ValueError(
                "env.render() returned None; create the env with render_mode='rgb_array'"
            )
        self._sink(np.asarray(frame))

    def on_reset(self, env: Any, observations: Mapping[str, Any], infos: Mapping[str, Any]) -> None:
        """Record the start frame."""
        self._record(env)

    def on_step(
        self,
        env: Any,
        actions: Actions,
        rewards: Mapping[str, float],
        terminations: Mapping[str, bool],
        truncations: Mapping[str, bool],
        infos: Mapping[str, Any],
    ) -> None:
        """Record the frame after the step."""
        self._record(env)


def _act_function(policy: Any) -> Callable[[Mapping[str, Any], Any], Actions]:
    act = getattr(policy, "act", None)
    if callable(act):
        return act
    if callable(policy):
        return policy
    raise TypeError(
        f"policy must have act(observations, env) or be callable, got {type(policy).__name__}"
    )


def check_max_steps(max_steps: int | None) -> None:
    """A ValueError unless ``max_steps`` is None or an int >= 0."""
    if max_steps is not None and (
        isinstance(max_steps, bool) or not isinstance(max_steps, int) or max_steps < 0
    ):
        raise ValueError(f"max_steps must be None or an int >= 0, got {max_steps!r}")


def iter_episode(
    env: Any,
    policy: Any,
    seed: int | None = None,
    *,
    hooks: Iterable[EpisodeHook] = (),
    max_steps: int | None = None,
) -> Generator[int, None, EpisodeStats]:
    """The episode loop as a generator: yields 0 after the reset and the step count after
    every step; returns the :class:`EpisodeStats` (``StopIteration.value``)."""
    check_max_steps(max_steps)
    act, hooks = _act_function(policy), tuple(hooks)
    stats = EpisodeStats(seed)
    t_start = time.perf_counter()
    observations, infos = env.reset(seed=seed)
    reset = getattr(policy, "reset", None)
    if callable(reset) and reset is not act:
        t0 = time.perf_counter()
        reset(env, seed)
        stats.reset_seconds = time.perf_counter() - t0
    stats.returns = dict.fromkeys(env.possible_agents, 0.0)
    stats.final_infos = dict(infos)
    for hook in hooks:
        hook.on_reset(env, observations, infos)
    yield 0
    limit = max_steps if max_steps is not None else int(env.config.max_steps) + 1
    while env.agents and stats.steps < limit:
        live = {a: observations[a] for a in env.agents}
        for hook in hooks:
            hook.before_act(env, stats.steps)
        t0 = time.perf_counter()
        actions = act(live, env)
        stats.act_seconds += time.perf_counter() - t0
        stats.decisions += 1
        for hook in hooks:
            actions = hook.on_actions(env, live, actions)
        observations, rewards, terminations, truncations, infos = env.step(actions)
        stats.steps += 1
        for agent, r in rewards.items():
            stats.returns[agent] = stats.returns.get(agent, 0.0) + float(r)
        stats.final_infos.update(infos)
        for hook in hooks:
            hook.on_step(env, actions, rewards, terminations, truncations, infos)
        yield stats.steps
    stats.wall_seconds = time.perf_counter() - t_start
    for hook in hooks:
        hook.on_end(env, stats)
    return stats


def run_episode(
    env: Any,
    policy: Any,
    seed: int | None = None,
    *,
    hooks: Iterable[EpisodeHook] = (),
    max_steps: int | None = None,
) -> EpisodeStats:
    """Drive one episode (see the module docstring); returns its :class:`EpisodeStats`.

    ``max_steps`` (default: ``env.config.max_steps``, where the env truncates every car) stops
    the loop early.
    """
    loop = iter_episode(env, policy, seed, hooks=hooks, max_steps=max_steps)
    while True:
        try:
            next(loop)
        except StopIteration as stop:
            return stop.value


def episode_frames(
    env: Any,
    policy: Any,
    seed: int | None = None,
    *,
    hooks: Iterable[EpisodeHook] = (),
    max_steps: int | None = None,
    draw: Callable[[Any], None] | None = None,
) -> Generator[NDArray[np.uint8], None, EpisodeStats]:
    """The episode loop yielding the start frame and one frame per step (``RecordFrames``,
    after the other hooks); returns the :class:`EpisodeStats` (``StopIteration.value``)."""
    pending: list[NDArray[np.uint8]] = []
    recorder = RecordFrames(pending.append, draw)
    loop = iter_episode(env, policy, seed, hooks=(*hooks, recorder), max_steps=max_steps)
    while True:
        try:
            next(loop)
        except StopIteration as stop:
            return stop.value
        yield from pending
        pending.clear()
