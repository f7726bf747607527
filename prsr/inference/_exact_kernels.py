"""Numba kernels for exact enumeration of consistent worlds (private).

A world on the first k objects is an int64 bitmask with bit ``8 * i + j`` set
when object i supports object j (so n <= 8).  Objects are inserted one at a
time: a new object x is *placed* by L = {i : i -> x} and U = {u : x -> u}; the
result is transitive iff L is down-closed, U is up-closed and l -> u for every
l in L, u in U with l != u.  Every preorder on k + 1 objects arises from exactly
one preorder on k objects and one placement, so the enumeration visits each
consistent world once and never looks at an inconsistent one.

Per-state scratch tables (union of predecessors / successors over every subset
and the common-successor set C(L)) are filled by a subset DP, so testing
whether a subset is down- or up-closed is one table lookup.
"""

from __future__ import annotations

import types

import numpy as np
from numba import njit, prange

MAX_N = 8
NUM_CHUNKS = 64  # fixed, so the floating-point summation order is machine-independent


def lowbit_table() -> np.ndarray:
    """Index of the lowest set bit of every byte (entry 0 unused)."""
    t = np.zeros(256, dtype=np.int64)
    for s in range(1, 256):
        t[s] = (s & -s).bit_length() - 1
    return t


@njit(cache=True)
def _masks(R, k, succ, pred):
    for i in range(k):
        succ[i] = (R >> (8 * i)) & 0xFF
        pred[i] = 0
    for i in range(k):
        s = succ[i]
        for j in range(k):
            if (s >> j) & 1:
                pred[j] |= 1 << i


@njit(cache=True)
def _closure_tables(k, succ, pred, lowidx, predU, succU, common):
    predU[0] = 0
    succU[0] = 0
    common[0] = (1 << k) - 1
    for S in range(1, 1 << k):
        low = S & -S
        i = lowidx[S]
        rest = S ^ low
        predU[S] = predU[rest] | pred[i]
        succU[S] = succU[rest] | succ[i]
        common[S] = common[rest] & (succ[i] | low)


@njit(cache=True)
def _place(R, L, U, x):
    """World R with object x placed by (L, U)."""
    out = R | (U << (8 * x))
    m = L
    i = 0
    while m:
        if m & 1:
            out |= 1 << (8 * i + x)
        m >>= 1
        i += 1
    return out


@njit(cache=True)
def expand_level(states, weights, x, tin, tout, lowidx, out_states, out_weights, write):
    """Insert object x into every world of ``states``; return the number of children.

    With ``write`` False only counts (first pass); then fills ``out_*``.
    Children of zero weight (hard 0/1 evidence) are dropped.
    """
    k = x
    succ = np.zeros(MAX_N, dtype=np.int64)
    pred = np.zeros(MAX_N, dtype=np.int64)
    size = 1 << k
    predU = np.zeros(size, dtype=np.int64)
    succU = np.zeros(size, dtype=np.int64)
    common = np.zeros(size, dtype=np.int64)
    count = 0
    for s in range(states.shape[0]):
        R = states[s]
        _masks(R, k, succ, pred)
        _closure_tables(k, succ, pred, lowidx, predU, succU, common)
        for L in range(size):
            if predU[L] & ~L:
                continue
            fa = tin[x, L]
            if fa == 0.0:
                continue
            C = common[L]
            U = C
            while True:
                if (succU[U] & ~U) == 0:
                    fb = tout[x, U]
                    if fb != 0.0:
                        if write:
                            out_states[count] = _place(R, L, U, x)
                            out_weights[count] = weights[s] * fa * fb
                        count += 1
                if U == 0:
                    break
                U = (U - 1) & C
    return count


@njit(cache=True)
def _popcount(x):
    c = 0
    while x:
        x &= x - 1
        c += 1
    return c


