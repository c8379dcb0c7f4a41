"""The ``--scenario`` arguments of ``dsbp evaluate``: one scenario, or a set of procedural ones.

=================================================== =============================================
argument                                            scenarios (one table row)
=================================================== =============================================
``narrow_passage`` (any built-in name)              that built-in scenario
``path/to/file.json``                               the scenario in that file
``procedural:N_VEHICLES:N_OBSTACLES:SEED``          one procedural scenario (``load_scenario``)
``procedural:N``                                    N procedural scenarios, seeds 0 … N-1, with
                                                    2 cars and 10 obstacles (the distribution the
                                                    RL baselines train on)
``procedural:N:cars=C:obstacles=O:seed=S``          N procedural scenarios with C cars, O
                                                    obstacles, seeds S … S+N-1 (any subset of the
                                                    keys, in any order)
``heldout2``, ``heldout4``, ``heldout8``            the 100 frozen held-out procedural maps with
                                                    2, 4 or 8 cars (``agents.evaluation.heldout``)
=================================================== =============================================

A procedural set is ONE table row (group) named ``procedural<N>_c<C>_o<O>`` (plus ``_s<S>``
when S is not 0). ``--episodes`` counts the episodes of a row: episode ``e`` drives scenario
``e % N``, so ``--scenario procedural:50 --episodes 50`` drives each of the 50 scenarios once
(beside 50 seeded episodes of every built-in scenario in the same command). The scenarios do not
depend on the evaluation's ``--seed``, so runs with other seeds drive the same maps.
"""

from __future__ import annotations

import warnings
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, overload

from dsbp_env.envs.config import TRAINING_PROCEDURAL_SIZE
from dsbp_env.errors import short
from dsbp_env.scenarios.scenario import Scenario

PROCEDURAL_PREFIX = "procedural:"
PROCEDURAL_DEFAULTS: dict[str, int] = {
    "cars": TRAINING_PROCEDURAL_SIZE[0],
    "obstacles": TRAINING_PROCEDURAL_SIZE[1],
    "seed": 0,
}


class ProceduralScenarios(Sequence[Scenario]):
    """``count`` procedural scenarios with seeds ``seed … seed + count - 1``, made when first
    used (a few are cached), so a set of 100,000 costs nothing up front. Picklable."""

    _CACHE = 16

    def __init__(self, count: int, n_cars: int, obstacles: int, seed: int) -> None:
        self.count, self.n_cars, self.obstacles, self.seed = count, n_cars, obstacles, seed
        self._cache: OrderedDict[int, Scenario] = OrderedDict()

    @property
    def cars(self) -> int:
        """Deprecated alias of ``n_cars`` (the agents' name for the number of cars)."""
        warnings.warn(
            "ProceduralScenarios.cars is deprecated; use n_cars", DeprecationWarning, stacklevel=2
        )
        return self.n_cars

    def __len__(self) -> int:
        return self.count

    @overload
    def __getitem__(self, index: int) -> Scenario: ...
    @overload
    def __getitem__(self, index: slice) -> Sequence[Scenario]: ...

    def __getitem__(self, index: int | slice) -> Scenario | Sequence[Scenario]:
        if isinstance(index, slice):
            return [self[i] for i in range(*index.indices(self.count))]
        k = index + self.count if index < 0 else index
        if not 0 <= k < self.count:
            raise IndexError(f"procedural scenario {index} of {self.count}")
        if k not in self._cache:
            from dsbp_env.scenarios.procedural import procedural_scenario

            self._cache[k] = procedural_scenario(self.n_cars, self.obstacles, self.seed + k)
            while len(self._cache) > self._CACHE:
                self._cache.popitem(last=False)
        return self._cache[k]

    def __getstate__(self) -> dict[str, Any]:
        return {**self.__dict__, "_cache": OrderedDict()}

    def __repr__(self) -> str:
        return (
            f"ProceduralScenarios(count={self.count}, n_cars={self.n_cars}, "
            f"obstacles={self.obstacles}, seed={self.seed})"
        )


