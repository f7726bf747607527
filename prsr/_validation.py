"""Input checks shared by the public functions (private)."""

from __future__ import annotations

import functools
import inspect
import math
import numbers
import warnings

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
                "random_state must be None, a non-negative int or a numpy.random.Generator; "
                f"got {random_state}."
            )
        return np.random.default_rng(int(random_state))
    raise InvalidInputError(
        "random_state must be None, a non-negative int or a numpy.random.Generator; "
        f"got {random_state!r} of type {type(random_state).__name__}."
    )


def recorded_seed(random_state, name: str = "random_state") -> int:
    """The int seed recorded as the identity of a scene or run, from ``random_state``.

    An int is taken as it is (so results are bit-for-bit those of the same int
    passed as ``seed=`` before); a ``numpy.random.Generator`` gives one draw of
    ``random_state.integers(2**63)`` (advancing it), the int that is then used and
    recorded.  Anything else, None included, is refused: a recorded identity needs
    a seed.

    >>> recorded_seed(7)
    7
    >>> g1, g2 = np.random.default_rng(1), np.random.default_rng(1)
    >>> recorded_seed(g1) == recorded_seed(g2) == int(np.random.default_rng(1).integers(2**63))
    True
    """
    if isinstance(random_state, np.random.Generator):
        return int(random_state.integers(2**63))
    if isinstance(random_state, numbers.Integral) and not isinstance(
        random_state, (bool, np.bool_)
    ):
        if random_state < 0:
            raise InvalidInputError(
                f"{name} must be a non-negative int or a numpy.random.Generator; got "
                f"{random_state}. Pass e.g. {name}=0."
            )
        return int(random_state)
    raise InvalidInputError(
        f"{name} must be a non-negative int or a numpy.random.Generator (the seed is recorded "
        f"as the identity of the result, so None is not accepted); got {random_state!r} of "
        f"type {type(random_state).__name__}. Pass e.g. {name}=0."
    )


def seed_alias(func):
    """Let ``func(..., seed=...)`` keep working as a deprecated alias of ``random_state=``.

    ``seed=`` is passed on as ``random_state=`` with a ``FutureWarning``; passing both
    is an :class:`InvalidInputError`.
    """
    signature = inspect.signature(func)
    where = func.__name__

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        if "seed" in kwargs:
            seed = kwargs.pop("seed")
            bound = signature.bind_partial(*args, **kwargs).arguments
            if "random_state" in bound:
                raise InvalidInputError(
                    f"{where}: got both random_state={bound['random_state']!r} and seed={seed!r}; "
                    "seed is the deprecated name of random_state, pass random_state only."
                )
            warnings.warn(
                f"{where}(seed=...) is deprecated; pass random_state={seed!r} instead.",
                FutureWarning,
                stacklevel=2,
            )
            kwargs["random_state"] = seed
        return func(*args, **kwargs)

    return wrapper


def check_probability_matrix(P, name: str = "P") -> np.ndarray:
    """Validate a support-probability matrix and return it as float64 with a zero diagonal.

    ``P[i, j]`` is the probability that object i supports object j.  The diagonal
    is ignored (set to 0 in the returned copy).
    """
    if P is None:
        raise InvalidInputError(f"{name} must be a square (n, n) array of probabilities; got None.")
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


def check_decision(decision, where: str):
    """``decision`` if it is a decision (``action``, ``expected_costs``, ``posterior``), else
    InvalidInputError naming the function ``where`` and its argument order."""
    if not all(hasattr(decision, a) for a in ("action", "expected_costs", "posterior")):
        raise InvalidInputError(
            f"{where} takes (boxes, decision, ...): decision must be a prsr.Decision (from "
            f"prsr.decide or a maker's choose); got {type(decision).__name__}."
        )
    return decision


def float_array(value, requirement: str) -> np.ndarray:
    """``value`` as a float64 array, else InvalidInputError saying ``requirement`` and the value.

    >>> float_array("x", "points must be an (N, 3) array")
    Traceback (most recent call last):
    ...
    prsr.exceptions.InvalidInputError: points must be an (N, 3) array; got 'x'.
    """
    try:
        if value is None:  # numpy reads it as NaN
            raise TypeError
        return np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidInputError(f"{requirement}; got {value!r:.60}.") from None


def check_flag(value, name: str) -> bool:
    """``value`` as a bool if it is True or False (a numpy bool too), else raise: a string
    such as "no" is truthy, and would silently mean True.

    >>> check_flag(np.True_, "progress")
    True
    >>> check_flag("no", "progress")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    prsr.exceptions.InvalidInputError: progress must be True or False; got 'no'.
    """
    if not isinstance(value, (bool, np.bool_)):
        raise InvalidInputError(f"{name} must be True or False; got {value!r}.")
    return bool(value)


def is_positive_number(value) -> bool:
    """Whether ``value`` is a finite real number > 0 (a Python or numpy int or float, not bool)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        return False
    try:
        return math.isfinite(value) and bool(value > 0)
    except OverflowError:  # an int too large for a float
        return False
