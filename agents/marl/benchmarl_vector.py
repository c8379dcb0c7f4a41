"""BenchMARL on the batched vector env: a task, and MAPPO / IPPO with dead cars masked.

    from agents.marl.benchmarl_vector import dsbp_vector_task, masked_algorithm_config

    task = dsbp_vector_task("procedural", n_vehicles=4, n_obstacles=10, reward_scale=0.1)
    algo = masked_algorithm_config("mappo")      # or "ippo"

The task builds ``DSBPTorchRLVectorEnv(scenario, num_envs=B, info=True, **EnvConfig keys)``:
BenchMARL sees a vectorized env (``batch_size=[B]``, like VMAS) and steps all B worlds in one
call, with TorchRL's partial resets. One group, ``"agents"``: car ``i`` is ``car_i``. The
global ``state`` (``vector_env.state()``, ``(B, 13 N + 1)``) is the task's state spec, so the
centralized critic of MAPPO reads it; IPPO's critics read each car's own observation. With
``share_policy_params`` (BenchMARL's default) every car drives the same actor.

**Dead cars.** A car that has reached its goal, crashed or been truncated stays in the
batch (fixed agent count) with zero observation and reward, ``done`` set and ``mask`` False
until its world resets. BenchMARL's PPO losses average over every (step, car) entry; the
algorithms here (``MaskedMappo``, ``MaskedIppo``) average the actor, entropy and critic losses
over the entries whose car was alive when it acted (``("agents", "mask")`` True) only, so dead
steps add neither gradient nor weight. GAE needs no change: a car's ``terminated`` cuts its
return at the step it ends, a time-limit ``truncated`` bootstraps from the critic.

The learner sees the ``state`` mapped from its Box bounds to [-1, 1] (TorchRL
``ObservationNorm``: the raw state holds positions in metres) and the rewards multiplied by
``reward_scale`` (task key, default 1; a ``RewardScaling`` transform); the env is unchanged.
With the task key ``critic_observations`` the critic's ``state`` also holds every car's
observation (``agents.marl.critic_state``: the state alone has no obstacles).
Study options (task keys, off by default): ``separation_penalty`` / ``separation_distance``
(reward shaping for separation, ``agents.marl.shaping``) and the scenario
``"curriculum:crossing,merge,narrow[,procedural]"`` (crossing-heavy maps,
``dsbp_env.scenarios.curriculum``).
"""

from __future__ import annotations

import functools
from typing import Any

from agents.marl.extras import require

_common = require("benchmarl.environments.common", "marl")
_algorithms = require("benchmarl.algorithms", "marl")
_ppo = require("torchrl.objectives", "marl")
_transforms = require("torchrl.envs.transforms", "marl")
torch = require("torch", "marl")
Composite = require("torchrl.data", "marl").Composite

ENV_NAME = "dsbp_vector"
GROUP = "agents"
TASK_KEYS = (
    "scenario",
    "reward_scale",
    "separation_penalty",
    "separation_distance",
    "critic_observations",
)
CURRICULUM_PREFIX = "curriculum:"


def scenario_source(scenario: Any, config: dict[str, Any]) -> Any:
    """What the vector env gets for ``scenario``: ``"curriculum:K1,K2,..."`` becomes a
    ``CurriculumScenarios`` of those kinds (``dsbp_env.scenarios.curriculum``) with the
    config's ``n_vehicles``; anything else is passed on as it is."""
    if not (isinstance(scenario, str) and scenario.startswith(CURRICULUM_PREFIX)):
        return scenario
    from dsbp_env.scenarios.curriculum import CurriculumScenarios

    kinds = [k.strip() for k in scenario[len(CURRICULUM_PREFIX) :].split(",") if k.strip()]
    return CurriculumScenarios(kinds, n_vehicles=_env_config(config).n_vehicles)


def make_vector_env(config: dict[str, Any], num_envs: int, seed: int | None) -> Any:
    """``DSBPTorchRLVectorEnv`` of the task ``config`` with ``num_envs`` worlds, seeded."""
    from agents.marl.torchrl_vector import DSBPTorchRLVectorEnv

    env_kwargs = {k: v for k, v in config.items() if k not in TASK_KEYS}
    env = DSBPTorchRLVectorEnv(
        scenario_source(config["scenario"], config), num_envs=num_envs, info=True, **env_kwargs
    )
    if seed is not None:
        env.set_seed(seed)
    return env


def _env_config(config: dict[str, Any]) -> Any:
    from dsbp_env.envs.config import EnvConfig

    return EnvConfig.from_dict({k: v for k, v in config.items() if k not in TASK_KEYS})


