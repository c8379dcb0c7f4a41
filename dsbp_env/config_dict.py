"""Deprecated alias of :mod:`dsbp_env._util.config_dict`, where this module moved."""

import warnings

from dsbp_env._util.config_dict import checked_config_dict  # noqa: F401

warnings.warn(
    "dsbp_env.config_dict is deprecated; it moved to dsbp_env._util.config_dict",
    DeprecationWarning,
    stacklevel=2,
)
