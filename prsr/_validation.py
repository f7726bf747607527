"""Input checks shared by the public functions (private)."""

from __future__ import annotations

import numbers

import numpy as np

from .exceptions import InvalidInputError


def check_random_state(random_state) -> np.random.Generator:
    """Turn ``random_state`` (None, int, or Generator) into a ``np.random.Generator``.

    The only place where prsr creates random generators: library code never
    touches global random state.

    >>> check_random_state(0).integers(10) == check_random_state(0).integers(10)
    np.True_
    """
    if random_state is None:
        return np.random.default_rng()
    if isinstance(random_state, np.random.Generator):
        return random_state
    if isinstance(random_state, numbers.Integral) and not isinstance(random_state, bool):
        if random_state < 0:
            raise InvalidInputError(
                f"random_state must be a non-negative int, a numpy Generator or None; "
                f"got {random_state}."
            )
        return np.random.default_rng(int(random_state))
    raise InvalidInputError(
        "random_state must be None, a non-negative int or a numpy.random.Generator; "
        f"got {random_state!r} of type {type(random_state).__name__}."
    )


def check_probability_matrix(P, name: str = "P") -> np.ndarray:
    """Validate a support-probability matrix and return it as float64 with a zero diagonal.

    ``P[i, j]`` is the probability that object i supports object j.  The diagonal
    is ignored (set to 0 in the returned copy).
    """
    try:
        arr = np.asarray(P)
    except Exception as exc:  # ragged lists and the like
        raise InvalidInputError(
            f"{name} must be a square (n, n) array of probabilities; could not convert it to an "
            f"array ({exc})."
        ) from None
    if arr.dtype == object or not (
        np.issubdtype(arr.dtype, np.number) or np.issubdtype(arr.dtype, np.bool_)
    ):
        raise InvalidInputError(
            f"{name} must be a numeric (n, n) array of probabilities; got dtype {arr.dtype}."
        )
    if np.issubdtype(arr.dtype, np.complexfloating):
        raise InvalidInputError(f"{name} must be real-valued; got dtype {arr.dtype}.")
    if arr.ndim != 2 or arr.shape[0] != arr.shape[1]:
        raise InvalidInputError(
            f"{name} must be a square (n, n) array with P[i, j] = P(i supports j); "
            f"got shape {arr.shape}."
        )
    if arr.shape[0] < 1:
        raise InvalidInputError(f"{name} must describe at least one object; got shape {arr.shape}.")
    arr = arr.astype(np.float64, copy=True)
    np.fill_diagonal(arr, 0.0)
    bad = ~np.isfinite(arr)
    if bad.any():
        i, j = np.argwhere(bad)[0]
        raise InvalidInputError(
            f"{name} must contain finite probabilities; {name}[{i}, {j}] = {arr[i, j]}. "
            "Replace missing estimates by 0.5 (no information) if that is what they mean."
        )
    out = (arr < 0.0) | (arr > 1.0)
    if out.any():
        i, j = np.argwhere(out)[0]
        raise InvalidInputError(
            f"{name} must hold probabilities in [0, 1]; {name}[{i}, {j}] = {arr[i, j]}."
        )
    return arr


def check_positive_int(value, name: str, minimum: int = 1) -> int:
    """Return ``value`` as int if it is an integer >= ``minimum``, else raise."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or int(value) < minimum:
        raise InvalidInputError(f"{name} must be an integer >= {minimum}; got {value!r}.")
    return int(value)
