"""Enumeration of the consistent worlds: the preorders on n labelled objects.

A world (an assignment to the n(n-1) support variables) is consistent when it
is transitive over distinct triples.  Adding the diagonal makes it reflexive, so
the consistent worlds are exactly the preorders on n labelled objects, counted
by OEIS A000798: 1, 4, 29, 355, 6942, 209527, 9535241, 642779354 for n = 1..8.
The paper's Table I lists n = 3..6.

The enumeration builds worlds directly by inserting one object at a time
(see :mod:`prsr._exact_kernels`); it never filters the 2^(n(n-1)) assignments.
"""

from __future__ import annotations

from functools import cache

import numpy as np

from .._validation import check_positive_int
from ..exceptions import TooLargeError
from . import _exact_kernels as K

#: Largest n for which :func:`count_consistent_worlds` enumerates (642,779,354 worlds).
MAX_COUNT_N = K.MAX_N
#: Largest n for which :func:`consistent_worlds` materialises the worlds (9.5 M x n x n bools).
MAX_MATERIALISE_N = 7

_LOWBIT = K.lowbit_table()


def factor_tables(on: np.ndarray, off: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-object placement factors (private helper shared with :mod:`prsr.exact`).

    ``tin[x, S]`` is the product over i < x of ``on[i, x]`` if i is in the bit set S
    else ``off[i, x]``: the prior factor of the edges into x when L = S.
    ``tout[x, S]`` is the same for the edges out of x when U = S.
    """
    n = on.shape[0]
    width = 1 << max(n - 1, 0)
    tin = np.zeros((n, width))
    tout = np.zeros((n, width))
    for x in range(n):
        subsets = np.arange(1 << x)
        bits = ((subsets[:, None] >> np.arange(x)) & 1).astype(bool)
        tin[x, : 1 << x] = np.where(bits, on[:x, x], off[:x, x]).prod(axis=1)
        tout[x, : 1 << x] = np.where(bits, on[x, :x], off[x, :x]).prod(axis=1)
    return tin, tout


def enumerate_states(n_objects: int, tin: np.ndarray, tout: np.ndarray):
    """All worlds on the first ``n_objects`` objects of positive weight, as int64 masks.

    Returns ``(states, weights)``; weights are products of the factor tables.
    """
    states = np.zeros(1, dtype=np.int64)
    weights = np.ones(1)
    for x in range(n_objects):
        dummy_s = np.zeros(0, dtype=np.int64)
        dummy_w = np.zeros(0)
        count = K.expand_level(states, weights, x, tin, tout, _LOWBIT, dummy_s, dummy_w, False)
        new_s = np.empty(count, dtype=np.int64)
        new_w = np.empty(count)
        K.expand_level(states, weights, x, tin, tout, _LOWBIT, new_s, new_w, True)
        states, weights = new_s, new_w
    return states, weights


def _unit_tables(n: int):
    ones = np.ones((n, n))
    return factor_tables(ones, ones)


def count_consistent_worlds(n: int) -> int:
    """Number of consistent worlds (preorders) on n labelled objects.

    Counted by enumeration, up to ``n = 8``.

    Parameters
    ----------
    n : int
        Number of objects, 1 <= n <= 8.

    Returns
    -------
    int
        OEIS A000798(n); the paper's Table I gives n = 3..6.

    Examples
    --------
    >>> [count_consistent_worlds(n) for n in range(1, 6)]
    [1, 4, 29, 355, 6942]
    """
    n = check_positive_int(n, "n")
    if n > MAX_COUNT_N:
        raise TooLargeError(
            f"count_consistent_worlds enumerates the worlds and stops at n = {MAX_COUNT_N} "
            f"(642,779,354 worlds); got n = {n}. The count grows super-exponentially "
            "(OEIS A000798)."
        )
    return _count(n)


@cache
def _count(n: int) -> int:
    if n == 1:
        return 1
    tin, tout = _unit_tables(n)
    states, weights = enumerate_states(n - 2, tin, tout)
    Z, _, _, _ = K.final_pass(states, weights, n, tin, tout, _LOWBIT)
    return round(Z)


def consistent_worlds(n: int) -> np.ndarray:
    """All consistent worlds on n objects, as a boolean array.

    Parameters
    ----------
    n : int
        Number of objects, 1 <= n <= 7.

    Returns
    -------
    worlds : ndarray of shape (q', n, n), bool
        ``worlds[w, i, j]`` is True when object i supports object j in world w;
        the diagonal is False.  The order is that of the insertion enumeration.

    Examples
    --------
    >>> W = consistent_worlds(3)
    >>> W.shape
    (29, 3, 3)
    """
    n = check_positive_int(n, "n")
    if n > MAX_MATERIALISE_N:
        raise TooLargeError(
            f"consistent_worlds materialises every world and stops at n = {MAX_MATERIALISE_N} "
            f"(9,535,241 worlds); got n = {n}. Use exact_posterior(P) for marginals up to "
            "n = 8, or sample_posterior(P) beyond."
        )
    tin, tout = _unit_tables(n)
    states, _ = enumerate_states(n, tin, tout)
    return states_as_worlds(states, n)


def states_as_worlds(states: np.ndarray, n: int) -> np.ndarray:
    """Unpack int64 world masks (bit ``8 i + j``) into a (q', n, n) bool array."""
    out = np.zeros((states.shape[0], n, n), dtype=np.bool_)
    K.states_to_worlds(states, n, out)
    return out
