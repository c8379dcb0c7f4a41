"""``require(module, extra)`` for the client libraries: the packages' one mechanism for optional
extras (``dsbp_env._util.extras.require``), which raises Gymnasium's ``DependencyNotInstalled``
naming the dsbp extra to install (the README's "Use with..." table gives the tested versions)."""

from __future__ import annotations

from dsbp_env._util.extras import require

__all__ = ["require"]
