"""Behaviour cloning: teacher demonstrations in the env, then a short supervised loop in torch.

1. ``collect_demonstrations(teacher, ...)`` drives the training env (procedural scenarios,
   normalized actions) with any ``agents.policies.Policy`` (the DSBP expert, or the naive
   policy for tests) and records every live car's ``(observation, action)`` and its
   discounted return.
2. ``fit_actor_critic`` fits PPO's ``ActorCriticPolicy``: it maximises the log-likelihood of
   the teacher's actions under the Gaussian policy, and regresses the value head on the
   teacher's discounted returns (so that PPO initialised from BC starts with a sensible
   critic). The fitted log std is floored at ``min_log_std`` so that PPO fine-tuning still
   explores. ``fit_sac_actor`` fits SAC's squashed-Gaussian actor by MSE between its mean
   action and the teacher's.
3. Optionally DAgger (``dagger_rounds``): the cloned policy drives (the teacher's action is
   executed only with probability ``beta^(round+1)``), the teacher labels every visited state,
   and the network is refitted on all the data so far. This counters the compounding error of
   plain BC (the learner leaves the teacher's state distribution and has no labels there).

Why not the ``imitation`` library: its releases pin gymnasium 0.29 and stable-baselines3
2.2, which conflict with this project's gymnasium 1.x / stable-baselines3 2.9; the loop
needed here is twenty lines of torch.
"""

from __future__ import annotations

import os
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.sac.policies import SACPolicy
from tqdm import tqdm

from agents.figures.learning_curves import plot_bc_loss
from agents.policies.actions import agent_indices, normalized_to_env
from agents.policies.protocol import Actions, BasePolicy, Observations, Policy, live_agents
from agents.policies.registry import make_policy
from agents.rl.artifacts import config_path, model_stem, save_model_atomic, write_json_atomic
from agents.rl.builders import TrainResult, build_model, make_training_env, run_summary
from agents.rl.config import TrainConfig
from dsbp_env.envs.parallel import DSBPParallelEnv, parallel_env
from dsbp_env.envs.scenario_source import ScenarioLike
from dsbp_env.episode import EpisodeHook, run_episode


@dataclass(frozen=True)
class Demonstrations:
    """Teacher samples: one row per live car per step."""

    observations: NDArray[np.float32]  # (N, D)
    actions: NDArray[np.float32]  # (N, 2) normalized [-1, 1]
    returns: NDArray[np.float32]  # (N,) discounted return from this step on (scaled reward)
    episode: NDArray[np.int64]  # (N,) index of the demonstration episode
    n_episodes: int
    car_success_rate: float  # fraction of car episodes that reached the goal
    teacher_errors: int = 0  # DAgger episodes dropped because the teacher raised

    def __len__(self) -> int:
        return int(self.actions.shape[0])

    def split(self, fraction: float) -> tuple[Demonstrations, Demonstrations]:
        """(train, held-out) by episode: the last ``fraction`` of the episodes are held out."""
        cut = self.n_episodes - max(1, round(fraction * self.n_episodes))
        if cut < 1:
            raise ValueError(
                f"need at least 2 demonstration episodes to hold some out, got {self.n_episodes}"
            )
        train, held = self.episode < cut, self.episode >= cut
        return self._subset(train, cut), self._subset(held, self.n_episodes - cut)

    def merged(self, other: Demonstrations) -> Demonstrations:
        """Both datasets in one (``other``'s episodes renumbered after this one's)."""
        n = self.n_episodes + other.n_episodes
        rate = (
            self.car_success_rate * self.n_episodes + other.car_success_rate * other.n_episodes
        ) / n
        return Demonstrations(
            np.concatenate((self.observations, other.observations)),
            np.concatenate((self.actions, other.actions)),
            np.concatenate((self.returns, other.returns)),
            np.concatenate((self.episode, other.episode + self.n_episodes)),
            n,
            rate,
        )

    def _subset(self, mask: NDArray[np.bool_], n_episodes: int) -> Demonstrations:
        return Demonstrations(
            self.observations[mask],
            self.actions[mask],
            self.returns[mask],
            self.episode[mask],
            n_episodes,
            self.car_success_rate,
        )


