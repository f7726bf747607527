"""Ground-truth support of a set of boxes: its check, and the true cost of removing each box.

``support[i, j]`` is True when box i supports box j (the simulator's labels).
"""

from __future__ import annotations

import numpy as np

from ..exceptions import InvalidInputError

__all__ = ["check_support", "true_costs"]


def check_support(support, name: str = "support") -> np.ndarray:
    """Validate a ground-truth relation matrix; return a bool copy with a False diagonal.

    >>> check_support([[1, 1], [0, 0]]).tolist()
    [[False, True], [False, False]]
    """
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
    return check_support(support).sum(axis=1).astype(np.int64)
