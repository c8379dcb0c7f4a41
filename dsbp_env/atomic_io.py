"""Deprecated alias of :mod:`dsbp_env._util.atomic_io`, where this module moved."""

import warnings

from dsbp_env._util.atomic_io import (  # noqa: F401
    atomic_path,
    save_figure_atomic,
    write_bytes_atomic,
    write_text_atomic,
)

warnings.warn(
    "dsbp_env.atomic_io is deprecated; it moved to dsbp_env._util.atomic_io",
    DeprecationWarning,
    stacklevel=2,
)
