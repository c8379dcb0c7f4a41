"""The library's domain errors: one exception type per kind of bad input.

Every message is one line that names the offending field (``vehicles[1].start: ...``,
``EnvConfig.substep: ...``). Both are ``ValueError`` subclasses, so ``except ValueError`` catches
them; a config value of the wrong type raises :class:`ConfigTypeError`, a ``ConfigError`` that is
also a ``TypeError``.
"""

from __future__ import annotations

MESSAGE_LIMIT = 1000  # characters of an error message printed on one line
NAME_LIMIT = 300  # characters of a user-given name or path quoted in a message


def short(text: object, limit: int = NAME_LIMIT) -> str:
    """``repr(text)`` of a user-given name or path, cut to about ``limit`` characters (with the
    length when cut)."""
    s = repr(text) if isinstance(text, str) else repr(str(text))
    if len(s) <= limit:
        return s
    return f"{s[: limit - 1]}…' ({len(str(text))} characters)"


def one_line(text: object, limit: int = MESSAGE_LIMIT) -> str:
    """``text`` on one line (line breaks as ``\\n``), cut to about ``limit`` characters."""
    s = str(text).replace("\r", "\\r").replace("\n", "\\n")
    if len(s) <= limit:
        return s
    return f"{s[:limit]}… ({len(s) - limit} more characters)"


def short_repr(value: object, limit: int = 60) -> str:
    """``repr(value)`` on one line, cut to about ``limit`` characters (for error messages)."""
    text = repr(value).replace("\n", "\\n")
    return text if len(text) <= limit else f"{text[:limit]}... ({len(text)} characters)"


class ScenarioError(ValueError):
    """A scenario (JSON file, dict or ``Scenario`` object) is invalid."""


class ConfigError(ValueError):
    """A configuration value (``EnvConfig``, ``VehicleParams``, a planner config ...) is invalid."""


class ConfigTypeError(ConfigError, TypeError):
    """A configuration value has the wrong type (a ``ConfigError`` and a ``TypeError``)."""


class NonPhysicalStateError(ValueError):
    """The simulation reached a non-physical state (non-finite values or runaway speed).

    Raised by the parallel environment instead of scoring such a step. Its cause is the
    settings (integrator, substep or vehicle parameters), hence a ``ValueError``: command-line
    tools report it as bad input, in one line.
    """
