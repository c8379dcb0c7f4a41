"""dsbp_env: bicycle-model cars, integrators, scenarios and the PettingZoo environment.

The public names are imported here (pygame and imageio load when something is first drawn or
written, and the compiled kernels compile at their first call). ``dsbp_env.dsbp_v1`` is the
versioned entry module of the multi-car env; ``dsbp_env.run_episode`` the one episode loop.
"""

from __future__ import annotations

from dsbp_env.envs.action_types import ActionType, NormalizedAction, PhysicalAction
from dsbp_env.envs.config import EnvConfig
from dsbp_env.envs.infos import COLLISION_KIND_NAMES, INFO_KEYS, collision_code, collision_name
from dsbp_env.envs.parallel import DSBPParallelEnv, env, parallel_env, raw_env
from dsbp_env.envs.single_car import SingleCarEnv
from dsbp_env.envs.single_car_vector import SingleCarVectorEnv
from dsbp_env.envs.vector import DSBPVectorEnv, vector_env
from dsbp_env.episode import EpisodeHook, EpisodeStats, RecordFrames, run_episode
from dsbp_env.errors import ConfigError, NonPhysicalStateError, ScenarioError
from dsbp_env.integrators import INTEGRATORS, get_integrator, integrate, max_stable_substep
from dsbp_env.render.overlays import PathOverlay, TreeOverlay
from dsbp_env.render.renderer import Renderer
from dsbp_env.render.video import record_episode, write_video
from dsbp_env.scenarios.builtin import BUILTIN_SCENARIOS
from dsbp_env.scenarios.io import load_scenario, save_scenario, scenario_from_dict, scenario_to_dict
from dsbp_env.scenarios.procedural import procedural_scenario
from dsbp_env.scenarios.scenario import Scenario, VehicleSpec
from dsbp_env.scenarios.validation import validate_scenario
from dsbp_env.vehicle.dynamics import STATE_DIM, STATE_NAMES, bicycle_dynamics
from dsbp_env.vehicle.params import VehicleParams

__all__ = [
    "BUILTIN_SCENARIOS",
    "COLLISION_KIND_NAMES",
    "INFO_KEYS",
    "INTEGRATORS",
    "STATE_DIM",
    "STATE_NAMES",
    "ActionType",
    "ConfigError",
    "DSBPParallelEnv",
    "DSBPVectorEnv",
    "EnvConfig",
    "EpisodeHook",
    "EpisodeStats",
    "NonPhysicalStateError",
    "NormalizedAction",
    "PathOverlay",
    "PhysicalAction",
    "RecordFrames",
    "Renderer",
    "Scenario",
    "ScenarioError",
    "SingleCarEnv",
    "SingleCarVectorEnv",
    "TreeOverlay",
    "VehicleParams",
    "VehicleSpec",
    "bicycle_dynamics",
    "collision_code",
    "collision_name",
    "env",
    "get_integrator",
    "integrate",
    "load_scenario",
    "max_stable_substep",
    "parallel_env",
    "procedural_scenario",
    "raw_env",
    "record_episode",
    "run_episode",
    "save_scenario",
    "scenario_from_dict",
    "scenario_to_dict",
    "validate_scenario",
    "vector_env",
    "write_video",
]


def _register_gymnasium_envs() -> None:
    """Register ``dsbp_env/SingleCar-v0`` with Gymnasium (entry points imported on make):
    ``gymnasium.make`` builds ``SingleCarEnv``, ``gymnasium.make_vec(...,
    vectorization_mode="vector_entry_point")`` the batched ``SingleCarVectorEnv``."""
    import gymnasium

    if "dsbp_env/SingleCar-v0" not in gymnasium.registry:
        gymnasium.register(
            id="dsbp_env/SingleCar-v0",
            entry_point="dsbp_env.envs.single_car:SingleCarEnv",
            vector_entry_point="dsbp_env.envs.single_car_vector:SingleCarVectorEnv",
            max_episode_steps=500,  # EnvConfig.max_steps's default (TimeLimit wrapper)
        )


_register_gymnasium_envs()
