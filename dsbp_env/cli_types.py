"""Deprecated alias: the argument types are in :mod:`agents.cli.types`, the message helpers
``short`` and ``one_line`` in :mod:`dsbp_env.errors`."""

import warnings

from dsbp_env._util.argtypes import MAX_SEED, float_in, int_in, seed_arg  # noqa: F401
from dsbp_env.errors import one_line, short  # noqa: F401

warnings.warn(
    "dsbp_env.cli_types is deprecated; use agents.cli.types (argument types) and "
    "dsbp_env.errors (short, one_line)",
    DeprecationWarning,
    stacklevel=2,
)
