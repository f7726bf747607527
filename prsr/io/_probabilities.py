"""Support-probability matrices read from .npy, .npz or .csv files."""

from __future__ import annotations

import warnings

import numpy as np

from .._files import input_file
from .._validation import check_flag, check_probability_matrix
from ..exceptions import InvalidInputError
from ._points import read_numpy_points


def load_probabilities(path, n: int | None = None, *, return_diagonal: bool = False):
    """Read a support-probability matrix ``P`` (``P[i, j]`` = P(i supports j)).

    Parameters
    ----------
    path : str or path-like
        ``.npy``, ``.npz`` (array ``"P"`` or the only array) or ``.csv``
        (comma-separated rows).
    n : int, optional
        Expected number of boxes; the matrix must then be (n, n).
    return_diagonal : bool, default False
        Also return the file's diagonal as read (ignored: a box does not support
        itself; nonzero values may mean a shifted or mislabelled matrix).

    Returns
    -------
    ndarray of shape (n, n)
        Validated, float64, diagonal set to 0; with ``return_diagonal``, the pair
        (P, diagonal as read).
    """
    return_diagonal = check_flag(return_diagonal, "return_diagonal")
    path = input_file(path, "probability-matrix", (".npy", ".npz", ".csv"), ".npy, .npz or .csv")
    suffix = path.suffix.lower()
    if suffix == ".csv":
        try:
            with warnings.catch_warnings():  # an empty file: the error below says it
                warnings.filterwarnings("ignore", "loadtxt: input contained no data")
                arr = np.loadtxt(path, delimiter=",", ndmin=2)
        except ValueError as exc:
            raise InvalidInputError(f"{path}: could not read the CSV file ({exc}).") from None
        if arr.size == 0:
            raise InvalidInputError(
                f"{path}: the CSV file holds no numbers; write one row of n comma-separated "
                "probabilities per box."
            )
    else:
        arr = read_numpy_points(path, "P", "probability-matrix")
    try:
        P = check_probability_matrix(arr, name=str(path))
    except InvalidInputError as exc:
        raise InvalidInputError(str(exc)) from None
    if n is not None and P.shape != (n, n):
        raise InvalidInputError(
            f"{path}: the probability matrix must be ({n}, {n}), one row and column per box "
            f"of the scene in file order; got shape {P.shape}."
        )
    if return_diagonal:
        return P, np.diagonal(np.asarray(arr, dtype=np.float64)).copy()
    return P
