"""``lazy_zeros``: the same zeros as ``np.zeros``; large ones in an anonymous memory map."""

from __future__ import annotations

import mmap
import pickle

import numpy as np
import pytest

from planners.lazy_memory import MIN_MAPPED_BYTES, lazy_zeros


@pytest.mark.parametrize(
    ("shape", "dtype"), [((3, 4), bool), (7, np.int16), ((2, 1100, 1000), np.float64)]
)
def test_lazy_zeros_are_writable_zeros(shape: tuple[int, ...], dtype: type) -> None:
    a = lazy_zeros(shape, dtype)
    ref = np.zeros(shape, dtype)
    assert a.shape == ref.shape and a.dtype == ref.dtype and not a.any()
    a[(0,) * a.ndim] = 1
    assert a.sum() == 1
    owner = a
    while isinstance(owner, np.ndarray) and owner.base is not None:
        owner = owner.base
    owner = owner.obj if isinstance(owner, memoryview) else owner
    assert isinstance(owner, mmap.mmap) == (ref.nbytes >= MIN_MAPPED_BYTES)
    b = pickle.loads(pickle.dumps(a))  # a copy that outlives the map
    del a
    assert b.sum() == 1
