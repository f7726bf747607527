"""Brute-force references for the sampler tests, independent of prsr's own code.

Worlds are (n, n) bool matrices, or integer codes with one bit per ordered pair
(``edge_bit``) for the exhaustive move-graph checks.
"""

from __future__ import annotations

from functools import cache
from itertools import combinations

import numpy as np


def is_transitive(W: np.ndarray) -> bool:
    """Loop-based check over distinct triples: i -> k -> j implies i -> j."""
    n = W.shape[0]
    for i in range(n):
        for k in range(n):
            if k != i and W[i, k]:
                for j in range(n):
                    if j != i and j != k and W[k, j] and not W[i, j]:
                        return False
    return True


@cache
def inserted_worlds(n: int) -> np.ndarray:
    """All preorders on n objects: insert object x with every (L, U), keep the transitive.

    Vectorised over worlds with successor bit masks; fine up to n = 6 (209527 worlds).
    """
    succ = np.zeros((1, 0), dtype=np.int64)  # (worlds, objects) successor masks
    for x in range(n):
        q = succ.shape[0]
        subsets = np.arange(1 << x)
        L = np.repeat(subsets, 1 << x)  # objects supporting x
        U = np.tile(subsets, 1 << x)  # objects x supports
        ok = np.ones((q, L.size), dtype=bool)
        for k in range(x):
            sk = succ[:, k][:, None]
            k_in_L = ((L >> k) & 1).astype(bool)[None, :]
            k_in_U = ((U >> k) & 1).astype(bool)[None, :]
            # old edge k -> j with j in L forces k in L; j -> k with j in U forces k in U
            ok &= ~((sk & L[None, :]) != 0) | k_in_L
            pred_k = np.zeros(q, dtype=np.int64)
            for j in range(x):
                pred_k |= ((succ[:, j] >> k) & 1) << j
            ok &= ~((pred_k[:, None] & U[None, :]) != 0) | k_in_U
            # k in L and u in U (u != k) needs k -> u
            ok &= ~k_in_L | ((U[None, :] & ~sk & ~(1 << k)) == 0)
        w, c = np.nonzero(ok)
        new = np.zeros((w.size, x + 1), dtype=np.int64)
        new[:, :x] = succ[w] | (((L[c][:, None] >> np.arange(x)[None, :]) & 1) << x)
        new[:, x] = U[c]
        succ = new
    bits = (succ[:, :, None] >> np.arange(n)[None, None, :]) & 1
    return bits.astype(bool)


def brute_marginals(P, worlds: np.ndarray) -> np.ndarray:
    """Posterior marginals: product-of-Bernoullis weights over the given consistent worlds."""
    P = np.asarray(P, dtype=float)
    n = P.shape[0]
    off = ~np.eye(n, dtype=bool)
    f = np.where(worlds, P, 1.0 - P)[:, off]
    w = f.prod(axis=1)
    w = w / w.sum()
    return np.einsum("k,kij->ij", w, worlds.astype(float))


def brute_mass(P, worlds: np.ndarray) -> float:
    """Total prior mass of the consistent worlds (the rejection sampler's acceptance rate)."""
    P = np.asarray(P, dtype=float)
    off = ~np.eye(P.shape[0], dtype=bool)
    return float(np.where(worlds, P, 1.0 - P)[:, off].prod(axis=1).sum())


# ---------------------------------------------------------------- integer-coded worlds


def edge_bit(n: int, i: int, j: int) -> int:
    return 1 << (i * (n - 1) + (j if j < i else j - 1))


def encode(worlds: np.ndarray) -> np.ndarray:
    n = worlds.shape[-1]
    codes = np.zeros(worlds.shape[0], dtype=np.int64)
    for i in range(n):
        for j in range(n):
            if i != j:
                codes |= worlds[:, i, j].astype(np.int64) * edge_bit(n, i, j)
    return codes


def decode(code: int, n: int) -> np.ndarray:
    W = np.zeros((n, n), dtype=bool)
    for i in range(n):
        for j in range(n):
            if i != j:
                W[i, j] = bool(code & edge_bit(n, i, j))
    return W


def _block_bits(n: int, A, B) -> int:
    return sum(edge_bit(n, a, b) for a in A for b in B if a != b)


def _classes(W: np.ndarray) -> list[frozenset]:
    n = W.shape[0]
    seen, out = set(), []
    for x in range(n):
        if x not in seen:
            K = frozenset([x] + [y for y in range(n) if W[x, y] and W[y, x]])
            seen |= K
            out.append(K)
    return out


def _subset_bits(n: int, out: list[int], K, into: bool) -> np.ndarray:
    """Edge bits for every subset S of ``out`` (bit t of the index = out[t] in S):
    all edges S -> K if ``into``, else K -> S."""
    bits = np.zeros(1 << len(out), dtype=np.int64)
    for t, k in enumerate(out):
        b = _block_bits(n, [k], K) if into else _block_bits(n, K, [k])
        bits[np.arange(bits.size) & (1 << t) != 0] |= b
    return bits


