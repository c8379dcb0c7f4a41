"""Environments: the PettingZoo parallel multi-car env and the Gymnasium single-car env."""

from dsbp_env.envs.config import EnvConfig

__all__ = ["EnvConfig"]