class _Demonstrator(EpisodeHook):
    """Records each car's observations, the teacher's actions and rewards during an episode.

    With a ``learner`` (DAgger), each car executes the teacher's action with probability
    ``beta`` and the learner's otherwise; the recorded action is always the teacher's.
    """

    def __init__(
        self, learner: Policy | None, beta: float, mix: np.random.Generator, reward_scale: float
    ) -> None:
        self.learner, self.beta, self.mix, self.reward_scale = learner, beta, mix, reward_scale
        self.per_car: dict[str, tuple[list[np.ndarray], list[np.ndarray], list[float]]] = {}
        self.car_episodes = self.successes = 0
        self.seed = 0  # the episode's seed (the learner is reset with it)

    def on_reset(self, env: Any, observations: Any, infos: Any) -> None:
        """Start the episode's records (and reset the learner with the episode's seed)."""
        self.per_car = {a: ([], [], []) for a in env.agents}
        if self.learner is not None:
            self.learner.reset(env, self.seed)

    def on_actions(self, env: Any, observations: Any, actions: Actions) -> Actions:
        """Record the teacher's actions; mix in the learner's (DAgger)."""
        for a, o in observations.items():
            self.per_car[a][0].append(np.asarray(o, dtype=np.float32))
            self.per_car[a][1].append(np.clip(np.asarray(actions[a], dtype=np.float32), -1, 1))
        if self.learner is None:
            return actions
        own = self.learner.act(observations, env)
        use_teacher = self.mix.random(len(observations)) < self.beta
        return {
            a: actions[a] if t else own[a]
            for a, t in zip(observations, use_teacher.tolist(), strict=True)
        }

    def on_step(
        self, env: Any, actions: Any, rewards: Any, terminations: Any, truncations: Any, infos: Any
    ) -> None:
        """Record the rewards and count the cars that finished."""
        for a, r in rewards.items():
            self.per_car[a][2].append(float(r) * self.reward_scale)
            if terminations[a] or truncations[a]:
                self.car_episodes += 1
                self.successes += int(bool(infos[a]["goal_reached"]))


class _Rows:
    """The demonstration rows of every episode so far."""

    def __init__(self, gamma: float) -> None:
        self.gamma = gamma
        self.obs: list[np.ndarray] = []
        self.act: list[np.ndarray] = []
        self.ret: list[np.ndarray] = []
        self.ep: list[np.ndarray] = []

    def add(
        self,
        per_car: dict[str, tuple[list[np.ndarray], list[np.ndarray], list[float]]],
        episode: int,
    ) -> None:
        for o_list, a_list, r_list in per_car.values():
            if not o_list:
                continue
            self.obs.append(np.stack(o_list))
            self.act.append(np.stack(a_list))
            self.ret.append(discounted_returns(np.asarray(r_list), self.gamma))
            self.ep.append(np.full(len(o_list), episode, dtype=np.int64))


def _check_collection(n_episodes: Any, beta: float) -> None:
    if isinstance(n_episodes, bool) or not isinstance(n_episodes, int) or n_episodes < 1:
        raise ValueError(f"n_episodes must be an int >= 1, got {n_episodes!r}")
    if not 0.0 <= beta <= 1.0:
        raise ValueError(f"beta must be in [0, 1], got {beta!r}")