def move_graph(n: int, codes: np.ndarray, moves: set[str]):
    """Sparse adjacency of the support under the given move types, by their definitions.

    ``codes`` are the worlds of the support (positive probability); a move
    counts only if it lands in the support.  Moves: "flip" (one edge),
    "merge" (two classes into one, and a class split in two parts that are
    incomparable or one below the other), "class" (a class of two or
    more objects re-placed with disjoint L and U), "node" (one object re-placed anywhere).
    Returns a scipy CSR matrix over the indices of ``codes``.
    """
    from scipy.sparse import csr_matrix

    codes = np.asarray(codes, dtype=np.int64)
    index = np.full(1 << (n * (n - 1)), -1, dtype=np.int64)
    index[codes] = np.arange(codes.size)
    rows, cols = [], []

    def add(src: int, targets: np.ndarray) -> None:
        dst = index[targets]
        dst = dst[dst >= 0]
        rows.append(np.full(dst.size, src))
        cols.append(dst)

    flips = np.array([edge_bit(n, i, j) for i in range(n) for j in range(n) if i != j])
    tables = {}
    for src, code in enumerate(codes):
        code = int(code)
        if "flip" in moves:
            add(src, code ^ flips)
        W = decode(code, n)
        classes = _classes(W)
        if "merge" in moves:
            merged = [
                code | _block_bits(n, A, B) | _block_bits(n, B, A)
                for A, B in combinations(classes, 2)
            ]
            split = []
            for C in classes:
                members = sorted(C)
                for r in range(1, len(members)):
                    for X in combinations(members, r):
                        Y = [y for y in members if y not in X]
                        xy, yx = _block_bits(n, X, Y), _block_bits(n, Y, X)
                        split += [code & ~(xy | yx), code & ~yx, code & ~xy]
            add(src, np.array(merged + split, dtype=np.int64))
        blocks = [(K, False) for K in classes if len(K) > 1] if "class" in moves else []
        if "node" in moves:
            blocks += [(frozenset([x]), True) for x in range(n)]
        for K, joint in blocks:
            out = [k for k in range(n) if k not in K]
            key = (K, joint)
            if key not in tables:
                Lb = _subset_bits(n, out, K, True)
                Ub = _subset_bits(n, out, K, False)
                grid = Lb[:, None] | Ub[None, :]
                s = np.arange(Lb.size)
                allowed = (
                    np.ones(grid.shape, dtype=bool) if joint else (s[:, None] & s[None, :]) == 0
                )
                tables[key] = (grid[allowed], _block_bits(n, out, K) | _block_bits(n, K, out))
            grid, clear = tables[key]
            add(src, (code & ~clear) | grid)
    rows = np.concatenate(rows) if rows else np.zeros(0, dtype=np.int64)
    cols = np.concatenate(cols) if cols else np.zeros(0, dtype=np.int64)
    keep = rows != cols
    return csr_matrix((np.ones(keep.sum()), (rows[keep], cols[keep])), shape=(codes.size,) * 2)


def reachable_from(graph, start: int) -> np.ndarray:
    """Indices reachable from ``start`` along directed moves (breadth-first search)."""
    from scipy.sparse.csgraph import breadth_first_order

    return breadth_first_order(graph, start, directed=True, return_predecessors=False)


def support_codes(P, worlds: np.ndarray) -> np.ndarray:
    """Codes of the consistent worlds compatible with P's hard 0/1 evidence."""
    P = np.asarray(P, dtype=float)
    n = P.shape[0]
    off = ~np.eye(n, dtype=bool)
    ok = ~np.any((worlds & (P == 0.0) & off) | (~worlds & (P == 1.0) & off), axis=(1, 2))
    return encode(worlds[ok])


def is_module(W: np.ndarray, S) -> bool:
    """Every object outside S supports all of S or none, and is supported by all or none."""
    S = list(S)
    for k in range(W.shape[0]):
        if k not in S and (len(set(W[k, S])) > 1 or len(set(W[S, k])) > 1):
            return False
    return True


def smallest_module(W: np.ndarray, u: int, v: int) -> frozenset:
    """Intersection of every module containing u and v, by enumerating all subsets."""
    n = W.shape[0]
    best = frozenset(range(n))
    rest = [k for k in range(n) if k not in (u, v)]
    for r in range(len(rest) + 1):
        for extra in combinations(rest, r):
            S = frozenset((u, v, *extra))
            if is_module(W, S):
                best &= S
    return best


def reversed_inside(W: np.ndarray, S) -> np.ndarray:
    """W with every relation between members of S transposed."""
    S = sorted(S)
    out = W.copy()
    out[np.ix_(S, S)] = W[np.ix_(S, S)].T
    return out