def _final_pass(states, weights, n, tin, tout, lowidx):
    """Insert the last two objects into every world on n - 2 objects, summing as we go.

    Returns ``(Z, M, B, Z0)``: the total weight of all consistent worlds; for each
    edge (i, j), the total weight of the worlds containing it; for each object j,
    the total weight of the worlds in which j's cost (the number of objects it
    supports) is the minimum over all objects, ties counting for every tied
    object (``B``), and of those in which j's cost is 0 (``Z0``).  Edges present
    in a partial world get that world's weight times the total of its
    completions; no per-world arrays are allocated in the loop.

    For the costs, the last object x2 placed by (L2, U2) adds 1 to the cost of
    every object in L2 and has cost |U2|, so for a fixed L2 only the weight of the
    U2 of each size matters (``wb``): the minimum over the other objects depends
    on L2 alone.
    """
    k = n - 2
    x1 = n - 2
    x2 = n - 1
    num = states.shape[0]
    acc = np.zeros((NUM_CHUNKS, n, n))
    zacc = np.zeros(NUM_CHUNKS)
    bacc = np.zeros((NUM_CHUNKS, n))
    z0acc = np.zeros((NUM_CHUNKS, n))
    for c in prange(NUM_CHUNKS):
        lo = (num * c) // NUM_CHUNKS
        hi = (num * (c + 1)) // NUM_CHUNKS
        succ = np.zeros(MAX_N, dtype=np.int64)
        pred = np.zeros(MAX_N, dtype=np.int64)
        size1 = 1 << k
        size2 = 1 << (k + 1)
        predU1 = np.zeros(size1, dtype=np.int64)
        succU1 = np.zeros(size1, dtype=np.int64)
        common1 = np.zeros(size1, dtype=np.int64)
        predU2 = np.zeros(size2, dtype=np.int64)
        succU2 = np.zeros(size2, dtype=np.int64)
        common2 = np.zeros(size2, dtype=np.int64)
        in2 = np.zeros(n)
        out2 = np.zeros(n)
        best2 = np.zeros(n)
        zero2 = np.zeros(n)
        cost1 = np.zeros(n, dtype=np.int64)
        wb = np.zeros(n)
        z = 0.0
        for s in range(lo, hi):
            R = states[s]
            W = weights[s]
            _masks(R, k, succ, pred)
            _closure_tables(k, succ, pred, lowidx, predU1, succU1, common1)
            in2[:] = 0.0
            out2[:] = 0.0
            best2[:] = 0.0
            zero2[:] = 0.0
            T = 0.0
            for L1 in range(size1):
                if predU1[L1] & ~L1:
                    continue
                fa1 = tin[x1, L1]
                if fa1 == 0.0:
                    continue
                C1 = common1[L1]
                U1 = C1
                while True:
                    if (succU1[U1] & ~U1) == 0 and tout[x1, U1] != 0.0:
                        f1 = fa1 * tout[x1, U1]
                        R1 = _place(R, L1, U1, x1)
                        _masks(R1, k + 1, succ, pred)
                        # costs in R1; the objects of minimum cost and of the next one
                        minc = n
                        for i in range(k + 1):
                            cost1[i] = _popcount(succ[i])
                            if cost1[i] < minc:
                                minc = cost1[i]
                        mmin = 0
                        mnext = 0
                        for i in range(k + 1):
                            if cost1[i] == minc:
                                mmin |= 1 << i
                            elif cost1[i] == minc + 1:
                                mnext |= 1 << i
                        _closure_tables(k + 1, succ, pred, lowidx, predU2, succU2, common2)
                        S2 = 0.0
                        for L2 in range(size2):
                            if predU2[L2] & ~L2:
                                continue
                            fa2 = tin[x2, L2]
                            if fa2 == 0.0:
                                continue
                            C2 = common2[L2]
                            U2 = C2
                            sb = 0.0
                            wb[:] = 0.0
                            while True:
                                if (succU2[U2] & ~U2) == 0:
                                    fb2 = tout[x2, U2]
                                    if fb2 != 0.0:
                                        sb += fb2
                                        g = f1 * fa2 * fb2
                                        m = U2
                                        u = 0
                                        size = 0
                                        while m:
                                            if m & 1:
                                                out2[u] += g
                                                size += 1
                                            m >>= 1
                                            u += 1
                                        wb[size] += fb2
                                if U2 == 0:
                                    break
                                U2 = (U2 - 1) & C2
                            if sb != 0.0:
                                S2 += fa2 * sb
                                g = f1 * fa2 * sb
                                m = L2
                                i = 0
                                while m:
                                    if m & 1:
                                        in2[i] += g
                                    m >>= 1
                                    i += 1
                                # costs: c_i + [i in L2] for the old objects, |U2| for x2;
                                # tied the old objects of the lowest of them (low)
                                if mmin & ~L2:
                                    low = minc
                                    tied = mmin & ~L2
                                else:
                                    low = minc + 1
                                    tied = mmin | (mnext & ~L2)
                                below = 0.0  # weight of the U2 with |U2| <= low
                                for size in range(low + 1):
                                    below += wb[size]
                                gf = f1 * fa2
                                best2[x2] += gf * below
                                zero2[x2] += gf * wb[0]
                                above = sb - below + wb[low]  # weight of |U2| >= low
                                m = tied
                                i = 0
                                while m:
                                    if m & 1:
                                        best2[i] += gf * above
                                        if low == 0:
                                            zero2[i] += g
                                    m >>= 1
                                    i += 1
                        c1 = f1 * S2
                        T += c1
                        if c1 != 0.0:
                            wc = W * c1
                            m = L1
                            i = 0
                            while m:
                                if m & 1:
                                    acc[c, i, x1] += wc
                                m >>= 1
                                i += 1
                            m = U1
                            u = 0
                            while m:
                                if m & 1:
                                    acc[c, x1, u] += wc
                                m >>= 1
                                u += 1
                    if U1 == 0:
                        break
                    U1 = (U1 - 1) & C1
            if T != 0.0:
                wt = W * T
                z += wt
                for i in range(k):
                    si = (R >> (8 * i)) & 0xFF
                    j = 0
                    while si:
                        if si & 1:
                            acc[c, i, j] += wt
                        si >>= 1
                        j += 1
                for i in range(n):
                    acc[c, i, x2] += W * in2[i]
                    acc[c, x2, i] += W * out2[i]
                    bacc[c, i] += W * best2[i]
                    z0acc[c, i] += W * zero2[i]
        zacc[c] = z
    Z = 0.0
    M = np.zeros((n, n))
    B = np.zeros(n)
    Z0 = np.zeros(n)
    for c in range(NUM_CHUNKS):
        Z += zacc[c]
        M += acc[c]
        B += bacc[c]
        Z0 += z0acc[c]
    return Z, M, B, Z0


