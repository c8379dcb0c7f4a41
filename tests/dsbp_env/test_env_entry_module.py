"""The versioned entry module ``dsbp_env.dsbp_v1`` (PettingZoo's ``pistonball_v6`` layout)."""

from __future__ import annotations

from pettingzoo.utils.env import AECEnv, ParallelEnv

import dsbp_env
from dsbp_env import dsbp_v1


def test_the_module_is_named_after_the_env_version() -> None:
    assert dsbp_v1.parallel_env().metadata["name"] == dsbp_v1.__name__.rpartition(".")[2]


def test_raw_env_is_the_unwrapped_parallel_env() -> None:
    raw = dsbp_v1.raw_env("intersection", max_steps=7)
    assert type(raw) is dsbp_v1.DSBPParallelEnv and isinstance(raw, ParallelEnv)
    assert raw.unwrapped is raw and raw.config.max_steps == 7
    assert isinstance(dsbp_v1.env("intersection"), AECEnv)
    assert isinstance(dsbp_v1.parallel_env("intersection"), dsbp_v1.DSBPParallelEnv)


def test_the_top_level_raw_env_is_unchanged() -> None:
    assert isinstance(dsbp_env.raw_env("intersection"), AECEnv)
