"""A BenchMARL task for any dsbp scenario (extra ``marl``: BenchMARL and its TorchRL).

    from benchmarl.algorithms import MappoConfig
    from benchmarl.experiment import Experiment, ExperimentConfig
    from benchmarl.models.mlp import MlpConfig
    from agents.marl.benchmarl_task import DSBPTask

    task = DSBPTask.INTERSECTION.get_task()                     # a built-in scenario
    task = DSBPTask.PROCEDURAL.get_task({"n_vehicles": 3})      # a new map every episode
    task = dsbp_task("my_map.json", max_steps=300)              # any scenario the env takes
    mlp = MlpConfig.get_from_yaml()
    Experiment(task=task, algorithm_config=MappoConfig.get_from_yaml(), model_config=mlp,
               critic_model_config=mlp, seed=0, config=ExperimentConfig.get_from_yaml()).run()

The task config is ``{"scenario": ..., **EnvConfig keys}`` (an unknown key is refused when the
task is made). The env is ``dsbp_env.parallel_env`` in TorchRL's ``PettingZooWrapper`` with
``done_on_any=False`` and ``use_mask=True``: an episode lasts until the LAST car has finished;
a finished car is masked (``(group, "mask")`` False) and reports zero observation, zero reward
and ``done`` until the episode ends. BenchMARL's losses do not read that mask: those steps carry
zero reward with ``done`` set, so they add no return, only a little noise to the loss.
All cars form one group (``"car"``); ``share_policy_params`` in the experiment config chooses
one shared policy (default) or one per car. Actions are continuous (steer, speed).
"""

from __future__ import annotations

import functools
from typing import Any

from agents.marl.extras import require

_common = require("benchmarl.environments.common", "marl")
_pettingzoo = require("torchrl.envs.libs.pettingzoo", "marl")
Composite = require("torchrl.data", "marl").Composite

ENV_NAME = "dsbp"
GROUP = "car"


def check_task_config(config: dict[str, Any]) -> dict[str, Any]:
    """The task config with ``scenario`` set; EnvConfig refuses an unknown or bad key here."""
    from dsbp_env.envs.config import EnvConfig

    if not isinstance(config, dict):
        raise TypeError(f"the dsbp task config must be a dict, got {type(config).__name__}")
    out = dict(config)
    if "scenario" not in out:
        raise ValueError(
            "the dsbp task config needs 'scenario' (a built-in name, "
            "'procedural', 'procedural:V:O:SEED' or a JSON file)"
        )
    EnvConfig.from_dict({k: v for k, v in out.items() if k != "scenario"})
    return out


def make_torchrl_env(
    config: dict[str, Any], seed: int | None, device: Any, render: bool = True
) -> Any:
    """``PettingZooWrapper(parallel_env(**config), done_on_any=False, use_mask=True)``."""
    from dsbp_env.envs.parallel import parallel_env

    env_kwargs = {k: v for k, v in config.items() if k != "scenario"}
    env = parallel_env(
        config["scenario"], render_mode="rgb_array" if render else None, **env_kwargs
    )
    return _pettingzoo.PettingZooWrapper(
        env,
        return_state=True,
        group_map={GROUP: list(env.possible_agents)},
        use_mask=True,
        done_on_any=False,
        seed=seed,
        device=device,
    )


def _only(spec: Any, groups: Any, keep: str) -> Any:
    """A copy of ``spec`` with only the ``keep`` entry under every group."""
    spec = spec.clone()
    for group in groups:
        for key in list(spec[group].keys()):
            if key != keep:
                del spec[group][key]
    if "state" in spec.keys():
        del spec["state"]
    return spec


