"""Numba kernels of the constrained sampler (private; see :mod:`prsr.mcmc` and docs/sampler.md).

A world on n <= 64 objects is held as two arrays of uint64 bit masks:
``succ[i]`` has bit j set when i supports j, ``pred[j]`` has bit i set when i
supports j (diagonal never stored).  Every state the kernels visit is
transitive; each move checks legality in O(1) word operations.

Randomness comes from one xoshiro256** generator per chain, seeded by the
caller from a ``numpy.random.Generator``, so results do not depend on how
the chains are spread over threads.  The kernels release the GIL
(``nogil``): :mod:`prsr.mcmc` runs one chain per Python thread, which
compiles several seconds faster than a numba ``prange`` (docs/benchmarks.md).

Kernel file, longer than the 400-line rule on purpose (issue 12): one cohesive numba
kernel file.  Every move of docs/sampler.md works on the same bit-mask world and
per-chain generator defined here, and its acceptance rule reads best next to the
primitives it uses; split, one chain's logic would sit in several files.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numba.extending import register_jitable

MAX_N = 64

_ONE = np.uint64(1)
_ZERO = np.uint64(0)
_LOG2 = math.log(2.0)
_LOG3 = math.log(3.0)

# Counter slots, one row per chain (the acceptance rates of prsr.mcmc).
GIBBS_FREE = 0  # single-edge updates where both values were legal
GIBBS_FLIP = 1  # ... of which changed the edge
MERGE_TRIED = 2  # twin merge proposals (u, v in different classes)
MERGE_VALID = 3  # ... of which the two classes were twins
MERGE_ACCEPTED = 4
SPLIT_TRIED = 5  # split proposals (u, v in the same class)
SPLIT_ACCEPTED = 6
CLASS_TRIED = 7  # whole-class reinsertion proposals
CLASS_ACCEPTED = 8
CLASS_MOVED = 9  # ... accepted with a placement different from the old one
NODE_TRIED = 10  # single-object reinsertion proposals
NODE_ACCEPTED = 11
NODE_MOVED = 12
REVERSE_TRIED = 13  # module reversal proposals with a module of two or more objects
REVERSE_CHANGED = 14  # ... of which the module had edges to reverse
REVERSE_ACCEPTED = 15
LOCAL_TRIED = 16  # local single-object reinsertion proposals (not among NODE_TRIED)
LOCAL_ACCEPTED = 17
LOCAL_MOVED = 18
NUM_COUNTERS = 19

# Move sets (bit flags) of the kernels.
MOVE_GIBBS = 1
MOVE_SPLIT_MERGE = 2
MOVE_CLASS = 4
MOVE_NODE = 8
MOVE_REVERSE = 16
MOVE_LOOKAHEAD = 32  # the reinsertions weigh their choices by the look-ahead (section 3)
MOVE_LOCAL = 64  # most single-object reinsertions only re-place the object's near objects
MOVES_FULL = MOVE_GIBBS | MOVE_SPLIT_MERGE | MOVE_CLASS | MOVE_NODE | MOVE_REVERSE | MOVE_LOCAL

#: With MOVE_LOCAL, the single-object reinsertions of a sweep's rounds r with
#: r % LOCAL_EVERY != 0 are local: object x keeps its relation to every object outside
#: ``near[x]`` (:func:`near_masks`) and re-places only the near ones, a walk over a few
#: objects instead of all n (docs/sampler.md, section 3); round 0 of every sweep, and
#: every LOCAL_EVERY-th after it, re-places x among all objects.  Any fixed near sets keep
#: detailed balance.  Near are the objects with P > PICK_LIKELY either way, and those
#: two likely steps away (P > LOCAL_LIKELY both, up or down): they are what x's likely
#: supports force along.  On the hard 40-box P of issue 14, 0.68x the time per sweep and
#: 1.15-1.23x the sweeps to R-hat <= 1.01 (docs/benchmarks.md, "Local single-object
#: reinsertions"); where every pair is likely (n = 64 at all-0.5, dense P) near is
#: everyone and the chains are those of before, bit for bit.
LOCAL_EVERY = 5
LOCAL_LIKELY = 0.5

#: The module reversal costs about a tenth of a sweep on a stacked 40-box P, where it is
#: never accepted (nor, nearly, on the hard P of issue 14), and is accepted often on
#: frustrated posteriors, whose modes it swaps.  The warm-up tries it on every sweep;
#: afterwards a run keeps doing so if at least REVERSE_USEFUL of the warm-up's reversal
#: proposals were accepted, and tries it on REVERSE_PROBABILITY of the sweeps otherwise.
#: The default 1 keeps it on every sweep (the chains of before this rule, bit for bit):
#: with 1/4 the hard P needed more doubling rounds in 19 of 29 paired runs that
#: differed, fewer in 10 (docs/benchmarks.md, parts 8 and 11), which costs more than
#: the sweeps save.
REVERSE_PROBABILITY = 1.0
REVERSE_USEFUL = 0.01


# How the kernels compile (docs/benchmarks.md, "Compilation (issue 14, 2026-12-24)").  numba
# compiles every function that another one calls on its own and links its code into the
# caller, where LLVM optimises it again, so a first decision pays for each function and for
# the size of what it links.  Hence: numba's inline="always" only on sweep, so that
# advance_chain and the tempered ladder take its body instead of linking a separate
# function; not on the small helpers, whose IR numba would copy and type again at every
# call site (LLVM inlines them all the same, and the warm sweep is as fast); no cfunc
# wrappers (for first-class function objects, never used); and the helpers (_helper),
# only ever called from other kernels, without a CPython wrapper.  Those are registered
# with register_jitable, not njit: a call from Python then runs the plain Python function
# (numba would jump to the missing wrapper and crash the interpreter).
_OPTIONS = dict(cache=True, no_cfunc_wrapper=True)
_kernel = njit(**_OPTIONS)
_helper = register_jitable(**_OPTIONS, no_cpython_wrapper=True)


#: The full kernel reinserts with the look-ahead (docs/sampler.md, section 3) where P has
#: transitivity conflicts: at least n pairs (a, c) with a likely path a -> b -> c (both
#: P > LOOKAHEAD_LIKELY) but P[a, c] < LOOKAHEAD_SMALL, and at least LOOKAHEAD_SHARE of the
#: off-diagonal P below LOOKAHEAD_SMALL.  There a likely support forces unlikely ones,
#: which the plain proposal ignores: the hard 40-box P of issue 14 (143-171 conflicts,
#: 92 % small), where the look-ahead halves the sweeps to R-hat <= 1.01.  It costs about a
#: third of a sweep, which stacked walls and the classifier's P of simulated containers
#: (no conflict; 81-90 % small), n = 64 at all-0.5 and the frustrated family (43 % small)
#: would pay for nothing (docs/benchmarks.md, "Look-ahead reinsertion").
LOOKAHEAD_LIKELY = 0.5
LOOKAHEAD_SMALL = 0.05
LOOKAHEAD_SHARE = 0.75


def lookahead_pays(P) -> bool:
    """Whether the full kernel reinserts with the look-ahead on this P (n, n)."""
    P = np.asarray(P, dtype=float)
    n = P.shape[0]
    off = ~np.eye(n, dtype=bool)
    small = (P < LOOKAHEAD_SMALL) & off
    if n < 3 or small.sum() < LOOKAHEAD_SHARE * n * (n - 1):
        return False
    likely = ((P > LOOKAHEAD_LIKELY) & off).astype(np.int64)
    return int(((likely @ likely > 0) & small).sum()) >= n


def lookahead_scratch(move_set, n):
    """The reinsertions' look-ahead scratch of one chain (2 n floats), or None when
    ``move_set`` has no MOVE_LOOKAHEAD: numba compiles the kernels once per type of it,
    and the plain kernel's without any of the look-ahead's code."""
    return np.empty(2 * n) if move_set & MOVE_LOOKAHEAD else None


#: The reinsertions pick their object x with probability proportional to
#: (1 + d_x) ** PICK_POWER, where d_x counts the ordered pairs (x, y) and (y, x) with
#: P > PICK_LIKELY, and never below PICK_FLOOR of the largest weight: the objects with
#: many uncertain relations, whose relations change together and mix slowest, are
#: reinserted more often, and none less than a tenth as often as the most favoured.  Any
#: fixed positive weights keep detailed balance (the reverse move picks the same object,
#: or the same class, with the same probability; docs/sampler.md, section 3).  Where
#: every object has the same d_x (n = 64 at all-0.5, dense or uniform P) x stays uniform,
#: with the draws of before bit for bit.  On the hard 40-box P of issue 14, 0.71x the
#: sweeps to R-hat <= 1.01 over 60 seeded runs, the longest run 0.59x, at about the same
#: cost per sweep; without the floor 0.68x but more runs chose another of matrix 2's
#: three nearly equal boxes (docs/benchmarks.md, "Reinsertions weighted by uncertain
#: pairs").  PICK_POWER 0: uniform.
PICK_LIKELY = 0.05
PICK_POWER = 3.0
PICK_FLOOR = 0.1


def pick_weights(P) -> np.ndarray:
    """Acceptance of a uniformly drawn object as the one to reinsert (n,): its weight
    ``(1 + d_x) ** PICK_POWER`` over the largest, at least PICK_FLOOR (see PICK_POWER).

    >>> P = np.full((4, 4), 0.01); P[0, 1] = P[1, 0] = 0.9; P[2, 0] = 0.5
    >>> pick_weights(P).round(4).tolist()  # d = 3, 2, 1, 0
    [1.0, 0.4219, 0.125, 0.1]
    """
    P = np.asarray(P, dtype=float)
    likely = P > PICK_LIKELY
    np.fill_diagonal(likely, False)
    weight = (1.0 + likely.sum(axis=0) + likely.sum(axis=1)) ** PICK_POWER
    return np.maximum(weight / weight.max(), PICK_FLOOR)  # the largest: exactly 1


def near_masks(P) -> np.ndarray:
    """The objects near each object (n uint64 masks, see LOCAL_EVERY): P > PICK_LIKELY
    either way, or two steps up or down along pairs of P > LOCAL_LIKELY."""
    P = np.asarray(P, dtype=np.float64)
    n = P.shape[0]
    off = ~np.eye(n, dtype=bool)
    up = ((P > LOCAL_LIKELY) & off).astype(np.int64)
    two = up @ up > 0  # a -> b -> c, both likely
    near = ((P > PICK_LIKELY) | (P.T > PICK_LIKELY) | two | two.T) & off
    bits = np.left_shift(np.uint64(1), np.arange(n, dtype=np.uint64))
    return np.bitwise_or.reduce(np.where(near, bits, np.uint64(0)), axis=1).astype(np.uint64)


def reverse_probability(counts, low: float = REVERSE_PROBABILITY) -> float:
    """Chance that a sweep after the warm-up tries the module reversal, from the warm-up's
    counters of all chains, shape (C, NUM_COUNTERS): 1 without evidence or if at least
    REVERSE_USEFUL of the proposals were accepted, else ``low``."""
    total = np.asarray(counts).sum(axis=0)
    tried = total[REVERSE_TRIED]
    if tried == 0 or total[REVERSE_ACCEPTED] >= REVERSE_USEFUL * tried:
        return 1.0
    return low


@_helper
def _rotl(x, k):
    return (x << np.uint64(k)) | (x >> np.uint64(64 - k))


@_helper
def rng_next(s):
    """xoshiro256** step on the state ``s`` (uint64[4]); returns a uint64."""
    s0 = s[0]
    s1 = s[1]
    s2 = s[2]
    s3 = s[3]
    result = _rotl(s1 * np.uint64(5), 7) * np.uint64(9)
    t = s1 << np.uint64(17)
    s2 ^= s0
    s3 ^= s1
    s1 ^= s2
    s0 ^= s3
    s2 ^= t
    s3 = _rotl(s3, 45)
    s[0] = s0
    s[1] = s1
    s[2] = s2
    s[3] = s3
    return result


@_helper
def rng_uniform(s):
    """Uniform double in [0, 1) with 53 random bits."""
    return float(rng_next(s) >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@_helper
def _below(s, m):
    """Uniform integer in [0, m)."""
    k = int(rng_uniform(s) * m)
    return k if k < m else m - 1


@_helper
def _bit(j):
    return _ONE << np.uint64(j)


@_helper
def _has(mask, j):
    return ((mask >> np.uint64(j)) & _ONE) != _ZERO


@_helper
def popcount(x):
    c = 0
    while x != _ZERO:
        x &= x - _ONE
        c += 1
    return c


@_helper
def add_is_legal(succ, pred, i, j):
    """Adding i -> j to a transitive world keeps it transitive.

    Pred(i) must lie in Pred(j) + {j} and Succ(j) in Succ(i) + {i}.
    """
    return ((pred[i] & ~(pred[j] | _bit(j))) == _ZERO) and (
        (succ[j] & ~(succ[i] | _bit(i))) == _ZERO
    )


@_helper
def remove_is_legal(succ, pred, i, j):
    """Removing i -> j keeps the world transitive: no k with i -> k -> j."""
    return (succ[i] & pred[j]) == _ZERO


@_kernel
def gibbs_sweep(succ, pred, p_on, n, s, counts):
    """One systematic scan of exact single-edge Gibbs updates over all ordered pairs.

    Given the rest of the world, S_ij is Bernoulli(p_on[i, j]) when both values
    keep the world transitive, and otherwise keeps its (forced) value.
    """
    for i in range(n):
        for j in range(n):
            if i == j:
                continue
            on = _has(succ[i], j)
            if on:
                free = remove_is_legal(succ, pred, i, j)
            else:
                free = add_is_legal(succ, pred, i, j)
            if not free:
                continue
            counts[GIBBS_FREE] += 1
            new = rng_uniform(s) < p_on[i, j]
            if new != on:
                counts[GIBBS_FLIP] += 1
                if new:
                    succ[i] |= _bit(j)
                    pred[j] |= _bit(i)
                else:
                    succ[i] &= ~_bit(j)
                    pred[j] &= ~_bit(i)


@_helper
def _block_log_odds(log_odds, n, X, Y):
    """Sum of log_odds[x, y] over x in X, y in Y (bit masks)."""
    total = 0.0
    for x in range(n):
        if _has(X, x):
            for y in range(n):
                if _has(Y, y):
                    total += log_odds[x, y]
    return total


@_helper
def _connect(succ, pred, n, X, Y):
    """Add every edge x -> y, x in X, y in Y."""
    for x in range(n):
        if _has(X, x):
            succ[x] |= Y
    for y in range(n):
        if _has(Y, y):
            pred[y] |= X


@_helper
def _disconnect(succ, pred, n, X, Y):
    """Remove every edge x -> y, x in X, y in Y."""
    for x in range(n):
        if _has(X, x):
            succ[x] &= ~Y
    for y in range(n):
        if _has(Y, y):
            pred[y] &= ~X


@_kernel
def split_merge(succ, pred, log_odds, n, full, s, counts):
    """One Metropolis-Hastings twin split/merge proposal (docs/sampler.md).

    Draw an ordered pair (u, v) uniformly from n^2.  u == v: stay.  u, v in
    different classes A, B: propose merging them into one class (legal iff A
    and B relate identically to every other object).  u, v in the same class
    C: split C into X containing u and Y containing v (every other member
    joins X or Y with probability 1/2), related in one of three ways chosen
    uniformly: incomparable, X below Y, Y below X.  The proposal ratio of a
    merge making a class of size c is 2^-(c-2) / 3; of a split, its inverse.
    """
    u = _below(s, n)
    v = _below(s, n)
    if u == v:
        return
    A = (succ[u] & pred[u]) | _bit(u)
    if _has(A, v):
        counts[SPLIT_TRIED] += 1
        size = popcount(A)
        X = _bit(u)
        Y = _bit(v)
        for w in range(n):
            if w != u and w != v and _has(A, w):
                if rng_uniform(s) < 0.5:
                    X |= _bit(w)
                else:
                    Y |= _bit(w)
        relation = _below(s, 3)  # 0 incomparable, 1 X below Y, 2 Y below X
        log_ratio = _LOG3 + (size - 2) * _LOG2
        if relation != 2:  # the edges Y -> X go
            log_ratio -= _block_log_odds(log_odds, n, Y, X)
        if relation != 1:  # the edges X -> Y go
            log_ratio -= _block_log_odds(log_odds, n, X, Y)
        if not rng_uniform(s) < math.exp(log_ratio):
            return  # exp(-inf) = 0 and NaN compare False: hard evidence is never broken
        counts[SPLIT_ACCEPTED] += 1
        if relation != 2:
            _disconnect(succ, pred, n, Y, X)
        if relation != 1:
            _disconnect(succ, pred, n, X, Y)
        return
    counts[MERGE_TRIED] += 1
    B = (succ[v] & pred[v]) | _bit(v)
    outside = full & ~(A | B)
    if (succ[u] & outside) != (succ[v] & outside) or (pred[u] & outside) != (pred[v] & outside):
        return  # not twins: the merged world would not be transitive
    counts[MERGE_VALID] += 1
    size = popcount(A) + popcount(B)
    log_ratio = -(_LOG3 + (size - 2) * _LOG2)
    a_to_b = _has(succ[u], v)
    b_to_a = _has(succ[v], u)
    if not a_to_b:
        log_ratio += _block_log_odds(log_odds, n, A, B)
    if not b_to_a:
        log_ratio += _block_log_odds(log_odds, n, B, A)
    if not rng_uniform(s) < math.exp(log_ratio):
        return
    counts[MERGE_ACCEPTED] += 1
    _connect(succ, pred, n, A, B)
    _connect(succ, pred, n, B, A)


_TINY = 1e-200

#: Floor of the look-ahead's guesses (docs/sampler.md, section 3): every factor of g is at
#: least this, so g > 0 (a placement of positive target keeps a positive proposal
#: probability) and a product of up to 63 of them (>= 1e-252) does not underflow.
LOOKAHEAD_FLOOR = 1e-4

# Columns of the per-object scratch ``fac`` (2 n: object d at 2 d) of a reinsertion: the
# look-ahead's guesses that the object is in L and in U (floored).
_IN_L, _IN_U = 0, 1

# Index of the single set bit b of a uint64: _DEBRUIJN_INDEX[(b * _DEBRUIJN) >> 58].
_DEBRUIJN = np.uint64(0x03F79D71B4CB0A89)
_DEBRUIJN_INDEX = np.array(
    [0, 1, 48, 2, 57, 49, 28, 3, 61, 58, 50, 42, 38, 29, 17, 4, 62, 55, 59, 36, 53, 51, 43, 22,
     45, 39, 33, 30, 24, 18, 12, 5, 63, 47, 56, 27, 60, 41, 37, 16, 54, 35, 52, 21, 44, 32, 23,
     11, 46, 26, 40, 15, 34, 20, 31, 10, 25, 14, 19, 9, 13, 8, 7, 6],
    dtype=np.int64,
)  # fmt: skip


@_helper
def _mask_product(mask, fac, col, p_on, x):
    """Product of the guesses of the objects d of ``mask``: fac[2 d + col]; for a block of
    one object x (x >= 0, fac not filled), the value fac would hold, read from p_on itself:
    p_on[d, x] (d in L) or p_on[x, d] (d in U), floored (the same floats, in the same
    order; the walk reads a few of them, the scratch would cost a pass over the others)."""
    g = 1.0
    while mask != _ZERO:
        low = mask & (~mask + _ONE)
        d = _DEBRUIJN_INDEX[(low * _DEBRUIJN) >> np.uint64(58)]
        if x >= 0:
            v = p_on[d, x] if col == _IN_L else p_on[x, d]
            g *= v if v > LOOKAHEAD_FLOOR else LOOKAHEAD_FLOOR
        else:
            g *= fac[2 * d + col]
        mask ^= low
    return g


@_helper
def _block_factors(p_on, p_off, members, size, k):
    """Prior factors of object k's edges with the block: (k supports every member, it
    supports none, every member supports k, none does), products over the members."""
    to_on = 1.0
    to_off = 1.0
    from_on = 1.0
    from_off = 1.0
    for t in range(size):
        y = members[t]
        to_on *= p_on[k, y]
        to_off *= p_off[k, y]
        from_on *= p_on[y, k]
        from_off *= p_off[y, k]
    return to_on, to_off, from_on, from_off


@_helper
def _choice_weights(DL, UU, L_out, U_out, above_L, below_U, k, down_k, up_k, joint, to_on,
                    to_off, from_on, from_off):  # fmt: skip
    """Weights of the choices none, L, U, both for object k in one state of the path."""
    bk = _bit(k)
    DL1 = DL | down_k
    UU1 = UU | up_k
    in_L_ok = (DL1 & L_out) == _ZERO and _has(below_U, k)
    in_U_ok = (UU1 & U_out) == _ZERO and _has(above_L, k)
    w0 = to_off * from_off
    w1 = to_on * from_off
    w2 = to_off * from_on
    w3 = to_on * from_on
    if (DL & bk) != _ZERO or (UU & bk) != _ZERO:
        w0 = 0.0
    if not in_L_ok or (UU & bk) != _ZERO or (not joint and (DL1 & UU) != _ZERO):
        w1 = 0.0
    if not in_U_ok or (DL & bk) != _ZERO or (not joint and (UU1 & DL) != _ZERO):
        w2 = 0.0
    if not (joint and in_L_ok and in_U_ok):
        w3 = 0.0
    return w0, w1, w2, w3


@_helper
def _lookahead(DL, UU, rest, down_k, up_k, fac, p_on, x, w0, w1, w2, w3):
    """The weights of the choices none, L, U, both of object k times their look-ahead
    factors g, and the factors: (w~0..3, g0..3) (docs/sampler.md, section 3).  Putting k
    in L forces the later objects (``rest``) below it into L, in U those above it into U;
    g is the product of the guesses that they are there, over those not forced so far (1
    for "none").  Only the choices of positive weight ``w`` are computed, and none when
    one choice alone is allowed (its g cancels from Z~ / g).  ``p_on``, ``x``: see
    :func:`_mask_product`."""
    if (w0 > 0.0) + (w1 > 0.0) + (w2 > 0.0) + (w3 > 0.0) <= 1:
        return w0, w1, w2, w3, 1.0, 1.0, 1.0, 1.0
    in_L = _mask_product(down_k & rest & ~DL, fac, _IN_L, p_on, x) if w1 > 0.0 or w3 > 0.0 else 1.0
    in_U = _mask_product(up_k & rest & ~UU, fac, _IN_U, p_on, x) if w2 > 0.0 or w3 > 0.0 else 1.0
    both = in_L * in_U
    return w0, w1 * in_L, w2 * in_U, w3 * both, 1.0, in_L, in_U, both


@_helper
def _placed(choice, DL, UU, L_out, U_out, above_L, below_U, bk, down_k, up_k):
    """A path's state of :func:`_placement_paths` after object k (``bk`` its bit; ``down_k``,
    ``up_k`` its closures) takes ``choice`` (bit 0: in L, bit 1: in U)."""
    if choice & 1:
        DL |= down_k
        above_L &= up_k
    else:
        L_out |= bk
    if choice & 2:
        UU |= up_k
        below_U &= down_k
    else:
        U_out |= bk
    return DL, UU, L_out, U_out, above_L, below_U


@_helper
def _pick(c, a0, a1, a2, a3):
    """The c-th of four values (the choices none, L, U, both)."""
    return a0 if c == 0 else (a1 if c == 1 else (a2 if c == 2 else a3))


@_helper
def _rescale(z, log_z):
    """Keep a running product z * exp(log_z) of factors in (0, 1] inside the range of a
    double (a normaliser is at most the sum of its step's weights, at most 1; g <= 1)."""
    if z < _TINY:
        return z / _TINY, log_z + math.log(_TINY)
    return z, log_z


@_kernel
def _placement_paths(succ, pred, p_on, p_off, members, size, outside, order, m, s, joint,
                     L_old, U_old, fac, kept):  # fmt: skip
    """Sequential proposal of a placement (L, U) of the block ``members``, and the replay
    of the old placement (L_old, U_old) along the same order (docs/sampler.md).

    The objects outside the block are visited in ``order``; each joins L (it
    supports every member), U (every member supports it), neither, or (when
    ``joint``, for a single object) both, with probability proportional to the
    prior factors of its edges with the block times the look-ahead factor g of
    the choice (the guesses for the later objects it forces), among the choices
    that still admit a transitive completion: L down-closed, U up-closed, every l
    in L reaching every u in U (l = u only when ``joint``).  The two paths are
    walked in one loop; until their first different choice they are in the same
    state and share each normaliser, so the replay costs little.  Returns (log of
    the product over the steps of Z~_k / g_k(choice) along the new path, the same
    along the replayed path, L, U, ok); ok is False at a dead end of either path.
    ``fac``: scratch of 2 n floats for the look-ahead, or None: g = 1 (the plain
    proposal; numba compiles that path apart and prunes every ``fac is not None``).
    The first ``kept`` objects of ``order`` keep their old choice on both paths, with no
    factor (a local reinsertion: their edges with the block stay as they are).
    """
    # One object x: the guesses are p_on[k, x] and p_on[x, k] (p_on + p_off = 1: no
    # division), floored, which _mask_product reads from p_on as the walk needs them.
    x = members[0] if size == 1 else -1
    if fac is not None and size > 1:  # the guesses, before the walk needs them
        for idx in range(m):
            k = order[idx]
            to_on, to_off, from_on, from_off = _block_factors(p_on, p_off, members, size, k)
            a = to_on / (to_on + to_off) if to_on + to_off > 0.0 else 0.5
            b = from_on / (from_on + from_off) if from_on + from_off > 0.0 else 0.5
            fac[2 * k + _IN_L] = a if a > LOOKAHEAD_FLOOR else LOOKAHEAD_FLOOR
            fac[2 * k + _IN_U] = b if b > LOOKAHEAD_FLOOR else LOOKAHEAD_FLOOR
    # Per path: down-closure of the objects put in L (forced into L), up-closure of
    # those put in U, objects decided not in L, not in U, objects reachable
    # (reflexively) from every object put in L, objects reaching every one put in U.
    DL, UU, L_out, U_out, above_L, below_U = _ZERO, _ZERO, _ZERO, _ZERO, outside, outside
    DLo, UUo, L_outo, U_outo, above_Lo, below_Uo = DL, UU, L_out, U_out, above_L, below_U
    rest = outside  # the objects not visited yet
    z_new = 1.0  # products of Z~_k and of g_k(choice), rescaled to stay in range
    log_new = 0.0
    g_new = 1.0
    log_g_new = 0.0
    z_old = 1.0
    log_old = 0.0
    g_old = 1.0
    log_g_old = 0.0
    same = True  # the two paths have made the same choices so far
    ok_old = True
    for idx in range(m):
        k = order[idx]
        bk = _bit(k)
        rest &= ~bk
        down_k = (pred[k] & outside) | bk
        up_k = (succ[k] & outside) | bk
        old = (1 if _has(L_old, k) else 0) + (2 if _has(U_old, k) else 0)
        if idx < kept:  # its old choice, legal: the old placement is a transitive world's
            DL, UU, L_out, U_out, above_L, below_U = _placed(
                old, DL, UU, L_out, U_out, above_L, below_U, bk, down_k, up_k
            )
            if idx + 1 == kept:  # the replay starts from the same state
                DLo, UUo, L_outo, U_outo = DL, UU, L_out, U_out
                above_Lo, below_Uo = above_L, below_U
            continue
        to_on, to_off, from_on, from_off = _block_factors(p_on, p_off, members, size, k)
        w0, w1, w2, w3 = _choice_weights(DL, UU, L_out, U_out, above_L, below_U, k, down_k,
                                         up_k, joint, to_on, to_off, from_on, from_off)  # fmt: skip
        g0, g1, g2, g3 = 1.0, 1.0, 1.0, 1.0
        if fac is not None:
            w0, w1, w2, w3, g0, g1, g2, g3 = _lookahead(DL, UU, rest, down_k, up_k, fac, p_on,
                                                           x, w0, w1, w2, w3)  # fmt: skip
        z = w0 + w1 + w2 + w3
        if not z > 0.0:
            return 0.0, 0.0, _ZERO, _ZERO, False
        r = rng_uniform(s) * z
        choice = -1
        acc = 0.0
        for c in range(4):
            wc = _pick(c, w0, w1, w2, w3)
            if wc > 0.0:
                choice = c
                acc += wc
                if r < acc:
                    break
        z_new, log_new = _rescale(z_new * z, log_new)
        if fac is not None:  # the product of g of the choices, divided out at the end
            gc = _pick(choice, g0, g1, g2, g3)
            if gc != 1.0:
                g_new, log_g_new = _rescale(g_new * gc, log_g_new)
        if ok_old:
            if not same:
                w0, w1, w2, w3 = _choice_weights(DLo, UUo, L_outo, U_outo, above_Lo, below_Uo,
                                                 k, down_k, up_k, joint, to_on, to_off,
                                                 from_on, from_off)  # fmt: skip
                if fac is not None:
                    w0, w1, w2, w3, g0, g1, g2, g3 = _lookahead(DLo, UUo, rest, down_k, up_k,
                                                                   fac, p_on, x, w0, w1, w2,
                                                                   w3)  # fmt: skip
                z = w0 + w1 + w2 + w3
            w_old = _pick(old, w0, w1, w2, w3)
            if not (z > 0.0 and w_old > 0.0):
                ok_old = False  # cannot happen from a state of positive probability
            else:
                z_old, log_old = _rescale(z_old * z, log_old)
                if fac is not None:
                    gc = _pick(old, g0, g1, g2, g3)
                    if gc != 1.0:
                        g_old, log_g_old = _rescale(g_old * gc, log_g_old)
        DL, UU, L_out, U_out, above_L, below_U = _placed(
            choice, DL, UU, L_out, U_out, above_L, below_U, bk, down_k, up_k
        )
        DLo, UUo, L_outo, U_outo, above_Lo, below_Uo = _placed(
            old, DLo, UUo, L_outo, U_outo, above_Lo, below_Uo, bk, down_k, up_k
        )
        same = same and choice == old
    log_new += math.log(z_new)
    log_old += math.log(z_old)
    if fac is not None:
        log_new -= log_g_new + math.log(g_new)
        log_old -= log_g_old + math.log(g_old)
    return log_new, log_old, DL, UU, ok_old


@_helper
def _draw_object(s, n, pick):
    """An object drawn with probability proportional to ``pick`` (max 1): uniform draws,
    each kept with probability pick[x] (no extra draw where pick[x] is 1)."""
    x = _below(s, n)
    while pick[x] < 1.0 and not rng_uniform(s) < pick[x]:
        x = _below(s, n)
    return x


@_kernel
def reinsert(succ, pred, p_on, p_off, n, full, s, counts, order, members, whole_class, fac,
             pick, near, local):  # fmt: skip
    """Metropolis-Hastings reinsertion of one object or of its whole class (docs/sampler.md).

    Pick an object x (:func:`_draw_object`, weighted by ``pick``).  ``whole_class``:
    the block K is x's class, it loses every edge to and from the other objects and
    is placed again with L and U disjoint (so K stays exactly a class).  Otherwise
    K = {x}, x alone loses its edges and may land anywhere, joining a class when L
    and U meet; where ``local``, it re-places only its edges with the objects of
    ``near[x]`` (:func:`near_masks`) and keeps those with the others, which the walk
    visits first, each with its old choice.
    The acceptance ratio of the sequential proposal is the ratio of the
    products of its normalisers along the new and the replayed old placement.
    """
    x = _draw_object(s, n, pick)
    K = ((succ[x] & pred[x]) | _bit(x)) if whole_class else _bit(x)
    if whole_class and K == _bit(x):
        return  # a one-object class: the single-object variant covers it
    outside = full & ~K
    free = outside & near[x] if local and not whole_class else outside
    m = np.int64(0)  # not the literal 0: numba would compile _placement_paths for it too
    size = np.int64(0)
    for k in range(n):  # the kept objects first, in index order
        if _has(outside & ~free, k):
            order[m] = k
            m += 1
    kept = m
    for k in range(n):
        if _has(free, k):
            order[m] = k
            m += 1
        elif not _has(outside, k):
            members[size] = k
            size += 1
    for a in range(m - 1, kept, -1):  # Fisher-Yates over the free objects
        b = kept + _below(s, a + 1 - kept)
        t = order[a]
        order[a] = order[b]
        order[b] = t
    slot = CLASS_TRIED if whole_class else (LOCAL_TRIED if local else NODE_TRIED)
    counts[slot] += 1
    L_old = pred[x] & outside
    U_old = succ[x] & outside
    joint = not whole_class
    log_z_new, log_z_old, L_new, U_new, ok = _placement_paths(
        succ, pred, p_on, p_off, members, size, outside, order, m, s, joint, L_old, U_old, fac,
        kept)  # fmt: skip
    if not ok:  # a dead end of the new path, or (impossible from a state of positive
        return  # probability) of the replay
    if not rng_uniform(s) < math.exp(log_z_new - log_z_old):
        return
    counts[slot + 1] += 1
    if L_new == L_old and U_new == U_old:
        return
    counts[slot + 2] += 1
    _disconnect(succ, pred, n, L_old, K)
    _disconnect(succ, pred, n, K, U_old)
    _connect(succ, pred, n, L_new, K)
    _connect(succ, pred, n, K, U_new)


@_helper
def module_closure(succ, pred, n, full, T):
    """Smallest module containing the objects of ``T``: every object outside it relates
    to all of its members alike (supports all or none, is supported by all or none)."""
    while True:
        grow = _ZERO
        for k in range(n):
            if _has(full & ~T, k):
                out = succ[k] & T
                into = pred[k] & T
                if (out != _ZERO and out != T) or (into != _ZERO and into != T):
                    grow |= _bit(k)
        if grow == _ZERO:
            return T
        T |= grow


@_kernel
def reverse_module(succ, pred, log_odds, n, full, s, counts):
    """Metropolis proposal: reverse every relation inside a module (docs/sampler.md).

    Draw an ordered pair (u, v) uniformly from n^2; u == v: stay.  Otherwise let
    S be the smallest module containing u and v and transpose the world inside
    S (i -> j becomes j -> i for i, j in S; edges with the outside stay).  The
    result is transitive, S is again the smallest module of u and v, and the
    move is its own reverse, so the proposal is symmetric and the acceptance
    is min(1, pi(W') / pi(W)).  With S = all objects this is W -> W^T, which
    swaps the two modes of a frustrated posterior in one step.
    """
    u = _below(s, n)
    v = _below(s, n)
    if u == v:
        return
    S = module_closure(succ, pred, n, full, _bit(u) | _bit(v))
    counts[REVERSE_TRIED] += 1
    log_ratio = 0.0
    changed = False
    for i in range(n):
        if _has(S, i):
            strict_in = pred[i] & ~succ[i] & S  # j -> i only: becomes i -> j
            if strict_in != _ZERO:
                changed = True
                for j in range(n):
                    if _has(strict_in, j):
                        log_ratio += log_odds[i, j] - log_odds[j, i]
    if not changed:
        return
    counts[REVERSE_CHANGED] += 1
    if not rng_uniform(s) < math.exp(log_ratio):
        return  # exp(-inf) = 0 and NaN compare False: hard evidence is never broken
    counts[REVERSE_ACCEPTED] += 1
    for i in range(n):
        if _has(S, i):
            a = succ[i]
            b = pred[i]
            succ[i] = (a & ~S) | (b & S)
            pred[i] = (b & ~S) | (a & S)


@_kernel
def record_codes(succ, pred, n, codes):
    """Rao-Blackwell code of every edge given the rest of the world.

    0: S_ij forced off; 1: both values legal (conditional probability p_on[i, j]);
    2: forced on.  The legality tests of :func:`add_is_legal` and
    :func:`remove_is_legal`, written out without branches on the row's masks: numba
    vectorises this loop, 15-70x faster than calling the tests edge by edge
    (docs/benchmarks.md, fourth pass); the codes are the same.
    """
    for i in range(n):
        si = succ[i]
        pi = pred[i]
        bi = _bit(i)
        for j in range(n):
            bj = _bit(j)
            sj = succ[j]
            pj = pred[j]
            on = (si & bj) != _ZERO
            removable = (si & pj) == _ZERO
            addable = ((pi & ~(pj | bj)) == _ZERO) and ((sj & ~(si | bi)) == _ZERO)
            code = (2 - np.int8(removable)) if on else np.int8(addable)
            codes[i, j] = 0 if i == j else code


# reinsert's whole_class (and local) as numpy booleans: numba types a Python True/False
# argument as a literal and would compile reinsert (and what it calls) once for each.
_CLASS = np.bool_(True)
_NODE = np.bool_(False)
_AMONG_ALL = np.bool_(False)  # local False: re-place among all objects


@njit(**_OPTIONS, nogil=True, inline="always")
def sweep(succ, pred, p_on, p_off, log_odds, n, full, s, counts, order, members, moves,
          move_set, reverse_p, fac, pick, near):  # fmt: skip
    """One sweep of :func:`advance_chain` (``order``, ``members``: scratch of n ints;
    ``fac``: the look-ahead's, :func:`lookahead_scratch`; ``pick``: :func:`pick_weights`;
    ``near``: :func:`near_masks`)."""
    if move_set & MOVE_GIBBS:
        gibbs_sweep(succ, pred, p_on, n, s, counts)
    if move_set & MOVE_REVERSE and (reverse_p >= 1.0 or rng_uniform(s) < reverse_p):
        reverse_module(succ, pred, log_odds, n, full, s, counts)
    for r in range(moves):
        if move_set & MOVE_SPLIT_MERGE:
            split_merge(succ, pred, log_odds, n, full, s, counts)
        if move_set & MOVE_CLASS:
            reinsert(succ, pred, p_on, p_off, n, full, s, counts, order, members, _CLASS, fac,
                     pick, near, _AMONG_ALL)  # fmt: skip
        if move_set & MOVE_NODE:
            local = (move_set & MOVE_LOCAL) != 0 and r % LOCAL_EVERY != 0
            reinsert(succ, pred, p_on, p_off, n, full, s, counts, order, members, _NODE, fac,
                     pick, near, local)  # fmt: skip


@njit(**_OPTIONS, nogil=True)
def advance_chain(succ, pred, p_on, p_off, log_odds, s, counts, num_sweeps, thin, moves,
                  move_set, reverse_p, record, offset, codes_out, succ_out, fac,
                  pick, near):  # fmt: skip
    """Advance one chain by ``num_sweeps`` sweeps.

    A sweep is a Gibbs scan of every edge (if MOVE_GIBBS is in ``move_set``),
    with probability ``reverse_p`` one module reversal (if MOVE_REVERSE; no random
    draw when ``reverse_p`` >= 1),
    then ``moves`` rounds of one split/merge, one whole-class and one
    single-object reinsertion proposal (each if in ``move_set``; the single-object one
    local in the rounds LOCAL_EVERY says, with MOVE_LOCAL).

    When ``record``, draw ``offset + k`` (k = 0, 1, ...) is stored after every
    ``thin`` sweeps: its Rao-Blackwell codes in ``codes_out`` and its successor
    masks in ``succ_out``.  ``fac``: :func:`lookahead_scratch` of ``move_set`` (None
    without MOVE_LOOKAHEAD, so that the chains of the plain kernel run code compiled
    without the look-ahead); ``pick``: :func:`pick_weights` of the chain's P; ``near``:
    :func:`near_masks` of it.
    """
    n = succ.shape[0]
    order = np.empty(n, dtype=np.int64)
    members = np.empty(n, dtype=np.int64)
    full = _ZERO
    for k in range(n):
        full |= _bit(k)
    for t in range(num_sweeps):
        sweep(succ, pred, p_on, p_off, log_odds, n, full, s, counts, order, members, moves,
              move_set, reverse_p, fac, pick, near)  # fmt: skip
        if record and (t + 1) % thin == 0:
            d = offset + (t + 1) // thin - 1
            record_codes(succ, pred, n, codes_out[d])
            for k in range(n):
                succ_out[d, k] = succ[k]


def masks_from_world(world):
    """(n, n) bool world -> (succ, pred) uint64 masks (diagonal ignored)."""
    W = np.asarray(world, dtype=bool).copy()
    n = W.shape[0]
    np.fill_diagonal(W, False)
    bits = np.left_shift(np.uint64(1), np.arange(n, dtype=np.uint64))
    succ = np.bitwise_or.reduce(np.where(W, bits[None, :], np.uint64(0)), axis=1)
    pred = np.bitwise_or.reduce(np.where(W, bits[:, None], np.uint64(0)), axis=0)
    return succ.astype(np.uint64), pred.astype(np.uint64)


def worlds_from_masks(succ_masks, n):
    """(m, n) uint64 successor masks -> (m, n, n) bool worlds."""
    masks = np.asarray(succ_masks, dtype=np.uint64)
    return ((masks[..., None] >> np.arange(n, dtype=np.uint64)) & np.uint64(1)).astype(bool)


@_kernel
def transitive_draws(on_masks, n):
    """Which of the (m, n) successor-mask worlds are transitive (rejection sampler)."""
    m = on_masks.shape[0]
    keep = np.zeros(m, dtype=np.bool_)
    for d in range(m):
        ok = True
        for i in range(n):
            row = on_masks[d, i]
            for k in range(n):
                if k != i and _has(row, k) and (on_masks[d, k] & ~(row | _bit(i))) != _ZERO:
                    ok = False
                    break
            if not ok:
                break
        keep[d] = ok
    return keep


@_kernel
def pack_rows(bits):
    """(m, n, n) bool -> (m, n) uint64 row masks."""
    m, n = bits.shape[0], bits.shape[1]
    out = np.zeros((m, n), dtype=np.uint64)
    for d in range(m):
        for i in range(n):
            row = _ZERO
            for j in range(n):
                if bits[d, i, j] and i != j:
                    row |= _bit(j)
            out[d, i] = row
    return out


@_kernel
def order_world(succ, pred, log_odds, n, pos, cand_i, cand_j):
    """Greedy high-probability world whose new edges all point forward in an order.

    Starting from the world in ``succ``/``pred`` (the closure of the certain
    edges), each candidate pair i -> j in turn (forward pairs of positive
    log-odds, best first) is added with the edges transitivity then forces,
    down(i) x up(j), when none of those is impossible or points backward
    (``pos[b] < pos[a]``) and their log-odds sum to more than 0.
    """
    for c in range(cand_i.size):
        i = cand_i[c]
        j = cand_j[c]
        if _has(succ[i], j):
            continue
        D = pred[i] | _bit(i)
        U = succ[j] | _bit(j)
        gain = 0.0
        ok = True
        for a in range(n):
            if not _has(D, a):
                continue
            new = U & ~succ[a] & ~_bit(a)
            for b in range(n):
                if _has(new, b):
                    if pos[b] < pos[a] or log_odds[a, b] == -np.inf:
                        ok = False
                        break
                    gain += log_odds[a, b]
            if not ok:
                break
        if not ok or not gain > 0.0:
            continue
        for a in range(n):
            if _has(D, a):
                new = U & ~succ[a] & ~_bit(a)
                succ[a] |= new
                for b in range(n):
                    if _has(new, b):
                        pred[b] |= _bit(a)


@_kernel
def climb(succ, pred, log_odds, n, pos, forward_only):
    """Single-edge hill climbing: flip legal edges whose flip raises the weight, until none.

    With ``forward_only`` an edge a -> b is added only if it points forward in the
    order (``pos[a] < pos[b]``).
    """
    improved = True
    while improved:
        improved = False
        for i in range(n):
            for j in range(n):
                if i == j:
                    continue
                lo = log_odds[i, j]
                if _has(succ[i], j):
                    if lo < 0.0 and remove_is_legal(succ, pred, i, j):
                        succ[i] &= ~_bit(j)
                        pred[j] &= ~_bit(i)
                        improved = True
                elif (
                    lo > 0.0
                    and (pos[i] < pos[j] or not forward_only)
                    and add_is_legal(succ, pred, i, j)
                ):
                    succ[i] |= _bit(j)
                    pred[j] |= _bit(i)
                    improved = True
