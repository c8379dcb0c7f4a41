"""Deprecated alias of :mod:`dsbp_env._util.machine_info`, where this module moved."""

import warnings

from dsbp_env._util.machine_info import cpu_model, load_average, machine_info, machine_summary  # noqa: F401

warnings.warn(
    "dsbp_env.machine_info is deprecated; it moved to dsbp_env._util.machine_info",
    DeprecationWarning,
    stacklevel=2,
)
