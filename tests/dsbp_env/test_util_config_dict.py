"""The shared ``from_dict`` key check: type errors, unknown keys named with the valid ones."""

from __future__ import annotations

from dataclasses import dataclass

import pytest

from dsbp_env._util.config_dict import checked_config_dict
from dsbp_env.errors import ConfigError


@dataclass(frozen=True)
class _Cfg:
    alpha: float = 1.0
    beta: int = 2


def test_known_keys_give_a_copy() -> None:
    data = {"beta": 3}
    out = checked_config_dict(_Cfg, data)
    assert out == data and out is not data and _Cfg(**out) == _Cfg(beta=3)


def test_unknown_keys_and_non_dicts() -> None:
    with pytest.raises(
        ConfigError,
        match=r"_Cfg: unknown key\(s\) \['gamma'\]; valid: \['alpha', "
        r"'beta'\]",
    ):
        checked_config_dict(_Cfg, {"alpha": 1.0, "gamma": 0})
    with pytest.raises(ValueError, match=r"planner: unknown option\(s\) \['x'\]"):
        checked_config_dict(_Cfg, {"x": 0}, "planner", noun="option")
    with pytest.raises(ConfigError, match="cfg must be a dict, got list"):
        checked_config_dict(_Cfg, [("alpha", 1.0)], "cfg")