class DSBPTaskClass(_common.TaskClass):
    """BenchMARL's task interface over ``make_torchrl_env`` (see the module docstring)."""

    def __init__(self, name: str, config: dict[str, Any]) -> None:
        super().__init__(name, check_task_config(config or {"scenario": name.lower()}))

    def get_env_fun(
        self, num_envs: int, continuous_actions: bool, seed: int | None, device: Any
    ) -> Any:
        """A picklable zero-argument env factory (BenchMARL batches it with a SerialEnv)."""
        return functools.partial(make_torchrl_env, dict(self.config), seed, device)

    def supports_continuous_actions(self) -> bool:
        """Steer and speed are continuous."""
        return True

    def supports_discrete_actions(self) -> bool:
        """No discrete action space."""
        return False

    def has_render(self, env: Any) -> bool:
        """The env renders RGB frames (BenchMARL's evaluation videos)."""
        return True

    def max_steps(self, env: Any) -> int:
        """The env's ``max_steps`` (``max_cycles`` is its alias)."""
        from dsbp_env.envs.config import EnvConfig

        return EnvConfig.from_dict(
            {k: v for k, v in self.config.items() if k != "scenario"}
        ).max_steps

    def group_map(self, env: Any) -> dict[str, list[str]]:
        """One group, ``"car"``, with every car."""
        return env.group_map

    def observation_spec(self, env: Any) -> Any:
        """Each group's ``observation``."""
        return _only(env.observation_spec, self.group_map(env), "observation")

    def info_spec(self, env: Any) -> Any:
        """Each group's ``info`` (the env's numeric infos: collision code, goal, reward terms)."""
        return _only(env.observation_spec, self.group_map(env), "info")

    def state_spec(self, env: Any) -> Any:
        """The env's global ``state()`` (for centralised critics)."""
        return Composite({"state": env.observation_spec["state"].clone()})

    def action_spec(self, env: Any) -> Any:
        """Each group's continuous ``action``."""
        return env.full_action_spec

    def action_mask_spec(self, env: Any) -> None:
        """Every action is always available."""
        return None

    @staticmethod
    def env_name() -> str:
        """The environment's name in BenchMARL's logs and folders."""
        return ENV_NAME

    @staticmethod
    def log_info(batch: Any) -> dict[str, float]:
        """Per-car goal and collision rates at the episode ends of the collected batch."""
        done = batch.get(("next", GROUP, "done"), None)
        info = batch.get(("next", GROUP, "info"), None)
        if done is None or info is None:
            return {}
        ended = done.squeeze(-1) & ~batch.get((GROUP, "done"), done).squeeze(-1)
        if not bool(ended.any()):
            return {}
        goal = info["goal_reached"][ended].float().mean().item()
        crash = (info["collision"][ended] > 0).float().mean().item()
        return {"dsbp/goal_rate": goal, "dsbp/collision_rate": crash}


class DSBPTask(_common.Task):
    """The built-in scenarios, and ``PROCEDURAL`` (a new procedural map every episode).

    ``DSBPTask.X.get_task(config)`` takes EnvConfig keys (and ``scenario`` to use another map);
    ``get_task()`` uses the defaults.
    """

    OPEN_FIELD = None
    SLALOM = None
    BUG_TRAP = None
    MAZE = None
    CORRIDOR = None
    OBSTACLE_RICH = None
    NARROW_PASSAGE = None
    INTERSECTION = None
    PROCEDURAL = None

    @staticmethod
    def associated_class() -> type[DSBPTaskClass]:
        """The task class."""
        return DSBPTaskClass

    def get_task(self, config: dict[str, Any] | None = None) -> DSBPTaskClass:
        """The task with ``config`` (EnvConfig keys) over this member's scenario."""
        return DSBPTaskClass(self.name, {"scenario": self.name.lower(), **(config or {})})

    def get_from_yaml(self, path: str | None = None) -> DSBPTaskClass:
        """The default task, or the config in the YAML file ``path``."""
        if path is None:
            return self.get_task()
        from benchmarl.utils import _read_yaml_config

        return self.get_task(dict(_read_yaml_config(path)))


def dsbp_task(scenario: Any = "intersection", **env_config: Any) -> DSBPTaskClass:
    """A task over any scenario ``dsbp_env.parallel_env`` accepts, with EnvConfig keys."""
    name = scenario.upper() if isinstance(scenario, str) and scenario.isidentifier() else "CUSTOM"
    return DSBPTaskClass(name, {"scenario": scenario, **env_config})
