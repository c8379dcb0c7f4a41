"""Shared-policy PPO on RLlib's new API stack for any dsbp scenario (extra ``rllib``).

    dsbp marl rllib --scenario intersection --iterations 50 --num-env-runners 2

Every car maps to one policy ("shared": parameter sharing); the env goes through RLlib's
``ParallelPettingZooEnv`` (``DSBPMultiAgentEnv`` below). Scaling out is RLlib's own:
``ppo_config(num_env_runners=N)`` (``--num-env-runners N``) samples on N Ray actors (0: in
this process), and with ``train_on_ray(address=...)`` (``--address``) they are placed on a
running Ray cluster (``ray start --head`` on one machine, ``ray start --address=HEAD:PORT`` on
the others), so training uses every machine's cores.

RLlib 2.6x pins gymnasium 1.2.2: install it in its own virtual environment
(``pip install 'dsbp[rllib]' torch==2.13.0``). The command line is ``dsbp marl rllib``
(``agents.cli.marl``).
"""

from __future__ import annotations

import math
from typing import Any

from agents.marl.extras import require

if __name__ == "__main__":  # the command line moved to the dsbp CLI (checked before the
    # RLlib import below, so that the pointer shows without RLlib too)
    raise SystemExit("python -m agents.marl.rllib_ppo moved: use `dsbp marl rllib`")

_pz = require("ray.rllib.env.wrappers.pettingzoo_env", "rllib")

ENV_NAME = "dsbp_parallel"
POLICY = "shared"


class DSBPMultiAgentEnv(_pz.ParallelPettingZooEnv):
    """``ParallelPettingZooEnv`` over ``dsbp_env.parallel_env(**config)``.

    One fix over the stock wrapper: the episode ends (``"__all__"``) once no car is left, also
    when the last cars end on the same step with different reasons (one terminated, one
    truncated), which the stock wrapper reports as neither.
    """

    def __init__(self, config: dict[str, Any] | None = None) -> None:
        from dsbp_env.envs.parallel import parallel_env

        super().__init__(parallel_env(**dict(config or {})))

    def step(self, action_dict: dict[str, Any]) -> tuple[Any, ...]:
        """PettingZoo's step with RLlib's ``"__all__"`` keys."""
        obs, rewards, terms, truncs, infos = self.par_env.step(action_dict)
        over = not self.par_env.agents
        terms["__all__"] = over and all(terms.values())
        truncs["__all__"] = over and not terms["__all__"]
        return obs, rewards, terms, truncs, infos


def make_env(config: dict[str, Any]) -> DSBPMultiAgentEnv:
    """The env creator registered with Ray Tune (``config``: ``parallel_env`` keywords)."""
    return DSBPMultiAgentEnv(dict(config))


def _policy_mapping(agent_id: Any, *args: Any, **kwargs: Any) -> str:
    return POLICY


def ppo_config(
    env_config: dict[str, Any],
    *,
    num_env_runners: int = 0,
    seed: int = 0,
    train_batch_size: int = 4000,
    minibatch_size: int = 256,
    num_epochs: int = 5,
    lr: float = 3e-4,
) -> Any:
    """An RLlib ``PPOConfig`` (new API stack) of one PPO policy shared by every car.

    ``env_config``: keywords of ``dsbp_env.parallel_env`` (``scenario``, EnvConfig keys).
    ``train_batch_size``: env steps of all cars per iteration.
    """
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.core.rl_module.multi_rl_module import MultiRLModuleSpec
    from ray.rllib.core.rl_module.rl_module import RLModuleSpec
    from ray.tune.registry import register_env

    register_env(ENV_NAME, make_env)
    return (
        PPOConfig()
        .api_stack(enable_rl_module_and_learner=True, enable_env_runner_and_connector_v2=True)
        .environment(ENV_NAME, env_config=dict(env_config))
        .env_runners(num_env_runners=num_env_runners, num_envs_per_env_runner=1)
        .multi_agent(policies={POLICY}, policy_mapping_fn=_policy_mapping)
        .rl_module(rl_module_spec=MultiRLModuleSpec(rl_module_specs={POLICY: RLModuleSpec()}))
        .training(
            train_batch_size_per_learner=train_batch_size,
            minibatch_size=minibatch_size,
            num_epochs=num_epochs,
            lr=lr,
        )
        .debugging(seed=seed)
    )


def summarize(result: dict[str, Any]) -> dict[str, float]:
    """The figures of one ``algo.train()`` result: env steps, episode return, loss."""
    runners = result.get("env_runners", {})
    learner = result.get("learners", {}).get(POLICY, {})
    return {
        "iteration": float(result.get("training_iteration", math.nan)),
        "env_steps": float(
            result.get(
                "num_env_steps_sampled_lifetime",
                runners.get("num_env_steps_sampled_lifetime", math.nan),
            )
        ),
        "episode_return_mean": float(runners.get("episode_return_mean", math.nan)),
        "total_loss": float(learner.get("total_loss", math.nan)),
    }


def train(
    config: Any, iterations: int, *, checkpoint_dir: str | None = None, log: Any = None
) -> tuple[Any, list[dict[str, float]]]:
    """Build the algorithm, run ``iterations`` of ``train()``; returns it and the summaries."""
    if iterations < 1:
        raise ValueError(f"iterations must be >= 1, got {iterations}")
    algo = config.build_algo()
    rows = []
    for _ in range(iterations):
        rows.append(summarize(algo.train()))
        if log is not None:
            print(" ".join(f"{k}={v:.4g}" for k, v in rows[-1].items()), file=log, flush=True)
    if checkpoint_dir is not None:
        algo.save_to_path(checkpoint_dir)
    return algo, rows


def train_on_ray(
    config: Any,
    iterations: int,
    *,
    address: str | None = None,
    checkpoint_dir: str | None = None,
    log: Any = None,
) -> list[dict[str, float]]:
    """``train`` inside a Ray session: a new local instance on loopback (``address=None``) or
    the cluster at ``address`` (``"auto"`` or ``HOST:PORT``); the algorithm is stopped and
    Ray shut down afterwards. Returns the per-iteration summaries."""
    import ray

    if address is None:  # a new instance on this machine, on loopback only
        ray.init(address="local", include_dashboard=False, _node_ip_address="127.0.0.1")
    else:
        ray.init(address=address)
    try:
        algo, rows = train(config, iterations, checkpoint_dir=checkpoint_dir, log=log)
        algo.stop()
    finally:
        ray.shutdown()
    return rows
