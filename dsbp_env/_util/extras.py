"""Optional extras, the one lazy-import mechanism of the packages.

``require(module, extra)`` imports a module that needs an optional extra (torch, Ray, the MARL
libraries), or says which extra to install; ``lazy_extras`` gives a package the PEP 562
``__getattr__`` that resolves such names on first use. The packages' own modules are imported
eagerly; only these heavy optional extras (and pygame, and the compile steps) wait.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from types import ModuleType
from typing import Any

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
            f"extra (pip install 'dsbp[{extra}]')"
        ) from exc


def lazy_extras(
    package: str, table: Mapping[str, str], namespace: dict[str, Any]
) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """``(__getattr__, __dir__)`` for ``package``: ``table[name]`` is the module (which needs an
    optional extra) that defines ``name``; it is imported on first use and the value cached in
    ``namespace`` (the package's ``globals()``)."""

    def __getattr__(name: str) -> Any:
        module = table.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(module), name)
        namespace[name] = value
        return value

    def __dir__() -> list[str]:
        return sorted(set(namespace) | set(table))

    return __getattr__, __dir__
