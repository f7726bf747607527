"""Synthetic support-probability matrices for the sampler's tests and benchmarks (private).

``P[i, j]`` is the probability that object i supports object j.
"""

from __future__ import annotations

import numpy as np

from ._validation import check_random_state
from .model import transitive_closure

#: The regimes the sampler is validated in (issue 4).
REGIMES = ("uniform", "sparse", "dense", "confident", "hard")


def regime_matrix(regime: str, n: int, random_state=None) -> np.ndarray:
    """A random P of one regime.

    ``"uniform"``: P ~ U(0.05, 0.95); ``"sparse"``: U(0.01, 0.3); ``"dense"``:
    every entry 0.9; ``"confident"``: each entry U(0.01, 0.05) or U(0.95, 0.99)
    with probability 1/2; ``"hard"``: U(0.05, 0.95) with about a quarter of the
    entries replaced by hard 0/1 evidence that some consistent world satisfies
    (the closure of a few certain edges is 1, some edges outside it are 0).
    """
    rng = check_random_state(random_state)
    if regime == "uniform":
        P = rng.uniform(0.05, 0.95, (n, n))
    elif regime == "sparse":
        P = rng.uniform(0.01, 0.3, (n, n))
    elif regime == "dense":
        P = np.full((n, n), 0.9)
    elif regime == "confident":
        P = np.where(
            rng.random((n, n)) < 0.5,
            rng.uniform(0.01, 0.05, (n, n)),
            rng.uniform(0.95, 0.99, (n, n)),
        )
    elif regime == "hard":
        P = rng.uniform(0.05, 0.95, (n, n))
        certain = rng.random((n, n)) < 1.0 / n
        np.fill_diagonal(certain, False)
        closure = transitive_closure(certain)
        P[closure] = 1.0
        zero = (rng.random((n, n)) < 0.15) & ~closure
        P[zero] = 0.0
    else:
        raise ValueError(f"unknown regime {regime!r}; choose from {REGIMES}")
    np.fill_diagonal(P, 0.0)
    return P


def frustrated_matrix(n: int, eps: float, group: int = 3) -> np.ndarray:
    """Two groups that each want to support the other: a posterior with two symmetric modes.

    Boxes ``0 .. group-1`` form one group, the rest the other; ``P = 1 - eps``
    across the groups in both directions and ``eps`` inside them (issue 14).
    Transitivity allows only one group to support the other, so the posterior
    has two equally likely modes ("first group below" and "second group below"),
    many edges apart; at n = 6, eps = 0.01 the marginal P(0 -> 3) is 0.495.
    """
    P = np.full((n, n), float(eps))
    first = np.arange(n) < group
    P[np.ix_(first, ~first)] = 1.0 - eps
    P[np.ix_(~first, first)] = 1.0 - eps
    np.fill_diagonal(P, 0.0)
    return P


def hard_container_matrix(n: int = 40, num_pairs: int = 120, *, random_state=None) -> np.ndarray:
    """The hard whole-container P of issue 14: mostly confident non-supports, some doubt.

    Every pair is U(0.001, 0.03) except ``num_pairs`` random ordered pairs, each
    U(0.3, 0.7) or U(0.85, 0.99) with probability 1/2 (pairs drawn without
    replacement; both directions of a pair may be drawn).  ``random_state`` is
    keyword-only: ``hard_container_matrix(40, 0)`` once meant seed 0 but set
    ``num_pairs``.
    """
    rng = check_random_state(random_state)
    P = rng.uniform(0.001, 0.03, (n, n))
    off = np.flatnonzero(~np.eye(n, dtype=bool))
    chosen = rng.choice(off, size=min(num_pairs, off.size), replace=False)
    doubtful = rng.random(chosen.size) < 0.5
    P.flat[chosen] = np.where(
        doubtful, rng.uniform(0.3, 0.7, chosen.size), rng.uniform(0.85, 0.99, chosen.size)
    )
    np.fill_diagonal(P, 0.0)
    return P


def stacked_scene_matrix(n: int, random_state=None) -> tuple[np.ndarray, np.ndarray]:
    """A realistic sparse P for a wall of n boxes stacked in a container, and its true world.

    Boxes are dropped one at a time onto a row of ``ceil(sqrt(2 n))`` columns,
    each spanning one or two adjacent columns and resting on the top boxes
    there.  The true world is the transitive closure of "rests directly on".
    P mimics a calibrated pair classifier: true supports U(0.6, 0.99) (direct)
    or U(0.4, 0.95) (indirect), non-supports U(0.005, 0.08), with one in twenty
    of them confusable, U(0.08, 0.5).

    Returns
    -------
    P : ndarray of shape (n, n)
    truth : ndarray of shape (n, n), bool
    """
    rng = check_random_state(random_state)
    width = max(1, int(np.ceil(np.sqrt(2 * n))))
    height = np.zeros(width, dtype=int)
    top = -np.ones(width, dtype=int)
    direct = np.zeros((n, n), dtype=bool)
    for box in range(n):
        span = 2 if width > 1 and rng.random() < 0.5 else 1
        col = int(rng.integers(0, width - span + 1))
        cols = range(col, col + span)
        level = max(height[c] for c in cols)
        for c in cols:
            if height[c] == level and top[c] >= 0:
                direct[top[c], box] = True
            height[c] = level + 1
            top[c] = box
    truth = transitive_closure(direct)
    P = rng.uniform(0.005, 0.08, (n, n))
    confusable = rng.random((n, n)) < 0.05
    P[confusable] = rng.uniform(0.08, 0.5, confusable.sum())
    P[truth] = rng.uniform(0.4, 0.95, truth.sum())
    P[direct] = rng.uniform(0.6, 0.99, direct.sum())
    np.fill_diagonal(P, 0.0)
    return P, truth
