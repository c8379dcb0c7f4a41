"""Where an environment gets its scenario: a fixed one, or a new one drawn at every reset."""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from dsbp_env.envs.config import EnvConfig
from dsbp_env.errors import ScenarioError
from dsbp_env.scenarios.io import load_scenario
from dsbp_env.scenarios.procedural import procedural_scenario
from dsbp_env.scenarios.scenario import Scenario
from dsbp_env.scenarios.validation import validate_scenario

ScenarioFactory = Callable[[np.random.Generator], Scenario]
ScenarioLike = Scenario | str | os.PathLike[str] | ScenarioFactory
PROCEDURAL = "procedural"


class ScenarioSource:
    """Resolves the ``scenario`` argument of the environments.

    * a ``Scenario`` object: validated with ``dsbp_env.validate_scenario`` (a start inside an
      obstacle, overlapping starts, ... raise a ValueError naming the field);
    * a built-in name, ``"procedural:N:M:SEED"`` or a path to a JSON file: loaded once with
      ``dsbp_env.load_scenario`` (its errors name the problem);
    * ``"procedural"``: a new ``procedural_scenario(config.n_vehicles, config.n_obstacles,
      seed)`` at every reset, the seed drawn from the env's ``np_random``;
    * a callable ``factory(rng: np.random.Generator) -> Scenario``: called at every reset with
      the env's ``np_random``; it must always return ``len(possible_agents)`` cars.

    ``template`` is the scenario that fixes the agents and spaces: the fixed scenario, or for
    drawn scenarios the one the factory returns for ``np.random.default_rng(0)``. The template is
    validated; later draws of a callable factory are not (``procedural_scenario`` validates its
    own output), to keep resets cheap.
    """

    def __init__(self, scenario: ScenarioLike, config: EnvConfig) -> None:
        self.fixed: Scenario | None = None
        self.factory: ScenarioFactory | None = None
        if isinstance(scenario, Scenario):
            self.fixed = validate_scenario(scenario)
        elif isinstance(scenario, str) and scenario == PROCEDURAL:
            self.factory = ProceduralFactory(config.n_vehicles, config.n_obstacles)
        elif isinstance(scenario, str | os.PathLike):
            self.fixed = load_scenario(scenario)
        elif callable(scenario):
            self.factory = scenario
        else:
            raise ScenarioError(
                "scenario must be a built-in name, 'procedural', a path to a .json file, a "
                f"Scenario or a callable rng -> Scenario, got {type(scenario).__name__}"
            )
        self.template = (
            self.fixed
            if self.fixed is not None
            else validate_scenario(self._call(np.random.default_rng(0)))
        )
        self.name = (
            self.template.name
            if self.fixed is not None
            else (
                PROCEDURAL
                if isinstance(scenario, str)
                else getattr(scenario, "__name__", "factory")
            )
        )

    @property
    def is_drawn(self) -> bool:
        """Whether every reset draws a new scenario."""
        return self.factory is not None

    def draw(self, rng: np.random.Generator) -> Scenario:
        """The scenario of the next episode (the fixed one, or a new draw from ``rng``)."""
        if self.fixed is not None:
            return self.fixed
        scenario = self._call(rng)
        n = self.template.n_vehicles
        if scenario.n_vehicles != n:
            raise ScenarioError(
                f"scenario factory {self.name!r} returned {scenario.n_vehicles} cars, but the "
                f"env's possible_agents are fixed at {n}; return the same number every time"
            )
        return scenario

    def _call(self, rng: np.random.Generator) -> Scenario:
        assert self.factory is not None
        scenario = self.factory(rng)
        if not isinstance(scenario, Scenario):
            raise ScenarioError(
                f"scenario factory must return a dsbp_env.Scenario, got {type(scenario).__name__}"
            )
        return scenario


@dataclass(frozen=True)
class ProceduralFactory:
    """The ``"procedural"`` scenario source: ``procedural_scenario(n_vehicles, n_obstacles,
    seed)`` with the seed drawn from the env's generator. A module-level class (not a closure)
    so that envs built on it pickle."""

    n_vehicles: int
    n_obstacles: int
    __name__ = PROCEDURAL

    def __call__(self, rng: np.random.Generator) -> Scenario:

        return procedural_scenario(self.n_vehicles, self.n_obstacles, int(rng.integers(2**31 - 1)))
