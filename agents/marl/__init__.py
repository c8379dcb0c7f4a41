"""dsbp in multi-agent RL libraries: BenchMARL tasks, RLlib PPO, helpers (optional extras).

Importing ``agents.marl`` needs none of the libraries; its names resolve on first use:

* ``DSBPTask``, ``DSBPTaskClass``, ``dsbp_task`` (``agents.marl.benchmarl_task``, extra
  ``marl``): a BenchMARL task for any dsbp scenario; ``dsbp marl benchmarl``
  trains BenchMARL's MAPPO, IPPO or MASAC on it.
* ``DSBPTorchRLVectorEnv`` (``agents.marl.torchrl_vector``, extra ``marl``): a TorchRL
  ``EnvBase`` with ``batch_size=[B]`` over ``dsbp_env.vector_env`` (``VmasEnv``'s layout plus
  a ``state`` entry and a per-car mask).
* ``dsbp_vector_task``, ``DSBPVectorTaskClass`` (``agents.marl.benchmarl_vector``, extra
  ``marl``): the BenchMARL task over ``DSBPTorchRLVectorEnv``, with MAPPO / IPPO whose losses
  are masked to live cars; ``dsbp marl train --config FILE`` trains from a config
  file (checkpoints, ``--resume``, ``--export`` to ``.npz``).
* ``agents.marl.rllib_ppo`` (extra ``rllib``): shared-policy PPO on RLlib's new API stack
  through ``ParallelPettingZooEnv``; ``dsbp marl rllib``.
* ``FixedAgents`` (``agents.marl.fixed_agents``, PettingZoo only): keeps finished cars in the
  step dicts, for clients that need fixed agent sets (AgileRL).

A missing library raises gymnasium's ``DependencyNotInstalled`` naming the extra to install.
"""

from __future__ import annotations

from agents.marl.extras import require
from dsbp_env._util.extras import lazy_extras as lazy_attributes

_LAZY = {
    "DSBPTask": "agents.marl.benchmarl_task",
    "DSBPTaskClass": "agents.marl.benchmarl_task",
    "dsbp_task": "agents.marl.benchmarl_task",
    "DSBPTorchRLVectorEnv": "agents.marl.torchrl_vector",
    "DSBPVectorTaskClass": "agents.marl.benchmarl_vector",
    "dsbp_vector_task": "agents.marl.benchmarl_vector",
    "FixedAgents": "agents.marl.fixed_agents",
}

__all__ = ["require", *sorted(_LAZY)]

__getattr__, __dir__ = lazy_attributes("agents.marl", _LAZY, globals())
