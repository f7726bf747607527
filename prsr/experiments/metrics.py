"""How good the decisions and the support probabilities are: the measures of section V.B.

A decision maker picks one box of an incomplete set; the set's ground truth
``support[i, j]`` (box i supports box j, the simulator's labels) gives every box its
*true cost*, the number of boxes of the set it supports (Eq. 11 on the true
world).  The paper scores a decision maker by the mean squared gap between the
true cost of its choice (DMC) and the smallest true cost in the set (MPC), Eq. 14,
and relates it to three per-set properties of the classifier's ``P``: its average
entropy (Eq. 15), balanced error rate (Eq. 16) and success rate.

Conventions
-----------
- ``P[i, j]`` is the estimated probability that object i supports object j; the
  m = n (n - 1) off-diagonal entries are the set's support relations S_k.
- The classifier predicts SUPP for a pair when ``P[i, j] > threshold`` (0.5), as
  :meth:`prsr.classifier.SupportClassifier.predict` (argmax, ties to not-SUPP).
- Entropies use the natural logarithm (nats: a pair at p = 0.5 has entropy
  log 2 = 0.693), with 0 log 0 = 0.

References
----------
.. [1] R. Mojtahedzadeh, A. Bouguerra, E. Schaffernicht, A. J. Lilienthal,
   "Probabilistic Relational Scene Representation and Decision Making Under
   Incomplete Information for Robotic Manipulation Tasks", ICRA 2014, Section V.B,
   Eq. 14-16.
"""

from __future__ import annotations

import numpy as np

from .._validation import check_probability_matrix
from ..exceptions import InvalidInputError

__all__ = [
    "average_entropy",
    "balanced_error_rate",
    "correct_selection_rate",
    "mse_cost",
    "random_expected_mse",
    "success_rate",
    "true_costs",
]


def _check_support(support, name: str = "support") -> np.ndarray:
    """Validate a ground-truth relation matrix; return a bool copy with a False diagonal."""
    arr = np.asarray(support)
    if arr.ndim != 2 or arr.shape[0] != arr.shape[1] or arr.shape[0] < 1:
        raise InvalidInputError(
            f"{name} must be a square (n, n) matrix with {name}[i, j] = box i supports box j; "
            f"got shape {arr.shape}."
        )
    if arr.dtype != np.bool_:
        if not np.issubdtype(arr.dtype, np.number) or not np.all(np.isin(arr, (0, 1))):
            raise InvalidInputError(
                f"{name} must hold booleans (or 0/1); got values other than 0/1 "
                f"(dtype {arr.dtype})."
            )
    out = arr.astype(bool, copy=True)
    np.fill_diagonal(out, False)
    return out


def _off_diagonal(n: int) -> np.ndarray:
    return ~np.eye(n, dtype=bool)


def true_costs(support) -> np.ndarray:
    """True cost of removing each box of a set: how many boxes of the set it supports.

    Parameters
    ----------
    support : array_like of bool, shape (n, n)
        Ground truth of the set: ``support[i, j]`` = box i supports box j (directly or
        through others, by the default ``"contact"`` labeller).
        The diagonal is ignored.

    Returns
    -------
    ndarray of int, shape (n,)
        ``support[j].sum()`` over the other boxes (Eq. 11 on the true world).

    Examples
    --------
    Box 0 carries boxes 1 and 2, box 1 carries box 2:

    >>> true_costs([[0, 1, 1], [0, 0, 1], [0, 0, 0]]).tolist()
    [2, 1, 0]
    """
    return _check_support(support).sum(axis=1).astype(np.int64)


