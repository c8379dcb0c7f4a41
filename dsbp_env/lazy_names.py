"""Deprecated alias: ``lazy_attributes`` is :func:`dsbp_env._util.extras.lazy_extras`, kept for
the heavy optional extras only."""

import warnings

from dsbp_env._util.extras import lazy_extras as lazy_attributes  # noqa: F401

warnings.warn(
    "dsbp_env.lazy_names is deprecated; use dsbp_env._util.extras.lazy_extras",
    DeprecationWarning,
    stacklevel=2,
)
