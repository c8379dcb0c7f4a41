"""The deprecated constructor forms of the planners (``Planner(config)`` without a space)."""

from __future__ import annotations

import warnings
from typing import Any


def legacy_space_and_config(
    planner: str, space: Any, config: Any, space_type: type, config_type: type, usage: str
) -> tuple[Any, Any]:
    """``(space, config)`` of a planner constructor called as ``Planner(space, config)``.

    A first argument that is not a ``space_type`` is the deprecated form: a ``config_type``
    there is the old positional config (a ``DeprecationWarning`` names ``usage``), ``None``
    means "no space", anything else is a TypeError naming the planner.
    """
    if isinstance(space, space_type):
        return space, config
    if isinstance(space, config_type):
        config, space = space, None
    elif space is not None:
        raise TypeError(f"{planner} needs a {space_type.__name__}, got {type(space).__name__}")
    warnings.warn(
        f"{planner}() without a {space_type.__name__} is deprecated; use {usage}",
        DeprecationWarning,
        stacklevel=3,
    )
    return None, config
