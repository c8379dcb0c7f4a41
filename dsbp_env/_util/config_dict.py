"""The key check shared by every configuration dataclass's ``from_dict``."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import fields
from typing import Any

from dsbp_env.errors import ConfigError, short_repr


def checked_config_dict(
    cls: type, data: Any, where: str | None = None, *, noun: str = "key"
) -> dict[str, Any]:
    """A copy of ``data`` after checking it is a dict whose keys are fields of dataclass ``cls``.

    A non-mapping or unknown keys raise a :class:`~dsbp_env.errors.ConfigError` naming them and
    the valid ones, prefixed with ``where`` (default: the class name), e.g.
    ``"VTConfig: unknown key(s) ['dtt']; valid: ['dt', ...]"``.
    """
    where = cls.__name__ if where is None else where
    if not isinstance(data, Mapping):
        raise ConfigError(f"{where} must be a dict, got {type(data).__name__}")
    known = [f.name for f in fields(cls)]
    unknown = sorted((k for k in data if k not in known), key=repr)
    if unknown:
        raise ConfigError(f"{where}: unknown {noun}(s) {short_repr(unknown)}; valid: {known}")
    return dict(data)
