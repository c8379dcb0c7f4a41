"""The seed check shared by the environments' ``reset``."""

from __future__ import annotations

import numbers
from typing import Any


def checked_seed(seed: Any) -> int | None:
    """``seed`` as a plain ``int`` (NumPy integers included) or None; anything else, or a
    negative value, raises ``ValueError`` naming it (Gymnasium's own check rejects
    ``np.int64``)."""
    if seed is None:
        return None
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral):
        raise ValueError(
            f"seed must be None or an int >= 0, got {type(seed).__name__} {str(seed)[:40]}"
        )
    if seed < 0:
        raise ValueError(f"seed must be None or an int >= 0, got {int(seed)}")
    return int(seed)