@dataclass(frozen=True)
class ScenarioGroup:
    """The scenarios of one ``--scenario`` argument (one row per policy in the tables)."""

    name: str  # row label
    spec: str  # the argument as given
    scenarios: Sequence[Scenario]  # a tuple, or ProceduralScenarios (made lazily)

    @property
    def n_cars(self) -> tuple[int, ...]:
        """Number of cars of each scenario."""
        return tuple(s.n_vehicles for s in self.scenarios)


def parse_procedural_set(spec: str) -> tuple[int, dict[str, int]] | None:
    """``(N, {"cars", "obstacles", "seed"})`` of a ``procedural:N[:key=value…]`` set, or None.

    Returns None for anything else (including the single-scenario form with three integers).
    A malformed set raises a ValueError naming the bad part.
    """
    if not spec.startswith(PROCEDURAL_PREFIX):
        return None
    parts = spec[len(PROCEDURAL_PREFIX) :].split(":")
    if len(parts) == 3 and all(p.strip().lstrip("-").isdigit() for p in parts):
        return None  # procedural:N_VEHICLES:N_OBSTACLES:SEED, one scenario
    try:
        count = int(parts[0])
    except ValueError:
        raise ValueError(
            f"scenario {spec!r}: 'procedural:N' needs an integer N of scenarios, got "
            f"{parts[0]!r} (or use 'procedural:N_VEHICLES:N_OBSTACLES:SEED' for one scenario)"
        ) from None
    if count < 1:
        raise ValueError(f"scenario {spec!r}: the number of procedural scenarios must be >= 1")
    options = dict(PROCEDURAL_DEFAULTS)
    for part in parts[1:]:
        key, sep, value = part.partition("=")
        key = key.strip()
        if not sep or key not in PROCEDURAL_DEFAULTS:
            raise ValueError(
                f"scenario {spec!r}: bad option {part!r}; use key=value with keys "
                f"{', '.join(PROCEDURAL_DEFAULTS)} (e.g. 'procedural:50:cars=4:obstacles=20')"
            )
        try:
            options[key] = int(value)
        except ValueError:
            raise ValueError(
                f"scenario {spec!r}: option {key!r} needs an integer, got {value!r}"
            ) from None
    low = {"cars": 1, "obstacles": 0, "seed": 0}
    for key, minimum in low.items():
        if options[key] < minimum:
            raise ValueError(f"scenario {spec!r}: {key} must be >= {minimum}, got {options[key]}")
    return count, options


def resolve_scenario(spec: str) -> ScenarioGroup:
    """The ``ScenarioGroup`` of one ``--scenario`` argument (module table)."""
    if not isinstance(spec, str) or not spec.strip():
        raise ValueError(
            f"a scenario must be a built-in name, a JSON file or 'procedural:N', got {spec!r}"
        )
    spec = spec.strip()
    from agents.evaluation.heldout import HELDOUT_SETS, load_heldout

    if spec in HELDOUT_SETS:
        return ScenarioGroup(spec, spec, load_heldout(spec))
    proc = parse_procedural_set(spec)
    if proc is not None:
        count, opt = proc
        scenarios = ProceduralScenarios(count, opt["cars"], opt["obstacles"], opt["seed"])
        name = f"procedural{count}_c{opt['cars']}_o{opt['obstacles']}"
        if opt["seed"]:
            name += f"_s{opt['seed']}"
        return ScenarioGroup(name, spec, scenarios)
    from dsbp_env.scenarios.io import load_scenario

    scenario = load_scenario(spec)
    return ScenarioGroup(scenario.name, spec, (scenario,))


def check_unique(groups: tuple[ScenarioGroup, ...]) -> tuple[ScenarioGroup, ...]:
    """``groups`` if there is at least one and no name is used twice, else a ValueError."""
    if not groups:
        raise ValueError("give at least one scenario (e.g. 'narrow_passage')")
    seen: dict[str, str] = {}
    for g in groups:
        if g.name in seen:
            raise ValueError(
                f"scenario {short(g.name)} is given twice ("
                f"{short(seen[g.name])} and {short(g.spec)}); give each once"
            )
        seen[g.name] = g.spec
    return groups