def check_vector_task_config(config: dict[str, Any]) -> dict[str, Any]:
    """The task config; EnvConfig refuses an unknown or bad key, ``reward_scale`` must be > 0."""
    if not isinstance(config, dict):
        raise TypeError(f"the dsbp vector task config must be a dict, got {type(config).__name__}")
    if "scenario" not in config:
        raise ValueError(
            "the dsbp vector task config needs 'scenario' (a built-in name, "
            "'procedural', a JSON file, ...)"
        )
    for key, default in (
        ("reward_scale", 1.0),
        ("separation_penalty", 0.0),
        ("separation_distance", 8.0),
    ):
        value = config.get(key, default)
        zero_ok = key == "separation_penalty"
        if (
            isinstance(value, bool)
            or not isinstance(value, int | float)
            or not (value > 0 or (zero_ok and value == 0))
        ):
            raise ValueError(f"{key} must be a number {'>=' if zero_ok else '>'} 0, got {value!r}")
    if not isinstance(config.get("critic_observations", False), bool):
        raise ValueError(
            f"critic_observations must be true or false, got {config['critic_observations']!r}"
        )
    _env_config(config)
    scenario_source(config["scenario"], config)  # a bad curriculum kind is named here
    return dict(config)


class DSBPVectorTaskClass(_common.TaskClass):
    """BenchMARL's task interface over ``DSBPTorchRLVectorEnv`` (module docstring)."""

    def __init__(self, name: str, config: dict[str, Any]) -> None:
        super().__init__(name, check_vector_task_config(config))

    def get_env_fun(
        self, num_envs: int, continuous_actions: bool, seed: int | None, device: Any
    ) -> Any:
        """A picklable factory of a ``num_envs``-world env (already vectorized)."""
        return functools.partial(make_vector_env, dict(self.config), num_envs, seed)

    def get_env_transforms(self, env: Any) -> list[Any]:
        """The separation shaping (``separation_penalty`` > 0, ``agents.marl.shaping``), the
        ``state`` mapped to [-1, 1] from its Box bounds (an ``ObservationNorm``), and
        cars' observations appended to it for MAPPO's critic (``critic_observations``,
        ``agents.marl.critic_state``), and ``RewardScaling`` of the cars' rewards when
        ``reward_scale`` is not 1."""
        space = env.vector_env.single_state_space
        low = torch.as_tensor(space.low, dtype=torch.float32)
        high = torch.as_tensor(space.high, dtype=torch.float32)
        width = (high - low).clamp(min=1e-6)
        out = []
        if float(self.config.get("separation_penalty", 0.0)) > 0:
            from agents.marl.shaping import SeparationShaping

            out.append(
                SeparationShaping(
                    float(self.config["separation_penalty"]),
                    float(self.config.get("separation_distance", 8.0)),
                )
            )
        out.append(
            _transforms.ObservationNorm(
                loc=-(high + low) / width,
                scale=2.0 / width,
                in_keys=["state"],
                standard_normal=False,
            )
        )
        if self.config.get("critic_observations", False):
            from agents.marl.critic_state import CriticStateWithObservations

            out.append(CriticStateWithObservations(GROUP))
        scale = float(self.config.get("reward_scale", 1.0))
        if scale != 1.0:
            out.append(_transforms.RewardScaling(loc=0.0, scale=scale, in_keys=[(GROUP, "reward")]))
        return out

    def supports_continuous_actions(self) -> bool:
        """Steer and speed are continuous."""
        return True

    def supports_discrete_actions(self) -> bool:
        """No discrete action space."""
        return False

    def has_render(self, env: Any) -> bool:
        """No evaluation videos from BenchMARL (use ``dsbp evaluate --video``)."""
        return False

    def max_steps(self, env: Any) -> int:
        """The env's ``max_steps``."""
        return _env_config(self.config).max_steps

    def group_map(self, env: Any) -> dict[str, list[str]]:
        """One group, ``"agents"``, with every car."""
        return {GROUP: list(env.vector_env.possible_agents)}

    def observation_spec(self, env: Any) -> Any:
        """The cars' ``observation`` (the mask is read by the loss, not the networks)."""
        return _only(env, "observation")

    def info_spec(self, env: Any) -> Any:
        """Per car: goal reached and collision code of the step."""
        return _only(env, "info")

    def state_spec(self, env: Any) -> Any:
        """The global ``state`` (``vector_env.state()``) for centralized critics."""
        return Composite({"state": env.full_observation_spec_unbatched["state"].clone()})

    def action_spec(self, env: Any) -> Any:
        """The cars' continuous ``action``."""
        return env.full_action_spec_unbatched

    def action_mask_spec(self, env: Any) -> None:
        """Every action is always available."""
        return None

    @staticmethod
    def env_name() -> str:
        """The environment's name in BenchMARL's logs and folders."""
        return ENV_NAME

    @staticmethod
    def log_info(batch: Any) -> dict[str, float]:
        """Per-car goal and collision rates of the cars that ended in the batch, and the
        fraction of (step, car) entries with a live car."""
        mask = batch.get((GROUP, "mask"))
        out = {"dsbp/alive_fraction": mask.float().mean().item()}
        done = batch.get(("next", GROUP, "done")).squeeze(-1)
        ended = done & mask  # alive when acting, ended by this step
        if bool(ended.any()):
            info = batch.get(("next", GROUP, "info"))
            out["dsbp/goal_rate"] = info["goal_reached"][ended].float().mean().item()
            out["dsbp/collision_rate"] = (info["collision"][ended] > 0).float().mean().item()
        return out


