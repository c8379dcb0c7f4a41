"""Import an optional library, or raise ``DependencyNotInstalled`` naming the dsbp extra."""

from __future__ import annotations

import importlib
from types import ModuleType


def require(module: str, extra: str) -> ModuleType:
    """``import module``; if it is missing, a ``DependencyNotInstalled`` naming ``extra``."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        from gymnasium.error import DependencyNotInstalled

        raise DependencyNotInstalled(
            f"{module} cannot be imported ({exc}); install the extra: pip install 'dsbp[{extra}]' "
            "(see the README, 'Use with...', for the tested versions)"
        ) from exc
