"""dsbp_env: bicycle-model cars, integrators, scenarios and the PettingZoo environment.

Public names are resolved lazily so that ``import dsbp_env`` stays cheap (no pygame, no
PettingZoo and no numba import until an environment or the vehicle model is used).
"""

from __future__ import annotations

from dsbp_env.errors import ConfigError, NonPhysicalStateError, ScenarioError
from dsbp_env.lazy_names import lazy_attributes
from dsbp_env.scenarios.scenario import Scenario, VehicleSpec
from dsbp_env.vehicle.params import VehicleParams

_LAZY: dict[str, str] = {
    # vehicle model (compiled: loads numba on first use)
    "STATE_DIM": "dsbp_env.vehicle.dynamics",
    "STATE_NAMES": "dsbp_env.vehicle.dynamics",
    "bicycle_dynamics": "dsbp_env.vehicle.dynamics",
    # integrators
    "INTEGRATORS": "dsbp_env.integrators",
    "integrate": "dsbp_env.integrators",
    "get_integrator": "dsbp_env.integrators",
    "max_stable_substep": "dsbp_env.integrators",
    # scenarios
    "load_scenario": "dsbp_env.scenarios.io",
    "scenario_from_dict": "dsbp_env.scenarios.io",
    "scenario_to_dict": "dsbp_env.scenarios.io",
    "save_scenario": "dsbp_env.scenarios.io",
    "validate_scenario": "dsbp_env.scenarios.validation",
    "BUILTIN_SCENARIOS": "dsbp_env.scenarios.builtin",
    "procedural_scenario": "dsbp_env.scenarios.procedural",
    # environments
    "EnvConfig": "dsbp_env.envs.config",
    "collision_name": "dsbp_env.envs.infos",
    "collision_code": "dsbp_env.envs.infos",
    "COLLISION_KIND_NAMES": "dsbp_env.envs.infos",
    "INFO_KEYS": "dsbp_env.envs.infos",
    "ActionType": "dsbp_env.envs.action_types",
    "PhysicalAction": "dsbp_env.envs.action_types",
    "NormalizedAction": "dsbp_env.envs.action_types",
    "parallel_env": "dsbp_env.envs.parallel",
    "env": "dsbp_env.envs.parallel",
    "raw_env": "dsbp_env.envs.parallel",
    "DSBPParallelEnv": "dsbp_env.envs.parallel",
    "vector_env": "dsbp_env.envs.vector",
    "DSBPVectorEnv": "dsbp_env.envs.vector",
    "SingleCarEnv": "dsbp_env.envs.single_car",
    # rendering
    "Renderer": "dsbp_env.render.renderer",
    "PathOverlay": "dsbp_env.render.overlays",
    "TreeOverlay": "dsbp_env.render.overlays",
    "record_episode": "dsbp_env.render.video",
    "write_video": "dsbp_env.render.video",
}

__all__ = [
    "ConfigError",
    "NonPhysicalStateError",
    "ScenarioError",
    "Scenario",
    "VehicleParams",
    "VehicleSpec",
    *sorted(_LAZY),
]


__getattr__, __dir__ = lazy_attributes("dsbp_env", _LAZY, globals())


def _register_gymnasium_envs() -> None:
    """Register ``dsbp_env/SingleCar-v0`` with Gymnasium (entry point imported on make)."""
    import gymnasium

    if "dsbp_env/SingleCar-v0" not in gymnasium.registry:
        gymnasium.register(
            id="dsbp_env/SingleCar-v0", entry_point="dsbp_env.envs.single_car:SingleCarEnv",
            max_episode_steps=500,  # EnvConfig.max_steps's default (TimeLimit wrapper)
        )


_register_gymnasium_envs()
