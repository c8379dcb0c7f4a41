"""Butcher tableaus satisfy exactly the order conditions of their stated order (rooted trees)."""

from __future__ import annotations

import math
from functools import cache

import numpy as np
import pytest

from dsbp_env.integrators import TABLEAUS, ButcherTableau
from dsbp_env.integrators.tableaus import DOPRI5

Tree = tuple  # a rooted tree: the sorted tuple of its children's trees


def _canonical(children: tuple[Tree, ...]) -> Tree:
    return tuple(sorted(children, key=repr))


def _grow(tree: Tree) -> set[Tree]:
    """Trees with one more vertex: a new leaf under the root or under any descendant."""
    out = {_canonical((*tree, ()))}
    for i, child in enumerate(tree):
        for grown in _grow(child):
            out.add(_canonical((*tree[:i], grown, *tree[i + 1 :])))
    return out


@cache
def trees(order: int) -> frozenset[Tree]:
    if order == 1:
        return frozenset({()})
    return frozenset(g for t in trees(order - 1) for g in _grow(t))


def _size(t: Tree) -> int:
    return 1 + sum(_size(c) for c in t)


def _gamma(t: Tree) -> int:
    return _size(t) * math.prod(_gamma(c) for c in t)


def _psi(tab: ButcherTableau, t: Tree, b: np.ndarray) -> float:
    def stage_vec(tree: Tree) -> np.ndarray:
        v = np.ones(tab.stages)
        for c in tree:
            v = v * (tab.a @ stage_vec(c))
        return v

    return float(b @ stage_vec(t))


def test_tree_counts() -> None:
    assert [len(trees(n)) for n in range(1, 8)] == [1, 1, 2, 4, 9, 20, 48]


def _satisfied(tab: ButcherTableau, order: int, b: np.ndarray) -> bool:
    return all(abs(_psi(tab, t, b) - 1.0 / _gamma(t)) < 1e-12 for t in trees(order))


@pytest.mark.parametrize("name", sorted(TABLEAUS))
def test_order_conditions(name: str) -> None:
    tab = TABLEAUS[name]
    assert np.allclose(tab.a.sum(axis=1), tab.c)
    assert np.allclose(np.triu(tab.a), 0.0), "explicit tableaus are strictly lower triangular"
    for p in range(1, tab.order + 1):
        assert _satisfied(tab, p, tab.b), f"{name} fails an order-{p} condition"
    assert not _satisfied(tab, tab.order + 1, tab.b), f"{name} is of higher order than stated"


def test_dopri5_embedded_is_fourth_order() -> None:
    assert DOPRI5.b_err is not None
    for p in range(1, 5):
        assert _satisfied(DOPRI5, p, DOPRI5.b_err)
    assert not _satisfied(DOPRI5, 5, DOPRI5.b_err)
    assert np.allclose(DOPRI5.a[6], DOPRI5.b), "first-same-as-last"


@pytest.mark.parametrize("name", sorted(TABLEAUS))
def test_stability_function_is_taylor_to_order(name: str) -> None:
    tab = TABLEAUS[name]
    z = 0.05 + 0.02j
    taylor = sum(z**k / math.factorial(k) for k in range(tab.order + 1))
    assert abs(tab.stability_function(z) - taylor) < 10 * abs(z) ** (tab.order + 1)
    assert abs(tab.stability_function(z) - np.exp(z)) < abs(z) ** (tab.order + 1)