def _only(env: Any, keep: str) -> Any:
    """The unbatched observation spec with only ``(agents, keep)``."""
    spec = env.full_observation_spec_unbatched.clone()
    for key in list(spec[GROUP].keys()):
        if key != keep:
            del spec[GROUP][key]
    del spec["state"]
    return spec


def dsbp_vector_task(scenario: Any = "procedural", **config: Any) -> DSBPVectorTaskClass:
    """The task over ``scenario`` with EnvConfig keys (and ``reward_scale``)."""
    name = scenario.upper() if isinstance(scenario, str) and scenario.isidentifier() else "CUSTOM"
    return DSBPVectorTaskClass(name, {"scenario": scenario, **config})


# ---------------------------------------------------------------------- masked PPO losses
class MaskedClipPPOLoss(_ppo.ClipPPOLoss):
    """``ClipPPOLoss`` whose ``loss_*`` entries average over live (step, car) entries only.

    Built with ``reduction="none"``; ``mask_key`` is the ``(B, N)`` bool entry of the sampled
    batch that marks a car alive when it acted.
    """

    mask_key: tuple[str, str] = (GROUP, "mask")

    def forward(self, tensordict: Any) -> Any:
        """The unreduced losses of ``ClipPPOLoss``, then masked means."""
        out = super().forward(tensordict)
        mask = tensordict.get(self.mask_key).float()
        weight = mask.sum().clamp(min=1.0)
        for key in list(out.keys()):
            if isinstance(key, str) and key.startswith("loss_"):
                value = out.get(key)
                value = value.reshape(mask.shape) if value.numel() == mask.numel() else value
                out.set(
                    key,
                    (value * mask).sum() / weight if value.shape == mask.shape else value.mean(),
                )
        return out


def _masked(loss: Any, group: str) -> Any:
    if not isinstance(loss, _ppo.ClipPPOLoss):
        raise TypeError(f"expected a ClipPPOLoss, got {type(loss).__name__}")
    loss.__class__ = MaskedClipPPOLoss
    loss.reduction = "none"
    loss.mask_key = (group, "mask")
    return loss


class MaskedMappo(_algorithms.Mappo):
    """BenchMARL's MAPPO with the losses of dead cars masked (``MaskedClipPPOLoss``)."""

    def _get_loss(self, group: str, policy_for_loss: Any, continuous: bool) -> Any:
        loss, has_target = super()._get_loss(group, policy_for_loss, continuous)
        return _masked(loss, group), has_target


class MaskedIppo(_algorithms.Ippo):
    """BenchMARL's IPPO with the losses of dead cars masked (``MaskedClipPPOLoss``)."""

    def _get_loss(self, group: str, policy_for_loss: Any, continuous: bool) -> Any:
        loss, has_target = super()._get_loss(group, policy_for_loss, continuous)
        return _masked(loss, group), has_target


class MaskedMappoConfig(_algorithms.MappoConfig):
    """``MappoConfig`` whose algorithm is ``MaskedMappo``."""

    @staticmethod
    def associated_class() -> type:
        """``MaskedMappo``."""
        return MaskedMappo


class MaskedIppoConfig(_algorithms.IppoConfig):
    """``IppoConfig`` whose algorithm is ``MaskedIppo``."""

    @staticmethod
    def associated_class() -> type:
        """``MaskedIppo``."""
        return MaskedIppo


MASKED_ALGORITHMS = {"mappo": MaskedMappoConfig, "ippo": MaskedIppoConfig}


def masked_algorithm_config(algo: str, **changes: Any) -> Any:
    """BenchMARL's default YAML config of ``algo`` (mappo / ippo), masked, with ``changes``."""
    if algo not in MASKED_ALGORITHMS:
        raise ValueError(
            f"unknown algorithm {algo!r}; choose one of {', '.join(MASKED_ALGORITHMS)}"
        )
    base = {"mappo": _algorithms.MappoConfig, "ippo": _algorithms.IppoConfig}[algo].get_from_yaml()
    values = {**base.__dict__}
    for key, value in changes.items():
        if key not in values:
            raise ValueError(f"{key!r} is not a {algo} setting; settings: {', '.join(values)}")
        values[key] = value
    return MASKED_ALGORITHMS[algo](**values)