def _renamed(func, name: str):
    """A copy of ``func`` under another name.

    numba's on-disk cache is keyed by the function's qualified name, not by the
    compile options, so the serial and parallel builds of one function need two names
    (else one build's cached machine code is loaded for the other).
    """
    copy = types.FunctionType(func.__code__, func.__globals__, name, func.__defaults__)
    copy.__qualname__ = name
    return copy


# Threads pay off only when there are many partial worlds; for small n the serial
# build avoids thread start-up, which dominates (and suffers most) on a loaded machine.
final_pass_parallel = njit(parallel=True, cache=True)(_renamed(_final_pass, "final_pass_parallel"))
final_pass_serial = njit(cache=True)(_renamed(_final_pass, "final_pass_serial"))
PARALLEL_MIN_STATES = 5000


def final_pass(states, weights, n, tin, tout, lowidx):
    """:func:`_final_pass` on threads when there are enough partial worlds, else serially."""
    kernel = final_pass_parallel if states.shape[0] >= PARALLEL_MIN_STATES else final_pass_serial
    return kernel(states, weights, n, tin, tout, lowidx)


@njit(cache=True)
def states_to_worlds(states, n, out):
    """Unpack int64 world masks into a boolean (q', n, n) array."""
    for s in range(states.shape[0]):
        R = states[s]
        for i in range(n):
            row = (R >> (8 * i)) & 0xFF
            for j in range(n):
                out[s, i, j] = (row >> j) & 1


@njit(cache=True)
def filter_transitive_assignments(n, pairs_i, pairs_j, out_states, write):
    """The paper's way: test all 2^m assignments for path consistency (reference only)."""
    m = pairs_i.shape[0]
    adj = np.zeros((n, n), dtype=np.bool_)
    count = 0
    for a in range(1 << m):
        for e in range(m):
            adj[pairs_i[e], pairs_j[e]] = (a >> e) & 1
        ok = True
        for i in range(n):
            if not ok:
                break
            for j in range(n):
                if i == j or not adj[i, j]:
                    continue
                for kk in range(n):
                    if kk != i and kk != j and adj[j, kk] and not adj[i, kk]:
                        ok = False
                        break
                if not ok:
                    break
        if ok:
            if write:
                R = 0
                for e in range(m):
                    if (a >> e) & 1:
                        R |= 1 << (8 * pairs_i[e] + pairs_j[e])
                out_states[count] = R
            count += 1
    return count
