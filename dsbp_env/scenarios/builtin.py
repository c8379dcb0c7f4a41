"""The built-in scenarios, shipped as JSON files in ``dsbp_env/scenarios/data/`` (this module
supplies their names and text; :func:`dsbp_env.scenarios.io.builtin_scenario` parses them).

Single-car road maps for the paper's IRRT study (about 100 m × 100 m, nominal speed 8–10 m/s):

- ``open_field``: five scattered blocks between the start and the goal.
- ``slalom``: three staggered walls the car weaves between.
- ``bug_trap``: a non-convex U-shaped trap that opens towards the start; the goal lies behind it.
- ``maze``: a switchback of two long walls (two U-turns) with stubs to weave around.
- ``corridor``: a winding 14 m wide corridor between two non-convex walls.

Multi-car scenarios (the paper's two plus a junction): routes cross or share a passage and the
cars arrive at the conflict at about the same time, so they collide unless timed:

- ``obstacle_rich`` (2 cars): crossing routes through a field of ten polygons.
- ``narrow_passage`` (2 cars): both cars must cross one 8 m gap in a wall, along an X.
- ``intersection`` (4 cars): four cars go straight across a 4-way junction of 16 m roads.
"""

from __future__ import annotations

from importlib import resources

from dsbp_env.errors import ScenarioError

BUILTIN_SCENARIOS: tuple[str, ...] = (
    "open_field",
    "slalom",
    "bug_trap",
    "maze",
    "corridor",
    "obstacle_rich",
    "narrow_passage",
    "intersection",
)
SINGLE_CAR_SCENARIOS: tuple[str, ...] = BUILTIN_SCENARIOS[:5]
MULTI_CAR_SCENARIOS: tuple[str, ...] = BUILTIN_SCENARIOS[5:]


def builtin_text(name: str) -> str:
    """The JSON text of a built-in scenario."""
    if name not in BUILTIN_SCENARIOS:
        raise ScenarioError(
            f"unknown built-in scenario {name!r}; valid: {', '.join(BUILTIN_SCENARIOS)}"
        )
    return (resources.files("dsbp_env.scenarios") / "data" / f"{name}.json").read_text("utf-8")