def _check_costs(chosen_costs, min_costs) -> tuple[np.ndarray, np.ndarray]:
    dmc = np.asarray(chosen_costs, dtype=np.float64).reshape(-1)
    mpc = np.asarray(min_costs, dtype=np.float64).reshape(-1)
    if dmc.shape != mpc.shape:
        raise InvalidInputError(
            "chosen_costs and min_costs need one value per set; got lengths "
            f"{dmc.size} and {mpc.size}."
        )
    if dmc.size == 0:
        raise InvalidInputError("chosen_costs is empty: score at least one set.")
    if not (np.all(np.isfinite(dmc)) and np.all(np.isfinite(mpc))):
        raise InvalidInputError("chosen_costs and min_costs must be finite.")
    if np.any(dmc < mpc):
        k = int(np.flatnonzero(dmc < mpc)[0])
        raise InvalidInputError(
            f"a chosen cost cannot be below the set's minimum cost; set {k}: chosen "
            f"{dmc[k]}, minimum {mpc[k]}. Did you swap the arguments?"
        )
    return dmc, mpc


def mse_cost(chosen_costs, min_costs) -> float:
    """MSE(cost) of Eq. 14: mean over sets of (DMC - MPC)^2.

    Parameters
    ----------
    chosen_costs : array_like of shape (s,)
        DMC: true cost of the box the decision maker chose, one per set.
    min_costs : array_like of shape (s,)
        MPC: minimum true cost in each set.

    Returns
    -------
    float

    References
    ----------
    .. [1] Mojtahedzadeh et al., ICRA 2014, Eq. 14.

    Examples
    --------
    >>> mse_cost([0, 2, 1], [0, 0, 1])  # (0 + 4 + 0) / 3
    1.3333333333333333
    """
    dmc, mpc = _check_costs(chosen_costs, min_costs)
    return float(np.mean((dmc - mpc) ** 2))


def correct_selection_rate(chosen_costs, min_costs) -> float:
    """Share of sets in which the chosen box has the minimum true cost.

    The paper's "percentage of selecting the correct object" (Section V.B.2).  When
    several boxes share the minimum cost, choosing any of them is correct.

    Parameters
    ----------
    chosen_costs, min_costs : array_like of shape (s,)
        As in :func:`mse_cost`.

    Returns
    -------
    float in [0, 1]

    Examples
    --------
    >>> correct_selection_rate([0, 2, 1, 0], [0, 0, 1, 0])
    0.75
    """
    dmc, mpc = _check_costs(chosen_costs, min_costs)
    return float(np.mean(dmc == mpc))


def random_expected_mse(support) -> float:
    """Expected squared cost gap of a uniform random choice in one set, in closed form.

    A random decision maker picks box j with probability 1/n, so
    E[(DMC - MPC)^2] = (1/n) sum_j (c_j - min c)^2 with c the true costs.  Averaged
    over sets this is the random decision maker's expected MSE(cost).

    Parameters
    ----------
    support : array_like of bool, shape (n, n)
        Ground truth of the set (see :func:`true_costs`).

    Returns
    -------
    float

    Examples
    --------
    Costs (2, 1, 0): ((2 - 0)^2 + (1 - 0)^2 + 0) / 3 = 5/3.

    >>> random_expected_mse([[0, 1, 1], [0, 0, 1], [0, 0, 0]])
    1.6666666666666667
    """
    c = true_costs(support).astype(np.float64)
    return float(np.mean((c - c.min()) ** 2))


def average_entropy(P) -> float:
    """Average entropy of the estimated support probabilities of a set (Eq. 15).

    .. math:: AE = \\frac{1}{m} \\sum_{k=1}^{m} -p_k \\ln p_k - (1 - p_k) \\ln (1 - p_k)

    over the m = n (n - 1) ordered pairs, natural logarithm, 0 ln 0 = 0.

    Parameters
    ----------
    P : array_like of shape (n, n), n >= 2
        ``P[i, j]`` = probability that object i supports object j; diagonal ignored.

    Returns
    -------
    float in [0, ln 2]

    References
    ----------
    .. [1] Mojtahedzadeh et al., ICRA 2014, Eq. 15.

    Examples
    --------
    One pair certain, the other at 0.5 (entropy ln 2): AE = ln(2) / 2.

    >>> round(average_entropy([[0, 1.0], [0.5, 0]]), 6)
    0.346574
    """
    P = check_probability_matrix(P)
    n = P.shape[0]
    if n < 2:
        raise InvalidInputError(f"average_entropy needs a set of n >= 2 objects; got n = {n}.")
    p = P[_off_diagonal(n)]
    q = 1.0 - p
    with np.errstate(divide="ignore", invalid="ignore"):
        h = -np.where(p > 0, p * np.log(p), 0.0) - np.where(q > 0, q * np.log(q), 0.0)
    return float(h.mean())