def collect_demonstrations(
    teacher: Policy,
    n_episodes: int,
    *,
    scenario: ScenarioLike = "procedural",
    env_config: dict[str, Any] | None = None,
    seed: int = 0,
    gamma: float = 0.99,
    reward_scale: float = 1.0,
    progress_bar: bool = False,
    learner: Policy | None = None,
    beta: float = 1.0,
) -> Demonstrations:
    """Drive ``n_episodes`` episodes (seeds ``seed, seed + 1, ...``), labelled by ``teacher``.

    Without ``learner`` the teacher drives. With one (DAgger), each car executes the teacher's
    action with probability ``beta`` and the learner's otherwise (one Generator seeded with
    ``seed``); the recorded action is always the teacher's. The loop is
    :func:`dsbp_env.episode.run_episode`; an episode in which the teacher fails on a state the
    learner led it to is dropped (with a warning).
    """
    _check_collection(n_episodes, beta)
    env = parallel_env(scenario, **{**(env_config or {}), "action_type": "normalized"})
    demo = _Demonstrator(learner, beta, np.random.default_rng(seed), reward_scale)
    rows, teacher_errors = _Rows(gamma), 0
    for e in tqdm(
        range(n_episodes), desc="demonstrations", unit="episode", disable=not progress_bar
    ):
        demo.seed = seed + e
        try:
            run_episode(env, teacher, seed + e, hooks=[demo])
        except Exception as exc:
            if learner is None:
                raise
            warnings.warn(
                f"teacher {getattr(teacher, 'name', teacher)!r} failed in DAgger "
                f"episode seed {seed + e}: {exc!r}; episode dropped",
                RuntimeWarning,
                stacklevel=2,
            )
            teacher_errors += 1
            continue
        rows.add(demo.per_car, e)
    env.close()
    if not rows.obs:
        raise ValueError(
            f"no demonstrations collected: the teacher failed in all {n_episodes} episodes"
        )
    return Demonstrations(
        np.concatenate(rows.obs),
        np.concatenate(rows.act),
        np.concatenate(rows.ret).astype(np.float32),
        np.concatenate(rows.ep),
        n_episodes,
        demo.successes / max(demo.car_episodes, 1),
        teacher_errors,
    )


def discounted_returns(rewards: NDArray[np.float64], gamma: float) -> NDArray[np.float64]:
    """``G_t = sum_k gamma^k r_{t+k}`` of one episode (vectorized via a reversed cumsum)."""
    r = np.asarray(rewards, dtype=np.float64)
    if r.size == 0:
        return r
    powers = gamma ** np.arange(r.size)
    return np.cumsum((r * powers)[::-1])[::-1] / powers


def imitation_loss(policy: ActorCriticPolicy | SACPolicy, demos: Demonstrations) -> float:
    """Negative log-likelihood per sample (PPO) or action MSE (SAC) on ``demos``."""
    obs = torch.as_tensor(demos.observations)
    act = torch.as_tensor(demos.actions)
    with torch.no_grad():
        if isinstance(policy, ActorCriticPolicy):
            _, logp, _ = policy.evaluate_actions(obs, act)
            return float(-logp.mean())
        return float(((policy.actor(obs, deterministic=True) - act) ** 2).mean())


def policy_actions(
    policy: ActorCriticPolicy | SACPolicy, observations: NDArray[np.float32]
) -> NDArray[np.float32]:
    """The policy's deterministic (mean) normalized actions for ``observations`` (N, D)."""
    obs = torch.as_tensor(observations)
    with torch.no_grad():
        if isinstance(policy, ActorCriticPolicy):
            out = policy.get_distribution(obs).distribution.mean
            return out.clamp(-1.0, 1.0).numpy()
        return policy.actor(obs, deterministic=True).numpy()


def _minibatch_epochs(
    opt: torch.optim.Optimizer,
    batch_loss: Callable[[torch.Tensor], tuple[torch.Tensor, torch.Tensor]],
    n: int,
    epochs: int,
    batch_size: int,
    gen: torch.Generator,
) -> list[float]:
    """Shuffled minibatch descent on ``batch_loss(indices) -> (loss, reported)``.

    Each epoch draws one permutation of ``range(n)`` from ``gen``; returns per epoch the
    sample-weighted mean of the reported quantity.
    """
    history = []
    for _ in range(epochs):
        perm = torch.randperm(n, generator=gen)
        total = 0.0
        for start in range(0, n, batch_size):
            b = perm[start : start + batch_size]
            loss, reported = batch_loss(b)
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += float(reported.detach()) * len(b)
        history.append(total / n)
    return history


