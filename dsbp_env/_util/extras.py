"""Optional extras: import a module that needs one, or say which extra to install."""

from __future__ import annotations

import importlib
from types import ModuleType

from gymnasium.error import DependencyNotInstalled


def require(module: str, extra: str, *, what: str | None = None) -> ModuleType:
    """``import module``; when a package it needs is missing, a ``DependencyNotInstalled``
    (Gymnasium's) saying ``install the EXTRA extra: pip install 'dsbp[EXTRA]'``.

    ``what`` names the feature in the message (default: the module).
    """
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        missing = getattr(exc, "name", None) or str(exc)
        raise DependencyNotInstalled(
            f"{what or module} needs {missing}, which is not installed: install the {extra} "
            f"extra (pip install 'dsbp[{extra}]')") from exc
