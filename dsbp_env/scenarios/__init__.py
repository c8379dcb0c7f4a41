"""Scenarios: the plain-data ``Scenario`` type, the built-in maps, procedural generation,
validation, and JSON reading and writing (:mod:`dsbp_env.scenarios.io`, imported here so that
``Scenario.save`` / ``Scenario.to_dict`` always have their writers)."""

from dsbp_env.scenarios import io as io