def fit_actor_critic(
    policy: ActorCriticPolicy,
    demos: Demonstrations,
    *,
    epochs: int = 30,
    batch_size: int = 256,
    learning_rate: float = 1e-3,
    value_coef: float = 0.5,
    min_log_std: float = -1.5,
    seed: int = 0,
) -> list[float]:
    """Max log-likelihood of the teacher actions (+ value regression); per-epoch mean NLL."""
    gen = torch.Generator().manual_seed(seed)
    obs = torch.as_tensor(demos.observations)
    act = torch.as_tensor(demos.actions)
    ret = torch.as_tensor(demos.returns)
    opt = torch.optim.Adam(policy.parameters(), lr=learning_rate)
    policy.set_training_mode(True)

    def batch_loss(b: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        values, logp, _ = policy.evaluate_actions(obs[b], act[b])
        nll = -logp.mean()
        return nll + value_coef * torch.mean((values.flatten() - ret[b]) ** 2), nll

    history = _minibatch_epochs(opt, batch_loss, len(demos), epochs, batch_size, gen)
    with torch.no_grad():
        policy.log_std.clamp_(min=min_log_std)
    policy.set_training_mode(False)
    return history


def fit_sac_actor(
    policy: SACPolicy,
    demos: Demonstrations,
    *,
    epochs: int = 30,
    batch_size: int = 256,
    learning_rate: float = 1e-3,
    seed: int = 0,
) -> list[float]:
    """MSE between SAC's deterministic (tanh-squashed mean) action and the teacher's."""
    gen = torch.Generator().manual_seed(seed)
    obs = torch.as_tensor(demos.observations)
    act = torch.as_tensor(np.clip(demos.actions, -0.999, 0.999))
    opt = torch.optim.Adam(policy.actor.parameters(), lr=learning_rate)
    policy.set_training_mode(True)

    def batch_loss(b: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        loss = torch.mean((policy.actor(obs[b], deterministic=True) - act[b]) ** 2)
        return loss, loss

    history = _minibatch_epochs(opt, batch_loss, len(demos), epochs, batch_size, gen)
    policy.set_training_mode(False)
    return history


class NetworkPolicy(BasePolicy):
    """An in-memory SB3 policy network as a ``Policy`` (deterministic, normalized actions)."""

    name = "learner"

    def __init__(self, network: ActorCriticPolicy | SACPolicy) -> None:
        self.network = network

    def act(self, observations: Observations, env: DSBPParallelEnv) -> Actions:
        """The network's mean actions for the live cars."""
        agents = live_agents(observations, env)
        if not agents:
            return {}
        u = policy_actions(self.network, np.stack([observations[a] for a in agents]))
        return dict(zip(agents, normalized_to_env(env, agent_indices(env, agents), u), strict=True))


def action_correlation(policy: ActorCriticPolicy | SACPolicy, demos: Demonstrations) -> list[float]:
    """Pearson correlation of the policy's and the teacher's steer and speed actions."""
    pred = policy_actions(policy, demos.observations)
    out = []
    for k in range(2):
        a, b = pred[:, k], demos.actions[:, k]
        ok = a.std() > 0 and b.std() > 0
        out.append(round(float(np.corrcoef(a, b)[0, 1]), 4) if ok else float("nan"))
    return out


def _fit(
    config: TrainConfig,
    policy: ActorCriticPolicy | SACPolicy,
    demos: Demonstrations,
    epochs: int,
    seed: int,
) -> list[float]:
    """Fit the ``config.bc.into`` network to ``demos``; the loss per epoch."""
    if config.bc.into == "ppo":
        return fit_actor_critic(
            policy,
            demos,
            epochs=epochs,
            batch_size=config.bc.batch_size,
            min_log_std=config.bc.min_log_std,
            seed=seed,
        )
    return fit_sac_actor(policy, demos, epochs=epochs, batch_size=config.bc.batch_size, seed=seed)


def _dagger_rounds(
    config: TrainConfig,
    teacher: Policy,
    model: Any,
    demos: Demonstrations,
    held: Demonstrations,
    progress_bar: bool,
) -> tuple[list[float], list[dict[str, Any]]]:
    """``config.bc.dagger_rounds`` rounds: the clone drives, the teacher labels, refit on all."""
    losses: list[float] = []
    rounds = []
    for k in range(config.bc.dagger_rounds):
        beta = config.bc.dagger_beta ** (k + 1)
        extra = collect_demonstrations(
            teacher,
            config.bc.dagger_episodes,
            env_config=config.env_config,
            seed=config.seed + 100_000 * (k + 1),
            gamma=config.gamma,
            reward_scale=config.reward_scale,
            progress_bar=progress_bar,
            learner=NetworkPolicy(model.policy),
            beta=beta,
        )
        demos = demos.merged(extra)
        losses += _fit(
            config, model.policy, demos, max(1, config.bc.epochs // 2), config.seed + k + 1
        )
        rounds.append(
            {
                "round": k + 1,
                "beta": round(beta, 4),
                "samples": len(extra),
                "teacher_errors": extra.teacher_errors,
                "car_success_rate_while_collecting": round(extra.car_success_rate, 4),
                "heldout_loss": round(imitation_loss(model.policy, held), 5),
            }
        )
    return losses, rounds


def train_bc(
    config: TrainConfig,
    out: str | os.PathLike[str],
    *,
    progress_bar: bool = True,
    write_figure: bool = True,
    teacher: Policy | None = None,
) -> TrainResult:
    """``dsbp train --algo bc``: demonstrations, fit, then the model files (like ``train``)."""
    stem = model_stem(out)
    stem.parent.mkdir(parents=True, exist_ok=True)
    if teacher is None:
        teacher = make_policy("dsbp" if config.bc.teacher == "dsbp" else "naive")
    torch.manual_seed(config.seed)
    start = time.perf_counter()
    demos = collect_demonstrations(
        teacher,
        config.bc.demo_episodes,
        env_config=config.env_config,
        seed=config.seed,
        gamma=config.gamma,
        reward_scale=config.reward_scale,
        progress_bar=progress_bar,
    )
    collect_s = time.perf_counter() - start
    train_demos, held = demos.split(0.1) if demos.n_episodes >= 2 else (demos, demos)
    env = make_training_env(config)
    try:
        model = build_model(config, env, algo=config.bc.into)
        before = imitation_loss(model.policy, held)
        losses = _fit(config, model.policy, train_demos, config.bc.epochs, config.seed)
        more, dagger = _dagger_rounds(config, teacher, model, train_demos, held, progress_bar)
        losses += more
        model_path = save_model_atomic(model, stem)
        summary = run_summary(config, model, env, None, time.perf_counter() - start)
    finally:
        env.close()
    summary |= {
        "timesteps": 0,
        "samples_per_second": None,
        "bc": {
            "teacher": getattr(teacher, "name", type(teacher).__name__),
            "demo_episodes": demos.n_episodes,
            "demo_samples": len(demos),
            "teacher_car_success_rate": round(demos.car_success_rate, 4),
            "collect_seconds": round(collect_s, 2),
            "heldout_loss_before": round(before, 5),
            "heldout_loss_after": round(imitation_loss(model.policy, held), 5),
            "train_loss_per_epoch": [round(x, 5) for x in losses],
            "heldout_action_correlation": action_correlation(model.policy, held),
            "loss": "negative log-likelihood" if config.bc.into == "ppo" else "action MSE",
            "dagger": dagger,
        },
    }
    cfg_path = write_json_atomic(summary, config_path(stem))
    figure = None
    if write_figure:
        figure = plot_bc_loss(losses, stem.with_suffix(".png"), label=summary["bc"]["loss"])
    return TrainResult(model_path, cfg_path, None, figure, summary)
