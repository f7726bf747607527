"""Brute-force references for the sampler tests (independent of prsr's own code)."""

from __future__ import annotations

from functools import lru_cache
from itertools import product

import numpy as np


def _is_transitive(W: np.ndarray) -> bool:
    n = W.shape[0]
    for i in range(n):
        for k in range(n):
            if k != i and W[i, k]:
                for j in range(n):
                    if j != i and j != k and W[k, j] and not W[i, j]:
                        return False
    return True


@lru_cache(maxsize=None)
def filtered_worlds(n: int) -> np.ndarray:
    """All 2^(n(n-1)) assignments filtered by a loop-based transitivity check (n <= 4)."""
    pairs = [(i, j) for i in range(n) for j in range(n) if i != j]
    out = []
    for bits in product((False, True), repeat=len(pairs)):
        W = np.zeros((n, n), dtype=bool)
        for (i, j), b in zip(pairs, bits):
            W[i, j] = b
        if _is_transitive(W):
            out.append(W)
    return np.array(out, dtype=bool).reshape(-1, n, n)


@lru_cache(maxsize=None)
def inserted_worlds(n: int) -> np.ndarray:
    """All preorders on n objects by inserting object x with a legal placement (L, U)."""
    worlds = [np.zeros((0, 0), dtype=bool)]
    for x in range(n):
        new = []
        for W in worlds:
            for L in product((False, True), repeat=x):
                for U in product((False, True), repeat=x):
                    V = np.zeros((x + 1, x + 1), dtype=bool)
                    V[:x, :x] = W
                    V[:x, x] = L
                    V[x, :x] = U
                    if _is_transitive(V):
                        new.append(V)
        worlds = new
    return np.array(worlds, dtype=bool).reshape(-1, n, n)


def brute_marginals(P, worlds: np.ndarray) -> np.ndarray:
    """Posterior marginals: product-of-Bernoullis weights over the given consistent worlds."""
    P = np.asarray(P, dtype=float)
    n = P.shape[0]
    off = ~np.eye(n, dtype=bool)
    f = np.where(worlds, P, 1.0 - P)[:, off]
    w = f.prod(axis=1)
    w = w / w.sum()
    return np.einsum("k,kij->ij", w, worlds.astype(float))
