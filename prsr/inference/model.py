r"""The possible-worlds model of support relations (the paper's section III.B-C).

A *world* is an (n, n) boolean matrix ``W`` with ``W[i, j]`` = "object i supports
object j" (SUPP(i, j)); the diagonal is ignored.  Each ordered pair carries an
independent Bernoulli prior ``P[i, j]`` (the classifier's estimate), and a hard
factor keeps only the *consistent* worlds, those that are transitive over
distinct triples:

.. math::

    p(W) \propto \prod_{i \ne j} P_{ij}^{W_{ij}} (1 - P_{ij})^{1 - W_{ij}}
    \cdot \mathbb{1}[W \text{ transitive}]

The consistent worlds are exactly the preorders on n labelled objects (OEIS
A000798).  This module is the single definition of the model: exact
enumeration (:mod:`prsr.exact`), the sampler (:mod:`prsr.mcmc`) and the Pyro
model (:mod:`prsr.pyro_model`) all score worlds through :func:`edge_log_factors`.

References
----------
.. [1] R. Mojtahedzadeh, A. Bouguerra, E. Schaffernicht, A. J. Lilienthal,
   "Probabilistic Relational Scene Representation and Decision Making Under
   Incomplete Information for Robotic Manipulation Tasks", ICRA 2014.
"""

from __future__ import annotations

import numpy as np

from .._validation import check_probability_matrix
from ..exceptions import InconsistentEvidenceError, InvalidInputError


def edge_log_factors(P) -> tuple[np.ndarray, np.ndarray]:
    """Log prior factors of every edge: ``log P[i, j]`` and ``log(1 - P[i, j])``.

    Parameters
    ----------
    P : array_like of shape (n, n)
        ``P[i, j]`` = probability that object i supports object j; diagonal ignored.

    Returns
    -------
    log_on, log_off : ndarray of shape (n, n)
        Log factor of the edge being present / absent; ``-inf`` for hard 0/1
        evidence; 0 on the diagonal.

    >>> on, off = edge_log_factors([[0, 0.5], [1.0, 0]])
    >>> float(on[1, 0]), float(off[1, 0])
    (0.0, -inf)
    """
    P = check_probability_matrix(P)
    with np.errstate(divide="ignore"):
        log_on = np.log(P)
        log_off = np.log1p(-P)
    np.fill_diagonal(log_on, 0.0)
    np.fill_diagonal(log_off, 0.0)
    return log_on, log_off


def is_consistent(world) -> bool:
    """True when ``world`` is transitive over distinct triples (a preorder).

    Parameters
    ----------
    world : array_like of shape (n, n), bool
        ``world[i, j]`` = i supports j; the diagonal is ignored.

    Examples
    --------
    >>> is_consistent([[0, 1, 0], [0, 0, 1], [0, 0, 0]])   # A->B, B->C but not A->C
    False
    >>> is_consistent([[0, 1, 1], [0, 0, 1], [0, 0, 0]])
    True
    """
    W = _check_world(world)
    R = W.copy()
    np.fill_diagonal(R, True)  # reflexive closure: transitivity over distinct triples
    two_step = (R.astype(np.int64) @ R.astype(np.int64)) > 0
    return bool(np.all(R[two_step]))


def transitive_closure(world) -> np.ndarray:
    """Smallest consistent world containing ``world`` (diagonal False).

    >>> transitive_closure([[0, 1, 0], [0, 0, 1], [0, 0, 0]]).astype(int)
    array([[0, 1, 1],
           [0, 0, 1],
           [0, 0, 0]])
    """
    R = _check_world(world).copy()
    n = R.shape[0]
    np.fill_diagonal(R, True)
    for k in range(n):  # Warshall
        R |= R[:, [k]] & R[[k], :]
    np.fill_diagonal(R, False)
    return R


def log_weight(P, world) -> float:
    """Unnormalised log probability of one world: the log of Eq. 8 times the hard factor.

    ``-inf`` for an inconsistent world, or one that contradicts hard 0/1 evidence.

    >>> round(log_weight([[0, 0.8], [0.5, 0]], [[0, 1], [0, 0]]), 6)  # log(0.8 * 0.5)
    -0.916291
    """
    log_on, log_off = edge_log_factors(P)
    W = _check_world(world)
    if W.shape != log_on.shape:
        raise InvalidInputError(
            f"world must have the same shape as P; got world {W.shape} and P {log_on.shape}."
        )
    if not is_consistent(W):
        return float("-inf")
    off = ~np.eye(W.shape[0], dtype=bool)
    return float(np.where(W, log_on, log_off)[off].sum())


def world_costs(world) -> np.ndarray:
    """Cost of removing each object in one world (Eq. 11): the number of objects it supports.

    >>> world_costs([[0, 1, 1], [0, 0, 1], [0, 0, 0]])
    array([2, 1, 0])
    """
    W = _check_world(world).copy()
    np.fill_diagonal(W, False)
    return W.sum(axis=-1)


def check_hard_evidence(P) -> None:
    """Raise if the hard 0/1 entries of ``P`` leave no consistent world of positive probability.

    A consistent world with positive probability exists iff the transitive closure
    of the certain edges (``P == 1``) contains no impossible edge (``P == 0``).
    The error names a chain of certain edges that forces an impossible one.
    """
    P = check_probability_matrix(P)
    n = P.shape[0]
    certain = P == 1.0
    np.fill_diagonal(certain, False)
    closure = transitive_closure(certain)
    impossible = (P == 0.0) & ~np.eye(n, dtype=bool)
    bad = closure & impossible
    if not bad.any():
        return
    a, c = (int(v) for v in np.argwhere(bad)[0])
    path = _shortest_path(certain, a, c)
    chain = " -> ".join(str(v) for v in path)
    triple = (
        f" (the triple {path[0]}, {path[1]}, {path[2]} violates transitivity)"
        if len(path) == 3
        else ""
    )
    raise InconsistentEvidenceError(
        f"P's hard evidence has no consistent world: P = 1 along {chain} forces SUPP({a}, {c}) "
        f"by transitivity, but P[{a}, {c}] = 0{triple}. Soften one of these entries "
        "(e.g. clip P to [1e-6, 1 - 1e-6])."
    )


def _shortest_path(adj: np.ndarray, a: int, c: int) -> list[int]:
    n = adj.shape[0]
    parent = [-1] * n
    seen = [False] * n
    seen[a] = True
    frontier = [a]
    while frontier:
        nxt = []
        for u in frontier:
            for v in np.flatnonzero(adj[u]):
                v = int(v)
                if not seen[v]:
                    seen[v] = True
                    parent[v] = u
                    nxt.append(v)
        frontier = nxt
    path = [c]
    while path[-1] != a:
        path.append(parent[path[-1]])
    return path[::-1]


def _check_world(world) -> np.ndarray:
    W = np.asarray(world)
    if W.ndim != 2 or W.shape[0] != W.shape[1]:
        raise InvalidInputError(
            f"world must be a square (n, n) boolean array; got shape {W.shape}."
        )
    if not (np.issubdtype(W.dtype, np.bool_) or np.issubdtype(W.dtype, np.number)):
        raise InvalidInputError(f"world must be boolean; got dtype {W.dtype}.")
    if np.issubdtype(W.dtype, np.number) and not np.all((W == 0) | (W == 1)):
        raise InvalidInputError("world must hold only 0/1 (False/True) entries.")
    W = W.astype(bool)  # always a copy
    np.fill_diagonal(W, False)
    return W
