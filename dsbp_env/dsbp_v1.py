"""``dsbp_v1``: the versioned entry module of the multi-car environment (PettingZoo's
convention, as ``pettingzoo.butterfly.pistonball_v6``)::

    from dsbp_env import dsbp_v1

    env = dsbp_v1.parallel_env(scenario="intersection")  # the PettingZoo ParallelEnv
    aec = dsbp_v1.env(scenario="intersection")  # AEC, through parallel_to_aec
    raw = dsbp_v1.raw_env(scenario="intersection")  # the unwrapped env: a DSBPParallelEnv

The module's name is the env's contract version, ``metadata["name"]``; a contract change adds
a new module (``dsbp_v2``) and keeps this one importable. ``dsbp_env.raw_env`` (the AEC env
without the order-enforcing wrapper) is unchanged for the code that uses it.
"""

from dsbp_env.envs.parallel import DSBPParallelEnv, env, parallel_env

raw_env = DSBPParallelEnv  # the unwrapped env, a ParallelEnv (no wrapper at all)

__all__ = ["DSBPParallelEnv", "env", "parallel_env", "raw_env"]