def _confusion(P, support, threshold: float):
    P = check_probability_matrix(P)
    S = _check_support(support)
    if P.shape != S.shape:
        raise InvalidInputError(
            f"P and support must describe the same set; got shapes {P.shape} and {S.shape}."
        )
    if not 0.0 <= threshold <= 1.0:
        raise InvalidInputError(f"threshold must lie in [0, 1]; got {threshold}.")
    n = P.shape[0]
    if n < 2:
        raise InvalidInputError(f"a set needs n >= 2 objects to have relations; got n = {n}.")
    off = _off_diagonal(n)
    predicted = P[off] > threshold
    actual = S[off]
    return predicted, actual


def balanced_error_rate(P, support, threshold: float = 0.5) -> float:
    """Balanced error rate of the classifier's predictions on one set (Eq. 16).

    .. math:: BER = \\frac{1}{2} \\left( \\frac{NW_{C1}}{N_{C1}} + \\frac{NW_{C2}}{N_{C2}} \\right)

    with C1 = SUPP, C2 = not-SUPP over the set's m = n (n - 1) ordered pairs, and a
    pair predicted SUPP when ``P[i, j] > threshold``.  A set whose pairs are all
    of one class (common: five boxes with no support among them) has only one
    error rate; the BER is then that class's error rate (the mean over the
    classes present), so that every set gets a value.

    Parameters
    ----------
    P : array_like of shape (n, n)
        ``P[i, j]`` = probability that object i supports object j.
    support : array_like of bool, shape (n, n)
        Ground truth of the set.
    threshold : float, default 0.5

    Returns
    -------
    float in [0, 1]

    References
    ----------
    .. [1] Mojtahedzadeh et al., ICRA 2014, Eq. 16.

    Examples
    --------
    Two SUPP pairs (one missed) and four not-SUPP pairs (one false alarm):
    BER = (1/2 + 1/4) / 2 = 0.375.

    >>> P = [[0, 0.9, 0.2], [0.6, 0, 0.4], [0.1, 0.1, 0]]
    >>> S = [[0, 1, 1], [0, 0, 0], [0, 0, 0]]
    >>> balanced_error_rate(P, S)
    0.375
    """
    predicted, actual = _confusion(P, support, threshold)
    rates = [
        np.mean(predicted[actual == cls] != cls) for cls in (True, False) if (actual == cls).any()
    ]
    return float(np.mean(rates))


def success_rate(P, support, threshold: float = 0.5) -> float:
    """Share of a set's ordered pairs the classifier gets right (``P > threshold`` = SUPP).

    Parameters
    ----------
    P, support, threshold
        As in :func:`balanced_error_rate`.

    Returns
    -------
    float in [0, 1]

    Examples
    --------
    The set of :func:`balanced_error_rate`: 4 of the 6 pairs right.

    >>> P = [[0, 0.9, 0.2], [0.6, 0, 0.4], [0.1, 0.1, 0]]
    >>> S = [[0, 1, 1], [0, 0, 0], [0, 0, 0]]
    >>> round(success_rate(P, S), 4)
    0.6667
    """
    predicted, actual = _confusion(P, support, threshold)
    return float(np.mean(predicted == actual))
