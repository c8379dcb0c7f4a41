"""Zero-filled arrays whose memory the OS maps on first touch, one small page at a time.

NumPy asks Linux for transparent huge pages for arrays of 4 MB and more
(``madvise(MADV_HUGEPAGE)``), so the first write into each fresh 2 MB of such an array costs one
huge-page fault. On a virtual machine that backs its memory lazily that fault took about 30 ms
(measured: every 16th tile of a 1 km map's distance field, and most of a 1.6 x 10^7-cell X_obs
grid's first build), a pause inside one numpy call that no deadline check can split. An
anonymous memory map is zero-filled by the OS and not advised, so each first write costs one
4 KB page fault, spread over the writes (and over the chunks between deadline checks).
"""

from __future__ import annotations

import mmap

import numpy as np
from numpy.typing import DTypeLike, NDArray

MIN_MAPPED_BYTES = 4 << 20  # smaller arrays: np.zeros (NumPy advises no huge pages for them)


def lazy_zeros(shape: int | tuple[int, ...], dtype: DTypeLike = np.float64) -> NDArray:
    """``np.zeros(shape, dtype)``, in an anonymous memory map from ``MIN_MAPPED_BYTES`` on."""
    dt = np.dtype(dtype)
    dims = (shape,) if isinstance(shape, int) else tuple(shape)
    n_bytes = int(np.prod(dims, dtype=np.int64)) * dt.itemsize
    if n_bytes < MIN_MAPPED_BYTES:
        return np.zeros(dims, dtype=dt)
    return np.frombuffer(mmap.mmap(-1, n_bytes), dtype=dt).reshape(dims)
