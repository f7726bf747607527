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

from collections.abc import Callable

import numpy as np

from .._validation import check_probability_matrix
from ..exceptions import InconsistentEvidenceError, InvalidInputError


class WorldModel:
    r"""The model of one support-probability matrix, checked once (Eq. 8-10).

    Every inference takes it in place of ``P`` (:func:`~prsr.exact_posterior`,
    :func:`~prsr.sample_posterior`, :func:`~prsr.rejection_posterior`,
    :func:`~prsr.payoff_matrix`, the Pyro model, :func:`~prsr.decide`), so ``P`` is
    validated, its hard evidence checked and its edge factors computed once,
    however many methods then run on it.

    Parameters
    ----------
    P : array_like of shape (n, n)
        ``P[i, j]`` = prior probability that object i supports object j; the
        diagonal is ignored; entries 0 and 1 are hard evidence.

    Attributes
    ----------
    P : ndarray of shape (n, n)
        The checked matrix (float64, diagonal 0).  The attributes cannot be
        rebound; do not write into the arrays.
    log_on, log_off : ndarray of shape (n, n)
        :func:`edge_log_factors`: ``log P`` and ``log(1 - P)`` (``-inf`` for hard
        evidence, 0 on the diagonal).
    log_odds : ndarray of shape (n, n)
        ``log_on - log_off`` (``+-inf`` for hard evidence, 0 on the diagonal).
    p_on, p_off : ndarray of shape (n, n)
        The edge factors normalised: the probability of an edge whose both values
        keep the world consistent, given the rest of the world, and its complement.
    certain, impossible : ndarray of shape (n, n), bool
        ``P == 1`` and ``P == 0`` off the diagonal.

    Raises
    ------
    InvalidInputError
        If ``P`` is not a square matrix of probabilities.
    InconsistentEvidenceError
        If its hard 0/1 entries leave no consistent world.

    Examples
    --------
    >>> model = WorldModel([[0, 0.8], [0.5, 0]])
    >>> model.n, round(model.log_weight([[0, 1], [0, 0]]), 6)  # log(0.8 * 0.5)
    (2, -0.916291)
    """

    __slots__ = ("P", "certain", "impossible", "log_odds", "log_off", "log_on", "p_off", "p_on")

    def __init__(self, P):
        self._set(check_probability_matrix(P))

    @classmethod
    def _from_checked(cls, P: np.ndarray) -> WorldModel:
        """The model of a matrix that :func:`check_probability_matrix` returned."""
        model = cls.__new__(cls)
        model._set(P)
        return model

    def _set(self, P: np.ndarray) -> None:
        _check_hard_evidence(P)
        n = P.shape[0]
        log_on, log_off = _log_factors(P)
        with np.errstate(invalid="ignore"):
            log_odds = log_on - log_off
        np.fill_diagonal(log_odds, 0.0)
        with np.errstate(over="ignore"):
            p_on = 1.0 / (1.0 + np.exp(-log_odds))
            p_off = 1.0 / (1.0 + np.exp(log_odds))
        off = ~np.eye(n, dtype=bool)
        values = {
            "P": P,
            "log_on": log_on,
            "log_off": log_off,
            "log_odds": log_odds,
            "p_on": p_on,
            "p_off": p_off,
            "certain": (P == 1.0) & off,
            "impossible": (P == 0.0) & off,
        }
        for name, arr in values.items():
            # Left writeable: numba compiles read-only arrays as another type (another
            # specialisation of every kernel, outside the warm-up cache).
            object.__setattr__(self, name, arr)

    def __setattr__(self, name, value):
        raise AttributeError(f"WorldModel is read-only; build a new one from P to change {name}.")

    @property
    def n(self) -> int:
        """Number of objects."""
        return int(self.P.shape[0])

    def log_weight(self, world) -> float:
        """Unnormalised log probability of one world (see :func:`log_weight`)."""
        return _log_weight(self.log_on, self.log_off, world)

    def __repr__(self) -> str:
        return f"WorldModel(n={self.n})"


def as_world_model(
    P, *, max_n: int | None = None, too_large: Callable[[int], Exception] | None = None
) -> WorldModel:
    """``P`` as a :class:`WorldModel` (``P`` itself when it is one).

    ``max_n`` refuses larger models with the exception ``too_large(n)``, before the
    hard evidence of a raw matrix is checked (the cheap check first).

    >>> model = WorldModel([[0, 0.5], [0.5, 0]])
    >>> as_world_model(model) is model
    True
    """
    if isinstance(P, WorldModel):
        if max_n is not None and P.n > max_n:
            raise too_large(P.n)
        return P
    P = check_probability_matrix(P)
    if max_n is not None and P.shape[0] > max_n:
        raise too_large(P.shape[0])
    return WorldModel._from_checked(P)


def _log_factors(P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    with np.errstate(divide="ignore"):
        log_on = np.log(P)
        log_off = np.log1p(-P)
    np.fill_diagonal(log_on, 0.0)
    np.fill_diagonal(log_off, 0.0)
    return log_on, log_off


def edge_log_factors(P) -> tuple[np.ndarray, np.ndarray]:
    """Log prior factors of every edge: ``log P[i, j]`` and ``log(1 - P[i, j])``.

    Parameters
    ----------
    P : array_like of shape (n, n) or WorldModel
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
    if isinstance(P, WorldModel):
        return P.log_on.copy(), P.log_off.copy()
    return _log_factors(check_probability_matrix(P))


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
    return _log_weight(log_on, log_off, world)


def _log_weight(log_on: np.ndarray, log_off: np.ndarray, world) -> float:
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
    if not isinstance(P, WorldModel):  # a model's evidence was checked when it was built
        _check_hard_evidence(check_probability_matrix(P))


def _check_hard_evidence(P: np.ndarray) -> None:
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
