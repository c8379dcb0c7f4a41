"""Deprecated alias of :mod:`dsbp_env._util.progress`, where this module moved."""

import warnings

from dsbp_env._util.progress import progress_bar  # noqa: F401

warnings.warn(
    "dsbp_env.progress is deprecated; it moved to dsbp_env._util.progress",
    DeprecationWarning,
    stacklevel=2,
)
