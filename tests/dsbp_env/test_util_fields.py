"""The one validator of the config dataclasses: every field declares a check, and a bad value
raises a ConfigError naming ``Class.field`` (a ConfigTypeError, also a TypeError, for a wrong
type)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from agents.evaluation.runner import EvaluationConfig
from agents.expert.config import ExpertConfig
from agents.rl.config import BCConfig, PPOConfig, SACConfig, TrainConfig
from dsbp_env._util.fields import CHECK, Int, Real, field_ranges, integer, real, validate_fields
from dsbp_env.envs.config import EnvConfig
from dsbp_env.errors import ConfigError, ConfigTypeError
from dsbp_env.studies.integrator_study import IntegratorStudyConfig
from dsbp_env.vehicle.params import VehicleParams
from planners.dsbp import DSBPConfig
from planners.result import Budget
from planners.rrt import IRRTConfig
from planners.vt import VTConfig

CONFIGS = (
    EnvConfig,
    VehicleParams,
    IntegratorStudyConfig,
    IRRTConfig,
    VTConfig,
    DSBPConfig,
    Budget,
    ExpertConfig,
    TrainConfig,
    PPOConfig,
    SACConfig,
    BCConfig,
    EvaluationConfig,
)


@pytest.mark.parametrize("cls", CONFIGS, ids=lambda c: c.__name__)
def test_every_field_of_every_config_declares_a_check(cls: type) -> None:
    assert all(CHECK in f.metadata for f in dataclasses.fields(cls))
    cls()  # the defaults pass their own checks


@pytest.mark.parametrize("cls", CONFIGS, ids=lambda c: c.__name__)
def test_a_wrong_type_names_the_field(cls: type) -> None:
    for f in dataclasses.fields(cls):
        with pytest.raises(ConfigTypeError, match=rf"^{cls.__name__}\.{f.name}\b"):
            cls(**{f.name: object()})


def test_wrong_types_are_type_errors_and_config_errors() -> None:
    with pytest.raises(TypeError, match=r"VTConfig\.k must be an int >= 1, got 2\.5"):
        VTConfig(k=2.5)
    assert issubclass(ConfigTypeError, ConfigError) and issubclass(ConfigError, ValueError)


@dataclasses.dataclass(frozen=True)
class _Cfg:
    n: int = integer(1, 0, 10)
    x: float = real(1.0, lo=0.0, lo_open=True)
    y: float | None = real(None, -1.0, 1.0, optional=True)

    def __post_init__(self) -> None:
        validate_fields(self)


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"n": 11}, r"_Cfg\.n must be an int in \[0, 10\], got 11"),
        ({"n": True}, r"_Cfg\.n must be an int in \[0, 10\], got True"),
        ({"x": 0.0}, r"_Cfg\.x must be finite and > 0, got 0\.0"),
        ({"x": math.nan}, r"_Cfg\.x must be finite and > 0, got nan"),
        ({"x": 10**400}, r"_Cfg\.x must be finite and > 0, got 1000"),
        ({"y": 2.0}, r"_Cfg\.y must be finite, in \[-1, 1\], got 2\.0"),
        ({"y": "0"}, r"_Cfg\.y must be a number, got '0'"),
    ],
)
def test_messages_name_the_field_and_the_rule(changes: dict, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        _Cfg(**changes)


def test_values_are_normalised() -> None:
    cfg = _Cfg(n=np.int64(3), x=2, y=None)
    assert type(cfg.n) is int and type(cfg.x) is float and cfg.y is None
    assert field_ranges(_Cfg) == {"n": (0, 10), "y": (-1.0, 1.0)}
    assert Real(0.0, 1.0)("w", np.float32(0.5)) == 0.5 and Int(lo=0)("w", np.uint8(7)) == 7


def test_a_field_without_a_check_is_refused() -> None:
    @dataclasses.dataclass(frozen=True)
    class Bare:
        a: int = 1

        def __post_init__(self) -> None:
            validate_fields(self)

    with pytest.raises(ConfigError, match=r"Bare\.a has no declared check"):
        Bare()
